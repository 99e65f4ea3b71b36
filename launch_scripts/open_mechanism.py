#!/usr/bin/env python3
"""Sends one OpenMechanism goal (start hooked) to cep_controller and prints its feedback (1 Hz)
and result. Exit code 0 when a result arrived (with --require-success: only when it says
success), 1 otherwise, 2 when no server answers.

    usage: open_mechanism.py [--hook up|left] [--goal-angle-deg A] [--goal-distance-m D]
                             [--timeout S] [--namespace NS] [--require-success]
"""
import argparse
import math
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node

from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from epc_msgs.action import OpenMechanism
from epc_msgs.msg import MechanismKinematics

STOPS = {v: k[5:] for k, v in vars(OpenMechanism.Result).items() if k.startswith("STOP_")}
KINDS = {MechanismKinematics.KIND_UNKNOWN: "unknown", MechanismKinematics.KIND_ROTARY: "rotary",
         MechanismKinematics.KIND_PRISMATIC: "prismatic"}


def opening_text(kind, value):
    return f"{math.degrees(value):.1f} deg" if kind == MechanismKinematics.KIND_ROTARY else f"{value:.3f} m"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hook", choices=["up", "left"], default="left")
    ap.add_argument("--goal-angle-deg", type=float, default=0.0)
    ap.add_argument("--goal-distance-m", type=float, default=0.0)
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--namespace", default="/")
    ap.add_argument("--require-success", action="store_true")
    args = ap.parse_args()
    rclpy.init()
    node = Node("open_mechanism_client", namespace=args.namespace)
    client = ActionClient(node, OpenMechanism, "open_mechanism")
    # The simulation's ground truth, when there is one (mock_hardware), to print beside the estimate.
    truth = []
    node.create_subscription(JointState, "ground_truth/mechanism", truth.append, 10)
    base = []
    node.create_subscription(Odometry, "ground_truth/odom", lambda m: base.append((m.pose.pose.position.x, m.pose.pose.position.y)), 10)
    if not client.wait_for_server(timeout_sec=30.0):
        print("no open_mechanism action server", file=sys.stderr)
        return 2
    goal = OpenMechanism.Goal(hook_orientation=OpenMechanism.Goal.HOOK_LEFT if args.hook == "left" else OpenMechanism.Goal.HOOK_UP,
                              goal_angle=math.radians(args.goal_angle_deg), goal_distance=args.goal_distance_m,
                              start_hooked=True)
    last = [0.0]

    def on_feedback(f):
        fb = f.feedback
        if time.monotonic() - last[0] >= 1.0:
            last[0] = time.monotonic()
            print(f"  pulling: opened {opening_text(fb.estimate.kind, fb.opening)} ({KINDS[fb.estimate.kind]}), "
                  f"|F| {fb.force_magnitude:.1f} N, F_th {fb.force_threshold:.1f} N", flush=True)

    fut = client.send_goal_async(goal, feedback_callback=on_feedback)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=30.0)
    handle = fut.result()
    if handle is None or not handle.accepted:
        print("goal rejected", file=sys.stderr)
        return 1
    res_fut = handle.get_result_async()
    rclpy.spin_until_future_complete(node, res_fut, timeout_sec=args.timeout)
    if not res_fut.done():
        print(f"no result within {args.timeout} s", file=sys.stderr)
        return 1
    r = res_fut.result().result
    k = r.final_kinematics
    print(f"result: success={r.success} stop={STOPS.get(r.stop_reason, r.stop_reason)} "
          f"opened {opening_text(k.kind, r.final_opening)}; estimate {KINDS[k.kind]}"
          + (f", radius {k.radius:.3f} m, centre ({k.rotation_center.x:.3f}, {k.rotation_center.y:.3f}) m in {k.header.frame_id}"
             if k.kind == MechanismKinematics.KIND_ROTARY else "")
          + f"; {r.message}")
    rclpy.spin_once(node, timeout_sec=0.2)
    if truth and truth[-1].position:
        t = truth[-1]
        value = f"{math.degrees(t.position[0]):.1f} deg" if k.kind == MechanismKinematics.KIND_ROTARY else f"{t.position[0]:.3f} m"
        moved = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(base, base[1:]))
        print(f"simulation ground truth: {t.name[0] if t.name else 'mechanism'} opened {value}; the base travelled {moved:.2f} m")
    node.destroy_node()
    rclpy.shutdown()
    return 0 if (r.success or not args.require_success) else 1


if __name__ == "__main__":
    sys.exit(main())
