# The terrain map (cloud_to_dem): every pair's cloud fused into one elevation grid in the odometry
# frame, with a sigma per cell (docs/terrain_map.md). Any key can also be given on the command
# line (--cell-size-m 10).
terrain_map:
  cell_size_m: 1.0             # m, the side of a cell (> 0); far terrain wants 5-10 m
  cells: 400                   # cells per side of the square window around the cameras (3..2000;
                               # the window takes cells^2 x 56 bytes)
  max_height_std_m: 5.0        # m: points whose height sigma is larger are left out (> 0)
  min_points_per_pair: 3       # a pair enters a cell with at least this many points (>= 1)
  conflict_sigma: 4.0          # pairs disagreeing beyond this many sigma flag the cell and are not
                               # averaged (> 0)
  follow_margin_fraction: 0.25 # the nodelet recentres the window on the rover, by whole cells, once
                               # it comes nearer an edge than this fraction of the side; what the
                               # window leaves is dropped ([0, 0.5); 0 = fixed; cloud_to_dem keeps
                               # its window around the bag's cameras)
  shared_baseline_std_fraction: 0.03  # the odometry length's sigma / length, as the stereo nodelet's
                               # triangulation.baseline_std_fraction: that share of a point's sigma is
                               # one scale error for every pair, so fusion does not shrink it ([0, 1))
  points_per_independent_error: 20  # neighbouring points of a pair share their matching errors
                               # (ml_sgm's 15 x 15 px sub-pixel fit): a pair's cell of N points
                               # averages N / this many independent matching errors (>= 1; 1 = all
                               # independent, which left one mars_yard pair's cells at z RMS 2.9;
                               # 225, one per window, fitted the sub-pixel bias that the rover's
                               # Gauss-Newton steps now remove: 0.95 within 1 sigma at 3-10 m;
                               # 50 before the stereo nodelet's support term widened sigma_d where
                               # windows are fragmented: 0.95 within 1 sigma on the 11-pair traverse)
  shared_matching_fraction: 0.75  # of a pair's matching variance in a cell, the share that the other
                               # pairs seeing the cell repeat (the error tied to the surface): added
                               # once, not averaged down ([0, 1); 0 = independent pairs)
  shared_motion_fraction: 0.5  # the same for the pair's motion part: nearby pairs refine their motion
                               # on the same terrain ([0, 1))
