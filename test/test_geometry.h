#pragma once
// Poses for the geometry tests.

#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <Eigen/Geometry>

#include <cmath>

namespace wide_baseline_stereo {
namespace testing_geometry {

/// A pose from an axis-angle vector in degrees and a translation in metres.
inline Eigen::Isometry3d Pose(const Eigen::Vector3d& axis_angle_deg, const Eigen::Vector3d& translation) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d radians = axis_angle_deg * M_PI / 180.0;
  if (radians.norm() > 0) {
    pose.linear() = Eigen::AngleAxisd(radians.norm(), radians.normalized()).toRotationMatrix();
  }
  pose.translation() = translation;
  return pose;
}

/// A 1024x768 pinhole camera with square pixels and the principal point at the centre.
inline PinholeCamera TestCamera(double focal_px) {
  PinholeCamera camera;
  camera.fx = camera.fy = focal_px;
  camera.cx = 511.5;
  camera.cy = 383.5;
  camera.width = 1024;
  camera.height = 768;
  return camera;
}

}  // namespace testing_geometry
}  // namespace wide_baseline_stereo
