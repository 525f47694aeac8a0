#pragma once
// Between the nodelet's messages and the terrain map: a points2 cloud's points with their range
// sigmas, and the left camera a pair's cloud was seen from.

#include "wide_baseline_stereo/mapping/terrain_map.h"

#include <sensor_msgs/PointCloud2.h>
#include <wide_baseline_stereo/WideBaselineMotion.h>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

/// The finite points of a points2 cloud (fields x y z range_std range_std_matching, in the map's
/// frame); false and why where a field is missing.
bool MapPointsFromCloud(const sensor_msgs::PointCloud2& cloud, std::vector<MapPoint>* points, std::string* error);

/// The centre of the left view's camera in odom, as the nodelet placed the cloud
/// (CloudFrameInOdom): camera 0, or camera 1 through the refined motion when the views swapped.
Eigen::Vector3d LeftCameraCentre(const WideBaselineMotion& motion);

}  // namespace wide_baseline_stereo
