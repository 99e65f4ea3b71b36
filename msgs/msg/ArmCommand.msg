# Command from the arm impedance node to the arm hardware (or its simulation), once per arm
# state step (1 kHz). J0-J4 are torque controlled through their series elastic actuators;
# J5, J6 are position controlled and held stiff (paper section IV).

uint8 MODE_EFFORT=0   # apply effort (J0-J4) and position (J5, J6)
uint8 MODE_HOLD=1     # no valid command: the hardware holds its current position

std_msgs/Header header
# The ArmState.step this command answers (lock-step simulation waits for it).
uint64 step
uint8 mode
# [Nm] Desired joint torques for J0..J4.
float64[5] effort
# [rad] Desired positions for J5, J6.
float64[2] position
