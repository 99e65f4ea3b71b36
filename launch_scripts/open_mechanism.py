#!/usr/bin/env python3
"""Sends one OpenMechanism goal to cep_controller and prints its feedback (1 Hz) and result.
Start hooked (default), or with --click as the paper's user does (sec. II-A): the simulated user
clicks the true handle's pixel in the front camera image (mock_hardware's ground_truth/handle
projected through /tf, /tf_static and camera_info), click_ui's ~/pixel_to_point turns it into a
laser point in base_link, and the goal (start_hooked = false) carries that point: cep_controller
approaches, hooks and pulls. Exit code 0 when a result arrived (with --require-success: only
when it says success), 1 otherwise, 2 when no server answers.

    usage: open_mechanism.py [--hook up|left] [--click] [--goal-angle-deg A] [--goal-distance-m D]
                             [--timeout S] [--namespace NS] [--require-success]
"""
import argparse
import math
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node

from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, JointState
from tf2_msgs.msg import TFMessage

from epc_msgs.action import OpenMechanism
from epc_msgs.msg import MechanismKinematics
from epc_msgs.srv import PixelToPoint


STOPS = {v: k[5:] for k, v in vars(OpenMechanism.Result).items() if k.startswith("STOP_")}
KINDS = {MechanismKinematics.KIND_UNKNOWN: "unknown", MechanismKinematics.KIND_ROTARY: "rotary",
         MechanismKinematics.KIND_PRISMATIC: "prismatic"}


def opening_text(kind, value):
    return f"{math.degrees(value):.1f} deg" if kind == MechanismKinematics.KIND_ROTARY else f"{value:.3f} m"


def matrix(q, t):
    """A 4x4 transform from a quaternion and a translation."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), t.x],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w), t.y],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y), t.z],
            [0.0, 0.0, 0.0, 1.0]]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def inverse(m):
    r = [[m[j][i] for j in range(3)] for i in range(3)]
    t = [-sum(r[i][k] * m[k][3] for k in range(3)) for i in range(3)]
    return [r[0] + [t[0]], r[1] + [t[1]], r[2] + [t[2]], [0.0, 0.0, 0.0, 1.0]]


def apply(m, p):
    return [sum(m[i][k] * p[k] for k in range(3)) + m[i][3] for i in range(3)]


def click(node, timeout, sigma_px=0.0, rng=None):
    """The simulated user's click on the true handle, through click_ui: a PointStamped (base_link).
    With sigma_px > 0 the click misses the handle's pixel by Gaussian noise of that sigma per axis
    (drawn from rng, a random.Random)."""
    infos, handle, odom, tf, tf_static = [], [], [], [], []
    node.create_subscription(CameraInfo, "front_camera/camera_info", infos.append, 10)
    node.create_subscription(PointStamped, "ground_truth/handle", handle.append, 10)
    node.create_subscription(Odometry, "ground_truth/odom", odom.append, 10)
    node.create_subscription(TFMessage, "/tf", tf.append, 100)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(TFMessage, "/tf_static", tf_static.append, latched)
    service = node.create_client(PixelToPoint, "click_ui/pixel_to_point")
    # The camera's chain: base_link -> torso_link is on /tf (the torso moves), the rest on /tf_static.
    chain = [("base_link", "torso_link"), ("torso_link", "front_camera_link"), ("front_camera_link", "front_camera_optical_frame")]
    edges = {}

    def take_edges():
        for m in tf_static + tf:
            for t in m.transforms:
                edges[(t.header.frame_id, t.child_frame_id)] = matrix(t.transform.rotation, t.transform.translation)
        tf.clear()

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        take_edges()
        if infos and handle and odom and all(e in edges for e in chain):
            break
    if not (infos and handle and odom):
        raise RuntimeError("no camera_info, ground_truth/handle or ground_truth/odom yet: is mock_hardware running with its sensors?")
    missing = [f"{a} -> {b}" for a, b in chain if (a, b) not in edges]
    if missing:
        raise RuntimeError(f"no transform {', '.join(missing)} on /tf or /tf_static within {timeout:.0f} s")
    base_from_optical = mul(mul(edges[("base_link", "torso_link")], edges[("torso_link", "front_camera_link")]),
                            edges[("front_camera_link", "front_camera_optical_frame")])
    o, h = odom[-1].pose.pose, handle[-1].point
    in_base = apply(inverse(matrix(o.orientation, o.position)), [h.x, h.y, h.z])
    x, y, z = apply(inverse(base_from_optical), in_base)
    k = infos[-1].k
    du, dv = (rng.gauss(0.0, sigma_px), rng.gauss(0.0, sigma_px)) if sigma_px > 0 and rng else (0.0, 0.0)
    u, v = round(k[0] * x / z + k[2] + du), round(k[4] * y / z + k[5] + dv)
    if not service.wait_for_service(timeout_sec=timeout):
        raise RuntimeError("no click_ui/pixel_to_point service: is click_ui running?")
    # click_ui answers once it has a cloud: the laser's first sweep takes a few seconds.
    while True:
        fut = service.call_async(PixelToPoint.Request(u=float(u), v=float(v), publish=True))
        rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
        r = fut.result()
        if r is not None and r.success:
            break
        if time.monotonic() > deadline:
            raise RuntimeError(f"click_ui could not pick pixel ({u}, {v}): {r.message if r else 'no answer'}")
        time.sleep(0.5)
    p = r.point.point
    print(f"click on pixel ({u}, {v}) -> handle ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) m in {r.point.header.frame_id}, "
          f"{math.hypot(p.x, p.y):.2f} m from the robot (the true handle: {in_base[0]:.3f}, {in_base[1]:.3f}, "
          f"{in_base[2]:.3f})", flush=True)
    return r.point


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hook", choices=["up", "left"], default="left")
    ap.add_argument("--goal-angle-deg", type=float, default=0.0)
    ap.add_argument("--goal-distance-m", type=float, default=0.0)
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--namespace", default="/")
    ap.add_argument("--require-success", action="store_true")
    ap.add_argument("--click", action="store_true", help="start from a click on the handle (approach, hook, pull)")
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
                              start_hooked=not args.click)
    if args.click:
        try:
            goal.handle = click(node, 60.0)
        except RuntimeError as e:
            print(e, file=sys.stderr)
            return 1
    last = [0.0]

    def on_feedback(f):
        fb = f.feedback
        if time.monotonic() - last[0] >= 1.0:
            last[0] = time.monotonic()
            if fb.phase == OpenMechanism.Feedback.PHASE_APPROACH:
                print("  approach: driving up (base_controller/move_to), lifting the torso", flush=True)
                return
            if fb.phase == OpenMechanism.Feedback.PHASE_HOOK:
                print(f"  hooking: |F| {fb.force_magnitude:.1f} N", flush=True)
                return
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
