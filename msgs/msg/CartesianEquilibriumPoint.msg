# A Cartesian equilibrium point (CEP): where the hook tip would settle in the absence of external
# forces other than gravity (paper section I-C). Published by the CEP controller at 10 Hz.

uint8 MODE_HOLD=0           # not moving the CEP (idle, cancelled, stopped)
uint8 MODE_STRAIGHT_PULL=1  # no usable mechanism estimate yet: straight towards the robot
uint8 MODE_PULL=2           # eq. (2): x_eq += m + h along the estimated task frame
uint8 MODE_BOUNDARY=3       # eq. (13): near the workspace boundary, m = 0, the base moves
uint8 MODE_HOOKING=4        # the hooking behaviour (section VIII-C)

# frame_id: the frame the pose is expressed in (world frame w, or torso frame l).
std_msgs/Header header
# [m, unit quaternion] Equilibrium pose of the hook tip.
geometry_msgs/Pose pose
uint8 mode
