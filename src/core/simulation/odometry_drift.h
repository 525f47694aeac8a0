#pragma once
// The odometry drift model's state, shared by the simulator's planar dead reckoning
// (SimulateOdometry) and the 6-DoF one of real sequences (DriftingOdometry): one seeded noise
// source and the per-metre errors (internal to the simulation library).
#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <cmath>
#include <random>

namespace wide_baseline_stereo {

struct OdometryDrift {
  OdometryDrift(const OdometryOptions& options, uint64_t seed)
      : random(seed * 6364136223846793005ull + 1442695040888963407ull),
        scale(1.0 + options.drift_percent / 100.0),
        heading_rad_per_m(options.heading_drift_deg_per_m * (M_PI / 180.0)) {}
  double Noise() { return gaussian(random); }  // N(0, 1)

  std::mt19937_64 random;
  std::normal_distribution<double> gaussian{0.0, 1.0};
  double scale;              // reported / true step length
  double heading_rad_per_m;  // heading error per metre travelled
};

}  // namespace wide_baseline_stereo
