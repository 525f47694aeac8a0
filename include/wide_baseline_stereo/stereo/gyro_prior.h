#pragma once
// An optional IMU for motion refinement: the gyro integrated between the two frames of a pair
// gives their relative rotation, and its uncertainty weights it as a prior in the bundle.
// Where the rover has a gyro, yaw (about the axis perpendicular to the baseline) no longer
// rests on the faint perspective of a narrow field of view alone.

#include "wide_baseline_stereo/options_io.h"

#include <Eigen/Geometry>

#include <deque>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct GyroOptions {
  bool enabled = false;                 // subscribe to `imu` and use it as the rotation prior
  double noise_deg_per_sqrt_s = 0.005;  // angle random walk of the gyro
  double bias_deg_per_s = 0.0005;       // residual bias after calibration (1.8 deg/h)
  double max_gap_s = 0.25;              // samples further apart leave a pair without the prior
  double history_s = 120.0;             // samples kept
  std::vector<OptionField> Fields();
  std::string Check() const;
  /// Standard deviation of the integrated rotation over `seconds`, per axis, deg:
  /// sqrt(noise^2 t + (bias t)^2).
  double RotationSigmaDeg(double seconds) const;
};

struct GyroSample {
  double stamp_s = 0;
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // rad/s in the IMU frame
};

/// Gyro samples in time order, integrated on demand.
class GyroHistory {
 public:
  explicit GyroHistory(const GyroOptions& options = GyroOptions()) : options_(options) {}
  /// "" or why the sample was refused (not finite, time going backwards); older samples are
  /// dropped beyond options.history_s.
  std::string Add(const GyroSample& sample);
  /// R_imu0_imu1: the IMU frame at t1 in the IMU frame at t0, the rate held constant between
  /// samples, the last one for up to max_gap_s. "" or why not (samples do not cover [t0, t1],
  /// or a gap > max_gap_s).
  std::string Integrate(double t0_s, double t1_s, Eigen::Matrix3d* R_imu0_imu1) const;
  void Clear() { samples_.clear(); }
  size_t size() const { return samples_.size(); }

 private:
  GyroOptions options_;
  std::deque<GyroSample> samples_;
};

}  // namespace wide_baseline_stereo
