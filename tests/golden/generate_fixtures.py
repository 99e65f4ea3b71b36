#!/usr/bin/env python3
"""Writes the golden CDR fixtures: for every message type the project generates in Rust
(msgs/msg, srv, action and msgs/ros2_std), an instance with deterministic, non-trivial values is
serialized by rclpy (`rclpy.serialization.serialize_message`, i.e. rosidl typesupport + Fast CDR)
to `fixtures/<pkg>__<kind>__<Name>.cdr`, and its values, as rclpy reads them back, to `.json`.
The Rust golden test decodes each .cdr, compares with the .json and re-encodes byte for byte.

Run inside the project venv (launch_scripts/setup_python.sh) with AMENT_PREFIX_PATH set:
    python tests/golden/generate_fixtures.py                  # every fixture, afresh
    python tests/golden/generate_fixtures.py pkg/kind/Name ... # only those (e.g. a new type)
"""
import array
import importlib
import json
import math
import pathlib
import re
import sys

from rclpy.serialization import deserialize_message, serialize_message

REPO = pathlib.Path(__file__).resolve().parents[2]
OUT = pathlib.Path(__file__).resolve().parent / "fixtures"
# Packages with no rclpy build: their layouts would be covered by the types they compose.
# (tf2_msgs has no PyPI wheel, but launch_scripts/setup_python.sh builds it from msgs/ros2_std.)
NO_PYTHON = set()

INT_RANGES = {
    "int8": (-128, 127), "uint8": (0, 255), "int16": (-32768, 32767), "uint16": (0, 65535),
    "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1), "int64": (-2**63, 2**63 - 1),
    "uint64": (0, 2**64 - 1), "octet": (0, 255), "byte": (0, 255),
}


def interface_types():
    """(package, kind, name) of every interface file the Rust crate generates."""
    dirs = [("epc_msgs", REPO / "msgs")]
    dirs += sorted((p.name, p) for p in (REPO / "msgs" / "ros2_std").iterdir() if p.is_dir())
    for package, d in dirs:
        for kind in ("msg", "srv", "action"):
            for f in sorted((d / kind).glob(f"*.{kind}")):
                yield package, kind, f.stem


def python_classes(package, kind, name):
    """[(ros_part_name, rust_struct_name, class)] for a msg, the two parts of a srv, the three of an action."""
    module = importlib.import_module(f"{package}.{kind}")
    cls = getattr(module, name)
    if kind == "msg":
        return [(name, name, cls)]
    if kind == "srv":
        return [(f"{name}_Request", f"{name}Request", cls.Request), (f"{name}_Response", f"{name}Response", cls.Response)]
    return [(f"{name}_{p}", f"{name}{p}", getattr(cls, p)) for p in ("Goal", "Result", "Feedback")]


class Filler:
    """Deterministic values that exercise signs, ranges, alignment and unicode."""

    def __init__(self):
        self.counter = 0

    def next(self):
        self.counter += 1
        return self.counter

    def scalar(self, t):
        c = self.next()
        if t == "boolean":
            return c % 2 == 1
        if t in ("float", "double"):
            return (-1) ** c * (c * 0.37 + 0.001)
        if t in INT_RANGES:
            lo, hi = INT_RANGES[t]
            # Alternate between values near the ends of the range and small ones.
            v = [hi - c, lo + c, c * 3][c % 3]
            v = lo + (v - lo) % (hi - lo + 1)
            return bytes([v % 256]) if t in ("octet", "byte") else v
        if t == "char":
            return chr(65 + c % 26)
        if t == "string" or t.startswith("string<"):
            return ["", f"s{c}-\u00fc\u00df", f"value {c}"][c % 3]
        raise ValueError(f"unsupported scalar {t}")

    def value(self, t):
        m = re.fullmatch(r"sequence<(.+?)(?:, (\d+))?>", t)
        if m:
            bound = int(m.group(2)) if m.group(2) else 3
            c = self.next()
            # Empty sequences too (every 4th), else 2 or 3 elements within the bound.
            n = 0 if c % 4 == 0 else min(bound, 2 + c % 2)
            return [self.value(m.group(1)) for _ in range(n)]
        m = re.fullmatch(r"(.+)\[(\d+)\]", t)
        if m:
            return [self.value(m.group(1)) for _ in range(int(m.group(2)))]
        if "/" in t:
            package, name = t.split("/")
            return self.message(getattr(importlib.import_module(f"{package}.msg"), name))
        return self.scalar(t)

    def message(self, cls):
        msg = cls()
        for field, t in cls.get_fields_and_field_types().items():
            v = self.value(t)
            if t in ("sequence<uint8>", "sequence<octet>") or re.fullmatch(r"(uint8|octet)\[\d+\]", t):
                v = [x if isinstance(x, int) else x[0] for x in v]
            if t.startswith("octet") or t.startswith("sequence<octet"):
                v = [bytes([x]) for x in v] if isinstance(v, list) else v
            setattr(msg, field, v)
        return msg


def to_plain(value):
    if hasattr(value, "get_fields_and_field_types"):
        return {f: to_plain(getattr(value, f)) for f in value.get_fields_and_field_types()}
    if hasattr(value, "tolist"):
        return to_plain(value.tolist())
    if isinstance(value, (list, tuple, array.array)):
        return [to_plain(v) for v in value]
    if isinstance(value, bytes):
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError("non-finite value in fixture")
    return value


def main(only):
    """All fixtures afresh, or with arguments `pkg/kind/Name ...` only those (the others kept)."""
    OUT.mkdir(parents=True, exist_ok=True)
    if not only:
        for old in OUT.glob("*"):
            old.unlink()
    count = 0
    for package, kind, name in interface_types():
        if package in NO_PYTHON or (only and f"{package}/{kind}/{name}" not in only):
            continue
        for ros_part, rust_name, cls in python_classes(package, kind, name):
            filler = Filler()
            filler.counter = sum(map(ord, ros_part)) % 7
            msg = filler.message(cls)
            data = serialize_message(msg)
            back = deserialize_message(data, cls)
            stem = f"{package}__{kind}__{rust_name}"
            (OUT / f"{stem}.cdr").write_bytes(data)
            (OUT / f"{stem}.json").write_text(json.dumps(to_plain(back), indent=1, ensure_ascii=False) + "\n")
            count += 1
    print(f"wrote {count} fixtures to {OUT}")


if __name__ == "__main__":
    sys.exit(main(set(sys.argv[1:])))
