#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include "odometry_drift.h"
#include "wide_baseline_stereo/planet_rotation.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

namespace wide_baseline_stereo {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kStartTime = 100.0;  // s, stamp of the first frame

// "x,y; x,y" -> points; empty on a parse error.
std::vector<Eigen::Vector2d> ParseWaypoints(const std::string& text, std::string* error) {
  std::vector<Eigen::Vector2d> points;
  std::stringstream all(text);
  std::string item;
  while (std::getline(all, item, ';')) {
    if (item.find_first_not_of(" \t") == std::string::npos) continue;
    std::replace(item.begin(), item.end(), ',', ' ');
    std::istringstream in(item);
    double x = 0, y = 0;
    std::string rest;
    if (!(in >> x >> y) || (in >> rest)) {
      *error = "waypoints: '" + item + "' is not 'x,y'";
      return {};
    }
    points.emplace_back(x, y);
  }
  return points;
}

// Position and heading at arc length s along the path; false beyond its end.
bool PathAt(const PathOptions& path, double s, Eigen::Vector2d* position, double* yaw) {
  const double heading = path.heading_deg * kDegToRad;
  if (path.shape == "straight") {
    *position = s * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    *yaw = heading;
    return true;
  }
  if (path.shape == "arc") {
    const double R = path.arc_radius_m;
    const Eigen::Vector2d centre = R * Eigen::Vector2d(-std::sin(heading), std::cos(heading));
    const double turned = s / R;
    *position = centre + R * Eigen::Vector2d(std::sin(heading + turned), -std::cos(heading + turned));
    *yaw = heading + turned;
    return true;
  }
  std::string error;
  std::vector<Eigen::Vector2d> points = ParseWaypoints(path.waypoints, &error);
  points.insert(points.begin(), Eigen::Vector2d::Zero());
  double remaining = s;
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const Eigen::Vector2d segment = points[i + 1] - points[i];
    const double length = segment.norm();
    if (length <= 0) continue;
    if (remaining <= length + 1e-9 || i + 2 == points.size()) {
      if (remaining > length + 1e-9) return false;
      *position = points[i] + segment * (remaining / length);
      *yaw = std::atan2(segment.y(), segment.x());
      return true;
    }
    remaining -= length;
  }
  return false;
}

RoverPose PoseAt(const PathOptions& path, const TerrainWorld& world, double s) {
  RoverPose pose;
  Eigen::Vector2d xy;
  PathAt(path, s, &xy, &pose.yaw_rad);
  pose.distance_m = s;
  pose.time_s = kStartTime + s / path.speed_mps;
  pose.position = Eigen::Vector3d(xy.x(), xy.y(), world.Height(xy.x(), xy.y()));
  return pose;
}

double WrapAngle(double angle) { return std::atan2(std::sin(angle), std::cos(angle)); }

}  // namespace

std::vector<OptionField> PathOptions::Fields() {
  return {{"shape", &shape},         {"frames", &frames},
          {"spacing_m", &spacing_m}, {"heading_deg", &heading_deg},
          {"arc_radius_m", &arc_radius_m}, {"waypoints", &waypoints},
          {"speed_mps", &speed_mps}};
}

std::string PathOptions::Check() const {
  if (shape != "straight" && shape != "arc" && shape != "waypoints") {
    return "shape must be straight, arc or waypoints, not '" + shape + "'";
  }
  if (frames < 1 || frames > 10000) return "frames must be in 1..10000";
  if (!(spacing_m > 0)) return "spacing_m must be > 0 m";
  if (!(speed_mps > 0)) return "speed_mps must be > 0 m/s";
  if (shape == "arc" && !(std::abs(arc_radius_m) >= 1.0)) return "|arc_radius_m| must be >= 1 m";
  if (shape == "waypoints") {
    std::string error;
    const auto points = ParseWaypoints(waypoints, &error);
    if (!error.empty()) return error;
    if (points.empty()) return "waypoints: need at least one 'x,y' point";
    double length = points[0].norm();
    for (size_t i = 0; i + 1 < points.size(); ++i) length += (points[i + 1] - points[i]).norm();
    if ((frames - 1) * spacing_m > length + 1e-9) {
      return "waypoints: the path is " + std::to_string(length) + " m, shorter than (frames - 1) x spacing_m";
    }
  }
  return "";
}

std::vector<OptionField> OdometryOptions::Fields() {
  return {{"drift_percent", &drift_percent},
          {"heading_drift_deg_per_m", &heading_drift_deg_per_m},
          {"noise_xy_m", &noise_xy_m},
          {"noise_yaw_deg", &noise_yaw_deg},
          {"rate_hz", &rate_hz},
          {"gyro_grade", &gyro_grade},
          {"gyro_bias_deg_per_s", &gyro_bias_deg_per_s},
          {"gyro_noise_deg_per_sqrt_s", &gyro_noise_deg_per_sqrt_s},
          {"planet_rate_deg_per_h", &planet_rate_deg_per_h},
          {"latitude_deg", &latitude_deg}};
}

const std::vector<GyroGrade>& GyroGrades() {
  static const std::vector<GyroGrade> grades = {
      {"mems", 1.8, 0.3, "a good MEMS unit (the simulator's earlier default: 0.0005 deg/s, 0.005 deg/sqrt(s))"},
      {"tactical", 1.0, 0.07, "LN-200 class fibre-optic gyro (Northrop Grumman LN-200 data sheet: 1 deg/h, 0.07 deg/sqrt(h))"},
      {"navigation", 0.1, 0.02, "navigation-grade fibre-optic gyro (0.05-1 deg/h bias class)"}};
  return grades;
}

namespace {
const GyroGrade* FindGyroGrade(const std::string& name) {
  for (const GyroGrade& grade : GyroGrades())
    if (name == grade.name) return &grade;
  return nullptr;
}
}  // namespace

double OdometryOptions::GyroBiasDegPerS() const {
  const GyroGrade* grade = FindGyroGrade(gyro_grade);
  return grade ? grade->bias_deg_per_h / 3600.0 : gyro_bias_deg_per_s;
}

double OdometryOptions::GyroNoiseDegPerSqrtS() const {
  const GyroGrade* grade = FindGyroGrade(gyro_grade);
  return grade ? grade->noise_deg_per_sqrt_h / 60.0 : gyro_noise_deg_per_sqrt_s;
}

std::string OdometryOptions::Check() const {
  if (!(std::abs(drift_percent) < 50)) return "|drift_percent| must be < 50";
  if (!(std::abs(heading_drift_deg_per_m) < 45)) return "|heading_drift_deg_per_m| must be < 45";
  if (!(std::abs(gyro_bias_deg_per_s) < 10 && gyro_noise_deg_per_sqrt_s >= 0)) {
    return "|gyro_bias_deg_per_s| must be < 10 and gyro_noise_deg_per_sqrt_s >= 0";
  }
  if (gyro_grade != "custom" && !FindGyroGrade(gyro_grade)) {
    return "gyro_grade must be mems, tactical, navigation or custom, not '" + gyro_grade + "'";
  }
  const OdometryOptions defaults;
  if (gyro_grade != "custom" && (gyro_bias_deg_per_s != defaults.gyro_bias_deg_per_s ||
                                 gyro_noise_deg_per_sqrt_s != defaults.gyro_noise_deg_per_sqrt_s)) {
    return "gyro_bias_deg_per_s or gyro_noise_deg_per_sqrt_s is set, but gyro_grade '" + gyro_grade +
           "' sets both: use gyro_grade custom for your own figures";
  }
  if (!(planet_rate_deg_per_h >= 0 && planet_rate_deg_per_h < 1000)) {
    return "planet_rate_deg_per_h must be in [0, 1000)";
  }
  if (!(latitude_deg >= -90 && latitude_deg <= 90)) return "latitude_deg must be in [-90, 90]";
  if (!(noise_xy_m >= 0 && noise_yaw_deg >= 0)) return "noise_xy_m and noise_yaw_deg must be >= 0";
  if (!(rate_hz > 0 && rate_hz <= 1000)) return "rate_hz must be in (0, 1000]";
  return "";
}

std::string ScenarioOptions::LoadYaml(const std::string& yaml_path) {
  return LoadYamlSections(yaml_path, {{"scenario", {{"name", &name}}},
                                      {"terrain", terrain.Fields()},
                                      {"camera", camera.Fields()},
                                      {"path", path.Fields()},
                                      {"odometry", odometry.Fields()}});
}

std::string ScenarioOptions::Check() const {
  for (const auto& [section, problem] :
       {std::make_pair("terrain", terrain.Check()), std::make_pair("camera", camera.Check()),
        std::make_pair("path", path.Check()), std::make_pair("odometry", odometry.Check())}) {
    if (!problem.empty()) return std::string(section) + ": " + problem;
  }
  return "";
}

Eigen::Isometry3d RoverPose::world_from_base() const {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}

std::vector<Eigen::Vector2d> PathPolyline(const PathOptions& path, double step_m) {
  const double end = (path.frames - 1) * path.spacing_m;
  std::vector<Eigen::Vector2d> points;
  double yaw = 0.0;
  for (double s = 0.0;; s = std::min(end, s + step_m)) {
    Eigen::Vector2d point;
    PathAt(path, s, &point, &yaw);
    points.push_back(point);
    if (s >= end) break;
  }
  return points;
}

std::vector<RoverPose> FramePoses(const PathOptions& path, const TerrainWorld& world) {
  std::vector<RoverPose> poses;
  for (int i = 0; i < path.frames; ++i) poses.push_back(PoseAt(path, world, i * path.spacing_m));
  return poses;
}

std::vector<RoverPose> DensePoses(const PathOptions& path, const TerrainWorld& world,
                                  double rate_hz) {
  const double end = (path.frames - 1) * path.spacing_m;
  const double step = path.speed_mps / rate_hz;
  std::vector<double> distances;
  for (double s = 0.0; s < end - 1e-9; s += step) distances.push_back(s);
  for (int i = 0; i < path.frames; ++i) distances.push_back(i * path.spacing_m);  // frame stamps
  std::sort(distances.begin(), distances.end());
  distances.erase(std::unique(distances.begin(), distances.end(),
                              [](double a, double b) { return std::abs(a - b) < 1e-9; }),
                  distances.end());
  std::vector<RoverPose> poses;
  for (double s : distances) poses.push_back(PoseAt(path, world, s));
  return poses;
}

std::vector<RoverPose> SimulateOdometry(const std::vector<RoverPose>& truth,
                                        const OdometryOptions& options, uint64_t seed) {
  std::vector<RoverPose> odometry;
  if (truth.empty()) return odometry;
  OdometryDrift drift(options, seed);
  // Dead reckoning with a scale error and a heading error that grows with distance; the white
  // noise is added to each reported pose and does not accumulate.
  Eigen::Vector2d position = truth[0].position.head<2>();
  double yaw = truth[0].yaw_rad;
  const double scale = drift.scale, drift_per_m = drift.heading_rad_per_m;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (i > 0) {
      const Eigen::Vector2d step = truth[i].position.head<2>() - truth[i - 1].position.head<2>();
      const double distance = step.norm();
      const double turn = WrapAngle(truth[i].yaw_rad - truth[i - 1].yaw_rad);
      // Direction of travel relative to the body, from the truth.
      const double relative = distance > 0
                                  ? WrapAngle(std::atan2(step.y(), step.x()) - truth[i - 1].yaw_rad)
                                  : 0.0;
      const double mid_yaw = yaw + 0.5 * (turn + drift_per_m * distance);
      position += scale * distance * Eigen::Vector2d(std::cos(mid_yaw + relative),
                                                     std::sin(mid_yaw + relative));
      yaw += turn + drift_per_m * distance;
    }
    RoverPose reported = truth[i];
    reported.position.x() = position.x() + options.noise_xy_m * drift.Noise();
    reported.position.y() = position.y() + options.noise_xy_m * drift.Noise();
    reported.yaw_rad = WrapAngle(yaw + options.noise_yaw_deg * kDegToRad * drift.Noise());
    odometry.push_back(reported);
  }
  return odometry;
}

std::vector<GyroReading> SimulateGyro(const std::vector<RoverPose>& dense, const OdometryOptions& odometry,
                                      uint64_t seed) {
  std::mt19937_64 random(seed * 7919u + 17u);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d planet_enu = PlanetRateEnu(odometry.planet_rate_deg_per_h, odometry.latitude_deg);
  std::vector<GyroReading> readings;
  for (size_t i = 0; i + 1 < dense.size(); ++i) {
    const double dt = dense[i + 1].time_s - dense[i].time_s;
    GyroReading reading;
    reading.time_s = dense[i].time_s;
    reading.noise_rad_per_s = odometry.GyroNoiseDegPerSqrtS() * kDegToRad / std::sqrt(dt);
    const Eigen::Vector3d planet_in_base = dense[i].world_from_base().linear().transpose() * planet_enu;
    // The draws in x, y, z order, as the bags written before the planet's rate had them.
    const double noise_x = normal(random), noise_y = normal(random), noise_z = normal(random);
    reading.angular_velocity =
        planet_in_base + reading.noise_rad_per_s * Eigen::Vector3d(noise_x, noise_y, noise_z);
    reading.angular_velocity.z() += std::remainder(dense[i + 1].yaw_rad - dense[i].yaw_rad, 2 * M_PI) / dt +
                                    odometry.GyroBiasDegPerS() * kDegToRad;
    readings.push_back(reading);
  }
  return readings;
}

std::string OdometryCameraPoses(const std::vector<RoverPose>& frames, const std::vector<RoverPose>& dense,
                                const std::vector<RoverPose>& odometry, const Eigen::Isometry3d& base_from_camera,
                                std::vector<Eigen::Isometry3d>* T_odom_cameras) {
  T_odom_cameras->clear();
  for (size_t i = 0; i < frames.size(); ++i) {
    size_t k = 0;
    while (k < dense.size() && k < odometry.size() && std::abs(dense[k].time_s - frames[i].time_s) >= 1e-9) ++k;
    if (k == dense.size() || k == odometry.size())
      return "no odometry pose at frame " + std::to_string(i) + "'s time";
    T_odom_cameras->push_back(odometry[k].world_from_base() * base_from_camera);
  }
  return "";
}

}  // namespace wide_baseline_stereo
