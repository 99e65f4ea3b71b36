"""Faults and restarts over DDS (issue 11, part 1): a node of the stack killed (SIGKILL, by its
PID) in the middle of a pull. The others go on; the pull ends in a safe, explained state (the
goal with STOP_FAULT naming the node, the hook and the base still); the node started again with
the same arguments rejoins, and the next goal succeeds.

The stack is test_end_to_end's (mock_hardware hooked on Drawer 1 at target position 2, lock
step, sim time), with the base fixed for the arm's nodes and moving for the base's. The second
goal asks for 5 cm more (goal_distance, measured by the estimator from that goal's start): its
success is STOP_GOAL_REACHED with success = true.
"""
import math
import os
import pathlib
import signal
import time

import pytest
from rclpy.action import ActionClient
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

from epc_msgs.action import OpenMechanism
from conftest import spin_until
from test_end_to_end import start_stack, call

R = OpenMechanism.Result
PULL = OpenMechanism.Feedback.PHASE_PULL
STATUS_SUCCEEDED, STATUS_ABORTED = 4, 6


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def position(msg):
    p = msg.pose.position if isinstance(msg, PoseStamped) else msg.pose.pose.position
    return p.x, p.y, p.z


def drift_after(samples, t0_s, window_s):
    """The largest distance (m) of any sample stamped in [t0, t0 + window] from the first one."""
    inside = [position(m) for m in samples if t0_s <= stamp_s(m) <= t0_s + window_s]
    assert len(inside) >= 2, f"{len(inside)} samples stamped in [{t0_s:.2f}, {t0_s + window_s:.2f}] s"
    return max(math.dist(inside[0], p) for p in inside)


class Stack:
    """The nodes of start_stack, the ground truth and the action client."""

    def __init__(self, node, ns, spawn, moving):
        self.node, self.ns, self.spawn = node, ns, spawn
        self.tip, self.odom, self.feedback = [], [], []
        node.create_subscription(PoseStamped, f"{ns}/ground_truth/hook_tip", self.tip.append, 200)
        node.create_subscription(Odometry, f"{ns}/ground_truth/odom", self.odom.append, 200)
        self.client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")
        self.procs = {pathlib.Path(p.args[0]).name: p for p in start_stack(node, spawn, ns, "drawer_1", moving)}
        assert spin_until(node, lambda: self.tip, 40), "no ground truth\n" + self.logs()
        assert self.client.wait_for_server(timeout_sec=40.0), "no open_mechanism server\n" + self.logs()

    def logs(self):
        return "\n".join(f"--- {n}\n{p.text()[-2500:]}" for n, p in self.procs.items())

    def send(self, **kw):
        self.feedback.clear()
        goal = OpenMechanism.Goal(hook_orientation=OpenMechanism.Goal.HOOK_UP, start_hooked=True, **kw)
        handle = call(self.node, self.client.send_goal_async(goal, feedback_callback=lambda f: self.feedback.append(f.feedback)))
        assert handle.accepted
        return handle

    def pulling(self, opening_m, timeout=120.0):
        """Spin until the pull's feedback reports `opening_m` opened."""
        ok = spin_until(self.node, lambda: any(f.phase == PULL and f.opening > opening_m for f in self.feedback), timeout)
        assert ok, f"not {opening_m} m open after {timeout} s\n" + self.logs()

    def kill(self, name):
        """SIGKILL `name` by its PID; returns the sim time (s) it was killed at."""
        t = stamp_s(self.tip[-1])
        self.procs[name].stop(signal.SIGKILL)
        return t

    def restart(self, name):
        """`name` again, with its first start's arguments; waits for its `ready:` line, then for
        the killed participant's DDS lease to end (below)."""
        old = self.procs[name]
        p = self.spawn(name, *old.args[1:], discover=False)
        self.procs[name] = p
        assert spin_until(self.node, lambda: "ready:" in p.text(), 60), p.text()[-2000:]
        self.wait_lease_end(name)
        return p

    def wait_lease_end(self, name):
        """A SIGKILLed participant says no goodbye: every other participant keeps its readers
        matched until its lease ends (RustDDS 0.15.1 announces 50 s, 5 x its 10 s SPDP period),
        and a reliable writer to one of them is back-pressured meanwhile (docs/reliability.md).
        Until then rclpy lists the node twice (the dead participant and the new one)."""
        t0 = time.monotonic()
        listed = lambda: self.node.get_node_names_and_namespaces().count((name, self.ns))  # noqa: E731
        spin_until(self.node, lambda: listed() >= 2, 15.0)  # the new one listed beside the old one
        assert spin_until(self.node, lambda: listed() == 1, 90.0), f"{name} listed {listed()} times after 90 s"
        print(f"{name}: the killed participant left the graph {time.monotonic() - t0:.1f} s after the restart")

    def next_goal_succeeds(self):
        """A goal after the restart: 5 cm more, from where the drawer is."""
        # The restarted node's endpoints and the others' must match before the goal's first
        # calls (the estimator's reset, the heartbeats).
        spin_until(self.node, lambda: False, 2.0)
        handle = self.send(goal_distance=0.05)
        res = call(self.node, handle.get_result_async(), timeout=180.0)
        r = res.result
        assert res.status == STATUS_SUCCEEDED and r.stop_reason == R.STOP_GOAL_REACHED and r.success, (
            f"{res.status} {r.stop_reason}: {r.message}\n" + self.logs())
        assert r.final_opening >= 0.05 - 1e-3, r.final_opening


@pytest.mark.parametrize("victim,moving", [
    ("arm_impedance", False),
    ("kinematics_estimator", False),
    ("base_controller", True),
    ("visual_odometry", True),
])
def test_a_node_killed_mid_pull_ends_the_goal_with_stop_fault_and_after_its_restart_a_goal_succeeds(
        node, ns, spawn, victim, moving):
    s = Stack(node, ns, spawn, moving)
    handle = s.send()
    s.pulling(0.03)
    killed_s = s.kill(victim)
    res = call(node, handle.get_result_async(), timeout=60.0)
    r = res.result
    assert res.status == STATUS_ABORTED and r.stop_reason == R.STOP_FAULT, f"{r.stop_reason}: {r.message}\n" + s.logs()
    assert r.message.startswith(f"{victim} stopped: nothing on "), r.message
    assert "node_timeout_s = 0.4 s" in r.message, r.message
    cep_log = s.procs["cep_controller"].text()
    assert f"watching [arm_impedance, kinematics_estimator{', base_controller, visual_odometry' if moving else ''}]" in cep_log
    # The safe state: the stop comes 0.4-0.5 s of sim time after the kill (node_timeout_s and a
    # tick); the compliant arm then settles onto the held JEP (the hook had lagged its CEP by
    # the pulling force over the stiffness, ~5 mm) within half a second. From 1 s after the kill
    # the hook tip (and the base) stand still, over the next second.
    assert spin_until(node, lambda: stamp_s(s.tip[-1]) > killed_s + 2.1, 60), "the simulation stopped\n" + s.logs()
    tip_drift = drift_after(s.tip, killed_s + 1.0, 1.0)
    print(f"\n{victim}: hook tip drift {tip_drift * 1e3:.2f} mm over [1, 2] s after the kill "
          f"({drift_after(s.tip, killed_s + 0.5, 1.0) * 1e3:.2f} mm over [0.5, 1.5] s)")
    assert tip_drift < 0.002, f"the hook tip moved {tip_drift * 1e3:.1f} mm while holding\n" + s.logs()
    if moving:
        base_drift = drift_after(s.odom, killed_s + 1.0, 1.0)
        print(f"{victim}: base drift {base_drift * 1e3:.2f} mm over [1, 2] s after the kill")
        assert base_drift < 0.002, f"the base moved {base_drift * 1e3:.1f} mm after the fault\n" + s.logs()
    hw_log = s.procs["mock_hardware"].text()
    if victim == "arm_impedance":
        # mock_hardware's lock step: no command for command_lost_s -> MODE_HOLD at real-time pace.
        assert "the arm holds (MODE_HOLD); stepping at real-time pace until commands resume" in hw_log, hw_log[-2000:]
    # Every other node is still up.
    assert all(p.proc.poll() is None for n, p in s.procs.items() if n != victim), s.logs()
    s.restart(victim)
    if victim == "arm_impedance":
        assert spin_until(node, lambda: "arm/command resumed after" in s.procs["mock_hardware"].text(), 30), (
            s.procs["mock_hardware"].text()[-2000:])
    s.next_goal_succeeds()


def test_a_killed_cep_controller_leaves_the_arm_holding_and_a_restarted_one_serves_the_next_goal(node, ns, spawn):
    s = Stack(node, ns, spawn, moving=False)
    handle = s.send()
    s.pulling(0.03)
    killed_s = s.kill("cep_controller")
    # What an rclpy action client sees: no result, no status change; the goal's result future
    # stays pending. The server's endpoints leave the graph only when Fast DDS drops the dead
    # participant (its lease), so `server_is_ready()` is measured, not assumed.
    result = handle.get_result_async()
    t0 = time.monotonic()
    wait_s = float(os.environ.get("EPC_SERVER_GONE_WAIT_S", "15"))
    gone = spin_until(node, lambda: not s.client.server_is_ready(), wait_s)
    print(f"\nrclpy: server_is_ready() false {time.monotonic() - t0:.1f} s after the SIGKILL" if gone
          else f"\nrclpy: server_is_ready() still true {wait_s:.0f} s after the SIGKILL")
    assert not result.done(), result.result()
    # arm_impedance keeps the last JEP: the hook tip settles onto it and stands still.
    assert spin_until(node, lambda: stamp_s(s.tip[-1]) > killed_s + 2.1, 60)
    drift = drift_after(s.tip, killed_s + 1.0, 1.0)
    print(f"cep_controller: hook tip drift {drift * 1e3:.2f} mm over [1, 2] s after the kill")
    assert drift < 0.002, f"the hook tip moved {drift * 1e3:.1f} mm with no CEP controller\n" + s.logs()
    s.restart("cep_controller")
    assert s.client.wait_for_server(timeout_sec=40.0)
    s.next_goal_succeeds()


@pytest.mark.parametrize("restart", ["after_the_goal", "at_once"])
def test_a_killed_mock_hardware_ends_the_goal_and_after_its_restart_a_goal_succeeds(node, ns, spawn, restart):
    """The simulator dies: `/clock` stops. Restarted after the goal has ended, the goal had ended on
    the stopped clock (`clock_timeout_s`, 5 s of wall time); restarted at once (as EPC_RESPAWN
    does, before that timeout), its clock starts again at 0 and the goal ends on the clock going
    back. Either way the restarted simulation (the drawer closed, the hook on it) serves the next
    goal."""
    s = Stack(node, ns, spawn, moving=False)
    handle = s.send()
    s.pulling(0.03)
    s.kill("mock_hardware")
    if restart == "at_once":
        s.restart("mock_hardware")
    res = call(node, handle.get_result_async(), timeout=30.0)
    r = res.result
    if restart == "at_once":
        assert r.stop_reason == R.STOP_FAULT and r.message.startswith("the ROS clock went back from "), r.message
    else:
        assert r.stop_reason == R.STOP_SENSOR_TIMEOUT, f"{r.stop_reason}: {r.message}"
        assert r.message.startswith("the ROS clock did not reach the next tick within 5.0 s of wall time"), r.message
        assert "no arm state for" in s.procs["arm_impedance"].text(), s.procs["arm_impedance"].text()[-2000:]
        assert all(p.proc.poll() is None for n, p in s.procs.items() if n != "mock_hardware"), s.logs()
        s.restart("mock_hardware")
    s.next_goal_succeeds()
