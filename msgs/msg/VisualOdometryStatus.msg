# The state of the visual odometry (paper sec. III: the base pose from a floor-facing camera)
# after each floor image it received: what happened to the image, the skip counts by reason,
# gaps, and the uncertainty of the published pose. Published by visual_odometry on
# `visual_odometry/status` with every image (20 Hz with the simulated floor camera).

uint8 OUTCOME_INITIALISED=0   # the first good image after start or ~/reset: tracking starts at the current pose
uint8 OUTCOME_TRACKED=1       # matched: the pose moved
uint8 OUTCOME_SKIPPED=2       # skipped (bad image, no match, motion limits): the pose held
uint8 OUTCOME_RESTARTED=3     # after a gap the image could not be matched: tracking restarted at the held pose
uint8 OUTCOME_REFUSED=4       # refused before the odometry (no camera_info yet): the pose held

# stamp: the image's stamp (mid-exposure); frame_id: the odometry frame (`odom`).
std_msgs/Header header
# The estimator: lk_flow or phase_correlation.
string method
uint8 outcome
# Why the image was skipped or refused (empty when tracked), e.g.
# "wrong encoding `rgb8`", "too dark (mean 0.0 DN)".
string reason
# Correspondences that supported the match (OUTCOME_TRACKED), else 0.
uint32 inliers
# True while no good image has come for longer than max_gap_s (a long gap).
bool in_gap
# [s] Time since the last good image (0 on a good one).
float64 since_good_image_s
# Images received, and refused by the message rule (encoding, size, step, length) since start.
uint64 images
uint64 refused
# Skips by reason since start or the last ~/reset (a refused image is also a skip).
uint64 skipped_total
uint64 skipped_wrong_encoding
uint64 skipped_wrong_size
uint64 skipped_too_dark
uint64 skipped_saturated
uint64 skipped_textureless
uint64 skipped_stamp_not_increasing
uint64 skipped_no_match
uint64 skipped_motion_limits
uint64 skipped_internal
# Gaps and tracking restarts since start or the last ~/reset.
uint64 gaps
uint64 restarts
# [m], [rad] Distance travelled and rotation turned by the estimate since the last ~/reset.
float64 distance_m
float64 turned_rad
# [m], [rad] Standard deviation of the published position (x, y) and heading.
float64 position_std_m
float64 yaw_std_rad
