# The arm's planar Cartesian workspace at one height for one hook orientation (paper section
# VI and Fig. 7): the 1 cm grid points with an IK solution for the hook pose, and its boundary.

uint8 HOOK_UP=0
uint8 HOOK_LEFT=1

# frame_id: the torso frame the points are expressed in.
std_msgs/Header header
uint8 hook_orientation
# [m] Height of the slice in the torso frame (negative: below it).
float64 height
# [m] Grid resolution.
float64 resolution
# [m^2] Area of the reachable set.
float64 area
# [m] Boundary points of the reachable set (z = height).
geometry_msgs/Point[] boundary
