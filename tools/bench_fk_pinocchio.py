#!/usr/bin/env python3
"""pinocchio FK+Jacobian timing from Python, for tools/bench-fk.

Setup: pip install pin numpy. Run: python3 tools/bench_fk_pinocchio.py URDF
Prints lines `pinocchio_python fk_ns X` and `pinocchio_python fk_jacobian_ns Y`:
per configuration, the same deterministic sweep of 1024 configurations as
benches/fk.rs, fingers at 0. "fk" = forwardKinematics + updateFramePlacements
(all frames); "fk_jacobian" adds computeJointJacobians + getFrameJacobian of
panda_link8 (LOCAL_WORLD_ALIGNED).
"""
import re
import sys
import time

import numpy as np
import pinocchio as pin


def main():
    text = open(sys.argv[1]).read()
    model = pin.buildModelFromXML(re.sub(r"<(visual|collision)\b.*?</\1>", "", text, flags=re.S))
    data = model.createData()
    arm = [model.joints[model.getJointId("panda_joint%d" % i)].idx_q for i in range(1, 8)]
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    qs = []
    for i in range(1024):
        q = pin.neutral(model)
        for k, iq in enumerate(arm):
            t = ((i * 7 + k * 13) % 97) / 97.0
            q[iq] = lo[iq] + t * (hi[iq] - lo[iq])
        qs.append(q)
    link8 = model.getFrameId("panda_link8")
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def fk():
        for q in qs:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)

    def fkj():
        for q in qs:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.computeJointJacobians(model, data, q)
            pin.getFrameJacobian(model, data, link8, rf)

    for name, f in (("fk_ns", fk), ("fk_jacobian_ns", fkj)):
        f()
        best = float("inf")
        for _ in range(5):
            t = time.perf_counter()
            f()
            best = min(best, (time.perf_counter() - t) / len(qs))
        print("pinocchio_python %s %.1f" % (name, best * 1e9))


if __name__ == "__main__":
    main()
