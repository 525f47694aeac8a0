#pragma once
// Terrain simulator: mast-camera images of procedural natural terrain with exact ground truth.
//
// World frame: x east, y north, z up (REP-103), metres; the rover starts at the origin.
// The world is a height field h(x, y) triangulated on a fixed multi-resolution grid (fine near
// the path, coarse far away). That triangle mesh *is* the ground truth: images and depth come
// from rasterising it, so a depth value back-projected with K and the camera pose lands on the
// mesh exactly. Albedo is a non-repeating multi-scale function of world (x, y), so a surface
// point has the same radiance in every view (Lambertian, fixed sun).
// Camera optical frame: z forward, x right, y down (REP-103 "_optical").

#include "wide_baseline_stereo/options_io.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct TerrainOptions {
  int seed = 1;                        // every random choice derives from it
  double rolling_amplitude_m = 2.0;    // rolling terrain, out to a few hundred metres
  double rolling_wavelength_m = 80.0;
  double relief_amplitude_m = 0.06;    // small relief of the near ground
  double relief_wavelength_m = 1.5;
  double rock_density_per_m2 = 0.04;   // rocks in the zone [rock_zone_min_m, rock_zone_max_m]
  double rock_radius_min_m = 0.08;     //   from the path
  double rock_radius_max_m = 0.6;
  double rock_height_ratio = 0.6;      // rock height / radius
  double rock_zone_min_m = 2.0;
  double rock_zone_max_m = 20.0;
  std::string far_feature = "ridge";   // none | ridge | wall | crater
  double far_distance_m = 1200.0;      // ridge/wall: distance of the crest from the origin;
                                       // crater: distance of its centre
  double far_azimuth_deg = 90.0;       // direction of the feature from the origin, CCW from +x
  double far_height_m = 120.0;         // ridge/wall height; crater rim height
  double far_width_m = 250.0;          // ridge half-width; wall ramp width; crater rim width
  double crater_radius_m = 400.0;      // crater rim radius
  double crater_depth_m = 40.0;        // floor depth below the surroundings
  double fine_cell_m = 0.1;            // mesh cell near the path (within fine_margin_m)
  double fine_margin_m = 25.0;
  double mid_cell_m = 1.0;             // up to mid_margin_m
  double mid_margin_m = 400.0;
  double far_cell_m = 8.0;             // up to far_margin_m
  double far_margin_m = 2500.0;

  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct CameraOptions {
  int width = 1024;                    // px
  int height = 768;                    // px
  double hfov_deg = 50.0;              // horizontal field of view
  double k1 = 0.0;                     // radial distortion (plumb_bob k1, k2); 0 = none
  double k2 = 0.0;
  double mast_height_m = 1.5;          // camera above base_link
  double mast_forward_m = 0.3;         // camera ahead of base_link
  double pan_deg = 0.0;                // left positive, about base_link z
  double tilt_deg = 10.0;              // down positive
  int supersampling = 2;               // samples per pixel along each axis (anti-aliasing)
  double noise_sigma_dn = 1.0;         // Gaussian sensor noise, 8-bit digital numbers
  double exposure_sigma = 0.02;        // relative gain change between frames
  double sun_azimuth_deg = 135.0;      // CCW from +x
  double sun_elevation_deg = 35.0;
  double ambient = 0.25;               // fraction of light that is not direct sun
  bool sky = true;                     // false: black above the horizon

  std::vector<OptionField> Fields();
  std::string Check() const;
  /// Pinhole K for width, height and hfov (square pixels, principal point at the centre).
  Eigen::Matrix3d K() const;
};

struct PathOptions {
  std::string shape = "straight";      // straight | arc | waypoints
  int frames = 11;
  double spacing_m = 0.2;              // distance between frames along the path
  double heading_deg = 0.0;            // initial heading, CCW from +x
  double arc_radius_m = 30.0;          // arc: left turn if positive
  std::string waypoints;               // waypoints: "x,y; x,y; ..." in metres, from the origin
  double speed_mps = 0.1;              // sets the time stamps

  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct OdometryOptions {
  double drift_percent = 2.0;            // distance scale error, % of distance travelled
  double heading_drift_deg_per_m = 0.3;  // heading error growth
  double noise_xy_m = 0.002;             // white noise per odometry message, position
  double noise_yaw_deg = 0.02;           // white noise per odometry message, heading
  double rate_hz = 10.0;                 // odometry / tf rate (and the imu topic's)
  // imu: the gyro's grade sets its bias and angle random walk (GyroGrades()); custom takes
  // the two fields below instead.
  std::string gyro_grade = "mems";
  double gyro_bias_deg_per_s = 0.0005;   // imu, custom grade: constant bias of the yaw rate
  double gyro_noise_deg_per_sqrt_s = 0.005;  // imu, custom grade: angle random walk
  // imu: the planet's rotation, which the gyro measures (the world is east-north-up):
  // Earth 15.041, Mars 14.62 deg/h; 0 leaves it out.
  double planet_rate_deg_per_h = 15.041;
  double latitude_deg = 34.2;            // north positive (JPL's Mars Yard)

  std::vector<OptionField> Fields();
  std::string Check() const;
  /// The gyro's bias (deg/s) and angle random walk (deg/sqrt(s)) of gyro_grade.
  double GyroBiasDegPerS() const;
  double GyroNoiseDegPerSqrtS() const;
};

/// The simulator's gyro grades: name, bias (deg/h) and angle random walk (deg/sqrt(h)).
struct GyroGrade {
  const char* name;
  double bias_deg_per_h, noise_deg_per_sqrt_h;
  const char* source;
};
const std::vector<GyroGrade>& GyroGrades();

struct ScenarioOptions {
  std::string name = "custom";
  TerrainOptions terrain;
  CameraOptions camera;
  PathOptions path;
  OdometryOptions odometry;

  /// Loads sections terrain:, camera:, path:, odometry: of a YAML file over the defaults.
  std::string LoadYaml(const std::string& yaml_path);
  std::string Check() const;
};

/// A rover pose in the world: position of base_link and heading (the rover stays level).
struct RoverPose {
  double time_s = 0.0;
  double distance_m = 0.0;  // along the path
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  Eigen::Isometry3d world_from_base() const;
};

/// The procedural world: analytic height and albedo, and the triangle mesh that is rendered.
class TerrainWorld {
 public:
  /// `path_xy` (at least one point) decides where the fine mesh goes.
  TerrainWorld(const TerrainOptions& options, const std::vector<Eigen::Vector2d>& path_xy);
  ~TerrainWorld();

  /// Analytic height field, metres (the mesh interpolates it).
  double Height(double x, double y) const;
  /// Height of the rendered mesh (the ground truth surface) at (x, y); NaN outside the mesh.
  double MeshHeight(double x, double y) const;
  /// Reflectance and tint of the surface at `point` (world, m); detail finer than `footprint_m`
  /// is averaged out.
  cv::Vec3f Albedo(const Eigen::Vector3d& point, double footprint_m) const;

  struct Level;
  const std::vector<Level>& levels() const;
  size_t triangle_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct RenderedFrame {
  cv::Mat rgb;    // CV_8UC3, RGB order
  cv::Mat mono;   // CV_8UC1
  cv::Mat depth;  // CV_32F, metres along the optical axis; NaN where no terrain (sky)
  double gain = 1.0;  // exposure gain applied to this frame
};

/// Renders `world` through the camera at `world_from_camera` (optical frame).
/// `frame_seed` drives the sensor noise and exposure of this frame only.
RenderedFrame RenderFrame(const TerrainWorld& world, const CameraOptions& camera,
                          const Eigen::Isometry3d& world_from_camera, uint64_t frame_seed);

/// base_link -> camera optical frame, from the mast options.
Eigen::Isometry3d BaseFromCamera(const CameraOptions& camera);

/// The path's ground track from the first to the last frame, every `step_m` (and its end).
std::vector<Eigen::Vector2d> PathPolyline(const PathOptions& path, double step_m);

/// True rover poses of the frames, and at `rate_hz` in between (for odometry and tf).
std::vector<RoverPose> FramePoses(const PathOptions& path, const TerrainWorld& world);
std::vector<RoverPose> DensePoses(const PathOptions& path, const TerrainWorld& world,
                                  double rate_hz);

/// Drifting odometry: the pose of base_link in the odom frame (odom = world at the first pose),
/// with scale error, heading drift and white noise from `options`. Deterministic in `seed`.
std::vector<RoverPose> SimulateOdometry(const std::vector<RoverPose>& truth,
                                        const OdometryOptions& options, uint64_t seed);

/// The camera's odometry pose (odom from the optical frame) at each of `frames`' times, where
/// `odometry` is SimulateOdometry of `dense` (DensePoses holds every frame's time). "" or which
/// frame has no odometry pose.
std::string OdometryCameraPoses(const std::vector<RoverPose>& frames, const std::vector<RoverPose>& dense,
                                const std::vector<RoverPose>& odometry, const Eigen::Isometry3d& base_from_camera,
                                std::vector<Eigen::Isometry3d>* T_odom_cameras);

/// One reading of the simulator's gyro: base_link's angular velocity (rad/s, as measured) held
/// from time_s to the next reading, and its white noise's sigma per reading (rad/s).
struct GyroReading {
  double time_s = 0.0;
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();
  double noise_rad_per_s = 0.0;
};
/// The gyro along `dense` true poses (DensePoses), one reading per pose but the last: the true
/// yaw rate over the step to the next pose (the rover stays level), the planet's rotation in
/// base_link (the world is east-north-up), the grade's constant bias about z, and white rate
/// noise of density ARW (per reading ARW / sqrt(dt)). Deterministic in `seed`.
std::vector<GyroReading> SimulateGyro(const std::vector<RoverPose>& dense, const OdometryOptions& odometry,
                                      uint64_t seed);

/// A contact sheet: the given frames (mono) over their colour-mapped depths, scaled to `width`.
cv::Mat ContactSheet(const std::vector<RenderedFrame>& frames, const std::string& title, int width);

}  // namespace wide_baseline_stereo
