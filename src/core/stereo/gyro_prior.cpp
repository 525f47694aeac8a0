#include "wide_baseline_stereo/stereo/gyro_prior.h"

#include <algorithm>
#include <cmath>

namespace wide_baseline_stereo {

std::vector<OptionField> GyroOptions::Fields() {
  return {{"enabled", &enabled},
          {"noise_deg_per_sqrt_s", &noise_deg_per_sqrt_s},
          {"bias_deg_per_s", &bias_deg_per_s},
          {"max_gap_s", &max_gap_s},
          {"history_s", &history_s}};
}

std::string GyroOptions::Check() const {
  if (!(noise_deg_per_sqrt_s >= 0 && bias_deg_per_s >= 0)) return "noise and bias must be >= 0";
  if (!(noise_deg_per_sqrt_s > 0 || bias_deg_per_s > 0)) {
    return "noise_deg_per_sqrt_s or bias_deg_per_s must be > 0: no gyro is exact";
  }
  if (!(max_gap_s > 0)) return "max_gap_s must be > 0";
  if (!(history_s > 0)) return "history_s must be > 0";
  return "";
}

double GyroOptions::RotationSigmaDeg(double seconds) const {
  const double t = std::abs(seconds);
  return std::sqrt(noise_deg_per_sqrt_s * noise_deg_per_sqrt_s * t +
                   std::pow(bias_deg_per_s * t, 2));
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

}  // namespace wide_baseline_stereo
