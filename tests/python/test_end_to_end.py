"""End to end over DDS: mock_hardware (hooked on a mechanism at target position 2, base fixed),
arm_impedance, kinematics_estimator and cep_controller, all on simulated time; the OpenMechanism
action pulls a right door, a left door and a drawer open until the arm's reach (or another stop
condition) ends the pull, and the result reports the opening and the estimated kinematics.
"""
import math

import pytest
from rclpy.action import ActionClient
from sensor_msgs.msg import JointState

from epc_msgs.action import OpenMechanism
from epc_msgs.msg import MechanismKinematics
from conftest import spin_until, wait_for_node


def start_stack(spawn, ns, mechanism):
    common = ["--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true"]
    procs = [
        spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", f"mechanism:={mechanism}"),
        spawn("arm_impedance", *common),
        spawn("kinematics_estimator", *common, "-r", "odom:=ground_truth/odom"),
        spawn("cep_controller", *common, "-r", "odom:=ground_truth/odom"),
    ]
    return procs


def call(node, future, timeout=30.0):
    assert spin_until(node, future.done, timeout), "no answer"
    return future.result()


LEFT, UP = OpenMechanism.Goal.HOOK_LEFT, OpenMechanism.Goal.HOOK_UP


@pytest.mark.parametrize("mechanism,hook,kind,min_opening", [
    ("right_door_1", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(45.0)),
    ("left_door_2", LEFT, MechanismKinematics.KIND_ROTARY, math.radians(15.0)),
    ("drawer_1", UP, MechanismKinematics.KIND_PRISMATIC, 0.30),
])
def test_a_hooked_mechanism_is_pulled_open_over_dds(node, ns, spawn, mechanism, hook, kind, min_opening):
    procs = start_stack(spawn, ns, mechanism)
    for name in ("mock_hardware", "arm_impedance", "kinematics_estimator", "cep_controller"):
        assert wait_for_node(node, name, ns, 20.0), f"{name} did not start:\n" + "\n".join(p.text()[-2000:] for p in procs)
    truth = []
    node.create_subscription(JointState, f"{ns}/ground_truth/mechanism", truth.append, 10)
    client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")
    assert client.wait_for_server(timeout_sec=20.0)
    goal = OpenMechanism.Goal(hook_orientation=hook, start_hooked=True)
    feedback = []
    handle = call(node, client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback)))
    assert handle.accepted
    result = call(node, handle.get_result_async(), timeout=240.0).result
    logs = "\n".join(p.text()[-3000:] for p in procs)
    assert result.stop_reason in (OpenMechanism.Result.STOP_LEFT_WORKSPACE, OpenMechanism.Result.STOP_FORCE_THRESHOLD), \
        f"{result.stop_reason}: {result.message}\n{logs}"
    assert truth, "no ground truth of the mechanism"
    opened = truth[-1].position[0]
    assert opened > min_opening, f"opened only {opened:.3f}: {result.message}\n{logs}"
    assert result.final_kinematics.kind == kind, f"{result.final_kinematics}\n{result.message}"
    assert abs(result.final_opening - opened) < max(0.35 * opened, 0.03), (result.final_opening, opened)
    if kind == MechanismKinematics.KIND_ROTARY:
        assert 0.15 < result.final_kinematics.radius < 1.5, result.final_kinematics
    assert len(feedback) >= 2
