#!/usr/bin/env python3
"""What the best Panda candidates of an evaluation collide with.

    python3 tools/collision_breakdown.py EVAL_DIR DATA_DIR

For every (task, seed) line of EVAL_DIR/tasks.jsonl whose best candidate
fails the strict verdict for `collision`, re-runs the motion verdict from
Python (`vtla.score.PandaScorer.check_motion`, the same check `vtla-eval
success --strict` ran) on the stored best trajectory and counts what the
first contact is with: the table (the last obstacle of the swept check) or
an obstacle sphere, and which link touches (its index in the collision
model, `vtla::robot::CollisionModel`). Needs the Python package (`tools/test-python`
builds it into target/py-vtla).
"""
import collections
import json
import re
import sys

import numpy as np
from vtla import episodes, score


def main() -> None:
    ev, data = sys.argv[1], sys.argv[2]
    ds = episodes.Dataset(data)
    sc = score.PandaScorer()
    what, links, n = collections.Counter(), collections.Counter(), 0
    with open(f"{ev}/tasks.jsonl") as f:
        for line in f:
            r = json.loads(line)
            if "collision" not in r.get("best_reasons", []):
                continue
            n += 1
            rec = ds.record(r["key"]["record"])
            rows = np.array(r["best_trajectory"], dtype=float)
            q = np.vstack([np.array(rec.demos[0].q[0]), rows[:, :7]])
            v = sc.check_motion(rec, q, rows[:, 7:])
            m = re.search(r"obstacle: (\d+), link: (\d+)", v.message or "")
            if not m:
                what[v.message or "passes now"] += 1
                continue
            spheres = sum(1 for o in rec.objects if o["role"] == "obstacle")
            what["table" if int(m.group(1)) == spheres else "obstacle sphere"] += 1
            links[int(m.group(2))] += 1
    print(f"{n} best candidates fail for collision; first contact with:")
    for k, c in what.most_common():
        print(f"  {k}: {c}")
    print("  links: " + ", ".join(f"{k}: {c}" for k, c in sorted(links.items())))


if __name__ == "__main__":
    main()
