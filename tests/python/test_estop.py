"""The e-stop over DDS (issue 11): a latched `e_stop` that every actuator-commanding node obeys
(epc_ros::estop): mock_hardware holds the arm and brakes the base, arm_impedance answers with
MODE_HOLD, base_controller sends zero twists and refuses ~/move_to, cep_controller ends the goal
with STOP_FAULT and ends new ones at once. `e_stop` false does not clear it; the explicit reset
(`e_stop/reset`, or `~/e_stop` false per node) does, and the next goal succeeds.

The stack is test_end_to_end's with the moving base (all four actuator-commanding nodes), hooked on
Drawer 1.
"""
import re

from rclpy.action import ActionClient
from std_msgs.msg import Bool, Empty
from std_srvs.srv import SetBool

from epc_msgs.action import MoveBase
from conftest import spin_until
from test_end_to_end import call
from test_faults import Stack, drift_after, stamp_s, R, STATUS_ABORTED

ACTUATORS = ("mock_hardware", "arm_impedance", "base_controller", "cep_controller")
LOG_TIME = re.compile(r"^\[WARN\] \[(\d+)\.(\d{9})\] \[[^\]]+\]: e-stop engaged \(", re.M)
# mock_hardware logs on the wall clock; its physics thread says the step's sim time.
HW_TIME = re.compile(r"e-stop engaged \([^)]*\) at ([\d.]+) s sim time: the arm holds \(MODE_HOLD\), the base brakes")


def engaged_at(name, text):
    """The sim time (s) a node latched the e-stop: its first `e-stop engaged` log line."""
    if name == "mock_hardware":
        m = HW_TIME.search(text)
        return float(m.group(1)) if m else None
    m = LOG_TIME.search(text)
    return int(m.group(1)) + int(m.group(2)) * 1e-9 if m else None


def test_the_e_stop_latches_in_every_actuator_node_ends_the_goal_and_clears_only_on_a_reset(node, ns, spawn):
    s = Stack(node, ns, spawn, moving=True)
    engage = node.create_publisher(Bool, f"{ns}/e_stop", 10)
    reset = node.create_publisher(Empty, f"{ns}/e_stop/reset", 10)
    assert spin_until(node, lambda: engage.get_subscription_count() >= 4 and reset.get_subscription_count() >= 4, 30), (
        engage.get_subscription_count(), reset.get_subscription_count())
    handle = s.send()
    s.pulling(0.03)
    t_engage = stamp_s(s.tip[-1])
    engage.publish(Bool(data=True))
    res = call(node, handle.get_result_async(), timeout=30.0)
    r = res.result
    assert res.status == STATUS_ABORTED and r.stop_reason == R.STOP_FAULT, f"{r.stop_reason}: {r.message}\n" + s.logs()
    assert r.message.startswith(f"e-stop engaged ({ns}/e_stop true)"), r.message
    # Every actuator node latched within one CEP period (0.1 s of sim time) of the others.
    times = {n: engaged_at(n, s.procs[n].text()) for n in ACTUATORS}
    assert all(t is not None for t in times.values()), times
    assert max(times.values()) - min(times.values()) < 0.1, times
    print(f"\ne-stop latched at (sim time, s): {times}")
    # Held: the base's set point ramps to zero at its acceleration limit (0.5 m/s^2: up to 1 s
    # from its top speed, ~0.2 s from a pull's), and the compliant arm settles onto the held
    # posture; from 1 s after the e-stop the hook tip and the base stand still, for a second.
    assert spin_until(node, lambda: stamp_s(s.tip[-1]) > t_engage + 2.1, 60), s.logs()
    tip_drift, base_drift = drift_after(s.tip, t_engage + 1.0, 1.0), drift_after(s.odom, t_engage + 1.0, 1.0)
    print(f"e-stop: over [1, 2] s after it the hook tip moved {tip_drift * 1e3:.2f} mm, the base "
          f"{base_drift * 1e3:.2f} mm (over [0.3, 1.3] s: {drift_after(s.tip, t_engage + 0.3, 1.0) * 1e3:.2f} mm, "
          f"{drift_after(s.odom, t_engage + 0.3, 1.0) * 1e3:.2f} mm)")
    assert tip_drift < 0.002 and base_drift < 0.002, (tip_drift, base_drift)

    # Latched: `false` is not a reset, and goals end at once.
    engage.publish(Bool(data=False))
    assert spin_until(node, lambda: "false ignored: the e-stop stays engaged" in s.procs["cep_controller"].text(), 10)
    res = call(node, s.send().get_result_async(), timeout=30.0)
    assert res.result.stop_reason == R.STOP_FAULT and res.result.message.startswith("not started: e-stop engaged")
    move = ActionClient(node, MoveBase, f"{ns}/base_controller/move_to")
    assert move.wait_for_server(timeout_sec=20.0)
    goal = MoveBase.Goal()
    goal.target.header.frame_id = "odom"
    goal.target.pose.orientation.w = 1.0
    assert not call(node, move.send_goal_async(goal)).accepted
    assert "~/move_to is refused until the reset" in s.procs["base_controller"].text()

    # The reset: one node by its service, the rest by the topic.
    svc = node.create_client(SetBool, f"{ns}/mock_hardware/e_stop")
    assert svc.wait_for_service(timeout_sec=20.0)
    assert call(node, svc.call_async(SetBool.Request(data=False))).message == "e-stop reset"
    reset.publish(Empty())
    assert spin_until(node, lambda: all("e-stop reset" in s.procs[n].text() for n in ACTUATORS), 10), s.logs()
    s.next_goal_succeeds()
