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
dense_refinement:
  lk_max_parallax_px: 1000       # the policy's 30-40 m pairs put the ridge 100-200 px from infinity:
                                 # tracked from there plus the sparse median parallax, not left to the
                                 # sparse corners (20 seeds: rotation p90 0.137 -> 0.082 deg, max
                                 # 0.256 -> 0.085 deg; docs/accuracy.md)
  lk_loss_scale_px: 0.05         # the tracked bundle's Cauchy scale: these pairs' residuals are larger
                                 # than the 5 m pairs' (0.02 there); 20 seeds, 0.5-2 km 1.80 -> 1.11 %
                                 # (0.02: 1.43 %, 0.1: 1.43 %)
  lk_covariance_scale: 1.75      # with that loss: the five axes' error / sigma RMS 0.76-0.93 over 20
                                 # seeds, 0.5-2 km within 1 sigma 0.80 (2.0: 0.89, and 0.92 at 0.3-1 km)
range:
  min_depth_m: 150               # the searched disparities stop at f B / 150 m (a 30 m pair: 580 px)
