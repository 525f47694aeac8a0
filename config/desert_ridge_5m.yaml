# Overlay for the paper's Rocky 8 pair (paper 000, section 5): desert_ridge's frames are 2.5 m
# apart, and a 4.5 m minimum baseline makes the nodelet pair frames 0 and 2, 5 m apart.
#   roslaunch wide_baseline_stereo rover.launch params:=$(rospack find wide_baseline_stereo)/config/desert_ridge_5m.yaml
#   scripts/demo desert_ridge_5m
buffer:
  min_baseline_m: 4.5
dense:
  # The ground under the mast lies beyond the searched 512 px (nearer than 28 m at 5 m with a
  # 20 deg lens) and takes wrong disparities; 0.7 prunes them (range_benchmark desert_ridge_5m
  # --modes truth, 20 pairs, 10-30 m: 931 points, 59 % beyond 5 sigma at 0.5; 380, 0.8 % at 0.7)
  # and costs the 0.5-2 km band 0.25 % of its points.
  sgm_min_correlation: 0.7
