"""rclpy test harness for the epc Rust nodes.

Runs inside a private loopback-only network namespace (launch_scripts/netns_run.sh; the
test command does this). Every test gets its own namespace (`/t_<test name>`), so no test sees
another's topics; every process a test starts is ended by its PID when the test ends.
"""
import hashlib
import os
import pathlib
import re
import signal
import subprocess
import time

import pytest
import rclpy
from rclpy.node import Node

REPO = pathlib.Path(__file__).resolve().parents[2]
BIN_DIR = pathlib.Path(os.environ.get("EPC_BIN_DIR", REPO / "target" / "debug"))


def pytest_configure(config):
    if os.environ.get("EPC_IN_NETNS") != "1" and os.environ.get("EPC_ALLOW_HOST_NETWORK") != "1":
        raise pytest.UsageError(
            "DDS tests must run in a private network namespace: launch_scripts/netns_run.sh pytest tests/python")


@pytest.fixture(scope="session", autouse=True)
def ros_context():
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture
def ns(request):
    """A namespace of this test's own."""
    name = re.sub(r"[^A-Za-z0-9]+", "_", request.node.name).strip("_")
    digest = hashlib.sha1(request.node.nodeid.encode()).hexdigest()[:8]
    return f"/t_{name[:48].rstrip('_')}_{digest}"


@pytest.fixture
def node(ns):
    n = Node("harness", namespace=ns)
    yield n
    n.destroy_node()


class Process:
    """A Rust node started by a test; its stderr goes to a log file we can search."""

    def __init__(self, args, log_path, env=None):
        self.args = args
        self.log_path = log_path
        self.log = open(log_path, "wb")
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT, env=env)

    @property
    def pid(self):
        return self.proc.pid

    def text(self):
        if not self.log.closed:
            self.log.flush()
        return pathlib.Path(self.log_path).read_text(errors="replace")

    def stop(self, sig=signal.SIGTERM, timeout=10.0):
        """Signal the process (by its PID) and wait; returns its exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self.log.close()
        return self.proc.returncode


# How long rclpy may take to list a node it started before the node is started again, and how
# many times. Normally under 1.5 s. See `spawn`.
DISCOVERY_TIMEOUT_S = 15.0
DISCOVERY_RESTARTS = 2
# (binary, attempts) of every start that needed a restart: printed at the end of the session.
RESTARTS = []
LISTED_S = []  # how long each start took to be listed (s)


def ros_identity(binary, args):
    """(name, namespace) a binary's node takes from its command line (`-r __node:=`, `-r __ns:=`;
    the default name is the binary's)."""
    name, namespace = binary, "/"
    args = list(args)
    if "--ros-args" in args:
        rest = args[args.index("--ros-args") + 1:]
        for flag, value in zip(rest, rest[1:]):
            if flag in ("-r", "--remap") and ":=" in value:
                key, target = value.split(":=", 1)
                if key in ("__node", "__name"):
                    name = target
                elif key == "__ns":
                    namespace = target if target.startswith("/") else "/" + target
    return name, namespace


@pytest.fixture
def spawn(tmp_path, node):
    """spawn("epc_echo", "--ros-args", ...) starts a binary of this workspace and waits until
    rclpy lists its node (discover=False: don't wait, for a binary expected to exit).

    A known interop defect (issue 11, "Discovery"): on a loaded machine, in roughly 1 start in 8
    of several nodes together, Fast DDS (rclpy) never learns some of a RustDDS participant's
    endpoints (the first ones it created, among them `ros_discovery_info`, so the node's name is
    missing too) while the rest match and flow; it does not heal. A node rclpy does not list
    within DISCOVERY_TIMEOUT_S is stopped (by its PID) and started again, and the session's
    summary counts how often that happened."""
    started = []

    def start(binary, *args, env=None, discover=True):
        path = BIN_DIR / binary
        assert path.exists(), f"{path} not built (cargo build)"
        name, namespace = ros_identity(binary, args)
        t0 = time.monotonic()
        for attempt in range(DISCOVERY_RESTARTS + 1):
            suffix = f"_restart{attempt}" if attempt else ""
            p = Process([str(path), *args], tmp_path / f"{binary}_{len(started)}{suffix}.log", env=env)
            if not discover:
                break
            listed = spin_until(node, lambda: p.proc.poll() is not None
                                or (name, namespace) in node.get_node_names_and_namespaces(), DISCOVERY_TIMEOUT_S)
            if listed or p.proc.poll() is not None or attempt == DISCOVERY_RESTARTS:
                break
            p.stop()
        if discover and p.proc.poll() is None:
            LISTED_S.append(time.monotonic() - t0)
        if attempt:
            RESTARTS.append((f"{namespace.rstrip('/')}/{name}", attempt))
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop()


def pytest_terminal_summary(terminalreporter):
    if LISTED_S:
        t = sorted(LISTED_S)
        terminalreporter.write_line(
            f"discovery: {len(RESTARTS)} of {len(t)} node starts were not listed by rclpy within "
            f"{DISCOVERY_TIMEOUT_S:.0f} s and were started again (issue 11): {RESTARTS}; listed after "
            f"p50 {t[len(t) // 2]:.2f} s, max {t[-1]:.2f} s, {sum(t):.0f} s in all")


def spin_until(node, predicate, timeout=10.0, period=0.02):
    """Spin `node` until predicate() is true; returns whether it became true."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        rclpy.spin_once(node, timeout_sec=period)
    return predicate()


def repeat_until(node, action, predicate, timeout=10.0, period=0.05):
    """Run action() every `period` s, spinning `node` in between, until predicate() is true or
    `timeout` s have passed; returns whether it became true. For publishing until a node reacts:
    the first messages may go out before discovery, and a rate-limited log needs repeats."""
    deadline = time.monotonic() + timeout
    while not predicate() and time.monotonic() < deadline:
        action()
        spin_until(node, predicate, period)
    return predicate()


def wait_matched(node, subscription, timeout=20.0):
    """Spin until `subscription` has matched a publisher; returns whether it has. Before a
    one-shot message (a click, a service's side effect): what a writer sends before our reader
    has matched it is not delivered (volatile QoS), and discovery can take seconds on a loaded
    machine (CI lost a click this way)."""
    return spin_until(node, lambda: subscription.get_publisher_count() > 0, timeout)


def wait_subscriber_discovered(node, proc, topic, timeout=20.0):
    """Spin until `proc` (click_ui) logs that its DDS participant has discovered a subscriber of
    `topic` (`clicked_point: N subscriber(s) discovered`, N > 0). The other side of `wait_matched`:
    our reader can list the writer while the writer's participant has not discovered our reader
    yet, and then a one-shot message is not delivered (CI lost a pick this way)."""
    pattern = re.compile(rf"{re.escape(topic)}: (\d+) subscriber\(s\) discovered")

    def discovered():
        counts = pattern.findall(proc.text())
        return bool(counts) and int(counts[-1]) > 0
    return spin_until(node, discovered, timeout)


def graph_report(node, topic):
    """What the ROS graph shows about `topic` and the nodes, for a discovery failure's message."""
    return (f"{topic}: {node.count_publishers(topic)} publishers, {node.count_subscribers(topic)} subscribers in the graph;"
            f" nodes {sorted(ns.rstrip('/') + '/' + n for n, ns in node.get_node_names_and_namespaces())}")


def wait_for_messages(node, streams, timeout=30.0):
    """Spin until every stream has a message. `streams` maps a name to (subscription, list the
    callback appends to). Returns "" when all arrived, else which did not, with the publishers the
    graph shows and the ones our reader matched: a reader that never matched is discovery, a
    matched one that got nothing is the writer."""
    spin_until(node, lambda: all(got for _, got in streams.values()), timeout)
    return "; ".join(f"no message on {s.topic_name} ({node.count_publishers(s.topic_name)} publishers in the graph, "
                     f"{s.get_publisher_count()} matched)" for s, got in streams.values() if not got)


def wait_for_node(node, name, namespace, timeout=10.0):
    return spin_until(node, lambda: (name, namespace) in node.get_node_names_and_namespaces(), timeout)
