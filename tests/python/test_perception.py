"""mock_hardware's perception sensors over DDS (paper sec. II-A: the user clicks the handle in
the front camera's image; its 3-D point comes from the tilting laser's cloud): standing 0.7 m
back from a door (`start_back_m`), `tilt_laser/points` (sensor_msgs/PointCloud2, base_link, one
cloud per sweep) carries the door panel at its true place, `front_camera/image_raw` (rgb8) and
`camera_info` come at their rate with the intrinsics of a 60 deg lens, `/tf_static` carries the
URDF's fixed joints (transient local: a late subscriber gets them) and `/tf` the lift and the
laser tilt; with both sensors off nothing is published, and an out-of-range sweep is refused."""
import math

import numpy as np
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from tf2_msgs.msg import TFMessage

from conftest import spin_until

# Right Door 1 (urdf/mechanisms/right_door_1.urdf): the hinge axis is 0.045 m behind the bar
# centre (STANDOFF), the panel's front face on it; the panel spans 0.367 m from the hinge
# towards the robot's left plus 0.05 m beyond the handle, 0.70 m high around the handle.
HINGE_TO_FRONT_M = 0.0
PANEL_HEIGHT_M = 0.70


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def xyz(cloud):
    assert [(f.name, f.offset, f.datatype, f.count) for f in cloud.fields][:3] == [
        ("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1)]
    assert cloud.point_step == 12 and cloud.height == 1 and not cloud.is_bigendian
    return np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, 3).astype(float)


class Standing:
    def __init__(self, node, spawn, ns, *params):
        extra = [a for p in params for a in ("-p", p)]
        self.hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "mechanism:=right_door_1",
                        "-p", "start_back_m:=0.7", *extra)
        self.imp = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
        self.clouds, self.images, self.infos, self.tf, self.tf_static = [], [], [], [], []
        self.axis, self.odom = [], []
        node.create_subscription(PointCloud2, f"{ns}/tilt_laser/points", self.clouds.append, 5)
        node.create_subscription(Image, f"{ns}/front_camera/image_raw", self.images.append, 10)
        node.create_subscription(CameraInfo, f"{ns}/front_camera/camera_info", self.infos.append, 10)
        node.create_subscription(TFMessage, "/tf", self.tf.append, 100)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.latched = latched
        node.create_subscription(TFMessage, "/tf_static", self.tf_static.append, latched)
        node.create_subscription(PointStamped, f"{ns}/ground_truth/mechanism_axis", self.axis.append, 10)
        node.create_subscription(Odometry, f"{ns}/ground_truth/odom", self.odom.append, 10)


def test_the_laser_cloud_shows_the_door_where_it_is_and_the_camera_streams(node, spawn, ns):
    s = Standing(node, spawn, ns, "tilt_laser_sweep_s:=1.0")
    assert spin_until(node, lambda: len(s.clouds) >= 2 and len(s.images) >= 3 and s.axis and s.odom, 90), s.hw.text()[-3000:]
    c = s.clouds[-1]
    assert c.header.frame_id == "base_link"
    # One cloud per 1 s sweep of sim time.
    period = stamp(s.clouds[-1]) - stamp(s.clouds[-2])
    assert abs(period - 1.0) < 0.03, period
    p = xyz(c)
    assert len(p) == c.width > 10_000 and np.isfinite(p).all(), len(p)
    # The floor: many points at z = 0 (sigma 10 mm along the beams).
    assert (np.abs(p[:, 2]) < 0.03).sum() > 2000
    # The panel's front face: the world hinge axis point in base_link (the base at its true pose).
    o, a = s.odom[-1].pose.pose, s.axis[-1].point
    yaw = 2.0 * math.atan2(o.orientation.z, o.orientation.w)
    dx, dy = a.x - o.position.x, a.y - o.position.y
    hinge = np.array([math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy, a.z])
    front_x = hinge[0] - HINGE_TO_FRONT_M
    on_panel = (np.abs(p[:, 0] - front_x) < 0.03) & (p[:, 1] > hinge[1]) & (p[:, 1] < hinge[1] + 0.41) \
        & (np.abs(p[:, 2] - a.z) < PANEL_HEIGHT_M / 2)
    print(f"cloud of {len(p)} points, {on_panel.sum()} on the panel at x = {front_x:.3f} m in base_link")
    assert on_panel.sum() > 300, on_panel.sum()
    # Behind the closed panel the laser sees nothing (its points stop at the panel).
    behind = (p[:, 0] > front_x + 0.05) & (p[:, 1] > hinge[1] + 0.05) & (p[:, 1] < hinge[1] + 0.35) \
        & (np.abs(p[:, 2] - a.z) < 0.3)
    assert behind.sum() == 0, behind.sum()
    # The front camera: rgb8 320 x 240 in its optical frame at 2 Hz, camera_info with the same stamp.
    im, info = s.images[-1], s.infos[-1]
    assert (im.encoding, im.width, im.height, im.step, len(im.data)) == ("rgb8", 320, 240, 960, 320 * 240 * 3)
    assert im.header.frame_id == info.header.frame_id == "front_camera_optical_frame"
    assert abs(stamp(s.images[-1]) - stamp(s.images[-2]) - 0.5) < 0.01
    # Each image has its camera_info with the same stamp; the two are separate topics, so the info of
    # the newest image may arrive a moment after it (a CI run read {5.0, 5.5} against {5.5, 6.0}).
    want = {stamp(i) for i in s.images[-2:]}
    assert spin_until(node, lambda: {stamp(i) for i in s.infos} >= want, 10), (want, [stamp(i) for i in s.infos])
    fx = info.k[0]
    assert abs(fx - 160 / math.tan(math.radians(30))) < 0.01 and info.k[4] == fx and info.distortion_model == "plumb_bob"
    pixels = np.frombuffer(bytes(im.data), dtype=np.uint8).reshape(240, 320, 3)
    assert 40 < pixels.mean() < 230 and pixels.std() > 10, (pixels.mean(), pixels.std())
    # /tf_static: the URDF's fixed joints, the front camera's mount among them.
    static = {(t.header.frame_id, t.child_frame_id): t.transform for m in s.tf_static for t in m.transforms}
    assert ("torso_link", "front_camera_link") in static and ("front_camera_link", "front_camera_optical_frame") in static
    mount = static[("torso_link", "front_camera_link")]
    assert (mount.translation.x, mount.translation.y, mount.translation.z) == (0.06, 0.0, 0.3)
    assert abs(2 * math.asin(mount.rotation.y) - 0.45) < 1e-9
    # A late subscriber gets /tf_static too (transient local).
    late = []
    node.create_subscription(TFMessage, "/tf_static", late.append, s.latched)
    assert spin_until(node, lambda: late, 10)
    # /tf: the lift and the laser tilt, within the sweep's range.
    moving = [t for m in s.tf[-20:] for t in m.transforms]
    lift = [t for t in moving if (t.header.frame_id, t.child_frame_id) == ("base_link", "torso_link")]
    tilt = [t for t in moving if (t.header.frame_id, t.child_frame_id) == ("torso_link", "laser_link")]
    assert lift and tilt
    angles = [2 * math.atan2(t.transform.rotation.y, t.transform.rotation.w) for t in tilt]
    assert all(-0.4 - 1e-6 <= x <= 0.8 + 1e-6 for x in angles), angles


def test_with_the_sensors_off_nothing_is_published(node, spawn, ns):
    s = Standing(node, spawn, ns, "tilt_laser:=false", "front_camera:=false")
    assert spin_until(node, lambda: len(s.odom) > 5, 30), s.hw.text()[-2000:]
    t0 = stamp(s.odom[-1])
    assert spin_until(node, lambda: stamp(s.odom[-1]) - t0 > 1.5, 60)
    assert not s.clouds and not s.images and not s.infos
    assert "tilting laser off, front camera off" in s.hw.text()


def test_an_out_of_range_sweep_is_refused_with_the_parameter_named(spawn, ns):
    hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "tilt_laser_sweep_s:=0.1")
    assert hw.proc.wait(timeout=30) != 0
    assert "tilt_laser_sweep_s" in hw.text(), hw.text()[-2000:]
