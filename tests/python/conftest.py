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


@pytest.fixture
def spawn(tmp_path):
    """spawn("epc_echo", "--ros-args", ...) starts a binary of this workspace."""
    started = []

    def start(binary, *args, env=None):
        path = BIN_DIR / binary
        assert path.exists(), f"{path} not built (cargo build)"
        p = Process([str(path), *args], tmp_path / f"{binary}_{len(started)}.log", env=env)
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop()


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


def wait_for_node(node, name, namespace, timeout=10.0):
    return spin_until(node, lambda: (name, namespace) in node.get_node_names_and_namespaces(), timeout)
