"""mock_hardware with a mechanism over DDS: the robot starts hooked on a
door or drawer at target position 2; the wrist F/T sensor (`ft/wrench`), the mechanism's ground
truth and the base odometry are published; `~/tare_ft` and `~/reset` with mechanisms work and bad
requests are refused with the reason."""
import math

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from epc_msgs.srv import ApplyWrench, ResetSimulation

from conftest import spin_until


class Hooked:
    def __init__(self, node, spawn, ns, mechanism):
        self.node, self.ns = node, ns
        self.hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", f"mechanism:={mechanism}")
        self.imp = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
        self.ft, self.mech, self.odom = [], [], []
        node.create_subscription(WrenchStamped, f"{ns}/ft/wrench", self.ft.append, 1000)
        node.create_subscription(JointState, f"{ns}/ground_truth/mechanism", self.mech.append, 1000)
        node.create_subscription(Odometry, f"{ns}/ground_truth/odom", self.odom.append, 100)
        self.clients = {name: node.create_client(srv, f"{ns}/mock_hardware/{name}")
                        for name, srv in (("reset", ResetSimulation), ("tare_ft", Trigger), ("apply_wrench", ApplyWrench))}
        for c in self.clients.values():
            assert c.wait_for_service(timeout_sec=20)
        assert spin_until(node, lambda: len(self.ft) > 20 and len(self.mech) > 20 and self.odom, 30), self.hw.text()[-2000:]

    def call(self, name, request):
        f = self.clients[name].call_async(request)
        assert spin_until(self.node, f.done, 20)
        return f.result()

    def settle(self, seconds):
        n = len(self.mech)
        # Sim time runs at several times real time in lock step; wait for this much of it.
        t0 = stamp(self.mech[-1])
        spin_until(self.node, lambda: len(self.mech) > n and stamp(self.mech[-1]) - t0 >= seconds, 60)

    def force(self, last=20):
        return np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in self.ft[-last:]]).mean(axis=0)


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_hooked_on_a_drawer_the_sensors_and_ground_truth_are_published(node, spawn, ns):
    h = Hooked(node, spawn, ns, "drawer_1")
    h.settle(0.5)
    ft = h.ft[-1]
    assert ft.header.frame_id == "ft_sensor_link"
    # Tared at start: at rest the hook only rests against the bar (< 2 N).
    assert np.linalg.norm(h.force()) < 2.0, h.force()
    m = h.mech[-1]
    assert list(m.name) == ["slide"] and abs(m.position[0]) < 0.005, m
    o = h.odom[-1]
    assert (o.header.frame_id, o.child_frame_id) == ("odom", "base_link")
    assert abs(o.pose.pose.position.x) < 1e-9 and abs(o.pose.pose.orientation.w - 1.0) < 1e-9


def test_pulling_the_hook_opens_the_drawer_and_loads_the_ft_sensor(node, spawn, ns):
    h = Hooked(node, spawn, ns, "drawer_1")
    h.settle(0.3)
    before = h.mech[-1].position[0]
    n = len(h.ft)
    r = h.call("apply_wrench", ApplyWrench.Request(
        link_name="hook_link", frame_id="world", wrench=Wrench(force=Vector3(x=-25.0)), duration=Duration(sec=1)))
    assert r.success, r.message
    h.settle(1.0)
    opened = h.mech[-1].position[0] - before
    assert opened > 0.01, f"drawer moved {opened:.4f} m"
    peak = max(math.sqrt(m.wrench.force.x ** 2 + m.wrench.force.y ** 2 + m.wrench.force.z ** 2) for m in h.ft[n:])
    assert peak > 3.0, f"the handle never loaded the hook: peak {peak:.2f} N"


def test_tare_and_reset_with_mechanisms_and_refusals(node, spawn, ns):
    h = Hooked(node, spawn, ns, "drawer_1")
    r = h.call("tare_ft", Trigger.Request())
    assert r.success and "tared" in r.message
    h.settle(0.2)
    assert np.linalg.norm(h.force(10)) < 1.0, h.force(10)
    r = h.call("reset", ResetSimulation.Request(mechanisms=["right_door_1"]))
    assert r.success, r.message
    assert spin_until(node, lambda: list(h.mech[-1].name) == ["hinge"], 20)
    for bad, words in ((ResetSimulation.Request(mechanisms=["no_such_door"]), "no_such_door"),
                       (ResetSimulation.Request(mechanisms=["drawer_1", "drawer_2"]), "one at a time"),
                       (ResetSimulation.Request(mechanisms=["drawer_1"], name=["arm_j0"], position=[0.1]), "either")):
        r = h.call("reset", bad)
        assert not r.success and words in r.message, r.message
    # Still simulating the door after the refusals.
    n = len(h.mech)
    assert spin_until(node, lambda: len(h.mech) > n + 5, 10) and list(h.mech[-1].name) == ["hinge"]


def test_an_unknown_mechanism_file_stops_the_node_with_the_reason(spawn, ns):
    p = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "mechanism:=no_such_door")
    assert p.proc.wait(30) != 0
    assert "no_such_door" in p.text()
