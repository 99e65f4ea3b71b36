"""click_ui over DDS (paper sec. II-A: a pixel of the front camera's image to the tilting laser
cloud's point at its ray): with mock_hardware standing 0.7 m back from Right Door 1,
`~/pixel_to_point` (epc_msgs/PixelToPoint) at the true handle's pixel answers a point within 2 cm
of the true grasp point (`ground_truth/handle`) in `base_link`, and publishes it on
`clicked_point` when asked; a pixel outside the image, a pixel on empty space and a pick before
any cloud are refused with the reason; RViz's `/clicked_point` is taken as the handle and
published on `clicked_point`, a NaN one dropped and logged."""
import math

import numpy as np
from geometry_msgs.msg import Point, PointStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, PointCloud2
from tf2_msgs.msg import TFMessage

from epc_msgs.srv import PixelToPoint

from conftest import spin_until, graph_report, wait_for_messages, wait_matched, wait_subscriber_discovered


def quat_matrix(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def homogeneous(rotation, translation):
    m = np.eye(4)
    m[:3, :3] = quat_matrix(rotation)
    m[:3, 3] = [translation.x, translation.y, translation.z]
    return m


class Rig:
    def __init__(self, node, spawn, ns, hardware=True):
        self.node, self.ns = node, ns
        if hardware:
            self.hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "mechanism:=right_door_1",
                            "-p", "start_back_m:=0.7", "-p", "tilt_laser_sweep_s:=2.0")
            self.imp = spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
        self.ui = spawn("click_ui", "--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true")
        self.clouds, self.infos, self.handle, self.odom, self.clicked, self.tf, self.tf_static = [], [], [], [], [], [], []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.streams = {name: (node.create_subscription(kind, topic, got.append, qos), got) for name, kind, topic, got, qos in [
            ("clouds", PointCloud2, f"{ns}/tilt_laser/points", self.clouds, 2),
            ("infos", CameraInfo, f"{ns}/front_camera/camera_info", self.infos, 10),
            ("handle", PointStamped, f"{ns}/ground_truth/handle", self.handle, 10),
            ("odom", Odometry, f"{ns}/ground_truth/odom", self.odom, 10),
            ("tf", TFMessage, "/tf", self.tf, 100),
            ("tf_static", TFMessage, "/tf_static", self.tf_static, latched)]}
        self.clicked_sub = node.create_subscription(PointStamped, f"{ns}/clicked_point", self.clicked.append, 10)
        self.client = node.create_client(PixelToPoint, f"{ns}/click_ui/pixel_to_point")
        assert self.client.wait_for_service(timeout_sec=20), graph_report(node, f"{ns}/click_ui/pixel_to_point") + self.ui.text()[-2000:]
        self.rviz = node.create_publisher(PointStamped, "/clicked_point", 10)

    def call(self, u, v, publish=False):
        f = self.client.call_async(PixelToPoint.Request(u=float(u), v=float(v), publish=publish))
        assert spin_until(self.node, f.done, 20)
        return f.result()

    def base_from_optical(self):
        edges = {}
        for m in self.tf_static + self.tf[-20:]:
            for t in m.transforms:
                edges[(t.header.frame_id, t.child_frame_id)] = homogeneous(t.transform.rotation, t.transform.translation)
        return (edges[("base_link", "torso_link")] @ edges[("torso_link", "front_camera_link")]
                @ edges[("front_camera_link", "front_camera_optical_frame")])

    def true_handle_in_base(self):
        o, h = self.odom[-1].pose.pose, self.handle[-1].point
        world_from_base = homogeneous(o.orientation, o.position)
        return (np.linalg.inv(world_from_base) @ np.array([h.x, h.y, h.z, 1.0]))[:3]


def test_a_pixel_on_the_handle_gives_the_handle_within_2_cm(node, spawn, ns):
    r = Rig(node, spawn, ns)
    missing = wait_for_messages(node, r.streams, 60)
    assert not missing, missing + "\n" + r.hw.text()[-3000:]
    assert spin_until(node, lambda: "first cloud" in r.ui.text() and "camera_info:" in r.ui.text(), 30), r.ui.text()[-2000:]
    # The pick is published once: our reader must have matched click_ui's writer before it, and
    # click_ui's participant must have discovered our reader.
    assert wait_matched(node, r.clicked_sub), graph_report(node, r.clicked_sub.topic_name) + r.ui.text()[-2000:]
    assert wait_subscriber_discovered(node, r.ui, "clicked_point"), r.ui.text()[-2000:]
    handle = r.true_handle_in_base()
    k = np.array(r.infos[-1].k).reshape(3, 3)
    p = np.linalg.inv(r.base_from_optical()) @ np.append(handle, 1.0)
    u, v = (k @ (p[:3] / p[2]))[:2]
    resp = r.call(round(u), round(v), publish=True)
    assert resp.success, resp.message + r.ui.text()[-2000:]
    got = np.array([resp.point.point.x, resp.point.point.y, resp.point.point.z])
    err = np.linalg.norm(got - handle)
    print(f"pixel ({round(u)}, {round(v)}) -> {got.round(3)} m, true handle {handle.round(3)} m: {err * 1e3:.1f} mm; {resp.message}")
    assert resp.point.header.frame_id == "base_link"
    assert err < 0.02, err
    assert resp.support >= 1 and 0.5 < resp.range < 2.5
    assert spin_until(node, lambda: r.clicked, 10)
    c = r.clicked[-1]
    assert (c.header.frame_id, c.point.x, c.point.y, c.point.z) == ("base_link", got[0], got[1], got[2])
    # Refusals: outside the image, empty space (the top rows look over the cabinet at the far wall).
    out = r.call(-5, 10)
    assert not out.success and "outside" in out.message, out.message
    sky = r.call(160, 0)
    assert not sky.success and "no cloud point" in sky.message, sky.message
    assert len(r.clicked) == 1, "a refused pick publishes nothing"


def test_before_any_cloud_a_pick_is_refused_and_rviz_clicks_are_the_handle(node, spawn, ns):
    r = Rig(node, spawn, ns, hardware=False)
    resp = r.call(100, 100)
    assert not resp.success and "no camera_info" in resp.message, resp.message
    assert spin_until(node, lambda: r.rviz.get_subscription_count() > 0, 20)
    bad = PointStamped(point=Point(x=math.nan, y=0.0, z=1.0))
    bad.header.frame_id = "base_link"
    r.rviz.publish(bad)
    good = PointStamped(point=Point(x=1.2, y=-0.1, z=0.9))
    good.header.frame_id = "odom"
    assert spin_until(node, lambda: r.rviz.publish(good) or r.clicked, 20)
    c = r.clicked[-1]
    assert (c.header.frame_id, c.point.x, c.point.y, c.point.z) == ("odom", 1.2, -0.1, 0.9)
    assert spin_until(node, lambda: "rejected input" in r.ui.text() and "point.x" in r.ui.text(), 10), r.ui.text()[-2000:]
    assert all(math.isfinite(m.point.x) for m in r.clicked)


def test_in_the_root_namespace_an_rviz_click_is_not_fed_back_to_itself(node, spawn):
    """In the root namespace `clicked_point` is `/clicked_point` itself: republishing an RViz
    click there fed the node its own output without end (150,000 log lines in a 30 s demo run,
    DDS saturated). The click is logged once and nothing more is published."""
    seen = []
    node.create_subscription(PointStamped, "/clicked_point", seen.append, 100)
    ui = spawn("click_ui", "--ros-args", "-p", "use_sim_time:=true", "-p", "http_port:=0")
    assert spin_until(node, lambda: "not republished" in ui.text(), 20), ui.text()[-2000:]
    rviz = node.create_publisher(PointStamped, "/clicked_point", 10)
    click = PointStamped(point=Point(x=1.0, y=-0.2, z=0.9))
    click.header.frame_id = "base_link"
    sent = []
    # Clicks until the node has one (its subscription may match after the first ones).
    assert spin_until(node, lambda: sent.append(rviz.publish(click)) or "handle from RViz" in ui.text(), 20), \
        ui.text()[-2000:]
    spin_until(node, lambda: False, 2.0)
    logged = ui.text().count("handle from RViz")
    assert 1 <= logged <= len(sent), f"{logged} clicks logged for {len(sent)} sent"
    assert len(seen) <= len(sent), f"{len(seen)} messages on /clicked_point for {len(sent)} clicks"
