"""Load on a running pull (issue 11, section 7): a second goal while one runs is rejected, and a
flood of parameter-service requests to every node of the pulling stack is answered while the
control loop keeps its pace.

The stack is test_end_to_end's (Drawer 1, base fixed, lock step). During the pull, for
FLOOD_S seconds of wall time, the harness keeps IN_FLIGHT requests outstanding to each node's
`~/get_parameters`, `~/list_parameters` and `~/describe_parameters`. Measured and printed: the
requests answered per second, and the simulation's pace (sim seconds per wall second, from the
ground truth's stamps) in FLOOD_S with the arm holding before the goal, and during the flood, which
starts with the pull (a pull of Drawer 1 lasts a few seconds). Checked: every request is
answered, the pull goes on (its feedback keeps coming, it ends on a stop condition of the
controller), and the pace under the flood is at least 0.3 of the pace before it. The figure is a
measurement on a shared machine, so the bound is loose: the check is that the loop is not
starved.
"""
import time

import rclpy
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters

from epc_msgs.action import OpenMechanism
from conftest import spin_until
from test_end_to_end import call
from test_faults import Stack, stamp_s, R

FLOOD_S = 5.0
IN_FLIGHT = 8
NODES = ("mock_hardware", "arm_impedance", "kinematics_estimator", "cep_controller")


def sim_pace(s, seconds):
    """Sim seconds per wall second over the next `seconds` of wall time."""
    w0, t0 = time.monotonic(), stamp_s(s.tip[-1])
    spin_until(s.node, lambda: False, seconds)
    return (stamp_s(s.tip[-1]) - t0) / (time.monotonic() - w0)


def test_a_second_goal_is_rejected_and_a_parameter_flood_is_answered_without_starving_the_pull(node, ns, spawn):
    s = Stack(node, ns, spawn, moving=False)
    before = sim_pace(s, FLOOD_S)  # the arm holding; the lock step's pace is the same in a pull
    handle = s.send()
    # One goal at a time: the second is rejected (the reason in cep_controller's log).
    second = call(node, s.client.send_goal_async(OpenMechanism.Goal(hook_orientation=OpenMechanism.Goal.HOOK_UP,
                                                                     start_hooked=True)))
    assert not second.accepted

    clients = []
    for n in NODES:
        for srv, name, req in ((GetParameters, "get_parameters", GetParameters.Request(names=["use_sim_time"])),
                               (ListParameters, "list_parameters", ListParameters.Request()),
                               (DescribeParameters, "describe_parameters", DescribeParameters.Request(names=["use_sim_time"]))):
            c = node.create_client(srv, f"{ns}/{n}/{name}")
            assert c.wait_for_service(timeout_sec=10.0), f"{n}/{name}"
            clients.append((c, req))
    pending, sent, answered = [], 0, 0
    feedback_before = len(s.feedback)
    w0, t0 = time.monotonic(), stamp_s(s.tip[-1])
    while time.monotonic() - w0 < FLOOD_S:
        for c, req in clients:
            while sum(1 for f, cc in pending if cc is c) < IN_FLIGHT:
                pending.append((c.call_async(req), c))
                sent += 1
        rclpy.spin_once(node, timeout_sec=0.002)
        done = [p for p in pending if p[0].done()]
        answered += len(done)
        pending = [p for p in pending if not p[0].done()]
    during = (stamp_s(s.tip[-1]) - t0) / (time.monotonic() - w0)
    spin_until(node, lambda: all(f.done() for f, _ in pending), 20.0)
    answered += sum(1 for f, _ in pending if f.done())
    print(f"\nflood: {sent} parameter-service requests to {len(NODES)} nodes in {FLOOD_S:.0f} s "
          f"({sent / FLOOD_S:.0f}/s), {answered} answered; sim pace {before:.2f}x before, {during:.2f}x during")
    assert answered == sent, (answered, sent)
    assert len(s.feedback) > feedback_before, "no feedback during the flood"
    assert during >= 0.3 * before, (before, during)
    res = call(node, handle.get_result_async(), timeout=240.0)
    ends = (R.STOP_LEFT_WORKSPACE, R.STOP_IK_FAILED, R.STOP_FORCE_THRESHOLD, R.STOP_HOOK_SLIPPED, R.STOP_GOAL_REACHED)
    assert res.result.stop_reason in ends, res.result.message

