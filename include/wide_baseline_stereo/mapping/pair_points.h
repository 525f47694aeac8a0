#pragma once
// One pair's triangulated cloud as the terrain map's points: placed by the cloud's frame in the
// map's frame (CloudFrameInOdom), with both range sigmas kept.
#include "wide_baseline_stereo/mapping/terrain_map.h"
#include "wide_baseline_stereo/stereo/geometry/triangulation.h"

#include <Eigen/Geometry>

#include <vector>

namespace wide_baseline_stereo {

inline std::vector<MapPoint> MapPointsOfPair(const std::vector<TriangulatedPoint>& cloud,
                                             const Eigen::Isometry3d& map_from_left_rectified) {
  std::vector<MapPoint> points;
  points.reserve(cloud.size());
  for (const TriangulatedPoint& p : cloud) {
    MapPoint point;
    point.position = map_from_left_rectified * Eigen::Vector3d(p.x, p.y, p.z);
    point.range_std = p.range_sigma;
    point.range_std_matching = p.range_sigma_matching;
    points.push_back(point);
  }
  return points;
}

}  // namespace wide_baseline_stereo
