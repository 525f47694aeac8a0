<launch>
  <!-- The wide-baseline stereo nodelet in a nodelet manager, as on the rover:
         roslaunch wide_baseline_stereo rover.launch image:=/mast_camera/image_raw
       Outputs under /$(arg name)/: left/image_rect, right/image_rect (+ camera_info),
       disparity, disparity_std, points2, motion, matches; diagnostics on /diagnostics. -->
  <arg name="name" default="wide_baseline_stereo" doc="nodelet name: the outputs' namespace"/>
  <arg name="manager" default="wide_baseline_stereo_manager" doc="nodelet manager to load into"/>
  <arg name="start_manager" default="true" doc="false: load into a manager that already runs"/>
  <arg name="image" default="/mast_camera/image_raw" doc="camera image topic"/>
  <arg name="camera_info" default="/mast_camera/camera_info" doc="its camera_info topic"/>
  <arg name="odom" default="/odom" doc="nav_msgs/Odometry topic (odom_source topic)"/>
  <arg name="odom_source" default="topic" doc="topic | tf"/>
  <arg name="imu" default="/imu" doc="sensor_msgs/Imu topic, read where imu.enabled is true"/>
  <arg name="odom_frame" default="odom" doc="odometry frame; the cloud is published in it"/>
  <arg name="camera_frame" default="" doc="camera optical frame; empty = the image's frame_id"/>
  <arg name="base_frame" default="" doc="odometry child frame; empty = the Odometry's child_frame_id"/>
  <arg name="params" default="" doc="YAML overlay over config/wide_baseline_stereo.yaml, loaded last"/>
  <arg name="output" default="screen"/>
  <arg name="far" default="false"
       doc="true: a second instance for far terrain (config/far_terrain.yaml: the accuracy policy's long baseline) in the same manager, its own buffer and outputs under /$(arg name)_far/"/>
  <arg name="far_params" default="$(find wide_baseline_stereo)/config/far_terrain.yaml" doc="the far instance's overlay"/>
  <arg name="terrain_map" default="false"
       doc="true: TerrainMapNodelet in the same manager fuses every pair into one elevation map: /$(arg name)_terrain_map/terrain_map, terrain_occupancy, ~save"/>
  <arg name="terrain_map_params" default="$(find wide_baseline_stereo)/config/terrain_map.yaml" doc="the map's cell size and window"/>
  <arg name="terrain_map_save" default="terrain_dem" doc="the map's file prefix (~save and shutdown)"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
        output="$(arg output)"/>
  <node pkg="nodelet" type="nodelet" name="$(arg name)"
        args="load wide_baseline_stereo/WideBaselineStereoNodelet $(arg manager)" output="$(arg output)">
    <rosparam command="load" file="$(find wide_baseline_stereo)/config/wide_baseline_stereo.yaml"/>
    <param name="odom_source" value="$(arg odom_source)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="camera_frame" value="$(arg camera_frame)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <rosparam if="$(eval arg('params') != '')" command="load" file="$(arg params)"/>
    <remap from="image" to="$(arg image)"/>
    <remap from="image/compressed" to="$(arg image)/compressed"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
    <remap from="odom" to="$(arg odom)"/>
    <remap from="imu" to="$(arg imu)"/>
  </node>
  <node if="$(arg far)" pkg="nodelet" type="nodelet" name="$(arg name)_far"
        args="load wide_baseline_stereo/WideBaselineStereoNodelet $(arg manager)" output="$(arg output)">
    <rosparam command="load" file="$(find wide_baseline_stereo)/config/wide_baseline_stereo.yaml"/>
    <param name="odom_source" value="$(arg odom_source)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="camera_frame" value="$(arg camera_frame)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <rosparam if="$(eval arg('params') != '')" command="load" file="$(arg params)"/>
    <rosparam command="load" file="$(arg far_params)"/>
    <remap from="image" to="$(arg image)"/>
    <remap from="image/compressed" to="$(arg image)/compressed"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
    <remap from="odom" to="$(arg odom)"/>
    <remap from="imu" to="$(arg imu)"/>
  </node>
  <node if="$(arg terrain_map)" pkg="nodelet" type="nodelet" name="$(arg name)_terrain_map"
        args="load wide_baseline_stereo/TerrainMapNodelet $(arg manager)" output="$(arg output)">
    <rosparam command="load" file="$(arg terrain_map_params)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="save_prefix" value="$(arg terrain_map_save)"/>
    <param name="save_on_shutdown" value="true"/>
    <remap from="points2" to="/$(arg name)/points2"/>
    <remap from="motion" to="/$(arg name)/motion"/>
  </node>
</launch>
