#!/usr/bin/env python3
"""Write assets/panda/panda.urdf: the Franka Panda with primitive geometry.

Run from the repository root (plain Python 3, no packages needed):

    python3 tools/panda_urdf.py            # writes assets/panda/panda.urdf

Kinematics: the published Panda parameters (docs/reference.md section 3; the same
joint origins, axes and limits as franka_ros' panda.urdf.xacro). Geometry:
capsules, cylinders and boxes fitted by hand to the extents of the franka_ros
collision meshes (meshes/collision/link*.stl), for drawing. Visual geometry =
collision geometry, with colours. They do not enclose the real links (the
meshes are hulls of flat-ended cylinders that reach a few centimetres past
them in places): `vtla::robot::Robot::panda` replaces every collision element
by the convex hull of the real mesh (assets/panda/collision_hulls.json,
written by tools/panda_collision_hulls.py).
"""
import math
import os

PI = math.pi
R = 0.055  # radius of the franka collision capsules

# Joints: name, parent, child, type, xyz, rpy, axis, lower, upper, velocity, effort
JOINTS = [
    ("panda_joint1", "panda_link0", "panda_link1", "revolute", (0, 0, 0.333), (0, 0, 0), -2.8973, 2.8973, 2.1750, 87.0),
    ("panda_joint2", "panda_link1", "panda_link2", "revolute", (0, 0, 0), (-PI / 2, 0, 0), -1.7628, 1.7628, 2.1750, 87.0),
    ("panda_joint3", "panda_link2", "panda_link3", "revolute", (0, -0.316, 0), (PI / 2, 0, 0), -2.8973, 2.8973, 2.1750, 87.0),
    ("panda_joint4", "panda_link3", "panda_link4", "revolute", (0.0825, 0, 0), (PI / 2, 0, 0), -3.0718, -0.0698, 2.1750, 87.0),
    ("panda_joint5", "panda_link4", "panda_link5", "revolute", (-0.0825, 0.384, 0), (-PI / 2, 0, 0), -2.8973, 2.8973, 2.6100, 12.0),
    ("panda_joint6", "panda_link5", "panda_link6", "revolute", (0, 0, 0), (PI / 2, 0, 0), -0.0175, 3.7525, 2.6100, 12.0),
    ("panda_joint7", "panda_link6", "panda_link7", "revolute", (0.088, 0, 0), (PI / 2, 0, 0), -2.8973, 2.8973, 2.6100, 12.0),
]

# Geometry per link: ("capsule", a, b, r) segment end points; ("cyl", centre, rpy, r, length);
# ("box", centre, rpy, size); ("sphere", centre, r).
GEOM = {
    "panda_link0": [
        ("cyl", (0, 0, 0.07), (0, 0, 0), 0.072, 0.14),
        ("box", (-0.077, 0, 0.035), (0, 0, 0), (0.154, 0.154, 0.07)),
        ("box", (-0.041, 0, 0.005), (0, 0, 0), (0.226, 0.19, 0.01)),
    ],
    "panda_link1": [
        ("capsule", (0, 0, -0.137), (0, 0, 0), R),
        ("capsule", (0, 0, 0), (0, -0.074, 0), R),
    ],
    "panda_link2": [
        ("capsule", (0, 0, 0), (0, -0.139, 0), R),
        ("capsule", (0, 0, 0), (0, 0, 0.074), R),
    ],
    "panda_link3": [
        ("capsule", (0, 0, -0.066), (0, 0, -0.01), R),
        ("capsule", (0, 0, -0.03), (0.0825, 0.028, -0.01), 0.05),
        ("capsule", (0.0825, 0, 0), (0.0825, 0.056, 0), R),
    ],
    "panda_link4": [
        ("capsule", (0, 0, 0), (0, 0, 0.056), R),
        ("capsule", (0, 0, 0), (-0.0825, 0.069, 0), R),
    ],
    "panda_link5": [
        ("capsule", (0, 0, -0.21), (0, 0.075, -0.05), R),
        ("capsule", (0, 0.075, -0.05), (0, 0.075, 0.0), R),
    ],
    "panda_link6": [
        ("cyl", (0, 0, 0.02), (0, 0, 0), 0.048, 0.07),
        ("box", (0.044, 0, 0.006), (0, 0, 0), (0.088, 0.09, 0.1)),
        ("capsule", (0.088, -0.006, 0), (0.088, 0.037, 0), 0.045),
    ],
    "panda_link7": [
        ("cyl", (0, 0, 0.0795), (0, 0, 0), 0.044, 0.055),
        ("box", (0.058, 0.058, 0.084), (0, 0, 0), (0.046, 0.046, 0.028)),
    ],
    "panda_link8": [],
    "panda_hand": [
        ("box", (0, 0, 0.028), (0, 0, 0), (0.064, 0.204, 0.076)),
        ("cyl", (0, 0, -0.005), (0, 0, 0), 0.035, 0.01),
    ],
    "panda_leftfinger": [("box", (0, 0.013, 0.027), (0, 0, 0), (0.02, 0.026, 0.054))],
    "panda_rightfinger": [("box", (0, -0.013, 0.027), (0, 0, 0), (0.02, 0.026, 0.054))],
}

COLOUR = {
    "panda_link7": "panda_dark",
    "panda_leftfinger": "panda_dark",
    "panda_rightfinger": "panda_dark",
}


def f(x):
    return repr(float(x)) if abs(x) > 1e-15 else "0"


def v(t):
    return " ".join(f(x) for x in t)


def capsule_pose(a, b):
    """Origin (mid point) and rpy that turn +z into the direction b - a."""
    d = [b[i] - a[i] for i in range(3)]
    n = math.sqrt(sum(x * x for x in d))
    mid = tuple((a[i] + b[i]) / 2 for i in range(3))
    ux, uy, uz = (x / n for x in d)
    # R = Rz(yaw) * Ry(pitch) maps z to (cos(yaw) sin(pitch), sin(yaw) sin(pitch), cos(pitch)).
    pitch = math.acos(max(-1.0, min(1.0, uz)))
    yaw = math.atan2(uy, ux) if abs(pitch) > 1e-12 else 0.0
    return mid, (0.0, pitch, yaw), n


def geometry(g):
    kind = g[0]
    if kind == "capsule":
        mid, rpy, length = capsule_pose(g[1], g[2])
        return mid, rpy, '<capsule radius="%s" length="%s"/>' % (f(g[3]), f(length))
    if kind == "cyl":
        return g[1], g[2], '<cylinder radius="%s" length="%s"/>' % (f(g[3]), f(g[4]))
    if kind == "box":
        return g[1], g[2], '<box size="%s"/>' % v(g[3])
    if kind == "sphere":
        return g[1], (0, 0, 0), '<sphere radius="%s"/>' % f(g[2])
    raise ValueError(kind)


def link(name):
    out = ['  <link name="%s">' % name]
    for g in GEOM[name]:
        xyz, rpy, tag = geometry(g)
        origin = '<origin xyz="%s" rpy="%s"/>' % (v(xyz), v(rpy))
        mat = COLOUR.get(name, "panda_white")
        out.append('    <visual>%s<geometry>%s</geometry><material name="%s"/></visual>' % (origin, tag, mat))
        out.append("    <collision>%s<geometry>%s</geometry></collision>" % (origin, tag))
    out.append("  </link>")
    return "\n".join(out)


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by tools/panda_urdf.py; edit that script, not this file. -->",
        "<!-- Franka Panda: published kinematic parameters, primitive geometry. -->",
        "<!-- vtla's collision model uses the hulls of assets/panda/collision_hulls.json instead of these primitives. -->",
        '<robot name="panda">',
        '  <material name="panda_white"><color rgba="0.92 0.92 0.92 1"/></material>',
        '  <material name="panda_dark"><color rgba="0.2 0.2 0.22 1"/></material>',
        link("panda_link0"),
    ]
    for (name, parent, child, kind, xyz, rpy, lo, hi, vel, eff) in JOINTS:
        lines.append(link(child))
        lines.append(
            '  <joint name="%s" type="%s">\n    <parent link="%s"/>\n    <child link="%s"/>\n'
            '    <origin xyz="%s" rpy="%s"/>\n    <axis xyz="0 0 1"/>\n'
            '    <limit lower="%s" upper="%s" velocity="%s" effort="%s"/>\n  </joint>'
            % (name, kind, parent, child, v(xyz), v(rpy), f(lo), f(hi), f(vel), f(eff))
        )
    lines.append(link("panda_link8"))
    lines.append(
        '  <joint name="panda_joint8" type="fixed">\n    <parent link="panda_link7"/>\n'
        '    <child link="panda_link8"/>\n    <origin xyz="0 0 0.107" rpy="0 0 0"/>\n  </joint>'
    )
    lines.append(link("panda_hand"))
    lines.append(
        '  <joint name="panda_hand_joint" type="fixed">\n    <parent link="panda_link8"/>\n'
        '    <child link="panda_hand"/>\n    <origin xyz="0 0 0" rpy="0 0 %s"/>\n  </joint>' % f(-PI / 4)
    )
    for side, axis, mimic in (("left", "0 1 0", ""), ("right", "0 -1 0", '\n    <mimic joint="panda_finger_joint1" multiplier="1" offset="0"/>')):
        j = "1" if side == "left" else "2"
        lines.append(link("panda_%sfinger" % side))
        lines.append(
            '  <joint name="panda_finger_joint%s" type="prismatic">\n    <parent link="panda_hand"/>\n'
            '    <child link="panda_%sfinger"/>\n    <origin xyz="0 0 0.0584" rpy="0 0 0"/>\n'
            '    <axis xyz="%s"/>\n    <limit lower="0" upper="0.04" velocity="0.2" effort="100"/>%s\n  </joint>'
            % (j, side, axis, mimic)
        )
    lines.append("</robot>")
    path = os.path.join(root, "assets", "panda", "panda.urdf")
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
