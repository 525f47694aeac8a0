<launch>
  <!-- Scores a bag with SCDQEM and publishes the results on ~pair_score and ~dataset_score
       (latched), e.g.  roslaunch wide_baseline_stereo score_bag.launch bag:=/abs/path.bag
       then  rostopic echo /scdqem_scorer/dataset_score  -->
  <arg name="bag" default="" doc="bag file(s) to score (absolute paths, space separated)"/>
  <arg name="config" default="$(find wide_baseline_stereo)/config/scorer.yaml"
       doc="defaults; sections scdqem: and bag:"/>
  <arg name="detector" default="surf" doc="surf | sift | akaze | orb"/>
  <arg name="json" default="/tmp/scdqem_scores.json" doc="JSON report path"/>
  <arg name="linger" default="-1" doc="seconds to stay up after scoring; negative = until shutdown"/>
  <arg name="extra_args" default="" doc="any further scdqem_scorer options"/>
  <node pkg="wide_baseline_stereo" type="scdqem_scorer" name="scdqem_scorer" output="screen"
        args="$(arg bag) --config $(arg config) --detector $(arg detector) --json $(arg json)
              --publish --linger $(arg linger) $(arg extra_args)"/>
</launch>
