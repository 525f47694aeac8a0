// Real sequences: the three pose formats read the same cameras the same way, bad files are
// named with their line, and the odometry drifts as the simulator's model says.
#include "wide_baseline_stereo/simulation/image_sequence.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>

namespace wbs = wide_baseline_stereo;
namespace fs = std::filesystem;

namespace {

// Three cameras moving sideways and turning, world_from_camera.
std::vector<Eigen::Isometry3d> TruePoses() {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 3; ++i) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = (Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()) *
                     Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()))
                        .toRotationMatrix();
    pose.translation() = Eigen::Vector3d(1.5 * i, -0.2 * i, 10.0 + 0.3 * i);
    poses.push_back(pose);
  }
  return poses;
}

Eigen::Matrix3d TrueK() {
  Eigen::Matrix3d K;
  K << 500, 0, 319.5, 0, 505, 239.5, 0, 0, 1;
  return K;
}

// A folder with images/ of three 64x48 PNGs named `names`, returned.
std::string ImagesFolder(const std::string& name, const std::vector<std::string>& names) {
  const fs::path dir = fs::path(WBS_TEST_OUT) / ("sequence_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir / "images");
  for (const std::string& file : names)
    cv::imwrite((dir / "images" / file).string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(100)));
  return dir.string();
}

void ExpectSamePoses(const wbs::ImageSequence& sequence) {
  const std::vector<Eigen::Isometry3d> truth = TruePoses();
  ASSERT_EQ(sequence.frames.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_TRUE(sequence.frames[i].world_from_camera.isApprox(truth[i], 1e-9)) << "frame " << i;
  }
}

}  // namespace

TEST(ImageSequence, StrechaColmapAndTumReadTheSameCameras) {
  const std::vector<Eigen::Isometry3d> truth = TruePoses();
  const Eigen::Matrix3d K = TrueK();
  // Strecha: K, distortion, R camera-to-world, C, size.
  const std::string strecha = ImagesFolder("strecha", {"a.png", "b.png", "c.png"});
  fs::create_directories(strecha + "/cameras");
  int index = 0;
  for (const char* name : {"a.png", "b.png", "c.png"}) {
    std::ofstream file(strecha + "/cameras/" + name + ".camera");
    file << std::setprecision(17) << K << "\n0 0 0\n"
         << truth[index].rotation() << "\n"
         << truth[index].translation().transpose() << "\n640 480\n";
    ++index;
  }
  wbs::SequenceTiming timing;
  timing.rate_hz = 2.0;
  wbs::ImageSequence sequence;
  ASSERT_EQ(wbs::ReadImageSequence("strecha", strecha + "/images", strecha + "/cameras", timing,
                                   &sequence),
            "");
  ExpectSamePoses(sequence);
  EXPECT_TRUE(sequence.camera.K.isApprox(K, 1e-12));
  EXPECT_EQ(sequence.camera.width, 640);
  EXPECT_DOUBLE_EQ(sequence.frames[2].stamp_s, 1001.0);  // 1000 s + 2 frames at 2 Hz

  // COLMAP: world-to-camera quaternions, principal point with pixel centres at +0.5.
  const std::string colmap = ImagesFolder("colmap", {"a.png", "b.png", "c.png"});
  {
    std::ofstream cameras(colmap + "/cameras.txt");
    cameras << "# CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n1 PINHOLE 640 480 500 505 320 240\n";
    std::ofstream images(colmap + "/images.txt");
    images << "# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n" << std::setprecision(17);
    index = 0;
    for (const char* name : {"c.png", "a.png", "b.png"}) {  // any order; c is truth[2]
      const int pose = name[0] - 'a';
      const Eigen::Isometry3d camera_from_world = truth[pose].inverse();
      const Eigen::Quaterniond q(camera_from_world.rotation());
      const Eigen::Vector3d& t = camera_from_world.translation();
      images << ++index << " " << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << " "
             << t.x() << " " << t.y() << " " << t.z() << " 1 " << name << "\n"
             << "10.5 20.5 -1 30.5 40.5 7\n";
    }
  }
  ASSERT_EQ(wbs::ReadImageSequence("colmap", colmap + "/images", colmap, timing, &sequence), "");
  ExpectSamePoses(sequence);
  EXPECT_TRUE(sequence.camera.K.isApprox(K, 1e-12)) << sequence.camera.K;
  ASSERT_EQ(wbs::ReadImageSequence("colmap", colmap + "/images", colmap + "/images.txt", timing,
                                   &sequence),
            "");
  ExpectSamePoses(sequence);

  // TUM, one pose per image (names are not stamps): stamps from the file, no intrinsics.
  const std::string tum = ImagesFolder("tum", {"a.png", "b.png", "c.png"});
  {
    std::ofstream trajectory(tum + "/poses.txt");
    trajectory << "# timestamp tx ty tz qx qy qz qw\n" << std::setprecision(17);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Quaterniond q(truth[i].rotation());
      const Eigen::Vector3d& t = truth[i].translation();
      trajectory << 5.0 + i << " " << t.x() << " " << t.y() << " " << t.z() << " " << q.x() << " "
                 << q.y() << " " << q.z() << " " << q.w() << "\n";
    }
  }
  ASSERT_EQ(wbs::ReadImageSequence("tum", tum + "/images", tum + "/poses.txt", timing, &sequence),
            "");
  ExpectSamePoses(sequence);
  EXPECT_FALSE(sequence.camera.valid());
  EXPECT_DOUBLE_EQ(sequence.frames[1].stamp_s, 6.0);
}

TEST(ImageSequence, TumImagesNamedByStampTakeTheInterpolatedPose) {
  const std::string dir = ImagesFolder("tum_stamps", {"5.500000.png", "6.250000.png", "9.png"});
  std::ofstream(dir + "/poses.txt")
      << "5 0 0 0 0 0 0 1\n7 2 0 0 0 0 0.7071067811865476 0.7071067811865476\n";
  wbs::ImageSequence sequence;
  ASSERT_EQ(wbs::ReadImageSequence("tum", dir + "/images", dir + "/poses.txt",
                                   wbs::SequenceTiming(), &sequence),
            "");
  ASSERT_EQ(sequence.frames.size(), 2u) << "9 s lies beyond the trajectory";
  EXPECT_DOUBLE_EQ(sequence.frames[0].stamp_s, 5.5);
  EXPECT_NEAR(sequence.frames[0].world_from_camera.translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(sequence.frames[1].world_from_camera.translation().x(), 1.25, 1e-12);
  // Halfway along a 90 degree turn about z is 45 degrees.
  const Eigen::AngleAxisd turn(sequence.frames[1].world_from_camera.rotation());
  EXPECT_NEAR(turn.angle(), 0.625 * M_PI / 2, 1e-9);
}

TEST(ImageSequence, BadInputIsNamedWithItsFileAndLine) {
  const std::string dir = ImagesFolder("bad", {"a.png", "b.png"});
  wbs::ImageSequence sequence;
  const wbs::SequenceTiming timing;
  // A missing .camera file.
  std::string error = wbs::ReadImageSequence("strecha", dir + "/images", dir, timing, &sequence);
  EXPECT_NE(error.find("a.png.camera"), std::string::npos) << error;
  // A TUM line with a field missing, on line 2 (after a comment).
  std::ofstream(dir + "/poses.txt") << "# header\n1 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n";
  error = wbs::ReadImageSequence("tum", dir + "/images", dir + "/poses.txt", timing, &sequence);
  EXPECT_NE(error.find("poses.txt:2:"), std::string::npos) << error;
  // Stamps that go backwards.
  std::ofstream(dir + "/poses.txt") << "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n";
  error = wbs::ReadImageSequence("tum", dir + "/images", dir + "/poses.txt", timing, &sequence);
  EXPECT_NE(error.find("poses.txt:2:"), std::string::npos) << error;
  // COLMAP: two cameras for one mast camera, and a model it cannot map to plumb_bob.
  std::ofstream(dir + "/cameras.txt")
      << "1 PINHOLE 64 48 50 50 32 24\n2 PINHOLE 64 48 60 60 32 24\n";
  std::ofstream(dir + "/images.txt") << "1 1 0 0 0 0 0 0 1 a.png\n\n2 1 0 0 0 1 0 0 2 b.png\n\n";
  error = wbs::ReadImageSequence("colmap", dir + "/images", dir, timing, &sequence);
  EXPECT_NE(error.find("one mast camera"), std::string::npos) << error;
  std::ofstream(dir + "/cameras.txt") << "1 FISHEYE 64 48 50 32 24 0.1\n";
  error = wbs::ReadImageSequence("colmap", dir + "/images", dir, timing, &sequence);
  EXPECT_NE(error.find("cameras.txt:1: camera model FISHEYE"), std::string::npos) << error;
  // Unknown format, an empty folder, bad timing.
  EXPECT_NE(wbs::ReadImageSequence("kitti", dir + "/images", dir, timing, &sequence).find("kitti"),
            std::string::npos);
  fs::create_directories(dir + "/empty");
  EXPECT_NE(wbs::ReadImageSequence("tum", dir + "/empty", dir + "/poses.txt", timing, &sequence)
                .find("no images"),
            std::string::npos);
  wbs::SequenceTiming zero_rate;
  zero_rate.rate_hz = 0;
  EXPECT_NE(
      wbs::ReadImageSequence("strecha", dir + "/images", dir, zero_rate, &sequence).find("rate"),
      std::string::npos);
}

TEST(ImageSequence, ResamplingKeepsEveryFrameStamp) {
  std::vector<wbs::StampedPose> poses(2);
  poses[0].stamp_s = 10.0;
  poses[1].stamp_s = 10.97;
  poses[1].pose.translation() = Eigen::Vector3d(0.97, 0, 0);
  const std::vector<wbs::StampedPose> resampled = wbs::ResamplePoses(poses, 10.0);
  ASSERT_EQ(resampled.size(), 11u);  // 10.0, 10.1 ... 10.9, and 10.97
  EXPECT_DOUBLE_EQ(resampled.back().stamp_s, 10.97);
  EXPECT_NEAR(resampled[5].pose.translation().x(), 0.5, 1e-12);
}

// The 6-DoF model on a straight 10 m drive: 2 % scale error gives 10.2 m; 0.3 deg/m of heading
// drift turns the rover 3 deg; without drift or noise the odometry is the truth.
TEST(ImageSequence, OdometryDriftsAsTheSimulatorsModel) {
  std::vector<wbs::StampedPose> truth;
  for (int i = 0; i <= 100; ++i) {
    wbs::StampedPose pose;
    pose.stamp_s = 0.1 * i;
    pose.pose.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.pose.translation() =
        pose.pose.linear() * Eigen::Vector3d(0.1 * i, 0, 0) + Eigen::Vector3d(3, 4, 1);
    truth.push_back(pose);
  }
  wbs::OdometryOptions exact;
  exact.drift_percent = exact.heading_drift_deg_per_m = exact.noise_xy_m = exact.noise_yaw_deg = 0;
  const std::vector<wbs::StampedPose> same = wbs::DriftingOdometry(truth, exact, 1);
  ASSERT_EQ(same.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) EXPECT_TRUE(same[i].pose.isApprox(truth[i].pose, 1e-9));

  wbs::OdometryOptions scale = exact;
  scale.drift_percent = 2.0;
  const std::vector<wbs::StampedPose> longer = wbs::DriftingOdometry(truth, scale, 1);
  EXPECT_NEAR((longer.back().pose.translation() - longer.front().pose.translation()).norm(), 10.2,
              1e-9);

  wbs::OdometryOptions heading = exact;
  heading.heading_drift_deg_per_m = 0.3;
  const std::vector<wbs::StampedPose> turned = wbs::DriftingOdometry(truth, heading, 1);
  const Eigen::AngleAxisd error(truth.back().pose.rotation().transpose() *
                                turned.back().pose.rotation());
  EXPECT_NEAR(error.angle() * 180 / M_PI, 3.0, 1e-9);
  EXPECT_NEAR(std::abs(error.axis().z()), 1.0, 1e-9);  // about base z

  wbs::OdometryOptions noisy = exact;
  noisy.noise_xy_m = 0.01;
  const std::vector<wbs::StampedPose> noise = wbs::DriftingOdometry(truth, noisy, 3);
  double sum_squares = 0;
  for (size_t i = 0; i < truth.size(); ++i)
    sum_squares += (noise[i].pose.translation() - truth[i].pose.translation()).squaredNorm();
  EXPECT_NEAR(std::sqrt(sum_squares / (3.0 * truth.size())), 0.01, 0.002);  // white, per axis
}

TEST(ImageSequence, ScaledIntrinsicsKeepPixelCentres) {
  const Eigen::Matrix3d K = TrueK();
  const Eigen::Matrix3d third = wbs::ScaledIntrinsics(K, 640, 480, 320, 240);
  EXPECT_DOUBLE_EQ(third(0, 0), 250.0);
  EXPECT_DOUBLE_EQ(third(0, 2),
                   159.5);  // the centre of a 640 px image is the centre of a 320 px one
  EXPECT_DOUBLE_EQ(third(1, 2), 119.5);
  EXPECT_TRUE(wbs::ScaledIntrinsics(third, 320, 240, 640, 480).isApprox(K, 1e-12));
}

TEST(ImageSequence, TheCameraLooksAlongTheBodysX) {
  const Eigen::Isometry3d optical_from_body = wbs::OpticalFromBody();
  EXPECT_TRUE(
      (optical_from_body.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(
      (optical_from_body.linear() * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(optical_from_body.linear().determinant(), 1.0, 1e-12);
}
