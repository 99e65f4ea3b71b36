"""Gravity torques and forward kinematics of the arm computed in Python straight from
urdf/epc_robot.urdf, independent of the Rust kinematics: g_i = sum over links after joint i of
(z_i x (c_k - p_i)) . (m_k g)."""
import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

URDF = pathlib.Path(__file__).resolve().parents[2] / "urdf" / "epc_robot.urdf"
GRAVITY = np.array([0.0, 0.0, -9.81])


def rpy_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def _floats(text, default="0 0 0"):
    return [float(v) for v in (text or default).split()]


class Arm:
    def __init__(self, root="torso_link", tip="hook_tip"):
        tree = ET.parse(URDF).getroot()
        self.links = {}
        for link in tree.findall("link"):
            inertial = link.find("inertial")
            if inertial is None:
                self.links[link.get("name")] = (0.0, np.zeros(3))
                continue
            origin = inertial.find("origin")
            com = np.array(_floats(origin.get("xyz") if origin is not None else None))
            self.links[link.get("name")] = (float(inertial.find("mass").get("value")), com)
        self.joints = {}
        self.children = {}
        for j in tree.findall("joint"):
            origin = j.find("origin")
            xyz = np.array(_floats(origin.get("xyz") if origin is not None else None))
            rpy = _floats(origin.get("rpy") if origin is not None else None)
            axis = j.find("axis")
            entry = dict(name=j.get("name"), type=j.get("type"), parent=j.find("parent").get("link"),
                         child=j.find("child").get("link"), xyz=xyz, rot=rpy_matrix(*rpy),
                         axis=np.array(_floats(axis.get("xyz") if axis is not None else None, "1 0 0")))
            self.joints[entry["child"]] = entry
            self.children.setdefault(entry["parent"], []).append(entry)
        # Path root -> tip.
        path, link = [], tip
        while link != root:
            j = self.joints[link]
            path.append(j)
            link = j["parent"]
        self.path = list(reversed(path))
        self.movable = [j for j in self.path if j["type"] in ("revolute", "continuous", "prismatic")]

    def fk(self, values):
        """(rotation, position) of the tip in the root frame, joints by name (others at 0)."""
        rot, pos = np.eye(3), np.zeros(3)
        for j in self.path:
            pos = pos + rot @ j["xyz"]
            rot = rot @ j["rot"]
            v = values.get(j["name"], 0.0)
            if j["type"] == "prismatic":
                pos = pos + rot @ (j["axis"] / np.linalg.norm(j["axis"]) * v)
            elif j["type"] in ("revolute", "continuous"):
                rot = rot @ axis_angle(j["axis"], v)
        return rot, pos

    def gravity_torques(self, q):
        """g(q) for the movable joints of the path (joint values in path order)."""
        values = {j["name"]: v for j, v in zip(self.movable, q)}
        # World (root) pose of every link below the root, joints off the path at 0.
        poses, axes = {}, {}
        stack = [(self.path[0]["parent"], np.eye(3), np.zeros(3))]
        while stack:
            link, rot, pos = stack.pop()
            poses[link] = (rot, pos)
            for j in self.children.get(link, []):
                r = rot @ j["rot"]
                p = pos + rot @ j["xyz"]
                axes[j["name"]] = (r @ j["axis"], p)
                v = values.get(j["name"], 0.0)
                if j["type"] == "prismatic":
                    p = p + r @ (j["axis"] * v)
                elif j["type"] in ("revolute", "continuous"):
                    r = r @ axis_angle(j["axis"], v)
                stack.append((j["child"], r, p))
        tau = []
        for j in self.movable:
            z, p = axes[j["name"]]
            below = self._subtree(j["child"])
            s = 0.0
            for link in below:
                m, com = self.links[link]
                rot, pos = poses[link]
                c = pos + rot @ com
                f = m * GRAVITY
                s += float(np.dot(z, f)) if j["type"] == "prismatic" else float(np.dot(np.cross(z, c - p), f))
            tau.append(s)
        return np.array(tau)

    def joint_axes(self, q):
        """Unit axis of every movable joint in the root frame at q, in path order."""
        values = {j["name"]: v for j, v in zip(self.movable, q)}
        rot = np.eye(3)
        axes = []
        for j in self.path:
            rot = rot @ j["rot"]
            if j["type"] in ("revolute", "continuous", "prismatic"):
                axes.append(rot @ (j["axis"] / np.linalg.norm(j["axis"])))
                if j["type"] != "prismatic":
                    rot = rot @ axis_angle(j["axis"], values[j["name"]])
        return np.array(axes)

    def _subtree(self, link):
        out, stack = [], [link]
        while stack:
            l = stack.pop()
            out.append(l)
            stack.extend(j["child"] for j in self.children.get(l, []))
        return out
