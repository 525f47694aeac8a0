#pragma once
// The planet's rotation as a gyro sees it: shared by the gyro prior (which removes it) and the
// terrain simulator (whose gyro measures it).

#include <Eigen/Core>

#include <cmath>

namespace wide_baseline_stereo {

/// The planet's rotation vector in a local east-north-up frame at `latitude_deg`, rad/s:
/// Omega (0, cos(latitude), sin(latitude)). Earth 15.041, Mars 14.62, Moon 0.549 deg/h.
inline Eigen::Vector3d PlanetRateEnu(double rate_deg_per_h, double latitude_deg) {
  const double rate = rate_deg_per_h / 3600.0 * M_PI / 180, latitude = latitude_deg * M_PI / 180;
  return Eigen::Vector3d(0.0, rate * std::cos(latitude), rate * std::sin(latitude));
}

}  // namespace wide_baseline_stereo
