#include "wide_baseline_stereo/simulation/image_sequence.h"

#include "odometry_drift.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace wide_baseline_stereo {
namespace fs = std::filesystem;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

std::vector<fs::path> ImageFiles(const std::string& dir, std::string* error) {
  std::vector<fs::path> files;
  std::error_code code;
  if (!fs::is_directory(dir, code)) {
    *error = dir + ": not a folder of images";
    return files;
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, code)) {
    std::string extension = entry.path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
    for (const char* known : {".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".tif", ".tiff", ".bmp"})
      if (extension == known && entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) *error = dir + ": no images (.png, .jpg, .pgm, .ppm, .tif, .bmp)";
  return files;
}

// Lines without '#' comments or blank lines, numbered from 1.
std::vector<std::pair<int, std::string>> DataLines(std::istream& in) {
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.emplace_back(number, line);
  }
  return lines;
}

void Timed(const SequenceTiming& timing, ImageSequence* sequence) {
  for (size_t i = 0; i < sequence->frames.size(); ++i)
    sequence->frames[i].stamp_s = timing.start_s + static_cast<double>(i) / timing.rate_hz;
}

std::string ReadStrecha(const std::vector<fs::path>& images, const std::string& cameras_dir,
                        ImageSequence* sequence) {
  for (const fs::path& image : images) {
    const fs::path camera = fs::path(cameras_dir) / (image.filename().string() + ".camera");
    SequenceCamera intrinsics;
    SequenceFrame frame;
    frame.image_path = image.string();
    const std::string error =
        ReadStrechaCamera(camera.string(), &intrinsics, &frame.world_from_camera);
    if (!error.empty()) return error;
    if (sequence->frames.empty()) {
      sequence->camera = intrinsics;
    } else if (!intrinsics.K.isApprox(sequence->camera.K, 1e-9) ||
               intrinsics.width != sequence->camera.width) {
      return camera.string() + ": intrinsics differ from the first camera's (one camera only)";
    }
    sequence->frames.push_back(frame);
  }
  return "";
}

std::string ReadColmap(const std::vector<fs::path>& images, const std::string& model,
                       ImageSequence* sequence) {
  const fs::path images_txt =
      fs::is_directory(model) ? fs::path(model) / "images.txt" : fs::path(model);
  const fs::path cameras_txt = images_txt.parent_path() / "cameras.txt";
  std::ifstream cameras_in(cameras_txt);
  if (!cameras_in)
    return cameras_txt.string() + ": cannot read (COLMAP cameras.txt next to images.txt)";
  std::map<long, SequenceCamera> cameras;
  for (const auto& [number, text] : DataLines(cameras_in)) {
    std::istringstream line(text);
    long id = 0;
    std::string model_name;
    SequenceCamera camera;
    std::vector<double> p;
    line >> id >> model_name >> camera.width >> camera.height;
    for (double v; line >> v;) p.push_back(v);
    const std::string where = cameras_txt.string() + ":" + std::to_string(number) + ": ";
    // fx fy cx cy and plumb_bob k1 k2 p1 p2 k3 from the models that have them.
    double fx = 0, fy = 0, cx = 0, cy = 0;
    std::vector<double> k;
    auto need = [&](size_t n) { return p.size() == n; };
    if (model_name == "SIMPLE_PINHOLE" && need(3)) {
      fx = fy = p[0], cx = p[1], cy = p[2];
    } else if (model_name == "PINHOLE" && need(4)) {
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
    } else if (model_name == "SIMPLE_RADIAL" && need(4)) {
      fx = fy = p[0], cx = p[1], cy = p[2], k = {p[3], 0, 0, 0, 0};
    } else if (model_name == "RADIAL" && need(5)) {
      fx = fy = p[0], cx = p[1], cy = p[2], k = {p[3], p[4], 0, 0, 0};
    } else if (model_name == "OPENCV" && need(8)) {
      fx = p[0], fy = p[1], cx = p[2], cy = p[3], k = {p[4], p[5], p[6], p[7], 0};
    } else {
      return where + "camera model " + model_name + " with " + std::to_string(p.size()) +
             " parameters is not one of SIMPLE_PINHOLE (3), PINHOLE (4), SIMPLE_RADIAL (4), "
             "RADIAL (5), OPENCV (8)";
    }
    if (!line.eof() || !(fx > 0 && fy > 0) || camera.width <= 0 || camera.height <= 0)
      return where + "not `CAMERA_ID MODEL WIDTH HEIGHT PARAMS...`";
    // COLMAP's pixel centres are at +0.5: the first pixel covers [0, 1].
    camera.K << fx, 0, cx - 0.5, 0, fy, cy - 0.5, 0, 0, 1;
    camera.distortion = k;
    cameras[id] = camera;
  }
  std::ifstream images_in(images_txt);
  if (!images_in) return images_txt.string() + ": cannot read (COLMAP images.txt)";
  std::map<std::string, std::pair<long, Eigen::Isometry3d>> posed;  // by image name
  const auto lines = DataLines(images_in);
  // Each image has two lines: its pose, then its 2-D points (which may be empty, so blank lines
  // count: a pose line is one that parses as one).
  for (const auto& [number, text] : lines) {
    std::istringstream line(text);
    long image_id = 0, camera_id = 0;
    double qw, qx, qy, qz, tx, ty, tz;
    std::string name, rest;
    if (!(line >> image_id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> camera_id >> name) ||
        (line >> rest))
      continue;  // a POINTS2D line
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (std::abs(q.norm() - 1.0) > 1e-3)
      return images_txt.string() + ":" + std::to_string(number) + ": quaternion of norm " +
             std::to_string(q.norm());
    Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();
    camera_from_world.linear() = q.normalized().toRotationMatrix();
    camera_from_world.translation() = Eigen::Vector3d(tx, ty, tz);
    posed[fs::path(name).filename().string()] = {camera_id, camera_from_world.inverse()};
  }
  long used_camera = -1;
  for (const fs::path& image : images) {
    const auto found = posed.find(image.filename().string());
    if (found == posed.end()) continue;  // COLMAP did not register it
    const long camera_id = found->second.first;
    if (!cameras.count(camera_id))
      return images_txt.string() + ": image " + found->first + " uses camera " +
             std::to_string(camera_id) + ", which cameras.txt does not hold";
    if (used_camera >= 0 && camera_id != used_camera)
      return images_txt.string() + ": images use cameras " + std::to_string(used_camera) + " and " +
             std::to_string(camera_id) + "; one mast camera per bag";
    used_camera = camera_id;
    SequenceFrame frame;
    frame.image_path = image.string();
    frame.world_from_camera = found->second.second;
    sequence->frames.push_back(frame);
  }
  if (sequence->frames.empty())
    return images_txt.string() + ": none of its images is in the images folder";
  sequence->camera = cameras.at(used_camera);
  return "";
}

bool ParseStamp(const std::string& text, double* stamp) {
  char* end = nullptr;
  *stamp = std::strtod(text.c_str(), &end);
  return end && *end == '\0' && !text.empty() && std::isfinite(*stamp);
}

std::string ReadTum(const std::vector<fs::path>& images, const std::string& trajectory,
                    ImageSequence* sequence) {
  std::vector<StampedPose> poses;
  std::string error = ReadTumTrajectory(trajectory, &poses);
  if (!error.empty()) return error;
  std::vector<double> image_stamps;
  for (const fs::path& image : images) {
    double stamp = 0;
    if (!ParseStamp(image.stem().string(), &stamp)) break;
    image_stamps.push_back(stamp);
  }
  if (image_stamps.size() == images.size()) {
    // Named by stamp, as TUM's rgb/ folders are: interpolate, skip images outside the trajectory.
    std::vector<size_t> order(images.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return image_stamps[a] < image_stamps[b]; });
    for (size_t i : order) {
      SequenceFrame frame;
      frame.image_path = images[i].string();
      frame.stamp_s = image_stamps[i];
      if (PoseAtStamp(poses, frame.stamp_s, &frame.world_from_camera))
        sequence->frames.push_back(frame);
    }
    if (sequence->frames.empty())
      return trajectory + ": no image stamp lies within the trajectory's " +
             std::to_string(poses.front().stamp_s) + "-" + std::to_string(poses.back().stamp_s) +
             " s";
    return "";
  }
  if (poses.size() != images.size())
    return trajectory + ": " + std::to_string(poses.size()) + " poses for " +
           std::to_string(images.size()) +
           " images whose names are not stamps (name them by stamp, or give one pose per image)";
  for (size_t i = 0; i < images.size(); ++i) {
    SequenceFrame frame;
    frame.image_path = images[i].string();
    frame.stamp_s = poses[i].stamp_s;
    frame.world_from_camera = poses[i].pose;
    sequence->frames.push_back(frame);
  }
  return "";
}

}  // namespace

std::string SequenceTiming::Check() const {
  if (!(std::isfinite(start_s) && start_s > 0)) return "start time must be a positive number of s";
  if (!(std::isfinite(rate_hz) && rate_hz > 0)) return "rate must be a positive number of Hz";
  return "";
}

std::string ReadStrechaCamera(const std::string& path, SequenceCamera* camera,
                              Eigen::Isometry3d* world_from_camera) {
  std::ifstream in(path);
  if (!in) return path + ": cannot read (Strecha .camera file)";
  double k[9], distortion[3], R[9], C[3];
  for (double& v : k) in >> v;
  for (double& v : distortion) in >> v;
  for (double& v : R) in >> v;
  for (double& v : C) in >> v;
  if (!in) return path + ": not a Strecha .camera file (K, distortion, R, C: 18 numbers)";
  in >> camera->width >> camera->height;  // optional last line
  if (!in) camera->width = camera->height = 0;
  camera->K = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(k);
  camera->distortion.clear();
  if (distortion[0] != 0 || distortion[1] != 0 || distortion[2] != 0)
    camera->distortion = {distortion[0], distortion[1], 0, 0, distortion[2]};
  const Eigen::Matrix3d rotation = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R);
  if (!(rotation.transpose() * rotation).isIdentity(1e-4) || rotation.determinant() < 0)
    return path + ": R is not a rotation";
  *world_from_camera = Eigen::Isometry3d::Identity();
  world_from_camera->linear() = rotation;
  world_from_camera->translation() = Eigen::Vector3d(C[0], C[1], C[2]);
  return "";
}

bool ReadStrechaCamera(const std::string& path, Eigen::Matrix3d* K,
                       Eigen::Isometry3d* world_from_camera) {
  SequenceCamera camera;
  if (!ReadStrechaCamera(path, &camera, world_from_camera).empty()) return false;
  *K = camera.K;
  return true;
}

std::string ReadImageSequence(const std::string& format, const std::string& images_dir,
                              const std::string& poses, const SequenceTiming& timing,
                              ImageSequence* sequence) {
  *sequence = ImageSequence();
  std::string error = timing.Check();
  if (!error.empty()) return error;
  const std::vector<fs::path> images = ImageFiles(images_dir, &error);
  if (!error.empty()) return error;
  if (format == "strecha") {
    error = ReadStrecha(images, poses, sequence);
    Timed(timing, sequence);
  } else if (format == "colmap") {
    error = ReadColmap(images, poses, sequence);
    Timed(timing, sequence);
  } else if (format == "tum") {
    error = ReadTum(images, poses, sequence);
  } else {
    return "format '" + format + "' is not strecha, colmap or tum";
  }
  if (error.empty() && sequence->frames.size() < 2)
    error = images_dir + ": a sequence needs at least two posed images";
  return error;
}

std::string ReadTumTrajectory(const std::string& path, std::vector<StampedPose>* poses) {
  poses->clear();
  std::ifstream in(path);
  if (!in) return path + ": cannot read (TUM trajectory: stamp tx ty tz qx qy qz qw)";
  for (const auto& [number, text] : DataLines(in)) {
    std::istringstream line(text);
    double stamp, tx, ty, tz, qx, qy, qz, qw;
    std::string rest;
    const std::string where = path + ":" + std::to_string(number) + ": ";
    if (!(line >> stamp >> tx >> ty >> tz >> qx >> qy >> qz >> qw) || (line >> rest))
      return where + "not `stamp tx ty tz qx qy qz qw`";
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!std::isfinite(stamp) || !(std::abs(q.norm() - 1.0) < 1e-3))
      return where + "non-finite stamp or a quaternion of norm " + std::to_string(q.norm());
    if (!poses->empty() && stamp <= poses->back().stamp_s)
      return where + "stamp " + std::to_string(stamp) + " s is not after the previous line's";
    StampedPose pose;
    pose.stamp_s = stamp;
    pose.pose.linear() = q.normalized().toRotationMatrix();
    pose.pose.translation() = Eigen::Vector3d(tx, ty, tz);
    poses->push_back(pose);
  }
  if (poses->empty()) return path + ": no poses";
  return "";
}

Eigen::Isometry3d InterpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                  double fraction) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::Quaterniond(a.rotation())
                      .slerp(fraction, Eigen::Quaterniond(b.rotation()))
                      .toRotationMatrix();
  pose.translation() = (1 - fraction) * a.translation() + fraction * b.translation();
  return pose;
}

bool PoseAtStamp(const std::vector<StampedPose>& poses, double stamp_s, Eigen::Isometry3d* pose) {
  if (poses.empty() || stamp_s < poses.front().stamp_s || stamp_s > poses.back().stamp_s)
    return false;
  const auto after = std::lower_bound(poses.begin(), poses.end(), stamp_s,
                                      [](const StampedPose& p, double t) { return p.stamp_s < t; });
  if (after->stamp_s == stamp_s || after == poses.begin()) {
    *pose = after->pose;
    return true;
  }
  const StampedPose& before = *(after - 1);
  *pose = InterpolatePose(before.pose, after->pose,
                          (stamp_s - before.stamp_s) / (after->stamp_s - before.stamp_s));
  return true;
}

std::vector<StampedPose> ResamplePoses(const std::vector<StampedPose>& poses, double rate_hz) {
  std::vector<double> stamps;
  if (poses.empty()) return {};
  const double first = poses.front().stamp_s, last = poses.back().stamp_s;
  for (long k = 0; first + k / rate_hz < last; ++k) stamps.push_back(first + k / rate_hz);
  for (const StampedPose& pose : poses) stamps.push_back(pose.stamp_s);
  std::sort(stamps.begin(), stamps.end());
  stamps.erase(std::unique(stamps.begin(), stamps.end(),
                           [](double a, double b) { return std::abs(a - b) < 1e-9; }),
               stamps.end());
  std::vector<StampedPose> resampled;
  for (double stamp : stamps) {
    StampedPose pose;
    pose.stamp_s = stamp;
    PoseAtStamp(poses, std::min(stamp, last), &pose.pose);
    resampled.push_back(pose);
  }
  return resampled;
}

Eigen::Isometry3d OpticalFromBody() {
  Eigen::Isometry3d optical_from_body = Eigen::Isometry3d::Identity();
  // Body x (ahead) is optical z, body y (left) is optical -x, body z (up) is optical -y.
  optical_from_body.linear() << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return optical_from_body;
}

std::vector<StampedPose> DriftingOdometry(const std::vector<StampedPose>& world_from_base,
                                          const OdometryOptions& options, uint64_t seed) {
  std::vector<StampedPose> odometry;
  if (world_from_base.empty()) return odometry;
  OdometryDrift drift(options, seed);
  Eigen::Isometry3d dead_reckoned = world_from_base.front().pose;
  for (size_t i = 0; i < world_from_base.size(); ++i) {
    if (i > 0) {
      const Eigen::Isometry3d step =
          world_from_base[i - 1].pose.inverse() * world_from_base[i].pose;
      const double heading_error = drift.heading_rad_per_m * step.translation().norm();
      // The step travelled on the heading halfway through its extra turn, as the planar model.
      Eigen::Isometry3d reported_step = Eigen::Isometry3d::Identity();
      reported_step.translation() =
          Eigen::AngleAxisd(0.5 * heading_error, Eigen::Vector3d::UnitZ()) *
          (drift.scale * step.translation());
      reported_step.linear() =
          Eigen::AngleAxisd(heading_error, Eigen::Vector3d::UnitZ()) * step.linear();
      dead_reckoned = dead_reckoned * reported_step;
    }
    StampedPose reported;
    reported.stamp_s = world_from_base[i].stamp_s;
    reported.pose = dead_reckoned;
    // One draw after another (argument evaluation order is unspecified).
    const double noise_x = drift.Noise(), noise_y = drift.Noise(), noise_z = drift.Noise();
    reported.pose.translation() += options.noise_xy_m * Eigen::Vector3d(noise_x, noise_y, noise_z);
    reported.pose.linear() = reported.pose.linear() *
                             Eigen::AngleAxisd(options.noise_yaw_deg * kDegToRad * drift.Noise(),
                                               Eigen::Vector3d::UnitZ())
                                 .toRotationMatrix();
    odometry.push_back(reported);
  }
  return odometry;
}

Eigen::Matrix3d ScaledIntrinsics(const Eigen::Matrix3d& K, int from_width, int from_height,
                                 int to_width, int to_height) {
  const double sx = static_cast<double>(to_width) / from_width;
  const double sy = static_cast<double>(to_height) / from_height;
  Eigen::Matrix3d scaled = K;
  scaled.row(0) *= sx;
  scaled.row(1) *= sy;
  scaled(0, 2) = (K(0, 2) + 0.5) * sx - 0.5;
  scaled(1, 2) = (K(1, 2) + 0.5) * sy - 0.5;
  scaled(2, 2) = 1.0;
  return scaled;
}

}  // namespace wide_baseline_stereo
