# Overlay for the paper's Rocky 8 pair (paper 000, section 5): desert_ridge's frames are 2.5 m
# apart, and a 4.5 m minimum baseline makes the nodelet pair frames 0 and 2, 5 m apart.
#   roslaunch wide_baseline_stereo rover.launch params:=$(rospack find wide_baseline_stereo)/config/desert_ridge_5m.yaml
#   scripts/demo desert_ridge_5m
buffer:
  min_baseline_m: 4.5
