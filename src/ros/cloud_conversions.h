#pragma once
// The nodelet's points2 cloud read back: as core points (the evaluation, PLY files) and as the
// terrain map's points, with the left camera a pair's cloud was seen from.

#include "wide_baseline_stereo/mapping/terrain_map.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation.h"

#include <sensor_msgs/PointCloud2.h>
#include <wide_baseline_stereo/WideBaselineMotion.h>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

/// A points2 cloud's points (x y z range_std; intensity where the cloud has it, else 0;
/// range_std_matching where it has it, else NaN: clouds recorded before it existed); false and
/// why where a field is missing or the data is shorter than the cloud says.
bool ReadCloudPoints(const sensor_msgs::PointCloud2& cloud, std::vector<TriangulatedPoint>* points,
                     std::string* error);
/// The same, empty where the cloud cannot be read.
std::vector<TriangulatedPoint> CloudPoints(const sensor_msgs::PointCloud2& cloud);

/// The finite points of a points2 cloud for the terrain map (in the map's frame); false and why
/// where it cannot be read or has no range_std_matching.
bool MapPointsFromCloud(const sensor_msgs::PointCloud2& cloud, std::vector<MapPoint>* points, std::string* error);

/// The centre of the left view's camera in odom, as the nodelet placed the cloud
/// (CloudFrameInOdom): camera 0, or camera 1 through the refined motion when the views swapped.
Eigen::Vector3d LeftCameraCentre(const WideBaselineMotion& motion);

}  // namespace wide_baseline_stereo
