// The motion's covariance carried to the rectified frame: it lives with the motion, whose
// tangent space (PerturbMotion) it is stated in.
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

namespace wide_baseline_stereo {

Eigen::Matrix<double, 5, 5> RectifiedMotionCovariance(
    const Rectification& rectification, const Eigen::Isometry3d& T_cam0_cam1,
    const Eigen::Matrix<double, 5, 5>& covariance) {
  if (!covariance.allFinite()) return covariance;
  // Central differences: the map is smooth and a 1e-6 rad step is far inside its linear range.
  const double step = 1e-6;
  Eigen::Matrix<double, 5, 5> jacobian;
  for (int i = 0; i < 5; ++i) {
    Eigen::Matrix<double, 5, 1> delta = Eigen::Matrix<double, 5, 1>::Zero();
    delta(i) = step;
    jacobian.col(i) = (RectifiedMotionError(rectification, PerturbMotion(T_cam0_cam1, delta)) -
                       RectifiedMotionError(rectification, PerturbMotion(T_cam0_cam1, -delta))) /
                      (2 * step);
  }
  return jacobian * covariance * jacobian.transpose();
}

}  // namespace wide_baseline_stereo
