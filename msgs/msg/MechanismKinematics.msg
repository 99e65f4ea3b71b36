# Estimated kinematics of the mechanism being operated (door or drawer), from a fit to the hook
# tip's trajectory in a frame fixed to the floor (paper section V-B, "Mechanism Kinematics Estimator").
# The mechanism is assumed to move in a plane parallel to the floor.

uint8 KIND_UNKNOWN=0     # not enough evidence yet (few points, short or noisy trajectory)
uint8 KIND_ROTARY=1      # revolute joint: a door
uint8 KIND_PRISMATIC=2   # prismatic joint: a drawer

# frame_id: the frame every vector below is expressed in. The kinematics_estimator uses `odom`
# (fixed to the floor, Z up); the fit is planar, so the estimate holds in any frame that differs
# from it by a translation and a rotation about Z, such as the paper's world frame w (X into the
# mechanism, Z up). stamp: time of the newest point used.
std_msgs/Header header
uint8 kind
# [m] Centre of rotation (ROTARY); the first trajectory point otherwise.
geometry_msgs/Point rotation_center
# Unit vector: the rotation axis (ROTARY, right-handed with the sense of opening), or the
# direction of motion of the handle (PRISMATIC). Zero when UNKNOWN.
geometry_msgs/Vector3 axis
# [m] Hinge-to-handle radius (ROTARY); 0 otherwise.
float64 radius
# [m] Root-mean-square distance of the points from the fitted circle or line.
float64 fit_residual
# Number of trajectory points used in the fit.
uint32 num_points
# [rad] (ROTARY) or [m] (PRISMATIC): how far the mechanism has moved since the first point.
float64 opening
