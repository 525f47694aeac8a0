# SCDQEM scorer defaults. Mirrors ScdqemOptions (include/wide_baseline_stereo/scdqem.h) and
# BagScoringOptions (src/ros/bag_scoring.h), and test_options and test_bag_scoring keep them equal.
# Any key can be overridden on the command line: --h-threshold-px 3, --detector sift, ...
scdqem:
  detector: surf                 # surf | sift | akaze | orb (paper default SURF)
  hessian_threshold: 400         # SURF det(H) threshold (paper 400)
  surf_octaves: 4
  surf_octave_layers: 3
  surf_upright: false            # true = U-SURF (no orientation)
  max_features: 0                # SIFT/ORB keypoint cap; 0 = detector default
  ratio_test: 0                  # 0 = plain best match (paper); e.g. 0.8 = Lowe ratio test
  cross_check: false             # keep only mutual best matches
  h_threshold_px: 5              # H in px (matches with |y_left - y_right| > H are discarded)
  occlusion_rule: ordering       # ordering (u_c <= u + tol) | equality (|u_c - u| <= tol, Eq. 4 as printed)
  occlusion_tolerance_px: 0      # px, Eq. 4 slack (x occluded if some x_c > x has x_c - d_c <= x - d + tol)
  occlusion_min_fraction: 0      # C below this fraction of |G| counts as empty (0 = literal)
  gt_undefined_at_or_below: 0    # px; GT values <= this, NaN and inf are undefined
  mask_occluded_value: 128       # occlusion-mask value meaning "occluded"
  cpl_reading: intersect         # intersect = |G ∩ A| / |A|; literal = |G \ C| / |A|
  sdc_formula: stddev            # stddev = 1/(1+std AVDISC); printed = Eq. 3 as printed
bag:
  left_topic: /stereo/left/image_rect
  right_topic: /stereo/right/image_rect
  disparity_topic: /stereo/left/disparity_gt
  occlusion_mask_topic: /stereo/left/occlusion_mask
  pair_label_topic: /stereo/pair_label  # std_msgs/String at the pair's stamp: its name; "" = none
  stamp_tolerance_s: 0.005       # s, max stamp gap when pairing left, right, GT and mask
  occlusion_map_dir: ""          # "" = off; else writes <index>_occlusion.png there
  pairs_at_once: 1               # pairs scored at once, one thread each (2: both hyperthreads)
