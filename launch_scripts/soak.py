#!/usr/bin/env python3
"""Soak (issue 11, section 7): the stack of launch_scripts/start_all.sh (seven nodes, moving base,
sim time) runs reset / open cycles for --minutes of wall time. Each cycle resets the simulation
(`mock_hardware/reset`, hooked on the mechanism again) and the visual odometry, then sends
`open_mechanism` (start_hooked) and records its result. Every --sample-s the resident memory (RSS)
of each node is sampled from /proc; mock_hardware's timing reports give the missed deadlines.

    launch_scripts/netns_run.sh env AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python \\
        launch_scripts/soak.py --minutes 30 --out out/soak

Writes OUT/cycles.csv, OUT/rss.csv and prints a summary: cycles, successes, each node's RSS at the
start and the end of the run and its growth (the mean of the last quarter of the samples minus
the first quarter's), and the missed deadlines per report over the run. Exit 1 if a node died, a
cycle got no result, fewer than --min-success of the cycles succeeded, or a node's RSS grew by more
than --max-growth-mib.
"""
import argparse
import csv
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node
from std_srvs.srv import Trigger

from epc_msgs.action import OpenMechanism
from epc_msgs.srv import ResetSimulation

REPO = pathlib.Path(__file__).resolve().parents[1]
NODES = ("mock_hardware", "arm_impedance", "kinematics_estimator", "cep_controller", "base_controller",
         "visual_odometry", "click_ui")
HOOK = {"drawer": OpenMechanism.Goal.HOOK_UP, "door": OpenMechanism.Goal.HOOK_LEFT}


def rss_mib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except FileNotFoundError:
        return None
    return None


def spin_until(node, predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        rclpy.spin_once(node, timeout_sec=0.05)
    return predicate()


def call(node, client, request, timeout=20.0):
    f = client.call_async(request)
    return f.result() if spin_until(node, f.done, timeout) else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--mechanism", default="drawer_1")
    ap.add_argument("--goal-distance", type=float, default=0.30, help="m (drawers) per cycle")
    ap.add_argument("--goal-angle-deg", type=float, default=60.0, help="deg (doors) per cycle")
    ap.add_argument("--sample-s", type=float, default=10.0)
    ap.add_argument("--max-growth-mib", type=float, default=20.0)
    ap.add_argument("--min-success", type=float, default=0.95, help="fraction of the cycles that must succeed")
    ap.add_argument("--out", default=str(REPO / "out" / "soak"))
    args = ap.parse_args()
    if os.environ.get("EPC_IN_NETNS") != "1":
        print("run this inside launch_scripts/netns_run.sh (see --help)", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ns = f"/soak_{os.getpid()}"
    env = dict(os.environ, EPC_NAMESPACE=ns, EPC_LOG_DIR=str(out / "logs"), EPC_CACHE_DIR=str(REPO / "out" / "cache"))
    env.setdefault("EPC_BIN_DIR", str(REPO / "target" / "debug"))
    rclpy.init()
    node = Node("soak", namespace=ns)
    client = ActionClient(node, OpenMechanism, f"{ns}/open_mechanism")
    reset = node.create_client(ResetSimulation, f"{ns}/mock_hardware/reset")
    vo_reset = node.create_client(Trigger, f"{ns}/visual_odometry/reset")
    script_log = out / "start_all.log"
    with open(script_log, "wb") as f:
        stack = subprocess.Popen(["bash", str(REPO / "launch_scripts" / "start_all.sh"), args.mechanism], env=env,
                                 stdout=f, stderr=subprocess.STDOUT)
    cycles, samples, problems = [], [], []
    try:
        if not spin_until(node, lambda: "started " in script_log.read_text() or stack.poll() is not None, 300):
            raise RuntimeError("the stack did not start")
        text = script_log.read_text()
        names = re.search(r"started ([\w ]+) \(", text).group(1).split()
        pids = dict(zip(names, (int(p) for p in re.search(r"PIDs ([\d ]+);", text).group(1).split())))
        if not (client.wait_for_server(timeout_sec=60) and reset.wait_for_service(timeout_sec=30)
                and vo_reset.wait_for_service(timeout_sec=30)):
            raise RuntimeError("open_mechanism, mock_hardware/reset or visual_odometry/reset not found")
        kind = "drawer" if "drawer" in args.mechanism else "door"
        t0 = time.monotonic()
        next_sample = t0

        def sample():
            row = {"t_s": round(time.monotonic() - t0, 1)}
            row.update({n: rss_mib(p) for n, p in pids.items()})
            samples.append(row)
        while time.monotonic() - t0 < args.minutes * 60:
            if time.monotonic() >= next_sample:
                sample()
                next_sample += args.sample_s
            dead = [n for n, p in pids.items() if rss_mib(p) is None]
            if dead:
                problems.append(f"{dead} died")
                break
            c0 = time.monotonic()
            r = call(node, reset, ResetSimulation.Request(mechanisms=[args.mechanism]))
            v = call(node, vo_reset, Trigger.Request())
            if not (r and r.success and v and v.success):
                problems.append(f"cycle {len(cycles)}: reset failed: {r} {v}")
                break
            spin_until(node, lambda: False, 0.5)
            goal = OpenMechanism.Goal(hook_orientation=HOOK[kind], start_hooked=True)
            if kind == "drawer":
                goal.goal_distance = args.goal_distance
            else:
                goal.goal_angle = args.goal_angle_deg * 3.141592653589793 / 180.0
            f = client.send_goal_async(goal)
            if not spin_until(node, f.done, 30) or not f.result().accepted:
                problems.append(f"cycle {len(cycles)}: goal not accepted")
                break
            res = f.result().get_result_async()
            if not spin_until(node, res.done, 300):
                problems.append(f"cycle {len(cycles)}: no result in 300 s")
                break
            rr = res.result().result
            cycles.append({"cycle": len(cycles), "wall_s": round(time.monotonic() - c0, 2), "success": rr.success,
                           "stop_reason": rr.stop_reason, "opening": round(rr.final_opening, 4),
                           "message": rr.message})
            print(f"cycle {len(cycles)}: success {rr.success} stop {rr.stop_reason} opening {rr.final_opening:.3f} "
                  f"in {cycles[-1]['wall_s']:.1f} s", flush=True)
        sample()
    finally:
        stack.send_signal(signal.SIGTERM)
        try:
            stack.wait(timeout=60)
        except subprocess.TimeoutExpired:
            stack.kill()
        node.destroy_node()
        rclpy.shutdown()
        if cycles:
            with open(out / "cycles.csv", "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(cycles[0]))
                w.writeheader()
                w.writerows(cycles)
        if samples:
            with open(out / "rss.csv", "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(samples[0]))
                w.writeheader()
                w.writerows(samples)
    ok = sum(c["success"] for c in cycles)
    print(f"soak: {len(cycles)} cycles in {args.minutes:.0f} min, {ok} succeeded; {len(samples)} RSS samples")
    if cycles and ok < args.min_success * len(cycles):
        problems.append(f"{ok} of {len(cycles)} cycles succeeded (< --min-success {args.min_success})")
    q = max(1, len(samples) // 4)
    for n in NODES:
        vals = [s[n] for s in samples if s.get(n) is not None]
        if len(vals) < 2:
            continue
        growth = sum(vals[-q:]) / len(vals[-q:]) - sum(vals[:q]) / len(vals[:q])
        print(f"  {n:<22} RSS {vals[0]:7.1f} -> {vals[-1]:7.1f} MiB, growth (last quarter - first) {growth:+6.1f} MiB")
        if growth > args.max_growth_mib:
            problems.append(f"{n} RSS grew {growth:.1f} MiB")
    hw_log = out / "logs" / "mock_hardware.log"
    missed = [int(m) for m in re.findall(r"(\d+) missed deadlines", hw_log.read_text())] if hw_log.exists() else []
    if missed:
        h = max(1, len(missed) // 2)
        print(f"  missed deadlines per {len(missed)} timing reports: first half {sum(missed[:h])}, "
              f"second half {sum(missed[h:])}, max in one report {max(missed)}")
    for p in problems:
        print(f"PROBLEM: {p}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
