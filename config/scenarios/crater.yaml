# A crater whose far rim lies 100-700 m away, seen from its floor; near terrain 2-20 m away
# looks very different between the views.
scenario:
  name: crater
terrain:
  rolling_amplitude_m: 1.0
  rolling_wavelength_m: 70
  rock_density_per_m2: 0.05
  rock_radius_max_m: 0.7
  far_feature: crater
  far_distance_m: 280      # crater centre, along far_azimuth_deg
  far_azimuth_deg: 90
  crater_radius_m: 400     # the far rim is 680 m away, the side rims 100-600 m
  crater_depth_m: 35
  far_height_m: 45         # rim height above the surroundings
  far_width_m: 60
camera:
  hfov_deg: 60
  pan_deg: 90
  tilt_deg: 4
  mast_height_m: 1.5
path:
  shape: arc
  arc_radius_m: 60
  frames: 6
  spacing_m: 1.0
  heading_deg: 0
  speed_mps: 0.1
odometry:
  drift_percent: 2.5
  heading_drift_deg_per_m: 0.4
