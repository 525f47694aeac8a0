// Motion options from YAML, pose files, and the motion.json report.
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"
#include "wide_baseline_stereo/stereo/geometry/rectification.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace wide_baseline_stereo {
namespace {

std::string PoseJson(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.rotation());
  const Eigen::Vector3d& t = pose.translation();
  return "{\"rotation\": [" + JsonNumber(q.x()) + ", " + JsonNumber(q.y()) + ", " + JsonNumber(q.z()) + ", " +
         JsonNumber(q.w()) + "], \"translation\": [" + JsonNumber(t.x()) + ", " + JsonNumber(t.y()) + ", " +
         JsonNumber(t.z()) + "]}";
}

}  // namespace

std::string LoadMotionOptions(const std::string& path, MotionOptions* options) {
  return LoadYamlSections(path, options->Sections());
}

std::string ReadPoseYaml(const std::string& path, Eigen::Isometry3d* pose, double* baseline_std_m) {
  cv::FileStorage storage;
  const std::string error = OpenYaml(path, &storage);
  if (!error.empty()) return error;
  if (baseline_std_m != nullptr) {
    *baseline_std_m = NAN;
    const cv::FileNode node = storage["baseline_std_m"];
    if (!node.empty()) {
      if (!node.isReal() && !node.isInt()) return path + ": 'baseline_std_m' must be a number";
      const double value = static_cast<double>(node);
      if (!(std::isfinite(value) && value >= 0))
        return path + ": 'baseline_std_m' must be finite and >= 0";
      *baseline_std_m = value;
    }
  }
  std::vector<double> rotation, translation;
  try {
    storage["rotation"] >> rotation;
    storage["translation"] >> translation;
  } catch (const cv::Exception&) {
    return path + ": rotation and translation must be lists of numbers";
  }
  if (rotation.size() != 4) return path + ": 'rotation' must be [qx, qy, qz, qw]";
  if (translation.size() != 3) return path + ": 'translation' must be [tx, ty, tz]";
  Eigen::Quaterniond q(rotation[3], rotation[0], rotation[1], rotation[2]);
  if (!(std::abs(q.norm() - 1.0) < 1e-3)) return path + ": 'rotation' is not a unit quaternion";
  for (double v : translation) {
    if (!std::isfinite(v)) return path + ": 'translation' is not finite";
  }
  *pose = Eigen::Isometry3d::Identity();
  pose->linear() = q.normalized().toRotationMatrix();
  pose->translation() = Eigen::Vector3d(translation[0], translation[1], translation[2]);
  return "";
}

std::string MotionJson(const Eigen::Isometry3d& prior_T_cam0_cam1, const MotionResult& result,
                       const Rectification* rectification, double baseline_std_m) {
  const MotionDiagnostics& d = result.diagnostics;
  const MatchingStats& m = d.matching;
  std::ostringstream out;
  out << "{\n  \"convention\": \"T_cam0_cam1: camera 1 in camera 0's optical frame, metres\",\n"
      << "  \"prior\": " << PoseJson(prior_T_cam0_cam1) << ",\n"
      << "  \"refined\": " << (result.ok ? PoseJson(result.T_cam0_cam1) : "null") << ",\n"
      << "  \"covariance\": [";
  // null where the covariance could not be computed: zeros would read as perfect knowledge.
  for (int i = 0; i < 25; ++i) {
    out << (i ? ", " : "") << JsonNumber(d.covariance_valid ? result.covariance(i / 5, i % 5) : NAN);
  }
  out << "],\n  \"covariance_order\": [\"rotation_x\", \"rotation_y\", \"rotation_z\", "
         "\"direction_a\", \"direction_b\"],\n"
      << "  \"diagnostics\": {\"ok\": " << (result.ok ? "true" : "false")
      << ", \"failure\": " << JsonString(d.failure) << ", \"features\": " << m.features
      << ", \"searched\": " << m.searched << ", \"matched\": " << m.matched
      << ", \"after_ambiguity\": " << m.after_ambiguity
      << ", \"after_position_std\": " << m.after_position_std
      << ", \"after_neighbours\": " << m.after_neighbours
      << ", \"ransac_inliers\": " << d.ransac_inliers
      << ", \"bundle_inliers\": " << d.bundle_inliers
      << ", \"rms_residual_px\": " << JsonNumber(d.rms_residual_px)
      << ", \"iterations\": " << d.iterations
      << ", \"converged\": " << (d.converged ? "true" : "false")
      << ", \"covariance_valid\": " << (d.covariance_valid ? "true" : "false")
      << ", \"dense_correspondences\": " << d.dense_correspondences
      << ", \"dense_iterations\": " << d.dense_iterations
      << ", \"dense_rotation_change_deg\": " << JsonNumber(d.dense_rotation_change_deg)
      << ", \"dense_failure\": " << JsonString(d.dense_failure)
      << ", \"dense_matcher\": " << JsonString(d.dense_matcher)
      << ", \"seconds\": {\"high_pass\": " << JsonNumber(d.seconds_high_pass)
      << ", \"features\": " << JsonNumber(d.seconds_features)
      << ", \"matching\": " << JsonNumber(d.seconds_matching)
      << ", \"ransac\": " << JsonNumber(d.seconds_ransac)
      << ", \"bundle\": " << JsonNumber(d.seconds_bundle)
      << ", \"dense_features\": " << JsonNumber(d.seconds_dense_features)
      << ", \"dense_seed\": " << JsonNumber(d.seconds_dense_seed)
      << ", \"dense_matching\": " << JsonNumber(d.seconds_dense_matching)
      << ", \"dense_bundle\": " << JsonNumber(d.seconds_dense_bundle) << "}}";
  out << ",\n  \"baseline_std_m\": " << JsonNumber(baseline_std_m) << ",\n  \"rectification\": ";
  if (rectification != nullptr && rectification->ok) {
    // How the left rectified frame (of the cloud and the disparity) sits in camera 0.
    out << "{\"T_cam0_left_rectified\": " << PoseJson(rectification->T_cam0_left_rectified)
        << ", \"swapped\": " << (rectification->swapped ? "true" : "false")
        << ", \"K_rectified\": [";
    for (int i = 0; i < 9; ++i)
      out << (i ? ", " : "") << JsonNumber(rectification->K_rectified(i / 3, i % 3));
    out << "], \"baseline_m\": " << JsonNumber(rectification->baseline_m) << "}";
  } else {
    out << "null";
  }
  out << "\n}\n";
  return out.str();
}

}  // namespace wide_baseline_stereo
