#include "wide_baseline_stereo/stereo/motion/gyro_prior.h"

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {

std::vector<OptionField> GyroOptions::Fields() {
  return {{"enabled", &enabled},
          {"noise_deg_per_sqrt_s", &noise_deg_per_sqrt_s},
          {"bias_deg_per_s", &bias_deg_per_s},
          {"max_gap_s", &max_gap_s},
          {"history_s", &history_s},
          {"planet_rate_deg_per_h", &planet_rate_deg_per_h},
          {"latitude_deg", &latitude_deg},
          {"odom_x_from_east_deg", &odom_x_from_east_deg},
          {"heading_std_deg", &heading_std_deg}};
}

std::string GyroOptions::Check() const {
  if (!(noise_deg_per_sqrt_s >= 0 && bias_deg_per_s >= 0)) return "noise and bias must be >= 0";
  if (!(noise_deg_per_sqrt_s > 0 || bias_deg_per_s > 0)) {
    return "noise_deg_per_sqrt_s or bias_deg_per_s must be > 0: no gyro is exact";
  }
  if (!(max_gap_s > 0)) return "max_gap_s must be > 0";
  if (!(history_s > 0)) return "history_s must be > 0";
  if (!(planet_rate_deg_per_h >= 0 && planet_rate_deg_per_h < 1000)) {
    return "planet_rate_deg_per_h must be in [0, 1000) (Earth 15.041, Mars 14.62)";
  }
  if (planet_rate_deg_per_h > 0 && !(latitude_deg >= -90 && latitude_deg <= 90)) {
    return "latitude_deg must be set, in [-90, 90] deg north, where planet_rate_deg_per_h > 0: the "
           "gyro measures the planet's rotation too (" + std::to_string(planet_rate_deg_per_h) +
           " deg/h) and it is taken out; planet_rate_deg_per_h 0 only if the IMU driver removes it";
  }
  if (!std::isfinite(odom_x_from_east_deg)) return "odom_x_from_east_deg must be finite";
  if (!(heading_std_deg >= 0 && heading_std_deg <= 180)) return "heading_std_deg must be in [0, 180]";
  return "";
}

double GyroOptions::RotationSigmaDeg(double seconds) const {
  const double t = std::abs(seconds);
  // The horizontal part of the planet's rate, placed with a heading heading_std_deg off, is
  // misplaced by that angle (small-angle: |delta w| = w_h sigma_heading).
  const double latitude = std::abs(latitude_deg) <= 90 ? latitude_deg * M_PI / 180 : 0.0;
  const double horizontal_deg = planet_rate_deg_per_h / 3600.0 * std::cos(latitude) * t;
  return std::sqrt(noise_deg_per_sqrt_s * noise_deg_per_sqrt_s * t + std::pow(bias_deg_per_s * t, 2) +
                   std::pow(horizontal_deg * heading_std_deg * M_PI / 180, 2));
}

Eigen::Vector3d GyroOptions::PlanetRateInOdom() const {
  if (!(planet_rate_deg_per_h > 0)) return Eigen::Vector3d::Zero();
  // odom = Rz(-odom_x_from_east) enu: a vector's odometry coordinates from its ENU ones.
  const Eigen::Matrix3d R_enu_odom =
      Eigen::AngleAxisd(odom_x_from_east_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return R_enu_odom.transpose() * PlanetRateEnu(planet_rate_deg_per_h, latitude_deg);
}

Eigen::Matrix3d RemovePlanetRotation(const Eigen::Matrix3d& R_imu0_imu1_inertial,
                                     const Eigen::Vector3d& planet_rate_in_imu0, double dt_s) {
  // C_surface_imu(t) = C_surface_inertial(t) C_inertial_imu(t), C_surface_inertial(t) =
  // exp(-[w]x t); w is the same vector in both frames (it is the axis), so
  // R_surface = C_s_imu0^T C_s_imu1 = exp(-[w_imu0]x dt) R_inertial.
  const Eigen::Vector3d angle = planet_rate_in_imu0 * dt_s;
  if (!(angle.norm() > 0)) return R_imu0_imu1_inertial;
  return Eigen::AngleAxisd(-angle.norm(), angle.normalized()).toRotationMatrix() * R_imu0_imu1_inertial;
}

std::string GyroHistory::Add(const GyroSample& sample) {
  if (!std::isfinite(sample.stamp_s) || !sample.angular_velocity.allFinite())
    return "a gyro sample is not finite";
  if (!samples_.empty() && sample.stamp_s <= samples_.back().stamp_s) {
    return "gyro time went backwards (" + std::to_string(sample.stamp_s) + " s after " +
           std::to_string(samples_.back().stamp_s) + " s)";
  }
  samples_.push_back(sample);
  while (!samples_.empty() && samples_.front().stamp_s < sample.stamp_s - options_.history_s)
    samples_.pop_front();
  return "";
}

std::string GyroHistory::Integrate(double t0_s, double t1_s, Eigen::Matrix3d* R_imu0_imu1) const {
  if (!(t1_s >= t0_s)) return "the pair's times are not in order";
  // The last sample holds its rate for up to max_gap_s: the gyro may lag the image a little.
  if (samples_.empty() || samples_.front().stamp_s > t0_s ||
      samples_.back().stamp_s + options_.max_gap_s < t1_s) {
    return "the gyro samples do not cover the pair";
  }
  // Sample k holds its rate until sample k + 1 (zero-order hold).
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  for (size_t k = 0; k < samples_.size(); ++k) {
    const double next = k + 1 < samples_.size() ? samples_[k + 1].stamp_s
                                                : samples_[k].stamp_s + options_.max_gap_s;
    const double begin = std::max(t0_s, samples_[k].stamp_s), end = std::min(t1_s, next);
    if (end <= begin) continue;
    if (k + 1 < samples_.size() && next - samples_[k].stamp_s > options_.max_gap_s) {
      return "a gap of " + std::to_string(next - samples_[k].stamp_s) + " s in the gyro samples";
    }
    const Eigen::Vector3d angle = samples_[k].angular_velocity * (end - begin);
    if (angle.norm() > 0)
      rotation = rotation * Eigen::AngleAxisd(angle.norm(), angle.normalized()).toRotationMatrix();
  }
  *R_imu0_imu1 = rotation;
  return "";
}

std::string GyroHistory::IntegrateOverSurface(double t0_s, double t1_s, const Eigen::Matrix3d& R_odom_imu0,
                                              Eigen::Matrix3d* R_imu0_imu1) const {
  Eigen::Matrix3d inertial;
  const std::string problem = Integrate(t0_s, t1_s, &inertial);
  if (!problem.empty()) return problem;
  if (!R_odom_imu0.allFinite()) return "the IMU's attitude at the earlier frame is not finite";
  *R_imu0_imu1 = RemovePlanetRotation(inertial, R_odom_imu0.transpose() * options_.PlanetRateInOdom(),
                                      t1_s - t0_s);
  return "";
}

std::string GyroHistory::PairPrior(double t0_s, double t1_s, const Eigen::Matrix3d& R_odom_cam0,
                                   const Eigen::Matrix3d& R_camera_imu, Eigen::Isometry3d* prior_T_cam0_cam1,
                                   double* sigma_deg) const {
  Eigen::Matrix3d R_imu0_imu1;
  const std::string problem = IntegrateOverSurface(t0_s, t1_s, R_odom_cam0 * R_camera_imu, &R_imu0_imu1);
  if (!problem.empty()) return problem;
  // Only the rotation: odometry still gives the baseline, and its direction in camera 0.
  prior_T_cam0_cam1->linear() = R_camera_imu * R_imu0_imu1 * R_camera_imu.transpose();
  *sigma_deg = options_.RotationSigmaDeg(t1_s - t0_s);
  return "";
}

}  // namespace wide_baseline_stereo
