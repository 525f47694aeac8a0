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
  lk_affine_radius_px: 10        # each tracked correspondence re-fitted with an affine warp: 30-40 m of
                                 # baseline shear the 21 px window (the bundle's RMS residual 0.067 ->
                                 # 0.028 px). 20 seeds, motion only, rotation median / p90: 0.037 / 0.081
                                 # -> 0.023 / 0.043 deg (held-out seeds 21-40: 0.035 / 0.081 -> 0.018 /
                                 # 0.043); radius 7 and 15 gained less (docs/motion_refinement.md)
  lk_covariance_scale: 4.0       # with the refit and the rover's Cauchy scale (lk_loss_scale_ratio 0.75):
                                 # motion error / stated sigma RMS over 20 seeds 0.94-1.29 on the five
                                 # axes (yaw 1.05; held-out 0.90-1.70, yaw 1.01); 3.0 left yaw at 1.40
  lk_direction_covariance_scale: 1.2  # 20 seeds, centre y / z error / sigma RMS 1.05 / 1.29 -> 0.87 / 1.07
                                 # (the near instance's 1.6 would give about 0.66 / 0.81)
range:
  min_depth_m: 150               # the searched disparities stop at f B / 150 m (a 30 m pair: 580 px)
dense:
  sgm_min_correlation: 0.7       # the ground under the mast lies far beyond the searched range here
                                 # (nearer than 150 m); at 0.5 a rock's crest 10-14 m away kept two
                                 # islands matched at 1.5 km (range_benchmark desert_ridge_far, 20
                                 # pairs: 10-30 m 179 points, all beyond 5 sigma; none at 0.7, which
                                 # costs 0.2 % of the 300-1000 m points and 0.3 % at 1-3 km)
