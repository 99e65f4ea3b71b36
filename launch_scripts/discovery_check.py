#!/usr/bin/env python3
"""Discovery between rclpy (Fast DDS) and the stack (RustDDS), measured (issue 11, section 4):
start the full stack N times with launch_scripts/start_all.sh (the seven nodes of the moving base,
each in a ROS namespace of its own) and check, within --timeout seconds of the script's `started`
line, that an rclpy node (started before the stack, or after it with --late-joiner) sees every node's name, the `open_mechanism` and `base_controller/move_to`
action servers and `click_ui/pixel_to_point`; then stop the stack by its PID.

    launch_scripts/netns_run.sh env AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python \\
        launch_scripts/discovery_check.py --starts 200 --out out/discovery

Prints one line per start and a summary (failures, time to fully listed p50 / p95 / max) and
writes OUT/starts.csv. Run it inside netns_run.sh: start_all.sh then stays in that namespace.
"""
import argparse
import csv
import os
import pathlib
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node

from epc_msgs.action import MoveBase, OpenMechanism
from epc_msgs.srv import PixelToPoint

REPO = pathlib.Path(__file__).resolve().parents[1]
NODES = ("mock_hardware", "arm_impedance", "kinematics_estimator", "cep_controller", "base_controller",
         "visual_odometry", "click_ui")


def one_start(i, args, out):
    ns = f"/disc_{os.getpid()}_{i}"
    logs = out / f"start_{i:03d}"
    env = dict(os.environ, EPC_NAMESPACE=ns, EPC_LOG_DIR=str(logs), EPC_IN_NETNS="1",
               EPC_CACHE_DIR=str(REPO / "out" / "cache"))
    env.setdefault("EPC_BIN_DIR", str(REPO / "target" / "debug"))
    script_log = out / f"start_{i:03d}.log"
    row = {"start": i, "namespace": ns, "ok": False, "listed_s": "", "missing": ""}
    node = open_mech = move_to = None

    def observer():
        # The rclpy participant: before the stack (a tool already running), or, with
        # --late-joiner, a new one once the stack is up (as each `ros2 node list` is).
        n = Node("discovery_check", namespace=ns)
        return (n, ActionClient(n, OpenMechanism, f"{ns}/open_mechanism"),
                ActionClient(n, MoveBase, f"{ns}/base_controller/move_to"),
                n.create_client(PixelToPoint, f"{ns}/click_ui/pixel_to_point"))
    if not args.late_joiner:
        node, open_mech, move_to, pick = observer()
    with open(script_log, "wb") as f:
        stack = subprocess.Popen(["bash", str(REPO / "launch_scripts" / "start_all.sh"), "right_door_1"], env=env,
                                 stdout=f, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 300
        while "started " not in script_log.read_text() and stack.poll() is None and time.monotonic() < deadline:
            if node is not None:
                rclpy.spin_once(node, timeout_sec=0.1)
            else:
                time.sleep(0.1)
        if "started " not in script_log.read_text():
            row["missing"] = "the stack did not start: " + script_log.read_text()[-300:].replace("\n", " | ")
            return row
        if node is None:
            node, open_mech, move_to, pick = observer()
        t0 = time.monotonic()

        def missing():
            names = set(n for n, s in node.get_node_names_and_namespaces() if s == ns)
            m = [n for n in NODES if n not in names]
            m += [what for what, ok in (("open_mechanism", open_mech.server_is_ready()),
                                        ("base_controller/move_to", move_to.server_is_ready()),
                                        ("click_ui/pixel_to_point", pick.service_is_ready())) if not ok]
            return m
        while missing() and time.monotonic() < t0 + args.timeout:
            rclpy.spin_once(node, timeout_sec=0.05)
        m = missing()
        row.update(ok=not m, missing=" ".join(m), listed_s=f"{time.monotonic() - t0:.2f}" if not m else "")
        return row
    finally:
        stack.send_signal(signal.SIGTERM)
        try:
            stack.wait(timeout=60)
        except subprocess.TimeoutExpired:
            stack.kill()
            stack.wait()
        if node is not None:
            open_mech.destroy()
            move_to.destroy()
            node.destroy_node()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=200)
    ap.add_argument("--timeout", type=float, default=40.0, help="seconds after `started` to see everything")
    ap.add_argument("--out", default=str(REPO / "out" / "discovery"))
    ap.add_argument("--late-joiner", action="store_true",
                    help="create the rclpy participant after the stack is up (as `ros2 node list` does)")
    args = ap.parse_args()
    if os.environ.get("EPC_IN_NETNS") != "1":
        print("run this inside launch_scripts/netns_run.sh (see --help)", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rclpy.init()
    rows = []
    try:
        for i in range(args.starts):
            r = one_start(i, args, out)
            rows.append(r)
            print(f"start {i + 1}/{args.starts}: {'ok' if r['ok'] else 'FAILED'}"
                  f"{' in ' + r['listed_s'] + ' s' if r['ok'] else ': missing ' + r['missing']}", flush=True)
    finally:
        rclpy.shutdown()
        with open(out / "starts.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["start", "namespace", "ok", "listed_s", "missing"])
            w.writeheader()
            w.writerows(rows)
    t = sorted(float(r["listed_s"]) for r in rows if r["ok"])
    failed = len(rows) - len(t)
    who = "a late-joining rclpy participant" if args.late_joiner else "rclpy"
    summary = f"discovery: {failed} of {len(rows)} starts of the seven nodes not fully seen by {who} within {args.timeout:.0f} s"
    if t:
        summary += f"; fully listed after p50 {t[len(t) // 2]:.2f} s, p95 {t[int(len(t) * 0.95) - 1 if len(t) > 1 else 0]:.2f} s, max {t[-1]:.2f} s"
    print(summary)
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
