"""The transcribed standard interfaces (msgs/ros2_std) match the definitions rclpy installs,
field for field; and epc_msgs built for Python has the constants the Rust side uses."""
import os
import pathlib
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "msgs" / "ros2_std"))
from transcribe import strip  # noqa: E402

STD = REPO / "msgs" / "ros2_std"
SHARE = pathlib.Path(os.environ.get("VIRTUAL_ENV", REPO / ".venv")) / "share"
FILES = sorted(p for p in STD.glob("*/*/*") if p.suffix in (".msg", ".srv", ".action") and p.parts[-3] != "tf2_msgs")


def test_there_are_transcribed_interfaces():
    assert len(FILES) > 50


@pytest.mark.parametrize("path", FILES, ids=lambda p: "/".join(p.parts[-3:]))
def test_transcription_matches_installed_definition(path):
    package, kind, name = path.parts[-3:]
    installed = SHARE / package / kind / name
    assert installed.exists(), f"{installed} not installed"
    assert path.read_text() == strip(installed.read_text())


def test_epc_msgs_constants_in_python():
    from epc_msgs.action import OpenMechanism
    from epc_msgs.msg import MechanismKinematics
    assert MechanismKinematics.KIND_ROTARY == 1 and MechanismKinematics.KIND_PRISMATIC == 2
    assert OpenMechanism.Result.STOP_HOOK_SLIPPED == 2
    assert OpenMechanism.Feedback.PHASE_PULL == 2
