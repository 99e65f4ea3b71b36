"""launch_scripts/start_all.sh: the seven nodes of the stack in a ROS namespace of the caller's
choice (EPC_NAMESPACE), on the caller's network namespace when it already runs in one (the
harness's; otherwise the script isolates itself): every node comes up under that namespace and
works (its log says `ready: <namespace>/<node>`, the lock step runs), and SIGTERM to the script's
PID ends the script and every node it started (their PIDs are gone).

The nodes are checked through their logs and PIDs, not through rclpy's graph: with the seven
RustDDS participants and the harness's Fast DDS one in a namespace, rclpy listed only five or six
of the seven nodes (a different one or two missing per run; the nodes found each other, the lock
step ran). Noted in docs/testing.md."""
import os
import re
import signal
import subprocess
import time

import pytest


from conftest import BIN_DIR, REPO

SEVEN = ("mock_hardware", "arm_impedance", "kinematics_estimator", "cep_controller", "base_controller",
         "visual_odometry", "click_ui")


def wait(predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.2)
    return predicate()


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is ended too (its parent has not reaped it yet).
    with open(f"/proc/{pid}/stat") as f:
        return f.read().split(")")[-1].split()[0] != "Z"


def test_start_all_runs_the_seven_nodes_in_the_given_namespace_and_stops_them(ns, tmp_path):
    logs = tmp_path / "logs"
    env = dict(os.environ, EPC_NAMESPACE=ns, EPC_LOG_DIR=str(logs), EPC_BIN_DIR=str(BIN_DIR),
               EPC_CACHE_DIR=str(REPO / "out" / "cache"))
    out = tmp_path / "start_all.log"
    with open(out, "wb") as log:
        script = subprocess.Popen(["bash", str(REPO / "launch_scripts" / "start_all.sh"), "drawer_1"], env=env,
                                  stdout=log, stderr=subprocess.STDOUT)
    try:
        # base_controller first computes the workspace map when the cache is cold (a fresh clone:
        # ~15 s alone, more on a loaded machine); the others start after it.
        assert wait(lambda: "started " in out.read_text() or script.poll() is not None, 600), out.read_text()
        text = out.read_text()
        assert f"namespace {ns}, private network namespace" in text, text
        pids = [int(p) for p in re.search(r"PIDs ([\d ]+);", text).group(1).split()]
        assert len(pids) == 7 and all(alive(p) for p in pids), text

        def ready(name):
            f = logs / f"{name}.log"
            return f.exists() and f"ready: {ns}/{name}" in f.read_text()
        assert wait(lambda: all(ready(n) for n in SEVEN), 60), [n for n in SEVEN if not ready(n)]
        # The lock step runs: arm_impedance answers mock_hardware's states (its timing report).
        assert wait(lambda: "Lockstep:" in (logs / "mock_hardware.log").read_text(), 60)
        steps = re.search(r"Lockstep: (\d+) steps", (logs / "mock_hardware.log").read_text())
        assert steps and int(steps.group(1)) > 1000, (logs / "mock_hardware.log").read_text()[-2000:]
        assert script.poll() is None
    finally:
        script.send_signal(signal.SIGTERM)
        rc = script.wait(timeout=60)
    assert rc == 0, out.read_text()[-2000:]
    assert wait(lambda: not any(alive(p) for p in pids), 30), [p for p in pids if alive(p)]


@pytest.mark.parametrize("respawn", [False, True], ids=["no_respawn", "respawn"])
def test_a_node_that_dies_leaves_the_others_running_and_with_respawn_it_comes_back(ns, tmp_path, respawn):
    logs = tmp_path / "logs"
    env = dict(os.environ, EPC_NAMESPACE=ns, EPC_LOG_DIR=str(logs), EPC_BIN_DIR=str(BIN_DIR), EPC_BASE="fixed",
               EPC_PERCEPTION="off", EPC_RESPAWN="1" if respawn else "0")
    out = tmp_path / "start_all.log"
    with open(out, "wb") as log:
        script = subprocess.Popen(["bash", str(REPO / "launch_scripts" / "start_all.sh"), "drawer_1"], env=env,
                                  stdout=log, stderr=subprocess.STDOUT)
    try:
        assert wait(lambda: "started " in out.read_text() or script.poll() is not None, 120), out.read_text()
        text = out.read_text()
        assert f"respawn {int(respawn)}" in text, text
        pids = dict(zip(("mock_hardware", "arm_impedance", "kinematics_estimator", "cep_controller"),
                        (int(p) for p in re.search(r"PIDs ([\d ]+);", text).group(1).split())))
        os.kill(pids["kinematics_estimator"], signal.SIGKILL)
        if respawn:
            again = re.compile(r"kinematics_estimator respawned: PID (\d+) \(start 2\)")
            assert wait(lambda: again.search(out.read_text()), 30), out.read_text()
            new_pid = int(again.search(out.read_text()).group(1))
            log_text = lambda: (logs / "kinematics_estimator.log").read_text()  # noqa: E731
            assert wait(lambda: log_text().count(f"ready: {ns}/kinematics_estimator") == 2, 30), log_text()[-2000:]
            assert "--- respawn 1 at " in log_text()
            assert alive(new_pid)
        else:
            assert wait(lambda: "kinematics_estimator (PID" in out.read_text(), 30), out.read_text()
            assert "exited with status 137; the other nodes go on" in out.read_text(), out.read_text()
            new_pid = None
        time.sleep(2.0)
        assert all(alive(p) for n, p in pids.items() if n != "kinematics_estimator"), out.read_text()
        assert script.poll() is None, out.read_text()
    finally:
        script.send_signal(signal.SIGTERM)
        rc = script.wait(timeout=60)
    assert rc == 0, out.read_text()[-2000:]
    left = [p for p in [*pids.values(), new_pid] if p is not None and alive(p)]
    assert wait(lambda: not any(alive(p) for p in left), 30), left
