#pragma once
// A rendered mars_yard pair for the tests that run the real chain on simulated frames.

#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"
#include "wide_baseline_stereo/simulation/terrain_simulator.h"

#include <Eigen/Geometry>

#include <cmath>
#include <memory>
#include <cstdint>
#include <string>

namespace wide_baseline_stereo {
namespace testing_scenes {

struct SimulatedPair {
  RenderedFrame frame0, frame1;
  PinholeCamera camera;
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();  // T_cam0_cam1
  Eigen::Isometry3d world_from_camera0 = Eigen::Isometry3d::Identity();
  std::shared_ptr<const TerrainWorld> world;  // the exact terrain (MeshHeight)
};

/// Frames `first` and `second` of config/scenarios/<name>.yaml, terrain seed `terrain_seed`, from
/// the scenario file in `config_dir`, at the scenario's own size (or 640x480 with `small`);
/// `noise_free` renders without sensor noise and exposure change.
inline SimulatedPair ScenarioPair(const std::string& config_dir, const std::string& name, int first, int second,
                                  uint64_t terrain_seed, bool small, bool noise_free = false) {
  ScenarioOptions scenario;
  scenario.LoadYaml(config_dir + "/scenarios/" + name + ".yaml");
  scenario.terrain.seed = terrain_seed;
  if (small) {
    scenario.camera.width = 640;
    scenario.camera.height = 480;
  }
  if (noise_free) {
    scenario.camera.noise_sigma_dn = 0;
    scenario.camera.exposure_sigma = 0;
  }
  const auto shared_world = std::make_shared<const TerrainWorld>(scenario.terrain, PathPolyline(scenario.path, 0.5));
  const TerrainWorld& world = *shared_world;
  const auto poses = FramePoses(scenario.path, world);
  const Eigen::Isometry3d base_from_camera = BaseFromCamera(scenario.camera);
  const Eigen::Isometry3d w0 = poses[first].world_from_base() * base_from_camera;
  const Eigen::Isometry3d w1 = poses[second].world_from_base() * base_from_camera;
  SimulatedPair pair;
  pair.frame0 = RenderFrame(world, scenario.camera, w0, 1);
  pair.frame1 = RenderFrame(world, scenario.camera, w1, 2);
  pair.truth = w0.inverse() * w1;
  pair.world_from_camera0 = w0;
  pair.world = shared_world;
  const Eigen::Matrix3d K = scenario.camera.K();
  pair.camera.fx = K(0, 0);
  pair.camera.fy = K(1, 1);
  pair.camera.cx = K(0, 2);
  pair.camera.cy = K(1, 2);
  pair.camera.width = scenario.camera.width;
  pair.camera.height = scenario.camera.height;
  return pair;
}

/// Frames 0 and `second` of config/scenarios/mars_yard.yaml (0.2 m apart each) at 640x480,
/// terrain seed 4 (or `terrain_seed`); `full_size`: the scenario's own 1024x768.
inline SimulatedPair MarsYardPair(const std::string& config_dir, int second, uint64_t terrain_seed = 4,
                                  bool full_size = false) {
  return ScenarioPair(config_dir, "mars_yard", 0, second, terrain_seed, !full_size);
}

/// `truth` with its rotation turned by `degrees` about the optical y axis (drifting heading).
inline Eigen::Isometry3d WithHeadingError(const Eigen::Isometry3d& truth, double degrees) {
  Eigen::Isometry3d prior = truth;
  prior.linear() = Eigen::AngleAxisd(degrees * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() * truth.linear();
  return prior;
}

}  // namespace testing_scenes
}  // namespace wide_baseline_stereo
