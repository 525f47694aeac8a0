<library path="lib/libwide_baseline_stereo_nodelet">
  <class name="wide_baseline_stereo/WideBaselineStereoNodelet"
         type="wide_baseline_stereo::WideBaselineStereoNodelet" base_class_type="nodelet::Nodelet">
    <description>
      Wide-baseline stereo from one mast camera and odometry: buffers frames until the baseline
      is wide enough, refines the motion, rectifies, matches densely and publishes the cloud.
    </description>
  </class>
  <class name="wide_baseline_stereo/TerrainMapNodelet"
         type="wide_baseline_stereo::TerrainMapNodelet" base_class_type="nodelet::Nodelet">
    <description>
      Fuses every pair's cloud (points2 and motion) into one elevation map with a sigma per cell:
      terrain_map (PointCloud2), terrain_occupancy (OccupancyGrid), ~save to a GeoTIFF.
    </description>
  </class>
</library>
