"""The compliant arm over DDS: mock_hardware (lock-step simulation of the SEA arm) and
arm_impedance, driven and observed from rclpy."""
import math
import re
import signal
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Vector3, Wrench
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64 as std_msgs_Float64

from epc_msgs.msg import JointEquilibriumPoint
from epc_msgs.srv import ApplyWrench, ResetSimulation

from conftest import repeat_until, spin_until
from urdf_gravity import Arm

JOINTS = [f"arm_j{i}" for i in range(7)]
KP = np.array([20.0, 50.0, 15.0, 25.0, 2.5])
Q0 = np.radians([10.0, 20.0, 0.0, 90.0, 0.0, 0.0, 0.0])


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


class Robot:
    """mock_hardware + arm_impedance in one namespace, with the truth recorded."""

    def __init__(self, node, spawn, ns, *hw_args):
        self.node, self.ns = node, ns
        self.hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "report_period_s:=1.0", *hw_args)
        self.imp = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
        self.truth = []
        node.create_subscription(JointState, f"{ns}/ground_truth/joint_states", self.truth.append, 1000)
        self.jep_pub = node.create_publisher(JointEquilibriumPoint, f"{ns}/arm/jep", 10)
        self.reset_client = node.create_client(ResetSimulation, f"{ns}/mock_hardware/reset")
        self.wrench_client = node.create_client(ApplyWrench, f"{ns}/mock_hardware/apply_wrench")
        assert self.reset_client.wait_for_service(timeout_sec=20) and self.wrench_client.wait_for_service(timeout_sec=20)
        assert spin_until(node, lambda: len(self.truth) > 5 and self.jep_pub.get_subscription_count() > 0, 20)
        spin_until(node, lambda: False, 0.5)  # let the Rust side match our JEP writer too

    def call(self, client, request, timeout=20.0):
        f = client.call_async(request)
        assert spin_until(self.node, f.done, timeout)
        return f.result()

    def reset(self, q, seed=0):
        r = self.call(self.reset_client, ResetSimulation.Request(name=JOINTS, position=list(q), seed=seed))
        assert r.success, r.message
        return r

    def jep(self, q):
        msg = JointEquilibriumPoint(name=JOINTS, position=list(q))
        for _ in range(3):
            self.jep_pub.publish(msg)
            spin_until(self.node, lambda: False, 0.02)

    def jep_taken(self, q, timeout=20.0):
        """Publish q as the JEP and wait until arm_impedance follows it (the arm halfway there;
        q must lie > 1 deg from the pose). A reset to q before the JEP arrived would leave the
        old equilibrium pulling the reset arm away (a full run saw 0.58 deg of drift that way)."""
        gap = np.max(np.abs(np.array(self.truth[-1].position[:7]) - q))
        assert gap > math.radians(1.0), "the arm is at q already: nothing shows the JEP arrived"
        self.jep(q)
        assert spin_until(self.node, lambda: np.max(np.abs(np.array(self.truth[-1].position[:7]) - q)) < 0.5 * gap,
                          timeout), "the arm did not follow the JEP"

    def now(self):
        return stamp_s(self.truth[-1])

    def torso_publisher(self):
        """At rest at Q0: a matched `torso/command` publisher and the torso's position (m)."""
        self.jep(Q0)
        self.reset(Q0)
        self.wait_sim(0.2)
        pub = self.node.create_publisher(std_msgs_Float64, f"{self.ns}/torso/command", 10)
        assert spin_until(self.node, lambda: pub.get_subscription_count() > 0, 10)
        return pub, self.truth[-1].position[7]

    def wait_sim(self, seconds, timeout=60.0):
        end = self.now() + seconds
        assert spin_until(self.node, lambda: self.now() >= end, timeout), "simulation did not advance"

    def q_at(self, t):
        """Truth joint positions at the first sample at or after sim time t."""
        return np.array(next(m for m in self.truth if stamp_s(m) >= t).position[:7])

    def window(self, t0, t1):
        return np.array([m.position[:7] for m in self.truth if t0 <= stamp_s(m) <= t1])


@pytest.fixture
def robot(node, spawn, ns):
    return Robot(node, spawn, ns)


def test_a_jep_sent_by_rclpy_is_reached_within_half_a_degree_in_2_s(robot):
    robot.jep(Q0)
    robot.reset(Q0)
    robot.wait_sim(0.5)
    target = np.radians([30.0, 40.0, 15.0, 70.0, 20.0, 10.0, -10.0])
    t_sent = robot.now()
    robot.jep(target)
    robot.wait_sim(2.5)
    err = np.degrees(robot.q_at(t_sent + 2.0) - target)
    assert np.all(np.abs(err) < 0.5), err
    # It moved there (not already there).
    assert np.max(np.abs(np.degrees(robot.q_at(t_sent) - target))) > 10.0


def test_static_stiffness_an_external_torque_deflects_j0_to_j4_by_tau_over_kp(robot):
    arm = Arm()
    robot.jep(Q0)
    robot.reset(Q0)
    robot.wait_sim(1.0)
    t = robot.now()
    q_before = robot.window(t - 0.3, t).mean(axis=0)
    torque = np.array([0.6, 1.2, -0.4])  # Nm, world frame, on the hook
    r = robot.call(robot.wrench_client, ApplyWrench.Request(link_name="hook_link", frame_id="world",
                                                           wrench=Wrench(torque=Vector3(x=torque[0], y=torque[1], z=torque[2]))))
    assert r.success, r.message
    robot.wait_sim(3.0)
    t = robot.now()
    q_after = robot.window(t - 0.3, t).mean(axis=0)
    tau = arm.joint_axes(q_after) @ torque  # joint torques of a pure torque on the last link
    deflection = (q_after - q_before)[:5]
    predicted = tau[:5] / KP
    for i in range(5):
        if abs(tau[i]) > 0.2:
            assert abs(deflection[i] - predicted[i]) <= 0.1 * abs(predicted[i]), (i, deflection, predicted)


def test_gravity_compensation_holds_the_arm_within_0_1_deg_for_10_s(robot):
    q = np.radians([30.0, 35.0, -10.0, 100.0, 15.0, 5.0, 0.0])
    robot.jep_taken(q)
    robot.reset(q)
    t0 = robot.now()
    robot.wait_sim(10.2)
    w = robot.window(t0 + 0.05, t0 + 10.05)
    assert len(w) > 900
    drift = np.degrees(np.max(np.abs(w - q), axis=0))
    assert np.all(drift < 0.1), drift


def test_lockstep_runs_are_identical(robot):
    # A reset moves the arm further than it can move in one step: arm_impedance forgets its JEP
    # and holds the reset posture (it would drag the arm back to the old JEP otherwise), so each
    # run is the arm settling at q on its springs under gravity compensation and seeded noise,
    # from the same reset (each run resets to `target` first: the same jump to q in both).
    q = np.radians([15.0, 25.0, 5.0, 85.0, 5.0, 0.0, 0.0])
    target = np.radians([25.0, 35.0, 10.0, 75.0, 10.0, 5.0, -5.0])
    robot.jep(target)
    spin_until(robot.node, lambda: False, 0.3)
    runs = []
    for _ in range(2):
        robot.reset(target, seed=3)  # elsewhere first, so that both runs start with the same jump
        robot.wait_sim(0.2)
        first = len(robot.truth)
        robot.reset(q, seed=7)
        robot.wait_sim(1.5)
        # The run starts at the reset state itself: the first sample at exactly q (truth has no
        # noise), published at step 0 of the new run; from there samples are 10 ms apart.
        samples = robot.truth[first:]
        start = next(i for i, m in enumerate(samples) if np.max(np.abs(np.array(m.position[:7]) - q)) < 1e-9)
        runs.append([tuple(m.position) for m in samples[start:start + 120]])
    assert len(runs[0]) == len(runs[1]) == 120
    assert runs[0] == runs[1], "the two lock-step runs differ"
    # The old JEP (target) was forgotten at the reset: the arm stayed at q.
    assert np.max(np.abs(np.array(runs[1][-1][:7]) - q)) < math.radians(0.5), np.degrees(runs[1][-1][:7])
    assert "JEP cleared, the arm holds where it is" in robot.imp.text()


def test_bad_service_requests_are_refused_with_a_reason(robot):
    r = robot.call(robot.reset_client, ResetSimulation.Request(name=["elbow"], position=[0.1]))
    assert not r.success and "unknown joint" in r.message
    r = robot.call(robot.reset_client, ResetSimulation.Request(name=JOINTS, position=[0.0]))
    assert not r.success and "names but" in r.message
    r = robot.call(robot.wrench_client, ApplyWrench.Request(link_name="hook_link", wrench=Wrench(force=Vector3(x=math.nan))))
    assert not r.success and "force.x" in r.message
    r = robot.call(robot.wrench_client, ApplyWrench.Request(link_name="no_such_link", wrench=Wrench(force=Vector3(x=1.0))))
    assert not r.success and "no_such_link" in r.message
    r = robot.call(robot.wrench_client, ApplyWrench.Request(link_name="hook_link", frame_id="hook_tip", wrench=Wrench(force=Vector3(x=1.0)),
                                                            duration=Duration(sec=1)))
    assert not r.success and "frame_id" in r.message


def test_torso_follows_its_command_at_the_speed_limit(robot):
    pub, start_z = robot.torso_publisher()
    t0 = robot.now()
    # Repeat the (idempotent) target until the torso starts moving: the first samples may go
    # out before the Rust reader has matched.
    deadline = time.monotonic() + 10
    while robot.truth[-1].position[7] < start_z + 0.002 and time.monotonic() < deadline:
        pub.publish(std_msgs_Float64(data=start_z + 0.1))
        spin_until(robot.node, lambda: False, 0.05)
    robot.wait_sim(2.5)
    samples = [(stamp_s(m), m.position[7]) for m in robot.truth if stamp_s(m) >= t0]
    speeds = [(z1 - z0) / (t1 - t0_) for (t0_, z0), (t1, z1) in zip(samples, samples[1:]) if t1 > t0_]
    assert max(speeds) <= 0.08 * 1.02, max(speeds)
    assert abs(samples[-1][1] - (start_z + 0.1)) < 1e-3, samples[-1]


def test_a_torso_target_out_of_reach_is_refused_and_the_last_one_kept(robot):
    """torso/command: beyond the lift's limits (0 .. 0.8 m) by more than 1 cm, or NaN, refused
    with the reason; the torso keeps its last target (it does not move)."""
    pub, start_z = robot.torso_publisher()
    for bad, words in ((5.0, "torso/command 5 m refused"), (-1.0, "torso/command -1 m refused"), (math.nan, "`data` is NaN")):
        logged = repeat_until(robot.node, lambda: pub.publish(std_msgs_Float64(data=bad)), lambda: words in robot.hw.text())
        assert logged, robot.hw.text()[-2000:]
    assert "keeping the last target" in robot.hw.text()
    robot.wait_sim(1.0)
    assert abs(robot.truth[-1].position[7] - start_z) < 1e-3, (robot.truth[-1].position[7], start_z)


def test_a_run_time_set_of_joint_states_rate_hz_takes_effect(robot):
    """mock_hardware's run-time parameters apply from the next step: /joint_states and the ground
    truth go from 100 Hz to 20 Hz of sim time."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(robot.node, f"{robot.ns}/mock_hardware")
    assert client.wait_for_services(timeout_sec=15)
    period = lambda: np.median(np.diff([stamp_s(m) for m in robot.truth[-20:]]))
    robot.wait_sim(0.5)
    assert abs(period() - 0.01) < 1e-6, period()
    f = client.set_parameters([Parameter("joint_states_rate_hz", Parameter.Type.DOUBLE, 20.0)])
    assert spin_until(robot.node, f.done, 10) and f.result().results[0].successful
    robot.wait_sim(2.0)
    assert abs(period() - 0.05) < 1e-6, period()


def test_lockstep_without_a_controller_falls_back_and_counts_missed_deadlines(node, spawn, ns):
    hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "command_timeout_s:=0.002", "-p", "report_period_s:=0.5")
    truth = []
    node.create_subscription(JointState, f"{ns}/ground_truth/joint_states", truth.append, 100)
    assert spin_until(node, lambda: len(truth) > 20, 20), hw.text()
    missed = lambda: [int(n) for n in re.findall(r"(\d+) missed deadlines", hw.text())]
    # No controller answers: every step times out, reuses the last command (Hold), and counts.
    assert spin_until(node, lambda: any(n > 50 for n in missed()), 10), hw.text()


def test_realtime_mode_is_paced_by_the_wall_clock(node, spawn, ns):
    spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "mode:=realtime")
    truth = []
    node.create_subscription(JointState, f"{ns}/ground_truth/joint_states", truth.append, 100)
    assert spin_until(node, lambda: len(truth) > 5, 20)
    w0, s0 = time.monotonic(), stamp_s(truth[-1])
    spin_until(node, lambda: False, 2.0)
    rate = (stamp_s(truth[-1]) - s0) / (time.monotonic() - w0)
    assert 0.7 <= rate <= 1.1, rate


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_when_arm_commands_stop_the_arm_holds_and_the_clock_goes_on(node, spawn, ns, mode):
    """arm_impedance killed (SIGKILL): after command_lost_s (0.05 s of wall time) mock_hardware
    holds the arm (MODE_HOLD), in lock step at real-time pace so that /clock goes on; a new
    arm_impedance's commands end the hold."""
    hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", f"mode:={mode}")
    imp = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true")
    truth = []
    node.create_subscription(JointState, f"{ns}/ground_truth/joint_states", truth.append, 100)
    assert spin_until(node, lambda: len(truth) > 5 and "Kp" in imp.text(), 20)
    spin_until(node, lambda: False, 1.0)
    imp.stop(signal.SIGKILL)
    assert spin_until(node, lambda: "the arm holds (MODE_HOLD)" in hw.text(), 10), hw.text()[-2000:]
    assert ("stepping at real-time pace" in hw.text()) == (mode == "lockstep"), hw.text()[-2000:]
    # The clock goes on at about real time, and the arm stays where it was.
    spin_until(node, lambda: False, 0.5)
    w0, s0, q0 = time.monotonic(), stamp_s(truth[-1]), list(truth[-1].position[:7])
    spin_until(node, lambda: False, 2.0)
    rate = (stamp_s(truth[-1]) - s0) / (time.monotonic() - w0)
    assert 0.5 <= rate <= 1.1, rate
    moved = max(abs(a - b) for a, b in zip(q0, truth[-1].position[:7]))
    assert moved < math.radians(0.5), math.degrees(moved)
    spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true")
    assert spin_until(node, lambda: "arm/command resumed after" in hw.text(), 20), hw.text()[-2000:]


def test_a_non_finite_arm_command_is_reported_and_held(node, spawn, ns):
    from epc_msgs.msg import ArmCommand
    hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "command_timeout_s:=0.002")
    pub = node.create_publisher(ArmCommand, f"{ns}/arm/command", 10)
    bad = ArmCommand(mode=ArmCommand.MODE_EFFORT, effort=[0.0, 0.0, math.nan, 0.0, 0.0], position=[0.0, 0.0])
    deadline = time.monotonic() + 15
    while "effort[2]" not in hw.text() and time.monotonic() < deadline:
        if pub.get_subscription_count() > 0:
            pub.publish(bad)
        spin_until(node, lambda: False, 0.2)
    assert "effort[2]" in hw.text() and "holding" in hw.text(), hw.text()
