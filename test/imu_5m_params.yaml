# The 5 m desert_ridge pair with the simulator's gyro as the rotation prior (nodelet_desert_ridge_imu.test).
buffer:
  min_baseline_m: 4.5
imu:
  enabled: true
  noise_deg_per_sqrt_s: 0.005    # as terrain_simulator writes it (odometry.gyro_*)
  bias_deg_per_s: 0.0005
  latitude_deg: 34.2             # the simulator's (odometry.latitude_deg); Earth's rate is taken out
dense:
  sgm_min_correlation: 0.7       # as config/desert_ridge_5m.yaml: the ground under the mast is pruned
