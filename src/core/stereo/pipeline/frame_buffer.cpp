#include "wide_baseline_stereo/stereo/pipeline/frame_buffer.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace wide_baseline_stereo {
namespace {

std::string Format(double value, int precision = 2) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(precision);
  out << value;
  return out.str();
}

double RotationAngleDeg(const Eigen::Matrix3d& rotation) {
  return Eigen::AngleAxisd(rotation).angle() * 180.0 / M_PI;
}

}  // namespace

std::vector<OptionField> FrameBufferOptions::Fields() {
  return {{"policy", &policy},
          {"min_baseline_m", &min_baseline_m},
          {"max_baseline_m", &max_baseline_m},
          {"target_distance_m", &target_distance_m},
          {"target_range_std_m", &target_range_std_m},
          {"disparity_std_px", &disparity_std_px},
          {"yaw_std_deg", &yaw_std_deg},
          {"measured_pairs", &measured_pairs},
          {"max_rotation_deg", &max_rotation_deg},
          {"min_predicted_overlap", &min_predicted_overlap},
          {"overlap_depth_m", &overlap_depth_m},
          {"keyframe_spacing_m", &keyframe_spacing_m},
          {"min_pair_spacing_m", &min_pair_spacing_m},
          {"max_frames", &max_frames},
          {"max_age_s", &max_age_s}};
}

std::string FrameBufferOptions::Check() const {
  if (policy != "fixed" && policy != "accuracy") {
    return "policy must be fixed or accuracy, not '" + policy + "'";
  }
  if (!(min_baseline_m > 0 && max_baseline_m > min_baseline_m)) {
    return "min_baseline_m and max_baseline_m must satisfy 0 < min < max";
  }
  if (!(target_distance_m > 0 && target_range_std_m > 0 && disparity_std_px > 0)) {
    return "target_distance_m, target_range_std_m and disparity_std_px must be > 0";
  }
  if (!(yaw_std_deg >= 0 && yaw_std_deg < 10)) return "yaw_std_deg must be in [0, 10)";
  if (measured_pairs < 0 || measured_pairs > 1000) return "measured_pairs must be in 0..1000";
  if (!(max_rotation_deg > 0 && max_rotation_deg <= 90)) return "max_rotation_deg must be in (0, 90]";
  if (!(min_predicted_overlap >= 0 && min_predicted_overlap < 1)) {
    return "min_predicted_overlap must be in [0, 1)";
  }
  if (!(overlap_depth_m > 0)) return "overlap_depth_m must be > 0";
  if (!(keyframe_spacing_m >= 0 && min_pair_spacing_m >= 0)) return "spacings must be >= 0";
  if (max_frames < 2 || max_frames > 10000) return "max_frames must be in 2..10000";
  if (!(max_age_s > 0)) return "max_age_s must be > 0";
  return "";
}

double PredictedRangeStdFraction(double distance_m, double baseline_m, double focal_px,
                                 double disparity_std_px, double yaw_std_rad, double baseline_std_m) {
  // Z = f B / d: dZ/Z = Z dd / (f B); a yaw error shifts every disparity by f dpsi, so
  // dZ/Z = Z dpsi / B; and a length error scales every range: dZ/Z = dB / B.
  const double matching = distance_m * disparity_std_px / (focal_px * baseline_m);
  const double yaw = distance_m * yaw_std_rad / baseline_m;
  const double length = baseline_std_m / baseline_m;
  return std::sqrt(matching * matching + yaw * yaw + length * length);
}

double RequiredBaselineM(const FrameBufferOptions& options, double focal_px, double disparity_std_px,
                         double yaw_std_deg, double baseline_std_fraction) {
  if (options.policy == "fixed") return options.min_baseline_m;
  const double wanted = options.target_range_std_m / options.target_distance_m;
  const double image = std::hypot(disparity_std_px / focal_px, yaw_std_deg * M_PI / 180);
  const double k = std::abs(baseline_std_fraction);
  const double room = k < wanted ? std::sqrt(wanted * wanted - k * k) : wanted;
  return options.target_distance_m * image / room;
}

double RequiredBaselineM(const FrameBufferOptions& options, double focal_px, double baseline_std_fraction) {
  return RequiredBaselineM(options, focal_px, options.disparity_std_px, options.yaw_std_deg,
                           baseline_std_fraction);
}

namespace {
double MedianOr(std::deque<double> values, double fallback) {
  if (values.empty()) return fallback;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}
}  // namespace

void FrameBuffer::RecordPairAccuracy(double yaw_std_deg, double disparity_std_px) {
  const size_t kept = static_cast<size_t>(std::max(0, options_.measured_pairs));
  auto record = [kept](std::deque<double>* values, double value) {
    if (!(std::isfinite(value) && value > 0)) return;
    values->push_back(value);
    while (values->size() > kept) values->pop_front();
  };
  record(&measured_yaw_std_deg_, yaw_std_deg);
  record(&measured_disparity_std_px_, disparity_std_px);
}

double FrameBuffer::YawStdDeg() const {
  return options_.measured_pairs > 0 ? MedianOr(measured_yaw_std_deg_, options_.yaw_std_deg) : options_.yaw_std_deg;
}

double FrameBuffer::DisparityStdPx() const {
  return options_.measured_pairs > 0 ? MedianOr(measured_disparity_std_px_, options_.disparity_std_px)
                                     : options_.disparity_std_px;
}

double FrameBuffer::RequiredBaselineNowM() const {
  return RequiredBaselineM(options_, camera_.fx, DisparityStdPx(), YawStdDeg(), baseline_std_fraction_);
}

double PredictedOverlap(const PinholeCamera& camera, const Eigen::Isometry3d& T_cam0_cam1, double depth_m) {
  const Eigen::Isometry3d T_cam1_cam0 = T_cam0_cam1.inverse();
  constexpr int kColumns = 16, kRows = 12;
  int inside = 0;
  for (int row = 0; row < kRows; ++row) {
    for (int column = 0; column < kColumns; ++column) {
      const double u = (column + 0.5) * camera.width / kColumns;
      const double v = (row + 0.5) * camera.height / kRows;
      const Eigen::Vector3d ray((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
      const Eigen::Vector3d in1 = T_cam1_cam0 * (ray * depth_m);
      if (in1.z() <= 0) continue;
      const double u1 = camera.fx * in1.x() / in1.z() + camera.cx;
      const double v1 = camera.fy * in1.y() / in1.z() + camera.cy;
      if (u1 >= 0 && u1 < camera.width && v1 >= 0 && v1 < camera.height) ++inside;
    }
  }
  return static_cast<double>(inside) / (kColumns * kRows);
}

FrameBuffer::FrameBuffer(const FrameBufferOptions& options, const PinholeCamera& camera,
                         double baseline_std_fraction)
    : options_(options), camera_(camera), baseline_std_fraction_(baseline_std_fraction) {}

void FrameBuffer::Clear() {
  frames_.clear();
  have_last_pair_ = false;
  newest_stamp_s_ = -1e300;
}

PairDecision FrameBuffer::Add(const BufferedFrame& frame) {
  PairDecision decision;
  auto say = [&decision](const std::string& key, const std::string& reason) {
    decision.reason_key = key;
    decision.reason = reason;
    return decision;
  };
  if (!frame.T_odom_camera.matrix().allFinite() || !std::isfinite(frame.stamp_s)) {
    return say("bad_pose", "the frame's pose or stamp is not finite: frame dropped");
  }
  if (frame.stamp_s == newest_stamp_s_) {
    return say("duplicate_stamp", "a frame with stamp " + Format(frame.stamp_s, 3) +
                                      " s was seen already: frame dropped");
  }
  std::string cleared;
  if (frame.stamp_s < newest_stamp_s_) {
    cleared = "time went backwards by " + Format(newest_stamp_s_ - frame.stamp_s, 3) +
              " s (bag loop or clock reset): buffer cleared; ";
    Clear();
  }
  newest_stamp_s_ = frame.stamp_s;
  while (!frames_.empty() && (frame.stamp_s - frames_.front().stamp_s > options_.max_age_s ||
                              static_cast<int>(frames_.size()) >= options_.max_frames)) {
    frames_.pop_front();
  }
  const Eigen::Vector3d position = frame.T_odom_camera.translation();
  const bool keep = frames_.empty() || (position - frames_.back().T_odom_camera.translation()).norm() >=
                                           options_.keyframe_spacing_m;
  const std::string waiting_key = cleared.empty() ? "" : "time_backwards";

  if (frames_.empty()) {
    frames_.push_back(frame);
    return say(cleared.empty() ? "first_frame" : "time_backwards", cleared + "first frame buffered");
  }
  const bool accuracy = options_.policy == "accuracy";
  const double required = RequiredBaselineNowM();
  const double wanted = options_.target_range_std_m / options_.target_distance_m;
  const double yaw_std_rad = YawStdDeg() * M_PI / 180, disparity_std = DisparityStdPx();
  if (have_last_pair_ && (position - last_pair_position_).norm() < options_.min_pair_spacing_m) {
    if (keep) frames_.push_back(frame);
    return say("pair_spacing", "moved " + Format((position - last_pair_position_).norm()) +
                                   " m since the last pair, less than min_pair_spacing_m");
  }
  // The narrowest eligible baseline that meets the requirement: most overlap, and appearance
  // changes least, for the accuracy asked. With the accuracy policy each candidate is judged by
  // its own predicted sigma_Z (its own sigma_B from the odometry where known).
  struct Candidate {
    const BufferedFrame* frame = nullptr;
    double baseline = 0, rotation = 0, overlap = 0, total = NAN, image = NAN;
    bool odometry_alone_exceeds = false;
  };
  Candidate best, widest_eligible;
  double widest = 0.0;
  std::string refusal_key = "baseline_short", refusal;
  for (const BufferedFrame& candidate : frames_) {
    const Eigen::Isometry3d T_cam0_cam1 = candidate.T_odom_camera.inverse() * frame.T_odom_camera;
    const double baseline = T_cam0_cam1.translation().norm();
    widest = std::max(widest, baseline);
    if (!accuracy && baseline < required) continue;
    if (!(baseline > 0)) continue;
    if (baseline > options_.max_baseline_m) {
      if (refusal.empty()) {
        refusal_key = "baseline_wide";
        refusal = "baseline " + Format(baseline) + " m exceeds max_baseline_m " + Format(options_.max_baseline_m);
      }
      continue;
    }
    const double rotation = RotationAngleDeg(T_cam0_cam1.rotation());
    if (rotation > options_.max_rotation_deg) {
      refusal_key = "rotation";
      refusal = "the views turn " + Format(rotation, 1) + " deg over a " + Format(baseline) +
                " m baseline, more than max_rotation_deg";
      continue;
    }
    const double overlap = PredictedOverlap(camera_, T_cam0_cam1, options_.overlap_depth_m);
    if (overlap < options_.min_predicted_overlap) {
      refusal_key = "overlap";
      refusal = "predicted overlap " + Format(overlap) + " at " + Format(options_.overlap_depth_m, 0) +
                " m is below min_predicted_overlap";
      continue;
    }
    Candidate entry{&candidate, baseline, rotation, overlap};
    if (accuracy) {
      double baseline_std = BaselineStdFromOdometry(position - candidate.T_odom_camera.translation(),
                                                    candidate.position_covariance, frame.position_covariance);
      if (!std::isfinite(baseline_std)) baseline_std = std::abs(baseline_std_fraction_) * baseline;
      entry.total = PredictedRangeStdFraction(options_.target_distance_m, baseline, camera_.fx, disparity_std,
                                              yaw_std_rad, baseline_std);
      entry.image = PredictedRangeStdFraction(options_.target_distance_m, baseline, camera_.fx, disparity_std,
                                              yaw_std_rad, 0.0);
      // A length error scales every range, whatever the baseline: where it alone exceeds the
      // target, no pair can meet it, and the image terms decide.
      entry.odometry_alone_exceeds = baseline_std / baseline >= wanted;
      const bool meets = entry.odometry_alone_exceeds ? entry.image <= wanted : entry.total <= wanted;
      if (widest_eligible.frame == nullptr || baseline > widest_eligible.baseline) widest_eligible = entry;
      if (!meets) {
        refusal_key = "baseline_short";
        refusal.clear();  // worded after the loop, from the widest eligible pair
        continue;
      }
    }
    if (best.frame == nullptr || baseline < best.baseline) best = entry;
  }
  // Once the rover has driven max_baseline_m past a buffered frame and nothing meets the target,
  // waiting may never help: no baseline up to max_baseline_m meets it, or the frames' spacing
  // steps over the narrow window between the baseline required and max_baseline_m, or those in
  // it are refused. The widest eligible pair is the best there is.
  bool unreachable_here = false;
  if (accuracy && best.frame == nullptr && widest_eligible.frame != nullptr && widest >= options_.max_baseline_m) {
    best = widest_eligible;
    unreachable_here = true;
  }
  if (accuracy && best.frame == nullptr && widest_eligible.frame != nullptr && refusal_key == "baseline_short") {
    refusal = "no pair meets sigma_Z " + Format(options_.target_range_std_m, 1) + " m at " +
              Format(options_.target_distance_m, 0) + " m yet: the widest eligible, " +
              Format(widest_eligible.baseline) + " m, predicts " +
              Format(widest_eligible.total * options_.target_distance_m, 1) + " m (needs about " + Format(required) +
              " m)";
  }
  if (best.frame != nullptr) {
    decision.formed = true;
    decision.earlier = *best.frame;
    decision.later = frame;
    decision.baseline_m = best.baseline;
    decision.rotation_deg = best.rotation;
    decision.predicted_overlap = best.overlap;
    decision.predicted_range_std_fraction = best.total;
    decision.predicted_image_range_std_fraction = best.image;
    if (unreachable_here) {
      decision.target_unreachable = true;
      decision.policy_note = "no eligible pair up to max_baseline_m " + Format(options_.max_baseline_m) +
                             " m meets the target (needs about " + Format(required) + " m): the widest, " +
                             Format(best.baseline) + " m, predicts " + Format(100 * best.total, 1) + " %";
    } else if (best.odometry_alone_exceeds) {
      decision.target_unreachable = true;
      decision.policy_note = "the odometry's baseline sigma alone exceeds the target of " +
                             Format(100 * wanted, 1) + " %: the pair meets it with the image terms (" +
                             Format(100 * best.image, 1) + " %), " + Format(100 * best.total, 1) + " % in all";
    }
    have_last_pair_ = true;
    last_pair_position_ = position;
    if (keep) frames_.push_back(frame);
    return say("formed", cleared + "pair over a " + Format(decision.baseline_m) + " m baseline" +
                             (accuracy ? ", predicted sigma_Z/Z " + Format(100 * best.total, 1) + " % at " +
                                             Format(options_.target_distance_m, 0) + " m"
                                       : ""));
  }
  if (keep) frames_.push_back(frame);
  if (refusal.empty()) {
    refusal = "widest baseline " + Format(widest) + " m is below the " + Format(required) + " m required";
  }
  return say(waiting_key.empty() ? refusal_key : waiting_key, cleared + refusal);
}

std::string PoseHistory::Add(double stamp_s, const Eigen::Isometry3d& pose,
                             const Eigen::Matrix3d& position_covariance) {
  if (!std::isfinite(stamp_s) || !pose.matrix().allFinite()) return "the odometry pose or stamp is not finite";
  const Eigen::Matrix3d R = pose.rotation();
  if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-3)) {
    return "the odometry orientation is not a unit quaternion";
  }
  std::string note;
  if (!poses_.empty() && stamp_s <= poses_.back().stamp_s) {
    if (stamp_s == poses_.back().stamp_s) return "duplicate odometry stamp: pose ignored";
    note = "odometry time went backwards by " + Format(poses_.back().stamp_s - stamp_s, 3) +
           " s: history cleared";
    poses_.clear();
  } else if (!poses_.empty()) {
    const double jump_m = (pose.translation() - poses_.back().pose.translation()).norm();
    const double dt = stamp_s - poses_.back().stamp_s;
    // 0.5 m of slack: stamps of messages sent together may differ by microseconds only.
    if (jump_m > max_speed_mps_ * dt + 0.5) {
      note = "odometry jumped " + Format(jump_m) + " m in " + Format(dt, 3) + " s (faster than " +
             Format(max_speed_mps_, 1) + " m/s): history cleared";
      poses_.clear();
    }
  }
  // An unusable covariance is unknown, not certain.
  poses_.push_back(
      {stamp_s, pose,
       position_covariance.allFinite() ? position_covariance : Eigen::Matrix3d::Zero()});
  while (poses_.size() > max_poses_ ||
         (poses_.size() > 2 && stamp_s - poses_.front().stamp_s > max_span_s_)) {
    poses_.pop_front();
  }
  return note;
}

bool PoseHistory::Interpolate(double stamp_s, Eigen::Isometry3d* pose, double max_extrapolation_s,
                              Eigen::Matrix3d* position_covariance) const {
  if (poses_.empty()) return false;
  auto hold = [&](const Entry& entry, double gap_s) {
    if (gap_s > max_extrapolation_s) return false;
    *pose = entry.pose;
    if (position_covariance != nullptr) *position_covariance = entry.position_covariance;
    return true;
  };
  if (stamp_s <= poses_.front().stamp_s)
    return hold(poses_.front(), poses_.front().stamp_s - stamp_s);
  if (stamp_s >= poses_.back().stamp_s) return hold(poses_.back(), stamp_s - poses_.back().stamp_s);
  const auto after =
      std::lower_bound(poses_.begin(), poses_.end(), stamp_s,
                       [](const Entry& entry, double t) { return entry.stamp_s < t; });
  const auto before = std::prev(after);
  const double w = (stamp_s - before->stamp_s) / (after->stamp_s - before->stamp_s);
  const Eigen::Quaterniond q0(before->pose.rotation()), q1(after->pose.rotation());
  pose->setIdentity();
  pose->linear() = q0.slerp(w, q1).toRotationMatrix();
  pose->translation() = (1 - w) * before->pose.translation() + w * after->pose.translation();
  if (position_covariance != nullptr) {
    *position_covariance = (1 - w) * before->position_covariance + w * after->position_covariance;
  }
  return true;
}

double BaselineStdFromOdometry(const Eigen::Vector3d& baseline_in_odom,
                               const Eigen::Matrix3d& earlier_covariance,
                               const Eigen::Matrix3d& later_covariance) {
  const double length = baseline_in_odom.norm();
  if (!(length > 0) || !earlier_covariance.allFinite() || !later_covariance.allFinite()) return NAN;
  const Eigen::Vector3d along = baseline_in_odom / length;
  const double growth = along.dot((later_covariance - earlier_covariance) * along);
  return growth > 0 ? std::sqrt(growth) : NAN;
}

}  // namespace wide_baseline_stereo
