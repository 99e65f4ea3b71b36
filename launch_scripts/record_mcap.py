#!/usr/bin/env python3
"""Records the ROS 2 topics of a run into an MCAP file that `ros2 bag` (rosbag2's MCAP storage)
and Foxglove open: profile `ros2`, one `ros2msg` schema per message type (the type's .msg text and
its dependencies, as rosbag2 writes them), `cdr` message encoding (the serialized bytes as they
came over DDS, untouched).

    usage: record_mcap.py --out FILE.mcap [--namespace NS] [--duration S] [--topic T ...]

Without --topic it records every topic it discovers under NS (default: all) plus /tf,
/tf_static, /clock and /joint_states (absolute by ROS convention), and keeps discovering for the whole run (a node started later is recorded
from when it appears). The subscriptions are best effort, so that a recording does not slow the
robot (a reliable reader of the 1 kHz lock-step topics that falls behind makes their writers
resend; in lock step that stalled the simulation for 5 s), except for the large, slow messages
(sensor_msgs Image, PointCloud2, CameraInfo: best effort loses their fragments) and a topic whose
publishers offer transient local durability (/tf_static), which are read reliable (transient
local for the latter). Under load a best-effort sample may be missed. Stops after --duration seconds of wall time
(0: on SIGINT or SIGTERM) and writes the summary. Needs the project venv (rclpy, mcap) with
AMENT_PREFIX_PATH set, and runs in the same network namespace as the nodes
(launch_scripts/netns_run.sh).
"""
import argparse
import importlib
import pathlib
import re
import signal
import sys
import time

import rclpy
from mcap.writer import CompressionType, Writer
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
              "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80
LARGE = {"sensor_msgs/msg/Image", "sensor_msgs/msg/PointCloud2", "sensor_msgs/msg/CameraInfo",
         "sensor_msgs/msg/CompressedImage"}
ALWAYS = ("/tf", "/tf_static", "/clock", "/joint_states")


def msg_file(package, name):
    """The installed .msg definition of package/msg/name (rosidl installs it under share/)."""
    import os
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        p = pathlib.Path(prefix) / "share" / package / "msg" / f"{name}.msg"
        if p.exists():
            return p.read_text()
    # The wheels from PyPI install into site-packages' share/ too.
    for base in sys.path:
        p = pathlib.Path(base).parent.parent.parent / "share" / package / "msg" / f"{name}.msg"
        if p.exists():
            return p.read_text()
    raise FileNotFoundError(f"{package}/msg/{name}.msg not found under AMENT_PREFIX_PATH")


def dependencies(package, text):
    """The message types a definition's fields name, as (package, Name)."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[0] or len(line.split()) < 2:
            continue
        if re.match(r"^\S+\s+\S+\s*=", line):  # a constant
            continue
        t = re.sub(r"\[.*\]$", "", line.split()[0])
        t = re.sub(r"<=\d+$", "", t)
        if t in PRIMITIVES:
            continue
        if t == "Header":
            out.append(("std_msgs", "Header"))
        elif "/" in t:
            parts = t.split("/")
            out.append((parts[0], parts[-1]))
        else:
            out.append((package, t))
    return out


def schema_text(type_name):
    """rosbag2's ros2msg schema: the type's definition, then each dependency once after a
    separator line and `MSG: pkg/Name`."""
    package, _, name = type_name.split("/")
    text = msg_file(package, name)
    parts, seen, todo = [text.rstrip("\n")], {(package, name)}, dependencies(package, text)
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        t = msg_file(*dep)
        parts.append(f"{SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{t.rstrip()}")
        todo.extend(dependencies(dep[0], t))
    return "\n".join(parts) + "\n"


def message_class(type_name):
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


class Recorder(Node):
    def __init__(self, writer, namespace, topics):
        super().__init__("epc_recorder")
        self.writer, self.namespace, self.topics = writer, namespace, topics
        self.schemas, self.channels, self.subs, self.counts, self.skipped = {}, {}, {}, {}, {}

    def wanted(self, topic):
        if self.topics:
            return topic in self.topics
        return topic in ALWAYS or not self.namespace or topic.startswith(self.namespace.rstrip("/") + "/")

    def qos_for(self, topic, type_name):
        infos = self.get_publishers_info_by_topic(topic)
        transient = any(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        if transient:
            return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)
        offered_reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        reliable = offered_reliable and type_name in LARGE
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)

    def discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.skipped or not self.wanted(topic):
                continue
            if len(types) > 1:
                # A subscriber may name another type (ros2-client's /clock subscription takes
                # builtin_interfaces/Time): the publishers' type is the one on the wire.
                types = sorted({i.topic_type for i in self.get_publishers_info_by_topic(topic)})
            if len(types) != 1 or "/msg/" not in types[0]:
                if types:
                    self.skipped[topic] = f"types {types}"
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                if type_name not in self.schemas:
                    self.schemas[type_name] = self.writer.register_schema(
                        name=type_name, encoding="ros2msg", data=schema_text(type_name).encode())
            except (ImportError, AttributeError, FileNotFoundError) as e:
                self.skipped[topic] = str(e)
                print(f"[record_mcap] not recording {topic}: {e}", file=sys.stderr)
                continue
            qos = self.qos_for(topic, type_name)
            offered = {"reliability": "reliable" if qos.reliability == ReliabilityPolicy.RELIABLE else "best_effort",
                       "durability": "transient_local" if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile"}
            channel = self.writer.register_channel(topic=topic, message_encoding="cdr",
                                                   schema_id=self.schemas[type_name],
                                                   metadata={"offered_qos_profiles": str(offered)})
            self.channels[topic] = channel
            self.counts[topic] = 0
            self.subs[topic] = self.create_subscription(cls, topic, self.callback(topic), qos, raw=True)

    def callback(self, topic):
        def on(data):
            now = time.time_ns()
            self.writer.add_message(channel_id=self.channels[topic], log_time=now, publish_time=now,
                                    data=bytes(data), sequence=self.counts[topic])
            self.counts[topic] += 1
        return on


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=pathlib.Path)
    ap.add_argument("--namespace", default="", help="record the topics under this namespace (and /tf, /tf_static, /clock, /joint_states)")
    ap.add_argument("--duration", type=float, default=0.0, help="wall seconds; 0 = until SIGINT/SIGTERM")
    ap.add_argument("--topic", action="append", default=[], help="record only these topics (repeatable)")
    args = ap.parse_args()
    stop = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "wb") as f:
        writer = Writer(f, compression=CompressionType.ZSTD if _has_zstd() else CompressionType.NONE)
        writer.start(profile="ros2", library="epc record_mcap.py")
        node = Recorder(writer, args.namespace, set(args.topic))
        start = time.monotonic()
        next_discovery = start
        while not stop and (args.duration <= 0 or time.monotonic() - start < args.duration):
            if time.monotonic() >= next_discovery:
                node.discover()
                next_discovery = time.monotonic() + 0.5
            try:
                rclpy.spin_once(node, timeout_sec=0.05)
            except ExternalShutdownException:
                break
        writer.finish()
        counts = dict(node.counts)
        node.destroy_node()
    rclpy.shutdown()
    total = sum(counts.values())
    print(f"[record_mcap] wrote {total} messages on {len(counts)} topics to {args.out}")
    for t in sorted(counts):
        print(f"  {t}: {counts[t]}")
    return 0


def _has_zstd():
    try:
        import zstandard  # noqa: F401
        return True
    except ImportError:
        return False


if __name__ == "__main__":
    sys.exit(main())
