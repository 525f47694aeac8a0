# Motion refinement defaults. Mirrors MotionOptions (include/wide_baseline_stereo/motion_refinement.h);
# test_core keeps the two equal. Override any key on the command line as --section.key value.
motion:
  min_matches: 12
high_pass:
  sigma_px: 6                    # Gaussian blur subtracted from the image (illumination)
forstner:
  window_radius_px: 3            # structure tensor over (2r+1)^2 px
  min_strength: 1                # w = det N / tr N in (DN/px)^2; 1 DN noise gives ~0.06
  min_roundness: 0.5             # q = 4 det N / (tr N)^2
  max_features: 256
  grid_columns: 16               # best feature per grid cell
  grid_rows: 16
  border_px: 24
matching:
  pyramid_levels: 4
  template_radius_px: 5          # SAD template (2r+1)^2 px at every level
  min_depth_m: 1                 # with the prior, predicts the search region
  max_depth_m: 5000
  prior_margin_px: 40
  candidates: 3                  # coarse candidates refined down the pyramid
  refine_radius_px: 2
  max_ambiguity: 0.85            # best / second-best SAD
  max_position_std_px: 0.3
  affine_refinement: true        # least-squares affine refinement; its covariance gives the std
  affine_radius_px: 7
  neighbours: 6
  max_neighbour_deviation_px: 25
  max_neighbour_deviation_ratio: 0.3
ransac:
  enabled: true
  threshold_px: 1
  confidence: 0.999
bundle:
  loss: cauchy                   # cauchy | huber | none
  loss_scale_px: 4               # deliberately large
  max_iterations: 50
  inlier_threshold_px: 2
  prior_rotation_sigma_deg: 0    # soft odometry prior; 0 = off (it biased rotation on far scenes)
  prior_direction_sigma_deg: 5
  match_sigma_px: 0.5
