"""Seeded message fuzzing for rclpy (issue 11, section 2): messages, service requests and action
goals of any ROS 2 type built from its own field list (`get_fields_and_field_types()`), with the
cases the issue names: random values, extremes (NaN, +-Inf, +-1e308, denormals, integer limits),
empty and oversized arrays, wrong frame ids, stamps in the past and the future. Duplicated and
out-of-order messages are the caller's (it publishes the same or two descending stamps).

Every case is reproducible from (seed, interface, case index): `case_rng(seed, name, i)`.
"""
import array
import hashlib
import importlib
import math
import random
import re

# What a float field gets in the "extreme" strategy.
EXTREME_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0, 1e9, -1e9)
FRAMES = ("", "odom", "base_link", "world", "map", "torso_link", "ft_sensor_link", "hook_tip", "no such frame",
          "odom ", "/odom", "x" * 300)
STRINGS = ("", "arm_j0", "arm_j9", "torso_lift_joint", "hinge", "rgb8", "mono8", "32FC1", "garbage", "\u00e9\u00e8",
           "x" * 1000)
STRATEGIES = ("random", "extreme", "empty", "oversized", "frame", "stamp_past", "stamp_future")
INT_RANGES = {
    "int8": (-2 ** 7, 2 ** 7 - 1), "uint8": (0, 2 ** 8 - 1), "char": (0, 255), "byte": (0, 255), "octet": (0, 255),
    "int16": (-2 ** 15, 2 ** 15 - 1), "uint16": (0, 2 ** 16 - 1),
    "int32": (-2 ** 31, 2 ** 31 - 1), "uint32": (0, 2 ** 32 - 1),
    "int64": (-2 ** 63, 2 ** 63 - 1), "uint64": (0, 2 ** 64 - 1),
}
FLOAT32_MAX = 3.4028234663852886e38
ARRAY_TYPECODES = {"double": "d", "float": "f", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H",
                   "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q"}


def case_rng(seed, name, i):
    """The random generator of case `i` of interface `name` under `seed`."""
    digest = hashlib.sha256(f"{seed}/{name}/{i}".encode()).digest()
    return random.Random(int.from_bytes(digest[:8], "little"))


def message_class(type_name):
    """`std_msgs/Header` or `std_msgs/msg/Header` -> the Python class."""
    parts = type_name.split("/")
    package, name = parts[0], parts[-1]
    if not (len(parts) == 3 and parts[1] == "action"):
        cls = getattr(importlib.import_module(f"{package}.msg"), name, None)
        if cls is not None:
            return cls
    # An action's part: MoveBase_Feedback (MoveBase.Feedback), MoveBase_FeedbackMessage (.Impl).
    action, _, part = name.partition("_")
    a = getattr(importlib.import_module(f"{package}.action"), action)
    return getattr(a, part, None) or getattr(a.Impl, part)


_SEQ = re.compile(r"^sequence<(.+?)(?:, (\d+))?>$")
_ARR = re.compile(r"^(.+)\[(\d+)\]$")
_STR = re.compile(r"^w?string(?:<=(\d+))?$")


class Fuzzer:
    def __init__(self, rng, strategy):
        self.rng, self.strategy = rng, strategy

    def scalar(self, t, field):
        r, s = self.rng, self.strategy
        if t == "boolean":
            return r.random() < 0.5
        if t in ("double", "float"):
            lim = FLOAT32_MAX if t == "float" else 1e308
            if s == "extreme" or r.random() < 0.1:
                v = r.choice(EXTREME_FLOATS)
                return v if math.isnan(v) or math.isinf(v) or abs(v) <= lim else math.copysign(lim, v)
            return r.choice((r.gauss(0.0, 1.0), r.uniform(-1e3, 1e3), r.uniform(-10.0, 10.0), 0.0))
        if t in INT_RANGES:
            lo, hi = INT_RANGES[t]
            if s == "extreme" or r.random() < 0.1:
                return r.choice((lo, hi, 0))
            return r.randint(max(lo, -1000), min(hi, 1000))
        m = _STR.match(t)
        if m:
            bound = int(m.group(1)) if m.group(1) else None
            if field == "frame_id" or (s == "frame" and "frame" in field):
                v = r.choice(FRAMES)
            else:
                v = r.choice(STRINGS)
            return v[:bound] if bound is not None else v
        return self.message(message_class(t))

    def length(self, bound=None):
        r, s = self.rng, self.strategy
        if s == "empty":
            n = 0
        elif s == "oversized":
            n = r.choice((1000, 100_000))
        else:
            n = r.choice((0, 1, 2, 3, 7, 8, 9, 20))
        return min(n, bound) if bound is not None else n

    def value(self, t, field):
        m = _SEQ.match(t)
        if m:
            inner, bound = m.group(1), int(m.group(2)) if m.group(2) else None
            return self.sequence(inner, self.length(bound), field)
        m = _ARR.match(t)
        if m:
            return self.sequence(m.group(1), int(m.group(2)), field)
        return self.scalar(t, field)

    def sequence(self, inner, n, field):
        if inner in ("uint8", "octet", "byte", "char") and n > 20:
            return self.rng.randbytes(n)
        if inner in ARRAY_TYPECODES and n > 20:
            v = self.scalar(inner, field)
            return array.array(ARRAY_TYPECODES[inner], [v] * n)
        items = [self.scalar(inner, field) for _ in range(n)]
        if inner in ("uint8", "octet", "byte"):
            return bytes(items)
        return items

    def message(self, cls):
        msg = cls()
        for field, t in cls.get_fields_and_field_types().items():
            if t == "builtin_interfaces/Time" and field == "stamp" and self.strategy in ("stamp_past", "stamp_future"):
                stamp = message_class(t)()
                stamp.sec = 0 if self.strategy == "stamp_past" else 2 ** 31 - 1
                stamp.nanosec = 0 if self.strategy == "stamp_past" else 999_999_999
                setattr(msg, field, stamp)
                continue
            v = self.value(t, field)
            try:
                setattr(msg, field, v)
            except (AssertionError, TypeError, ValueError):
                pass  # a value the Python type refuses cannot go on the wire either: keep the default
        return msg


def fuzz_message(cls, seed, name, i):
    """Case `i` of `cls` for interface `name`: (strategy, message)."""
    rng = case_rng(seed, name, i)
    strategy = STRATEGIES[i % len(STRATEGIES)]
    return strategy, Fuzzer(rng, strategy).message(cls)
