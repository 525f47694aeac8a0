# Paper 000, section 5 (desert ridge): a 5 m baseline, a narrow field of view, a ridge beyond
# 1 km, and nearby foreground that changes between the views.
scenario:
  name: desert_ridge
terrain:
  rolling_amplitude_m: 1.5
  rolling_wavelength_m: 90
  relief_amplitude_m: 0.06
  rock_density_per_m2: 0.06
  rock_radius_max_m: 0.8
  rock_zone_min_m: 2
  rock_zone_max_m: 20
  far_feature: ridge
  far_distance_m: 1250
  far_azimuth_deg: 90
  far_height_m: 160
  far_width_m: 260
camera:
  hfov_deg: 20             # narrow: the ridge fills the upper image
  pan_deg: 90
  tilt_deg: 2.5
  mast_height_m: 1.6
path:
  shape: straight
  frames: 3                # 2.5 m apart: baselines 2.5 m and 5 m
  spacing_m: 2.5
  heading_deg: 0
  speed_mps: 0.25
odometry:
  drift_percent: 2.0
  heading_drift_deg_per_m: 0.3
