"""mock_hardware with the omni base (`base_mode:=omni`) over DDS: `cmd_vel`
(geometry_msgs/Twist in base_link) drives the base, `wheel_odom` (nav_msgs/Odometry) reports the
wheel odometry with its covariance, `ground_truth/odom` the physics' pose and twist; when the
commands stop the base brakes to a stop; a NaN command is refused with the field named; with the
base fixed `cmd_vel` is refused and no wheel odometry is published; the floor camera publishes
mono8 images and their camera_info at 20 Hz of sim time, stamped mid-exposure, and none with
`floor_camera:=false` (paper sec. III, VI)."""
import math

import numpy as np

from geometry_msgs.msg import Twist, Vector3
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

from conftest import repeat_until, spin_until


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


class Base:
    def __init__(self, node, spawn, ns, mode="omni", *params):
        self.node = node
        extra = [a for p in params for a in ("-p", p)]
        self.hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", f"base_mode:={mode}", *extra)
        self.imp = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
        self.truth, self.wheel = [], []
        node.create_subscription(Odometry, f"{ns}/ground_truth/odom", self.truth.append, 100)
        node.create_subscription(Odometry, f"{ns}/wheel_odom", self.wheel.append, 100)
        self.cmd = node.create_publisher(Twist, f"{ns}/cmd_vel", 10)
        assert spin_until(node, lambda: len(self.truth) > 10, 30), self.hw.text()[-2000:]
        # Discovery: cmd_vel published before mock_hardware's subscription matched is lost, and
        # the drive below would start late (once measured: 0.28 m for ~0.5 m).
        assert spin_until(node, lambda: self.cmd.get_subscription_count() > 0, 30), self.hw.text()[-2000:]

    def drive(self, vx, vy, wz, sim_seconds):
        """Publish the twist every 20 ms of wall time until `sim_seconds` of sim time passed,
        counted from the first sim time the base moves (the first commands may arrive late in a
        loaded full suite: 0.28 m driven for ~0.49 m in one fresh-machine run)."""
        msg = Twist(linear=Vector3(x=vx, y=vy), angular=Vector3(z=wz))

        def moving():
            v = self.truth[-1].twist.twist
            return math.hypot(v.linear.x, v.linear.y) > 0.01 or abs(v.angular.z) > 0.01

        assert repeat_until(self.node, lambda: self.cmd.publish(msg), moving, 60, 0.02)
        t0 = stamp(self.truth[-1])
        assert repeat_until(self.node, lambda: self.cmd.publish(msg),
                            lambda: stamp(self.truth[-1]) - t0 >= sim_seconds, 60, 0.02)

    def wait(self, sim_seconds):
        t0 = stamp(self.truth[-1])
        assert spin_until(self.node, lambda: stamp(self.truth[-1]) - t0 >= sim_seconds, 60)


def yaw(o):
    q = o.pose.pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


# The driving tests pace mock_hardware by the wall clock (mode realtime): the harness publishes
# cmd_vel every 20 ms of wall time, and in lock step (3.8x real time) a 66 ms pause of the rclpy
# process late in the full suite is 0.25 s of sim time, the base's cmd_vel timeout: it braked
# mid-drive (0.27-0.31 m driven for ~0.49 m, in two CI runs and one local full run).
REALTIME = "mode:=realtime"


def test_cmd_vel_drives_the_omni_base_and_wheel_odom_follows_it(node, spawn, ns):
    b = Base(node, spawn, ns, "omni", REALTIME)
    b.drive(0.3, 0.0, 0.0, 2.0)
    t, w = b.truth[-1], b.wheel[-1]
    assert (w.header.frame_id, w.child_frame_id) == ("odom", "base_link")
    # 0.5 m/s^2 ramp, then 0.3 m/s less the slip: the base moved forward about half a metre.
    print(f"drove {t.pose.pose.position.x:.3f} m in 2 s of sim time (truth), wheel odom {w.pose.pose.position.x:.3f} m")
    assert 0.3 < t.pose.pose.position.x < 0.6, t.pose.pose.position
    # Over the last 0.5 s (100 Hz): the truth within the slip (a burst loses 25 % at one wheel for
    # ~0.3 s), the wheel odometry at the commanded speed (it cannot see the slip).
    vt = sum(m.twist.twist.linear.x for m in b.truth[-50:]) / 50
    vw = sum(m.twist.twist.linear.x for m in b.wheel[-50:]) / 50
    assert abs(vt - 0.3) < 0.04, vt
    assert abs(vw - 0.3) < 0.01, vw
    # The wheels count the slipped motion too: the odometry is close to, not at, the truth.
    err = math.hypot(w.pose.pose.position.x - t.pose.pose.position.x, w.pose.pose.position.y - t.pose.pose.position.y)
    assert err < 0.05 * t.pose.pose.position.x + 0.005, err
    assert w.pose.covariance[0] > 0 and w.pose.covariance[35] > 0 and w.pose.covariance[14] >= 1e5


def test_the_base_brakes_to_a_stop_when_cmd_vel_stops(node, spawn, ns):
    b = Base(node, spawn, ns, "omni", REALTIME)
    b.drive(0.0, 0.2, 0.3, 1.5)
    assert abs(b.truth[-1].twist.twist.angular.z - 0.3) < 0.05, b.truth[-1].twist.twist
    # The 0.25 s command timeout, then 1 m/s^2 of braking: stopped within 1 s of sim time.
    b.wait(1.0)
    x0, y0, a0 = b.truth[-1].pose.pose.position.x, b.truth[-1].pose.pose.position.y, yaw(b.truth[-1])
    b.wait(0.5)
    t = b.truth[-1]
    assert math.hypot(t.twist.twist.linear.x, t.twist.twist.linear.y) < 0.005, t.twist.twist
    assert math.hypot(t.pose.pose.position.x - x0, t.pose.pose.position.y - y0) < 0.002
    assert abs(yaw(t) - a0) < 0.002
    assert t.pose.pose.position.y > 0.1, "it strafed left first"


def test_a_nan_cmd_vel_is_refused_naming_the_field_and_the_base_stays(node, spawn, ns):
    b = Base(node, spawn, ns)
    bad = Twist(linear=Vector3(x=float("nan")))
    assert repeat_until(node, lambda: b.cmd.publish(bad), lambda: "field `linear.x`" in b.hw.text(), 20)
    assert "rejected input:" in b.hw.text() and "cmd_vel" in b.hw.text()
    b.wait(0.3)
    assert abs(b.truth[-1].pose.pose.position.x) < 1e-3


def test_with_the_base_fixed_cmd_vel_is_refused_and_there_is_no_wheel_odometry(node, spawn, ns):
    b = Base(node, spawn, ns, mode="fixed")
    msg = Twist(linear=Vector3(x=0.2))
    assert repeat_until(node, lambda: b.cmd.publish(msg), lambda: "the base is fixed" in b.hw.text(), 20), \
        b.hw.text()[-2000:]
    b.wait(0.3)
    assert b.truth[-1].pose.pose.position.x == 0.0 and not b.wheel


def test_the_floor_camera_publishes_mono8_images_stamped_mid_exposure_at_20_hz(node, spawn, ns):
    images, infos = [], []
    # rclpy's default subscription (reliable, depth 10) matches the camera's reliable writer.
    node.create_subscription(Image, f"{ns}/floor_camera/image_raw", images.append, 10)
    node.create_subscription(CameraInfo, f"{ns}/floor_camera/camera_info", infos.append, 10)
    Base(node, spawn, ns)
    assert spin_until(node, lambda: len(images) >= 20 and len(infos) >= 20, 30)
    m = images[-1]
    assert (m.width, m.height, m.encoding, m.step, len(m.data)) == (160, 120, "mono8", 160, 19200)
    assert m.header.frame_id == "floor_camera_optical_frame"
    # Frame k is exposed from 50 k to 50 k + 4 ms of sim time and stamped at 50 k + 2 ms.
    ms = [round(stamp(i) * 1000) for i in images]
    assert all(t % 50 == 2 for t in ms), ms[:10]
    gaps = [b - a for a, b in zip(ms, ms[1:])]
    assert all(g % 50 == 0 and g > 0 for g in gaps) and gaps.count(50) >= 0.8 * len(gaps), gaps
    pixels = np.frombuffer(bytes(m.data), np.uint8)
    assert 60 < pixels.mean() < 200 and pixels.std() > 5, (pixels.mean(), pixels.std())
    info = infos[-1]
    assert (info.width, info.height, info.distortion_model) == (160, 120, "plumb_bob")
    assert list(info.k) == [120.0, 0.0, 79.5, 0.0, 120.0, 59.5, 0.0, 0.0, 1.0] and list(info.d) == [0.0] * 5
    assert info.header.frame_id == "floor_camera_optical_frame"
    assert {stamp(i) for i in infos[-5:]} <= {stamp(i) for i in images}, "camera_info carries its image's stamp"


def test_without_the_floor_camera_no_images_are_published(node, spawn, ns):
    images = []
    node.create_subscription(Image, f"{ns}/floor_camera/image_raw", images.append, 10)
    b = Base(node, spawn, ns, "omni", "floor_camera:=false")
    b.wait(1.0)
    assert not images and "floor camera off" in b.hw.text()
