"""vtla.episodes against tools/read_episodes.py (the spec-only reader: PyPI
mcap + mcap-protobuf-support + Pillow) on datasets made by `datagen`."""
import io
import math
import os
import pickle
import shutil
import subprocess
import sys

import numpy as np
import pytest

import vtla.episodes as episodes
from vtla.episodes import Dataset, EpisodeError

import read_episodes  # tools/, on sys.path through conftest


def reference(ds_dir):
    return list(read_episodes.read_dataset(ds_dir))


def pil_rgb(msg):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(bytes(msg.data))).convert("RGB"))


def same_number(a, b):
    return a == b or (math.isnan(a) and math.isnan(b))


def compare(ds_dir):
    ds = Dataset(ds_dir)
    ref = reference(ds_dir)
    assert len(ds) == len(ref) > 0
    demos = 0
    for rec, ep in zip(ds, ref):
        m = ep["record"]
        # The record message, whole (its graph tables as rows, the form
        # read_episodes gives for both format versions) and field by field.
        msg = dict(rec.message, graph=dict(rec.message["graph"]))
        for f in ("features", "edges", "object_nodes"):
            msg["graph"][f] = read_episodes.rows(msg["graph"][f], f)
        assert msg == m
        for key in ["index", "domain", "seed", "family", "family_code", "split", "formula",
                    "formula_json", "formula_id", "objects", "aps", "tokens"]:
            assert getattr(rec, key) == m[key], key
        entry = next(e for e in ds.index["entries"] if e["record"] == rec.index)
        assert rec.file.endswith(entry["file"])
        np.testing.assert_array_equal(rec.graph.features, np.asarray(m["graph"]["features"], dtype=np.float32))
        assert rec.graph.edges.tolist() == m["graph"]["edges"]
        assert rec.graph.object_nodes.tolist() == [list(x) for x in m["graph"]["object_nodes"]]
        assert rec.view_names == [v["name"] for v in m["views"]]
        # Demonstrations: every array bit for bit, scalars, stored robustness.
        assert len(rec.demos) == len(ep["demos"]) == m["demos"]
        for d, e in zip(rec.demos, ep["demos"]):
            assert d.demo == e["demo"] and d.robustness == e["robustness"] and d.scalars == e["scalars"]
            names = sorted(k for k in e if isinstance(e[k], np.ndarray))
            assert sorted(d.arrays) == names
            for k in names:
                assert d.arrays[k].dtype == np.float64 and d.arrays[k].shape == e[k].shape
                assert np.array_equal(d.arrays[k], e[k]), k
                assert getattr(d, k) is d.arrays[k]
            demos += 1
        # Per-step robustness of demonstration 0 (infinities included).
        assert len(rec.robustness) == len(ep["robustness"])
        assert all(same_number(a, b) for a, b in zip(rec.robustness.tolist(), ep["robustness"]))
        # Views: the same topics, pixels equal to Pillow's decoding.
        assert sorted(rec.images) == sorted(ep["images"])
        for topic, msg in ep["images"].items():
            px = rec.images[topic]
            assert px.dtype == np.uint8 and px.ndim == 3 and px.shape[2] == 3
            assert np.array_equal(px, pil_rgb(msg)), topic
        for v in m["views"]:
            for palette, topic in v["images"].items():
                assert rec.view(v["name"], palette) is rec.images[topic]
                assert rec.images[topic].shape[:2] == (v["height"], v["width"])
        # Calibrations (Panda): the foxglove.CameraCalibration fields.
        assert len(rec.calibrations) == len(ep["calibrations"])
        for topic, msg in ep["calibrations"].items():
            view = next(v["name"] for v in m["views"] if topic.startswith(f"/camera/{v['name']}/"))
            c = rec.calibrations[view]
            assert (c["width"], c["height"], c["frame_id"]) == (msg.width, msg.height, msg.frame_id)
            for key in ["K", "P", "R", "D"]:
                assert list(c[key]) == list(getattr(msg, key)), key
    return ds, demos


def test_panda_dataset_agrees_with_read_episodes(panda_dir):
    ds, demos = compare(panda_dir)
    assert ds.domain == "panda" and demos >= 1
    rec = ds[0]
    assert rec.view("custom").shape == (48, 48, 3)
    assert rec.view("custom", "legacy").shape == (48, 48, 3)
    with pytest.raises(KeyError, match="palette"):
        rec.view("custom", "nope")
    with pytest.raises(KeyError, match="no view"):
        rec.view("nope")


def test_antmaze_dataset_agrees_with_read_episodes(antmaze_dir):
    ds, demos = compare(antmaze_dir)
    assert ds.domain == "antmaze" and demos >= 1
    d = next(d for r in ds for d in r.demos)
    assert d.xy.shape == (512, 2) and d.actions.shape == (512, 8) and d.observations.shape == (513, 29)
    assert all(len(c) == 2 for c in d.route)
    with pytest.raises(AttributeError, match="no array 'q'"):
        d.q


def test_indexing_and_lookup_by_record(panda_dir):
    ds = Dataset(panda_dir)
    n = len(ds)
    assert [r.index for r in ds] == [e["record"] for e in ds.index["entries"]]
    assert ds[-1].index == ds[n - 1].index
    assert ds.record(ds[1].index).message == ds[1].message
    with pytest.raises(IndexError):
        ds[n]
    with pytest.raises(IndexError):
        ds[-n - 1]
    with pytest.raises(IndexError):
        ds.record(10_000)
    with pytest.raises(TypeError):
        ds["0"]
    assert "panda" in repr(ds)


def test_a_corrupted_file_raises_with_file_and_offset(panda_dir, tmp_path):
    bad = tmp_path / "ds"
    shutil.copytree(panda_dir, bad)
    mcap = bad / "episodes-00000.mcap"
    data = bytearray(mcap.read_bytes())
    # The chunks of the file, located by the spec-only reader; damage the
    # compressed records of the one holding the first demonstration (60 bytes
    # in: past the chunk's opcode, length, times, sizes, CRC and compression).
    _schemas, channels, messages = read_episodes._walk(mcap, bytes(data))
    demo = next(c.id for c in channels.values() if c.topic == "/vtla/demo")
    chunk = min(at for at, m in messages if m.channel_id == demo)
    data[chunk + 60] ^= 0xFF
    mcap.write_bytes(bytes(data))
    ds = Dataset(bad)
    with pytest.raises(EpisodeError) as e:
        for k in range(len(ds)):
            ds[k]
    assert e.value.path == str(mcap) and e.value.offset == chunk
    assert str(mcap) in str(e.value) and f"byte offset {chunk}" in str(e.value)
    # The spec-only reader rejects the same file.
    with pytest.raises(read_episodes.EpisodeError):
        reference(bad)


def test_a_truncated_file_and_a_missing_index_raise(panda_dir, tmp_path):
    bad = tmp_path / "ds"
    shutil.copytree(panda_dir, bad)
    mcap = bad / "episodes-00000.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) - 40])
    with pytest.raises(EpisodeError) as e:
        Dataset(bad)[0]
    assert e.value.path == str(mcap) and str(mcap) in str(e.value)
    with pytest.raises(EpisodeError, match="index.json"):
        Dataset(tmp_path / "nowhere")


def record_index(rec):
    return rec.index


def test_torch_dataset_import_guard_without_torch():
    # A fresh interpreter where `import torch` fails: the name is absent from
    # __all__ and reaching for it raises an ImportError that names torch.
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "import vtla.episodes as e\n"
        "assert 'TorchDataset' not in e.__all__, e.__all__\n"
        "try:\n"
        "    e.TorchDataset\n"
        "except ImportError as err:\n"
        "    assert 'torch' in str(err), err\n"
        "else:\n"
        "    raise SystemExit('TorchDataset without torch')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def torch_or_skip():
    """torch, or a skip; a failure when tools/test-python promised torch
    (VTLA_REQUIRE_TORCH=1: it linked the libtorch wheel's torch into the venv)."""
    try:
        import torch
    except ImportError:
        if os.environ.get("VTLA_REQUIRE_TORCH") == "1":
            pytest.fail("VTLA_REQUIRE_TORCH=1 but torch does not import")
        pytest.skip("torch not installed")
    return torch


def test_torch_dataset_matches_dataset_and_pickles(panda_dir):
    torch_or_skip()
    td = episodes.TorchDataset(panda_dir, transform=record_index)
    ds = Dataset(panda_dir)
    assert "TorchDataset" in episodes.__all__
    assert len(td) == len(ds) and [td[k] for k in range(len(td))] == [r.index for r in ds]
    clone = pickle.loads(pickle.dumps(td))
    assert clone._ds is None and clone[0] == td[0]


def views_and_index(rec):
    """Picklable (spawned workers import it): the index and every image's shape and pixel sum."""
    return rec.index, sorted((t, a.shape, int(a.sum(dtype=np.int64))) for t, a in rec.images.items())


def only(batch):
    return batch[0]


@pytest.mark.parametrize("start", ["fork", "spawn", "forkserver"])
def test_torch_dataset_in_dataloader_workers(panda_dir, start):
    # Two worker processes, each opening its own reader (spawn and
    # forkserver, Python 3.14's default on Linux, pickle the dataset; fork
    # copies it): together they yield every record once, with the views the
    # in-process Dataset decodes.
    torch = torch_or_skip()
    td = episodes.TorchDataset(panda_dir, transform=views_and_index)
    loader = torch.utils.data.DataLoader(
        td, batch_size=1, num_workers=2, collate_fn=only, multiprocessing_context=start
    )
    got = sorted(loader)
    want = sorted(views_and_index(r) for r in Dataset(panda_dir))
    assert got == want and len(got) == len(td)
