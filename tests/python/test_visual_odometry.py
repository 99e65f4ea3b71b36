"""visual_odometry over DDS (paper sec. III: the base pose from a floor-facing camera):
(a) with the real mock_hardware (`base_mode:=omni`, its floor camera) and arm_impedance, `odom`
follows `ground_truth/odom` while `cmd_vel` drives the base, and `/tf` carries odom -> base_link;
(b) synthetic bad images (wrong encoding, wrong size, black) are refused or skipped, counted,
logged with the reason, and the pose does not move; (c) `~/reset` returns the pose to the
initial pose parameters; (d) the parameters are listed, described and set through the parameter
services, and a set takes effect; (e) the lock-step cost of the camera images over DDS, measured.

Synthetic images are crops of a fixed random texture at 1 mm per pixel (the camera_info the
test publishes is the floor camera's: 160 x 120 px, fx = fy = 120 px at 0.12 m): moving the crop
by 2 px per image moves the base by 2 mm per image."""
import array
import math
import re
import time

import numpy as np
from geometry_msgs.msg import Twist, Vector3
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from epc_msgs.msg import VisualOdometryStatus as Status

from conftest import repeat_until, spin_until

W, H = 160, 120
OPTICAL = "floor_camera_optical_frame"


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def yaw(pose):
    q = pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class Outputs:
    """What visual_odometry publishes, collected."""

    def __init__(self, node, ns):
        self.odom, self.status, self.tf = [], [], []
        node.create_subscription(Odometry, f"{ns}/odom", self.odom.append, 100)
        node.create_subscription(Status, f"{ns}/visual_odometry/status", self.status.append, 100)
        node.create_subscription(TFMessage, "/tf", self.tf.append, 100)

    def outcomes(self):
        return [s.outcome for s in self.status]


class SyntheticCamera:
    """camera_info and mono8 crops of a random texture, stamped 50 ms apart (20 Hz)."""

    def __init__(self, node, ns):
        rng = np.random.default_rng(3)
        self.texture = np.kron(rng.integers(40, 220, size=(200, 300)), np.ones((2, 2))).astype(np.uint8)
        self.images = node.create_publisher(Image, f"{ns}/floor_camera/image_raw", 10)
        self.infos = node.create_publisher(CameraInfo, f"{ns}/floor_camera/camera_info", 10)
        self.t_ns = 10 * 10**9
        self.x0, self.y0 = 100, 100

    def header(self, msg, dt_ns=50_000_000):
        self.t_ns += dt_ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.t_ns, 10**9)
        msg.header.frame_id = OPTICAL

    def info(self):
        m = CameraInfo(width=W, height=H, distortion_model="plumb_bob", d=[0.0] * 5,
                       k=[120.0, 0.0, 79.5, 0.0, 120.0, 59.5, 0.0, 0.0, 1.0],
                       r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                       p=[120.0, 0.0, 79.5, 0.0, 0.0, 120.0, 59.5, 0.0, 0.0, 0.0, 1.0, 0.0])
        m.header.frame_id = OPTICAL
        return m

    def publish(self, pixels, encoding="mono8", width=W, height=H, step=None, dt_ns=50_000_000):
        m = Image(width=width, height=height, encoding=encoding, step=step or width * (3 if encoding == "rgb8" else 1))
        self.header(m, dt_ns)
        m.data = array.array("B", pixels.tobytes())
        self.infos.publish(self.info())
        self.images.publish(m)

    def good(self, dx_px=0, dt_ns=50_000_000):
        """The next crop, moved `dx_px` to the right of the last, `dt_ns` after the last stamp."""
        self.x0 += dx_px
        self.publish(self.texture[self.y0:self.y0 + H, self.x0:self.x0 + W], dt_ns=dt_ns)

    def bad(self, kind):
        if kind == "rgb8":
            crop = self.texture[self.y0:self.y0 + H, self.x0:self.x0 + W]
            self.publish(np.repeat(crop[:, :, None], 3, axis=2), encoding="rgb8")
        elif kind == "small":
            self.publish(self.texture[:60, :80], width=80, height=60)
        elif kind == "black":
            self.publish(np.zeros((H, W), np.uint8))
        elif kind == "saturated":
            self.publish(np.full((H, W), 255, np.uint8))
        elif kind == "textureless":
            self.publish(np.full((H, W), 128, np.uint8))
        else:
            raise ValueError(kind)


def start_vo(spawn, ns, *params):
    args = ["--ros-args", "-r", f"__ns:={ns}"]
    for p in params:
        args += ["-p", p]
    return spawn("visual_odometry", *args)


def position(o):
    p = o.pose.pose.position
    return p.x, p.y


class Rig:
    """mock_hardware with the omni base and its floor camera, arm_impedance, visual_odometry."""

    def __init__(self, node, spawn, ns, *hw_params):
        self.node = node
        args = ["--ros-args", "-r", f"__ns:={ns}", "-p", "base_mode:=omni", "-p", "report_period_s:=2.0"]
        for p in hw_params:
            args += ["-p", p]
        self.hw = spawn("mock_hardware", *args)
        self.imp = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
        self.truth = []
        node.create_subscription(Odometry, f"{ns}/ground_truth/odom", self.truth.append, 100)
        self.cmd = node.create_publisher(Twist, f"{ns}/cmd_vel", 10)
        assert spin_until(node, lambda: len(self.truth) > 10, 30), self.hw.text()[-2000:]

    def drive(self, vx, vy, wz, sim_seconds):
        """Publish the twist every 20 ms of wall time until `sim_seconds` of sim time passed."""
        t0 = stamp(self.truth[-1])
        msg = Twist(linear=Vector3(x=vx, y=vy), angular=Vector3(z=wz))
        assert repeat_until(self.node, lambda: self.cmd.publish(msg),
                            lambda: stamp(self.truth[-1]) - t0 >= sim_seconds, 90, 0.02)

    def wait(self, sim_seconds):
        t0 = stamp(self.truth[-1])
        assert spin_until(self.node, lambda: stamp(self.truth[-1]) - t0 >= sim_seconds, 90)

    def truth_at(self, t):
        """The true (x, y, yaw) at sim time t, interpolated between the 100 Hz samples."""
        ts = [stamp(m) for m in self.truth]
        i = max(1, min(len(ts) - 1, int(np.searchsorted(ts, t))))
        a, b = self.truth[i - 1], self.truth[i]
        s = 0.0 if ts[i] == ts[i - 1] else (t - ts[i - 1]) / (ts[i] - ts[i - 1])
        (xa, ya), (xb, yb) = position(a), position(b)
        ya_, yb_ = yaw(a.pose.pose), yaw(b.pose.pose)
        return xa + s * (xb - xa), ya + s * (yb - ya), ya_ + s * wrap(yb_ - ya_)


# Stated tolerance of (a), from the core's measured drift (docs/visual_odometry.md: LK flow 1.4 %
# of the distance and 2.5 deg over a 21 m path; here a ~1 m path with a 57 deg turn; measured
# 8.3-8.5 mm and 0.33-0.38 deg): position within 5 mm + 2 % of the distance travelled, heading
# within 1 deg, at every odom stamp against the interpolated ground truth.
POSITION_TOL_M, POSITION_TOL_PER_M, YAW_TOL_DEG = 0.005, 0.02, 1.0


def test_odom_follows_the_ground_truth_while_the_base_drives_and_tf_carries_it(node, spawn, ns):
    rig = Rig(node, spawn, ns)
    out = Outputs(node, ns)
    vo = start_vo(spawn, ns, "use_sim_time:=true")
    assert spin_until(node, lambda: Status.OUTCOME_TRACKED in out.outcomes(), 60), vo.text()[-3000:]
    first = out.odom[0]
    assert (first.header.frame_id, first.child_frame_id) == ("odom", "base_link")
    rig.drive(0.3, 0.0, 0.0, 2.0)
    rig.drive(0.0, -0.2, 0.5, 2.0)
    rig.wait(1.0)
    odom = [o for o in out.odom if stamp(o) >= stamp(first)]
    assert len(odom) > 90, f"{len(odom)} odom messages in 5 s of sim time at 20 Hz"
    distance = sum(math.dist(position(a), position(b)) for a, b in zip(rig.truth, rig.truth[1:]))
    assert distance > 0.8, distance
    worst_pos, worst_yaw = 0.0, 0.0
    for o in odom:
        if stamp(o) > stamp(rig.truth[-1]):
            continue
        x, y, a = rig.truth_at(stamp(o))
        worst_pos = max(worst_pos, math.dist(position(o), (x, y)))
        worst_yaw = max(worst_yaw, abs(math.degrees(wrap(yaw(o.pose.pose) - a))))
    print(f"\nVO vs ground truth over {distance:.2f} m: max position error {worst_pos * 1e3:.1f} mm, "
          f"max heading error {worst_yaw:.2f} deg, {len(odom)} odom messages")
    assert worst_pos < POSITION_TOL_M + POSITION_TOL_PER_M * distance, worst_pos
    assert worst_yaw < YAW_TOL_DEG, worst_yaw
    last = out.odom[-1]
    assert last.pose.covariance[0] > first.pose.covariance[0] > 0, "the covariance grows with distance"
    skipped = out.status[-1].skipped_total
    assert skipped <= 0.05 * len(odom), f"{skipped} of {len(odom)} rendered images skipped"
    # /tf: odom -> base_link with each odom message's stamp and pose.
    by_stamp = {stamp(o): o for o in out.odom}
    tfs = [t for m in out.tf for t in m.transforms if (t.header.frame_id, t.child_frame_id) == ("odom", "base_link")]
    assert len(tfs) >= len(odom) - 5, (len(tfs), len(odom))
    t = tfs[-1]
    o = by_stamp[stamp(t)]
    assert (t.transform.translation.x, t.transform.translation.y) == position(o)
    assert t.transform.rotation.z == o.pose.pose.orientation.z
    assert "frames dropped" not in rig.hw.text()


def test_bad_images_are_skipped_counted_and_logged_and_the_pose_holds(node, spawn, ns):
    vo = start_vo(spawn, ns)
    out = Outputs(node, ns)
    cam = SyntheticCamera(node, ns)
    assert repeat_until(node, cam.good, lambda: Status.OUTCOME_TRACKED in out.outcomes(), 30), vo.text()[-3000:]
    held, cov0, n0 = position(out.odom[-1]), out.odom[-1].pose.covariance[0], len(out.odom)
    topic = f"{ns}/floor_camera/image_raw"
    cases = [
        ("rgb8", f"rejected input: {topic}: field `encoding` is `rgb8`; expected `mono8`", "skipped_wrong_encoding"),
        ("small", f"rejected input: {topic}: field `width x height` is 80 x 60; expected 160 x 120 (camera_info)",
         "skipped_wrong_size"),
        ("black", "image skipped: too dark (mean 0.0 DN); the pose holds", "skipped_too_dark"),
        ("saturated", "image skipped: saturated (100 % of pixels >= 250 DN); the pose holds", "skipped_saturated"),
        ("textureless", "image skipped: textureless (texture 0.0 DN); the pose holds", "skipped_textureless"),
    ]
    for kind, line, counter in cases:
        assert repeat_until(node, lambda: cam.bad(kind),
                            lambda: line in vo.text() and out.status and getattr(out.status[-1], counter) >= 1,
                            10, 0.3), vo.text()[-3000:]
    s = out.status[-1]
    assert s.outcome == Status.OUTCOME_SKIPPED and s.refused >= 2 and s.skipped_total >= 5, s
    bad = out.odom[n0:]
    assert bad and all(position(o) == held for o in bad), "a skipped image never moves the pose"
    assert bad[-1].pose.covariance[0] > cov0, "skipped images widen the covariance"
    assert all(o.twist.twist.linear.x == 0.0 for o in bad)
    # Good images again: tracking resumes where the pose was held.
    assert repeat_until(node, cam.good, lambda: out.status[-1].outcome == Status.OUTCOME_TRACKED, 10)
    assert math.dist(position(out.odom[-1]), held) < 0.001


def test_a_long_gap_and_a_motion_beyond_the_limits_are_reported_and_the_pose_holds(node, spawn, ns):
    vo = start_vo(spawn, ns)
    out = Outputs(node, ns)
    cam = SyntheticCamera(node, ns)
    assert repeat_until(node, cam.good, lambda: Status.OUTCOME_TRACKED in out.outcomes(), 30), vo.text()[-3000:]
    held = position(out.odom[-1])
    # 20 px (20 mm) in 5 ms is 4 m/s, beyond the 1.3 m/s (+25 %) of the base: skipped, held.
    n = len(out.status)
    cam.good(20, dt_ns=5_000_000)
    assert spin_until(node, lambda: len(out.status) > n, 5)
    s = out.status[-1]
    assert s.outcome == Status.OUTCOME_SKIPPED and s.skipped_motion_limits == 1, s
    assert s.reason.startswith("motion beyond the base's limits"), s.reason
    assert position(out.odom[-1]) == held
    # 0.75 s of black images (> max_gap_s 0.5 s): a gap, reported once; then tracking again.
    for _ in range(15):
        cam.bad("black")
        spin_until(node, lambda: False, 0.02)
    assert spin_until(node, lambda: out.status[-1].in_gap and "gap: no good image for" in vo.text(), 5), vo.text()[-2000:]
    assert out.status[-1].gaps == 1 and position(out.odom[-1]) == held
    # In the gap no odom (and no /tf) is published, only the status: a consumer's staleness
    # check sees that the pose is held, not known.
    n_odom, n_status = len(out.odom), len(out.status)
    for _ in range(5):
        cam.bad("black")
        spin_until(node, lambda: False, 0.02)
    assert spin_until(node, lambda: len(out.status) >= n_status + 5, 5)
    assert out.status[-1].in_gap and len(out.odom) == n_odom, (len(out.odom), n_odom)
    assert "odom and /tf are not published until tracking resumes" in vo.text()
    assert repeat_until(node, cam.good, lambda: not out.status[-1].in_gap, 10), vo.text()[-2000:]
    assert spin_until(node, lambda: len(out.odom) > n_odom, 5), "odom again after the gap"
    assert out.status[-1].outcome in (Status.OUTCOME_TRACKED, Status.OUTCOME_RESTARTED)
    assert "tracking again after the gap" in vo.text() or "tracking restarted after a gap" in vo.text()
    assert vo.text().count("gap: no good image for") == 1


def test_images_before_camera_info_are_refused_and_the_pose_stays_at_the_initial_pose(node, spawn, ns):
    vo = start_vo(spawn, ns, "initial_x_m:=0.5")
    out = Outputs(node, ns)
    images = node.create_publisher(Image, f"{ns}/floor_camera/image_raw", 10)
    msg = Image(width=W, height=H, encoding="mono8", step=W, data=array.array("B", bytes(W * H)))
    msg.header.frame_id = OPTICAL
    assert repeat_until(node, lambda: images.publish(msg),
                        lambda: out.status and out.status[-1].outcome == Status.OUTCOME_REFUSED, 20)
    assert position(out.odom[-1]) == (0.5, 0.0)
    assert repeat_until(node, lambda: images.publish(msg), lambda: "before a valid camera_info" in vo.text(), 5)


def test_reset_returns_the_pose_to_the_initial_pose_parameters(node, spawn, ns):
    vo = start_vo(spawn, ns, "initial_x_m:=1.0", "initial_yaw_rad:=0.5")
    out = Outputs(node, ns)
    cam = SyntheticCamera(node, ns)
    assert repeat_until(node, cam.good, lambda: Status.OUTCOME_TRACKED in out.outcomes(), 30), vo.text()[-3000:]
    assert math.dist(position(out.odom[-1]), (1.0, 0.0)) < 1e-3
    assert abs(yaw(out.odom[-1].pose.pose) - 0.5) < 1e-3
    n = len(out.status)
    for _ in range(20):  # 2 px = 2 mm per image, 40 mm in all
        cam.good(2)
        spin_until(node, lambda: len(out.status) > n, 2)
        n = len(out.status)
    moved = math.dist(position(out.odom[-1]), (1.0, 0.0))
    assert abs(moved - 0.040) < 0.004, moved
    assert out.status[-1].distance_m > 0.035
    client = node.create_client(Trigger, f"{ns}/visual_odometry/reset")
    assert client.wait_for_service(timeout_sec=10)
    f = client.call_async(Trigger.Request())
    assert spin_until(node, f.done, 10)
    assert f.result().success and "reset to (1, 0) m, 0.5 rad" in f.result().message, f.result().message
    n = len(out.status)
    assert repeat_until(node, lambda: cam.good(2), lambda: Status.OUTCOME_INITIALISED in out.outcomes()[n:], 10)
    o = out.odom[-1]
    assert math.dist(position(o), (1.0, 0.0)) < 2e-3 and abs(yaw(o.pose.pose) - 0.5) < 1e-3
    assert out.status[-1].distance_m < 0.005 and out.status[-1].skipped_total == 0
    assert "~/reset: odometry reset" in vo.text()


def test_parameters_are_listed_described_and_set_and_a_set_takes_effect(node, spawn, ns):
    vo = start_vo(spawn, ns)
    out = Outputs(node, ns)
    cam = SyntheticCamera(node, ns)
    client = AsyncParameterClient(node, f"{ns}/visual_odometry")
    assert client.wait_for_services(timeout_sec=15)
    f = client.list_parameters([], 0)
    assert spin_until(node, f.done, 10)
    names = set(f.result().result.names)
    assert {"method", "quality.min_mean_dn", "limits.max_speed_m_per_s", "covariance.position_std_per_m",
            "publish_tf", "initial_x_m", "odom_frame", "use_sim_time"} <= names, names
    f = client.get_parameters(["method", "keyframe_max_rotation_rad", "lk_window_px", "publish_tf"])
    assert spin_until(node, f.done, 10)
    v = f.result().values
    assert (v[0].string_value, v[1].double_value, v[2].integer_value, v[3].bool_value) == ("lk_flow", 0.07, 15, True)
    f = client.describe_parameters(["limits.max_speed_m_per_s", "odom_frame"])
    assert spin_until(node, f.done, 10)
    d = f.result().descriptors
    assert d[0].description.startswith("[m/s]") and d[0].floating_point_range[0].to_value == 100.0
    assert d[1].read_only
    assert repeat_until(node, cam.good, lambda: Status.OUTCOME_TRACKED in out.outcomes(), 30), vo.text()[-3000:]
    # Refused: a method that does not exist, an even LK window, a read-only frame.
    for p, why in [(Parameter("method", Parameter.Type.STRING, "orb"), "method `orb`"),
                   (Parameter("lk_window_px", Parameter.Type.INTEGER, 16), "lk_window_px"),
                   (Parameter("odom_frame", Parameter.Type.STRING, "map"), "read-only")]:
        f = client.set_parameters([p])
        assert spin_until(node, f.done, 10)
        r = f.result().results[0]
        assert not r.successful and why in r.reason, r.reason
    # Accepted and applied: a darkness gate above the texture's mean skips every image, pose held.
    f = client.set_parameters([Parameter("quality.min_mean_dn", Parameter.Type.DOUBLE, 200.0)])
    assert spin_until(node, f.done, 10)
    assert f.result().results[0].successful, f.result().results[0].reason
    # The pose is held from the first image the new gate skips (one already in flight when the
    # set was answered may still be tracked: a full run saw a 2 mm step that way).
    assert repeat_until(node, lambda: cam.good(2), lambda: out.status[-1].skipped_too_dark >= 1, 10), vo.text()[-2000:]
    held = position(out.odom[-1])
    skipped = out.status[-1].skipped_too_dark
    assert repeat_until(node, lambda: cam.good(2), lambda: out.status[-1].skipped_too_dark >= skipped + 3, 10), \
        vo.text()[-2000:]
    assert "odometry parameters changed" in vo.text()
    assert math.dist(position(out.odom[-1]), held) < 1e-9


def lockstep_speed(text):
    """Real-time factors of the `Lockstep: ... (F x real time)` reports but the first and last."""
    f = [float(x) for x in re.findall(r"Lockstep: \d+ steps in [\d.]+ s wall \(([\d.]+)x real time\)", text)]
    return f[1:-1] if len(f) > 2 else f


def test_lock_step_cost_of_the_floor_camera_images_over_dds(node, spawn, ns):
    """Measured, not a tight bound (the machine is shared): the lock-step speed of mock_hardware +
    arm_impedance with the camera off, and on with visual_odometry reading it, alternated twice
    (8 s each); the camera thread's publish time per image; the physics thread's camera cost;
    visual_odometry's processing time and the images' age at receipt."""
    speeds = {"false": [], "true": []}
    logs = []
    for i, camera in enumerate(("false", "true", "false", "true")):
        sub = f"{ns}/run{i}"
        rig = Rig(node, spawn, sub, f"floor_camera:={camera}")
        vo = None
        if camera == "true":
            out = Outputs(node, sub)
            vo = start_vo(spawn, sub, "use_sim_time:=true", "report_period_s:=2.0")
            assert spin_until(node, lambda: Status.OUTCOME_TRACKED in out.outcomes(), 60)
        spin_until(node, lambda: False, 8.0)
        rig.hw.stop()
        rig.imp.stop()
        speeds[camera] += lockstep_speed(rig.hw.text())
        if vo:
            vo.stop()
            logs.append((rig.hw.text(), vo.text()))
    off, on = float(np.median(speeds["false"])), float(np.median(speeds["true"]))
    per_image_ms = (1.0 / on - 1.0 / off) * 1000.0 / 20.0
    hw_text, vo_text = logs[-1]
    camera_lines = [l.split("]: ", 1)[1] for l in hw_text.splitlines() if "floor camera" in l]
    vo_lines = [l.split("]: ", 1)[1] for l in vo_text.splitlines() if "images in" in l]
    print(f"\nlock step: camera off {off:.2f}x real time {speeds['false']}, on + visual_odometry {on:.2f}x "
          f"{speeds['true']}: {per_image_ms:.2f} ms of wall time per image\n" + "\n".join(camera_lines[-2:] + vo_lines[-1:]))
    assert off > 0 and on > 0
    assert any("render p50" in l and "publish (image + camera_info) p50" in l for l in camera_lines), hw_text[-2000:]
    assert any("floor camera in the physics thread p50" in l for l in camera_lines), hw_text[-2000:]
    assert "camera frames dropped" not in hw_text
    assert vo_lines, vo_text[-2000:]
