# Overlay for far terrain from images alone (0.5-2 km): the accuracy policy forms the pair whose
# predicted sigma_Z at 1 km is 2 %, with the yaw sigma the refinement states (about 0.035 deg
# for a 20 deg lens until pairs have measured theirs), which asks for about 30 m of baseline.
# Its overlap is judged at 500 m, so the foreground may leave the view.
#   roslaunch wide_baseline_stereo rover.launch params:=$(rospack find wide_baseline_stereo)/config/far_terrain.yaml
#   scripts/demo desert_ridge
# rover.launch far:=true starts this instance beside the near one (outputs under
# /wide_baseline_stereo_far/).
buffer:
  policy: accuracy
  target_distance_m: 1000
  target_range_std_m: 20
  max_baseline_m: 40
  yaw_std_deg: 0.035
  overlap_depth_m: 500
range:
  min_depth_m: 150               # the searched disparities stop at f B / 150 m (a 30 m pair: 580 px)
