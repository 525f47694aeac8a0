# Paper 000, section 5 (JPL Mars Yard): 11 frames 0.2 m apart along a line roughly
# perpendicular to the view, towards a wall about 20 m away; baselines 0.2-2 m.
scenario:
  name: mars_yard
terrain:
  rolling_amplitude_m: 0.3
  rolling_wavelength_m: 40
  relief_amplitude_m: 0.04
  rock_density_per_m2: 0.25
  rock_radius_min_m: 0.05
  rock_radius_max_m: 0.35
  rock_zone_min_m: 1.5
  rock_zone_max_m: 17
  far_feature: wall
  far_distance_m: 20       # the wall's foot, along far_azimuth_deg
  far_azimuth_deg: 88
  far_height_m: 4
  far_width_m: 1.5
camera:
  hfov_deg: 45
  pan_deg: 90              # looking left of the direction of travel, at the wall
  tilt_deg: 8
  mast_height_m: 1.4
  sun_azimuth_deg: 240     # behind the camera's left shoulder: the wall is lit
path:
  shape: straight
  frames: 11
  spacing_m: 0.2
  heading_deg: 0
  speed_mps: 0.05
odometry:
  drift_percent: 2.0
  heading_drift_deg_per_m: 0.5
