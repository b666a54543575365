#!/usr/bin/env python3
"""Read a vtla episode dataset (docs/episode-format.md) into numpy arrays.

Needs the PyPI packages `mcap`, `mcap-protobuf-support` and numpy (Pillow
too for `image()`); `pip install ./tools` installs them and this module:

    python3 tools/read_episodes.py DIR             # one line per record
    python3 tools/read_episodes.py --check DIR     # validate CRCs, decode everything, check shapes
    python3 tools/read_episodes.py --digest DIR    # SHA-256 of every decoded value

As a library (after `pip install ./tools`, or with `tools/` on `sys.path`):

    import read_episodes
    for ep in read_episodes.read_dataset(DIR):
        q = ep["demos"][0]["q"]                     # numpy [65, 7]
        img = read_episodes.image(ep["images"]["/camera/custom/unique"])  # PIL image

Every problem in a file is an `EpisodeError` naming the file, the byte
offset of the record (or chunk) where it was found and what was wrong;
`--check` reports each one on its own line and exits with status 1.
"""
import argparse
import base64
import hashlib
import io
import json
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory

FORMAT_VERSION = 3
# Versions this reader reads: 2 stored the graph rows and a route as arrays of
# arrays, 3 as arrays of objects (a schema-driven viewer rejects arrays of
# arrays); `read_file` gives both as lists of rows.
READ_VERSIONS = (2, 3)
# Field order of the version-3 row objects (the order of version 2's arrays).
ROW_FIELDS = {
    "features": ("type", "t_start", "t_end", "ap_type", "object_id", "shape", "left"),
    "edges": ("child", "parent"),
    "object_nodes": ("node", "id"),
    "route": ("row", "col"),
}
MAGIC = b"\x89MCAP0\r\n"
SHAPES = {
    "panda": {"q": (65, 7), "u": (64, 7), "ee": (65, 3), "hand_axis": (65, 3)},
    "antmaze": {"observations": (513, 29), "actions": (512, 8), "xy": (512, 2)},
}
# Per-step robustness messages of demonstration 0 and /tf messages per record.
STEPS = {"panda": (65, 65), "antmaze": (512, 513)}


class EpisodeError(Exception):
    """A problem in a dataset file: which file, where (byte offset), what."""

    def __init__(self, path, offset, reason):
        super().__init__(f"{path}: byte {offset}: {reason}")
        self.path, self.offset, self.reason = str(path), offset, reason


def array(a):
    """Decode a {"shape", "dtype": "<f8", "data": base64} array."""
    if a["dtype"] != "<f8":
        raise ValueError(f"dtype {a['dtype']!r}, expected '<f8'")
    v = np.frombuffer(base64.b64decode(a["data"], validate=True), dtype="<f8")
    return v.reshape(a["shape"])


def rows(items, field):
    """Rows of a graph table or route as lists, from either format version:
    version 3 objects (fields in `ROW_FIELDS[field]` order) or version 2 arrays."""
    names = ROW_FIELDS[field]
    return [[r[k] for k in names] if isinstance(r, dict) else list(r) for r in items]


def image(msg):
    """Decode a CompressedImage message (PNG) with Pillow."""
    from PIL import Image

    return Image.open(io.BytesIO(bytes(msg.data)))


def _why(e):
    """A one-line reason for an exception raised while parsing."""
    if isinstance(e, CRCValidationError):
        return (f"{type(e.record).__name__} CRC mismatch (stored {e.expected:#010x}, "
                f"computed {e.actual:#010x})")
    if isinstance(e, (struct.error, EOFError)) or type(e).__name__ == "EndOfFile":
        return "record runs past the end of the file or of its enclosing record (truncated)"
    text = str(e) or type(e).__name__
    return f"{type(e).__name__}: {text}" if not isinstance(e, McapError) else text


def _walk(path, data):
    """Validate the MCAP framing and every CRC of `data`; return the schemas,
    channels and messages as (chunk offset, message record)."""
    n = len(data)
    if n < 2 * len(MAGIC) or data[: len(MAGIC)] != MAGIC:
        raise EpisodeError(path, 0, "no MCAP magic at the start of the file")
    if data[-len(MAGIC):] != MAGIC:
        raise EpisodeError(path, max(n - len(MAGIC), 0),
                           f"no MCAP magic at the end of the file ({n} bytes; truncated?)")
    bio = io.BytesIO(data)
    reader = StreamReader(bio, emit_chunks=True, validate_crcs=True, record_size_limit=n)
    schemas, channels, messages, chunks = {}, {}, [], []
    footer = footer_at = data_end = data_end_at = None
    start = len(MAGIC)
    records = reader.records

    def keep(r, at):
        if isinstance(r, Schema):
            schemas[r.id] = r
        elif isinstance(r, Channel):
            channels[r.id] = r
        elif isinstance(r, Message):
            messages.append((at, r))

    while True:
        try:
            rec = next(records)
        except StopIteration:
            break
        except Exception as e:  # noqa: BLE001 - every parse failure becomes a named error
            raise EpisodeError(path, start, _why(e)) from None
        at, start = start, bio.tell()
        if isinstance(rec, Chunk):
            chunks.append(at)
            try:
                inner = breakup_chunk(rec, validate_crc=True)
            except Exception as e:  # noqa: BLE001
                raise EpisodeError(path, at, f"chunk: {_why(e)}") from None
            if rec.uncompressed_crc == 0:
                raise EpisodeError(path, at, "chunk carries no CRC (the writer always stores one)")
            for r in inner:
                keep(r, at)
        elif isinstance(rec, (Schema, Channel, Message)):
            keep(rec, at)
        elif isinstance(rec, DataEnd):
            data_end, data_end_at = rec, at
        elif isinstance(rec, ChunkIndex):
            if rec.chunk_start_offset not in chunks:
                raise EpisodeError(path, at, f"chunk index points at byte {rec.chunk_start_offset}, "
                                   "where no chunk starts")
        elif isinstance(rec, Footer):
            footer, footer_at = rec, at
    if data_end is None or footer is None:
        raise EpisodeError(path, start, "no DataEnd or Footer record")
    if data_end.data_section_crc == 0:
        raise EpisodeError(path, data_end_at, "DataEnd carries no data-section CRC")
    if footer.summary_start == 0 or footer.summary_crc == 0:
        raise EpisodeError(path, footer_at, "the footer names no summary section or no summary CRC")
    if not data_end_at < footer.summary_start <= footer_at:
        raise EpisodeError(path, footer_at, f"footer: summary start {footer.summary_start} outside "
                           f"the summary section [{data_end_at}, {footer_at}]")
    crc = zlib.crc32(data[footer.summary_start: footer_at + 1 + 8 + 16])
    if crc != footer.summary_crc:
        raise EpisodeError(path, footer_at, f"summary CRC mismatch (stored {footer.summary_crc:#010x}, "
                           f"computed {crc:#010x})")
    return schemas, channels, messages


def read_file(path):
    """Yield one dict per record of an episode file (messages grouped by record window).

    Raises `EpisodeError` (file, byte offset, reason) on any damage: bad magic,
    a truncated record, a chunk, data-section or summary CRC mismatch, or a
    message that does not decode."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise EpisodeError(path, 0, f"cannot read: {e.strerror}") from None
    schemas, channels, messages = _walk(path, data)
    proto = DecoderFactory()
    decoders = {}
    decoded = []
    for at, m in sorted(messages, key=lambda x: (x[1].log_time, x[0])):
        ch = channels.get(m.channel_id)
        if ch is None:
            raise EpisodeError(path, at, f"message on unknown channel {m.channel_id}")
        try:
            if ch.message_encoding == "json":
                msg = json.loads(m.data)
            else:
                if ch.id not in decoders:
                    decoders[ch.id] = proto.decoder_for(ch.message_encoding, schemas.get(ch.schema_id))
                if decoders[ch.id] is None:
                    raise ValueError(f"no decoder for encoding {ch.message_encoding!r}")
                msg = decoders[ch.id](m.data)
        except Exception as e:  # noqa: BLE001
            raise EpisodeError(path, at, f"{ch.topic} message at log time {m.log_time} ns: {_why(e)}") from None
        decoded.append((at, ch.topic, m.log_time, msg))
    eps = {}
    for at, topic, t, m in decoded:
        if topic == "/vtla/record":
            try:
                idx, start, end = int(m["index"]), int(m["start_ns"]), int(m["end_ns"])
            except (KeyError, TypeError, ValueError) as e:
                raise EpisodeError(path, at, f"/vtla/record message lacks {e}") from None
            g = m.get("graph")
            if isinstance(g, dict):
                for k in ("features", "edges", "object_nodes"):
                    if k in g:
                        g[k] = rows(g[k], k)
            eps[idx] = {"record": m, "demos": [], "images": {}, "calibrations": {}, "robustness": [],
                        "robustness_plotted": [], "tf": 0, "window": (start, end), "offset": at}
    windows = sorted((e["window"][0], e["window"][1], i) for i, e in eps.items())
    for at, topic, t, msg in decoded:
        idx = next((i for s, e, i in windows if s <= t < e), None)
        if idx is None:
            continue
        ep = eps[idx]
        try:
            if topic == "/vtla/demo":
                ep["demos"].append({"demo": msg["demo"], "robustness": msg["robustness"],
                                    "scalars": msg["scalars"], "offset": at,
                                    "route": rows(msg.get("route", []), "route"),
                                    **{k: array(v) for k, v in msg["arrays"].items()}})
            elif topic == "/vtla/robustness":
                flag = int(msg["inf"])
                ep["robustness"].append(float(msg["rho"]) if flag == 0 else float("inf") * flag)
                ep["robustness_plotted"].append(float(msg["rho"]))
            elif topic.endswith("/calibration"):
                ep["calibrations"][topic] = msg
            elif topic.startswith("/camera/") or topic.startswith("/raster/"):
                ep["images"][topic] = msg
            elif topic == "/tf":
                ep["tf"] += 1
        except Exception as e:  # noqa: BLE001
            raise EpisodeError(path, at, f"{topic} message at log time {t} ns: {_why(e)}") from None
    for idx in sorted(eps):
        yield eps[idx]


def _index(root):
    path = Path(root) / "index.json"
    try:
        text = path.read_bytes()
        index = json.loads(text)
    except OSError as e:
        raise EpisodeError(path, 0, f"cannot read: {e.strerror}") from None
    except json.JSONDecodeError as e:
        raise EpisodeError(path, e.pos, f"not JSON: {e.msg}") from None
    if index.get("format_version") not in READ_VERSIONS:
        raise EpisodeError(path, 0, f"format_version {index.get('format_version')!r}, "
                           f"this reader reads {', '.join(map(str, READ_VERSIONS))}")
    return index


def read_dataset(root):
    """Yield every record of the dataset in `root` (see `read_file`)."""
    for name in _index(root)["files"]:
        yield from read_file(Path(root) / name)


def _check_file(path, domain, expected, version):
    """Problems of one episode file, as strings "FILE: byte N: what"; and the records seen."""
    seen = []
    problems = []
    steps, tfs = STEPS[domain]

    def bad(at, what):
        problems.append(str(EpisodeError(path, at, what)))

    for ep in read_file(path):
        rec, at = ep["record"], ep["offset"]
        i = rec["index"]
        seen.append(i)
        e = expected.get(i)
        if e is None:
            bad(at, f"record {i} is not in index.json")
            continue
        if rec.get("format_version") != version:
            bad(at, f"record {i}: format_version {rec.get('format_version')!r}, index.json says {version}")
        if (rec["formula_id"], rec["split"]) != (e["formula_id"], e["split"]):
            bad(at, f"record {i}: formula id / split differ from index.json")
        if not len(ep["demos"]) == rec["demos"] == e["demos"] >= 1:
            bad(at, f"record {i}: {len(ep['demos'])} demonstrations, record says {rec['demos']}, "
                f"index.json {e['demos']}")
        for d in ep["demos"]:
            for name, shape in SHAPES[domain].items():
                v = d.get(name)
                if v is None or v.shape != shape:
                    bad(d["offset"], f"record {i} demo {d['demo']}: {name} shape "
                        f"{None if v is None else v.shape}, expected {shape}")
                elif not np.all(np.isfinite(v)):
                    bad(d["offset"], f"record {i} demo {d['demo']}: {name} not finite")
            if not d["robustness"] > 0:
                bad(d["offset"], f"record {i} demo {d['demo']}: robustness {d['robustness']} <= 0")
        feats = np.asarray(rec["graph"]["features"], dtype=np.float32)
        if feats.ndim != 2 or feats.shape[1] != 7:
            bad(at, f"record {i}: graph features shape {feats.shape}")
        for view in rec["views"]:
            for palette, topic in view["images"].items():
                img = ep["images"].get(topic)
                if img is None or img.format != "png" or bytes(img.data[:8]) != b"\x89PNG\r\n\x1a\n":
                    bad(at, f"record {i}: no PNG on {topic}")
            if view.get("calibration") is not None:
                cal = ep["calibrations"].get(f"/camera/{view['name']}/calibration")
                if cal is None or (cal.width, cal.height) != (view["width"], view["height"]) or not np.allclose(
                        np.asarray(cal.K).reshape(3, 3), np.asarray(view["calibration"]["K"]).reshape(3, 3)):
                    bad(at, f"record {i}: calibration of {view['name']} missing or differs from the record")
        if len(ep["robustness"]) != steps:
            bad(at, f"record {i}: {len(ep['robustness'])} robustness steps, expected {steps}")
        elif ep["demos"] and abs(ep["robustness"][0] - ep["demos"][0]["robustness"]) >= 1e-9:
            bad(at, f"record {i}: robustness at t = 0 differs from demonstration 0's")
        if ep["tf"] != tfs:
            bad(at, f"record {i}: {ep['tf']} /tf messages, expected {tfs}")
    return problems, seen


def check(root):
    """Every problem of the dataset in `root`, one string per problem (empty: valid)."""
    root = Path(root)
    try:
        index = _index(root)
    except EpisodeError as e:
        return [str(e)], 0
    domain = index["domain"]
    expected = {e["record"]: e for e in index["entries"]}
    problems, seen = [], []
    for name in index["files"]:
        try:
            p, s = _check_file(root / name, domain, {k: v for k, v in expected.items() if v["file"] == name},
                               index["format_version"])
        except EpisodeError as e:
            problems.append(str(e))
            continue
        problems += p
        seen += s
    missing = sorted(set(expected) - set(seen))
    if missing and len(problems) == 0:
        problems.append(f"{root / 'index.json'}: byte 0: records {missing} listed but not in their files")
    return problems, len(seen)


def digest(root):
    """SHA-256 over every decoded value of the dataset (records, arrays, robustness, images)."""
    h = hashlib.sha256()
    for ep in read_dataset(root):
        h.update(json.dumps(ep["record"], sort_keys=True).encode())
        for d in ep["demos"]:
            for k in sorted(d):
                v = d[k]
                h.update(k.encode())
                h.update(v.tobytes() if isinstance(v, np.ndarray) else json.dumps(v, sort_keys=True).encode())
        h.update(np.asarray(ep["robustness"], dtype="<f8").tobytes())
        for topic in sorted(ep["images"]):
            h.update(topic.encode() + bytes(ep["images"][topic].data))
        for topic in sorted(ep["calibrations"]):
            h.update(topic.encode() + ep["calibrations"][topic].SerializeToString())
        h.update(str(ep["tf"]).encode())
    return h.hexdigest()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--check", action="store_true",
                   help="validate every CRC, decode every message and check shapes; report each problem")
    g.add_argument("--digest", action="store_true", help="print a SHA-256 of every decoded value")
    a = p.parse_args()
    if a.check:
        problems, seen = check(a.dir)
        for line in problems:
            print(line, file=sys.stderr)
        if problems:
            print(f"{len(problems)} problem(s) found", file=sys.stderr)
            return 1
        domain = _index(a.dir)["domain"]
        print(f"ok: {seen} records of {domain}, every CRC valid, every message decoded and every array "
              "has its documented shape")
        return 0
    try:
        if a.digest:
            print(digest(a.dir))
            return 0
        for ep in read_dataset(a.dir):
            r = ep["record"]
            print(r["index"], r["family"], r["split"], len(ep["demos"]), r["formula"])
    except EpisodeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
