# Parameters of the wide-baseline stereo nodelet (WideBaselineStereoNodelet) and of the
# wide_baseline_pair tool. The pipeline sections mirror the option structs of the core library
# (test_core keeps them equal, so a default lives in one place); units are in the key names.
# Loaded into the nodelet's private namespace by launch/rover.launch; overlay with
# params:=FILE.yaml. Offline tools take --section.key VALUE overrides of the same keys.

# ---- ROS interface (nodelet only) ----
odom_source: topic               # topic: nav_msgs/Odometry on odom; tf: odom_frame -> camera frame
odom_frame: odom                 # frame of the odometry and of the published cloud
camera_frame: ""                 # optical frame of the mast camera; "" = the image's frame_id
base_frame: ""                   # odometry child frame; "" = the Odometry's child_frame_id
image_transport: raw             # image_transport hint (Debian ships only the raw plugin)
compressed_input: false          # true: subscribe sensor_msgs/CompressedImage on image/compressed
                                 # and decode it with OpenCV
queue_size: 5                    # subscriber queues, messages
odom_history_s: 60               # odometry kept for interpolation at image stamps, s
max_odom_extrapolation_s: 0.2    # image stamps this far outside the odometry span still work, s
max_odom_wait_s: 1.0             # a frame newer than the odometry waits this long for it (wall), s
max_odom_speed_mps: 5            # faster odometry is a jump (reset): history and buffer cleared, m/s
tf_timeout_s: 0.1                # wait for tf at an image stamp, s
max_image_pixels: 16777216       # larger images are refused (or scaled down, below), px
scale_down_large_images: false   # true: images above max_image_pixels are halved until they fit
diagnostics_period_s: 1.0        # diagnostic_updater period, s
warn_throttle_s: 5.0             # same bad-input warning at most this often, s
publish_rectified_tf: true       # broadcast odom_frame -> <camera>_rectified at each pair's stamp,
                                 # so that rviz can place left/image_rect, disparity and the cloud
multithreaded_callbacks: false   # true: image, camera_info, odometry and imu callbacks on the
                                 # manager's worker threads (images decode while odometry arrives)
retained_heap_mib: 512           # freed memory glibc keeps for the next pair instead of returning
                                 # it to the kernel (each pair re-faulted ~40 ms of pages on
                                 # desert_ridge), MiB; 0 = glibc's default. Process-wide

# ---- Frame buffer and baseline policy (FrameBufferOptions) ----
buffer:
  policy: fixed                  # fixed: baseline in [min_baseline_m, max_baseline_m];
                                 # accuracy: B = Z^2 sigma_d / (f sigma_Z) at the target
  min_baseline_m: 1
  max_baseline_m: 10
  target_distance_m: 500         # accuracy: Z
  target_range_std_m: 25         # accuracy: sigma_Z wanted at Z
  disparity_std_px: 0.3          # accuracy: sigma_d of the matcher
  max_rotation_deg: 20           # pairs whose views turn more are skipped
  min_predicted_overlap: 0.4     # pairs sharing less of the image (at overlap_depth_m) are skipped
  overlap_depth_m: 50
  keyframe_spacing_m: 0.1        # frames closer than this to the last kept one are not kept
  min_pair_spacing_m: 0.5        # newer frames of successive pairs at least this far apart
  max_frames: 60
  max_age_s: 600

# ---- Optional gyro (GyroOptions): its integrated rotation is the bundle's rotation prior ----
imu:
  enabled: false                 # true: subscribe sensor_msgs/Imu on imu (mounting from tf)
  noise_deg_per_sqrt_s: 0.005    # angle random walk
  bias_deg_per_s: 0.0005         # residual bias after calibration (1.8 deg/h)
  max_gap_s: 0.25                # samples further apart leave a pair without the prior, s
  history_s: 120                 # samples kept, s
  planet_rate_deg_per_h: 15.041  # the planet's rotation, which the gyro measures and the prior
                                 # must not: Earth 15.041, Mars 14.62; 0 if the driver removes it
  latitude_deg: -999             # north positive; must be set with enabled (-999: not set)
  odom_x_from_east_deg: 0        # odom frame's x axis, CCW from east (REP-103 ENU: 0)
  heading_std_deg: 2             # odometry heading's sigma against the map, deg

# ---- Motion refinement (MotionOptions) ----
motion:
  min_matches: 12
  rematch_iterations: 2          # features matched again around the refined motion, bundle re-run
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
  sandwich_unit_residual: false  # the unit residual as sum(w^2 r^2) / sum(w), w the loss's weight (the tracked
                                 # bundle's robust solve sets it; the others are calibrated on the plain form)
  common_vertical_std_px: 0      # a vertical offset every match shares, px, in the covariance (the tracked
                                 # bundle's comes from dense_refinement.lk_common_vertical_std_px)
  direction_covariance_scale: 1  # the covariance's direction sigmas times this (the tracked bundle's comes
                                 # from dense_refinement.lk_direction_covariance_scale)
  max_iterations: 50
  inlier_threshold_px: 2
  prior_rotation_sigma_deg: 0    # soft odometry prior; 0 = off (it biased rotation on far scenes)
  prior_direction_sigma_deg: 1      # odometry's baseline direction: sqrt(this^2 + (per_m B)^2), deg
  prior_direction_sigma_deg_per_m: 0.15  # half the heading drift per metre (0.3 deg/m: 0.9 deg at 5 m)
  match_sigma_px: 0.5
  weight_by_position_std: false  # true: each match weighted by (match_sigma_px / its std)^2
  min_position_std_px: 0.03      # floor of that std
  weight_by_position_shape: false # true: and along its covariance's axes by (smaller std / that axis's)
  max_negative_disparity_px: 2   # inverse depths may go this far "beyond infinity" (noise)
  require_convergence: true      # no cloud from a bundle that did not converge or has no covariance
  covariance_scale: 1.4          # the covariance's sigmas times this (correlated matches), measured
                                 # on the simulator: docs/uncertainty.md
dense_refinement:                # second refinement on thousands of correspondences (yaw)
  enabled: true
  min_corner_leverage_px: 100    # matcher auto: affine where (W/2)(H/2)/f, px of vertical shift per rad of yaw, reaches this
  grid_columns: 64               # one Forstner pixel per cell, corners included
  grid_rows: 48
  max_correspondences: 3072
  min_strength: 0.15             # Forstner w, (DN/px)^2; low: the fit's std decides
  min_roundness: 0.1
  seed_pyramid_level: 1          # seeds from an sgbm disparity at 1/2^level resolution
  seed_min_depth_m: 3            # nearest terrain the seeding disparity searches
  seed_whole_width: false        # true: seed the columns sgbm leaves undefined (up to half the view; biased crater's yaw)
  max_position_std_px: 0.2       # affine fit precision needed
  max_iterations: 3
  stop_rotation_change_deg: 0.0005
  covariance_scale: 2            # bundle.covariance_scale for the dense correspondences (more correlated)
  weight_by_fit_covariance: false # true: the affine matcher's bundle weighs each match by its fit's 2x2
                                 # covariance (a wide lens on far terrain: crater 300-1000 m 8.7 -> 5.4 %;
                                 # near scenes lose a little: docs/motion_refinement.md)
  matcher: auto                  # auto | affine (seeded, position and shear) | lucas_kanade (from infinity, far terrain)
  lk_max_corner_leverage_px: 80  # matcher auto: lucas_kanade below this leverage, sparse between it and min_corner_leverage_px
  lk_window_px: 21               # Lucas-Kanade window side, px (odd; larger spans more depths: a bias)
  lk_grid_columns: 96            # its pixels: one Forstner pixel per cell
  lk_grid_rows: 72
  lk_levels: 3                   # its pyramid levels above full resolution
  lk_max_parallax_px: 64         # tracking starts at infinity + the sparse matches' median parallax; more: sparse stands
  lk_backward_levels: 3          # pyramid levels of the forward-backward check's way back (it starts at the
                                 # answer); 1: 61 -> 32 ms on desert_ridge, rotation unchanged over 80 pairs,
                                 # but two rostests' pairs move past their bounds (docs/motion_refinement.md)
  lk_high_pass_gain: 3           # the high-passed image x this + 128, as 8 bits
  lk_covariance_scale: 3.5       # bundle.covariance_scale for the tracked correspondences (overlapping windows)
  lk_common_vertical_std_px: 0.028  # a vertical offset all tracked correspondences share (far terrain moves by
                                 # one sub-pixel phase between the views), added to the motion's covariance
                                 # through the bundle's response: 20 seeds, pitch error / sigma RMS 3.73 -> 0.80
                                 # at 2.5 m, 1.46 -> 1.02 at 5 m (docs/motion_refinement.md); 0 = off
  lk_direction_covariance_scale: 1.6  # the tracked bundle's direction sigmas times this: 20 seeds, centre y / z
                                 # error / sigma RMS 1.59 / 1.24 -> 0.99 / 0.78 at 5 m, 1.90 / 2.08 -> 1.19 /
                                 # 1.31 at 2.5 m (docs/uncertainty.md)
  lk_loss_scale_ratio: 0.75      # the tracked bundle's Cauchy scale: this x a least-squares solve's RMS residual
                                 # (their errors' heavy tail); 0 = bundle.loss_scale_px
  lk_loss_min_correspondences: 500  # fewer tracked correspondences keep least squares (near ground, not a tail)
  lk_max_round_trip_px: 0.05     # forward-backward disagreement allowed, px
  lk_affine_radius_px: 0         # > 0: each tracked correspondence re-fitted with an affine warp of this radius; 0 = off
  lk_affine_max_shift_px: 0.5    # kept where that fit moves it no further, px

# ---- Rectification (RectifyOptions) ----
rectify:
  min_baseline_angle_deg: 15     # refuse motion closer to the optical axis (epipole in view)
  min_overlap: 0.25              # refuse rectified views sharing less of the image

# ---- Dense matching (DenseMatchOptions; the disparity range comes from range:) ----
dense:
  algorithm: ml_sgm              # ml | ml_sgm | sgbm | bm (docs/dense_matching.md: ml_sgm is as
                                 # precise at range as ml, 8x faster and denser near the rover)
  window_radius_px: 7            # ml window (2r+1)^2
  prefilter_sigma_px: 4          # ml: Gaussian blur subtracted first; 0 = off
  alpha_px_per_dn: 0.25          # ml: intensity difference in px of image distance
  match_sigma_px: 0.7            # ml: sigma of the matched density
  outlier_probability: 0.15      # ml: weight of the constant (no match) density
  min_mean_log_likelihood: -1    # ml: prune below; the floor is log(0.15) = -1.9
  max_sigma_px: 1.0              # ml: prune where sigma_d (before the slant term) is larger;
                                 # sgbm, bm: sigma_d where the window is flat
  sigma_calibration: 1.6         # all: sigma_d's factor sqrt(N / N_eff) (correlated window
                                 # pixels), measured on the simulator: docs/uncertainty.md
  min_sigma_px: 0.02             # all: floor of sigma_d (sgbm, bm: from the window fit at their
                                 # disparity over sgm_subpixel_radius_px)
  sigma_slant_factor: 0.3        # all: sigma_d also holds this x r |grad d| (slanted terrain)
  sigma_support_power: 0.5       # all: sigma_d / f^this, f the fit window's fraction of pixels that
                                 # kept a disparity (survivors among dropped neighbours err more than
                                 # the fit says: docs/uncertainty.md); 0 = off
  min_likelihood_margin: 0.005   # ml: prune where the next peak is this close
  speckle_window_px: 100         # regions smaller than this are removed
  speckle_range_px: 2
  left_right_check: true         # removes the gross mismatches (near ground beyond the searched
                                 # range), from the same matching pass: docs/uncertainty.md
  left_right_tolerance_px: 2     # between whole-pixel winners; 1 cost mars_yard 1.8 points of density
  uniqueness_ratio: 10           # sgbm/bm, percent
  view_border_margin_px: 7       # all: drop a disparity whose left or matched right pixel lies within
                                 # this of a rectified view's fill (outside its source image): the
                                 # fill's edge matches itself (crater 3-10 m: 8 285 -> 1 526 points,
                                 # beyond 5 sigma 0.92 -> 0.56; 10-30 m 0.044 -> 0.027); the
                                 # sub-pixel window's radius. 0 = off
  min_centre_correlation: 0.7    # ml, ml_sgm: drop a disparity whose 5x5 neighbourhood correlates
                                 # less at the final disparities, 1 - sum e^2 / (scatter L + R):
                                 # the wide fit window carries a depth edge's disparity across it
                                 # into ground it does not fit (crater 3-10 m: 1 323 points, median
                                 # error 51 %, -> 632, 0.39 %; mars_yard 10-30 m RMS 2.4 -> 0.5 m;
                                 # per-pair bands over 2 % beyond 5 sigma 22 -> 11 of all
                                 # scenarios; docs/uncertainty.md); -1 = off
  min_surrounding_fraction: 0.015  # ml, ml_sgm: drop the disparities of a block whose 3 x 3 blocks
                                 # hold fewer estimated pixels than this fraction: a lone island (crater's
                                 # ground under the mast matched at a third of its disparity; per-pair
                                 # bands over 2 % beyond 5 sigma 9 -> 8; docs/uncertainty.md); 0 = off
  surrounding_block_px: 32       #   the blocks' side, px
  occlusion_edge_rows: 2         # ml, ml_sgm: drop this many rows at the foot of a run of estimates
                                 # down a column, 12 rows tall or more, with a nearer estimate below
                                 # it or none within 32 rows: every path comes from above, so a
                                 # ridge's disparity runs on over the top rows of the foreground
                                 # under it, where the views agree along the row (per-pair bands
                                 # over 2 % beyond 5 sigma 8 -> 5, for 0.1-2.4 % of the points at
                                 # 30-1000 m; docs/uncertainty.md); 0 = off
  occlusion_crest_rows: 2        # ml, ml_sgm: the same at the head of a run up a column, below a
                                 # farther estimate or none: the windows carry a rock's or hill's
                                 # disparity over the background just above its crest (range_benchmark,
                                 # 20 pairs of five scenarios: per-pair bands over 2 % beyond 5 sigma
                                 # 7 -> 5, for at most 1.4 % of a band's points but crater 100-300 m 2.6 %,
                                 # mars_yard 30-100 m 7.5 %; docs/uncertainty.md); 0 = off
  occlusion_crest_ratio: 1.2     #   farther above: the head's disparity above this x that estimate's
                                 #   (a rock 15 m away before ground at 18.5 m: 1.23)
  occlusion_edge_min_run_rows: 12  #   shorter runs (near ground's islands) stay
  occlusion_edge_search_rows: 32   #   rows below a foot searched for the next estimate
  occlusion_edge_ratio: 1.5      #   nearer: a disparity above this x the foot's,
  occlusion_edge_min_jump_px: 4  #   and by more than this, px
  centre_radius_px: 2            #   that neighbourhood's radius, px
  centre_min_residual_ratio: 8   #   and only where its mean e^2 exceeds this x the pair's median
                                 #   (weak texture stays: without it, 0.7 cost desert_ridge 2.5 m
                                 #   10-30 m 46 % of its points; 4 removed more, but 57 % of the
                                 #   100-300 m band of the desert_ridge_5m rostest's pair)
  subpixel_iterations: 3         # ml, ml_sgm: Gauss-Newton steps after the parabola, each a plane
                                 # fit of the window: they cut its bias towards whole pixels and fit
                                 # slanted ground (mars_yard 3-10 m, true motion: 0.31 -> 0.13 %);
                                 # +40 ms a pair. The library leaves it off
  subpixel_max_shift_px: 0       # ml, ml_sgm: the steps move a disparity at most this far from the
                                 # parabola's, px; 0 = no limit (the rover's ground needs more than
                                 # 0.5 px: mars_yard 3-10 m 0.15 -> 0.23 % at 0.5). 0.5 suits scenes
                                 # with occlusion edges (Middlebury 2014 bad-1 22.7 -> 14.1 %)
  sgm_window_radius_px: 3        # ml_sgm: window of the ML cost before aggregation
  sgm_cost: sobel                # ml_sgm: the aggregated cost compares the x derivative clipped at
                                 # +-sgm_sobel_cap (SGBM's prefilter) | intensity (the high-passed
                                 # image, which the sub-pixel fit and sigma_d always use)
  sgm_sobel_cap: 15              # ml_sgm: that clip (3x3 Sobel: 8 x the gradient in DN/px)
  sgm_subpixel_radius_px: 7      # ml_sgm: window of the sub-pixel fit and sigma_d (as ml's)
  sgm_aggregated_subpixel: false # ml_sgm: where that window gives no fit, the aggregated sums'
                                 # parabola with sigma_d = max_sigma_px instead of no estimate
                                 # (off here: it biases the near ground by +0.5 %, mars_yard 3-10 m)
  sgm_p1: 0.1                    # ml_sgm: 1 px step penalty (mean -log-likelihood units)
  sgm_p2: 1.6                    # ml_sgm: larger jump penalty
  sgm_p2_edge_dn: 4              # ml_sgm: 0 = P2 everywhere; e = a jump where the left image
                                 # changes by g > e DN costs max(P1, P2 e / g). The paths all come
                                 # from above, so a constant P2 carries far terrain's disparity down
                                 # into the weaker near ground under it (desert_ridge 5 m, 100-300 m:
                                 # 1.3 % beyond 5 sigma at 0, 0.7 % at 4; docs/uncertainty.md)
  sgm_paths: 3                   # ml_sgm: 3 (left, right, up, as SGBM_3WAY) | 5 (also up-left and
                                 # up-right). With the centre, isolation, occlusion and uncertainty
                                 # tests, 3 gave every near band more points, a lower RMS and a better
                                 # sigma coverage (range_benchmark --pairs 20, seeds 1-20 and 21-40:
                                 # crater 3-10 m RMS 14.1 -> 5.7 m, desert_ridge 5 m 30-100 m within
                                 # 1 sigma 0.46 -> 0.53), the far bands the same (docs/dense_matching.md)
  sgm_min_margin: 0.02           # ml_sgm: prune where the next non-adjacent minimum is this close
  sgm_min_correlation: 0.5       # ml_sgm: prune where the fit window's correlation 1 - SSD / (scatter
                                 # L + R) is lower: the ground under the mast lies beyond the
                                 # searched range, and aggregation gives it a wrong disparity
                                 # (desert_ridge 5 m: 163k such points in 4 pairs, 4k with it)
  sgm_kernel: auto               # ml_sgm: auto (AVX2, else SSE4.1) | avx2 | sse41 | baseline | scalar
  sgm_guide_level: 2             # ml_sgm: 0 = every row searches the whole range; 2 = an ml_sgm pass
                                 # at 1/4 resolution first, and each band of rows searches only the
                                 # span it found there (mars_yard: 36 % of the cells, fewer gross
                                 # errors); a band where it found little searches the whole range
  sgm_guide_band_rows: 64        #   rows per band
  sgm_guide_warmup_rows: 16      #   rows above a band its vertical paths settle on (discarded)
  sgm_guide_margin_px: 16        #   px added either side of the span
  sgm_guide_min_coverage: 0.05   #   bands whose guide rows hold fewer estimates: the whole range
  sgm_guide_skip_coverage: 0.01  #   bands whose guide rows hold fewer: not searched (NaN); the
                                 #   guide searched their whole range and found nothing there
                                 #   (desert_ridge 5 m: ground nearer than the range, 5 bands)
  sgm_guide_outlier_fraction: 0.01  # the guide's estimates left out of the span, half each end

# ---- Search range and triangulation ----
range:
  min_depth_m: 3                 # nearest terrain: the largest disparity f B / min_depth_m
  max_depth_m: 5000              # farthest terrain: the smallest disparity
  max_disparity_fraction: 0.5    # of the image width, at most
  from_sparse_matches: false     # narrow the search to the bundle's inlier disparities (off: where
                                 # features are all far, it cuts off the near terrain)
  sparse_percentile: 0.005       #   their [p, 1 - p] span,
  sparse_margin: 0.25            #   widened by this fraction of it plus 2 px, within the above
  sparse_min_matches: 30         #   and only with at least this many matches
triangulation:
  min_disparity_px: 0.5
  max_range_m: 5000
  baseline_std_fraction: 0.03    # sigma_B / B where the odometry's covariance states none (slip)
  unknown_motion_covariance: omit_motion_term  # the bundle gave no covariance (only with
                                 # bundle.require_convergence false): omit_motion_term (range_std
                                 # without the motion term, said in motion/uncertainty_note and
                                 # diagnostics) | refuse (the pair fails in the motion stage)
  terrain_order_ratio: 0.5       # terrain only comes nearer down an image column: a disparity below
                                 # this fraction of the nearest terrain higher in its column (8x8 px
                                 # block medians) is dropped (ground nearer than the searched range,
                                 # matched far: mars_yard 3-10 m RMS 36 -> 0.15 m); where the
                                 # rectified columns run within 30 deg of the camera's; 0 = off
  max_disparity_std_fraction: 0.2  # drop a disparity whose sigma from matching and motion exceeds this x d:
                                 # its range is then far from Gaussian (-17 % / +25 % at 1 sigma), so no
                                 # range_sigma is a promise (held-out crater seed 30, 0.31 deg of yaw sigma:
                                 # 44 458 points at 300-1000 m, 43 % beyond 5 sigma -> 24); 20 pairs of five
                                 # scenarios lose 9 % of crater's 300-1000 m points, 0.2 % elsewhere
                                 # (docs/uncertainty.md); 0.3 missed that pair; 0 = off
