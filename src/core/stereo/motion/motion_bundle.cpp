// RANSAC on the essential matrix and the Levenberg-Marquardt bundle over rotation, baseline
// direction and inverse depths (RefineFromMatches), and the motion's tangent space.
#include "wide_baseline_stereo/stereo/motion/motion_cost.h"
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <ceres/jet.h>
#include <ceres/loss_function.h>
#include <ceres/rotation.h>
#include <ceres/sphere_manifold.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace wide_baseline_stereo {
namespace {

double SecondsSince(const std::chrono::steady_clock::time_point& start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Eigen::Vector2d Normalized(const PinholeCamera& camera, const cv::Point2f& x) {
  return Eigen::Vector2d((x.x - camera.cx) / camera.fx, (x.y - camera.cy) / camera.fy);
}

// Inverse depth of a correspondence under cam1_from_cam0 = [R | b]: least squares on
// rho in  x1 ~ R x0 + rho b  (linear in rho after cross-multiplying with x1), not below
// `lowest`: a start clamped at zero would hold distant points against a wrong rotation.
double TriangulateInverseDepth(const Eigen::Matrix3d& R, const Eigen::Vector3d& b,
                               const Eigen::Vector2d& x0, const Eigen::Vector2d& x1, double lowest) {
  const Eigen::Vector3d r = R * Eigen::Vector3d(x0.x(), x0.y(), 1.0);
  // (r + rho b) x (x1, 1) = 0: two independent rows.
  const double a1 = b.x() - x1.x() * b.z(), c1 = r.x() - x1.x() * r.z();
  const double a2 = b.y() - x1.y() * b.z(), c2 = r.y() - x1.y() * r.z();
  const double denominator = a1 * a1 + a2 * a2;
  if (denominator < 1e-18) return 0.0;
  return std::max(lowest, -(a1 * c1 + a2 * c2) / denominator);
}

// The bundle's least squares: the motion's five tangent parameters (angle-axis, and the
// baseline direction on its sphere) and one inverse depth per match, bounded below. Each
// match's residual depends on its own depth alone, so Levenberg-Marquardt eliminates the depths
// in closed form (a Schur complement) and solves 5x5 per step, and the motion's covariance is
// the inverse of the same complement at the solution. The model is Ceres' for this problem:
// the same residuals and Jacobians (ReprojectionCost and PriorCost through ceres::Jet), the
// robust loss applied as Ceres' corrector does, the bounds by clamping, its trust-region
// updates and its function, gradient and parameter tolerances. Against ceres::Solve with
// DENSE_SCHUR it saves building the problem and the general Schur elimination: a dense bundle
// of 1000 matches took 0.026 s a call with Ceres and takes about 0.003 s.
struct BundleTerms {
  std::vector<ReprojectionCost> costs;
  std::vector<double> weights;                // ScaledLoss factors (1 unless weighted by std)
  const ceres::LossFunction* loss = nullptr;  // nullptr: squared error
  std::optional<PriorCost<3>> rotation_prior, direction_prior;
  double lowest_inverse_depth = 0;
};

struct BundleState {
  Eigen::Vector3d rotation, direction;
  std::vector<double> inverse_depths;
};

struct BundleSolveSummary {
  bool usable = false, converged = false;
  int iterations = 0;  // as Ceres counts them: the start, then each step but a final one
  std::string message;
};

// One linearisation: the corrected residuals and Jacobians (tangent space), and the normal
// equations' blocks.
struct BundleLinearisation {
  double cost = 0;
  std::vector<Eigen::Vector2d> residuals;
  std::vector<Eigen::Matrix<double, 2, 5>> motion_jacobians;
  std::vector<Eigen::Vector2d> depth_jacobians;
  Eigen::Matrix<double, 5, 5> motion_block = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> motion_gradient = Eigen::Matrix<double, 5, 1>::Zero();
  std::vector<double> depth_blocks, depth_gradients;
  std::vector<Eigen::Matrix<double, 5, 1>> cross_blocks;
  // The priors' residuals and Jacobians (rotation 3, direction 3), zero where off.
  Eigen::Matrix<double, 6, 1> prior_residuals = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 5> prior_jacobian = Eigen::Matrix<double, 6, 5>::Zero();
};

// rho(s) of the loss at s = |r|^2, with the match's weight.
void EvaluateLoss(const BundleTerms& terms, size_t i, double squared_norm, double rho[3]) {
  if (terms.loss != nullptr) {
    terms.loss->Evaluate(squared_norm, rho);
  } else {
    rho[0] = squared_norm;
    rho[1] = 1.0;
    rho[2] = 0.0;
  }
  for (int k = 0; k < 3; ++k) rho[k] *= terms.weights[i];
}

double BundleCost(const BundleTerms& terms, const BundleState& state) {
  double cost = 0;
  for (size_t i = 0; i < terms.costs.size(); ++i) {
    double residual[2], rho[3];
    terms.costs[i](state.rotation.data(), state.direction.data(), &state.inverse_depths[i],
                   residual);
    EvaluateLoss(terms, i, residual[0] * residual[0] + residual[1] * residual[1], rho);
    cost += 0.5 * rho[0];
  }
  double prior[3];
  if (terms.rotation_prior) {
    (*terms.rotation_prior)(state.rotation.data(), prior);
    cost += 0.5 * (prior[0] * prior[0] + prior[1] * prior[1] + prior[2] * prior[2]);
  }
  if (terms.direction_prior) {
    (*terms.direction_prior)(state.direction.data(), prior);
    cost += 0.5 * (prior[0] * prior[0] + prior[1] * prior[1] + prior[2] * prior[2]);
  }
  return cost;
}

// Ceres' corrector for match i at its raw residual r: a Jacobian J becomes
// sqrt(rho') (J - alpha / |r|^2 r r^T J) where rho'' > 0, else sqrt(rho') J (Cauchy, Huber, none).
struct Corrector {
  Corrector(const BundleTerms& terms, size_t i, const Eigen::Vector2d& residual) : r(residual) {
    squared_norm = r.squaredNorm();
    double rho[3];
    EvaluateLoss(terms, i, squared_norm, rho);
    rho0 = rho[0];
    sqrt_rho1 = std::sqrt(rho[1]);
    full = squared_norm > 0 && rho[2] > 0;
    if (full) {
      const double D = 1.0 + 2.0 * squared_norm * rho[2] / rho[1];
      alpha = 1.0 - std::sqrt(D);
      alpha_sq_norm = alpha / squared_norm;
    }
  }
  template <typename Derived>
  Eigen::Matrix<double, 2, Derived::ColsAtCompileTime> Jacobian(const Eigen::MatrixBase<Derived>& J) const {
    if (!full) return sqrt_rho1 * J;
    return sqrt_rho1 * (J - alpha_sq_norm * r * (r.transpose() * J));
  }
  Eigen::Vector2d Residual() const {
    return full ? Eigen::Vector2d(r * (sqrt_rho1 / (1.0 - alpha))) : Eigen::Vector2d(r * sqrt_rho1);
  }

  Eigen::Vector2d r;
  double squared_norm = 0, rho0 = 0, sqrt_rho1 = 1, alpha = 0, alpha_sq_norm = 0;
  bool full = false;
};

BundleLinearisation Linearise(const BundleTerms& terms, const BundleState& state) {
  using Jet = ceres::Jet<double, 7>;
  const size_t n = terms.costs.size();
  BundleLinearisation l;
  l.residuals.resize(n);
  l.motion_jacobians.resize(n);
  l.depth_jacobians.resize(n);
  l.depth_blocks.resize(n);
  l.depth_gradients.resize(n);
  l.cross_blocks.resize(n);
  // The direction's tangent basis (3 x 2, row-major as Ceres gives it).
  Eigen::Matrix<double, 3, 2, Eigen::RowMajor> tangent;
  ceres::SphereManifold<3>().PlusJacobian(state.direction.data(), tangent.data());
  Jet rotation[3], direction[3], depth[1], residual[2];
  for (int k = 0; k < 3; ++k) {
    rotation[k] = Jet(state.rotation[k], k);
    direction[k] = Jet(state.direction[k], 3 + k);
  }
  for (size_t i = 0; i < n; ++i) {
    depth[0] = Jet(state.inverse_depths[i], 6);
    terms.costs[i](rotation, direction, depth, residual);
    Eigen::Vector2d r(residual[0].a, residual[1].a);
    Eigen::Matrix<double, 2, 5> motion;
    Eigen::Vector2d along_depth;
    for (int row = 0; row < 2; ++row) {
      const Eigen::Matrix<double, 7, 1>& v = residual[row].v;
      motion.block<1, 3>(row, 0) = v.head<3>().transpose();
      motion.block<1, 2>(row, 3) = v.segment<3>(3).transpose() * tangent;
      along_depth[row] = v[6];
    }
    const Corrector corrector(terms, i, r);
    l.cost += 0.5 * corrector.rho0;
    motion = corrector.Jacobian(motion);
    along_depth = corrector.Jacobian(along_depth);
    r = corrector.Residual();
    l.residuals[i] = r;
    l.motion_jacobians[i] = motion;
    l.depth_jacobians[i] = along_depth;
    l.motion_block.noalias() += motion.transpose() * motion;
    l.motion_gradient.noalias() += motion.transpose() * r;
    l.depth_blocks[i] = along_depth.squaredNorm();
    l.depth_gradients[i] = along_depth.dot(r);
    l.cross_blocks[i].noalias() = motion.transpose() * along_depth;
  }
  double prior[3];
  if (terms.rotation_prior) {
    (*terms.rotation_prior)(state.rotation.data(), prior);
    const double w = terms.rotation_prior->weight;
    for (int k = 0; k < 3; ++k) {
      l.prior_residuals[k] = prior[k];
      l.prior_jacobian(k, k) = w;
    }
  }
  if (terms.direction_prior) {
    (*terms.direction_prior)(state.direction.data(), prior);
    const double w = terms.direction_prior->weight;
    for (int k = 0; k < 3; ++k) l.prior_residuals[3 + k] = prior[k];
    l.prior_jacobian.block<3, 2>(3, 3) = w * tangent;
  }
  l.cost += 0.5 * l.prior_residuals.squaredNorm();
  l.motion_block.noalias() += l.prior_jacobian.transpose() * l.prior_jacobian;
  l.motion_gradient.noalias() += l.prior_jacobian.transpose() * l.prior_residuals;
  return l;
}

// The state moved by (motion step, depth steps), the depths clamped to their bound.
BundleState Moved(const BundleTerms& terms, const BundleState& state,
                  const Eigen::Matrix<double, 5, 1>& motion_step,
                  const std::vector<double>& depth_steps) {
  BundleState moved = state;
  moved.rotation += motion_step.head<3>();
  ceres::SphereManifold<3>().Plus(state.direction.data(), motion_step.tail<2>().data(),
                                  moved.direction.data());
  for (size_t i = 0; i < depth_steps.size(); ++i) {
    moved.inverse_depths[i] =
        std::max(terms.lowest_inverse_depth, state.inverse_depths[i] + depth_steps[i]);
  }
  return moved;
}

double SquaredDistance(const BundleState& a, const BundleState& b) {
  double sum = (a.rotation - b.rotation).squaredNorm() + (a.direction - b.direction).squaredNorm();
  for (size_t i = 0; i < a.inverse_depths.size(); ++i) {
    const double d = a.inverse_depths[i] - b.inverse_depths[i];
    sum += d * d;
  }
  return sum;
}

double SquaredNorm(const BundleState& a) {
  double sum = a.rotation.squaredNorm() + a.direction.squaredNorm();
  for (double rho : a.inverse_depths) sum += rho * rho;
  return sum;
}

// Ceres' gradient test: the largest change of x - Plus(x, -gradient), with the bounds.
double ProjectedGradientMaxNorm(const BundleTerms& terms, const BundleState& state,
                                const BundleLinearisation& l) {
  std::vector<double> depth_steps(l.depth_gradients.size());
  for (size_t i = 0; i < depth_steps.size(); ++i) depth_steps[i] = -l.depth_gradients[i];
  const BundleState moved = Moved(terms, state, -l.motion_gradient, depth_steps);
  double most = std::max((state.rotation - moved.rotation).lpNorm<Eigen::Infinity>(),
                         (state.direction - moved.direction).lpNorm<Eigen::Infinity>());
  for (size_t i = 0; i < depth_steps.size(); ++i) {
    most = std::max(most, std::abs(state.inverse_depths[i] - moved.inverse_depths[i]));
  }
  return most;
}

// The motion's block of (J^T J)^-1 (tangent space), or false where the problem is singular.
bool MotionCovariance(const BundleLinearisation& l, Eigen::Matrix<double, 5, 5>* covariance) {
  Eigen::Matrix<double, 5, 5> complement = l.motion_block;
  double largest_depth_block = 0;
  for (double c : l.depth_blocks) largest_depth_block = std::max(largest_depth_block, c);
  for (size_t i = 0; i < l.depth_blocks.size(); ++i) {
    // A depth the residuals do not see leaves J^T J singular (Ceres' QR refuses it too).
    if (!(l.depth_blocks[i] > 1e-14 * largest_depth_block)) return false;
    complement.noalias() -= l.cross_blocks[i] * l.cross_blocks[i].transpose() / l.depth_blocks[i];
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> eigen(complement);
  const Eigen::Matrix<double, 5, 1> values = eigen.eigenvalues();
  if (!(values[0] > 1e-14 * values[4])) return false;
  *covariance =
      eigen.eigenvectors() * values.cwiseInverse().asDiagonal() * eigen.eigenvectors().transpose();
  return covariance->allFinite();
}

// How the motion's five parameters move per px of a vertical offset that every match in camera
// 1 shares: the Gauss-Newton step that offset asks for at the solution, the depths eliminated
// (S^-1 sum J_i^T d_i - C_i j_i^T d_i / D_i, d_i the corrected residual's response to it).
// `inverse_complement` is MotionCovariance's S^-1 at the same linearisation.
Eigen::Matrix<double, 5, 1> CommonVerticalSensitivity(const BundleTerms& terms, const BundleState& state,
                                                      const BundleLinearisation& l,
                                                      const Eigen::Matrix<double, 5, 5>& inverse_complement) {
  Eigen::Matrix<double, 5, 1> reduced = Eigen::Matrix<double, 5, 1>::Zero();
  for (size_t i = 0; i < terms.costs.size(); ++i) {
    double raw[2];
    terms.costs[i](state.rotation.data(), state.direction.data(), &state.inverse_depths[i], raw);
    // The residual W (projection - observed) moves by -W e_y, corrected as Linearise corrects.
    const Corrector corrector(terms, i, Eigen::Vector2d(raw[0], raw[1]));
    const Eigen::Vector2d response = corrector.Jacobian(Eigen::Vector2d(-terms.costs[i].whitening.col(1)));
    reduced.noalias() += l.motion_jacobians[i].transpose() * response;
    if (l.depth_blocks[i] > 0)
      reduced.noalias() -= l.cross_blocks[i] * (l.depth_jacobians[i].dot(response) / l.depth_blocks[i]);
  }
  return inverse_complement * reduced;
}

BundleSolveSummary SolveBundle(const BundleTerms& terms, int max_iterations, BundleState* state,
                               BundleLinearisation* final_linearisation) {
  // Ceres' defaults for Levenberg-Marquardt, and the tolerances this bundle used with it.
  constexpr double kFunctionTolerance = 1e-8, kGradientTolerance = 1e-10,
                   kParameterTolerance = 1e-8, kMinRelativeDecrease = 1e-3, kMinDiagonal = 1e-6,
                   kMaxDiagonal = 1e32, kMaxRadius = 1e16, kMinRadius = 1e-32;
  BundleSolveSummary summary;
  double radius = 1e4, decrease_factor = 2.0;
  BundleLinearisation l = Linearise(terms, *state);
  summary.iterations = 1;
  if (!std::isfinite(l.cost)) {
    summary.message = "the cost at the start is not finite";
    return summary;
  }
  summary.usable = true;
  auto finish = [&](bool converged, const std::string& message) {
    summary.converged = converged;
    summary.message = message;
    *final_linearisation = std::move(l);
    return summary;
  };
  if (ProjectedGradientMaxNorm(terms, *state, l) <= kGradientTolerance) {
    return finish(true, "gradient tolerance reached");
  }
  const size_t n = terms.costs.size();
  std::vector<double> depth_steps(n), damped_depth(n);
  // Ceres' Jacobi scaling, fixed at the start: its Levenberg-Marquardt diagonal is that of the
  // scaled J^T J, clamped, so unscaled it is diag(J^T J) but where the clamp acts.
  Eigen::Matrix<double, 5, 1> motion_scale;
  for (int k = 0; k < 5; ++k) motion_scale[k] = 1.0 / (1.0 + std::sqrt(l.motion_block(k, k)));
  std::vector<double> depth_scale(n);
  for (size_t i = 0; i < n; ++i) depth_scale[i] = 1.0 / (1.0 + std::sqrt(l.depth_blocks[i]));
  auto damping = [&](double diagonal, double scale) {
    return std::clamp(scale * scale * diagonal, kMinDiagonal, kMaxDiagonal) /
           (scale * scale * radius);
  };
  // As Ceres' trust-region loop: a step that meets the parameter or the function tolerance ends
  // the solve unapplied and uncounted; every other step is counted, and the iteration limit,
  // the gradient test (after an accepted step) and the smallest radius are checked after it.
  for (int iteration = 1;; ++iteration) {
    // (J^T J + D / radius) step = -J^T r, the depths eliminated.
    Eigen::Matrix<double, 5, 5> reduced = l.motion_block;
    Eigen::Matrix<double, 5, 1> reduced_gradient = l.motion_gradient;
    for (int k = 0; k < 5; ++k) reduced(k, k) += damping(l.motion_block(k, k), motion_scale[k]);
    for (size_t i = 0; i < n; ++i) {
      damped_depth[i] = l.depth_blocks[i] + damping(l.depth_blocks[i], depth_scale[i]);
      reduced.noalias() -= l.cross_blocks[i] * l.cross_blocks[i].transpose() / damped_depth[i];
      reduced_gradient.noalias() -= l.cross_blocks[i] * (l.depth_gradients[i] / damped_depth[i]);
    }
    const Eigen::Matrix<double, 5, 1> motion_step = reduced.ldlt().solve(-reduced_gradient);
    bool valid = motion_step.allFinite();
    // The linear model's cost change, undamped: -(r^T J step + |J step|^2 / 2).
    double model_change = 0;
    for (size_t i = 0; valid && i < n; ++i) {
      depth_steps[i] =
          -(l.depth_gradients[i] + l.cross_blocks[i].dot(motion_step)) / damped_depth[i];
      const Eigen::Vector2d change =
          l.motion_jacobians[i] * motion_step + l.depth_jacobians[i] * depth_steps[i];
      model_change -= l.residuals[i].dot(change) + 0.5 * change.squaredNorm();
    }
    const Eigen::Matrix<double, 6, 1> prior_change = l.prior_jacobian * motion_step;
    model_change -= l.prior_residuals.dot(prior_change) + 0.5 * prior_change.squaredNorm();
    valid = valid && std::isfinite(model_change) && model_change > 0;
    bool accepted = false;
    if (valid) {
      const BundleState candidate = Moved(terms, *state, motion_step, depth_steps);
      const double step_norm = std::sqrt(SquaredDistance(candidate, *state));
      if (step_norm <=
          kParameterTolerance * (std::sqrt(SquaredNorm(*state)) + kParameterTolerance)) {
        return finish(true, "parameter tolerance reached");
      }
      double candidate_cost = BundleCost(terms, candidate);
      if (!std::isfinite(candidate_cost)) candidate_cost = std::numeric_limits<double>::max();
      if (std::abs(l.cost - candidate_cost) <= kFunctionTolerance * l.cost) {
        return finish(true, "function tolerance reached");
      }
      const double relative_decrease = (l.cost - candidate_cost) / model_change;
      if (relative_decrease > kMinRelativeDecrease) {
        accepted = true;
        *state = candidate;
        l = Linearise(terms, *state);
        radius = std::min(
            kMaxRadius,
            radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * relative_decrease - 1.0, 3)));
        decrease_factor = 2;
      }
    }
    if (!accepted) {
      radius /= decrease_factor;
      decrease_factor *= 2;
    }
    summary.iterations = iteration + 1;
    if (iteration >= max_iterations) return finish(false, "maximum number of iterations reached");
    if (accepted && ProjectedGradientMaxNorm(terms, *state, l) <= kGradientTolerance) {
      return finish(true, "gradient tolerance reached");
    }
    if (radius <= kMinRadius) return finish(true, "the trust region shrank below its minimum");
  }
}

}  // namespace

namespace {

// The bundle's parameters of a motion: cam1_from_cam0's angle-axis and its unit translation.
void BundleParameters(const Eigen::Isometry3d& T_cam0_cam1, double* axis_angle, double* unit) {
  const Eigen::Isometry3d cam1_from_cam0 = T_cam0_cam1.inverse();
  const Eigen::AngleAxisd angle_axis(cam1_from_cam0.rotation());
  Eigen::Map<Eigen::Vector3d> rotation_vector(axis_angle), direction_vector(unit);
  rotation_vector = angle_axis.angle() * angle_axis.axis();
  direction_vector = cam1_from_cam0.translation().normalized();
}

}  // namespace

Eigen::Isometry3d PerturbMotion(const Eigen::Isometry3d& T_cam0_cam1,
                                const Eigen::Matrix<double, 5, 1>& delta) {
  Eigen::Vector3d rotation, direction;
  BundleParameters(T_cam0_cam1, rotation.data(), direction.data());
  rotation += delta.head<3>();
  const double length = T_cam0_cam1.translation().norm();
  Eigen::Vector3d moved;
  ceres::SphereManifold<3>().Plus(direction.data(), delta.tail<2>().data(), moved.data());
  Eigen::Isometry3d perturbed = Eigen::Isometry3d::Identity();
  const double angle = rotation.norm();
  perturbed.linear() = angle > 0 ? Eigen::AngleAxisd(angle, rotation / angle).toRotationMatrix()
                                 : Eigen::Matrix3d::Identity();
  perturbed.translation() = length * moved.normalized();
  return perturbed.inverse();
}

namespace {

// The matches RANSAC on the essential matrix keeps; false where it finds no matrix.
bool EssentialInliers(const std::vector<Match>& matches, const PinholeCamera& camera,
                      const RansacOptions& options, std::vector<Match>* inliers) {
  std::vector<cv::Point2f> p0, p1;
  for (const Match& m : matches) {
    p0.push_back(m.position0);
    p1.push_back(m.position1);
  }
  cv::Mat K;
  cv::eigen2cv(camera.K(), K);
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(p0, p1, K, cv::RANSAC, options.confidence, options.threshold_px, mask);
  if (E.empty() || mask.empty()) return false;
  inliers->clear();
  for (size_t i = 0; i < matches.size(); ++i) {
    if (mask.at<uint8_t>(static_cast<int>(i))) inliers->push_back(matches[i]);
  }
  return true;
}

// A match's weight in the bundle: its ScaledLoss factor, (match_sigma / position std)^2 or 1
// where matches are not weighted, and its residual's 2x2 weighting, the identity unless shape
// weighting is on and the match has a covariance: then the smaller std (floored at
// min_position_std_px) over each axis's, 1 along the well-placed axis, and the std in the
// factor is the smaller one.
struct MatchWeighting {
  double weight = 1.0;
  Eigen::Matrix2d whitening = Eigen::Matrix2d::Identity();
};

MatchWeighting WeightingOf(const Match& match, const BundleOptions& bundle) {
  MatchWeighting weighting;
  double std_px = match.position_std;
  Eigen::Matrix2d covariance;
  covariance << match.covariance_xx, match.covariance_xy, match.covariance_xy, match.covariance_yy;
  if (bundle.weight_by_position_shape && covariance(0, 0) > 0 && covariance(1, 1) > 0 && covariance.allFinite()) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(covariance);
    if (solver.info() == Eigen::Success) {
      Eigen::Vector2d stds;  // eigenvalues ascending
      for (int k = 0; k < 2; ++k)
        stds[k] = std::max(std::sqrt(std::max(solver.eigenvalues()[k], 0.0)), bundle.min_position_std_px);
      const Eigen::Vector2d gains(1.0, stds[0] / stds[1]);
      weighting.whitening = solver.eigenvectors() * gains.asDiagonal() * solver.eigenvectors().transpose();
      std_px = stds[0];
    }
  }
  if (bundle.weight_by_position_std && match.position_std > 0) {
    const double ratio = bundle.match_sigma_px / std::max<double>(std_px, bundle.min_position_std_px);
    weighting.weight = ratio * ratio;
  }
  return weighting;
}

// One pass's reprojection terms at the motion (rotation, direction): each match's cost and
// weight, and its inverse depth triangulated as the start.
void AddMatchTerms(const std::vector<Match>& matches, const PinholeCamera& camera, double baseline,
                   const double rotation[3], const double direction[3], const BundleOptions& bundle,
                   BundleTerms* terms, std::vector<double>* inverse_depths) {
  double column_major[9];
  ceres::AngleAxisToRotationMatrix(rotation, column_major);
  const Eigen::Matrix3d R = Eigen::Map<Eigen::Matrix3d>(column_major);
  const Eigen::Vector3d b = baseline * Eigen::Map<const Eigen::Vector3d>(direction);
  inverse_depths->resize(matches.size());
  terms->costs.reserve(matches.size());
  terms->weights.reserve(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    const Eigen::Vector2d x0 = Normalized(camera, matches[i].position0);
    const Eigen::Vector2d x1 = Normalized(camera, matches[i].position1);
    (*inverse_depths)[i] = TriangulateInverseDepth(R, b, x0, x1, terms->lowest_inverse_depth);
    terms->costs.emplace_back(x0, Eigen::Vector2d(matches[i].position1.x, matches[i].position1.y), camera.fx,
                              camera.fy, camera.cx, camera.cy, baseline);
    const MatchWeighting weighting = WeightingOf(matches[i], bundle);
    terms->costs.back().whitening = weighting.whitening;
    terms->weights.push_back(weighting.weight);
  }
}

// Each match's reprojection residual, px, at the solution.
std::vector<double> ResidualNorms(const BundleTerms& terms, const double rotation[3], const double direction[3],
                                  const std::vector<double>& inverse_depths) {
  std::vector<double> norms(terms.costs.size());
  for (size_t i = 0; i < norms.size(); ++i) {
    double residual[2];
    terms.costs[i](rotation, direction, &inverse_depths[i], residual);
    norms[i] = std::hypot(residual[0], residual[1]);
  }
  return norms;
}

// T_cam0_cam1 from the bundle's parameters: cam1_from_cam0 = [R(rotation) | B direction].
Eigen::Isometry3d MotionOf(const double rotation[3], const double direction[3], double baseline) {
  Eigen::Isometry3d cam1_from_cam0 = Eigen::Isometry3d::Identity();
  double column_major[9];
  ceres::AngleAxisToRotationMatrix(rotation, column_major);
  cam1_from_cam0.linear() = Eigen::Map<Eigen::Matrix3d>(column_major);
  cam1_from_cam0.translation() = baseline * Eigen::Map<const Eigen::Vector3d>(direction).normalized();
  return cam1_from_cam0.inverse();
}

}  // namespace

MotionResult RefineFromMatches(const std::vector<Match>& input, const PinholeCamera& camera,
                               const Eigen::Isometry3d& prior_T_cam0_cam1,
                               const MotionOptions& options, const Eigen::Isometry3d* start_T_cam0_cam1) {
  MotionResult result;
  MotionDiagnostics& d = result.diagnostics;
  const double baseline = prior_T_cam0_cam1.translation().norm();
  if (!(baseline > 1e-6)) {
    d.failure = "zero baseline in the prior: the motion's scale is unknown";
    return result;
  }
  if (static_cast<int>(input.size()) < options.min_matches) {
    d.failure = "too few matches (" + std::to_string(input.size()) + " < " +
                std::to_string(options.min_matches) + ")";
    return result;
  }

  // RANSAC on the essential matrix removes gross outliers before the iterative step.
  auto start = std::chrono::steady_clock::now();
  std::vector<Match> matches = input;
  if (options.ransac.enabled && !EssentialInliers(input, camera, options.ransac, &matches)) {
    d.failure = "RANSAC found no essential matrix";
    return result;
  }
  d.ransac_inliers = static_cast<int>(matches.size());
  d.seconds_ransac = SecondsSince(start);
  if (d.ransac_inliers < options.min_matches) {
    d.failure = "too few RANSAC inliers (" + std::to_string(d.ransac_inliers) + ")";
    return result;
  }

  // Levenberg-Marquardt from the start (the prior unless given): cam1_from_cam0 = [R | B t].
  start = std::chrono::steady_clock::now();
  double prior_axis_angle[3], prior_direction[3], rotation[3], direction[3];
  BundleParameters(prior_T_cam0_cam1, prior_axis_angle, prior_direction);
  BundleParameters(start_T_cam0_cam1 ? *start_T_cam0_cam1 : prior_T_cam0_cam1, rotation, direction);
  // rho = d / (f B): the lowest inverse depth the bound allows.
  const double lowest_inverse_depth =
      -options.bundle.max_negative_disparity_px / (std::max(camera.fx, camera.fy) * baseline);

  // The residual of unit weight, px, times covariance_scale: what the covariance is scaled by,
  // so the priors are weighted in the same unit. Pass 0 assumes match_sigma_px; each later pass
  // uses the one before's (a prior weighted against an assumed 0.5 px while the matches fit to
  // 0.05 px counted 100 times too much, and its sigma came out 10 times too small).
  double unit_residual_px = options.bundle.match_sigma_px;
  for (int pass = 0; pass < 3; ++pass) {
    // Pass 0 on the RANSAC inliers; pass 1 on those within inlier_threshold_px; pass 2 on those
    // within 6 x the median residual, which removes false matches that lie near their
    // epipolar line (a free depth absorbs the along-line part of their error).
    BundleTerms terms;
    BundleState state;
    state.rotation = Eigen::Map<const Eigen::Vector3d>(rotation);
    state.direction = Eigen::Map<const Eigen::Vector3d>(direction);
    std::vector<double>& inverse_depths = state.inverse_depths;
    std::unique_ptr<ceres::LossFunction> loss;
    if (options.bundle.loss == "cauchy")
      loss = std::make_unique<ceres::CauchyLoss>(options.bundle.loss_scale_px);
    if (options.bundle.loss == "huber")
      loss = std::make_unique<ceres::HuberLoss>(options.bundle.loss_scale_px);
    terms.loss = loss.get();
    terms.lowest_inverse_depth = lowest_inverse_depth;
    AddMatchTerms(matches, camera, baseline, rotation, direction, options.bundle, &terms, &inverse_depths);
    // Prior residual (value - prior) / sigma, in units of the residual of unit weight.
    const double degree = M_PI / 180.0;
    if (options.bundle.prior_rotation_sigma_deg > 0) {
      terms.rotation_prior.emplace(prior_axis_angle,
                                   unit_residual_px / (options.bundle.prior_rotation_sigma_deg * degree));
    }
    const double direction_sigma_deg = options.bundle.PriorDirectionSigmaDeg(baseline);
    if (direction_sigma_deg > 0) {
      terms.direction_prior.emplace(prior_direction, unit_residual_px / (direction_sigma_deg * degree));
    }
    // The tolerances are 100x tighter than Ceres' default cost tolerance: over 30 pairs of
    // mars_yard and crater the rotation error was no worse than at 1e-12 (0.0168 against
    // 0.0187 deg, 0.045 against 0.054 deg), the dense bundles took 35 % less time, and one crater
    // pair that did not converge in 50 iterations at 1e-12 converged.
    d.prior_unit_px = unit_residual_px;
    BundleLinearisation at_solution;
    const BundleSolveSummary summary =
        SolveBundle(terms, options.bundle.max_iterations, &state, &at_solution);
    d.iterations += summary.iterations;
    d.converged = summary.converged;
    if (!summary.usable) {
      d.failure = "Levenberg-Marquardt failed: " + summary.message;
      return result;
    }
    std::copy(state.rotation.data(), state.rotation.data() + 3, rotation);
    std::copy(state.direction.data(), state.direction.data() + 3, direction);
    // Inliers by residual.
    const std::vector<double> norms = ResidualNorms(terms, rotation, direction, inverse_depths);
    double threshold = options.bundle.inlier_threshold_px;
    if (pass >= 1) {
      std::vector<double> sorted = norms;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      threshold = std::min(threshold, std::max(1e-4, 6.0 * sorted[sorted.size() / 2]));
    }
    // The residual of unit weight. With sandwich_unit_residual, as the robust loss leaves it:
    // with w the loss's weight rho'(r^2), sum(weight w^2 r^2) / sum(w), the sandwich covariance's
    // scale of (J^T W J)^-1; else (w = 1) sum(weight r^2) / n. The priors are weighed in this
    // unit: with the plain one a loss that acts shrinks the matches' information and not the
    // priors' (a MEMS gyro's pairs 0.009 -> 0.015 deg under the tracked bundle's Cauchy scale).
    std::vector<Match> kept;
    double squares = 0.0, weighted_squares = 0.0, loss_weights = 0.0;
    for (size_t i = 0; i < matches.size(); ++i) {
      if (norms[i] <= threshold) {
        kept.push_back(matches[i]);
        const double squared_norm = norms[i] * norms[i];
        double rho[3] = {squared_norm, 1.0, 0.0};
        if (terms.loss != nullptr && options.bundle.sandwich_unit_residual) terms.loss->Evaluate(squared_norm, rho);
        squares += squared_norm;
        weighted_squares += terms.weights[i] * rho[1] * rho[1] * squared_norm;
        loss_weights += rho[1];
      }
    }
    d.bundle_inliers = static_cast<int>(kept.size());
    d.rms_residual_px = kept.empty() ? 0.0 : std::sqrt(squares / kept.size());
    if (!kept.empty() && loss_weights > 0) {
      unit_residual_px = std::max(1e-6, std::sqrt(weighted_squares / loss_weights)) * options.bundle.covariance_scale;
    }
    if (d.bundle_inliers < options.min_matches) {
      d.failure = "too few inliers after Levenberg-Marquardt (" + std::to_string(kept.size()) + ")";
      return result;
    }
    if (pass == 2 || (pass >= 1 && kept.size() == matches.size())) {
      // Covariance of rotation (3) and direction (2, tangent space), scaled by the residual
      // variance because the residuals are in px, not whitened.
      Eigen::Matrix<double, 5, 5> motion_covariance;
      result.diagnostics.covariance_valid = MotionCovariance(at_solution, &motion_covariance);
      result.covariance.setConstant(std::numeric_limits<double>::quiet_NaN());
      if (result.diagnostics.covariance_valid) {
        // The variance of a residual of unit weight (all of them, unweighted).
        result.covariance = motion_covariance * unit_residual_px * unit_residual_px;
        if (options.bundle.common_vertical_std_px > 0) {
          const Eigen::Matrix<double, 5, 1> per_px =
              CommonVerticalSensitivity(terms, state, at_solution, motion_covariance);
          const double variance = options.bundle.common_vertical_std_px * options.bundle.common_vertical_std_px;
          result.covariance.noalias() += variance * per_px * per_px.transpose();
        }
        // Rows and columns 3-4 are the direction's tangent space.
        result.covariance.middleRows<2>(3) *= options.bundle.direction_covariance_scale;
        result.covariance.middleCols<2>(3) *= options.bundle.direction_covariance_scale;
      }
      matches.swap(kept);
      break;
    }
    matches.swap(kept);
  }
  d.seconds_bundle = SecondsSince(start);
  if (options.bundle.require_convergence && !d.converged) {
    d.failure = "Levenberg-Marquardt did not converge in " + std::to_string(options.bundle.max_iterations) +
                " iterations (bundle.require_convergence)";
    return result;
  }
  if (options.bundle.require_convergence && !d.covariance_valid) {
    d.failure = "the motion's covariance could not be computed (bundle.require_convergence)";
    return result;
  }

  result.T_cam0_cam1 = MotionOf(rotation, direction, baseline);
  result.matches = matches;
  result.ok = true;
  return result;
}

}  // namespace wide_baseline_stereo
