#include "cloud_conversions.h"

#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {

namespace {

bool HasFloatField(const sensor_msgs::PointCloud2& cloud, const std::string& name) {
  return std::any_of(cloud.fields.begin(), cloud.fields.end(), [&](const sensor_msgs::PointField& field) {
    return field.name == name && field.datatype == sensor_msgs::PointField::FLOAT32;
  });
}

}  // namespace

bool ReadCloudPoints(const sensor_msgs::PointCloud2& cloud, std::vector<TriangulatedPoint>* points,
                     std::string* error) {
  for (const char* name : {"x", "y", "z", "range_std"}) {
    if (!HasFloatField(cloud, name)) {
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
      range_std(cloud, "range_std");
  for (; x != x.end(); ++x, ++y, ++z, ++range_std) {
    TriangulatedPoint point;
    point.x = *x;
    point.y = *y;
    point.z = *z;
    point.intensity = 0;
    point.range_sigma = *range_std;
    point.range_sigma_matching = NAN;
    points->push_back(point);
  }
  // The optional fields, where the cloud has them.
  auto read_optional = [&](const char* name, float TriangulatedPoint::*member) {
    if (!HasFloatField(cloud, name)) return;
    sensor_msgs::PointCloud2ConstIterator<float> value(cloud, name);
    for (TriangulatedPoint& point : *points) {
      point.*member = *value;
      ++value;
    }
  };
  read_optional("intensity", &TriangulatedPoint::intensity);
  read_optional("range_std_matching", &TriangulatedPoint::range_sigma_matching);
  return true;
}

std::vector<TriangulatedPoint> CloudPoints(const sensor_msgs::PointCloud2& cloud) {
  std::vector<TriangulatedPoint> points;
  std::string error;
  if (!ReadCloudPoints(cloud, &points, &error)) points.clear();
  return points;
}

bool MapPointsFromCloud(const sensor_msgs::PointCloud2& cloud, std::vector<MapPoint>* points, std::string* error) {
  if (!HasFloatField(cloud, "range_std_matching")) {
    *error = "no FLOAT32 field 'range_std_matching'";
    return false;
  }
  std::vector<TriangulatedPoint> read;
  if (!ReadCloudPoints(cloud, &read, error)) return false;
  points->clear();
  points->reserve(read.size());
  for (const TriangulatedPoint& p : read) {
    MapPoint point;
    point.position = Eigen::Vector3d(p.x, p.y, p.z);
    point.range_std = p.range_sigma;
    point.range_std_matching = p.range_sigma_matching;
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
