#!/usr/bin/env python3
"""Read a vtla episode dataset (docs/episode-format.md) into numpy arrays.

Uses the PyPI packages `mcap` and `mcap-protobuf-support` (and numpy):

    pip install mcap mcap-protobuf-support numpy
    python3 tools/read_episodes.py --check DIR     # decode everything, check shapes
    python3 tools/read_episodes.py DIR             # print one line per record

As a library: `for ep in read_dataset(DIR): ep["demos"][0]["q"]` (numpy arrays).
"""
import argparse
import base64
import json
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

FORMAT_VERSION = 1
SHAPES = {
    "panda": {"q": (65, 7), "u": (64, 7)},
    "antmaze": {"observations": (513, 29), "actions": (512, 8), "xy": (512, 2)},
}


def array(a):
    """Decode a {"shape", "dtype": "<f8", "data": base64} array."""
    if a["dtype"] != "<f8":
        raise ValueError(f"dtype {a['dtype']!r}")
    v = np.frombuffer(base64.b64decode(a["data"]), dtype="<f8")
    return v.reshape(a["shape"])


def read_file(path):
    """Yield one dict per record of an episode file (messages grouped by record window)."""
    records = {}
    proto = DecoderFactory()
    decoders = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.message_encoding == "json":
                msg = json.loads(message.data)
            else:
                key = channel.id
                if key not in decoders:
                    decoders[key] = proto.decoder_for(channel.message_encoding, schema)
                msg = decoders[key](message.data)
            records.setdefault("_all", []).append((channel.topic, message.log_time, msg))
    eps = {}
    recs = [(t, m) for topic, t, m in records.get("_all", []) if topic == "/vtla/record"]
    for t, m in recs:
        eps[m["index"]] = {"record": m, "demos": [], "images": {}, "calibrations": {}, "robustness": [], "tf": 0}
    windows = sorted((m["start_ns"], m["end_ns"], m["index"]) for _, m in recs)
    for topic, t, msg in records.get("_all", []):
        idx = next((i for s, e, i in windows if s <= t < e), None)
        if idx is None:
            continue
        ep = eps[idx]
        if topic == "/vtla/demo":
            ep["demos"].append({"demo": msg["demo"], "robustness": msg["robustness"],
                                **{k: array(v) for k, v in msg["arrays"].items()}})
        elif topic == "/vtla/robustness":
            rho = msg["rho"]
            ep["robustness"].append(float(rho) if rho is not None else float("inf") * msg["inf"])
        elif topic.endswith("/calibration"):
            ep["calibrations"][topic] = msg
        elif topic.startswith("/camera/") or topic.startswith("/raster/"):
            ep["images"][topic] = msg
        elif topic == "/tf":
            ep["tf"] += 1
    for idx in sorted(eps):
        yield eps[idx]


def read_dataset(root):
    root = Path(root)
    index = json.loads((root / "index.json").read_text())
    if index["format_version"] != FORMAT_VERSION:
        raise ValueError(f"format version {index['format_version']}")
    for name in index["files"]:
        yield from read_file(root / name)


def check(root):
    root = Path(root)
    index = json.loads((root / "index.json").read_text())
    domain = index["domain"]
    expected = {e["record"]: e for e in index["entries"]}
    seen = 0
    for ep in read_dataset(root):
        rec = ep["record"]
        i = rec["index"]
        e = expected.get(i)
        assert e is not None, f"record {i} not in index.json"
        assert rec["formula_id"] == e["formula_id"] and rec["split"] == e["split"], i
        assert len(ep["demos"]) == rec["demos"] == e["demos"] >= 1, i
        for d in ep["demos"]:
            for name, shape in SHAPES[domain].items():
                assert d[name].shape == shape, f"record {i} {name} {d[name].shape} != {shape}"
                assert np.all(np.isfinite(d[name])), f"record {i} {name} not finite"
            assert d["robustness"] > 0, i
        feats = np.asarray(rec["graph"]["features"], dtype=np.float32)
        assert feats.ndim == 2 and feats.shape[1] == 7, feats.shape
        for view in rec["views"]:
            for palette, topic in view["images"].items():
                img = ep["images"][topic]
                assert img.format == "png" and bytes(img.data[:8]) == b"\x89PNG\r\n\x1a\n", topic
            if view["calibration"] is not None:
                cal = ep["calibrations"][f"/camera/{view['name']}/calibration"]
                assert (cal.width, cal.height) == (view["width"], view["height"])
                assert np.allclose(np.asarray(cal.K).reshape(3, 3), np.asarray(view["calibration"]["K"]).reshape(3, 3))
        steps = SHAPES[domain]["q" if domain == "panda" else "observations"][0]
        assert len(ep["robustness"]) == (steps if domain == "panda" else 512), (i, len(ep["robustness"]))
        assert abs(ep["robustness"][0] - ep["demos"][0]["robustness"]) < 1e-9, i
        assert ep["tf"] == steps, (i, ep["tf"])
        seen += 1
    assert seen == len(expected), f"{seen} records read, index has {len(expected)}"
    print(f"ok: {seen} records of {domain}, every message decoded and every array has its documented shape")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir")
    p.add_argument("--check", action="store_true", help="decode every message and check shapes")
    a = p.parse_args()
    if a.check:
        check(a.dir)
        return 0
    for ep in read_dataset(a.dir):
        r = ep["record"]
        print(r["index"], r["family"], r["split"], len(ep["demos"]), r["formula"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
