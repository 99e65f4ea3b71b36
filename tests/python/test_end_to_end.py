"""End to end over DDS: mock_hardware (hooked on a mechanism at target position 2),
arm_impedance, kinematics_estimator and cep_controller, all on simulated time, with the base
fixed; and the same with the moving base through all six nodes (mock_hardware's omni base and
floor camera, visual_odometry, base_controller, the CEP controller's eq. (13)). The OpenMechanism action pulls a
right door, a left door and a drawer open until a stop condition ends the pull, and the result
reports the opening and the estimated kinematics, checked against the simulation's truth.
"""
import pathlib
import math

import pytest
from rclpy.action import ActionClient
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from epc_msgs.action import OpenMechanism
from epc_msgs.msg import MechanismKinematics
from conftest import spin_until


# The workspace map cache shared by every test run's base_controller and cep_controller.
CACHE = pathlib.Path(__file__).resolve().parents[2] / "out" / "cache"


def start_stack(node, spawn, ns, mechanism, moving=False):
    """The nodes, started a moment apart (simultaneous DDS participants discover each other less
    reliably). With the moving base, base_controller first: it computes the workspace map once
    (cached) before cep_controller loads it."""
    common = ["--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true"]
    # The moving base's pose: the visual odometry on mock_hardware's floor camera.
    odom = "odom" if moving else "ground_truth/odom"
    procs = []
    if moving:
        ws = ["-p", f"workspace_cache_dir:={CACHE}"]
        procs.append(spawn("base_controller", *common, *ws, "-r", f"odom:={odom}"))
        assert spin_until(node, lambda: "ready:" in procs[0].text(), 120), procs[0].text()[-2000:]
        cep = ("cep_controller", *common, *ws, "-p", "coordinate_with_base:=true", "-r", f"odom:={odom}")
    else:
        cep = ("cep_controller", *common, "-r", f"odom:={odom}")
    commands = [
        ("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", f"mechanism:={mechanism}",
         "-p", f"base_mode:={'omni' if moving else 'fixed'}"),
        ("arm_impedance", *common),
        *([("visual_odometry", *common)] if moving else []),
        ("kinematics_estimator", *common, "-r", f"odom:={odom}"),
        cep,
    ]
    for c in commands:
        procs.append(spawn(*c))
        spin_until(node, lambda: False, 0.3)
    return procs


def call(node, future, timeout=30.0):
    assert spin_until(node, future.done, timeout), "no answer"
    return future.result()


LEFT, UP = OpenMechanism.Goal.HOOK_LEFT, OpenMechanism.Goal.HOOK_UP


# radius_tol: how far the estimated radius may be from the truth (None: reported only; the
# left-hinged doors' short arcs give poor radii, see README "Fixed-base pulling"); opening_band:
# the result's (estimated) opening over the true one must lie in this band (None: reported only).
@pytest.mark.parametrize("moving,mechanism,hook,kind,min_opening,radius_tol,opening_band", [
    # The door's estimated opening can overstate: sometimes the hook loses the bar near the end
    # of the reach and slides on along the panel (e.g. 103 deg estimated for 60). A slide long
    # enough to break the band below happened in 1 of 87 runs of this case (docs/testing.md).
    (False, "right_door_1", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(45.0), 0.10, (0.65, 2.0)),
    (False, "left_door_2", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(15.0), None, None),
    (False, "drawer_1", UP, MechanismKinematics.KIND_PRISMATIC, 0.30, None, (0.65, 1.35)),
    # The moving base: past the paper's criteria (60 deg, 0.30 m) where the fixed base is not.
    # Right Door 1 keeps the fixed case's 45 deg: over DDS its hook sometimes loses the bar past
    # ~50 deg and slides along the panel while the estimate runs on (53 deg true for 96 estimated,
    # in 1 of 7 runs; docs/testing.md), the same failure as in process (README, "the moving base").
    (True, "right_door_1", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(45.0), 0.10, (0.65, 2.0)),
    (True, "left_door_2", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(60.0), None, (0.65, 2.0)),
    (True, "drawer_1", UP, MechanismKinematics.KIND_PRISMATIC, 0.40, None, (0.65, 1.35)),
], ids=lambda v: ("moving" if v else "fixed") if isinstance(v, bool) else None)
def test_a_hooked_mechanism_is_pulled_open_over_dds(node, ns, spawn, moving, mechanism, hook, kind, min_opening,
                                                    radius_tol, opening_band):
    # Our readers, writers and the action client exist before the nodes start, so every node
    # discovers them in its first announcements.
    truth, axis, tip, base = [], [], [], []
    node.create_subscription(JointState, f"{ns}/ground_truth/mechanism", truth.append, 10)
    node.create_subscription(PointStamped, f"{ns}/ground_truth/mechanism_axis", axis.append, 10)
    node.create_subscription(PoseStamped, f"{ns}/ground_truth/hook_tip", tip.append, 10)
    node.create_subscription(Odometry, f"{ns}/ground_truth/odom",
                             lambda m: base.append((m.pose.pose.position.x, m.pose.pose.position.y)), 100)
    client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")
    procs = start_stack(node, spawn, ns, mechanism, moving)

    def logs():
        return "\n".join(p.text()[-3000:] for p in procs)

    # Ready = the simulation's data flow and the action server answers (what the test needs; node
    # names in the ROS graph are not waited for).
    assert spin_until(node, lambda: axis and tip, 40), (
        f"no ground truth: {len(axis)} axis, {len(tip)} hook tip messages; publishers seen: "
        f"{node.count_publishers(f'{ns}/ground_truth/hook_tip')}\n" + logs())
    tip0 = tip[-1].pose.position
    assert client.wait_for_server(timeout_sec=40.0), "no open_mechanism server\n" + logs()
    goal = OpenMechanism.Goal(hook_orientation=hook, start_hooked=True)
    feedback = []
    handle = call(node, client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback)))
    assert handle.accepted
    result = call(node, handle.get_result_async(), timeout=240.0).result
    log_text = logs()
    # The pull ends on a stop condition of the controller (never a timeout, a fault or a refused
    # goal); which one depends on the mechanism (the arm's reach or IK branch, the force, a slip).
    ends = (OpenMechanism.Result.STOP_LEFT_WORKSPACE, OpenMechanism.Result.STOP_IK_FAILED,
            OpenMechanism.Result.STOP_FORCE_THRESHOLD, OpenMechanism.Result.STOP_HOOK_SLIPPED,
            OpenMechanism.Result.STOP_GOAL_REACHED)
    assert result.stop_reason in ends, f"{result.stop_reason}: {result.message}\n{log_text}"
    assert truth, "no ground truth of the mechanism"
    opened = truth[-1].position[0]
    assert opened > min_opening, f"opened only {opened:.3f}: {result.message}\n{log_text}"
    assert result.final_kinematics.kind == kind, f"{result.final_kinematics}\n{result.message}"
    assert result.final_opening > 0.0
    if opening_band is not None:
        lo, hi = opening_band
        assert lo * opened < result.final_opening < hi * opened, (result.final_opening, opened)
    if kind == MechanismKinematics.KIND_ROTARY:
        assert result.final_kinematics.radius > 0.1, result.final_kinematics
    if radius_tol is not None:
        # Against the simulation's truth: the hinge, and the hook tip's distance from it at the start.
        k, h = result.final_kinematics, axis[-1].point
        true_radius = math.hypot(tip0.x - h.x, tip0.y - h.y)
        assert abs(k.radius - true_radius) < radius_tol, (k.radius, true_radius)
        assert math.hypot(k.rotation_center.x - h.x, k.rotation_center.y - h.y) < 0.12, (k.rotation_center, h)
    assert len(feedback) >= 2
    travelled = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(base, base[1:]))
    if not moving:
        assert travelled < 1e-6, travelled
    elif mechanism != "right_door_1":
        # Right Door 1's handle stays inside the arm's workspace for most of its arc: its base
        # moves 0.01-0.11 m, sometimes not past the boundary's activation distance at all.
        assert travelled > 0.02, f"the base travelled only {travelled:.3f} m\n{log_text}"
