"""The node layer (epc_ros) seen from rclpy, against the Rust diagnostics node epc_echo."""
import math
import signal
import time

import pytest
import rclpy
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy

from builtin_interfaces.msg import Time
from epc_msgs.action import SelfTest
from epc_msgs.msg import JointEquilibriumPoint, MechanismKinematics
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Header, String
from std_srvs.srv import SetBool, Trigger

from conftest import repeat_until, spin_until, wait_for_node


def start_echo(spawn, ns, *ros_args):
    return spawn("epc_echo", "--ros-args", "-r", f"__ns:={ns}", *ros_args)


def call(node, future, timeout=10.0):
    assert spin_until(node, future.done, timeout), "no answer in time"
    return future.result()


def publish_until(node, pub, msg, predicate, timeout=15.0):
    """Publish `msg` every 0.25 s, once a reader has matched, until predicate() holds."""
    return repeat_until(node, lambda: pub.get_subscription_count() > 0 and pub.publish(msg), predicate, timeout, 0.25)


def echo_once(node, msg_type, in_topic, out_topic, msg, timeout=15.0):
    """Publish `msg` to in_topic until something arrives on out_topic; return what arrived."""
    got = []
    sub = node.create_subscription(msg_type, out_topic, got.append, 10)
    pub = node.create_publisher(msg_type, in_topic, 10)
    deadline = time.monotonic() + timeout
    try:
        while not got and time.monotonic() < deadline:
            if pub.get_subscription_count() > 0:
                pub.publish(msg)
            spin_until(node, lambda: bool(got), 0.25)
        assert got, f"nothing echoed from {in_topic} to {out_topic}"
        return got[0]
    finally:
        node.destroy_subscription(sub)
        node.destroy_publisher(pub)


def test_rclpy_sees_the_node_its_topics_services_and_action_with_their_types(node, spawn, ns):
    start_echo(spawn, ns)
    assert wait_for_node(node, "epc_echo", ns)
    topics = {
        f"{ns}/chatter": "std_msgs/msg/String",
        f"{ns}/chatter_echo": "std_msgs/msg/String",
        f"{ns}/pose_echo": "geometry_msgs/msg/PoseStamped",
        f"{ns}/kinematics_echo": "epc_msgs/msg/MechanismKinematics",
        f"{ns}/joint_equilibrium_echo": "epc_msgs/msg/JointEquilibriumPoint",
        f"{ns}/tick": "std_msgs/msg/Header",
        "/rosout": "rcl_interfaces/msg/Log",
        "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
    }
    services = {
        f"{ns}/epc_echo/reset": "std_srvs/srv/Trigger",
        f"{ns}/epc_echo/enable": "std_srvs/srv/SetBool",
        f"{ns}/epc_echo/get_parameters": "rcl_interfaces/srv/GetParameters",
        f"{ns}/epc_echo/set_parameters": "rcl_interfaces/srv/SetParameters",
        f"{ns}/epc_echo/list_parameters": "rcl_interfaces/srv/ListParameters",
        f"{ns}/epc_echo/describe_parameters": "rcl_interfaces/srv/DescribeParameters",
        f"{ns}/epc_echo/self_test/_action/send_goal": "epc_msgs/action/SelfTest_SendGoal",
    }

    def seen():
        t = dict(node.get_topic_names_and_types())
        s = dict(node.get_service_names_and_types())
        return all(typ in t.get(n, []) for n, typ in topics.items()) and all(typ in s.get(n, []) for n, typ in services.items())

    assert spin_until(node, seen, 15), (node.get_topic_names_and_types(), node.get_service_names_and_types())
    # The per-node lists come from the node's ros_discovery_info message, which can reach rclpy
    # after the endpoints themselves (CI once saw the topic listed but not yet under the node).
    def by_node_seen():
        return f"{ns}/chatter_echo" in dict(node.get_publisher_names_and_types_by_node("epc_echo", ns)) and (
            f"{ns}/chatter" in dict(node.get_subscriber_names_and_types_by_node("epc_echo", ns)))

    spin_until(node, by_node_seen, 15)
    by_node = dict(node.get_publisher_names_and_types_by_node("epc_echo", ns))
    assert by_node[f"{ns}/chatter_echo"] == ["std_msgs/msg/String"]
    assert f"{ns}/chatter" in dict(node.get_subscriber_names_and_types_by_node("epc_echo", ns))


def test_standard_messages_round_trip_with_equal_values(node, spawn, ns):
    start_echo(spawn, ns)
    s = String(data="h\u00e9llo \u4e16\u754c")
    assert echo_once(node, String, f"{ns}/chatter", f"{ns}/chatter_echo", s) == s
    pose = PoseStamped()
    pose.header.stamp = Time(sec=1234, nanosec=567890123)
    pose.header.frame_id = "torso_link"
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = 0.1, -2.5e-7, 1e300
    pose.pose.orientation.x, pose.pose.orientation.w = math.sqrt(0.5), math.sqrt(0.5)
    assert echo_once(node, PoseStamped, f"{ns}/pose", f"{ns}/pose_echo", pose) == pose


def test_custom_messages_round_trip_with_equal_values(node, spawn, ns):
    start_echo(spawn, ns)
    k = MechanismKinematics()
    k.header.frame_id = "world"
    k.header.stamp = Time(sec=7, nanosec=8)
    k.kind = MechanismKinematics.KIND_ROTARY
    k.rotation_center.x, k.rotation_center.y = 0.12, -0.48
    k.axis.z = -1.0
    k.radius, k.fit_residual, k.num_points, k.opening = 0.37, 0.0012, 431, 1.2
    assert echo_once(node, MechanismKinematics, f"{ns}/kinematics", f"{ns}/kinematics_echo", k) == k
    jep = JointEquilibriumPoint()
    jep.name = [f"arm_j{i}" for i in range(7)]
    jep.position = [0.1 * i - 0.3 for i in range(7)]
    jep.stiffness_scale = [1.0, 0.5, 1.0, 1.0, 0.25, 1.0, 1.0]
    assert echo_once(node, JointEquilibriumPoint, f"{ns}/joint_equilibrium", f"{ns}/joint_equilibrium_echo", jep) == jep
    # An empty trailing sequence of doubles (Fast CDR aligns it, RustDDS does not) both ways.
    jep.stiffness_scale = []
    assert echo_once(node, JointEquilibriumPoint, f"{ns}/joint_equilibrium", f"{ns}/joint_equilibrium_echo", jep) == jep


def test_non_finite_and_malformed_input_is_rejected_with_topic_and_field_named(node, spawn, ns):
    p = start_echo(spawn, ns)
    good = PoseStamped()
    good.pose.orientation.w = 1.0
    echo_once(node, PoseStamped, f"{ns}/pose", f"{ns}/pose_echo", good)  # matched and working
    got = []
    node.create_subscription(PoseStamped, f"{ns}/pose_echo", got.append, 10)
    pub = node.create_publisher(PoseStamped, f"{ns}/pose", 10)
    bad = PoseStamped()
    bad.pose.orientation.z = float("nan")
    assert publish_until(node, pub, bad, lambda: "pose.orientation.z" in p.text()), p.text()
    assert not got, "a NaN pose was echoed"
    assert f"{ns}/pose" in p.text()
    jep = JointEquilibriumPoint(name=["arm_j0", "arm_j1"], position=[0.0])
    jpub = node.create_publisher(JointEquilibriumPoint, f"{ns}/joint_equilibrium", 10)
    assert publish_until(node, jpub, jep, lambda: "lengths must match" in p.text()), p.text()


def test_parameters_list_get_describe_set_and_a_bad_value_is_refused_with_reason(node, spawn, ns):
    start_echo(spawn, ns)
    client = AsyncParameterClient(node, f"{ns}/epc_echo")
    assert client.wait_for_services(timeout_sec=15)
    names = call(node, client.list_parameters()).result.names
    assert {"gain", "prefix", "tick_rate_hz", "use_sim_time"} <= set(names)
    values = call(node, client.get_parameters(["gain", "prefix"])).values
    assert values[0].double_value == 1.0 and values[1].string_value == ""
    d = call(node, client.describe_parameters(["tick_rate_hz"])).descriptors[0]
    assert "Hz" in d.description and d.floating_point_range[0].to_value == 1000.0
    ok = call(node, client.set_parameters([Parameter("gain", Parameter.Type.DOUBLE, 2.5)])).results[0]
    assert ok.successful, ok.reason
    refused = call(node, client.set_parameters([Parameter("gain", Parameter.Type.DOUBLE, 500.0)])).results[0]
    assert not refused.successful and "outside" in refused.reason
    wrong_type = call(node, client.set_parameters([Parameter("gain", Parameter.Type.STRING, "fast")])).results[0]
    assert not wrong_type.successful and "expected a double" in wrong_type.reason
    unknown = call(node, client.set_parameters([Parameter("gian", Parameter.Type.DOUBLE, 1.0)])).results[0]
    assert not unknown.successful and "not declared" in unknown.reason
    assert call(node, client.get_parameters(["gain"])).values[0].double_value == 2.5
    # The node uses the new value: Float64 echoes are scaled by gain.
    assert echo_once(node, Float64, f"{ns}/value", f"{ns}/value_echo", Float64(data=2.0)).data == 5.0


def test_parameters_from_command_line_and_params_file(node, spawn, ns, tmp_path):
    f = tmp_path / "params.yaml"
    f.write_text(f"/**:\n  ros__parameters:\n    gain: 3.0\n    some_other_nodes_param: 1\n"
                 f"{ns}/epc_echo:\n  ros__parameters:\n    prefix: 'from file '\n    tick_rate_hz: 20\n")
    start_echo(spawn, ns, "--params-file", str(f), "-p", "prefix:='from cli '")  # YAML: quoted to keep the space
    client = AsyncParameterClient(node, f"{ns}/epc_echo")
    assert client.wait_for_services(timeout_sec=15)
    v = call(node, client.get_parameters(["gain", "prefix", "tick_rate_hz"])).values
    assert (v[0].double_value, v[1].string_value, v[2].double_value) == (3.0, "from cli ", 20.0)


@pytest.mark.parametrize("content,expected", [
    ("/**/epc_echo: [ros__parameters\n", "not valid YAML"),
    ("{ns}/epc_echo:\n  ros__parameters:\n    gian: 1.0\n", "not a parameter of this node"),
    ("/**/epc_echo:\n  ros__parameters:\n    tick_rate_hz: 0.0\n", "outside"),
])
def test_malformed_params_file_stops_the_node_with_a_clear_error(spawn, ns, tmp_path, content, expected):
    f = tmp_path / "bad.yaml"
    f.write_text(content.replace("{ns}", ns))
    p = start_echo(spawn, ns, "--params-file", str(f))
    assert p.proc.wait(20) != 0
    assert expected in p.text() and "bad.yaml" in p.text(), p.text()


def test_remapping_node_name_and_namespace_from_the_command_line(node, spawn, ns):
    start_echo(spawn, ns, "-r", "__node:=renamed", "-r", "chatter:=/elsewhere/in", "-r", "chatter_echo:=/elsewhere/out")
    assert wait_for_node(node, "renamed", ns)
    assert echo_once(node, String, "/elsewhere/in", "/elsewhere/out", String(data="r")).data == "r"
    client = AsyncParameterClient(node, f"{ns}/renamed")
    assert client.wait_for_services(timeout_sec=15)


def test_services_trigger_and_setbool(node, spawn, ns):
    start_echo(spawn, ns)
    got = []
    node.create_subscription(String, f"{ns}/chatter_echo", lambda m: got.append(m.data), 10)
    pub = node.create_publisher(String, f"{ns}/chatter", 10)

    def publish_until_echoed(text, timeout=15.0):
        deadline = time.monotonic() + timeout
        while text not in got and time.monotonic() < deadline:
            if pub.get_subscription_count() > 0:
                pub.publish(String(data=text))
            spin_until(node, lambda: text in got, 0.25)
        assert text in got, got

    publish_until_echoed("a")
    reset = node.create_client(Trigger, f"{ns}/epc_echo/reset")
    enable = node.create_client(SetBool, f"{ns}/epc_echo/enable")
    assert reset.wait_for_service(timeout_sec=10) and enable.wait_for_service(timeout_sec=10)
    spin_until(node, lambda: False, 0.5)  # let repeated publishes drain
    r = call(node, reset.call_async(Trigger.Request()))
    assert r.success and r.message.startswith("echoed ") and not r.message.startswith("echoed 0,"), r.message
    assert call(node, reset.call_async(Trigger.Request())).message == "echoed 0, rejected 0"
    off = call(node, enable.call_async(SetBool.Request(data=False)))
    assert off.success and off.message == "echo was on, now off"
    for _ in range(5):
        pub.publish(String(data="silent"))
        spin_until(node, lambda: "silent" in got, 0.2)
    spin_until(node, lambda: "silent" in got, 0.5)
    assert "silent" not in got
    call(node, enable.call_async(SetBool.Request(data=True)))
    publish_until_echoed("b")
    assert "silent" not in got


def test_action_goal_feedback_result_and_bad_goal_rejected(node, spawn, ns):
    start_echo(spawn, ns)
    client = ActionClient(node, SelfTest, f"{ns}/epc_echo/self_test")
    assert client.wait_for_server(timeout_sec=15)
    feedback = []
    handle = call(node, client.send_goal_async(SelfTest.Goal(steps=5, period=0.05), feedback_callback=lambda f: feedback.append(f.feedback)))
    assert handle.accepted
    result = call(node, handle.get_result_async(), 20)
    assert result.status == 4  # GoalStatus.STATUS_SUCCEEDED
    assert result.result.success and result.result.steps_done == 5
    assert 0.15 <= result.result.elapsed <= 2.0, result.result.elapsed
    # Feedback published before the Rust writer matched our reader may be missed; what arrives
    # is in order and ends with the last step.
    steps = [f.step for f in feedback]
    assert steps and steps == sorted(set(steps)) and steps[-1] == 5 and set(steps) <= {1, 2, 3, 4, 5}, steps
    bad = call(node, client.send_goal_async(SelfTest.Goal(steps=0, period=0.05)))
    assert not bad.accepted
    client.destroy()


def test_action_cancel_stops_the_goal(node, spawn, ns):
    start_echo(spawn, ns)
    client = ActionClient(node, SelfTest, f"{ns}/epc_echo/self_test")
    assert client.wait_for_server(timeout_sec=15)
    feedback = []
    handle = call(node, client.send_goal_async(SelfTest.Goal(steps=1000, period=0.05), feedback_callback=lambda f: feedback.append(f)))
    assert handle.accepted
    assert spin_until(node, lambda: len(feedback) >= 2, 10)
    cancel = call(node, handle.cancel_goal_async())
    assert len(cancel.goals_canceling) == 1
    result = call(node, handle.get_result_async(), 20)
    assert result.status == 5  # GoalStatus.STATUS_CANCELED
    assert 2 <= result.result.steps_done < 1000
    client.destroy()


def test_sim_time_from_rclpy_clock_drives_the_rust_rate_loop(node, spawn, ns):
    start_echo(spawn, ns, "-p", "use_sim_time:=true", "-p", "tick_rate_hz:=10.0")
    ticks = []
    node.create_subscription(Header, f"{ns}/tick", ticks.append, 100)
    clock = node.create_publisher(Clock, "/clock", 10)
    assert spin_until(node, lambda: clock.get_subscription_count() > 0 and node.count_publishers(f"{ns}/tick") > 0, 15)
    # No /clock yet: a sim-time node must not tick.
    spin_until(node, lambda: bool(ticks), 1.0)
    assert not ticks, "ticked before any /clock arrived"
    t_ns = 100 * 10**9
    end_ns = t_ns + 3 * 10**9
    while t_ns < end_ns:
        clock.publish(Clock(clock=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)))
        rclpy.spin_once(node, timeout_sec=0.003)
        t_ns += 5 * 10**6  # 5 ms of sim time per step, faster or slower than real time
    spin_until(node, lambda: False, 0.5)
    stamps = [t.stamp.sec + t.stamp.nanosec * 1e-9 for t in ticks]
    assert len(stamps) >= 20, stamps
    assert all(100.0 <= s <= 103.0 for s in stamps), stamps
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert all(abs(g - 0.1) <= 0.011 for g in gaps), gaps
    # Sim time frozen: no more ticks, however long we wait in wall time.
    n = len(ticks)
    spin_until(node, lambda: False, 1.0)
    assert len(ticks) == n


def test_wall_time_rate_loop_runs_on_the_same_code(node, spawn, ns):
    start_echo(spawn, ns, "-p", "tick_rate_hz:=20.0")
    ticks = []
    node.create_subscription(Header, f"{ns}/tick", ticks.append, 100)
    assert spin_until(node, lambda: len(ticks) >= 21, 15)
    stamps = [t.stamp.sec + t.stamp.nanosec * 1e-9 for t in ticks]
    assert abs(stamps[-1] - time.time()) < 2.0
    mean_gap = (stamps[-1] - stamps[0]) / (len(stamps) - 1)
    assert 0.045 <= mean_gap <= 0.07, mean_gap
    assert [int(t.frame_id) for t in ticks] == list(range(int(ticks[0].frame_id), int(ticks[0].frame_id) + len(ticks)))


def test_logs_reach_rosout(node, spawn, ns):
    logs = []
    # The rosout writer is transient local: a late-matching reader still gets the "ready" line.
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(Log, "/rosout", logs.append, qos)
    start_echo(spawn, ns)
    assert spin_until(node, lambda: any("ready" in l.msg and "epc_echo" in l.name for l in logs), 15), [l.msg for l in logs]
    assert any(l.level == 20 for l in logs)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_clean_shutdown_on_signal(node, spawn, ns, sig):
    p = start_echo(spawn, ns)
    assert wait_for_node(node, "epc_echo", ns)
    start = time.monotonic()
    assert p.stop(sig) == 0
    assert time.monotonic() - start < 5
    assert "shutting down" in p.text()
