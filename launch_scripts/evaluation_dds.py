#!/usr/bin/env python3
"""The paper's evaluation (sec. IX) over DDS: every mechanism x target position, each trial a
fresh stack of all seven nodes on simulated time (launch_scripts/start_all.sh, the base moving,
mock_hardware standing ~1 m back: EPC_START_BACK_M), the simulated user's click on the handle's
pixel (Gaussian pixel noise, seeded) through click_ui's ~/pixel_to_point, and one open_mechanism
goal with start_hooked = false (cep_controller's approach_target = the target). Prints the
successes and the openings per mechanism (mean, std) and writes table.md and trials.csv. Run it
inside the loopback-only network namespace, with the venv (what `evaluation --dds` does):

    launch_scripts/netns_run.sh env AMENT_PREFIX_PATH=.venv .venv/bin/python \\
        launch_scripts/evaluation_dds.py [--out DIR] [--targets 1,2,3,4] [--seed N] [--drop-percent P] [MECHANISM ...]

MECHANISM: names in urdf/mechanisms (default: the paper's ten). Unlike the in-process run, the
start pose has no random error (mock_hardware's start is the hooked start moved back).
--drop-percent P: P % of every UDP datagram in the namespace dropped on arrival for the whole run
(launch_scripts/netfault.py; the evaluation's own rclpy node is behind the same lossy loopback).
"""
import argparse
import math
import os
import pathlib
import random
import re
import shutil
import signal
import statistics
import subprocess
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node
from sensor_msgs.msg import JointState

from epc_msgs.action import OpenMechanism

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from open_mechanism import click  # noqa: E402
import netfault  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
STOPS = {v: k[5:] for k, v in vars(OpenMechanism.Result).items() if k.startswith("STOP_")}


def hook_of(name):
    text = (REPO / "urdf" / "mechanisms" / f"{name}.urdf").read_text()
    m = re.search(r'<epc_mechanism[^>]* hook="([a-z]+)"', text)
    paper = re.search(r'<epc_mechanism[^>]* paper_name="([^"]*)"', text)
    return (m.group(1) if m else "left"), (paper.group(1) if paper else name)


def trial(name, target, seed, out, sigma_px, timeout):
    hook, paper = hook_of(name)
    logs = out / "logs" / f"{name}_t{target}"
    shutil.rmtree(logs, ignore_errors=True)  # "ready:" must come from this trial's nodes
    env = dict(os.environ, EPC_START_BACK_M="0.45", EPC_APPROACH_TARGET=str(target), EPC_LOG_DIR=str(logs),
               EPC_IN_NETNS="1")
    stack = subprocess.Popen(["bash", str(REPO / "launch_scripts" / "start_all.sh"), name], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=False)
    started = time.monotonic()
    node = Node(f"evaluation_{name}_{target}")
    truth = []
    node.create_subscription(JointState, "ground_truth/mechanism", truth.append, 10)
    client = ActionClient(node, OpenMechanism, "open_mechanism")
    row = dict(name=name, paper=paper, hook=hook, target=target, success=False, reported=False, stop="", message="",
               opening=0.0, wall_s=0.0)
    try:
        # This process's DDS participant still knows the previous trial's (stopped) nodes for a
        # while: wait for this stack's cep_controller and click_ui to say they are ready.
        ready = [logs / "cep_controller.log", logs / "click_ui.log"]
        while not all(p.exists() and "ready:" in p.read_text(errors="replace") for p in ready):
            if time.monotonic() - started > 120.0 or stack.poll() is not None:
                row["message"] = "the stack did not come up (see its logs)"
                return row
            time.sleep(0.2)
        if not client.wait_for_server(timeout_sec=60.0):
            row["message"] = "no open_mechanism server"
            return row
        point = click(node, 60.0, sigma_px, random.Random(seed * 1000 + target * 7 + len(name)))
        goal = OpenMechanism.Goal(handle=point, start_hooked=False,
                                  hook_orientation=OpenMechanism.Goal.HOOK_LEFT if hook == "left" else OpenMechanism.Goal.HOOK_UP)
        handle = None
        for _ in range(3):  # a goal sent to the previous stack's server gets no answer: resend
            fut = client.send_goal_async(goal)
            rclpy.spin_until_future_complete(node, fut, timeout_sec=20.0)
            handle = fut.result()
            if handle is not None:
                break
        if handle is None or not handle.accepted:
            row["message"] = "goal refused" if handle is not None else "no answer to the goal"
            return row
        res = handle.get_result_async()
        rclpy.spin_until_future_complete(node, res, timeout_sec=timeout)
        if not res.done():
            row["message"] = f"no result within {timeout} s"
            return row
        r = res.result().result
        rclpy.spin_once(node, timeout_sec=0.2)
        opened = truth[-1].position[0] if truth and truth[-1].position else 0.0
        kind_rotary = "door" in name or "Door" in paper
        # success: the paper's criteria on the true opening; reported: the action's own verdict.
        row.update(stop=STOPS.get(r.stop_reason, str(r.stop_reason)), message=r.message, opening=opened, reported=r.success,
                   success=opened > (math.radians(60.0) if kind_rotary else 0.30), rotary=kind_rotary)
        return row
    except RuntimeError as e:
        row["message"] = str(e)
        return row
    finally:
        row["wall_s"] = time.monotonic() - started
        node.destroy_node()
        stack.send_signal(signal.SIGTERM)
        try:
            stack.wait(timeout=30)
        except subprocess.TimeoutExpired:
            stack.kill()
            stack.wait()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "out" / "evaluation_dds"))
    ap.add_argument("--targets", default="1,2,3,4")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--click-sigma-px", type=float, default=1.5)
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--drop-percent", type=float, default=0.0)
    ap.add_argument("mechanisms", nargs="*")
    args = ap.parse_args()
    targets = [int(t) for t in args.targets.split(",")]
    if not all(1 <= t <= 4 for t in targets):
        print("--targets: the targets are 1 to 4", file=sys.stderr)
        return 2
    names = args.mechanisms or sorted(p.stem for p in (REPO / "urdf" / "mechanisms").glob("*.urdf"))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.drop_percent > 0.0:
        netfault.set_udp_loss(args.drop_percent)
    rclpy.init()
    rows, started = [], time.monotonic()
    try:
        for name in names:
            for t in targets:
                row = trial(name, t, args.seed, out, args.click_sigma_px, args.timeout)
                rows.append(row)
                print(f"{name} target {t}: {'success' if row['success'] else 'FAILED'} opened "
                      f"{math.degrees(row['opening']) if row.get('rotary') else row['opening']:.2f} "
                      f"{'deg' if row.get('rotary') else 'm'} ({row['stop']}: {row['message'][:120]}) in {row['wall_s']:.0f} s",
                      flush=True)
    finally:
        rclpy.shutdown()
        lost = netfault.dropped() if args.drop_percent > 0.0 else 0
        if args.drop_percent > 0.0:
            netfault.clear()
    wall = time.monotonic() - started
    md = ["| mechanism | hook | opened: mean (std) | success |", "|---|---|---|---|"]
    for name in names:
        rs = [r for r in rows if r["name"] == name]
        vals = [math.degrees(r["opening"]) if r.get("rotary") else r["opening"] for r in rs]
        unit = "deg" if rs and rs[0].get("rotary") else "m"
        mean = statistics.fmean(vals) if vals else 0.0
        std = statistics.pstdev(vals) if len(vals) > 1 else 0.0
        md.append(f"| {rs[0]['paper']} | {rs[0]['hook']} | {mean:.2f} {unit} ({std:.2f}) | "
                  f"{sum(r['success'] for r in rs)}/{len(rs)} |")
    ok = sum(r["success"] for r in rows)
    md.append("")
    md.append(f"**Over DDS, base moving: {ok}/{len(rows)}** past the paper's criteria (60 deg, 0.30 m); "
              f"{len(rows)} trials in {wall:.0f} s of wall time, seed {args.seed}, click sigma {args.click_sigma_px} px"
              + (f", {args.drop_percent} % of UDP datagrams dropped ({lost} in all)." if args.drop_percent > 0.0 else "."))
    for hook in ("left", "up"):
        rs = [r for r in rows if r["hook"] == hook]
        if rs:
            missed = sum(r["success"] and not r["reported"] for r in rs)
            claims = sum(r["reported"] and not r["success"] for r in rs)
            md.append(f"- The action's own `success` against the truth, hook {hook}: {len(rs) - missed - claims}/{len(rs)} "
                      f"agree ({missed} open but reported failed, {claims} reported open but not).")
    for r in rows:
        if not r["success"]:
            md.append(f"- failed: {r['name']} target {r['target']}: {r['stop']}: {r['message']}")
    (out / "table.md").write_text("\n".join(md) + "\n")
    with open(out / "trials.csv", "w") as f:
        f.write("name,paper_name,hook,target,success,reported_success,stop,opening,wall_s,message\n")
        for r in rows:
            f.write(f"{r['name']},{r['paper']},{r['hook']},{r['target']},{r['success']},{r['reported']},{r['stop']},{r['opening']:.4f},"
                    f"{r['wall_s']:.1f},\"{r['message'].replace(chr(34), chr(39))}\"\n")
    print("\n".join(md))
    print(f"wrote {out}/table.md and trials.csv")
    return 0 if ok == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
