<library path="lib/libwide_baseline_stereo_nodelet">
  <class name="wide_baseline_stereo/WideBaselineStereoNodelet"
         type="wide_baseline_stereo::WideBaselineStereoNodelet" base_class_type="nodelet::Nodelet">
    <description>
      Wide-baseline stereo from one mast camera and odometry: buffers frames until the baseline
      is wide enough, refines the motion, rectifies, matches densely and publishes the cloud.
    </description>
  </class>
</library>
