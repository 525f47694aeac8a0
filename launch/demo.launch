<launch>
  <!-- Plays a simulator bag (terrain_simulator) into the nodelet, records its outputs and,
       with summary_dir, writes the demo outputs scored against the bag's ground truth:
         roslaunch wide_baseline_stereo demo.launch bag:=/tmp/mars_yard.bag summary_dir:=/tmp/out
       rviz:=true also opens config/wide_baseline_stereo.rviz; terrain_map:=true runs the terrain
       map nodelet too, whose map rviz shows (the "Terrain map" displays). -->
  <arg name="bag" default="" doc="simulator bag (absolute path)"/>
  <arg name="rate" default="1" doc="rosbag play rate"/>
  <arg name="record" default="" doc="bag to record the outputs into; empty = none"/>
  <arg name="summary_dir" default="" doc="folder for summary.json, points.ply, disparity.png, rectified pair"/>
  <arg name="rviz" default="false"/>
  <arg name="rviz_config" default="$(find wide_baseline_stereo)/config/wide_baseline_stereo.rviz"
       doc="config/follow_camera.rviz looks about 12 m ahead of base_link, wherever the camera goes"/>
  <arg name="params" default="" doc="YAML overlay for the nodelet"/>
  <arg name="name" default="wide_baseline_stereo"/>
  <arg name="terrain_map" default="false" doc="true: TerrainMapNodelet beside the stereo one (rover.launch terrain_map)"/>

  <param name="use_sim_time" value="true"/>
  <include file="$(find wide_baseline_stereo)/launch/rover.launch">
    <arg name="name" value="$(arg name)"/>
    <arg name="params" value="$(arg params)"/>
    <arg name="terrain_map" value="$(arg terrain_map)"/>
  </include>
  <node pkg="rosbag" type="play" name="play" args="--clock --delay 3 --rate $(arg rate) $(arg bag)"/>
  <node if="$(eval arg('record') != '')" pkg="rosbag" type="record" name="record"
        args="-O $(arg record) /$(arg name)/motion /$(arg name)/points2 /$(arg name)/disparity
              /$(arg name)/left/image_rect /$(arg name)/right/image_rect /$(arg name)/left/camera_info
              /$(arg name)/right/camera_info /diagnostics"/>
  <!-- Ends the launch once the bag has played and every pair formed has been processed. -->
  <node if="$(eval arg('summary_dir') != '')" pkg="wide_baseline_stereo" type="demo_summary"
        name="demo_summary" required="true" output="screen"
        args="--truth-bag $(arg bag) --out $(arg summary_dir) --nodelet /$(arg name)"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(arg rviz_config)"/>
</launch>
