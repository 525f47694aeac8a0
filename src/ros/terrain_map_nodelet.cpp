#include "terrain_map_nodelet.h"

#include "ros_parameters.h"
#include "cloud_conversions.h"
#include "wide_baseline_stereo/mapping/dem_files.h"

#include <nav_msgs/OccupancyGrid.h>
#include <pluginlib/class_list_macros.hpp>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <stdexcept>

namespace wide_baseline_stereo {

TerrainMapNodelet::~TerrainMapNodelet() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (save_on_shutdown_ && map_ && map_->pairs_added() > 0) {
    const std::string problem = SaveFiles();
    if (!problem.empty()) ROS_ERROR("terrain map not saved on shutdown: %s", problem.c_str());
  }
}

void TerrainMapNodelet::onInit() {
  ros::NodeHandle& node = getNodeHandle();
  ros::NodeHandle& private_node = getPrivateNodeHandle();
  std::string problem = LoadRosParameters(private_node, {{"terrain_map", options_.Fields()}});
  if (problem.empty()) problem = options_.Check();
  if (!problem.empty()) {
    NODELET_FATAL("bad parameter: %s; the terrain map does not start", problem.c_str());
    throw std::runtime_error("terrain map: bad parameter: " + problem);
  }
  private_node.param<std::string>("odom_frame", odom_frame_, "odom");
  private_node.param<std::string>("save_prefix", save_prefix_, "terrain_dem");
  private_node.param<bool>("save_on_shutdown", save_on_shutdown_, false);
  map_publisher_ = private_node.advertise<sensor_msgs::PointCloud2>("terrain_map", 1, true);
  occupancy_publisher_ = private_node.advertise<nav_msgs::OccupancyGrid>("terrain_occupancy", 1, true);
  save_service_ = private_node.advertiseService("save", &TerrainMapNodelet::OnSave, this);
  cloud_subscriber_ = node.subscribe("points2", 5, &TerrainMapNodelet::OnCloud, this);
  motion_subscriber_ = node.subscribe("motion", 50, &TerrainMapNodelet::OnMotion, this);
  NODELET_INFO("terrain map: %d x %d cells of %.2f m from %s and %s, saved to %s.tif", options_.cells,
               options_.cells, options_.cell_size_m, cloud_subscriber_.getTopic().c_str(),
               motion_subscriber_.getTopic().c_str(), save_prefix_.c_str());
}

void TerrainMapNodelet::OnMotion(const WideBaselineMotion::ConstPtr& motion) {
  if (!motion->ok) return;
  std::lock_guard<std::mutex> lock(mutex_);
  const double stamp = motion->header.stamp.toSec();
  cameras_[stamp] = LeftCameraCentre(*motion);
  while (cameras_.size() > 50) cameras_.erase(cameras_.begin());
  const auto waiting = waiting_.find(stamp);
  if (waiting == waiting_.end()) return;
  const sensor_msgs::PointCloud2ConstPtr cloud = waiting->second;
  waiting_.erase(waiting);
  Fuse(*cloud, cameras_[stamp]);
}

void TerrainMapNodelet::OnCloud(const sensor_msgs::PointCloud2ConstPtr& cloud) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!cloud->header.frame_id.empty() && cloud->header.frame_id != odom_frame_) {
    NODELET_WARN_THROTTLE(10, "terrain map: a cloud in '%s', not odom_frame '%s': skipped",
                          cloud->header.frame_id.c_str(), odom_frame_.c_str());
    return;
  }
  const double stamp = cloud->header.stamp.toSec();
  const auto camera = cameras_.find(stamp);
  if (camera != cameras_.end()) {
    Fuse(*cloud, camera->second);
    return;
  }
  // The stereo nodelet publishes a pair's cloud just before its motion message.
  waiting_[stamp] = cloud;
  while (waiting_.size() > 5) {
    NODELET_WARN_THROTTLE(10, "terrain map: no motion message for the cloud at %.3f s: skipped",
                          waiting_.begin()->first);
    waiting_.erase(waiting_.begin());
  }
}

void TerrainMapNodelet::Fuse(const sensor_msgs::PointCloud2& cloud, const Eigen::Vector3d& camera) {
  std::vector<MapPoint> points;
  std::string error;
  if (!MapPointsFromCloud(cloud, &points, &error)) {
    NODELET_WARN_THROTTLE(10, "terrain map: the cloud at %.3f s: %s: skipped", cloud.header.stamp.toSec(), error.c_str());
    return;
  }
  if (!map_) map_ = std::make_unique<TerrainMap>(options_, camera.head<2>());
  const int dropped_before = map_->dropped_cells();
  if (map_->Follow(camera.head<2>())) {
    NODELET_INFO("terrain map: the window follows the rover to (%.1f, %.1f) m; %d known cells left behind",
                 camera.x(), camera.y(), map_->dropped_cells() - dropped_before);
  }
  const int used = map_->AddPair(points, camera);
  NODELET_DEBUG("terrain map: pair at %.3f s, %d of %zu points", cloud.header.stamp.toSec(), used, points.size());
  PublishMap();
}

void TerrainMapNodelet::PublishMap() {
  const int n = map_->cells();
  sensor_msgs::PointCloud2 cloud;
  cloud.header.stamp = ros::Time::now();
  cloud.header.frame_id = odom_frame_;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2Fields(5, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32, "z_std", 1, sensor_msgs::PointField::FLOAT32,
                                "count", 1, sensor_msgs::PointField::FLOAT32);
  modifier.resize(map_->known_cells());
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z"), z_std(cloud, "z_std"),
      count(cloud, "count");
  nav_msgs::OccupancyGrid grid;
  grid.header = cloud.header;
  grid.info.map_load_time = cloud.header.stamp;
  grid.info.resolution = static_cast<float>(map_->cell_size_m());
  grid.info.width = grid.info.height = static_cast<uint32_t>(n);
  const Eigen::Vector2d corner = map_->CellCentre(0, 0) - 0.5 * map_->cell_size_m() * Eigen::Vector2d::Ones();
  grid.info.origin.position.x = corner.x();
  grid.info.origin.position.y = corner.y();
  grid.info.origin.orientation.w = 1.0;
  grid.data.assign(static_cast<size_t>(n) * n, -1);
  for (int row = 0; row < n; ++row) {
    for (int column = 0; column < n; ++column) {
      const TerrainCell& cell = map_->At(column, row);
      if (!cell.known()) continue;
      const Eigen::Vector2d centre = map_->CellCentre(column, row);
      *x = static_cast<float>(centre.x());
      *y = static_cast<float>(centre.y());
      *z = static_cast<float>(cell.height);
      *z_std = static_cast<float>(cell.height_std);
      *count = static_cast<float>(cell.points);
      ++x, ++y, ++z, ++z_std, ++count;
      grid.data[static_cast<size_t>(row) * n + column] = cell.conflict ? 100 : 0;
    }
  }
  map_publisher_.publish(cloud);
  occupancy_publisher_.publish(grid);
}

std::string TerrainMapNodelet::SaveFiles() {
  if (!map_) return "no pair has been mapped yet";
  return WriteDemFiles(save_prefix_, *map_, odom_frame_);
}

bool TerrainMapNodelet::OnSave(std_srvs::Trigger::Request& /*request*/, std_srvs::Trigger::Response& response) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string problem = SaveFiles();
  response.success = problem.empty();
  response.message = problem.empty() ? save_prefix_ + ".tif, .png and _std.png written (" +
                                           std::to_string(map_->known_cells()) + " cells from " +
                                           std::to_string(map_->pairs_added()) + " pairs)"
                                     : problem;
  return true;
}

}  // namespace wide_baseline_stereo

PLUGINLIB_EXPORT_CLASS(wide_baseline_stereo::TerrainMapNodelet, nodelet::Nodelet)
