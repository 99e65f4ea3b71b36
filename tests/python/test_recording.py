"""Recordings (launch_scripts/record_mcap.py): a run of mock_hardware and arm_impedance standing
in front of a drawer is recorded into an MCAP file (profile ros2, ros2msg schemas, cdr messages),
which the `mcap` and `mcap-ros2-support` packages open and decode channel by channel: every
channel decodes, and the arm's state, the joint states, the F/T sensor, the laser cloud, the front
camera and /tf_static are there with the values the nodes published."""
import subprocess
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import REPO, spin_until


def test_a_run_is_recorded_to_mcap_and_every_channel_decodes(node, spawn, ns, tmp_path):
    hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "mechanism:=drawer_1",
               "-p", "start_back_m:=0.5", "-p", "tilt_laser_sweep_s:=1.0")
    spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    out = tmp_path / "run.mcap"
    rec = subprocess.run([sys.executable, str(REPO / "launch_scripts" / "record_mcap.py"), "--out", str(out),
                          "--namespace", ns, "--duration", "6"], capture_output=True, text=True, timeout=60)
    assert rec.returncode == 0, rec.stderr[-2000:] + hw.text()[-2000:]
    print(rec.stdout)
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
        assert all(c.message_encoding == "cdr" for c in summary.channels.values())
        counts, last = {}, {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            last[channel.topic] = decoded
    channels = {c.topic for c in summary.channels.values()}
    # Every channel with messages decoded them (iter_decoded_messages raises on a bad one).
    assert set(counts) <= channels
    for t in ("arm/state", "ft/wrench", "tilt_laser/points", "front_camera/image_raw", "front_camera/camera_info",
              "ground_truth/handle"):
        assert counts.get(f"{ns}/{t}", 0) > 0, (t, counts)
    for t in ("/tf_static", "/tf", "/joint_states", "/clock"):
        assert counts.get(t, 0) >= 1, (t, counts)
    assert counts[f"{ns}/arm/state"] > 100, counts
    cloud = last[f"{ns}/tilt_laser/points"]
    assert cloud.header.frame_id == "base_link" and cloud.width > 1000 and cloud.point_step == 12
    image = last[f"{ns}/front_camera/image_raw"]
    assert (image.encoding, image.width, image.height) == ("rgb8", 320, 240)
    static = {(t.header.frame_id, t.child_frame_id) for t in last["/tf_static"].transforms}
    assert ("torso_link", "front_camera_link") in static
    state = last[f"{ns}/arm/state"]
    assert len(state.position) == 7
