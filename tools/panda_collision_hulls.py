#!/usr/bin/env python3
"""Write assets/panda/collision_hulls.json: the points whose convex hulls are the
Panda's collision geometry (`vtla::robot::Robot::panda`).

Run from the repository root (plain Python 3, no packages needed), with the
example-robot-data checkout (robots/panda_description: franka_ros' Panda,
Apache-2.0) as the argument:

    python3 tools/panda_collision_hulls.py ../shared/reference/example-robot-data

For every link of robots/panda_description/urdf/panda.urdf, the points of each
<collision> element in the link frame: every vertex of a mesh (binary STL) and
the eight corners of a box, moved by the element's <origin>. The Rust side
takes the convex hull of each link's points (parry), so every vertex of
every collision mesh lies in the collision model (a test checks it against
the meshes themselves).
"""
import json
import math
import os
import struct
import sys
import xml.etree.ElementTree as ET

URDF = "robots/panda_description/urdf/panda.urdf"
PACKAGE = "package://example-robot-data/"


def rpy_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    # URDF: R = Rz(yaw) Ry(pitch) Rx(roll)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


def stl_vertices(path):
    with open(path, "rb") as fh:
        data = fh.read()
    (n,) = struct.unpack_from("<I", data, 80)
    if len(data) != 84 + 50 * n:
        raise SystemExit("%s: not a binary STL of %d triangles" % (path, n))
    out = set()
    for i in range(n):
        f = struct.unpack_from("<12f", data, 84 + 50 * i)
        out.update([tuple(f[3:6]), tuple(f[6:9]), tuple(f[9:12])])
    return sorted(out)


def floats(text, default):
    return [float(x) for x in text.split()] if text else default


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    erd = sys.argv[1]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    tree = ET.parse(os.path.join(erd, URDF))
    links = {}
    for link in tree.getroot().findall("link"):
        points = []
        for col in link.findall("collision"):
            origin = col.find("origin")
            xyz = floats(origin.get("xyz") if origin is not None else None, [0.0, 0.0, 0.0])
            rot = rpy_matrix(*floats(origin.get("rpy") if origin is not None else None, [0.0, 0.0, 0.0]))
            geom = col.find("geometry")
            mesh, box = geom.find("mesh"), geom.find("box")
            if mesh is not None:
                name = mesh.get("filename")
                if not name.startswith(PACKAGE):
                    raise SystemExit("unexpected mesh path %s" % name)
                local = stl_vertices(os.path.join(erd, name[len(PACKAGE):]))
            elif box is not None:
                sx, sy, sz = floats(box.get("size"), None)
                local = [
                    (a * sx / 2, b * sy / 2, c * sz / 2) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)
                ]
            else:
                raise SystemExit("%s: collision geometry other than a mesh or box" % link.get("name"))
            for v in local:
                points.append(
                    [round(sum(rot[i][k] * v[k] for k in range(3)) + xyz[i], 7) for i in range(3)]
                )
        if points:
            links[link.get("name")] = points
    out = {
        "source": "franka_ros franka_description (Apache-2.0), as packaged by example-robot-data: "
        "the vertices of the collision meshes and the corners of the collision boxes of " + URDF,
        "frame": "each link's frame, metres",
        "links": links,
    }
    path = os.path.join(root, "assets", "panda", "collision_hulls.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=None, separators=(",", ":"))
        fh.write("\n")
    print("wrote", path, {k: len(v) for k, v in links.items()})


if __name__ == "__main__":
    main()
