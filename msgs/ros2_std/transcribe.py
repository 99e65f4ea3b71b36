#!/usr/bin/env python3
"""Transcribes standard ROS 2 interface definitions from an rclpy venv into this directory,
field for field with comments dropped, so the Rust crate can generate them without a ROS install.
    python msgs/ros2_std/transcribe.py pkg/msg/Name pkg/srv/Name ...
tests/python/test_interfaces.py checks every file here against the venv's definitions."""
import os
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent


def strip(text):
    out = []
    for line in text.splitlines():
        if line.strip() == "---":
            out.append("---")
            continue
        quote, cut = None, len(line)
        for i, c in enumerate(line):
            if quote is None and c in "\"'":
                quote = c
            elif quote == c:
                quote = None
            elif quote is None and c == "#":
                cut = i
                break
        line = line[:cut].rstrip()
        if line.strip():
            out.append(" ".join(line.split()))
    return "\n".join(out) + "\n"


def main(argv):
    venv = pathlib.Path(os.environ.get("VIRTUAL_ENV") or HERE.parents[1] / ".venv")
    for item in argv[1:]:
        package, kind, name = item.split("/")
        src = venv / "share" / package / kind / f"{name}.{kind}"
        dst = HERE / package / kind / f"{name}.{kind}"
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_text(strip(src.read_text()))
        print(f"{item} -> {dst.relative_to(HERE)}")


if __name__ == "__main__":
    main(sys.argv)
