# One wide-baseline pair as WideBaselineStereoNodelet processed it: the odometry prior, the
# refined relative motion, its covariance and the pipeline's diagnostics.
# Poses T_cam0_cam1: camera 1 (the later frame) in camera 0's optical frame, metres.
Header header                   # stamp of the later frame; frame_id: the odometry frame
time earlier_stamp              # camera 0
time later_stamp                # camera 1
string camera_frame             # the optical frame both images were taken in
bool ok                         # false: failed_stage and failure say why; refined = prior
string failed_stage             # "", "input", "motion", "rectification" or "disparity"
string failure
geometry_msgs/Pose prior        # T_cam0_cam1 from odometry (its rotation from the gyro when imu_used)
bool imu_used                   # the gyro's rotation was the prior (imu.enabled)
float64 imu_rotation_sigma_deg  # the sigma it was weighted with
string imu_problem              # why the gyro gave no prior, when imu.enabled
geometry_msgs/Pose refined      # T_cam0_cam1 refined from the feature matches
float64[25] covariance          # rotation [rad, 3] and baseline direction [rad, 2], row-major;
                                # NaN where covariance_valid is false, never zeros
bool converged                  # the bundle's last solve converged
bool covariance_valid
geometry_msgs/Pose camera0_in_odom  # the odometry poses of the two optical frames
geometry_msgs/Pose camera1_in_odom
bool range_std_has_motion_term  # false: the covariance was unknown, and range_std omits the motion
string uncertainty_note         # why a source of range_std is left out ("" when none is)
bool views_swapped              # camera 1 was left of camera 0: the left rectified view is camera 1
float64 baseline_m
float64 baseline_std_m          # sigma_B behind every range_std (NaN: not rectified): from the
bool baseline_std_from_odometry # odometry's covariance (its growth between the frames) or, false,
                                # triangulation.baseline_std_fraction of the baseline
float64 rotation_change_deg     # angle between the prior's and the refined rotation
float64 direction_change_deg    # angle between the prior's and the refined baseline direction
int32 features
int32 matches
int32 ransac_inliers
int32 bundle_inliers
float64 rms_residual_px
int32 dense_correspondences     # of the second, dense refinement (0: not run or not used)
int32 dense_iterations
float64 seconds_motion_dense    # of seconds_motion, the dense refinement's part
int32 min_disparity_px          # the searched disparity range
int32 max_disparity_px
int32 valid_disparities
int32 points
float64 seconds_motion
float64 seconds_rectify
float64 seconds_disparity
# Of seconds_disparity, the ml and ml_sgm matchers' parts (0 for sgbm and bm): the prefilter and
# ml_sgm's quarter-resolution guide, the matching (cost, aggregation, winner), the sub-pixel steps, the
# centre test, the speckle, isolation and occlusion filters, and sigma_d.
float64 seconds_disparity_guide
float64 seconds_disparity_matching
float64 seconds_disparity_subpixel_steps
float64 seconds_disparity_centre_test
float64 seconds_disparity_filters
float64 seconds_disparity_sigma
float64 seconds_triangulate
float64 latency_s               # arrival of the later image to the publication of the outputs
