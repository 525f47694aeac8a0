#pragma once
// Ceres cost of motion refinement, public so that tests can check it by hand and with
// ceres::GradientChecker.

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>

namespace wide_baseline_stereo {

/// Reprojection residual (px) in camera 1 of a feature seen at normalised coordinates
/// (x0, y0) in camera 0, with inverse depth rho in camera 0:
///   p1 ~ R (x0, y0, 1) + B rho t     (cam1_from_cam0 = [R | B t], |t| = 1, B fixed)
/// Multiplying the point by rho keeps the projection and lets rho = 0 (a point at infinity).
/// Parameters: rotation (angle-axis, 3), baseline direction (unit 3-vector), rho (1).
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& normalized0, const Eigen::Vector2d& observed1_px,
                   double fx, double fy, double cx, double cy, double baseline_m)
      : x0(normalized0), observed(observed1_px), fx(fx), fy(fy), cx(cx), cy(cy),
        baseline(baseline_m) {}

  template <typename T>
  bool operator()(const T* rotation, const T* direction, const T* inverse_depth, T* residual) const {
    const T ray[3] = {T(x0.x()), T(x0.y()), T(1.0)};
    T p[3];
    ceres::AngleAxisRotatePoint(rotation, ray, p);
    for (int k = 0; k < 3; ++k) p[k] += T(baseline) * inverse_depth[0] * direction[k];
    if (p[2] <= T(1e-9)) {  // behind camera 1: a large, smooth penalty instead of a pole
      residual[0] = T(1e4);
      residual[1] = T(1e4);
      return true;
    }
    const T error_x = T(fx) * p[0] / p[2] + T(cx) - T(observed.x());
    const T error_y = T(fy) * p[1] / p[2] + T(cy) - T(observed.y());
    residual[0] = T(whitening(0, 0)) * error_x + T(whitening(0, 1)) * error_y;
    residual[1] = T(whitening(1, 0)) * error_x + T(whitening(1, 1)) * error_y;
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& normalized0,
                                     const Eigen::Vector2d& observed1_px, double fx, double fy,
                                     double cx, double cy, double baseline_m) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3, 3, 1>(
        new ReprojectionCost(normalized0, observed1_px, fx, fy, cx, cy, baseline_m));
  }

  Eigen::Vector2d x0;
  Eigen::Vector2d observed;
  double fx, fy, cx, cy;
  double baseline;
  // The residual's 2x2 weighting (px to px): identity, or a match's anisotropic precision.
  Eigen::Matrix2d whitening = Eigen::Matrix2d::Identity();
};

/// Soft prior on a parameter block: (value - prior) * weight, for blocks of size N.
template <int N>
struct PriorCost {
  PriorCost(const double* prior_value, double residual_weight) : weight(residual_weight) {
    for (int k = 0; k < N; ++k) prior[k] = prior_value[k];
  }
  template <typename T>
  bool operator()(const T* value, T* residual) const {
    for (int k = 0; k < N; ++k) residual[k] = (value[k] - T(prior[k])) * T(weight);
    return true;
  }
  static ceres::CostFunction* Create(const double* prior_value, double residual_weight) {
    return new ceres::AutoDiffCostFunction<PriorCost, N, N>(new PriorCost(prior_value, residual_weight));
  }
  double prior[N];
  double weight;
};

}  // namespace wide_baseline_stereo
