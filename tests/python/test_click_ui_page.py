"""click_ui's web page in a real browser (paper sec. II-A: the user clicks the handle in the
camera image and chooses the hook): headless Chromium, driven by selenium, loads the page served
by the node, clicks the true handle's pixel in the live front camera image, and the point
published on `clicked_point` over DDS lies within 2 cm of the true handle (`ground_truth/handle`);
a click on empty space shows the reason; "Open" sends `open_mechanism` to `cep_controller` and the
result appears on the page (aborted in the approach: no base_controller runs here). A screenshot goes to the test's directory (and to $EPC_SCREENSHOT
when set: docs/click_ui/page.png is made that way)."""
import os
import shutil
import socket
import time

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo
from tf2_msgs.msg import TFMessage

from conftest import spin_until, graph_report, wait_for_messages, wait_matched, wait_subscriber_discovered
from test_click_ui import homogeneous

webdriver = pytest.importorskip("selenium.webdriver")
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def browser(tmp_path):
    o = webdriver.ChromeOptions()
    o.binary_location = CHROMIUM
    # As root in a sandbox, with no network but loopback (see the machine notes).
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-quic",
              "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--window-size=900,1100", f"--user-data-dir={tmp_path / 'chromium'}"):
        o.add_argument(a)
    return webdriver.Chrome(options=o, service=Service(executable_path=CHROMEDRIVER, log_output=str(tmp_path / "chromedriver.log")))


def wait(predicate, timeout=20.0):
    end = time.time() + timeout
    while time.time() < end:
        v = predicate()
        if v:
            return v
        time.sleep(0.1)
    return None


@pytest.mark.skipif(not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)),
                    reason="Chromium and chromedriver come with launch_scripts/install_deps.sh")
def test_a_click_on_the_page_gives_the_handle_and_a_goal_runs_from_it(node, spawn, ns, tmp_path):
    port = free_port()
    hw = spawn("mock_hardware", "--ros-args", "-r", f"__ns:={ns}", "-p", "mechanism:=right_door_1",
               "-p", "start_back_m:=0.7", "-p", "tilt_laser_sweep_s:=2.0")
    spawn("arm_impedance", "--ros-args", "-r", f"__ns:={ns}")
    cep = spawn("cep_controller", "--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true",
                "-p", "coordinate_with_base:=false", "-r", "odom:=ground_truth/odom")
    ui = spawn("click_ui", "--ros-args", "-r", f"__ns:={ns}", "-p", "use_sim_time:=true", "-p", f"http_port:={port}")
    infos, handle, odom, clicked, tf, tf_static = [], [], [], [], [], []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    streams = {name: (node.create_subscription(kind, topic, got.append, qos), got) for name, kind, topic, got, qos in [
        ("infos", CameraInfo, f"{ns}/front_camera/camera_info", infos, 10),
        ("handle", PointStamped, f"{ns}/ground_truth/handle", handle, 10),
        ("odom", Odometry, f"{ns}/ground_truth/odom", odom, 10),
        ("tf", TFMessage, "/tf", tf, 100),
        ("tf_static", TFMessage, "/tf_static", tf_static, latched)]}
    clicked_sub = node.create_subscription(PointStamped, f"{ns}/clicked_point", clicked.append, 10)
    assert spin_until(node, lambda: "page http://" in ui.text() and "first cloud" in ui.text() and "camera_info:" in ui.text(), 60), ui.text()[-2000:]
    missing = wait_for_messages(node, streams, 30)
    assert not missing, missing + "\n" + hw.text()[-2000:]
    # The click is published once: our reader must have matched click_ui's writer before it, and
    # click_ui's participant must have discovered our reader.
    assert wait_matched(node, clicked_sub), graph_report(node, clicked_sub.topic_name) + ui.text()[-2000:]
    assert wait_subscriber_discovered(node, ui, "clicked_point"), ui.text()[-2000:]
    # The true handle's pixel, from the truth and the camera's registration.
    edges = {(t.header.frame_id, t.child_frame_id): homogeneous(t.transform.rotation, t.transform.translation)
             for m in tf_static + tf[-20:] for t in m.transforms}
    base_from_optical = (edges[("base_link", "torso_link")] @ edges[("torso_link", "front_camera_link")]
                         @ edges[("front_camera_link", "front_camera_optical_frame")])
    o, h = odom[-1].pose.pose, handle[-1].point
    truth = (np.linalg.inv(homogeneous(o.orientation, o.position)) @ np.array([h.x, h.y, h.z, 1.0]))[:3]
    p = np.linalg.inv(base_from_optical) @ np.append(truth, 1.0)
    u, v = np.round((np.array(infos[-1].k).reshape(3, 3) @ (p[:3] / p[2]))[:2]).astype(int)

    driver = browser(tmp_path)
    try:
        driver.get(f"http://127.0.0.1:{port}/")
        img = driver.find_element(By.ID, "camera")
        assert wait(lambda: driver.execute_script("return arguments[0].naturalWidth", img) == 320), "no image on the page"
        shown = driver.execute_script("const r = arguments[0].getBoundingClientRect(); return [r.width, r.height]", img)
        sx, sy = shown[0] / 320, shown[1] / 240

        def click_pixel(pu, pv):
            # Selenium's offsets are from the element's centre.
            ActionChains(driver).move_to_element_with_offset(img, (pu + 0.5) * sx - shown[0] / 2,
                                                             (pv + 0.5) * sy - shown[1] / 2).click().perform()

        # Empty space above the cabinet: the reason, and nothing published.
        click_pixel(160, 2)
        result = driver.find_element(By.ID, "click-result")
        assert wait(lambda: "no cloud point" in result.text), result.text
        # The handle.
        click_pixel(u, v)
        assert wait(lambda: "Handle at" in result.text), result.text
        assert spin_until(node, lambda: clicked, 10)
        c = clicked[-1]
        got = np.array([c.point.x, c.point.y, c.point.z])
        err = np.linalg.norm(got - truth)
        print(f"page click at pixel ({u}, {v}): {result.text}; {err * 1e3:.1f} mm from the true handle")
        assert c.header.frame_id == "base_link" and err < 0.02, (got, truth)
        assert len(clicked) == 1
        # Open: the goal goes to cep_controller, and its result comes back to the page.
        driver.find_element(By.ID, "hook-left").click()
        driver.find_element(By.ID, "open").click()
        goal_result = driver.find_element(By.ID, "goal-result")
        assert wait(lambda: goal_result.text, 30), driver.find_element(By.ID, "open-result").text + ui.text()[-2000:]
        state = driver.find_element(By.ID, "goal-state").text
        print(f"goal {state}: {goal_result.text}")
        # No base_controller runs here: cep_controller's approach ends the goal with its reason,
        # and the page shows it (tests/python/test_autonomy.py runs the whole path to an open door).
        assert state == "aborted" and "base_controller/move_to" in goal_result.text, (state, goal_result.text)
        assert "open_mechanism" in cep.text()
        shot = tmp_path / "page.png"
        driver.save_screenshot(str(shot))
        if os.environ.get("EPC_SCREENSHOT"):
            shutil.copy(shot, os.environ["EPC_SCREENSHOT"])
    finally:
        driver.quit()
