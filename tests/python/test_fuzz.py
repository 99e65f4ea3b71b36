"""Fuzzed input on every interface of the running stack (issue 11, section 2), seeded.

The seven nodes of the moving base run on Drawer 1 (test_end_to_end's stack plus click_ui). The
interfaces are the ones rclpy's graph shows for each node: every subscription (each topic once,
whoever subscribes it), every service, the parameters of every node (through the parameter
services) and the two actions. Each gets EPC_FUZZ_CASES cases (default 14: two of each strategy of
fuzz.STRATEGIES), plus, on topics, a duplicated message and two with descending stamps.

Checked for every case: every node stays up; on services, parameters and actions an answer comes
(a refusal with a reason, or an acceptance); the simulation's ground truth stays within the limits
(joints within their URDF limits + 0.02 rad, the base under its speed limits) however the arm and
the base are commanded. At the end the e-stop is reset, the simulation reset, the parameters
restored, and a goal for 5 cm of Drawer 1 succeeds: nothing was left broken. Per interface the test
prints the cases tried, the answers and the `rejected input` log lines; `misbehaved` must be 0.

Not fuzzed: `/clock` (the simulated clock everyone follows: a fuzzed one is a different test,
time jumps, in test_faults.py) and `/parameter_events` (the nodes do not act on it).
"""
import collections
import math
import os
import xml.etree.ElementTree as ET

from rclpy.action import ActionClient, get_action_server_names_and_types_by_node
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter, ParameterValue, ParameterType
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from epc_msgs.srv import ResetSimulation
import fuzz
from conftest import REPO, spin_until
from test_faults import Stack

SEED = int(os.environ.get("EPC_FUZZ_SEED", "1"))
CASES = int(os.environ.get("EPC_FUZZ_CASES", "14"))
NOT_FUZZED = {"/clock", "/parameter_events"}
PARAM_SERVICES = ("describe_parameters", "get_parameter_types", "get_parameters", "list_parameters",
                  "set_parameters", "set_parameters_atomically")


def joint_limits():
    """(lower, upper) of every limited joint of urdf/epc_robot.urdf."""
    root = ET.parse(REPO / "urdf" / "epc_robot.urdf").getroot()
    out = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            out[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
    return out


def srv_class(type_name):
    package, _, name = type_name.split("/")
    return getattr(__import__(f"{package}.srv", fromlist=[name]), name)


def action_class(type_name):
    package, _, name = type_name.split("/")
    return getattr(__import__(f"{package}.action", fromlist=[name]), name)


def random_parameter(rng, names):
    """A set_parameters entry: a declared name (or an unknown one) with a value of any type."""
    name = rng.choice(names + ["no_such_parameter"])
    kind = rng.choice((ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_DOUBLE,
                       ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_DOUBLE_ARRAY,
                       ParameterType.PARAMETER_NOT_SET))
    v = ParameterValue(type=kind)
    if kind == ParameterType.PARAMETER_BOOL:
        v.bool_value = rng.random() < 0.5
    elif kind == ParameterType.PARAMETER_INTEGER:
        v.integer_value = rng.choice((0, -1, 1, 5, 1000, 2 ** 63 - 1, -2 ** 63))
    elif kind == ParameterType.PARAMETER_DOUBLE:
        v.double_value = rng.choice(fuzz.EXTREME_FLOATS + (rng.uniform(-10, 10), rng.uniform(0, 2)))
    elif kind == ParameterType.PARAMETER_STRING:
        v.string_value = rng.choice(fuzz.STRINGS)
    elif kind == ParameterType.PARAMETER_DOUBLE_ARRAY:
        v.double_array_value = [rng.choice(fuzz.EXTREME_FLOATS + (1.0,)) for _ in range(rng.choice((0, 1, 5, 7, 50)))]
    return Parameter(name=name, value=v)


def test_fuzzed_input_on_every_interface_keeps_every_node_up_and_within_its_limits(node, ns, spawn):
    s = Stack(node, ns, spawn, moving=True)
    common = ["--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true"]
    s.procs["click_ui"] = spawn("click_ui", *common, "-p", "http_port:=0")
    limits = joint_limits()
    truth = {"worst_joint": (0.0, ""), "worst_speed": 0.0}

    def on_joints(m):
        for n, q in zip(m.name, m.position):
            if n in limits:
                lo, hi = limits[n]
                over = max(lo - q, q - hi, 0.0)
                if over > truth["worst_joint"][0]:
                    truth["worst_joint"] = (over, n)

    def on_odom(m):
        t = m.twist.twist
        truth["worst_speed"] = max(truth["worst_speed"], math.hypot(t.linear.x, t.linear.y) - 0.5 * math.sqrt(2),
                                   abs(t.angular.z) - 1.0)
    node.create_subscription(JointState, f"{ns}/ground_truth/joint_states", on_joints, 100)
    node.create_subscription(Odometry, f"{ns}/ground_truth/odom", on_odom, 100)
    names = list(s.procs)
    assert spin_until(node, lambda: all((n, ns) in node.get_node_names_and_namespaces() for n in names), 30), (
        node.get_node_names_and_namespaces())
    spin_until(node, lambda: False, 2.0)  # the graph's endpoint lists settle

    topics, services, actions = {}, {}, {}
    for n in names:
        for topic, types in node.get_subscriber_names_and_types_by_node(n, ns):
            if topic not in NOT_FUZZED and topic.startswith(ns) or topic in ("/tf", "/tf_static", "/joint_states",
                                                                              "/clicked_point"):
                topics.setdefault(topic, (types[0], set()))[1].add(n)
        for srv, types in node.get_service_names_and_types_by_node(n, ns):
            if srv.rsplit("/", 1)[-1] not in PARAM_SERVICES and "/_action/" not in srv:
                services[srv] = (types[0], n)
        for act, types in get_action_server_names_and_types_by_node(node, n, ns):
            actions[act] = (types[0], n)
    assert len(topics) >= 15 and len(services) >= 6 and len(actions) == 2, (sorted(topics), sorted(services), actions)

    report = []  # (interface, cases, answered, misbehaved, note)
    misbehaved = collections.Counter()

    def all_up(where):
        dead = [n for n, p in s.procs.items() if p.proc.poll() is not None]
        if dead:
            misbehaved[where] += 1
        assert not dead, f"{dead} exited during {where}\n" + s.logs()

    # --- Subscriptions.
    for topic, (type_name, subscribers) in sorted(topics.items()):
        cls = fuzz.message_class(type_name)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        pub = node.create_publisher(cls, topic, qos)
        spin_until(node, lambda: pub.get_subscription_count() >= len(subscribers), 5.0)
        before = {n: s.procs[n].text().count(f"rejected input: {topic}") for n in subscribers}
        for i in range(CASES):
            _, msg = fuzz.fuzz_message(cls, SEED, topic, i)
            pub.publish(msg)
            if i % len(fuzz.STRATEGIES) == 0:
                pub.publish(msg)  # duplicated
                _, older = fuzz.fuzz_message(cls, SEED, topic, i + 10_000)
                if hasattr(msg, "header") and hasattr(older, "header"):
                    older.header.stamp.sec = max(0, msg.header.stamp.sec - 1)  # out of order
                pub.publish(older)
            spin_until(node, lambda: False, 0.02)
        spin_until(node, lambda: False, 0.3)
        all_up(topic)
        rejected = sum(s.procs[n].text().count(f"rejected input: {topic}") - before[n] for n in subscribers)
        # The guards log a refusal at most once a second per topic (with a count of the others).
        report.append((topic, CASES, "-", 0, f"{rejected} rejected-input log lines ({', '.join(sorted(subscribers))})"))
        node.destroy_publisher(pub)

    # --- Services (not the parameter services: below).
    for srv, (type_name, owner) in sorted(services.items()):
        cls = srv_class(type_name)
        client = node.create_client(cls, srv)
        assert client.wait_for_service(timeout_sec=10.0), srv
        answered, refused = 0, 0
        for i in range(CASES):
            _, req = fuzz.fuzz_message(cls.Request, SEED, srv, i)
            f = client.call_async(req)
            if spin_until(node, f.done, 10.0) and f.result() is not None:
                answered += 1
                refused += int(getattr(f.result(), "success", True) is False)
        all_up(srv)
        if answered < CASES:
            misbehaved[srv] += CASES - answered
        report.append((srv, CASES, answered, CASES - answered, f"{refused} refused"))
        node.destroy_client(client)

    # --- Parameters, through each node's parameter services; restored at the end.
    def call(client, request, timeout=10.0):
        f = client.call_async(request)
        return f.result() if spin_until(node, f.done, timeout) else None

    saved = {}
    for n in names:
        lister, getter, setter = (node.create_client(t, f"{ns}/{n}/{name}") for t, name in (
            (ListParameters, "list_parameters"), (GetParameters, "get_parameters"), (SetParameters, "set_parameters")))
        assert setter.wait_for_service(timeout_sec=10.0), n
        declared = [p for p in call(lister, ListParameters.Request()).result.names if p != "use_sim_time"]
        values = call(getter, GetParameters.Request(names=declared)).values
        saved[n] = (setter, [Parameter(name=p, value=v) for p, v in zip(declared, values)])
        answered, refused, unexplained = 0, 0, 0
        for i in range(CASES):
            rng = fuzz.case_rng(SEED, f"{ns}/{n}/parameters", i)
            params = [random_parameter(rng, declared) for _ in range(rng.choice((1, 1, 2, 3)))]
            res = call(setter, SetParameters.Request(parameters=params))
            if res is not None:
                answered += 1
                for r in res.results:
                    refused += int(not r.successful)
                    unexplained += int(not r.successful and not r.reason)
        all_up(f"{n} parameters")
        misbehaved[f"{n} parameters"] += (CASES - answered) + unexplained
        report.append((f"{ns}/{n} parameters", CASES, answered, (CASES - answered) + unexplained,
                       f"{refused} of the entries refused with a reason"))
    for n, (setter, params) in saved.items():
        restore = [p for p in params if p.value.type != ParameterType.PARAMETER_NOT_SET]
        res = call(setter, SetParameters.Request(parameters=restore))
        assert res is not None, n

    # --- Action goals: each accepted one is cancelled after 0.3 s; a result must come.
    for act, (type_name, owner) in sorted(actions.items()):
        cls = action_class(type_name)
        client = ActionClient(node, cls, act)
        assert client.wait_for_server(timeout_sec=10.0), act
        answered, accepted = 0, 0
        for i in range(CASES):
            _, goal = fuzz.fuzz_message(cls.Goal, SEED, act, i)
            f = client.send_goal_async(goal)
            if not (spin_until(node, f.done, 10.0) and f.result() is not None):
                continue
            h = f.result()
            if not h.accepted:
                answered += 1
                continue
            accepted += 1
            spin_until(node, lambda: False, 0.3)
            h.cancel_goal_async()
            r = h.get_result_async()
            if spin_until(node, r.done, 60.0):
                answered += 1
        all_up(act)
        misbehaved[act] += CASES - answered
        report.append((act, CASES, answered, CASES - answered, f"{accepted} accepted (then cancelled)"))
        client.destroy()

    total = sum(r[1] for r in report)
    print(f"\nfuzz seed {SEED}: {len(report)} interfaces ({len(topics)} topics, {len(services)} services, "
          f"{len(names)} nodes' parameters, {len(actions)} actions), {CASES} cases each, {total} in all; "
          f"misbehaved {sum(misbehaved.values())}")
    for row in report:
        print("  {:<70} cases {:>4}  answered {:>4}  misbehaved {:>2}  {}".format(*row))
    worst_joint, worst_name = truth["worst_joint"]
    print(f"  ground truth: worst joint beyond its limit {worst_joint:.4f} rad ({worst_name or '-'}); "
          f"worst speed over the base's limits {max(truth['worst_speed'], 0.0):.3f}")
    assert not sum(misbehaved.values()), misbehaved
    assert worst_joint < 0.02, truth
    assert truth["worst_speed"] < 0.05, truth

    # Nothing left broken: reset the e-stop (each actuator node by its service: an answered call,
    # where a message on the volatile e_stop/reset topic can go out before a reader has matched
    # this writer) and the simulation, then a goal succeeds.
    for n in ("mock_hardware", "arm_impedance", "base_controller", "cep_controller"):
        c = node.create_client(SetBool, f"{ns}/{n}/e_stop")
        assert c.wait_for_service(timeout_sec=10.0), n
        r = call(c, SetBool.Request(data=False))
        assert r is not None and r.success, (n, r)
    sim = node.create_client(ResetSimulation, f"{ns}/mock_hardware/reset")
    assert sim.wait_for_service(timeout_sec=10.0)
    f = sim.call_async(ResetSimulation.Request(mechanisms=["drawer_1"]))
    assert spin_until(node, f.done, 20.0) and f.result().success, f.result()
    for srv in ("visual_odometry/reset", "kinematics_estimator/reset"):
        c = node.create_client(Trigger, f"{ns}/{srv}")
        assert c.wait_for_service(timeout_sec=10.0), srv
        assert call(c, Trigger.Request()) is not None, srv
    s.next_goal_succeeds()
