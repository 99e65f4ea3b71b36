"""kinematics_estimator fed fake /joint_states and odom by rclpy (paper sec. V-B).

The hook tip is computed here with an independent numpy FK from urdf/epc_robot.urdf. The joints
stay fixed and the *base* moves: turned rigidly about a vertical hinge axis, the hook tip traces
a circle about that hinge (no IK needed); translated, it traces a straight line. Every sample
carries its own stamp, and the node stamps its output with the newest sample's, so a test knows
when everything it sent has been fitted: it republishes the last sample until an output with
that stamp arrives (never a single publish)."""
import math
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from epc_msgs.msg import MechanismKinematics

from conftest import repeat_until, spin_until
from urdf_gravity import Arm

ARM_JOINTS = [f"arm_j{i}" for i in range(7)]
# Names deliberately not in URDF order: the node must use the names.
NAMES = ["torso_lift_joint"] + ARM_JOINTS[::-1]
Q = np.radians([20.1, 8.6, 0.0, 74.5, 0.0, 0.0, 0.0])  # mock_hardware's start posture
TORSO_M = 0.4
ROTARY, PRISMATIC, UNKNOWN = MechanismKinematics.KIND_ROTARY, MechanismKinematics.KIND_PRISMATIC, MechanismKinematics.KIND_UNKNOWN


@pytest.fixture(scope="module")
def tip0():
    """The hook tip in base_link at (TORSO_M, Q), by numpy FK along the URDF's joints."""
    chain = Arm(root="base_link", tip="hook_tip")
    _, pos = chain.fk(dict(zip(ARM_JOINTS, Q), torso_lift_joint=TORSO_M))
    assert [j["name"] for j in chain.movable] == ["torso_lift_joint"] + ARM_JOINTS
    return pos


def stamp(t_ns):
    return Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)


def ns_of(t):
    return t.sec * 10**9 + t.nanosec


class Harness:
    def __init__(self, node, ns, spawn, *params, sim_time=False):
        args = ["--ros-args", "-r", f"__ns:={ns}", "-r", f"/joint_states:={ns}/joint_states"]
        for p in params:
            args += ["-p", p]
        if sim_time:
            args += ["-p", "use_sim_time:=true"]
        self.proc = spawn("kinematics_estimator", *args)
        self.node = node
        self.ns = ns
        self.out = []
        node.create_subscription(MechanismKinematics, f"{ns}/mechanism/kinematics", self.out.append, 100)
        self.js = node.create_publisher(JointState, f"{ns}/joint_states", 100)
        self.odom = node.create_publisher(Odometry, f"{ns}/odom", 100)
        self.clock = node.create_publisher(Clock, "/clock", 10) if sim_time else None
        self.t_ns = 1_000 * 10**9  # sample stamps (and sim time): 10 ms apart
        self.reset_client = node.create_client(Trigger, f"{ns}/kinematics_estimator/reset")
        assert spin_until(node, lambda: self.js.get_subscription_count() > 0 and self.odom.get_subscription_count() > 0
                          and node.count_publishers(f"{ns}/mechanism/kinematics") > 0, 15), self.proc.text()

    def log(self):
        return self.proc.text()

    def publish(self, base_xy, yaw, q=Q, torso=TORSO_M, odom=True, joints=True, advance=True, joint_msg=None, odom_msg=None):
        """One sample: the base pose, then a joint state stamped with the sample time."""
        if advance:
            self.t_ns += 10_000_000
        if self.clock is not None:
            self.clock.publish(Clock(clock=stamp(self.t_ns)))
        if odom:
            m = odom_msg or Odometry()
            if odom_msg is None:
                m.header.frame_id, m.child_frame_id = "odom", "base_link"
                m.header.stamp = stamp(self.t_ns)
                m.pose.pose.position.x, m.pose.pose.position.y = float(base_xy[0]), float(base_xy[1])
                m.pose.pose.orientation.z, m.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            self.odom.publish(m)
        if joints:
            m = joint_msg or JointState(name=NAMES, position=[float(torso)] + [float(v) for v in q[::-1]])
            m.header.stamp = stamp(self.t_ns)
            self.js.publish(m)
        rclpy_spin(self.node)

    def stream(self, poses, **kw):
        for xy, yaw in poses:
            self.publish(xy, yaw, **kw)
            time.sleep(0.002)

    def settle(self, xy, yaw, predicate=lambda m: True, timeout=15.0):
        """Publish the pose as a new sample, then republish it (on sim time with the clock
        advancing, else with the same stamp) until an output stamped with that sample or a later
        one (so every sample sent before has been fitted) satisfies predicate; return it. (An
        output without points is stamped with the node's clock instead: not a match.)"""
        self.publish(xy, yaw)
        want = self.t_ns
        hit = lambda: [m for m in self.out if m.num_points >= 1 and ns_of(m.header.stamp) >= want and predicate(m)]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if spin_until(self.node, lambda: bool(hit()), 0.1):
                return hit()[-1]
            self.publish(xy, yaw, advance=self.clock is not None)
        raise AssertionError(f"no output for the last sample; last outputs: {self.out[-3:]}\n{self.log()}")

    def start(self, xy, yaw):
        """Republish the first pose until the node holds one point."""
        return self.settle(xy, yaw, lambda m: m.num_points >= 1)

    def reset(self):
        assert self.reset_client.wait_for_service(timeout_sec=10)
        f = self.reset_client.call_async(Trigger.Request())
        assert spin_until(self.node, f.done, 10)
        return f.result()


def rclpy_spin(node):
    rclpy.spin_once(node, timeout_sec=0)


def door(tip0, side, degrees=60.0, n=400, noise_m=0.0003, seed=1):
    """Base poses turning the robot about a hinge 0.5 m to the side of the hook tip (side +1:
    hinge on +y, the handle swings clockwise seen from above). Returns (poses, hinge)."""
    hinge = tip0[:2] + np.array([0.0, 0.5 * side])
    rng = np.random.default_rng(seed)
    poses = []
    for i in range(n):
        theta = -side * math.radians(degrees) * i / (n - 1)
        c, s = math.cos(theta), math.sin(theta)
        base = hinge + np.array([[c, -s], [s, c]]) @ (-hinge) + rng.normal(0.0, noise_m, 2)
        poses.append((base, theta))
    return poses, hinge


def line(start, direction, length, n, yaw=0.0, noise_m=0.0003, seed=2):
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    rng = np.random.default_rng(seed)
    return [(np.asarray(start) + d * length * i / (n - 1) + rng.normal(0.0, noise_m, 2), yaw) for i in range(n)]


@pytest.mark.parametrize("side", [1, -1])
def test_door_arc_gives_hinge_radius_axis_and_opening(node, spawn, ns, tip0, side):
    h = Harness(node, ns, spawn)
    poses, hinge = door(tip0, side)
    first = h.start(*poses[0])
    assert first.header.frame_id == "odom"
    h.stream(poses)
    m = h.settle(*poses[-1], lambda m: m.kind == ROTARY)
    print(f"side {side:+d}: centre ({m.rotation_center.x:.4f}, {m.rotation_center.y:.4f}) vs {hinge}, radius {m.radius:.4f}, "
          f"opening {math.degrees(m.opening):.2f} deg, residual {m.fit_residual * 1e3:.2f} mm, {m.num_points} points")
    assert m.header.frame_id == "odom"
    assert abs(m.radius - 0.5) < 0.01
    assert math.hypot(m.rotation_center.x - hinge[0], m.rotation_center.y - hinge[1]) < 0.01
    assert abs(m.rotation_center.z - tip0[2]) < 1e-3, "centre at the track's height"
    assert (m.axis.x, m.axis.y, m.axis.z) == (0.0, 0.0, float(-side)), "axis right-handed with the opening"
    assert abs(math.degrees(m.opening) - 60.0) < 1.0
    assert m.num_points > 100 and m.fit_residual < 0.002
    assert "estimate now ROTARY" in h.log()


def test_straight_30cm_pull_is_prismatic_on_sim_time(node, spawn, ns, tip0):
    h = Harness(node, ns, spawn, sim_time=True)
    yaw = 0.3
    c, s = math.cos(yaw), math.sin(yaw)
    start = np.array([0.2, -0.1])
    tip_start = start + np.array([[c, -s], [s, c]]) @ tip0[:2]
    d = np.array([-0.8, 0.6])
    poses = line(start, d, 0.30, 300, yaw=yaw)
    h.start(*poses[0])
    h.stream(poses)
    m = h.settle(*poses[-1], lambda m: m.kind == PRISMATIC)
    print(f"axis ({m.axis.x:.4f}, {m.axis.y:.4f}), opening {m.opening:.4f} m, first ({m.rotation_center.x:.4f}, {m.rotation_center.y:.4f})")
    assert m.header.frame_id == "odom"
    assert m.header.stamp.sec < 10_000, "stamped with the samples' sim time, not wall time"
    assert np.dot([m.axis.x, m.axis.y], d / np.linalg.norm(d)) > 0.999 and m.axis.z == 0.0
    assert abs(m.opening - 0.30) < 0.005
    assert m.radius == 0.0
    assert math.hypot(m.rotation_center.x - tip_start[0], m.rotation_center.y - tip_start[1]) < 0.003, "first point"
    assert abs(m.rotation_center.z - tip0[2]) < 1e-3


def test_noise_only_and_one_cm_of_travel_stay_unknown(node, spawn, ns, tip0):
    h = Harness(node, ns, spawn)
    rng = np.random.default_rng(4)
    still = [(rng.normal(0.0, 0.001, 2), 0.0) for _ in range(300)]
    h.start(*still[0])
    h.stream(still)
    m = h.settle(*still[-1])
    assert m.kind == UNKNOWN and m.num_points >= 1, m
    assert (m.axis.x, m.axis.y, m.axis.z, m.radius, m.opening) == (0.0, 0.0, 0.0, 0.0, 0.0)
    short = line(still[-1][0], [-1.0, 0.2], 0.01, 100, noise_m=0.0005)
    h.stream(short)
    m = h.settle(*short[-1])
    assert m.kind == UNKNOWN, m
    assert all(o.kind == UNKNOWN for o in h.out), "never anything but UNKNOWN on degenerate data"


def test_reset_service_clears_the_track_and_a_jump_restarts_it(node, spawn, ns, tip0):
    h = Harness(node, ns, spawn)
    poses, _ = door(tip0, 1)
    h.start(*poses[0])
    h.stream(poses)
    h.settle(*poses[-1], lambda m: m.kind == ROTARY)
    r = h.reset()
    assert r.success and "track cleared" in r.message and "points dropped" in r.message, r.message
    # Continuing with 1 cm of motion: too little on its own, so the old arc must be gone.
    short = line(poses[-1][0], [-1.0, 0.0], 0.01, 50, yaw=poses[-1][1])
    h.stream(short)
    m = h.settle(*short[-1])
    assert m.kind == UNKNOWN and m.num_points < 20, m
    # Another arc, then the base teleports 2 m: the track restarts at the new place.
    assert h.reset().success
    poses2, _ = door(tip0, -1, n=300)
    h.start(*poses2[0])
    h.stream(poses2)
    h.settle(*poses2[-1], lambda m: m.kind == ROTARY)
    far = (poses2[-1][0] + np.array([2.0, 0.0]), poses2[-1][1])
    m = h.settle(*far, lambda m: m.num_points == 1)
    assert m.kind == UNKNOWN
    assert "jumped" in h.log() and "track restarted" in h.log()


def test_unknown_while_odom_is_stale_and_the_estimate_returns_with_it(node, spawn, ns, tip0):
    h = Harness(node, ns, spawn, "input_timeout_s:=0.3")
    poses, _ = door(tip0, 1, n=300)
    h.start(*poses[0])
    h.stream(poses)
    h.settle(*poses[-1], lambda m: m.kind == ROTARY)
    n_before = len(h.out)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not any(m.kind == UNKNOWN for m in h.out[n_before:]):
        h.publish(*poses[-1], odom=False)  # joint states keep coming, odom stopped
        spin_until(node, lambda: False, 0.05)
    assert any(m.kind == UNKNOWN for m in h.out[n_before:]), h.log()
    assert "stale" in h.log() and "odom" in h.log()
    m = h.settle(*poses[-1], lambda m: m.kind == ROTARY)
    assert abs(m.radius - 0.5) < 0.01, "the track survived the outage"


def test_no_odom_yet_publishes_unknown_and_drops_samples(node, spawn, ns):
    h = Harness(node, ns, spawn)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not ("no odom yet" in h.log() and len(h.out) >= 3):
        h.publish((0.0, 0.0), 0.0, odom=False)
        spin_until(node, lambda: False, 0.05)
    assert "no odom yet" in h.log()
    assert h.out and all(m.kind == UNKNOWN and m.num_points == 0 for m in h.out)


def test_bad_joint_states_and_odometry_are_rejected_naming_the_field_and_do_not_poison_the_fit(node, spawn, ns, tip0):
    h = Harness(node, ns, spawn)
    poses, hinge = door(tip0, 1)
    h.start(*poses[0])
    q_nan = Q.copy()
    q_nan[3] = math.nan
    half = len(poses) // 2
    for i, (xy, yaw) in enumerate(poses[:half]):
        h.publish(xy, yaw, q=q_nan if i % 20 == 10 else Q)  # a NaN arm_j3 every 20th sample
        time.sleep(0.002)
    assert spin_until(node, lambda: "position[4] (arm_j3)" in h.log() and "not finite" in h.log(), 5), h.log()

    def until_logged(text, **kw):
        assert repeat_until(node, lambda: h.publish(*poses[half - 1], advance=False, **kw), lambda: text in h.log(),
                            period=0.1), h.log()

    until_logged("joint `torso_lift_joint` is missing", joint_msg=JointState(name=ARM_JOINTS, position=list(Q)))
    until_logged("field `position` has 7 values but `name` has 8", joint_msg=JointState(name=NAMES, position=list(Q)))
    bad_odom = Odometry(child_frame_id="base_link")
    bad_odom.header.frame_id = "odom"
    bad_odom.pose.pose.position.x = math.nan
    until_logged("pose.pose.position.x", odom_msg=bad_odom, joints=False)
    wrong_frame = Odometry(child_frame_id="base_link")
    wrong_frame.header.frame_id = "map"
    wrong_frame.pose.pose.orientation.w = 1.0
    until_logged("header.frame_id", odom_msg=wrong_frame, joints=False)
    h.stream(poses[half:])
    m = h.settle(*poses[-1], lambda m: m.kind == ROTARY)
    assert abs(m.radius - 0.5) < 0.01 and math.hypot(m.rotation_center.x - hinge[0], m.rotation_center.y - hinge[1]) < 0.01
    assert abs(math.degrees(m.opening) - 60.0) < 1.0
    assert h.proc.proc.poll() is None


def test_odometry_needs_the_exact_frames_and_a_unit_quaternion_the_one_odometry_rule(node, spawn, ns, tip0):
    """The Odometry rule every node shares (msg_conversions): child_frame_id exactly base_link
    (empty refused), a unit quaternion within 1e-3; the refused poses do not disturb the fit."""
    h = Harness(node, ns, spawn)
    poses, hinge = door(tip0, 1)
    h.start(*poses[0])

    def until_logged(text, msg):
        assert repeat_until(node, lambda: h.publish(*poses[0], advance=False, odom_msg=msg, joints=False),
                            lambda: text in h.log(), period=0.1), h.log()

    empty_child = Odometry()
    empty_child.header.frame_id = "odom"
    empty_child.pose.pose.orientation.w = 1.0
    until_logged("field `child_frame_id` is ``; expected `base_link`", empty_child)
    scaled = Odometry(child_frame_id="base_link")
    scaled.header.frame_id = "odom"
    scaled.pose.pose.orientation.w = 0.95  # the old 0.9 .. 1.1 tolerance of cep_controller is gone
    until_logged("not a unit quaternion", scaled)
    h.stream(poses[1:])
    m = h.settle(*poses[-1], lambda m: m.kind == ROTARY)
    assert abs(m.radius - 0.5) < 0.01
    assert h.proc.proc.poll() is None


def test_parameters_are_described_and_an_inconsistent_fit_config_is_refused(node, spawn, ns):
    h = Harness(node, ns, spawn)
    client = AsyncParameterClient(node, f"{ns}/kinematics_estimator")
    assert client.wait_for_services(timeout_sec=15)
    names = ["min_points", "min_travel_m", "min_travel_to_rms", "max_rms_residual_m", "noise_floor_m", "min_bic_margin",
             "min_radius_m", "max_radius_m", "min_spacing_m", "max_points", "rate_hz", "input_timeout_s", "min_publish_travel_m",
             "max_discarded_fraction", "min_refit_improvement"]
    f = client.get_parameters(names)
    assert spin_until(node, f.done, 10)
    values = [v.integer_value if v.type == 2 else v.double_value for v in f.result().values]
    assert values == [10, 0.03, 20.0, 0.01, 0.001, 6.0, 0.1, 2.5, 0.002, 4000, 5.0, 0.5, 0.0, 0.5, 2.0]
    # ros2 param set /kinematics_estimator max_discarded_fraction 0.9  -> refused (0 .. 0.75)
    f = client.set_parameters([Parameter("max_discarded_fraction", Parameter.Type.DOUBLE, 0.9)])
    assert spin_until(node, f.done, 10)
    r = f.result().results[0]
    assert not r.successful and "max_discarded_fraction" in r.reason, r.reason
    f = client.describe_parameters(["max_radius_m"])
    assert spin_until(node, f.done, 10)
    assert f.result().descriptors[0].description.startswith("[m]")
    f = client.set_parameters([Parameter("max_radius_m", Parameter.Type.DOUBLE, 0.05)])
    assert spin_until(node, f.done, 10)
    r = f.result().results[0]
    assert not r.successful and "max_radius_m" in r.reason, r.reason
