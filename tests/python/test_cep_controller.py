"""cep_controller fed fake /joint_states, odom, ft/wrench and mechanism/kinematics by rclpy
(paper sec. V, eqs. (2)-(8); frames and signs of cep_controller_core's crate docs).

The posture is fixed (the hook tip does not move), so every tick moves the CEP by the same
m + h of eq. (2): 1 cm along v_tan plus the radial correction of eq. (6). The wrench is given
in frame w and turned into ft_sensor_link here with an independent numpy FK from the URDF; the
JEPs are checked against the CEPs with the same FK. Sensor messages are republished by a 20 Hz
timer for the whole test (never a single publish)."""
import math
import time

import numpy as np
import pytest
from rclpy.action import ActionClient
from rosgraph_msgs.msg import Clock

from builtin_interfaces.msg import Time
from epc_msgs.action import OpenMechanism
from epc_msgs.msg import CartesianEquilibriumPoint, JointEquilibriumPoint, MechanismKinematics
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from conftest import repeat_until, spin_until
from urdf_gravity import Arm

ARM_JOINTS = [f"arm_j{i}" for i in range(7)]
# An IK solution (robot_model) for the hook tip at (0.45, -0.15, -0.2) m in torso_link, hook
# Up, with the torso at 0.3 m; the FK below checks that independently.
Q = np.radians([16.194896817782496, 13.15999115576344, -27.156519117225955, 92.36585326297539,
                19.124758677001978, -10.768347426114243, 27.48941944758989])
TORSO_M = 0.3
R = OpenMechanism.Result
STATUS_SUCCEEDED, STATUS_CANCELED, STATUS_ABORTED = 4, 5, 6
HINGE_W = np.array([0.0, -0.5, 0.0])  # a door hinged 0.5 m to the robot's right, axis +z


def fk(tip, q, torso_m):
    """(rotation, position) of `tip` in odom for the identity base, numpy FK along the URDF."""
    return Arm(root="base_link", tip=tip).fk(dict(zip(ARM_JOINTS, q), torso_lift_joint=torso_m))


def quat_matrix(o):
    x, y, z, w = o.x, o.y, o.z, o.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope="module")
def frames():
    """Frame w (as documented: origin at the hook tip, x_w = horizontal approach axis, z_w up) and
    the rotation of ft_sensor_link, both in odom."""
    r_hook, p_hook = fk("hook_tip", Q, TORSO_M)
    r_ft, _ = fk("ft_sensor_link", Q, TORSO_M)
    np.testing.assert_allclose(p_hook - [0.0, 0.0, 0.7 + TORSO_M], [0.45, -0.15, -0.2], atol=1e-4)  # IK tolerance
    a = r_hook[:, 0]
    x = np.array([a[0], a[1], 0.0]) / math.hypot(a[0], a[1])
    r_w = np.column_stack([x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0]])
    return dict(r_w=r_w, p_w=p_hook, r_ft=r_ft)


class Harness:
    """Republishes the sensors at 20 Hz; records JEPs, CEPs, feedback and reset calls."""

    def __init__(self, node, ns, frames):
        self.node, self.ns, self.f = node, ns, frames
        self.jeps, self.ceps, self.feedback, self.resets = [], [], [], []
        node.create_subscription(JointEquilibriumPoint, f"{ns}/arm/jep", self.jeps.append, 100)
        node.create_subscription(CartesianEquilibriumPoint, f"{ns}/cep", self.ceps.append, 100)
        self.pubs = [node.create_publisher(JointState, "/joint_states", 10),
                     node.create_publisher(WrenchStamped, f"{ns}/ft/wrench", 10),
                     node.create_publisher(Odometry, f"{ns}/odom", 10),
                     node.create_publisher(MechanismKinematics, f"{ns}/mechanism/kinematics", 10)]
        self.reset_srv = node.create_service(Trigger, f"{ns}/kinematics_estimator/reset", self._reset)
        self.force_w = np.array([20.0, 0.0, 0.0])
        self.force_cycle = None  # forces (w) published in turn, one per message, instead of force_w
        self.sent = 0
        self.rotary = True
        node.create_timer(0.05, self._publish)
        self.client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")

    def _reset(self, request, response):
        self.resets.append(time.monotonic())
        response.success = True
        response.message = "cleared (test)"
        return response

    def _publish(self):
        now = self.node.get_clock().now().to_msg()
        js, wr, od, mk = JointState(), WrenchStamped(), Odometry(), MechanismKinematics()
        # /joint_states is absolute: other tests' nodes see it too; the posture is the same.
        js.header.stamp = now
        js.name = ["torso_lift_joint"] + ARM_JOINTS[::-1]
        js.position = [TORSO_M] + list(Q[::-1])
        wr.header.stamp, wr.header.frame_id = now, "ft_sensor_link"
        force_w = self.force_w if self.force_cycle is None else self.force_cycle[self.sent % len(self.force_cycle)]
        self.sent += 1
        f_ft = self.f["r_ft"].T @ (self.f["r_w"] @ np.asarray(force_w, float))
        wr.wrench.force.x, wr.wrench.force.y, wr.wrench.force.z = (float(v) for v in f_ft)
        od.header.stamp, od.header.frame_id, od.child_frame_id = now, "odom", "base_link"
        od.pose.pose.orientation.w = 1.0
        mk.header.stamp, mk.header.frame_id = now, "odom"
        if self.rotary:
            c = self.f["p_w"] + self.f["r_w"] @ HINGE_W
            mk.kind = MechanismKinematics.KIND_ROTARY
            mk.rotation_center.x, mk.rotation_center.y, mk.rotation_center.z = (float(v) for v in c)
            mk.axis.z = 1.0
            mk.radius, mk.fit_residual, mk.num_points, mk.opening = 0.5, 0.001, 40, 0.05
        for p, m in zip(self.pubs, (js, wr, od, mk)):
            if p.get_subscription_count() > 0:
                p.publish(m)

    def ready(self):
        assert self.client.wait_for_server(timeout_sec=15)
        assert spin_until(self.node, lambda: all(p.get_subscription_count() > 0 for p in self.pubs[:3]), 15)
        # Our subscriptions must see the node's publishers too, or the first tick's CEP is lost.
        outputs = (f"{self.ns}/cep", f"{self.ns}/arm/jep")
        assert spin_until(self.node, lambda: all(self.node.count_publishers(t) > 0 for t in outputs), 15)
        spin_until(self.node, lambda: False, 1.0)  # a few samples reach the node; matching settles

    def set_force(self, force_w):
        """Change the published force (w) and let the node receive it before the next goal."""
        self.force_w = np.asarray(force_w, float)
        spin_until(self.node, lambda: False, 0.3)

    def send(self, **kw):
        goal = OpenMechanism.Goal(hook_orientation=OpenMechanism.Goal.HOOK_UP, start_hooked=True)
        for k, v in kw.items():
            setattr(goal, k, v)
        f = self.client.send_goal_async(goal, feedback_callback=lambda m: self.feedback.append(m.feedback))
        assert spin_until(self.node, f.done, 10)
        return f.result()

    def result(self, handle, timeout=30.0):
        f = handle.get_result_async()
        assert spin_until(self.node, f.done, timeout), "no result"
        return f.result()

    def pull_steps_w(self):
        """Per-tick CEP displacement in w over the PULL-mode CEPs (mode 2)."""
        pts = [self.f["r_w"].T @ (np.array([c.pose.position.x, c.pose.position.y, c.pose.position.z]) - self.f["p_w"])
               for c in self.ceps if c.mode == CartesianEquilibriumPoint.MODE_PULL]
        return np.diff(np.array(pts), axis=0)


@pytest.fixture
def harness(node, spawn, ns, frames):
    proc = spawn("cep_controller", "--ros-args", "-r", f"__ns:={ns}")
    h = Harness(node, ns, frames)
    h.ready()
    h.proc = proc
    return h


def run_pull(h, force_w, min_ticks=6):
    """Pull with `force_w` (in w) until `min_ticks` PULL-mode CEPs arrived, then cancel."""
    h.set_force(force_w)
    handle = h.send()
    assert handle.accepted
    assert spin_until(h.node, lambda: len(h.pull_steps_w()) >= min_ticks, 20), h.proc.text()[-2000:]
    cancel = handle.cancel_goal_async()
    assert spin_until(h.node, cancel.done, 10)
    res = h.result(handle)
    return h.pull_steps_w(), res


def check_jeps_reach_ceps(h, frames):
    """FK(JEP) = CEP (position and orientation) for every pair with the same stamp."""
    ceps = {(c.header.stamp.sec, c.header.stamp.nanosec): c for c in h.ceps}
    n = 0
    for j in h.jeps:
        c = ceps.get((j.header.stamp.sec, j.header.stamp.nanosec))
        if c is None:
            continue
        assert list(j.name) == ARM_JOINTS
        r, p = fk("hook_tip", np.array(j.position), TORSO_M)
        cp = np.array([c.pose.position.x, c.pose.position.y, c.pose.position.z])
        assert np.linalg.norm(p - cp) < 5e-4, (p, cp)
        assert np.linalg.norm(r - quat_matrix(c.pose.orientation)) < 5e-3
        n += 1
    assert n >= 3


# The hook is Up: its bar presses down on it with the lift target (lift_force_target_n, 2 N), so
# the CEP's height does not change and its motion is eqs. (5)(6) alone.
SEATED_Z_N = -2.0


def test_radial_force_above_5n_moves_the_cep_inward_compared_to_no_radial_force(harness, frames):
    # v_rad at the handle is -y_w (towards the hinge): F_rad = 10 N is a force along -y_w.
    steps_in, res_in = run_pull(harness, [20.0, -10.0, SEATED_Z_N])
    assert res_in.status == STATUS_CANCELED and res_in.result.stop_reason == R.STOP_CANCELED
    check_jeps_reach_ceps(harness, frames)
    fb = [f for f in harness.feedback if f.phase == OpenMechanism.Feedback.PHASE_PULL]
    assert fb and abs(fb[-1].force_threshold - 80.0) < 1e-9
    assert abs(fb[-1].force_magnitude - math.sqrt(20.0 ** 2 + 10.0 ** 2 + SEATED_Z_N ** 2)) < 1e-3
    assert fb[-1].estimate.kind == MechanismKinematics.KIND_ROTARY
    assert harness.resets, "kinematics_estimator/reset was not called at goal start"
    harness.ceps.clear()
    steps_zero, _ = run_pull(harness, [20.0, 0.0, SEATED_Z_N])
    v_rad = np.array([0.0, -1.0, 0.0])
    inward = steps_in @ v_rad
    zero = steps_zero @ v_rad
    # Eq. (6): k (F_rad - 5 N), 0.001 m/N above the target, 0.002 m/N below it.
    np.testing.assert_allclose(inward, 0.005, atol=1e-6)
    np.testing.assert_allclose(zero, -0.010, atol=1e-6)
    assert np.all(inward > zero)
    # m of eq. (5): 1 cm along v_tan = -x_w (the handle comes towards the robot); z_w stays 0.
    np.testing.assert_allclose(steps_in[:, 0], -0.01, atol=1e-6)
    np.testing.assert_allclose(steps_in[:, 2], 0.0, atol=1e-9)


def test_zero_radial_force_moves_the_cep_outward(harness):
    steps, _ = run_pull(harness, [20.0, 0.0, SEATED_Z_N])
    # F_rad = 0: h = 0.002 m/N * (0 - 5 N) along v_rad = -y_w, i.e. 1 cm per tick away from the hinge.
    np.testing.assert_allclose(steps[:, 1], 0.010, atol=1e-6)
    # F_rad = 5 N: no radial motion at all.
    harness.ceps.clear()
    steps5, _ = run_pull(harness, [20.0, -5.0, SEATED_Z_N])
    np.testing.assert_allclose(steps5[:, 1], 0.0, atol=1e-6)


def test_force_above_80n_stops_with_force_threshold(harness):
    harness.set_force([85.0, 0.0, 0.0])
    handle = harness.send()
    assert handle.accepted
    res = harness.result(handle)
    assert res.status == STATUS_ABORTED
    assert res.result.stop_reason == R.STOP_FORCE_THRESHOLD, res.result.message
    assert not res.result.success
    assert "F_th = 80.0 N" in res.result.message
    # The first tick stops: no estimate of this goal has arrived yet (UNKNOWN, frame odom).
    assert res.result.final_kinematics.header.frame_id == "odom"
    # The tick's CEP and the action result travel on different topics: wait for the CEP.
    spin_until(harness.node, lambda: harness.ceps, 5.0)
    assert [c.mode for c in harness.ceps] == [CartesianEquilibriumPoint.MODE_HOLD], "stopped without moving"


def test_a_force_stop_releases_the_cep_halfway_back_to_the_hook_tip(harness, frames):
    """`force_stop_release` (0.5; `ros2 param get /<ns>/cep_controller force_stop_release`):
    on STOP_FORCE_THRESHOLD the CEP moves back towards the measured hook tip to half its offset,
    and the stop's JEP (the last the node publishes) reaches that CEP, so the arm does not rest
    pressing on a blocked mechanism with the force that stopped it. The joints here stay put:
    the hook tip stays at w's origin while the CEP walks away from it."""
    harness.set_force([20.0, 0.0, SEATED_Z_N])
    handle = harness.send()
    assert handle.accepted
    assert spin_until(harness.node, lambda: len(harness.pull_steps_w()) >= 5, 20), harness.proc.text()[-2000:]
    harness.force_w = np.array([85.0, 0.0, 0.0])  # above max_force_n: the next tick stops
    res = harness.result(handle)
    assert res.result.stop_reason == R.STOP_FORCE_THRESHOLD, res.result.message
    assert spin_until(harness.node, lambda: harness.ceps[-1].mode == CartesianEquilibriumPoint.MODE_HOLD, 5)
    # The stop's JEP travels on its own topic: wait for the one stamped as the stop's CEP.
    stamp = (harness.ceps[-1].header.stamp.sec, harness.ceps[-1].header.stamp.nanosec)
    assert spin_until(harness.node, lambda: any((j.header.stamp.sec, j.header.stamp.nanosec) == stamp
                                                for j in harness.jeps), 5), "no JEP with the stop's stamp"

    def in_w(c):
        p = np.array([c.pose.position.x, c.pose.position.y, c.pose.position.z])
        return frames["r_w"].T @ (p - frames["p_w"])

    pulled = [c for c in harness.ceps if c.mode != CartesianEquilibriumPoint.MODE_HOLD]
    last, stop = in_w(pulled[-1]), in_w(harness.ceps[-1])
    assert np.linalg.norm(last) > 0.04, last
    np.testing.assert_allclose(stop, 0.5 * last, atol=1e-4)
    check_jeps_reach_ceps(harness, frames)


def pull_until_slipped(h):
    """Sends a goal; it must end with STOP_HOOK_SLIPPED after more than 1 s. Returns the result."""
    t0 = time.monotonic()
    handle = h.send()
    assert handle.accepted
    res = h.result(handle)
    assert res.result.stop_reason == R.STOP_HOOK_SLIPPED, res.result.message
    assert time.monotonic() - t0 > 1.0
    return res


def test_force_below_1n_for_more_than_1s_is_a_slipped_hook(harness):
    harness.set_force([0.5, 0.0, 0.0])
    harness.rotary = False  # straight pull: stays in the workspace for 3 s
    res = pull_until_slipped(harness)
    # Straight pull (no usable estimate): 1 cm per tick along -x_w, mode STRAIGHT_PULL.
    assert any(c.mode == CartesianEquilibriumPoint.MODE_STRAIGHT_PULL for c in harness.ceps)
    assert res.result.final_kinematics.kind == MechanismKinematics.KIND_UNKNOWN


def set_double(h, name, value):
    """Sets a double parameter of the node; returns its SetParametersResult."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(h.node, f"{h.ns}/cep_controller")
    assert client.wait_for_services(timeout_sec=15)
    f = client.set_parameters([Parameter(name, Parameter.Type.DOUBLE, value)])
    assert spin_until(h.node, f.done, 10)
    return f.result().results[0]


def test_the_slip_and_force_stops_judge_the_mean_wrench_of_the_window(harness):
    """Each tick reads the mean of ft/wrench over wrench_window_s, not the newest message: a
    contact that chatters (every other message) is contact if its mean is above 1 N, and a slip
    if its mean is below, though half its messages are above."""
    h = harness
    h.rotary = False  # straight pull: stays in the workspace for 3 s
    # ros2 param set /ns/cep_controller wrench_window_s 0.5   (10 messages of the 20 Hz stream)
    assert set_double(h, "wrench_window_s", 0.5).successful
    h.force_cycle = [[0.2, 0.0, 0.0], [3.0, 0.0, 0.0]]  # mean 1.6 N
    spin_until(h.node, lambda: False, 0.6)
    handle = h.send()
    assert handle.accepted
    ended = handle.get_result_async()
    assert not spin_until(h.node, ended.done, 2.0), f"stopped on a contact of mean 1.6 N: {ended.result()}"
    pulling = [fb.force_magnitude for fb in h.feedback if fb.phase == OpenMechanism.Feedback.PHASE_PULL]
    # The feedback's force is the newest message's (as the threshold's), 0.2 or 3.0 N.
    assert len(pulling) >= 10 and all(min(abs(f - 0.2), abs(f - 3.0)) < 0.05 for f in pulling), pulling
    cancel = handle.cancel_goal_async()
    assert spin_until(h.node, cancel.done, 10)
    assert spin_until(h.node, ended.done, 30) and ended.result().status == STATUS_CANCELED, ended.result()
    h.force_cycle = [[0.2, 0.0, 0.0], [1.4, 0.0, 0.0]]  # mean 0.8 N: every other message above 1 N
    spin_until(h.node, lambda: False, 0.6)
    pull_until_slipped(h)
    # ros2 param set /ns/cep_controller wrench_window_s 3.0   -> refused (0 .. 2)
    r = set_double(h, "wrench_window_s", 3.0)
    assert not r.successful and "wrench_window_s" in r.reason, r.reason


def test_cancel_holds_the_last_jep_and_reports_canceled(harness):
    handle = harness.send()
    assert handle.accepted
    assert spin_until(harness.node, lambda: len(harness.jeps) >= 5, 20)
    cancel = handle.cancel_goal_async()
    assert spin_until(harness.node, cancel.done, 10)
    res = harness.result(handle)
    assert res.status == STATUS_CANCELED
    assert res.result.stop_reason == R.STOP_CANCELED and "cancel" in res.result.message
    # The last JEP repeats the one before it (hold), and nothing is published between goals.
    # The held JEP and the result travel on different topics: let what is in flight land, then
    # nothing more may come.
    spin_until(harness.node, lambda: False, 1.0)
    n = len(harness.jeps)
    spin_until(harness.node, lambda: len(harness.jeps) > n, 1.5)
    assert len(harness.jeps) == n, "published arm/jep after the goal ended"
    assert list(harness.jeps[-1].position) == list(harness.jeps[-2].position)
    assert harness.ceps[-1].mode == CartesianEquilibriumPoint.MODE_HOLD


def test_start_hooked_false_without_a_handle_frame_and_bad_goals_are_refused(harness):
    handle = harness.send(start_hooked=False)
    assert handle.accepted
    res = harness.result(handle)
    assert res.status == STATUS_ABORTED
    assert res.result.stop_reason == R.STOP_INVALID_GOAL
    assert "handle.header.frame_id ''" in res.result.message, res.result.message
    for bad in (dict(goal_angle=-0.1), dict(goal_distance=math.nan), dict(goal_angle=math.inf), dict(hook_orientation=7)):
        assert not harness.send(**bad).accepted, bad
    assert spin_until(harness.node, lambda: "goal_angle = -0.1" in harness.proc.text(), 5)
    assert not harness.jeps, "a refused goal must not move the arm"


def test_malformed_inputs_are_refused_naming_the_field_and_the_pull_goes_on(harness):
    """Every subscription applies its message's one rule (msg_conversions): a wrench in another
    frame or with a NaN, odometry with an empty child frame or a non-unit quaternion, an estimate
    of an unknown kind or in another frame, a joint state without the torso: each is refused with
    the reason, and a pull fed such messages between the good ones keeps its last good inputs."""
    h = harness
    wr_frame = WrenchStamped()
    wr_frame.header.frame_id = "hook_link"
    wr_nan = WrenchStamped()
    wr_nan.header.frame_id, wr_nan.wrench.force.y = "ft_sensor_link", math.nan
    od_child = Odometry()
    od_child.header.frame_id = "odom"
    od_quat = Odometry(child_frame_id="base_link")
    od_quat.header.frame_id, od_quat.pose.pose.orientation.w = "odom", 0.95
    mk_kind = MechanismKinematics(kind=7)
    mk_kind.header.frame_id = "odom"
    mk_frame = MechanismKinematics()
    mk_frame.header.frame_id = "map"
    js_short = JointState(name=ARM_JOINTS, position=[float(v) for v in Q])
    bad = [(1, wr_frame, "expected `ft_sensor_link`"), (1, wr_nan, "wrench.force.y"), (2, od_child, "child_frame_id"),
           (2, od_quat, "not a unit quaternion"), (3, mk_kind, "field `kind` = 7"), (3, mk_frame, "is `map`; expected `odom`"),
           (0, js_short, "joint `torso_lift_joint` is missing")]
    for pub_index, msg, words in bad:
        logged = repeat_until(h.node, lambda: h.pubs[pub_index].publish(msg), lambda: words in h.proc.text())
        assert logged, (words, h.proc.text()[-3000:])
    # A pull with every kind of bad message between the good ones (20 Hz) for 1 s.
    handle = h.send()
    assert handle.accepted
    assert spin_until(h.node, lambda: len(h.jeps) >= 2, 20), h.proc.text()[-2000:]
    n, k, end = len(h.jeps), len(h.ceps), time.monotonic() + 1.0
    while time.monotonic() < end:
        for pub_index, msg, _ in bad:
            h.pubs[pub_index].publish(msg)
        spin_until(h.node, lambda: False, 0.05)
    assert len(h.jeps) >= n + 7, f"{len(h.jeps) - n} JEPs in 1 s"
    # Judged on the CEPs of that second only (the ones before it pulled with the estimate already).
    assert any(c.mode == CartesianEquilibriumPoint.MODE_PULL for c in h.ceps[k:]), (
        "the rotary estimate was lost", [c.mode for c in h.ceps[k:]])
    cancel = handle.cancel_goal_async()
    assert spin_until(h.node, cancel.done, 10)
    assert h.result(handle).result.stop_reason == R.STOP_CANCELED


def test_goal_angle_reached_succeeds(harness):
    # The fake estimate says 0.05 rad open: a goal of 0.04 rad is reached at once.
    handle = harness.send(goal_angle=0.04)
    res = harness.result(handle)
    assert res.status == STATUS_SUCCEEDED, res.result.message
    assert res.result.stop_reason == R.STOP_GOAL_REACHED and res.result.success
    assert abs(res.result.final_opening - 0.05) < 1e-9


def test_sim_time_paces_the_loop_and_a_missing_stream_times_out(node, spawn, ns, frames):
    spawn("cep_controller", "--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true")
    h = Harness(node, ns, frames)
    clock = node.create_publisher(Clock, "/clock", 10)
    t = [1000 * 10**9]

    def tick_clock():
        t[0] += 50 * 10**6
        clock.publish(Clock(clock=Time(sec=t[0] // 10**9, nanosec=t[0] % 10**9)))

    timer = node.create_timer(0.05, tick_clock)  # sim time at wall speed
    h.ready()
    handle = h.send()
    assert handle.accepted
    assert spin_until(node, lambda: len(h.jeps) >= 3, 20)
    stamps = [j.header.stamp.sec + j.header.stamp.nanosec * 1e-9 for j in h.jeps]
    assert all(1000.0 < s < t[0] * 1e-9 + 1e-6 for s in stamps), stamps  # stamped on the sim clock
    d = np.diff(stamps)  # 10 Hz of sim time (a late loop skips to the next /clock value)
    assert np.all(d > 0.1 - 1e-6) and abs(np.median(d) - 0.1) < 1e-6, d
    # Stop the sim clock: no ticks, no timeout (no sim time passes).
    timer.cancel()
    n = len(h.jeps)
    spin_until(node, lambda: False, 1.0)
    assert len(h.jeps) <= n + 1
    # Clock runs again but ft/wrench stops: hold, then STOP_SENSOR_TIMEOUT.
    h.pubs[1] = node.create_publisher(WrenchStamped, f"{ns}/unused_wrench", 10)
    timer = node.create_timer(0.05, tick_clock)
    res = h.result(handle)
    assert res.result.stop_reason == R.STOP_SENSOR_TIMEOUT, res.result.message
    assert "ft/wrench" in res.result.message


def test_a_stopped_clock_ends_the_goal_instead_of_hanging(node, spawn, ns, frames):
    spawn("cep_controller", "--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true", "-p", "clock_timeout_s:=1.5")
    h = Harness(node, ns, frames)
    clock = node.create_publisher(Clock, "/clock", 10)
    t = [2000 * 10**9]

    def tick_clock():
        t[0] += 50 * 10**6
        clock.publish(Clock(clock=Time(sec=t[0] // 10**9, nanosec=t[0] % 10**9)))

    timer = node.create_timer(0.05, tick_clock)
    h.ready()
    handle = h.send()
    assert handle.accepted
    assert spin_until(node, lambda: len(h.jeps) >= 3, 20)
    timer.cancel()  # the simulator "dies": /clock stops for good
    t0 = time.monotonic()
    res = h.result(handle)
    assert res.result.stop_reason == R.STOP_SENSOR_TIMEOUT, res.result.message
    assert "/clock" in res.result.message
    assert 1.0 < time.monotonic() - t0 < 10.0


def test_a_goal_without_the_estimator_reset_ends_with_a_fault(node, spawn, ns, frames):
    spawn("cep_controller", "--ros-args", "-r", f"__ns:={ns}", "-p", "reset_timeout_s:=0.5")
    h = Harness(node, ns, frames)
    h.ready()
    node.destroy_service(h.reset_srv)  # no kinematics_estimator: its track could not be cleared
    spin_until(node, lambda: False, 0.5)
    handle = h.send()
    assert handle.accepted
    res = h.result(handle)
    assert res.result.stop_reason == R.STOP_FAULT, res.result.message
    assert "kinematics_estimator/reset" in res.result.message
    spin_until(node, lambda: h.jeps, 1.0)
    assert not h.jeps, "pulled without a fresh estimator track"


def test_the_yaw_parameters_are_read_and_an_out_of_range_gain_is_refused(harness):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    h = harness
    client = AsyncParameterClient(h.node, f"{h.ns}/cep_controller")
    assert client.wait_for_services(timeout_sec=15)
    # ros2 param get /ns/cep_controller left_hook_yaw_deflection_gain   # 1.0
    f = client.get_parameters(["left_hook_yaw_deflection_gain", "max_yaw_lead_rad", "max_hook_yaw_rad"])
    assert spin_until(h.node, f.done, 10)
    values = [v.double_value for v in f.result().values]
    assert values[0] == 1.0 and abs(values[1] - math.radians(10)) < 1e-12 and abs(values[2] - math.radians(20)) < 1e-12
    # ros2 param set /ns/cep_controller left_hook_yaw_deflection_gain 3.0   -> refused (0 .. 2)
    f = client.set_parameters([Parameter("left_hook_yaw_deflection_gain", Parameter.Type.DOUBLE, 3.0)])
    assert spin_until(h.node, f.done, 10)
    r = f.result().results[0]
    assert not r.successful and "left_hook_yaw_deflection_gain" in r.reason, r.reason
    f = client.set_parameters([Parameter("left_hook_yaw_deflection_gain", Parameter.Type.DOUBLE, 0.5)])
    assert spin_until(h.node, f.done, 10) and f.result().results[0].successful, f.result()
