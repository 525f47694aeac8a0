#pragma once
// An optional IMU for motion refinement: the gyro integrated between the two frames of a pair
// gives their relative rotation, and its uncertainty weights it as a prior in the bundle.
// Where the rover has a gyro, yaw (about the axis perpendicular to the baseline) no longer
// rests on the faint perspective of a narrow field of view alone.
//
// A gyro measures rotation against inertial space, and the planet turns under it: Earth by
// 15.041 deg/h (0.084 deg over a 20 s pair), Mars by 14.62 deg/h. That is ten to eighty times
// what a navigation-grade gyro drifts over the same time, so the planet's rate is taken out
// before the rotation becomes a prior. It needs the latitude and the IMU's attitude in a
// local-level frame (the odometry frame, east-north-up by REP-103, at the earlier frame).

#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/planet_rotation.h"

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
  // The planet's sidereal rotation, which the gyro measures too: Earth 15.041, Mars 14.62,
  // Moon 0.549 deg/h; 0 only where the IMU driver has removed it already.
  double planet_rate_deg_per_h = 15.041;
  double latitude_deg = kLatitudeNotSet;  // north positive; required when planet_rate_deg_per_h > 0
  double odom_x_from_east_deg = 0.0;      // odometry frame's x axis, CCW from east (REP-103 ENU: 0)
  double heading_std_deg = 2.0;           // odometry heading's sigma against the map frame: it
                                          // misplaces the planet rate's horizontal part
  static constexpr double kLatitudeNotSet = -999.0;

  std::vector<OptionField> Fields();
  std::string Check() const;
  /// Standard deviation of the integrated rotation over `seconds`, per axis, deg:
  /// sqrt(noise^2 t + (bias t)^2 + (Omega cos(latitude) t sigma_heading)^2); the last term is
  /// what an error of the attitude does to the planet's rate that is taken out.
  double RotationSigmaDeg(double seconds) const;
  /// The planet's rotation vector in the odometry frame, rad/s (zero with planet_rate 0).
  Eigen::Vector3d PlanetRateInOdom() const;
};

/// The rotation relative to the planet's surface from the gyro's inertial one over `dt_s`:
/// R_surface = exp(-[w_planet]x dt) R_inertial, with w_planet in the earlier frame (exact for a
/// constant planet rate, whatever the body does in between).
Eigen::Matrix3d RemovePlanetRotation(const Eigen::Matrix3d& R_imu0_imu1_inertial,
                                     const Eigen::Vector3d& planet_rate_in_imu0, double dt_s);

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
  /// As Integrate, relative to the planet's surface: the planet's rate (options) is removed,
  /// with `R_odom_imu0` the IMU's attitude in the odometry frame at t0.
  std::string IntegrateOverSurface(double t0_s, double t1_s, const Eigen::Matrix3d& R_odom_imu0,
                                   Eigen::Matrix3d* R_imu0_imu1) const;
  /// The pair's motion prior with the gyro's rotation: R_cam0_cam1 = R_camera_imu R_imu0_imu1
  /// R_camera_imu^T over the surface, with `prior_T_cam0_cam1`'s translation (odometry's) kept;
  /// `sigma_deg` its per-axis sigma (RotationSigmaDeg). `R_odom_cam0`: camera 0's attitude,
  /// `R_camera_imu`: the IMU's mounting. "" or why not (prior and sigma then untouched).
  std::string PairPrior(double t0_s, double t1_s, const Eigen::Matrix3d& R_odom_cam0,
                        const Eigen::Matrix3d& R_camera_imu, Eigen::Isometry3d* prior_T_cam0_cam1,
                        double* sigma_deg) const;
  void Clear() { samples_.clear(); }
  size_t size() const { return samples_.size(); }

 private:
  GyroOptions options_;
  std::deque<GyroSample> samples_;
};

}  // namespace wide_baseline_stereo
