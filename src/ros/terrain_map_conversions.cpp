#include "terrain_map_conversions.h"

#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {

bool MapPointsFromCloud(const sensor_msgs::PointCloud2& cloud, std::vector<MapPoint>* points, std::string* error) {
  for (const char* name : {"x", "y", "z", "range_std", "range_std_matching"}) {
    const auto found = std::find_if(cloud.fields.begin(), cloud.fields.end(),
                                    [&](const sensor_msgs::PointField& field) { return field.name == name; });
    if (found == cloud.fields.end() || found->datatype != sensor_msgs::PointField::FLOAT32) {
      *error = std::string("no FLOAT32 field '") + name + "'";
      return false;
    }
  }
  if (static_cast<size_t>(cloud.row_step) * cloud.height > cloud.data.size() ||
      static_cast<size_t>(cloud.point_step) * cloud.width > cloud.row_step) {
    *error = "its data is shorter than its width, height and steps say";
    return false;
  }
  points->clear();
  points->reserve(static_cast<size_t>(cloud.width) * cloud.height);
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z"),
      range_std(cloud, "range_std"), matching(cloud, "range_std_matching");
  for (; x != x.end(); ++x, ++y, ++z, ++range_std, ++matching) {
    MapPoint point;
    point.position = Eigen::Vector3d(*x, *y, *z);
    point.range_std = *range_std;
    point.range_std_matching = *matching;
    if (point.position.allFinite() && std::isfinite(point.range_std)) points->push_back(point);
  }
  return true;
}

Eigen::Vector3d LeftCameraCentre(const WideBaselineMotion& motion) {
  Eigen::Isometry3d odom_from_camera0, refined;
  tf2::fromMsg(motion.camera0_in_odom, odom_from_camera0);
  tf2::fromMsg(motion.refined, refined);
  return motion.views_swapped ? Eigen::Vector3d(odom_from_camera0 * refined.translation())
                              : Eigen::Vector3d(odom_from_camera0.translation());
}

}  // namespace wide_baseline_stereo
