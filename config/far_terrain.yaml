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
  lk_covariance_scale: 2.0       # with 2.5 (the 5 m pairs' calibration) these pairs' yaw error / sigma
                                 # was 0.68 RMS over 20 seeds, with 1.7 the yaw's was 1.01 but the other
                                 # axes' 1.27-1.46; sigma scales linearly, 2.0 keeps all five in 0.7-1.3
  lk_loss_scale_ratio: 0         # least squares here: the Cauchy scale (0.75, lk_covariance_scale 4.0)
                                 # took seeds 1-20 at 0.5-2 km from 1.80 to 1.13 % but held-out seeds
                                 # 21-40 from 1.90 to 2.15 % (rotation median 0.035 -> 0.049 deg), and
                                 # the demo's four pairs from 0.029-0.122 to 0.045-0.161 deg
                                 # (docs/motion_refinement.md)
range:
  min_depth_m: 150               # the searched disparities stop at f B / 150 m (a 30 m pair: 580 px)
dense:
  sgm_min_correlation: 0.7       # the ground under the mast lies far beyond the searched range here
                                 # (nearer than 150 m); at 0.5 a rock's crest 10-14 m away kept two
                                 # islands matched at 1.5 km (range_benchmark desert_ridge_far, 20
                                 # pairs: 10-30 m 179 points, all beyond 5 sigma; none at 0.7, which
                                 # costs 0.2 % of the 300-1000 m points and 0.3 % at 1-3 km)
