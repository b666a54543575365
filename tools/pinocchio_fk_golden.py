#!/usr/bin/env python3
"""Golden forward kinematics for tests/it/robot_fk.rs, computed with pinocchio.

Setup (once):   pip install pin example-robot-data numpy
Run from the repository root:

    python3 tools/pinocchio_fk_golden.py

Writes tests/data/robot/pinocchio_fk_golden.json with, for each URDF below
(our assets/panda/panda.urdf and the franka_ros Panda shipped in
../shared/reference/example-robot-data), 24 random configurations (numpy
default_rng(seed=20261213), uniform within the joint limits) and, for each, the
pose of every link in the URDF root frame (row-major 4x4, from
pinocchio.updateFramePlacements) plus the 6x7 world-aligned Jacobian of the
panda_link8 origin (pinocchio.getFrameJacobian, LOCAL_WORLD_ALIGNED; rows are
linear xyz then angular xyz).

`q` holds the movable non-mimic joints in chain order (7 arm joints, then
panda_finger_joint1); panda_finger_joint2 mimics joint1 (multiplier 1,
offset 0), which pinocchio is told by giving it the same value.

Only the kinematic part of each URDF is handed to pinocchio (visual and
collision elements are stripped), so urdfdom neither needs the meshes nor
complains about <capsule>, which it does not know.
"""
import json
import os
import re

import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared")
URDFS = {
    "vtla": ("assets/panda/panda.urdf", os.path.join(ROOT, "assets", "panda", "panda.urdf")),
    "franka_ros": (
        "../shared/reference/example-robot-data/robots/panda_description/urdf/panda.urdf",
        os.path.join(SHARED, "reference", "example-robot-data", "robots", "panda_description", "urdf", "panda.urdf"),
    ),
}
N = 24
SEED = 20261213


def kinematic_xml(path):
    text = open(path).read()
    return re.sub(r"<(visual|collision)\b.*?</\1>", "", text, flags=re.S)


def golden(path, rng):
    model = pin.buildModelFromXML(kinematic_xml(path))
    data = model.createData()
    arm = [model.getJointId("panda_joint%d" % i) for i in range(1, 8)]
    f1 = model.getJointId("panda_finger_joint1")
    f2 = model.getJointId("panda_finger_joint2")
    lo = model.lowerPositionLimit
    hi = model.upperPositionLimit
    links = [f for f in model.frames if f.type == pin.FrameType.BODY]
    link8 = model.getFrameId("panda_link8")
    out = []
    for _ in range(N):
        q = pin.neutral(model)
        ours = []
        for j in arm + [f1]:
            i = model.joints[j].idx_q
            q[i] = rng.uniform(lo[i], hi[i])
            ours.append(float(q[i]))
        q[model.joints[f2].idx_q] = q[model.joints[f1].idx_q]
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        frames = {}
        for fr in links:
            fid = model.getFrameId(fr.name)
            frames[fr.name] = [float(x) for x in data.oMf[fid].homogeneous.reshape(-1)]
        jac = pin.getFrameJacobian(model, data, link8, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        cols = [model.joints[j].idx_v for j in arm]
        out.append(
            {
                "q": ours,
                "frames": frames,
                "jacobian_link8": [[float(jac[r, c]) for c in cols] for r in range(6)],
            }
        )
    return out


def main():
    rng = np.random.default_rng(SEED)
    doc = {
        "generator": "tools/pinocchio_fk_golden.py",
        "pinocchio_version": pin.__version__,
        "seed": SEED,
        "q_order": ["panda_joint%d" % i for i in range(1, 8)] + ["panda_finger_joint1"],
        "robots": {},
    }
    for key, (rel, path) in URDFS.items():
        doc["robots"][key] = {"urdf": rel, "configs": golden(path, rng)}
    dst = os.path.join(ROOT, "tests", "data", "robot", "pinocchio_fk_golden.json")
    with open(dst, "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    print("wrote", dst)


if __name__ == "__main__":
    main()
