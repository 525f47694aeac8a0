#pragma once
// TerrainMapNodelet: fuses every pair the stereo nodelet publishes (points2, with its motion
// message for the camera it was seen from) into one TerrainMap, and publishes it latched as
// `terrain_map` (PointCloud2 of cell centres: x y z z_std count, in odom_frame) and
// `terrain_occupancy` (nav_msgs/OccupancyGrid: 0 known, 100 conflicting pairs, -1 unknown). The
// service `~save` (std_srvs/Trigger) writes <save_prefix>.tif / .png / _std.png, and so does
// shutdown with save_on_shutdown. The window is fixed around the first pair's camera, so memory
// is bounded; terrain outside it is left out.

#include "wide_baseline_stereo/mapping/terrain_map.h"

#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <wide_baseline_stereo/WideBaselineMotion.h>

#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace wide_baseline_stereo {

class TerrainMapNodelet : public nodelet::Nodelet {
 public:
  TerrainMapNodelet() = default;
  ~TerrainMapNodelet() override;

 private:
  void onInit() override;
  void OnCloud(const sensor_msgs::PointCloud2ConstPtr& cloud);
  void OnMotion(const WideBaselineMotion::ConstPtr& motion);
  // With mutex_ held.
  void Fuse(const sensor_msgs::PointCloud2& cloud, const Eigen::Vector3d& camera);
  void PublishMap();
  std::string SaveFiles();
  bool OnSave(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);

  std::mutex mutex_;  // every callback and the service take it
  TerrainMapOptions options_;
  std::string odom_frame_ = "odom", save_prefix_;
  bool save_on_shutdown_ = false;
  std::unique_ptr<TerrainMap> map_;
  std::map<double, Eigen::Vector3d> cameras_;                    // by the pair's stamp, the last 50
  std::map<double, sensor_msgs::PointCloud2ConstPtr> waiting_;   // clouds before their motion, the last 5
  ros::Subscriber cloud_subscriber_, motion_subscriber_;
  ros::Publisher map_publisher_, occupancy_publisher_;
  ros::ServiceServer save_service_;
};

}  // namespace wide_baseline_stereo
