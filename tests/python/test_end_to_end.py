"""End to end over DDS: mock_hardware (hooked on a mechanism at target position 2, base fixed),
arm_impedance, kinematics_estimator and cep_controller, all on simulated time; the OpenMechanism
action pulls a right door, a left door and a drawer open until the arm's reach (or another stop
condition) ends the pull, and the result reports the opening and the estimated kinematics.
"""
import math

import pytest
from rclpy.action import ActionClient
from geometry_msgs.msg import PointStamped, PoseStamped
from sensor_msgs.msg import JointState

from epc_msgs.action import OpenMechanism
from epc_msgs.msg import MechanismKinematics
from conftest import spin_until


def start_stack(node, spawn, ns, mechanism):
    """The four nodes, started a moment apart (simultaneous DDS participants discover each
    other less reliably)."""
    common = ["--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true"]
    commands = [
        ("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", f"mechanism:={mechanism}"),
        ("arm_impedance", *common),
        ("kinematics_estimator", *common, "-r", "odom:=ground_truth/odom"),
        ("cep_controller", *common, "-r", "odom:=ground_truth/odom"),
    ]
    procs = []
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
@pytest.mark.parametrize("mechanism,hook,kind,min_opening,radius_tol,opening_band", [
    # The door's estimated opening can overstate: sometimes the hook loses the bar near the end
    # of the reach and slides on along the panel (e.g. 103 deg estimated for 60). A slide long
    # enough to break the band below happened in 1 of 87 runs of this case (docs/testing.md).
    ("right_door_1", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(45.0), 0.10, (0.65, 2.0)),
    ("left_door_2", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(15.0), None, None),
    ("drawer_1", UP, MechanismKinematics.KIND_PRISMATIC, 0.30, None, (0.65, 1.35)),
])
def test_a_hooked_mechanism_is_pulled_open_over_dds(node, ns, spawn, mechanism, hook, kind, min_opening,
                                                    radius_tol, opening_band):
    # Our readers, writers and the action client exist before the nodes start, so every node
    # discovers them in its first announcements.
    truth, axis, tip = [], [], []
    node.create_subscription(JointState, f"{ns}/ground_truth/mechanism", truth.append, 10)
    node.create_subscription(PointStamped, f"{ns}/ground_truth/mechanism_axis", axis.append, 10)
    node.create_subscription(PoseStamped, f"{ns}/ground_truth/hook_tip", tip.append, 10)
    client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")
    procs = start_stack(node, spawn, ns, mechanism)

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
            OpenMechanism.Result.STOP_FORCE_THRESHOLD, OpenMechanism.Result.STOP_HOOK_SLIPPED)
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
