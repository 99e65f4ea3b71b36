"""arm_impedance fed fake arm states by rclpy: the published efforts follow the paper's law
(section IV) computed independently here from the URDF, JEPs are validated, the gains change at
run time through the parameter service, and a missing state stream is reported."""
import math
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from epc_msgs.msg import ArmCommand, ArmState, JointEquilibriumPoint

from conftest import spin_until
from urdf_gravity import Arm

JOINTS = [f"arm_j{i}" for i in range(7)]
KP = np.array([20.0, 50.0, 15.0, 25.0, 2.5])
LOWER = np.radians([-47.61, -20, -77.5, 0, -80, -45, -45])
UPPER = np.radians([120, 122.15, 77.5, 144, 122, 45, 45])


@pytest.fixture(scope="module")
def arm():
    return Arm()


class Harness:
    def __init__(self, node, ns):
        self.node = node
        self.commands = []
        node.create_subscription(ArmCommand, f"{ns}/arm/command", self.commands.append, 100)
        self.state_pub = node.create_publisher(ArmState, f"{ns}/arm/state", 100)
        self.jep_pub = node.create_publisher(JointEquilibriumPoint, f"{ns}/arm/jep", 10)
        self.step = 0

    def command_for(self, q, qd, timeout=15.0):
        """Publish states until one is answered; return the answering command."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.step += 1
            msg = ArmState(step=self.step, position=list(q), velocity=list(qd), effort=[0.0] * 7, torso_position=0.3)
            if self.state_pub.get_subscription_count() > 0:
                self.state_pub.publish(msg)
            step = self.step
            if spin_until(self.node, lambda: any(c.step == step for c in self.commands), 0.2):
                return next(c for c in self.commands if c.step == step)
        raise AssertionError("no command answered the state")

    def send_jep_until(self, predicate, positions, names=JOINTS, scale=(), timeout=15.0):
        """Publish the JEP every 0.2 s until predicate() (a JEP is idempotent; the first ones may
        go out before the Rust reader has matched)."""
        msg = JointEquilibriumPoint(name=list(names), position=list(positions), stiffness_scale=list(scale))
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.jep_pub.get_subscription_count() > 0:
                self.jep_pub.publish(msg)
            if spin_until(self.node, predicate, 0.2):
                return
        raise AssertionError("the JEP had no effect")


LIMIT = np.array([40.0, 40.0, 20.0, 20.0, 5.0])  # torque_limit_nm default: the URDF effort limits


def law(arm, q, qd, q_eq, kp=KP, kd=None, scale=np.ones(5)):
    """tau = -g(q) - s Kp (q - q_eq) - Kd qd, saturated at the torque limits."""
    g = arm.gravity_torques(q)
    return np.clip(-g[:5] - scale * kp * (q[:5] - q_eq[:5]) - kd * qd[:5], -LIMIT, LIMIT)


def get_damping(node, ns):
    client = AsyncParameterClient(node, f"{ns}/arm_impedance")
    assert client.wait_for_services(timeout_sec=15)
    f = client.get_parameters(["damping_nms_per_rad"])
    assert spin_until(node, f.done, 10)
    return client, np.array(f.result().values[0].double_array_value)


def test_efforts_follow_the_impedance_law_computed_independently_from_the_urdf(node, spawn, ns, arm):
    p = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    h = Harness(node, ns)
    _, kd = get_damping(node, ns)
    assert len(kd) == 5 and np.all(kd > 0)
    q = np.radians([10.0, 25.0, -5.0, 95.0, 15.0, 5.0, -8.0])
    qd = np.zeros(7)
    # No JEP yet: hold the current position with gravity compensation.
    c = h.command_for(q, qd)
    assert c.mode == ArmCommand.MODE_EFFORT
    np.testing.assert_allclose(c.effort, -arm.gravity_torques(q)[:5], atol=1e-6)
    np.testing.assert_allclose(c.position, q[5:], atol=1e-12)
    # With a JEP and a moving arm: the full law, including a per-joint stiffness scale.
    q_eq = np.radians([20.0, 30.0, 0.0, 80.0, 0.0, 10.0, -10.0])
    scale = np.array([1.0, 0.5, 1.0, 1.0, 1.0])
    qd = np.array([0.1, -0.2, 0.05, 0.3, -0.4, 0.0, 0.0])
    h.send_jep_until(lambda: np.allclose(h.command_for(q, qd).position, q_eq[5:]), q_eq, scale=list(scale) + [1.0, 1.0])
    c = h.command_for(q, qd)
    np.testing.assert_allclose(c.effort, law(arm, q, qd, q_eq, kd=kd, scale=scale), atol=1e-6)
    assert "ready" in p.text()


def test_a_jep_within_the_margin_is_clamped_beyond_it_or_non_finite_rejected_keeping_the_last(node, spawn, ns, arm):
    """The JEP policy: beyond a joint limit by at most 0.05 rad, clamped and reported; further
    (200 deg, 1e9 rad), NaN or malformed: rejected with the reason, the previous JEP kept."""
    p = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    h = Harness(node, ns)
    _, kd = get_damping(node, ns)
    q = np.radians([118.0, 20.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    h.command_for(q, np.zeros(7))
    near = np.radians([121.0, 20.0, 0.0, -2.0, 0.0, 0.0, 0.0])  # 1 deg past J0's 120, 2 deg past J3's 0
    h.send_jep_until(lambda: "outside the joint limits, clamped" in p.text(), near)
    clamped = np.clip(near, LOWER, UPPER)
    c = h.command_for(q, np.zeros(7))
    np.testing.assert_allclose(c.effort, law(arm, q, np.zeros(7), clamped, kd=kd), atol=1e-6)
    assert "arm_j0" in p.text() and "arm_j3" in p.text()
    for far in (np.radians([200.0, 20.0, 0.0, 10.0, 0.0, 0.0, 0.0]), [1e9, 0.3, 0.0, 0.5, 0.0, 0.0, 0.0]):
        # The rejection names the value (the core prints it to 4 decimals), so each case waits for its own.
        words = f"{far[0]:.4f} rad is beyond the joint limits"
        h.send_jep_until(lambda: words in p.text() and "keeping the previous JEP" in p.text(), far)
        c = h.command_for(q, np.zeros(7))
        np.testing.assert_allclose(c.effort, law(arm, q, np.zeros(7), clamped, kd=kd), atol=1e-6)
    h.send_jep_until(lambda: "not finite" in p.text(), [math.nan] + [0.0] * 6)
    c = h.command_for(q, np.zeros(7))
    np.testing.assert_allclose(c.effort, law(arm, q, np.zeros(7), clamped, kd=kd), atol=1e-6)
    h.send_jep_until(lambda: "field `position` has 2 values but `name` has 1" in p.text(), [0.1, 0.2], names=["arm_j0"])
    np.testing.assert_allclose(h.command_for(q, np.zeros(7)).effort, law(arm, q, np.zeros(7), clamped, kd=kd), atol=1e-6)


def test_a_far_jep_is_approached_at_the_slew_limit_never_more_than_0_3_rad_per_state(node, spawn, ns, arm):
    """A JEP 1 rad away (as a user might send by hand) moves the applied JEP by 0.3 rad in the
    first control period, then 3 rad/s (3 mrad per 1 kHz state), until it arrives; the applied
    JEP is read back from the efforts (tau = -g - Kp (q - q_eq))."""
    spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    h = Harness(node, ns)
    q = np.radians([0.0, 20.0, 0.0, 60.0, 0.0, 0.0, 0.0])
    g = arm.gravity_torques(q)
    applied_j0 = lambda c: q[0] + (c.effort[0] + g[0]) / KP[0]
    assert abs(applied_j0(h.command_for(q, np.zeros(7))) - q[0]) < 1e-9, "holding before the JEP"
    target = q.copy()
    target[0] += 1.0
    moved = []
    h.send_jep_until(lambda: moved.append(applied_j0(h.command_for(q, np.zeros(7)))) or moved[-1] > q[0] + 1e-6, target)
    assert abs(moved[-1] - (q[0] + 0.3)) < 1e-6, f"first period: {moved[-1] - q[0]:.6f} rad"
    track = [moved[-1]]
    while track[-1] < target[0] - 1e-9 and len(track) < 400:
        track.append(applied_j0(h.command_for(q, np.zeros(7))))
    steps = np.diff(track)
    assert np.all(steps <= 0.003 + 1e-6) and np.all(steps[:-1] >= 0.003 - 1e-6), steps[:5]
    assert abs(track[-1] - target[0]) < 1e-6 and len(track) == 235, (len(track), track[-1] - target[0])


def test_non_finite_state_is_answered_with_hold(node, spawn, ns):
    spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    h = Harness(node, ns)
    q = np.radians([0.0, 20.0, 0.0, 60.0, 0.0, 0.0, 0.0])
    h.command_for(q, np.zeros(7))
    bad = q.copy()
    bad[2] = math.nan
    c = h.command_for(bad, np.zeros(7))
    assert c.mode == ArmCommand.MODE_HOLD


def test_stiffness_changes_at_run_time_and_a_bad_value_is_refused(node, spawn, ns, arm):
    spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    h = Harness(node, ns)
    client, kd = get_damping(node, ns)
    q = np.radians([0.0, 20.0, 0.0, 60.0, 0.0, 0.0, 0.0])
    q_eq = np.radians([5.0, 25.0, 5.0, 65.0, 5.0, 0.0, 0.0])
    h.command_for(q, np.zeros(7))
    h.send_jep_until(lambda: np.allclose(h.command_for(q, np.zeros(7)).effort, law(arm, q, np.zeros(7), q_eq, kd=kd), atol=1e-6), q_eq)
    stiff = np.array([40.0, 80.0, 30.0, 50.0, 5.0])
    f = client.set_parameters([Parameter("stiffness_nm_per_rad", Parameter.Type.DOUBLE_ARRAY, list(stiff))])
    assert spin_until(node, f.done, 10) and f.result().results[0].successful
    expected = law(arm, q, np.zeros(7), q_eq, kp=stiff, kd=kd)
    assert spin_until(node, lambda: np.allclose(h.command_for(q, np.zeros(7)).effort, expected, atol=1e-6), 10)
    f = client.set_parameters([Parameter("stiffness_nm_per_rad", Parameter.Type.DOUBLE_ARRAY, [20.0, -1.0, 15.0, 25.0, 2.5])])
    assert spin_until(node, f.done, 10)
    r = f.result().results[0]
    assert not r.successful and "outside" in r.reason
    f = client.set_parameters([Parameter("stiffness_nm_per_rad", Parameter.Type.DOUBLE_ARRAY, [20.0, 50.0])])
    assert spin_until(node, f.done, 10)
    r = f.result().results[0]
    assert not r.successful and "5 elements" in r.reason
    np.testing.assert_allclose(h.command_for(q, np.zeros(7)).effort, expected, atol=1e-6)


def test_missing_state_stream_is_reported_and_commanding_resumes(node, spawn, ns):
    p = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}", "-p", "state_timeout_s:=0.1")
    h = Harness(node, ns)
    q = np.radians([0.0, 20.0, 0.0, 60.0, 0.0, 0.0, 0.0])
    h.command_for(q, np.zeros(7))
    assert spin_until(node, lambda: "no arm state" in p.text(), 5), p.text()
    h.command_for(q, np.zeros(7))
    assert spin_until(node, lambda: "resumed" in p.text(), 5), p.text()
