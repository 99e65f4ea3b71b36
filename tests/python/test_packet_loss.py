"""DDS over a lossy link (issue 11, section 3): a pull with a share of every UDP datagram in the
test's network namespace dropped (launch_scripts/netfault.py: nftables, on arrival; the
kernel has no netem, so no latency is injected). Reliable streams (the lock step's arm/command
and arm/state, the action, the services) are repaired by DDS retransmission; best-effort ones
(the wrist force average, the heartbeats) lose samples. The stack is test_faults' (Drawer 1
hooked at target 2, lock step, sim time, base fixed): the goal asks for 10 cm and must reach it.
"""
import pathlib
import sys
import time

import pytest

from epc_msgs.action import OpenMechanism
from test_end_to_end import call
from test_faults import Stack, stamp_s, STATUS_SUCCEEDED

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "launch_scripts"))
from netfault import dropped, udp_loss  # noqa: E402

R = OpenMechanism.Result
STOPS = {v: k for k, v in vars(R).items() if k.startswith("STOP_")}


@pytest.mark.parametrize("percent", [5.0])
def test_a_pull_with_udp_datagrams_lost_still_reaches_its_goal(node, ns, spawn, percent):
    stack = Stack(node, ns, spawn, moving=False)
    with udp_loss(percent):
        wall0, sim0 = time.monotonic(), stamp_s(stack.tip[-1])
        handle = stack.send(goal_distance=0.10)
        res = call(node, handle.get_result_async(), timeout=300.0)
        wall, sim = time.monotonic() - wall0, stamp_s(stack.tip[-1]) - sim0
        lost = dropped()
    r = res.result
    print(f"{percent} % of UDP datagrams dropped ({lost} datagrams): {STOPS.get(r.stop_reason)}, "
          f"opening {r.final_opening:.3f} m, {sim:.1f} s of sim time in {wall:.1f} s of wall time "
          f"(the hook tip's last ground-truth stamp: best effort, itself lossy)")
    assert lost > 100, f"only {lost} datagrams dropped: the rule did not act"
    assert res.status == STATUS_SUCCEEDED and r.stop_reason == R.STOP_GOAL_REACHED and r.success, (
        f"{res.status} {r.stop_reason}: {r.message}\n" + stack.logs())
    assert r.final_opening >= 0.10 - 1e-3, r.final_opening
