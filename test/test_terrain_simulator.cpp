// The simulator's truth is exact: depth lies on the mesh, K[R|t] projects where the image
// shows, views agree photometrically outside occlusions, odometry drifts as configured, and
// the same seed gives the same bytes.
#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

namespace wbs = wide_baseline_stereo;

namespace {

constexpr int kSeed = 5;

// A small, fast version of the Mars Yard scenario (320x240).
wbs::ScenarioOptions SmallMarsYard() {
  wbs::ScenarioOptions scenario;
  EXPECT_EQ(scenario.LoadYaml(std::string(WBS_CONFIG_DIR) + "/scenarios/mars_yard.yaml"), "");
  scenario.terrain.seed = kSeed;
  scenario.camera.width = 320;
  scenario.camera.height = 240;
  scenario.camera.noise_sigma_dn = 1.0;
  return scenario;
}

struct Scene {
  wbs::ScenarioOptions scenario;
  std::unique_ptr<wbs::TerrainWorld> world;
  std::vector<wbs::RoverPose> poses;
  Eigen::Isometry3d base_from_camera;

  explicit Scene(const wbs::ScenarioOptions& options) : scenario(options) {
    EXPECT_EQ(scenario.Check(), "");
    world = std::make_unique<wbs::TerrainWorld>(scenario.terrain,
                                                wbs::PathPolyline(scenario.path, 0.5));
    poses = wbs::FramePoses(scenario.path, *world);
    base_from_camera = wbs::BaseFromCamera(scenario.camera);
  }
  Eigen::Isometry3d WorldFromCamera(size_t i) const {
    return poses[i].world_from_base() * base_from_camera;
  }
  wbs::RenderedFrame Render(size_t i) const {
    return wbs::RenderFrame(*world, scenario.camera, WorldFromCamera(i), kSeed * 1000 + i);
  }
};

Eigen::Vector3d BackProject(const Eigen::Matrix3d& K, const Eigen::Isometry3d& world_from_camera,
                            double u, double v, double depth) {
  const Eigen::Vector3d ray((u - K(0, 2)) / K(0, 0), (v - K(1, 2)) / K(1, 1), 1.0);
  return world_from_camera * (depth * ray);
}

double Bilinear(const cv::Mat& image, double x, double y) {
  cv::Mat patch;
  cv::getRectSubPix(image, {1, 1}, cv::Point2f(static_cast<float>(x), static_cast<float>(y)), patch,
                    CV_32F);
  return patch.at<float>(0, 0);
}

}  // namespace

TEST(TerrainSimulator, ScenarioFilesLoadAndPassTheirChecks) {
  for (const char* name : {"mars_yard", "desert_ridge", "crater"}) {
    wbs::ScenarioOptions scenario;
    EXPECT_EQ(scenario.LoadYaml(std::string(WBS_CONFIG_DIR) + "/scenarios/" + name + ".yaml"), "");
    EXPECT_EQ(scenario.name, name);
    EXPECT_EQ(scenario.Check(), "") << name;
  }
  wbs::ScenarioOptions bad;
  bad.terrain.far_feature = "volcano";
  EXPECT_NE(bad.Check().find("far_feature"), std::string::npos);
  bad = wbs::ScenarioOptions();
  bad.path.shape = "waypoints";
  bad.path.waypoints = "1,2; 3";
  EXPECT_NE(bad.Check().find("waypoints"), std::string::npos);
  bad = wbs::ScenarioOptions();
  bad.camera.supersampling = 9;
  EXPECT_NE(bad.Check().find("supersampling"), std::string::npos);
}

TEST(TerrainSimulator, DepthLiesOnTheMeshAndProjectsWhereKRtSays) {
  const Scene scene(SmallMarsYard());
  const wbs::RenderedFrame frame = scene.Render(0);
  const Eigen::Matrix3d K = scene.scenario.camera.K();
  const Eigen::Isometry3d world_from_camera = scene.WorldFromCamera(0);
  const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
  // OpenCV's projection is the independent implementation of K [R | t].
  cv::Mat rvec, tvec, camera_matrix;
  cv::Mat rotation(3, 3, CV_64F), translation(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) rotation.at<double>(r, c) = camera_from_world.rotation()(r, c);
    translation.at<double>(r) = camera_from_world.translation()(r);
  }
  cv::Rodrigues(rotation, rvec);
  cv::Mat Kcv(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Kcv.at<double>(r, c) = K(r, c);
  }
  std::vector<cv::Point3d> points;
  std::vector<cv::Point2d> pixels;
  int on_surface = 0, tested = 0;
  double worst_height_error = 0.0;
  for (int v = 2; v < frame.depth.rows; v += 7) {
    for (int u = 3; u < frame.depth.cols; u += 7) {
      const float z = frame.depth.at<float>(v, u);
      if (!std::isfinite(z)) continue;
      const Eigen::Vector3d p = BackProject(K, world_from_camera, u, v, z);
      const double error = std::abs(p.z() - scene.world->MeshHeight(p.x(), p.y()));
      worst_height_error = std::max(worst_height_error, error / z);
      ++tested;
      on_surface += error <= 1e-5 * z + 1e-5;
      points.emplace_back(p.x(), p.y(), p.z());
      pixels.emplace_back(u, v);
    }
  }
  ASSERT_GT(tested, 500);
  EXPECT_EQ(on_surface, tested) << "worst |z - mesh(x, y)| / depth = " << worst_height_error;
  std::vector<cv::Point2d> projected;
  cv::projectPoints(points, rvec, translation, Kcv, cv::noArray(), projected);
  double worst = 0.0;
  for (size_t k = 0; k < points.size(); ++k) {
    worst = std::max(worst, std::hypot(projected[k].x - pixels[k].x, projected[k].y - pixels[k].y));
  }
  EXPECT_LT(worst, 0.05) << "px";
}

TEST(TerrainSimulator, ReprojectedDepthLandsOnTheSameSurfaceAndLooksTheSame) {
  const Scene scene(SmallMarsYard());
  const size_t a = 0, b = 5;  // 1 m baseline
  const wbs::RenderedFrame frame_a = scene.Render(a);
  const wbs::RenderedFrame frame_b = scene.Render(b);
  const Eigen::Matrix3d K = scene.scenario.camera.K();
  const Eigen::Isometry3d b_from_world = scene.WorldFromCamera(b).inverse();
  const cv::Mat inverse_depth_b = 1.0 / frame_b.depth;
  int visible = 0, consistent = 0;
  std::vector<double> residuals;
  for (int v = 4; v < frame_a.depth.rows - 4; v += 2) {
    for (int u = 4; u < frame_a.depth.cols - 4; u += 2) {
      const float z = frame_a.depth.at<float>(v, u);
      if (!std::isfinite(z)) continue;
      const Eigen::Vector3d in_b = b_from_world * BackProject(K, scene.WorldFromCamera(a), u, v, z);
      const Eigen::Vector3d pixel = K * in_b / in_b.z();
      if (pixel.x() < 2 || pixel.y() < 2 || pixel.x() > frame_b.depth.cols - 3 ||
          pixel.y() > frame_b.depth.rows - 3) {
        continue;
      }
      ++visible;
      // B's own depth there must agree; where it does not, A's point is occluded in B.
      // Inverse depth is bilinear-exact on planar patches.
      const double inverse_b = Bilinear(inverse_depth_b, pixel.x(), pixel.y());
      if (!(std::abs(1.0 / inverse_b - in_b.z()) < 0.002 * in_b.z())) continue;
      ++consistent;
      const double intensity_a = frame_a.mono.at<uint8_t>(v, u) / frame_a.gain;
      const double intensity_b = Bilinear(frame_b.mono, pixel.x(), pixel.y()) / frame_b.gain;
      residuals.push_back(intensity_a - intensity_b);
    }
  }
  ASSERT_GT(visible, 2000);
  EXPECT_GT(static_cast<double>(consistent) / visible, 0.9) << "most of A is visible in B";
  std::vector<double> absolute;
  double mean = 0.0;
  for (double r : residuals) {
    absolute.push_back(std::abs(r));
    mean += r;
  }
  mean /= residuals.size();
  std::nth_element(absolute.begin(), absolute.begin() + absolute.size() / 2, absolute.end());
  const double median = absolute[absolute.size() / 2];
  // Noise alone (sigma 1 DN in each image, and B interpolated) gives a median |r| of ~0.8 DN;
  // texture changes between views (foreshortening, sampling) add a little.
  std::cout << "photo-consistency: median |residual| " << median << " DN, mean " << mean
            << " DN over " << residuals.size() << " pixels\n";
  EXPECT_LT(median, 2.0);
  EXPECT_LT(std::abs(mean), 0.5);
}

TEST(TerrainSimulator, SameSeedSameBytesOtherSeedOtherImage) {
  const wbs::ScenarioOptions options = SmallMarsYard();
  const Scene first(options);
  const Scene second(options);
  const wbs::RenderedFrame a = first.Render(3);
  const wbs::RenderedFrame b = second.Render(3);
  EXPECT_EQ(cv::norm(a.mono, b.mono, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(std::memcmp(a.depth.data, b.depth.data, a.depth.total() * sizeof(float)), 0);
  wbs::ScenarioOptions other = options;
  other.terrain.seed = kSeed + 1;
  const Scene third(other);
  EXPECT_GT(cv::norm(a.mono, third.Render(3).mono, cv::NORM_L1) / a.mono.total(), 5.0);
}

TEST(TerrainSimulator, NoCracksBetweenMeshLevels) {
  // From 60 m up, looking down 30 degrees (the image top 6.6 degrees below the horizon): the
  // view crosses the fine/mid (25 m) and mid/far (400 m) seams, and every pixel must hit the
  // ground.
  wbs::ScenarioOptions options = SmallMarsYard();
  options.terrain.far_feature = "none";
  options.camera.mast_height_m = 60.0;
  options.camera.tilt_deg = 30.0;
  options.camera.hfov_deg = 60.0;
  options.camera.sky = false;
  const Scene scene(options);
  const wbs::RenderedFrame frame = scene.Render(0);
  double low = 0, high = 0;
  cv::minMaxLoc(frame.depth, &low, &high, nullptr, nullptr, frame.depth == frame.depth);
  EXPECT_GT(high, 400.0) << "the view reaches the far level";
  EXPECT_EQ(cv::countNonZero(frame.depth == frame.depth), frame.depth.rows * frame.depth.cols);
}

TEST(TerrainSimulator, DistortionIsApplied) {
  wbs::ScenarioOptions options = SmallMarsYard();
  options.camera.k1 = -0.3;
  const Scene scene(options);
  const wbs::RenderedFrame distorted = scene.Render(0);
  const wbs::RenderedFrame ideal = Scene(SmallMarsYard()).Render(0);
  // The centre is unchanged; the corners are pulled in (barrel).
  const int cu = options.camera.width / 2, cv = options.camera.height / 2;
  EXPECT_NEAR(distorted.depth.at<float>(cv, cu), ideal.depth.at<float>(cv, cu),
              0.01 * ideal.depth.at<float>(cv, cu));
  EXPECT_GT(cv::norm(distorted.mono, ideal.mono, cv::NORM_L1) / ideal.mono.total(), 2.0);
  // Interpolated depth stays on the surface wherever it is given.
  const Eigen::Matrix3d K = options.camera.K();
  int checked = 0, on_surface = 0;
  for (int v = 0; v < distorted.depth.rows; v += 5) {
    for (int u = 0; u < distorted.depth.cols; u += 5) {
      const float z = distorted.depth.at<float>(v, u);
      if (!std::isfinite(z)) continue;
      // Undistort the pixel to find its ray (k1 only; fixed-point iteration).
      const double xd = (u - K(0, 2)) / K(0, 0), yd = (v - K(1, 2)) / K(1, 1);
      double x = xd, y = yd;
      for (int k = 0; k < 20; ++k) {
        const double factor = 1.0 + options.camera.k1 * (x * x + y * y);
        x = xd / factor;
        y = yd / factor;
      }
      const Eigen::Vector3d p = scene.WorldFromCamera(0) * Eigen::Vector3d(x * z, y * z, z);
      ++checked;
      on_surface += std::abs(p.z() - scene.world->MeshHeight(p.x(), p.y())) < 2e-3 * z;
    }
  }
  ASSERT_GT(checked, 1000);
  EXPECT_GT(static_cast<double>(on_surface) / checked, 0.99);
}

TEST(TerrainSimulator, OdometryDriftMatchesItsSettings) {
  wbs::ScenarioOptions options;
  options.terrain.far_feature = "none";
  options.terrain.rock_density_per_m2 = 0.0;
  options.terrain.fine_cell_m = 0.5;
  options.path.frames = 101;
  options.path.spacing_m = 1.0;  // 100 m straight
  options.path.speed_mps = 1.0;
  options.odometry.drift_percent = 3.0;
  options.odometry.heading_drift_deg_per_m = 0.0;
  options.odometry.noise_xy_m = 0.01;
  options.odometry.noise_yaw_deg = 0.0;
  const Scene scene(options);
  const auto truth = wbs::DensePoses(options.path, *scene.world, options.odometry.rate_hz);
  const auto odometry = wbs::SimulateOdometry(truth, options.odometry, 11);
  ASSERT_EQ(odometry.size(), truth.size());
  // Scale: the odometry reports 3 % more distance. Noise: residual std ~ noise_xy_m.
  const double travelled = (truth.back().position - truth.front().position).head<2>().norm();
  const double reported = (odometry.back().position - odometry.front().position).head<2>().norm();
  EXPECT_NEAR(reported / travelled, 1.03, 0.001);
  double squares = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) {
    const double expected_x = truth.front().position.x() +
                              1.03 * (truth[i].position - truth.front().position).head<2>().norm();
    squares += std::pow(odometry[i].position.x() - expected_x, 2);
  }
  EXPECT_NEAR(std::sqrt(squares / truth.size()), 0.01, 0.002);

  // Heading drift: 0.5 deg/m over 100 m = 50 deg.
  options.odometry.drift_percent = 0.0;
  options.odometry.heading_drift_deg_per_m = 0.5;
  options.odometry.noise_xy_m = 0.0;
  const auto turning = wbs::SimulateOdometry(truth, options.odometry, 11);
  const double heading_error_deg = (turning.back().yaw_rad - truth.back().yaw_rad) * 180 / M_PI;
  EXPECT_NEAR(heading_error_deg, 50.0, 0.01);
  // And the seed makes the noise repeatable.
  options.odometry.noise_xy_m = 0.01;
  EXPECT_EQ(wbs::SimulateOdometry(truth, options.odometry, 3).back().position,
            wbs::SimulateOdometry(truth, options.odometry, 3).back().position);
}

TEST(TerrainSimulator, GyroGradesSetBiasAndRandomWalk) {
  wbs::OdometryOptions odometry;  // mems: 1.8 deg/h, 0.3 deg/sqrt(h), as before the grades
  EXPECT_EQ(odometry.Check(), "");
  EXPECT_NEAR(odometry.GyroBiasDegPerS(), 0.0005, 1e-15);
  EXPECT_NEAR(odometry.GyroNoiseDegPerSqrtS(), 0.005, 1e-15);
  odometry.gyro_grade = "tactical";  // 1 deg/h, 0.07 deg/sqrt(h)
  EXPECT_NEAR(odometry.GyroBiasDegPerS(), 1.0 / 3600, 1e-15);
  EXPECT_NEAR(odometry.GyroNoiseDegPerSqrtS(), 0.07 / 60, 1e-15);
  odometry.gyro_grade = "navigation";  // 0.1 deg/h, 0.02 deg/sqrt(h)
  EXPECT_NEAR(odometry.GyroBiasDegPerS(), 0.1 / 3600, 1e-15);
  EXPECT_NEAR(odometry.GyroNoiseDegPerSqrtS(), 0.02 / 60, 1e-15);
  EXPECT_EQ(odometry.Check(), "");
  // A grade sets both figures: giving one as well is a contradiction, named.
  odometry.gyro_bias_deg_per_s = 0.001;
  EXPECT_NE(odometry.Check().find("gyro_grade custom"), std::string::npos) << odometry.Check();
  odometry.gyro_grade = "custom";
  EXPECT_EQ(odometry.Check(), "");
  EXPECT_NEAR(odometry.GyroBiasDegPerS(), 0.001, 1e-15);
  odometry.gyro_grade = "ring_laser";
  EXPECT_NE(odometry.Check().find("gyro_grade must be"), std::string::npos);
  odometry.gyro_grade = "mems";
  odometry.gyro_bias_deg_per_s = 0.0005;
  odometry.latitude_deg = 95;
  EXPECT_NE(odometry.Check().find("latitude_deg"), std::string::npos);
}

TEST(TerrainSimulator, PathShapes) {
  wbs::PathOptions arc;
  arc.shape = "arc";
  arc.arc_radius_m = 10.0;
  arc.frames = 5;
  arc.spacing_m = M_PI * 10.0 / 4.0;  // quarter turns
  const auto points = wbs::PathPolyline(arc, 100.0);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_NEAR(points.back().x(), 0.0, 1e-9);  // half a circle: back at x = 0, y = 2R
  EXPECT_NEAR(points.back().y(), 20.0, 1e-9);
  wbs::PathOptions waypoints;
  waypoints.shape = "waypoints";
  waypoints.waypoints = "3,4; 3,10";
  waypoints.frames = 3;
  waypoints.spacing_m = 5.0;
  ASSERT_EQ(waypoints.Check(), "");
  const auto track = wbs::PathPolyline(waypoints, 5.0);
  EXPECT_NEAR(track[1].x(), 3.0, 1e-9);
  EXPECT_NEAR(track[1].y(), 4.0, 1e-9);
  EXPECT_NEAR(track[2].y(), 9.0, 1e-9);
  waypoints.frames = 4;  // 15 m > 11 m of path
  EXPECT_NE(waypoints.Check(), "");
}
