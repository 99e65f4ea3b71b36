"""base_controller over DDS (paper sec. VI, eqs. (9)-(12); sec. III, the approach).

With fake `/joint_states`, `odom` and `cep` published by the test (the mock_hardware start
posture, the base at the odom origin): the node's parameters are listed, described, set and
refused through the parameter services; a CEP near the workspace boundary gives a cmd_vel at the
documented 0.075 m/s whose direction carries the CEP back inside (probed independently: the
node's own signed distance at the CEP moved the way the base's motion moves it in the torso
frame); a CEP far inside gives zero; stale inputs give zero twists, a lost `cep` ends the pull
with one zero twist; malformed messages are refused with a log line naming the field; with the
fake odom standing still, `~/move_to` goals end ABORTED on the timeout, on a stall and on lost
odom, each with its reason and a zero twist.
Over the real mock_hardware (omni base, arm_impedance, `odom:=ground_truth/odom`): `~/move_to`
reaches a goal 0.5 m away within 3 cm / 4 deg with feedback; a goal can be cancelled; bad goals
and goals during a pull are refused.

The workspace slices are computed once per session into a temporary cache directory
(`workspace_cache_dir`), then loaded by every later node."""
import math
import re
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState

from epc_msgs.action import MoveBase
from epc_msgs.msg import BaseControllerState as State
from epc_msgs.msg import CartesianEquilibriumPoint as Cep
from epc_msgs.msg import MechanismKinematics

from conftest import spin_until
from urdf_gravity import Arm

ARM_JOINTS = [f"arm_j{i}" for i in range(7)]
Q = np.radians([20.1, 8.6, 0.0, 74.5, 0.0, 0.0, 0.0])  # mock_hardware's start posture
TORSO_M = 0.4
SPEED = 0.075  # base_speed_m_per_s, the released segway_motion_local value


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("workspace_cache")


@pytest.fixture(scope="module")
def tip0():
    """The hook tip in base_link at (TORSO_M, Q), by numpy FK along the URDF's joints."""
    _, pos = Arm(root="base_link", tip="hook_tip").fk(dict(zip(ARM_JOINTS, Q), torso_lift_joint=TORSO_M))
    return np.asarray(pos, float)


def start_node(spawn, ns, cache_dir, *extra):
    return spawn("base_controller", "--ros-args", "-r", f"__ns:={ns}", "-p", f"workspace_cache_dir:={cache_dir}", *extra)


class Fake:
    """The node with fake inputs, published at 50 Hz from a timer while the test spins."""

    def __init__(self, node, ns, spawn, cache_dir, *params):
        args = ["-r", f"/joint_states:={ns}/joint_states", "-p", "joints_timeout_s:=0.3"]
        for p in params:
            args += ["-p", p]
        self.proc = start_node(spawn, ns, cache_dir, *args)
        self.node, self.ns = node, ns
        self.states, self.cmds = [], []
        node.create_subscription(State, f"{ns}/base_controller/state", self.states.append, 100)
        node.create_subscription(Twist, f"{ns}/cmd_vel", self.cmds.append, 100)
        self.js = node.create_publisher(JointState, f"{ns}/joint_states", 10)
        self.odom = node.create_publisher(Odometry, f"{ns}/odom", 10)
        self.cep = node.create_publisher(Cep, f"{ns}/cep", 10)
        self.send = {"joints": True, "odom": True, "cep": True}
        self.cep_xyz, self.cep_mode, self.cep_frame, self.cep_nan = None, Cep.MODE_PULL, "odom", False
        self.q = Q
        node.create_timer(0.02, self._publish)
        assert spin_until(node, lambda: len(self.states) > 0 and self.cep.get_subscription_count() > 0
                          and self.js.get_subscription_count() > 0 and self.odom.get_subscription_count() > 0, 120), \
            self.proc.text()[-3000:]

    def _publish(self):
        now = self.node.get_clock().now().to_msg()
        if self.send["joints"]:
            self.js.publish(JointState(name=["torso_lift_joint"] + ARM_JOINTS[::-1],
                                       position=[TORSO_M] + [float(v) for v in self.q[::-1]]))
        if self.send["odom"]:
            o = Odometry()
            o.header.stamp, o.header.frame_id, o.child_frame_id = now, "odom", "base_link"
            o.pose.pose.orientation.w = 1.0
            self.odom.publish(o)
        if self.send["cep"] and self.cep_xyz is not None:
            c = Cep(mode=self.cep_mode)
            c.header.stamp, c.header.frame_id = now, self.cep_frame
            x, y, z = (float(v) for v in self.cep_xyz)
            c.pose.position.x, c.pose.position.y, c.pose.position.z = (math.nan if self.cep_nan else x), y, z
            c.pose.orientation.w = 1.0  # the hook up (finger along z)
            self.cep.publish(c)

    def wait(self, predicate, timeout=10.0):
        return spin_until(self.node, predicate, timeout)

    def state_after(self, predicate=lambda s: True, timeout=10.0):
        """The first state published after now (plus two settling ticks) that satisfies predicate."""
        n = len(self.states)
        hit = lambda: [s for s in self.states[n + 2:] if predicate(s)]
        summary = lambda: [(s.status, s.status_text, s.close_point, round(s.x_close.x, 4), round(s.x_close.y, 4),
                            round(s.x_close.z, 3), round(s.signed_distance, 4)) for s in self.states[-2:]]
        assert self.wait(lambda: bool(hit()), timeout), (self.cep_xyz, summary(), self.proc.text()[-1500:])
        return hit()[0]

    def distance_at(self, p):
        """The node's signed distance (m) of a CEP at p (base_link = odom here) when eq. (9)
        picks it as x_close; +inf when it picks the hook tip (the CEP is further inside). At the
        hook tip itself either may be picked: the two FKs agree to well under 0.1 mm."""
        self.cep_xyz = p
        near = lambda s: abs(s.x_close.x - p[0]) < 1e-4 and abs(s.x_close.y - p[1]) < 1e-4
        s = self.state_after(lambda s: s.close_point == State.CLOSE_POINT_HOOK_TIP or
                             (s.close_point == State.CLOSE_POINT_CEP and near(s)))
        return (s.signed_distance if near(s) else math.inf), s


def near_boundary(fake, tip0):
    """A CEP 1.5-4 cm inside the boundary behind the start hook tip (towards the robot), found by
    walking and bisecting on the node's reported distance."""
    d0, _ = fake.distance_at(tip0)
    assert d0 > 0.06, f"the start hook tip should be well inside the workspace: {d0}"
    lo, hi = 0.0, None
    for s in np.arange(0.05, 0.8, 0.05):
        if fake.distance_at(tip0 - [s, 0.0, 0.0])[0] < 0.015:
            hi = s
            break
        lo = s
    assert hi is not None, "no boundary within 0.8 m behind the hook tip"
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        d, s = fake.distance_at(tip0 - [mid, 0.0, 0.0])
        if 0.015 <= d <= 0.04:
            return tip0 - [mid, 0.0, 0.0], d
        lo, hi = (mid, hi) if d > 0.04 else (lo, mid)
    raise AssertionError("bisection did not land 1.5-4 cm inside")


def test_parameters_are_listed_described_set_and_refused(node, spawn, ns, cache_dir):
    p = start_node(spawn, ns, cache_dir)
    client = AsyncParameterClient(node, f"{ns}/base_controller")
    assert client.wait_for_services(timeout_sec=120), p.text()[-2000:]
    f = client.list_parameters([], 0)
    assert spin_until(node, f.done, 10)
    names = set(f.result().result.names)
    for n in ("rate_hz", "activation_distance_m", "repulsion_radius_m", "base_speed_m_per_s", "yaw_hold_gain_per_s",
              "cep_timeout_s", "joints_timeout_s", "odom_timeout_s", "move_to.tolerance_xy_m",
              "move_to.tolerance_yaw_rad", "workspace_cache_dir", "use_sim_time", "door_clearance_m", "footprint_m",
              "door_lookahead_rad", "mechanism_timeout_s", "standoff_gain_per_s", "standoff_slack_m"):
        assert n in names, (n, names)
    f = client.describe_parameters(["base_speed_m_per_s"])
    assert spin_until(node, f.done, 10)
    d = f.result().descriptors[0]
    assert d.description.startswith("[m/s]") and "0.075" in d.description, d.description
    f = client.get_parameters(["activation_distance_m", "move_to.tolerance_yaw_rad"])
    assert spin_until(node, f.done, 10)
    assert [v.double_value for v in f.result().values] == [0.05, pytest.approx(math.radians(4.0))]

    def set_(name, kind, value):
        f = client.set_parameters([Parameter(name, kind, value)])
        assert spin_until(node, f.done, 10)
        return f.result().results[0]

    assert set_("activation_distance_m", Parameter.Type.DOUBLE, 0.04).successful
    r = set_("fallback_distance_m", Parameter.Type.DOUBLE, 0.045)
    assert not r.successful and "activation_distance_m" in r.reason, r.reason
    r = set_("rate_hz", Parameter.Type.DOUBLE, 1000.0)
    assert not r.successful and "outside" in r.reason, r.reason
    # ros2 param set /ns/base_controller footprint_m "[0.35, -0.35, -0.25, 0.25]"   -> refused (x_min > x_max)
    r = set_("footprint_m", Parameter.Type.DOUBLE_ARRAY, [0.35, -0.35, -0.25, 0.25])
    assert not r.successful and "footprint_m" in r.reason, r.reason
    r = set_("workspace_cache_dir", Parameter.Type.STRING, "/tmp/elsewhere")
    assert not r.successful and "read-only" in r.reason, r.reason
    assert "parameters set: activation_distance_m" in p.text()
    # The parameter services answer while the workspace slices load; then the node is ready.
    assert spin_until(node, lambda: "ready:" in p.text(), 120), p.text()[-2000:]
    line = next(l for l in p.text().splitlines() if "workspace:" in l)
    assert re.search(r"workspace: \d+ \+ \d+ slices", line), line
    print(line)


def test_a_cep_near_the_boundary_moves_the_base_at_0_075_m_per_s_carrying_it_inside(node, spawn, ns, cache_dir, tip0):
    fake = Fake(node, ns, spawn, cache_dir)
    p, d = near_boundary(fake, tip0)
    fake.cep_xyz = p
    s = fake.state_after(lambda s: abs(s.x_close.x - p[0]) < 1e-4)
    assert s.status == State.STATUS_PULL_REPEL, s
    assert s.hook_orientation == State.HOOK_UP and s.points_in_c > 0 and abs(s.yaw_error) < 1e-9
    n = len(fake.cmds)
    assert fake.wait(lambda: len(fake.cmds) >= n + 3)
    v = np.array([fake.cmds[-1].linear.x, fake.cmds[-1].linear.y])
    assert abs(np.linalg.norm(v) - SPEED) < 1e-6, v  # yaw held at 0: no rotation term
    assert fake.cmds[-1].angular.z == 0.0 and v[0] <= 0.0, "no motion towards the mechanism"
    assert np.allclose([s.cmd_vel.linear.x, s.cmd_vel.linear.y], v, atol=1e-9), "state carries the twist"
    # A base moving by v dt moves a world-fixed CEP by -v dt in the torso frame: 1 cm of that must
    # carry the CEP further inside (eq. (12): the base follows the boundary, the CEP leaves it).
    d_after, _ = fake.distance_at(p - np.append(v / SPEED * 0.01, 0.0))
    assert d_after > d + 0.005, (d, d_after)
    assert "pull coordination on: cep reports MODE_PULL, hook up" in fake.proc.text()


def test_a_cep_far_inside_gives_zero_and_hold_ends_the_pull_with_one_zero_twist(node, spawn, ns, cache_dir, tip0):
    fake = Fake(node, ns, spawn, cache_dir)
    d, s = fake.distance_at(tip0)
    assert d > 0.05 and s.status == State.STATUS_PULL_INACTIVE, s
    n = len(fake.cmds)
    assert fake.wait(lambda: len(fake.cmds) >= n + 3)
    assert all(c.linear.x == 0.0 and c.linear.y == 0.0 and c.angular.z == 0.0 for c in fake.cmds[n:])
    # MODE_HOLD (the pull ended): one zero twist, then nothing, and the state says DISABLED.
    fake.cep_mode = Cep.MODE_HOLD
    fake.state_after(lambda s: s.status == State.STATUS_DISABLED)
    n = len(fake.cmds)
    fake.wait(lambda: False, 1.0)
    assert len(fake.cmds) - n <= 1 and all(c.linear.x == 0.0 for c in fake.cmds[n:])
    assert "pull coordination off: cep reports MODE_HOLD" in fake.proc.text()


def test_stale_inputs_stop_the_base_and_a_lost_cep_ends_the_pull(node, spawn, ns, cache_dir, tip0):
    fake = Fake(node, ns, spawn, cache_dir)
    p, _ = near_boundary(fake, tip0)
    fake.cep_xyz = p
    fake.state_after(lambda s: s.status == State.STATUS_PULL_REPEL)
    for stream, name in (("joints", "/joint_states"), ("odom", "odom")):
        fake.send[stream] = False
        s = fake.state_after(lambda s: s.status == State.STATUS_INPUT_STALE, 5)
        assert name in s.status_text and "base stopped" in s.status_text, s.status_text
        n = len(fake.cmds)
        assert fake.wait(lambda: len(fake.cmds) >= n + 3), "zero twists keep coming while stale"
        assert all(c.linear.x == 0.0 and c.linear.y == 0.0 and c.angular.z == 0.0 for c in fake.cmds[n:])
        fake.send[stream] = True
        fake.state_after(lambda s: s.status == State.STATUS_PULL_REPEL, 5)
    # cep stops (the CEP controller died): zero twists, then after cep_lost_disable_s (1 s) the
    # pull ends: the state says DISABLED and cmd_vel falls silent.
    fake.send["cep"] = False
    s = fake.state_after(lambda s: s.status == State.STATUS_INPUT_STALE, 5)
    assert "cep" in s.status_text
    fake.state_after(lambda s: s.status == State.STATUS_DISABLED, 5)
    assert "pull coordination off: cep stale" in fake.proc.text()
    # The final zero twist and the DISABLED state travel on different topics: either may arrive
    # first. Let it land, then nothing more may come.
    fake.wait(lambda: False, 0.4)
    n = len(fake.cmds)
    last = fake.cmds[-1]
    assert last.linear.x == 0.0 and last.linear.y == 0.0 and last.angular.z == 0.0, last
    fake.wait(lambda: False, 0.6)
    assert len(fake.cmds) == n, "nothing after the final zero twist"
    assert fake.cmds[-1].linear.x == 0.0 and fake.cmds[-1].linear.y == 0.0


def test_malformed_messages_are_refused_naming_the_field(node, spawn, ns, cache_dir, tip0):
    fake = Fake(node, ns, spawn, cache_dir)
    fake.cep_xyz = tip0
    fake.state_after(lambda s: s.status == State.STATUS_PULL_INACTIVE)
    fake.cep_nan = True
    assert fake.wait(lambda: f"rejected input: {ns}/cep: field `pose.position.x` is NaN" in fake.proc.text(), 10), \
        fake.proc.text()[-2000:]
    # Only refused CEPs: the last good one ages and the base is stopped.
    s = fake.state_after(lambda s: s.status == State.STATUS_INPUT_STALE, 5)
    assert "cep" in s.status_text
    fake.cep_nan, fake.cep_frame = False, "map"
    assert fake.wait(lambda: "field `header.frame_id` is `map`; expected `odom`" in fake.proc.text(), 10)
    fake.cep_frame = "odom"
    fake.state_after(lambda s: s.status == State.STATUS_PULL_INACTIVE, 5)
    fake.cep_mode = 9
    assert fake.wait(lambda: "field `mode` = 9 is not one of" in fake.proc.text(), 10)


def move_goal(x, y, yaw, frame="odom"):
    g = MoveBase.Goal()
    g.target = PoseStamped()
    g.target.header.frame_id = frame
    g.target.pose.position.x, g.target.pose.position.y = float(x), float(y)
    g.target.pose.orientation.z, g.target.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return g


def send_goal(node, client, goal, feedback):
    f = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
    assert spin_until(node, f.done, 15)
    return f.result()


def test_move_to_is_refused_during_a_pull(node, spawn, ns, cache_dir, tip0):
    fake = Fake(node, ns, spawn, cache_dir)
    fake.cep_xyz = tip0
    fake.state_after(lambda s: s.status == State.STATUS_PULL_INACTIVE)
    client = ActionClient(node, MoveBase, f"{ns}/base_controller/move_to")
    assert client.wait_for_server(timeout_sec=15)
    assert not send_goal(node, client, move_goal(0.1, 0.0, 0.0), []).accepted
    assert fake.wait(lambda: "~/move_to is refused during a pull" in fake.proc.text(), 5)


def yaw_of(o):
    q = o.pose.pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


def test_move_to_drives_the_omni_base_to_a_goal_half_a_metre_away_and_can_be_cancelled(node, spawn, ns, cache_dir):
    spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "base_mode:=omni")
    spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    bc = start_node(spawn, ns, cache_dir, "-p", "use_sim_time:=true", "-r", "odom:=ground_truth/odom")
    truth, cmds = [], []
    node.create_subscription(Odometry, f"{ns}/ground_truth/odom", truth.append, 100)
    node.create_subscription(Twist, f"{ns}/cmd_vel", cmds.append, 100)
    client = ActionClient(node, MoveBase, f"{ns}/base_controller/move_to")
    assert client.wait_for_server(timeout_sec=120), bc.text()[-2000:]
    assert spin_until(node, lambda: len(truth) > 10, 30)
    # Bad goals are refused with the field named.
    assert not send_goal(node, client, move_goal(0.3, -0.4, 0.0, frame="map"), []).accepted
    assert not send_goal(node, client, move_goal(math.nan, -0.4, 0.0), []).accepted
    text = bc.text()
    assert "goal rejected: field `target.header.frame_id` is `map`; expected `odom`" in text, text[-2000:]
    assert "goal rejected: field `target.pose.position.x` is NaN" in text
    # 0.5 m away (0.3 forward, 0.4 to the right) and 10 deg of yaw.
    x0, y0 = truth[-1].pose.pose.position.x, truth[-1].pose.pose.position.y
    gx, gy, gyaw = x0 + 0.3, y0 - 0.4, math.radians(10.0)
    feedback = []
    t0 = time.monotonic()
    h = send_goal(node, client, move_goal(gx, gy, gyaw), feedback)
    assert h.accepted
    f = h.get_result_async()
    assert spin_until(node, f.done, 120), bc.text()[-2000:]
    r = f.result().result
    assert r.success and r.reason == MoveBase.Result.REASON_SUCCEEDED, (r, bc.text()[-2000:])
    assert abs(r.error_x) <= 0.03 and abs(r.error_y) <= 0.03 and abs(r.error_yaw) <= math.radians(4.0), r
    assert len(feedback) > 10 and feedback[0].distance > 0.4 and feedback[-1].distance < 0.06
    assert all(b.elapsed >= a.elapsed for a, b in zip(feedback, feedback[1:]))
    assert all(math.hypot(c.linear.x, c.linear.y) <= 0.3 + 1e-9 for c in cmds), "move_to.max_speed_m_per_s"
    spin_until(node, lambda: False, 0.5)  # the final zero twist goes out in the tick that reports success
    assert cmds[-1].linear.x == 0.0 and cmds[-1].linear.y == 0.0 and cmds[-1].angular.z == 0.0
    t = truth[-1]
    err = math.hypot(t.pose.pose.position.x - gx, t.pose.pose.position.y - gy)
    assert err <= 0.035 and abs(yaw_of(t) - gyaw) <= math.radians(4.0), (err, math.degrees(yaw_of(t)))
    print(f"move_to 0.5 m: {time.monotonic() - t0:.1f} s wall, {feedback[-1].elapsed:.1f} s sim, final error {err * 100:.1f} cm")
    # A second goal 1 m back, cancelled after some motion: CANCELED, and the base is stopped.
    feedback2 = []
    h = send_goal(node, client, move_goal(gx - 1.0, gy, gyaw), feedback2)
    assert h.accepted
    assert spin_until(node, lambda: len(feedback2) > 5, 60)
    c = h.cancel_goal_async()
    assert spin_until(node, c.done, 10)
    f = h.get_result_async()
    assert spin_until(node, f.done, 15)
    r = f.result().result
    assert f.result().status == 5 and r.reason == MoveBase.Result.REASON_CANCELED and not r.success, f.result()
    n = len(cmds)
    spin_until(node, lambda: False, 0.5)
    assert cmds[-1].linear.x == 0.0 and cmds[-1].linear.y == 0.0 and len(cmds) - n <= 1


def end_of(node, client, goal, timeout):
    """Send `goal`, wait for its end; (status, result, feedback)."""
    feedback = []
    h = send_goal(node, client, goal, feedback)
    assert h.accepted
    f = h.get_result_async()
    assert spin_until(node, f.done, timeout)
    return f.result().status, f.result().result, feedback


def test_move_to_ends_on_timeout_stall_and_lost_odom_and_stops_the_base(node, spawn, ns, cache_dir):
    """With the fake odom standing still at the origin, a goal 1 m away never gets closer: the
    node's own limits end it. Each end is ABORTED (status 6) with its reason, and the last twist
    is zero."""
    fake = Fake(node, ns, spawn, cache_dir, "move_to.timeout_s:=1.5", "move_to.progress_window_s:=30.0",
                "move_to_odom_lost_s:=0.5", "odom_timeout_s:=0.3")
    client = ActionClient(node, MoveBase, f"{ns}/base_controller/move_to")
    assert client.wait_for_server(timeout_sec=15)
    # ros2 action send_goal /ns/base_controller/move_to epc_msgs/action/MoveBase \
    #   "{target: {header: {frame_id: odom}, pose: {position: {x: 1.0}, orientation: {w: 1.0}}}}"
    status, r, feedback = end_of(node, client, move_goal(1.0, 0.0, 0.0), 15)
    assert status == 6 and r.reason == MoveBase.Result.REASON_TIMEOUT and not r.success, r
    assert "move_to.timeout_s = 1.5" in r.message and feedback and abs(abs(r.error_x) - 1.0) < 1e-3, r
    assert fake.wait(lambda: fake.cmds and fake.cmds[-1].linear.x == 0.0, 2)
    # Stalled: no progress of progress_min_m within the window (the timeout now far off).
    p = AsyncParameterClient(node, f"{ns}/base_controller")
    assert p.wait_for_services(timeout_sec=10)
    # ros2 param set /ns/base_controller move_to.timeout_s 60.0 (and move_to.progress_window_s 1.0)
    f = p.set_parameters([Parameter("move_to.timeout_s", Parameter.Type.DOUBLE, 60.0),
                          Parameter("move_to.progress_window_s", Parameter.Type.DOUBLE, 1.0)])
    assert spin_until(node, f.done, 10) and all(x.successful for x in f.result().results), f.result()
    status, r, _ = end_of(node, client, move_goal(1.0, 0.0, 0.0), 15)
    assert status == 6 and r.reason == MoveBase.Result.REASON_STALLED and not r.success, r
    assert "move_to.progress_window_s = 1" in r.message, r.message
    assert fake.wait(lambda: fake.cmds and fake.cmds[-1].linear.x == 0.0, 2)
    # Odom lost mid-goal: zero twists at once (stale after odom_timeout_s), the goal ends after
    # move_to_odom_lost_s more.
    f = p.set_parameters([Parameter("move_to.progress_window_s", Parameter.Type.DOUBLE, 60.0)])
    assert spin_until(node, f.done, 10) and f.result().results[0].successful
    feedback = []
    h = send_goal(node, client, move_goal(1.0, 0.0, 0.0), feedback)
    assert h.accepted and spin_until(node, lambda: len(feedback) > 3, 10)
    assert any(c.linear.x > 0.0 for c in fake.cmds[-5:]), "the base was driving towards the goal"
    fake.send["odom"] = False
    t_lost = time.monotonic()
    f = h.get_result_async()
    assert spin_until(node, f.done, 10)
    waited = time.monotonic() - t_lost
    r = f.result().result
    assert f.result().status == 6 and r.reason == MoveBase.Result.REASON_ODOM_LOST and not r.success, r
    assert "move_to_odom_lost_s" in r.message and 0.6 <= waited <= 5.0, (r.message, waited)
    assert fake.cmds[-1].linear.x == 0.0 and fake.cmds[-1].angular.z == 0.0
    print(f"odom lost: the goal ended {waited:.2f} s after the last odom (0.3 s stale + 0.5 s lost)")



def test_a_door_panel_swinging_at_the_base_moves_it_away_and_a_bad_estimate_is_refused(node, spawn, ns, cache_dir,
                                                                                        tip0):
    """The door clearance (our addition): with the CEP far inside the workspace (eqs. (9)-(12)
    give zero), a rotary estimate on `mechanism/kinematics` whose panel, from a hinge 5 cm beside
    the base's right side through the hook tip, passes within `door_clearance_m` of the footprint
    moves the base at `max_speed_m_per_s`; an estimate in the wrong frame is refused naming the
    field, and once the estimate goes stale the twist is zero again."""
    fake = Fake(node, ns, spawn, cache_dir)
    d, s = fake.distance_at(tip0)
    assert d > 0.05 and s.status == State.STATUS_PULL_INACTIVE, s
    pub = node.create_publisher(MechanismKinematics, f"{ns}/mechanism/kinematics", 10)
    hinge = np.array([0.0, -0.30, float(tip0[2])])  # base_link = odom here; the footprint's edge is y = -0.25
    sent = {"frame": "odom", "on": True}

    def publish():
        if not sent["on"]:
            return
        mk = MechanismKinematics(kind=MechanismKinematics.KIND_ROTARY)
        mk.header.stamp, mk.header.frame_id = node.get_clock().now().to_msg(), sent["frame"]
        mk.rotation_center.x, mk.rotation_center.y, mk.rotation_center.z = (float(v) for v in hinge)
        mk.axis.z = 1.0
        mk.radius = float(np.linalg.norm((tip0 - hinge)[:2]))
        mk.fit_residual, mk.num_points, mk.opening = 0.001, 40, 0.3
        pub.publish(mk)

    node.create_timer(0.2, publish)  # the estimator's 5 Hz
    # ros2 topic pub -r 5 /ns/mechanism/kinematics epc_msgs/msg/MechanismKinematics \
    #   "{header: {frame_id: odom}, kind: 1, rotation_center: {x: 0.0, y: -0.3}, axis: {z: 1.0}, radius: R}"
    moving = lambda: fake.cmds and math.hypot(fake.cmds[-1].linear.x, fake.cmds[-1].linear.y) > 0.09
    assert fake.wait(moving, 10), (fake.cmds[-3:], fake.proc.text()[-1500:])
    c = fake.cmds[-1]
    assert abs(math.hypot(c.linear.x, c.linear.y) - 0.1) < 1e-6, c
    # Stale: the publisher stops; after mechanism_timeout_s (1 s) the twist is zero again.
    sent["on"] = False
    assert fake.wait(lambda: fake.cmds and fake.cmds[-1].linear.x == 0.0 and fake.cmds[-1].linear.y == 0.0, 5)
    # Refused: the wrong frame never moves the base.
    sent["frame"], sent["on"] = "map", True
    assert fake.wait(lambda: "mechanism/kinematics" in fake.proc.text() and "`map`" in fake.proc.text(), 5), \
        fake.proc.text()[-1500:]
    n = len(fake.cmds)
    fake.wait(lambda: False, 1.0)
    assert all(x.linear.x == 0.0 and x.linear.y == 0.0 for x in fake.cmds[n:])


def test_the_base_backs_away_when_the_hook_tip_comes_closer_than_at_the_pulls_start(node, spawn, ns, cache_dir,
                                                                                     tip0):
    """The standoff (our addition): the hook tip's x in base_link at the pull's first tick is
    kept less `standoff_slack_m` (2 cm), at `standoff_gain_per_s` (2 /s) of the excess. The CEP
    stays at the start tip, far inside the workspace (eqs. (9)-(12) give zero); the fake joint
    states then bend the elbow so that the tip comes 5 cm closer: the base backs away at
    2 x (0.05 - 0.02) = 0.06 m/s, and, in a new pull after the gain is set to 0, not at all."""
    fake = Fake(node, ns, spawn, cache_dir)
    d, s = fake.distance_at(tip0)
    assert d > 0.05 and s.status == State.STATUS_PULL_INACTIVE, s
    assert all(c.linear.x == 0.0 for c in fake.cmds[-3:])
    # The elbow (arm_j3) angle that brings the tip 5 cm closer along base_link x, by bisection.
    arm = Arm(root="base_link", tip="hook_tip")
    tip_x = lambda q: float(np.asarray(arm.fk(dict(zip(ARM_JOINTS, q), torso_lift_joint=TORSO_M))[1])[0])
    lo, hi = Q[3], Q[3] + 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        q = Q.copy()
        q[3] = mid
        lo, hi = (mid, hi) if tip0[0] - tip_x(q) < 0.05 else (lo, mid)
    q = Q.copy()
    q[3] = 0.5 * (lo + hi)
    assert abs(tip0[0] - tip_x(q) - 0.05) < 1e-6
    fake.q = q
    backing = lambda: fake.cmds and fake.cmds[-1].linear.x < -0.05
    assert fake.wait(backing, 10), (fake.cmds[-3:], fake.proc.text()[-1500:])
    assert fake.wait(lambda: abs(fake.cmds[-1].linear.x + 0.06) < 2e-3, 5), fake.cmds[-1]
    assert fake.states[-1].status == State.STATUS_PULL_INACTIVE, fake.states[-1]
    # ros2 param set /ns/base_controller standoff_gain_per_s 0.0   (taken by the next pull)
    client = AsyncParameterClient(node, f"{ns}/base_controller")
    assert client.wait_for_services(timeout_sec=30)
    f = client.set_parameters([Parameter("standoff_gain_per_s", Parameter.Type.DOUBLE, 0.0)])
    assert spin_until(node, f.done, 10) and f.result().results[0].successful
    fake.cep_mode = Cep.MODE_HOLD
    fake.state_after(lambda s: s.status == State.STATUS_DISABLED)
    fake.q = Q
    fake.cep_mode = Cep.MODE_PULL
    fake.state_after(lambda s: s.status == State.STATUS_PULL_INACTIVE)
    fake.q = q
    n = len(fake.cmds)
    fake.wait(lambda: False, 1.5)
    assert len(fake.cmds) > n + 5 and all(c.linear.x == 0.0 for c in fake.cmds[n:]), fake.cmds[-1]
