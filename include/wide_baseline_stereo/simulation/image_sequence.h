#pragma once
// Real image sequences with known camera poses, as the simulator's bags hold them: the readers
// of three common pose formats, poses interpolated in time, and odometry drifted from them.
// Poses are world_from_camera in the optical frame (x right, y down, z ahead), metres.

#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct StampedPose {
  double stamp_s = 0.0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

struct SequenceCamera {
  Eigen::Matrix3d K = Eigen::Matrix3d::Zero();  // px; zero = not known
  int width = 0, height = 0;                    // px; 0 = take the images' size
  std::vector<double> distortion;               // plumb_bob k1 k2 p1 p2 k3; empty = none
  bool valid() const { return K(0, 0) > 0 && K(1, 1) > 0; }
};

struct SequenceFrame {
  std::string image_path;
  double stamp_s = 0.0;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
};

struct ImageSequence {
  SequenceCamera camera;              // not valid() where the format carries no intrinsics (tum)
  std::vector<SequenceFrame> frames;  // in time order
};

/// Where the readers put the frames in time: strecha and colmap carry no stamps, so frame i is
/// at start_s + i / rate_hz (images in name order); tum takes its stamps from the trajectory.
struct SequenceTiming {
  double start_s = 1000.0;  // s; ROS time 0 means "unset", so the first frame is later
  double rate_hz = 1.0;
  std::string Check() const;
};

/// `format` strecha: POSES is the folder of `<image file name>.camera` files (K, distortion,
/// R camera-to-world, C), as Strecha et al. (2008) publish them.
/// colmap: POSES is the folder of a text model (images.txt, cameras.txt) or its images.txt;
/// images.txt holds world-to-camera quaternions (QW QX QY QZ TX TY TZ). One camera only.
/// tum: POSES is `stamp tx ty tz qx qy qz qw` lines (camera-to-world); images whose names are
/// numbers are stamps, and their pose is interpolated; otherwise image i takes line i.
/// Images are the .png, .jpg, .jpeg, .pgm, .ppm, .tif and .bmp files of `images_dir`.
/// Returns "" or what is wrong, naming the file and line.
std::string ReadImageSequence(const std::string& format, const std::string& images_dir,
                              const std::string& poses, const SequenceTiming& timing,
                              ImageSequence* sequence);

/// A Strecha et al. (2008) `.camera` file: K (3 lines), distortion (1), R camera-to-world (3),
/// C the centre in the world (1), and optionally `width height`. "" or what is wrong.
std::string ReadStrechaCamera(const std::string& path, SequenceCamera* camera,
                              Eigen::Isometry3d* world_from_camera);
/// The same, K only; false if it cannot be read.
bool ReadStrechaCamera(const std::string& path, Eigen::Matrix3d* K,
                       Eigen::Isometry3d* world_from_camera);

/// `stamp tx ty tz qx qy qz qw` lines ('#' comments), in time order.
std::string ReadTumTrajectory(const std::string& path, std::vector<StampedPose>* poses);

/// Linear in position, spherical in rotation; `fraction` in [0, 1].
Eigen::Isometry3d InterpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                  double fraction);

/// The poses at `stamp_s`, interpolated; false outside [front, back] of `poses` (sorted).
bool PoseAtStamp(const std::vector<StampedPose>& poses, double stamp_s, Eigen::Isometry3d* pose);

/// The poses at `rate_hz` from the first to the last stamp, with every original stamp kept.
std::vector<StampedPose> ResamplePoses(const std::vector<StampedPose>& poses, double rate_hz);

/// The camera is base_link's origin, looking along base x (REP-103 body: x ahead, z up).
Eigen::Isometry3d OpticalFromBody();

/// Dead reckoning on 6-DoF poses (world_from_base) with the simulator's model: each step's
/// length scaled by 1 + drift_percent / 100, a heading error about base z that grows by
/// heading_drift_deg_per_m per metre, and white noise (noise_xy_m on each axis, noise_yaw_deg
/// about z) on each reported pose. The odom frame is the world at the first pose.
std::vector<StampedPose> DriftingOdometry(const std::vector<StampedPose>& world_from_base,
                                          const OdometryOptions& options, uint64_t seed);

/// K for images resized from `from` to `to` pixels (pixel centres stay pixel centres).
Eigen::Matrix3d ScaledIntrinsics(const Eigen::Matrix3d& K, int from_width, int from_height,
                                 int to_width, int to_height);

}  // namespace wide_baseline_stereo
