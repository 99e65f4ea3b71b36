#!/usr/bin/env python3
"""Writes the paper's ten mechanisms (Jain & Kemp ICRA 2010, sec. IX, Table I) as URDF files.

The URDF files in this directory are the source the simulation reads; this script only keeps the
ten of them consistent (run it after editing the table below: `python3 urdf/mechanisms/generate.py`).
A new mechanism can be added by writing a URDF file by hand in the same form (see docs/simulation.md,
"Mechanisms").

`python3 urdf/mechanisms/generate.py --random N --seed S --out DIR` writes N unseen doors and
drawers instead, drawn from a seeded generator (the same seed gives the same files): 70 % doors
(hinge on either side, hinge-to-handle radius 0.25-0.85 m, opening limit 100-125 deg, friction,
damping, a closing spring on a third of them), 30 % drawers (travel 0.35-0.60 m); handle heights
0.55-1.10 m (the torso lift's reach at the best hook height: below 0.55 m the torso cannot go low
enough); vertical bars hooked LEFT, horizontal bars hooked UP, bar lengths 0.10-0.40 m.

Mechanism frame (the root link `cabinet`): origin at the centre of the handle bar where the hook
sits (the grasp point) with the mechanism closed; x into the mechanism (normal to its front
surface, away from the robot), z up, y = z x x (to the robot's left). Units: m, kg, rad, N, Nm, s.
"""
import argparse
import math
import pathlib
import random

HERE = pathlib.Path(__file__).resolve().parent

BAR_RADIUS = 0.008      # handle bar radius (m)
STANDOFF = 0.045        # bar centre to the front surface (m)
PANEL_T = 0.018         # panel thickness (m)
POST = 0.012            # square standoff post side (m)
EDGE = 0.05             # panel beyond the handle on the free side (m)
CARCASS_DEPTH = 0.40    # cabinet body behind the front (m); seen by the sensors, no collision
BOARD_T = 0.018         # cabinet board thickness (m)
CARCASS_RGBA = "0.86 0.84 0.80 1"  # white laminate


def carcass_visuals(x0, y0, y1, z0, z1):
    """The cabinet body behind a front spanning y0..y1, z0..z1 whose back face is at x0: two
    sides, top, bottom and back boards, visual only (the sensors see them; the physics does not:
    nothing the robot does reaches behind the front)."""
    x1 = x0 + CARCASS_DEPTH
    xc, dx = (x0 + x1) / 2.0, x1 - x0
    yc, dy = (y0 + y1) / 2.0, y1 - y0
    zc, dz = (z0 + z1) / 2.0, z1 - z0
    boards = [
        ("side0", xc, y0 + BOARD_T / 2, zc, dx, BOARD_T, dz),
        ("side1", xc, y1 - BOARD_T / 2, zc, dx, BOARD_T, dz),
        ("top", xc, yc, z1 - BOARD_T / 2, dx, dy, BOARD_T),
        ("bottom", xc, yc, z0 + BOARD_T / 2, dx, dy, BOARD_T),
        ("back", x1 - BOARD_T / 2, yc, zc, BOARD_T, dy, dz),
    ]
    out = []
    for n, x, y, z, sx, sy, sz in boards:
        out.append(
            f'    <visual name="carcass_{n}"><origin xyz="{f(x)} {f(y)} {f(z)}" rpy="0 0 0"/>'
            f'<geometry><box size="{f(sx)} {f(sy)} {f(sz)}"/></geometry>'
            f'<material name="carcass"><color rgba="{CARCASS_RGBA}"/></material></visual>'
        )
    return out

# name, paper name, kind, radius or travel (m), hinge side, hook, bar axis, bar length (m),
# mass (kg), friction (Nm or N), damping (Nms/rad or Ns/m), closing spring (Nm/rad or N/m),
# opening limit (rad or m), panel height (m), Table I (pulled, radius) for the comment
MECHANISMS = [
    ("right_door_1", "Right Door 1", "rotary", 0.37, "right", "left", "z", 0.12, 3.5, 0.4, 0.3, 0.0, math.radians(115), 0.70, "85.0 deg, 0.37 m"),
    ("right_door_2", "Right Door 2", "rotary", 0.55, "right", "up", "y", 0.40, 6.0, 0.8, 0.5, 1.5, math.radians(110), 0.90, "67.5 deg, 1.77 m (hook slid along the long bar)"),
    ("right_door_3", "Right Door 3", "rotary", 0.58, "right", "left", "z", 0.16, 5.0, 0.6, 0.4, 0.0, math.radians(110), 0.80, "75.0 deg, 0.58 m"),
    ("right_door_4", "Right Door 4", "rotary", 0.40, "right", "up", "y", 0.12, 3.0, 0.3, 0.3, 0.0, math.radians(115), 0.60, "85.0 deg, 0.40 m"),
    ("left_door_1", "Left Door 1", "rotary", 0.33, "left", "left", "z", 0.14, 3.0, 0.3, 0.3, 0.0, math.radians(120), 0.60, "83.8 deg, 0.33 m"),
    ("left_door_2", "Left Door 2", "rotary", 0.47, "left", "left", "z", 0.20, 4.5, 0.5, 0.3, 0.0, math.radians(120), 0.75, "103.8 deg, 0.47 m"),
    ("left_door_3", "Left Door 3", "rotary", 0.33, "left", "up", "y", 0.10, 2.5, 0.3, 0.2, 1.0, math.radians(120), 0.55, "93.3 deg, 0.33 m"),
    ("drawer_1", "Drawer 1", "prismatic", 0.50, None, "up", "y", 0.15, 5.0, 4.0, 5.0, 0.0, 0.50, 0.20, "0.44 m"),
    ("drawer_2", "Drawer 2", "prismatic", 0.55, None, "up", "y", 0.20, 8.0, 6.0, 8.0, 0.0, 0.55, 0.25, "0.48 m"),
    ("drawer_3", "Drawer 3", "prismatic", 0.45, None, "up", "y", 0.12, 3.0, 3.0, 4.0, 0.0, 0.45, 0.18, "0.39 m"),
]


def box_inertia(m, x, y, z):
    return (m * (y * y + z * z) / 12.0, m * (x * x + z * z) / 12.0, m * (x * x + y * y) / 12.0)


def f(v):
    return f"{v:.6g}"


def handle_link(bar_axis, length):
    """Bar (cylinder) along y or z through the origin, two posts from its ends to the surface."""
    half = length / 2.0
    if bar_axis == "y":
        bar_rpy = f"{f(math.pi / 2)} 0 0"  # cylinder z -> y
        posts = [(0.0, s * half, 0.0) for s in (-1, 1)]
    else:
        bar_rpy = "0 0 0"
        posts = [(0.0, 0.0, s * half) for s in (-1, 1)]
    px = STANDOFF / 2.0
    out = [
        '  <link name="handle">',
        '    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.15"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>',
        f'    <visual name="bar"><origin xyz="0 0 0" rpy="{bar_rpy}"/><geometry><cylinder radius="{f(BAR_RADIUS)}" length="{f(length + POST)}"/></geometry></visual>',
        f'    <collision name="bar"><origin xyz="0 0 0" rpy="{bar_rpy}"/><geometry><cylinder radius="{f(BAR_RADIUS)}" length="{f(length + POST)}"/></geometry></collision>',
    ]
    for i, (_, y, z) in enumerate(posts):
        g = f'<geometry><box size="{f(STANDOFF)} {f(POST)} {f(POST)}"/></geometry>'
        o = f'<origin xyz="{f(px)} {f(y)} {f(z)}" rpy="0 0 0"/>'
        out.append(f'    <visual name="post{i}">{o}{g}</visual>')
        out.append(f'    <collision name="post{i}">{o}{g}</collision>')
    out.append("  </link>")
    return out


def write(m, out=HERE, handle_height=None):
    (name, paper, kind, size, side, hook, bar_axis, bar_len, mass, friction, damping, spring, limit, height, table) = m
    if handle_height is None:
        handle_height = 0.95 if kind == "rotary" else 0.80
    lines = ['<?xml version="1.0"?>']
    if kind == "rotary":
        ry = math.sqrt(size * size - STANDOFF * STANDOFF)
        hinge_y = -ry if side == "right" else ry
        axis = "0 0 1" if side == "right" else "0 0 -1"
        width = ry + EDGE
        desc = (f"{paper}: a cabinet door hinged on the robot's {side}, hinge-to-handle radius {size} m "
                f"(hinge axis to the bar centre), opening limit {math.degrees(limit):.0f} deg")
        units = ("Nm", "Nms/rad", "Nm/rad")
    else:
        desc = f"{paper}: a drawer pulled straight out towards the robot, travel {size} m"
        units = ("N", "Ns/m", "N/m")
    lines += [
        f"<!-- {desc}. Paper Table I (mean pulled, estimated radius): {table}.",
        f"     Generated by urdf/mechanisms/generate.py; the mechanism frame is the root link `cabinet`:",
        "     origin at the handle bar centre (grasp point) when closed, x into the mechanism, z up.",
        f"     Friction {friction} {units[0]} (Coulomb, URDF dynamics friction), damping {damping} {units[1]},",
        f"     closing spring {spring} {units[2]} (rest at closed). -->",
        f'<robot name="{name}">',
        f'  <epc_mechanism paper_name="{paper}" joint="{"hinge" if kind == "rotary" else "slide"}" grasp_link="handle_grasp"'
        f' hook="{hook}" bar_radius="{f(BAR_RADIUS)}" spring_stiffness="{f(spring)}" spring_rest="0" handle_height="{f(handle_height)}"/>',
    ]
    if kind == "rotary":
        ry0 = math.sqrt(size * size - STANDOFF * STANDOFF)
        y_hinge = -ry0 if side == "right" else ry0
        y_free = EDGE if side == "right" else -EDGE
        front_y = (min(y_hinge, y_free), max(y_hinge, y_free))
    else:
        front_y = (-0.45 / 2.0, 0.45 / 2.0)
    lines += ['  <link name="cabinet">']
    lines += carcass_visuals(STANDOFF + PANEL_T + 0.002, front_y[0], front_y[1], -height / 2.0, height / 2.0)
    lines += ["  </link>"]
    if kind == "rotary":
        # Door link frame on the hinge axis; panel from the hinge (y = 0) towards the free edge.
        sgn = 1.0 if side == "right" else -1.0
        cy = sgn * width / 2.0
        cx = PANEL_T / 2.0
        ixx, iyy, izz = box_inertia(mass, PANEL_T, width, height)
        izz_h = izz + mass * (cx * cx + cy * cy)  # documented only; URDF gives it about the COM
        lines += [
            '  <joint name="hinge" type="revolute">',
            '    <parent link="cabinet"/><child link="door"/>',
            f'    <origin xyz="{f(STANDOFF)} {f(hinge_y)} 0" rpy="0 0 0"/>',
            f'    <axis xyz="{axis}"/>',
            f'    <limit lower="0" upper="{f(limit)}" effort="200" velocity="3"/>',
            f'    <dynamics damping="{f(damping)}" friction="{f(friction)}"/>',
            "  </joint>",
            f'  <!-- panel {f(width)} x {f(height)} x {PANEL_T} m, {mass} kg; inertia about the hinge {izz_h:.3f} kg m^2 -->',
            '  <link name="door">',
            f'    <inertial><origin xyz="{f(cx)} {f(cy)} 0" rpy="0 0 0"/><mass value="{f(mass)}"/>'
            f'<inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/></inertial>',
            f'    <visual name="panel"><origin xyz="{f(cx)} {f(cy)} 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></visual>',
            f'    <collision name="panel"><origin xyz="{f(cx)} {f(cy)} 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></collision>',
            "  </link>",
            '  <joint name="handle_joint" type="fixed">',
            '    <parent link="door"/><child link="handle"/>',
            f'    <origin xyz="{f(-STANDOFF)} {f(-hinge_y)} 0" rpy="0 0 0"/>',
            "  </joint>",
        ]
    else:
        width = 0.45
        depth = 0.45
        ixx, iyy, izz = box_inertia(mass, depth, width, height)
        lines += [
            '  <joint name="slide" type="prismatic">',
            '    <parent link="cabinet"/><child link="drawer"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>',
            '    <axis xyz="-1 0 0"/>',
            f'    <limit lower="0" upper="{f(limit)}" effort="500" velocity="1"/>',
            f'    <dynamics damping="{f(damping)}" friction="{f(friction)}"/>',
            "  </joint>",
            f'  <!-- drawer {depth} x {width} x {height} m, {mass} kg; only its front panel collides -->',
            '  <link name="drawer">',
            f'    <inertial><origin xyz="{f(STANDOFF + depth / 2)} 0 0" rpy="0 0 0"/><mass value="{f(mass)}"/>'
            f'<inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/></inertial>',
            f'    <visual name="front"><origin xyz="{f(STANDOFF + PANEL_T / 2)} 0 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></visual>',
            f'    <collision name="front"><origin xyz="{f(STANDOFF + PANEL_T / 2)} 0 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></collision>',
            "  </link>",
            '  <joint name="handle_joint" type="fixed">',
            '    <parent link="drawer"/><child link="handle"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>',
            "  </joint>",
        ]
    lines += handle_link(bar_axis, bar_len)
    lines += [
        '  <joint name="grasp_joint" type="fixed">',
        '    <parent link="handle"/><child link="handle_grasp"/>',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        "  </joint>",
        '  <link name="handle_grasp"/>',
        "</robot>",
        "",
    ]
    (out / f"{name}.urdf").write_text("\n".join(lines))


def random_mechanisms(n, seed):
    """n (row, handle height) pairs drawn from the ranges of the module docs with `seed`."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        u = rng.uniform
        height = round(u(0.55, 1.10), 3)
        if rng.random() < 0.7:
            side = rng.choice(["right", "left"])
            bar_axis = rng.choice(["z", "y"])
            hook = "left" if bar_axis == "z" else "up"
            radius = round(u(0.25, 0.85), 3)
            row = (f"gen_{seed}_{i:03d}", f"Generated door {i}", "rotary", radius, side, hook, bar_axis,
                   round(u(0.10, 0.40), 3), round(u(2.0, 8.0), 2), round(u(0.1, 1.0), 2), round(u(0.1, 0.6), 2),
                   round(u(0.5, 2.0), 2) if rng.random() < 1 / 3 else 0.0, math.radians(round(u(100, 125))),
                   round(u(0.45, 0.95), 2), "not in the paper")
        else:
            travel = round(u(0.35, 0.60), 3)
            row = (f"gen_{seed}_{i:03d}", f"Generated drawer {i}", "prismatic", travel, None, "up", "y",
                   round(u(0.10, 0.25), 3), round(u(3.0, 10.0), 2), round(u(2.0, 8.0), 2), round(u(3.0, 10.0), 2),
                   0.0, travel, round(u(0.15, 0.30), 2), "not in the paper")
        out.append((row, height))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=0, help="write this many generated mechanisms instead of the ten")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=pathlib.Path, default=None, help="directory for --random (default: this one)")
    args = ap.parse_args()
    if args.random > 0:
        out = args.out or HERE
        out.mkdir(parents=True, exist_ok=True)
        for row, height in random_mechanisms(args.random, args.seed):
            write(row, out, height)
        print(f"wrote {args.random} generated mechanisms (seed {args.seed}) to {out}")
    else:
        for m in MECHANISMS:
            write(m)
        print(f"wrote {len(MECHANISMS)} mechanisms to {HERE}")
