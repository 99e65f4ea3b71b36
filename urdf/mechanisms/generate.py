#!/usr/bin/env python3
"""Writes the paper's ten mechanisms (Jain & Kemp ICRA 2010, sec. IX, Table I) as URDF files.

The URDF files in this directory are the source the simulation reads; this script only keeps the
ten of them (and the recessed-handle examples in `recessed/`) consistent (run it after editing the table below: `python3 urdf/mechanisms/generate.py`).
A new mechanism can be added by writing a URDF file by hand in the same form (see docs/simulation.md,
"Mechanisms").

`python3 urdf/mechanisms/generate.py --random N --seed S --out DIR` writes N unseen doors and
drawers instead, drawn from a seeded generator (the same seed gives the same files): 70 % doors
(hinge on either side, hinge-to-handle radius 0.25-0.85 m, opening limit 100-125 deg, friction,
damping, a closing spring on a third of them), 30 % drawers (travel 0.35-0.60 m); handle heights
0.55-1.10 m (the torso lift's reach at the best hook height: below 0.55 m the torso cannot go low
enough); vertical bars hooked LEFT, horizontal bars hooked UP, bar lengths 0.10-0.40 m.
`--recessed F` (default 0.3) makes that fraction of them recessed handles (a slot 9-12 cm wide
along the hook direction, as long as the bar would have been, with a pocket reaching 5 cm under
the lip), drawn from a second seeded stream so that the mechanisms themselves stay those of the
same seed without recesses.

Mechanism frame (the root link `cabinet`): origin at the centre of the handle bar where the hook
sits (the grasp point) with the mechanism closed; x into the mechanism (normal to its front
surface, away from the robot), z up, y = z x x (to the robot's left). Units: m, kg, rad, N, Nm, s.
For a recessed handle the grasp point is the middle of the lip's edge: half the panel's thickness
behind its front face and half of it (`bar_radius`) beyond the slot's edge along the hook
direction, so that the hook holds the lip as it would hold a bar of that radius.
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

# A recessed handle (paper sec. VIII-C: the hooking "works for recessed handles too"): a slot
# through the front panel, a pocket behind it that reaches under the panel on the hook side (the
# lip the finger catches), no bar. Sized for the hook of urdf/epc_robot.urdf: its front face is
# 58 mm long along the finger (shank 16 mm + finger 42 mm) and must drop into the slot whole; the
# finger (14 mm thick) must fit behind the panel, and reach 42 mm under the lip.
RECESS_DEPTH = 0.022    # the pocket behind the panel's back face (m): the 14 mm finger + 8 mm of air
RECESS_UNDERCUT = 0.05  # the pocket under the lip beyond the slot's edge (m)
RECESS_WALL = 0.006     # the pocket's walls (m)
RECESS_MARGIN = 0.03    # panel beyond the pocket on every side (m)
RECESS_RGBA = "0.25 0.24 0.22 1"  # the pocket's inside: dark (it reads as the handle in the image)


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


# Recessed-handle examples beside the paper's ten (urdf/mechanisms/recessed/; not in Table I):
# rows as above, then the slot's width along the hook direction (m); the bar length is the pocket's.
RECESSED = [
    ("recessed_right_door", "Recessed Right Door", "rotary", 0.45, "right", "left", "z", 0.20, 4.0, 0.4, 0.3, 0.0, math.radians(110), 0.70, "not in the paper", 0.10),
    ("recessed_left_door", "Recessed Left Door", "rotary", 0.40, "left", "up", "y", 0.20, 3.5, 0.3, 0.3, 0.0, math.radians(115), 0.60, "not in the paper", 0.10),
    ("recessed_drawer", "Recessed Drawer", "prismatic", 0.45, None, "up", "y", 0.20, 5.0, 4.0, 5.0, 0.0, 0.45, 0.20, "not in the paper", 0.10),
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


def box_xml(name, lo, hi, rgba=None, collide=True):
    """A box from corner `lo` to corner `hi` (x, y, z in its link's frame), visual and collision."""
    c = [(a + b) / 2.0 for a, b in zip(lo, hi)]
    size = [b - a for a, b in zip(lo, hi)]
    o = f'<origin xyz="{f(c[0])} {f(c[1])} {f(c[2])}" rpy="0 0 0"/>'
    g = f'<geometry><box size="{f(size[0])} {f(size[1])} {f(size[2])}"/></geometry>'
    mat = f'<material name="recess"><color rgba="{rgba}"/></material>' if rgba else ""
    out = [f'    <visual name="{name}">{o}{g}{mat}</visual>']
    if collide:
        out.append(f'    <collision name="{name}">{o}{g}</collision>')
    return out


def recess_boxes(hook, length, slot):
    """A recessed handle in the mechanism frame (module docs): the slot through the panel as
    ((y0, y1), (z0, z1)), and the pocket's walls as (name, lo, hi) boxes. The hook direction d is
    +y for hook LEFT, +z for hook UP; the pocket's length runs along the other axis e."""
    r = PANEL_T / 2.0
    d0, d1 = -r - slot, -r + RECESS_UNDERCUT     # the cavity along d (the slot is d0 .. -r)
    e0, e1 = -length / 2.0, length / 2.0
    x0, x1 = r, r + RECESS_DEPTH                  # behind the panel's back face
    w = RECESS_WALL
    # (name, x range, d range, e range)
    walls = [
        ("pocket_back", (x1, x1 + w), (d0 - w, d1 + w), (e0 - w, e1 + w)),
        ("pocket_wall0", (x0, x1), (d0 - w, d0), (e0, e1)),
        ("pocket_lip_wall", (x0, x1), (d1, d1 + w), (e0, e1)),
        ("pocket_side0", (x0, x1), (d0 - w, d1 + w), (e0 - w, e0)),
        ("pocket_side1", (x0, x1), (d0 - w, d1 + w), (e1, e1 + w)),
    ]
    d_is_y = hook == "left"
    boxes = []
    for name, xr, dr, er in walls:
        yr, zr = (dr, er) if d_is_y else (er, dr)
        boxes.append((name, (xr[0], yr[0], zr[0]), (xr[1], yr[1], zr[1])))
    hole = ((d0, -r), (e0, e1)) if d_is_y else ((e0, e1), (d0, -r))
    return hole, boxes


def panel_with_hole(name, x_range, y_range, z_range, hole, shift):
    """The panel's boxes (x_range thick, spanning y_range x z_range in the mechanism frame) around
    `hole` ((y0, y1), (z0, z1)), or one box without a hole; `shift` is the link frame's origin in
    the mechanism frame."""
    def box(n, lo, hi):
        return box_xml(n, [a - o for a, o in zip(lo, shift)], [b - o for b, o in zip(hi, shift)])
    (x0, x1), (y0, y1), (z0, z1) = x_range, y_range, z_range
    if hole is None:
        return box(name, (x0, y0, z0), (x1, y1, z1))
    (hy0, hy1), (hz0, hz1) = hole
    assert y0 < hy0 < hy1 < y1 and z0 < hz0 < hz1 < z1, (y_range, z_range, hole)
    return (box(f"{name}_below", (x0, y0, z0), (x1, y1, hz0)) + box(f"{name}_above", (x0, y0, hz1), (x1, y1, z1))
            + box(f"{name}_right", (x0, y0, hz0), (x1, hy0, hz1)) + box(f"{name}_left", (x0, hy1, hz0), (x1, y1, hz1)))


def write(m, out=HERE, handle_height=None, recess=None):
    """Writes mechanism row `m` to `out`; `recess` (the slot's width along the hook direction, m)
    makes its handle a recessed one of the row's bar length instead of the bar."""
    (name, paper, kind, size, side, hook, bar_axis, bar_len, mass, friction, damping, spring, limit, height, table) = m
    if handle_height is None:
        handle_height = 0.95 if kind == "rotary" else 0.80
    # The panel's front face along x in the mechanism frame: behind the bar's standoff, or through
    # the grasp point's half a panel in front of it for a recess.
    front_x = STANDOFF if recess is None else -PANEL_T / 2.0
    hole, pocket = recess_boxes(hook, bar_len, recess) if recess is not None else (None, [])
    lines = ['<?xml version="1.0"?>']
    handle_desc = "" if recess is None else f", a recessed handle (slot {recess * 100:.1f} cm x {bar_len * 100:.1f} cm)"
    if kind == "rotary":
        ry = math.sqrt(size * size - front_x * front_x)
        hinge_y = -ry if side == "right" else ry
        axis = "0 0 1" if side == "right" else "0 0 -1"
        desc = (f"{paper}: a cabinet door hinged on the robot's {side}, hinge-to-handle radius {size} m "
                f"(hinge axis to the {'bar centre' if recess is None else 'grasp point'}), opening limit {math.degrees(limit):.0f} deg{handle_desc}")
        units = ("Nm", "Nms/rad", "Nm/rad")
    else:
        desc = f"{paper}: a drawer pulled straight out towards the robot, travel {size} m{handle_desc}"
        units = ("N", "Ns/m", "N/m")
    handle_attr = "" if recess is None else ' handle="recessed"'
    bar_radius = BAR_RADIUS if recess is None else PANEL_T / 2.0
    lines += [
        f"<!-- {desc}. Paper Table I (mean pulled, estimated radius): {table}.",
        f"     Generated by urdf/mechanisms/generate.py; the mechanism frame is the root link `cabinet`:",
        "     origin at the handle bar centre (grasp point) when closed, x into the mechanism, z up." if recess is None else
        "     origin at the grasp point (the middle of the lip's edge) when closed, x into the mechanism, z up.",
        f"     Friction {friction} {units[0]} (Coulomb, URDF dynamics friction), damping {damping} {units[1]},",
        f"     closing spring {spring} {units[2]} (rest at closed). -->",
        f'<robot name="{name}">',
        f'  <epc_mechanism paper_name="{paper}" joint="{"hinge" if kind == "rotary" else "slide"}" grasp_link="handle_grasp"'
        f' hook="{hook}"{handle_attr} bar_radius="{f(bar_radius)}" spring_stiffness="{f(spring)}" spring_rest="0" handle_height="{f(handle_height)}"/>',
    ]
    # The front's extent in the mechanism frame: y across, z up; a pocket gets RECESS_MARGIN of panel around it.
    ys = [lo[1] for _, lo, _ in pocket] + [hi[1] for _, _, hi in pocket]
    zs = [lo[2] for _, lo, _ in pocket] + [hi[2] for _, _, hi in pocket]
    if kind == "rotary":
        y_free = EDGE if side == "right" else -EDGE
        if pocket:
            y_free = max(y_free, max(ys) + RECESS_MARGIN) if side == "right" else min(y_free, min(ys) - RECESS_MARGIN)
            near_hinge = min(ys) - hinge_y if side == "right" else hinge_y - max(ys)
            assert near_hinge >= RECESS_MARGIN, f"{name}: the pocket reaches within {near_hinge:.3f} m of the hinge"
        front_y = (min(hinge_y, y_free), max(hinge_y, y_free))
    else:
        front_y = (-0.45 / 2.0, 0.45 / 2.0)
        if pocket:
            assert min(ys) - RECESS_MARGIN >= front_y[0] and max(ys) + RECESS_MARGIN <= front_y[1], f"{name}: pocket too long"
    front_z = (-height / 2.0, height / 2.0)
    if pocket:
        front_z = (min(front_z[0], min(zs) - RECESS_MARGIN), max(front_z[1], max(zs) + RECESS_MARGIN))
    panel_h = front_z[1] - front_z[0]
    zc = (front_z[0] + front_z[1]) / 2.0
    lines += ['  <link name="cabinet">']
    lines += carcass_visuals(front_x + PANEL_T + 0.002, front_y[0], front_y[1], front_z[0], front_z[1])
    lines += ["  </link>"]
    if kind == "rotary":
        # Door link frame on the hinge axis; panel from the hinge (y = 0) towards the free edge.
        width = front_y[1] - front_y[0]
        sgn = 1.0 if side == "right" else -1.0
        cy = sgn * width / 2.0
        cx = PANEL_T / 2.0
        ixx, iyy, izz = box_inertia(mass, PANEL_T, width, panel_h)
        izz_h = izz + mass * (cx * cx + cy * cy)  # documented only; URDF gives it about the COM
        lines += [
            '  <joint name="hinge" type="revolute">',
            '    <parent link="cabinet"/><child link="door"/>',
            f'    <origin xyz="{f(front_x)} {f(hinge_y)} 0" rpy="0 0 0"/>',
            f'    <axis xyz="{axis}"/>',
            f'    <limit lower="0" upper="{f(limit)}" effort="200" velocity="3"/>',
            f'    <dynamics damping="{f(damping)}" friction="{f(friction)}"/>',
            "  </joint>",
            f'  <!-- panel {f(width)} x {f(panel_h)} x {PANEL_T} m, {mass} kg; inertia about the hinge {izz_h:.3f} kg m^2 -->',
            '  <link name="door">',
            f'    <inertial><origin xyz="{f(cx)} {f(cy)} {f(zc)}" rpy="0 0 0"/><mass value="{f(mass)}"/>'
            f'<inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/></inertial>',
        ]
        if hole is None:
            lines += [
                f'    <visual name="panel"><origin xyz="{f(cx)} {f(cy)} 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></visual>',
                f'    <collision name="panel"><origin xyz="{f(cx)} {f(cy)} 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></collision>',
            ]
        else:
            lines += panel_with_hole("panel", (front_x, front_x + PANEL_T), front_y, front_z, hole, (front_x, hinge_y, 0.0))
        lines += [
            "  </link>",
            '  <joint name="handle_joint" type="fixed">',
            '    <parent link="door"/><child link="handle"/>',
            f'    <origin xyz="{f(-front_x)} {f(-hinge_y)} 0" rpy="0 0 0"/>',
            "  </joint>",
        ]
    else:
        width = 0.45
        depth = 0.45
        ixx, iyy, izz = box_inertia(mass, depth, width, panel_h)
        lines += [
            '  <joint name="slide" type="prismatic">',
            '    <parent link="cabinet"/><child link="drawer"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>',
            '    <axis xyz="-1 0 0"/>',
            f'    <limit lower="0" upper="{f(limit)}" effort="500" velocity="1"/>',
            f'    <dynamics damping="{f(damping)}" friction="{f(friction)}"/>',
            "  </joint>",
            f'  <!-- drawer {depth} x {width} x {f(panel_h)} m, {mass} kg; only its front panel collides -->',
            '  <link name="drawer">',
            f'    <inertial><origin xyz="{f(front_x + depth / 2)} 0 {f(zc)}" rpy="0 0 0"/><mass value="{f(mass)}"/>'
            f'<inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/></inertial>',
        ]
        if hole is None:
            lines += [
                f'    <visual name="front"><origin xyz="{f(STANDOFF + PANEL_T / 2)} 0 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></visual>',
                f'    <collision name="front"><origin xyz="{f(STANDOFF + PANEL_T / 2)} 0 0" rpy="0 0 0"/><geometry><box size="{f(PANEL_T)} {f(width)} {f(height)}"/></geometry></collision>',
            ]
        else:
            lines += panel_with_hole("front", (front_x, front_x + PANEL_T), front_y, front_z, hole, (0.0, 0.0, 0.0))
        lines += [
            "  </link>",
            '  <joint name="handle_joint" type="fixed">',
            '    <parent link="drawer"/><child link="handle"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>',
            "  </joint>",
        ]
    if recess is None:
        lines += handle_link(bar_axis, bar_len)
    else:
        lines += [
            '  <link name="handle">',
            '    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.15"/>'
            '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>',
        ]
        for n, lo, hi in pocket:
            lines += box_xml(n, lo, hi, RECESS_RGBA)
        lines += ["  </link>"]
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


def random_mechanisms(n, seed, recessed=0.0):
    """n (row, handle height, recess) triples drawn from the ranges of the module docs with `seed`;
    `recessed` of them (a fraction) get a recessed handle (recess = its slot width, else None),
    decided by a second stream so the rows are those of `seed` whatever `recessed` is."""
    rng = random.Random(seed)
    recess_rng = random.Random(f"recess-{seed}")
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
        recess = round(recess_rng.uniform(0.09, 0.12), 3) if recess_rng.random() < recessed else None
        out.append((row, height, recess))
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=0, help="write this many generated mechanisms instead of the ten")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=pathlib.Path, default=None, help="directory for --random (default: this one)")
    ap.add_argument("--recessed", type=float, default=0.3, help="fraction of --random with a recessed handle (default 0.3)")
    args = ap.parse_args()
    if args.random > 0:
        out = args.out or HERE
        out.mkdir(parents=True, exist_ok=True)
        rows = random_mechanisms(args.random, args.seed, args.recessed)
        for row, height, recess in rows:
            write(row, out, height, recess)
        n_recessed = sum(r is not None for _, _, r in rows)
        print(f"wrote {args.random} generated mechanisms (seed {args.seed}, {n_recessed} recessed) to {out}")
    else:
        for m in MECHANISMS:
            write(m)
        (HERE / "recessed").mkdir(exist_ok=True)
        for m in RECESSED:
            write(m[:-1], HERE / "recessed", recess=m[-1])
        print(f"wrote {len(MECHANISMS)} mechanisms to {HERE} and {len(RECESSED)} to {HERE / 'recessed'}")
