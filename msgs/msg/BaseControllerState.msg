# The base controller's state each tick (10 Hz; paper section VI, eqs. (9)-(12)), published on
# base_controller/state whether or not the base is commanded.

uint8 STATUS_DISABLED=0          # not coordinating a pull, no move_to goal: cmd_vel is not published
uint8 STATUS_INPUT_MISSING=1     # an input never arrived: zero twist (status_text names it)
uint8 STATUS_INPUT_STALE=2       # an input is older than its timeout: zero twist
uint8 STATUS_INPUT_NON_FINITE=3  # an input is NaN or infinite: zero twist
uint8 STATUS_PULL_INACTIVE=4     # pull: x_close more than the activation distance inside (eq. (12): no translation; yaw held)
uint8 STATUS_PULL_REPEL=5        # pull: v_base = -(r/|r|) * speed, eqs. (10)-(12)
uint8 STATUS_PULL_TOWARDS_MEAN=6 # pull: degenerate resultant or |distance| < 1 cm: towards the workspace mean (released code)
uint8 STATUS_PULL_DEGENERATE=7   # pull: x_close at the workspace mean: no translation
uint8 STATUS_MOVE_TO=8           # driving to a ~/move_to goal
uint8 STATUS_MOVE_TO_DONE=9      # the move_to goal ended this tick (succeeded or failed): zero twist

uint8 CLOSE_POINT_NONE=0         # no pull diagnostics this tick (x_close and the numbers below are 0)
uint8 CLOSE_POINT_CEP=1          # eq. (9) chose the CEP x_eq
uint8 CLOSE_POINT_HOOK_TIP=2     # eq. (9) chose the hook tip x_ee

uint8 HOOK_UP=0
uint8 HOOK_LEFT=1

# stamp: the tick's node-clock time; frame_id: torso_link (the paper's frame l, where x_close is).
std_msgs/Header header
uint8 status
# The status in words (which input is missing or stale, the move_to state).
string status_text
# The hook orientation whose workspace slices are used (inferred from the CEP's orientation).
uint8 hook_orientation
uint8 close_point
# [m] x_close of eq. (9) in torso_link; z = the height of the slice used.
geometry_msgs/Point x_close
# [m] Signed distance of x_close to the workspace boundary (positive inside, negative outside).
float64 signed_distance
# [m] Height of the workspace slice used, relative to torso_link.
float64 slice_height
# [rad] Yaw of base_link in odom minus the yaw held since the pull started.
float64 yaw_error
# |C| of eq. (11): boundary points within the repulsion radius of x_close.
uint32 points_in_c
# [m/s, rad/s] The twist commanded on cmd_vel this tick (base_link; zero when stopped or disabled).
geometry_msgs/Twist cmd_vel
