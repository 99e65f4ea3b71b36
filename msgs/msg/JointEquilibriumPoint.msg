# A joint equilibrium point (JEP): the set points of the arm's virtual visco-elastic joint springs
# (paper section IV). Sent by the CEP controller (10 Hz) to the arm impedance node.

# stamp: when the JEP was computed.
std_msgs/Header header
# Joint names, in the order of position (e.g. arm_j0 .. arm_j6).
string[] name
# [rad] Equilibrium angle of each named joint.
float64[] position
# Optional per-joint multiplier of the nominal stiffness, same order as name; empty = 1.0 for all.
float64[] stiffness_scale
