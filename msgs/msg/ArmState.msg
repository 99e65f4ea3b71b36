# The arm's joint state at one hardware step (1 kHz), for the impedance loop. Everyone else reads
# sensor_msgs/JointState on /joint_states.

std_msgs/Header header
# Step counter, incremented once per hardware (or physics) step.
uint64 step
# [rad] Joint angles J0..J6.
float64[7] position
# [rad/s] Joint velocities J0..J6.
float64[7] velocity
# [Nm] Measured joint torques J0..J6 (from the series elastic springs' deflection).
float64[7] effort
# [m] Torso lift position.
float64 torso_position
