"""launch_scripts/start_all.sh: the seven nodes of the stack in a ROS namespace of the caller's
choice (EPC_NAMESPACE), on the caller's network namespace when it already runs in one (the
harness's; otherwise the script isolates itself), all discoverable under that namespace, and all
stopped when the script is (SIGTERM to the script's PID only)."""
import os
import signal
import subprocess

from conftest import BIN_DIR, REPO, spin_until

SEVEN = {"mock_hardware", "arm_impedance", "kinematics_estimator", "cep_controller", "base_controller",
         "visual_odometry", "click_ui"}


def test_start_all_runs_the_seven_nodes_in_the_given_namespace_and_stops_them(node, ns, tmp_path):
    env = dict(os.environ, EPC_NAMESPACE=ns, EPC_LOG_DIR=str(tmp_path / "logs"), EPC_BIN_DIR=str(BIN_DIR),
               EPC_CACHE_DIR=str(REPO / "out" / "cache"))
    log = open(tmp_path / "start_all.log", "wb")
    script = subprocess.Popen(["bash", str(REPO / "launch_scripts" / "start_all.sh"), "drawer_1"], env=env, stdout=log,
                              stderr=subprocess.STDOUT)
    try:
        def names():
            return {n for n, space in node.get_node_names_and_namespaces() if space == ns}
        ok = spin_until(node, lambda: SEVEN <= names(), 120)
        text = (tmp_path / "start_all.log").read_text()
        assert ok, f"{SEVEN - names()} missing; {text[-2000:]}"
        assert f"namespace {ns}, private network namespace" in text, text
        assert script.poll() is None
    finally:
        script.send_signal(signal.SIGTERM)
        rc = script.wait(timeout=60)
        log.close()
    assert rc == 0, (tmp_path / "start_all.log").read_text()[-2000:]
    # The nodes are gone with it.
    assert spin_until(node, lambda: not ({n for n, s in node.get_node_names_and_namespaces() if s == ns} & SEVEN), 30)
