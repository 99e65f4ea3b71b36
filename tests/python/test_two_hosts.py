"""Two hosts (issue 11, section 5): launch_scripts/two_hosts.sh runs the stack on two network
namespaces joined by a veth pair (multicast routed through it, no other address reachable), the
"robot" (mock_hardware, arm_impedance) and the "operator" (base_controller, visual_odometry,
kinematics_estimator, cep_controller, click_ui). This test process is on the operator side, like a
UI: its namespace (netns_run.sh's) plays the operator (EPC_HERE=operator) and the robot's is
created by the script. The stack is start_all.sh's (moving base, lock step, sim time), in the
test's ROS namespace.

(a) Every node is discovered from both sides, and Drawer 1 opens from a click (click_ui's
~/pixel_to_point, then a goal with start_hooked = false from ~1 m back).
Run this file in a pytest process of its own (launch_scripts/test.sh does): rclpy makes its DDS
participant with a context's first node, and one made before the veth existed advertises
loopback only and never sees the other host; in the whole suite another test's node can keep
such a participant alive (CI saw it: only the operator's five nodes listed).

(b) The link drops for 1 s mid-pull (`two_hosts.sh drop 1`: the robot's end set down). The arm
holds (mock_hardware's ground truth: the hook settles onto the held JEP within a second and then
stands still), the goal ends with STOP_FAULT naming arm_impedance (why, and when: the docstring of
test_a_link_down_for_1_s_mid_pull_...), and with the link up again the next goal succeeds.
"""
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from rclpy.action import ActionClient
from rclpy.node import Node
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from epc_msgs.action import OpenMechanism
from conftest import BIN_DIR, REPO, Process, spin_until
from test_end_to_end import call
from test_faults import PULL, R, STATUS_ABORTED, STATUS_SUCCEEDED, position, stamp_s

sys.path.insert(0, str(REPO / "launch_scripts"))
from open_mechanism import click  # noqa: E402

SCRIPT = REPO / "launch_scripts" / "two_hosts.sh"
# How long (b) cuts the link: 1 s; shorter (EPC_TWO_HOSTS_DROP_S=0.1) to see a goal resume.
DROP_S = float(os.environ.get("EPC_TWO_HOSTS_DROP_S", "1.0"))
SEVEN = ("mock_hardware", "arm_impedance", "base_controller", "visual_odometry", "kinematics_estimator",
         "cep_controller", "click_ui")

# Run in the robot's namespace (two_hosts.sh exec robot): a new rclpy participant there lists the
# nodes of a ROS namespace; prints how long until all seven were listed, and what it saw.
PROBE = r"""
import json, sys, time
import rclpy
from rclpy.node import Node
ns, want, timeout = sys.argv[1], set(sys.argv[2].split()), float(sys.argv[3])
rclpy.init()
n = Node("robot_probe")
t0 = time.monotonic()
seen = set()
while time.monotonic() - t0 < timeout:
    rclpy.spin_once(n, timeout_sec=0.05)
    seen = {name for name, space in n.get_node_names_and_namespaces() if space == ns}
    if want <= seen:
        break
print(json.dumps({"elapsed_s": time.monotonic() - t0, "seen": sorted(seen)}), flush=True)
"""


# Run in the robot's namespace: the robot's own clock, seen locally (the link does not matter):
# prints "<wall time> <hook tip stamp>" for every ground truth hook tip sample.
OBSERVER = r"""
import sys, time
import rclpy
from rclpy.node import Node
from geometry_msgs.msg import PoseStamped
rclpy.init()
n = Node("robot_observer")
n.create_subscription(PoseStamped, sys.argv[1] + "/ground_truth/hook_tip",
                      lambda m: print(f"{time.time():.4f} {m.header.stamp.sec + m.header.stamp.nanosec * 1e-9:.4f}",
                                      flush=True), 100)
rclpy.spin(n)
"""


class TwoHosts:
    """two_hosts.sh with this test's ROS namespace and logs; the harness node on the operator side."""

    def __init__(self, ns, tmp_path, **env):
        self.ns, self.tmp = ns, tmp_path
        self.logs_dir = tmp_path / "logs"
        self.env = dict(os.environ, EPC_HERE="operator", EPC_NAMESPACE=ns, EPC_LOG_DIR=str(self.logs_dir),
                        EPC_BIN_DIR=str(BIN_DIR), EPC_CACHE_DIR=str(REPO / "out" / "cache"), **env)
        self.out = tmp_path / "two_hosts.out"
        self.node = None
        self.observers = []
        with open(self.out, "wb") as log:
            self.proc = subprocess.Popen(["bash", str(SCRIPT), "drawer_1"], env=self.env, stdout=log,
                                         stderr=subprocess.STDOUT)

    def wait_up(self):
        # base_controller computes the workspace map first when the cache is cold (~15 s alone).
        deadline = time.monotonic() + 600
        while "two hosts up" not in self.text() and self.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert "two hosts up" in self.text() and self.proc.poll() is None, "two_hosts.sh did not come up\n" + self.logs()
        # The harness's DDS participant only now, with the veth in place: a Fast DDS participant
        # created before it (with loopback alone) advertises 127.0.0.1 only and never sees the
        # other host (measured: rclpy listed none of the robot's nodes). rclpy creates its
        # participant with the context's first node, so this test uses no `node` fixture.
        self.node = Node("harness", namespace=self.ns)

    def text(self):
        return self.out.read_text(errors="replace")

    def logs(self, tail=2500):
        parts = [f"--- two_hosts.sh\n{self.text()[-tail:]}"]
        for f in sorted(self.logs_dir.glob("*.log")):
            parts.append(f"--- {f.name}\n{f.read_text(errors='replace')[-tail:]}")
        return "\n".join(parts)

    def log(self, name):
        return (self.logs_dir / f"{name}.log").read_text(errors="replace")

    def listed(self):
        return {n for n, space in self.node.get_node_names_and_namespaces() if space == self.ns}

    def probe_robot(self, timeout=60.0):
        """What a new rclpy participant on the robot lists (it runs while this process does not spin)."""
        out = subprocess.run(["bash", str(SCRIPT), "exec", "robot", sys.executable, "-c", PROBE, self.ns, " ".join(SEVEN),
                              str(timeout)], env=self.env, capture_output=True, text=True, timeout=timeout + 60)
        assert out.returncode == 0, out.stdout + out.stderr
        return json.loads(out.stdout.strip().splitlines()[-1])

    def observe_robot(self):
        """OBSERVER on the robot, as a conftest Process (its output in a log, stopped by its PID)."""
        p = Process(["bash", str(SCRIPT), "exec", "robot", sys.executable, "-c", OBSERVER, self.ns],
                    self.tmp / "robot_observer.log", env=self.env)
        self.observers.append(p)
        return p

    def drop(self, seconds):
        """The link down for `seconds` (two_hosts.sh drop), spinning meanwhile; returns the wall
        times (time.time()) it went down and up."""
        p = subprocess.Popen(["bash", str(SCRIPT), "drop", str(seconds)], env=self.env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
        if not spin_until(self.node, lambda: p.poll() is not None, seconds + 30):
            p.kill()
            p.wait(10)
            raise AssertionError("two_hosts.sh drop hung")
        text = p.stdout.read()
        assert p.returncode == 0, text
        down = float(re.search(r"link down at ([\d.]+)", text).group(1))
        up = float(re.search(r"link up at ([\d.]+)", text).group(1))
        return down, up

    def stop(self):
        for p in self.observers:
            p.stop()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(90)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        return self.proc.returncode


@pytest.fixture
def two_hosts(ns, tmp_path):
    started = []

    def start(**env):
        s = TwoHosts(ns, tmp_path, **env)
        started.append(s)
        s.wait_up()
        return s

    yield start
    for s in started:
        if s.node is not None:
            s.node.destroy_node()
        rc = s.stop()
        assert rc == 0, f"two_hosts.sh ended with {rc}\n" + s.text()[-2000:]


def wait_all_listed(s, timeout=60.0):
    t0 = time.monotonic()
    ok = spin_until(s.node, lambda: set(SEVEN) <= s.listed(), timeout)
    assert ok, (f"rclpy on the operator lists only {sorted(s.listed())} of {SEVEN} after {timeout:.0f} s (a DDS participant "
                f"of this process created before the veth existed sees loopback only: was another rclpy node alive?)\n"
                + s.logs())
    return time.monotonic() - t0


def test_every_node_is_discovered_from_both_hosts_and_a_drawer_opens_from_a_click(ns, two_hosts):
    s = two_hosts(EPC_START_BACK_M="0.45")
    node = s.node
    truth = []
    node.create_subscription(JointState, f"{ns}/ground_truth/mechanism", truth.append, 10)
    client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")
    listed_s = wait_all_listed(s)
    probe = s.probe_robot()
    assert set(SEVEN) <= set(probe["seen"]), f"rclpy on the robot lists only {probe['seen']}\n" + s.logs()
    print(f"\ntwo hosts: the operator's rclpy listed the seven nodes {listed_s:.2f} s after its participant was created; "
          f"a new rclpy participant on the robot listed them after {probe['elapsed_s']:.2f} s")
    assert client.wait_for_server(timeout_sec=60.0), "no open_mechanism server\n" + s.logs()
    t0 = time.monotonic()
    point = click(node, 120.0)
    goal = OpenMechanism.Goal(handle=point, start_hooked=False, hook_orientation=OpenMechanism.Goal.HOOK_UP)
    handle = call(node, client.send_goal_async(goal), timeout=60.0)
    assert handle.accepted
    res = call(node, handle.get_result_async(), timeout=900.0)
    r = res.result
    n = len(truth)  # the opening from a ground-truth sample that arrived after the result
    assert spin_until(node, lambda: len(truth) > n, 30), "no ground truth after the result\n" + s.logs()
    opened = truth[-1].position[0] if truth and truth[-1].position else 0.0
    print(f"two hosts: click to result {time.monotonic() - t0:.0f} s: status {res.status}, stop {r.stop_reason}, "
          f"success {r.success}, opened {opened:.3f} m (true): {r.message}")
    assert res.status == STATUS_SUCCEEDED and r.success, f"{res.status} {r.stop_reason}: {r.message}\n" + s.logs()
    assert opened > 0.30, f"the drawer opened only {opened:.3f} m: {r.message}"
    # The split is the one asked for: the robot's nodes in one namespace, the others in the other.
    assert re.search(r"robot \(10\.77\.0\.1 on epc_robot, [^)]*\): mock_hardware arm_impedance ", s.text()), s.text()
    assert "operator (10.77.0.2 on epc_operator" in s.text() and "this shell is the operator" in s.text(), s.text()


def in_base(tip, odom):
    """The hook tip (PoseStamped, world) in the base frame of the odometry sample (Odometry)."""
    o = odom.pose.pose
    yaw = math.atan2(2 * (o.orientation.w * o.orientation.z + o.orientation.x * o.orientation.y),
                     1 - 2 * (o.orientation.y ** 2 + o.orientation.z ** 2))
    dx, dy = tip.pose.position.x - o.position.x, tip.pose.position.y - o.position.y
    return (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy,
            tip.pose.position.z - o.position.z)


def max_drift(points):
    return max(math.dist(points[0], p) for p in points)


def robot_clock(observer):
    """[(wall time, robot sim time)] from the robot's observer."""
    pairs = []
    for line in observer.text().splitlines():
        parts = line.split()
        if len(parts) == 2:
            try:
                pairs.append((float(parts[0]), float(parts[1])))
            except ValueError:
                pass
    return pairs


def sim_at(clock, wall):
    """The robot's sim time at a wall time: its newest sample received by then."""
    return max(t_sim for t_wall, t_sim in clock if t_wall <= wall)


def test_a_link_down_for_1_s_mid_pull_the_arm_holds_the_goal_ends_and_the_next_goal_succeeds(ns, two_hosts):
    """Hooked on Drawer 1 (start_hooked = true, the base moving with the pull), the link dropped
    for 1 s (DROP_S; the robot's end set down) once the drawer is 3 cm open. What happens, measured:

    - The robot goes on alone: its lock step is local, its sim time runs on (an observer on the
      robot measures how far). arm_impedance holds its last JEP. The base coasts on its last
      `cmd_vel` for mock_hardware's 0.25 s timeout and brakes: the hook tip moves with it in the
      world (~3 cm at a pull's speed) while the arm settles onto the held JEP.
    - The operator's ROS clock is mock_hardware's /clock: it stands still while the link is down,
      so cep_controller does not tick and node_timeout_s (0.4 s of the node clock) does not run
      out during the drop. At the first tick after the link is up the clock has jumped by the
      sim time the robot ran alone. If that is more than 0.5 s (node_timeout_s and arm_impedance's
      heartbeat period; measured 0.5-3 s for a 1 s drop, the lock step faster than real time with
      the operator idle), the goal ends with STOP_FAULT naming arm_impedance (the first watched
      node) and the arm holds from then on; the next goal (5 cm more) must succeed. Below 0.15 s
      (a shorter drop, EPC_TWO_HOSTS_DROP_S=0.1, or a machine so loaded that the lock step runs
      below 0.15x real time) nothing looks silent and the goal resumes: then it must end on a
      normal stop with success. In between either happens, and the STOP_FAULT may name any
      watched node (kinematics_estimator's 5 Hz heartbeat may already be 0.2 s old at the drop).
    - No rediscovery: the leases (Fast DDS 20 s, RustDDS 50 s) outlast the drop, the reliable
      streams resume within milliseconds and the samples written meanwhile are repaired.
    """
    s = two_hosts()
    node = s.node
    tip, truth_q, odom, feedback = [], [], [], []
    node.create_subscription(PoseStamped, f"{ns}/ground_truth/hook_tip", lambda m: tip.append((time.time(), m)), 1000)
    node.create_subscription(JointState, f"{ns}/ground_truth/joint_states", truth_q.append, 1000)
    node.create_subscription(Odometry, f"{ns}/ground_truth/odom", odom.append, 1000)
    client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")
    wait_all_listed(s)
    observer = s.observe_robot()
    assert client.wait_for_server(timeout_sec=60.0), "no open_mechanism server\n" + s.logs()
    assert spin_until(node, lambda: tip and odom and truth_q and robot_clock(observer), 60), (
        f"no ground truth here or on the robot\n{observer.text()[-2000:]}\n" + s.logs())

    def send(**kw):
        feedback.clear()
        goal = OpenMechanism.Goal(hook_orientation=OpenMechanism.Goal.HOOK_UP, start_hooked=True, **kw)
        h = call(node, client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback)), 60.0)
        assert h.accepted
        return h

    handle = send()
    assert spin_until(node, lambda: any(f.phase == PULL and f.opening > 0.03 for f in feedback), 300), (
        "not 3 cm open\n" + s.logs())
    down, up = s.drop(DROP_S)
    result = handle.get_result_async()
    # A resumed goal pulls on to the drawer's end: minutes on a loaded machine.
    assert spin_until(node, result.done, 600), "no result within 600 s of the link coming back\n" + s.logs()
    done_after_up_s = time.time() - up
    res = result.result()
    r = res.result
    assert spin_until(node, lambda: robot_clock(observer)[-1][0] > up + 0.5, 30), observer.text()[-2000:]
    clock = robot_clock(observer)
    down_sim, up_sim = sim_at(clock, down), sim_at(clock, up)
    alone_s = up_sim - down_sim
    # What came across the link: the first hook tip sample after it was up.
    assert spin_until(node, lambda: any(t >= up for t, _ in tip), 30), "no hook tip after the link came up\n" + s.logs()
    first_after = next((t, m) for t, m in tip if t >= up)
    stop_line = next((line for line in s.log("cep_controller").splitlines() if "open_mechanism: stopped" in line), "")
    stop_sim = re.search(r"\[(\d+\.\d+)\]", stop_line)
    print(f"\nlink down {up - down:.2f} s of wall time; the robot ran {alone_s:.2f} s of sim time alone "
          f"({down_sim:.3f} -> {up_sim:.3f} s); the goal's result was in {max(done_after_up_s, 0):.2f} s after the link "
          f"came up (at sim {stop_sim.group(1) if stop_sim else '?'} s): status {res.status}, stop {r.stop_reason}: {r.message}")
    print(f"the first hook tip sample after the link came up arrived {first_after[0] - up:.3f} s after it, "
          f"stamped {stamp_s(first_after[1]):.3f} s; the rclpy graph still lists {sorted(s.listed())}")
    # A watched node's heartbeat is, at the first tick after the link is up, as old as the sim time
    # the robot ran alone plus the time since its last beat before the drop (up to its period:
    # 0.1 s for arm_impedance, 0.2 s for kinematics_estimator).
    faulted = r.stop_reason == R.STOP_FAULT
    if alone_s > 0.5:  # node_timeout_s and arm_impedance's period: its heartbeat is older than 0.4 s
        assert res.status == STATUS_ABORTED and faulted, (
            f"the robot ran {alone_s:.2f} s alone (> node_timeout_s = 0.4 s) while the link was down: expected "
            f"STOP_FAULT at the first tick after it came up, got status {res.status}, stop {r.stop_reason}: "
            f"{r.message}\n" + s.logs())
    elif alone_s < 0.15:  # below node_timeout_s less the slowest period (0.2 s), with a margin
        assert not faulted, (
            f"the robot ran only {alone_s:.2f} s alone (< node_timeout_s = 0.4 s less the 0.2 s heartbeat period): "
            f"expected the goal to resume, got STOP_FAULT: {r.message}\n" + s.logs())
    if faulted:
        m = re.match(r"(\w+) stopped: nothing on \S+ for (\d+\.\d+) s \(> node_timeout_s = 0\.4 s\)", r.message)
        named = m.group(1) if m else None
        expected = ("arm_impedance",) if alone_s > 0.5 else ("arm_impedance", "kinematics_estimator", "base_controller",
                                                              "visual_odometry")
        assert named in expected, (
            f"expected the STOP_FAULT to name {' or '.join(expected)} (arm_impedance is the first watched node, all "
            f"silent on the operator's clock while the link was down; the robot ran {alone_s:.2f} s alone), "
            f"got: {r.message}\n" + s.logs())
    else:
        # The goal resumed after the link came back, and ended as a pull ends.
        assert res.status == STATUS_SUCCEEDED and r.success and r.stop_reason in (
            R.STOP_FORCE_THRESHOLD, R.STOP_GOAL_REACHED, R.STOP_LEFT_WORKSPACE), (
            f"the goal resumed after the link drop but ended with status {res.status}, stop {r.stop_reason}: "
            f"{r.message}\n" + s.logs())
    # The arm holds, in mock_hardware's ground truth: while the link is down (and, after a
    # STOP_FAULT, from then on: over 2 s of sim time from the drop).
    hold_s = 2.0 if faulted else max(alone_s, 0.1)
    assert spin_until(node, lambda: stamp_s(tip[-1][1]) > down_sim + hold_s + 0.5
                      and stamp_s(odom[-1]) > down_sim + hold_s + 0.5, 60), "the simulation stopped\n" + s.logs()
    span = lambda msgs, a, b: [m for m in msgs if down_sim + a <= stamp_s(m) <= down_sim + b]  # noqa: E731
    tips = span([m for _, m in tip], 0.0, hold_s)
    stamps = [stamp_s(m) for m in tips]
    largest_gap = max(b - a for a, b in zip(stamps, stamps[1:]))
    by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in odom}
    pairs = [(t, by_stamp[(t.header.stamp.sec, t.header.stamp.nanosec)]) for t in tips
             if (t.header.stamp.sec, t.header.stamp.nanosec) in by_stamp]
    assert len(pairs) > 0.8 * len(tips), f"{len(pairs)} of {len(tips)} hook tip samples have an odometry sample"
    tip_world = max_drift([position(t) for t in tips])
    base_travel = max_drift([position(o) for _, o in pairs])
    tip_base = max_drift([in_base(t, o) for t, o in pairs])
    qs = [m.position for m in span(truth_q, 0.0, hold_s)]
    q_drift = max(max(abs(a - b) for a, b in zip(qs[0], q)) for q in qs)
    print(f"over [0, {hold_s:.2f}] s of sim time from the drop ({len(tips)} hook tip samples, largest gap "
          f"{largest_gap * 1e3:.0f} ms): hook tip in the world {tip_world * 1e3:.1f} mm, base {base_travel * 1e3:.1f} mm, "
          f"hook tip in base_link {tip_base * 1e3:.1f} mm, arm joints {math.degrees(q_drift):.2f} deg")
    assert largest_gap < 0.05, f"hook tip samples missing: a gap of {largest_gap:.3f} s"
    # The arm holds its last JEP: over the first second it settles onto it (the hook had lagged
    # the CEP, which leads it along the pull: measured 20-26 mm) while the base coasts for
    # mock_hardware's cmd_vel timeout (0.25 s) and brakes; from 1 s on everything stands still.
    assert tip_base < 0.045 and tip_world < 0.06, (
        f"the hook moved {tip_base * 1e3:.1f} mm in base_link, {tip_world * 1e3:.1f} mm in the world after the drop")
    if not faulted:
        return  # the resumed goal was the goal after the link came back, and it succeeded
    late = [(t, o) for t, o in pairs if stamp_s(t) >= down_sim + 1.0]
    tip_world_late = max_drift([position(t) for t, _ in late])
    tip_base_late = max_drift([in_base(t, o) for t, o in late])
    qs_late = [m.position for m in span(truth_q, 1.0, 2.0)]
    q_drift_late = max(max(abs(a - b) for a, b in zip(qs_late[0], q)) for q in qs_late)
    print(f"over [1, 2] s: hook tip in the world {tip_world_late * 1e3:.2f} mm, in base_link "
          f"{tip_base_late * 1e3:.2f} mm, joints {math.degrees(q_drift_late):.3f} deg")
    assert tip_base_late < 0.002 and tip_world_late < 0.002 and q_drift_late < math.radians(0.1), (
        f"the arm did not hold: over [1, 2] s after the drop the hook moved {tip_world_late * 1e3:.1f} mm in the world, "
        f"{tip_base_late * 1e3:.1f} mm in base_link, the joints {math.degrees(q_drift_late):.2f} deg\n" + s.logs())
    # The next goal, with the link up again: no wait for rediscovery is needed (measured above).
    t0 = time.monotonic()
    handle = send(goal_distance=0.05)
    res2 = call(node, handle.get_result_async(), timeout=300.0)
    r2 = res2.result
    print(f"next goal: {time.monotonic() - t0:.1f} s of wall time: status {res2.status}, stop {r2.stop_reason}: {r2.message}")
    assert res2.status == STATUS_SUCCEEDED and r2.stop_reason == R.STOP_GOAL_REACHED and r2.success, (
        f"{res2.status} {r2.stop_reason}: {r2.message}\n" + s.logs())
