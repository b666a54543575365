"""Episode datasets written by ``datagen`` (``docs/episode-format.md``), read by
the core crate's reader (``vtla::episode::Dataset``).

>>> from vtla.episodes import Dataset
>>> ds = Dataset("data/panda-small")                    # doctest: +SKIP
>>> rec = ds[0]                                         # doctest: +SKIP
>>> rec.formula, rec.demos[0].q.shape, rec.view("custom").shape   # doctest: +SKIP
('F[0,63] O1 & ...', (65, 7), (224, 224, 3))

Records are plain Python objects holding numpy arrays: :class:`Record`,
:class:`Demonstration`, :class:`GraphFeatures`. A damaged file (CRC
mismatch, truncation, bad framing) raises :class:`EpisodeError` naming the
file and the byte offset.

``TorchDataset`` (a ``torch.utils.data.Dataset``) exists when ``torch`` is
importable; each DataLoader worker opens its own reader.
"""
import json
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterator, List, Optional, Tuple

import numpy as np

from ._vtla import EpisodeError, Task, _Dataset

__all__ = ["Dataset", "Demonstration", "EpisodeError", "GraphFeatures", "Record"]


@dataclass(frozen=True)
class Demonstration:
    """One verified demonstration of a record.

    ``arrays`` holds every stored array (float64): Panda ``q`` ``(65, 7)``,
    ``u`` ``(64, 7)``, ``ee`` ``(65, 3)``, ``hand_axis`` ``(65, 3)``; AntMaze
    ``observations`` ``(513, 29)``, ``actions`` ``(512, 8)``, ``xy``
    ``(512, 2)``. Each is also an attribute (``demo.q``).
    """

    demo: int
    robustness: float
    arrays: Dict[str, np.ndarray]
    scalars: Dict[str, float]
    route: List[Tuple[int, int]] = field(default_factory=list)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(f"demonstration has no array {name!r} (it has: {', '.join(sorted(arrays))})")


@dataclass(frozen=True)
class GraphFeatures:
    """The coordinate-free task graph in BFS order.

    ``features`` ``(K, 7)`` float32 rows ``[type, t_start, t_end, ap_type,
    object_id, shape, left]``; ``edges`` ``(E, 2)`` int64 child -> parent;
    ``object_nodes`` ``(M, 2)`` int64 ``(node, object id)``.
    """

    features: np.ndarray
    edges: np.ndarray
    object_nodes: np.ndarray


@dataclass(frozen=True)
class Record:
    """One record: the task, its scene and views, and its demonstrations.

    ``message`` is the whole stored record message (``vtla.Record``) as a
    dict; the other fields are its parts, decoded. ``images`` maps image
    topics (``/camera/custom/unique``, ``/raster/map/none``, ...) to
    ``H x W x 3`` uint8 arrays; :meth:`view` picks one by view and palette.
    ``calibrations`` maps view names to the ``foxglove.CameraCalibration``
    fields. ``robustness`` is the exact robustness of demonstration 0 at
    every step. ``task`` is what :mod:`vtla.score` scores against.
    """

    index: int
    file: str
    domain: str
    seed: int
    family: str
    family_code: int
    split: str
    formula: str
    formula_json: Dict[str, Any]
    formula_id: str
    objects: List[Dict[str, Any]]
    aps: Dict[str, Any]
    graph: GraphFeatures
    tokens: List[Dict[str, Any]]
    images: Dict[str, np.ndarray]
    calibrations: Dict[str, Dict[str, Any]]
    demos: List[Demonstration]
    robustness: np.ndarray
    message: Dict[str, Any]
    task: Task
    _views: Dict[Tuple[str, str], str] = field(default_factory=dict, repr=False)

    @property
    def view_names(self) -> List[str]:
        """The record's views in view-index order (``custom``, ``birds_eye`` / ``map``, ``targets``)."""
        return [v["name"] for v in self.message["views"]]

    def view(self, name: str, palette: Optional[str] = None) -> np.ndarray:
        """The ``H x W x 3`` uint8 image of view ``name`` in ``palette``
        (default: ``unique`` where stored, else the view's only palette)."""
        palettes = sorted(p for (v, p) in self._views if v == name)
        if not palettes:
            raise KeyError(f"record {self.index} has no view {name!r} (views: {', '.join(self.view_names)})")
        if palette is None:
            palette = "unique" if "unique" in palettes else palettes[0]
        topic = self._views.get((name, palette))
        if topic is None:
            raise KeyError(f"view {name!r} of record {self.index} has no palette {palette!r} (it has: {', '.join(palettes)})")
        return self.images[topic]


# Record fields copied from the record message as they are.
_MESSAGE_FIELDS = ["index", "domain", "seed", "family", "family_code", "split", "formula",
                   "formula_json", "formula_id", "objects", "aps", "tokens"]


# Field order of the format-3 row objects (the order of format 2's arrays):
# format 3 writes graph tables and routes as arrays of objects, format 2 as
# arrays of arrays (docs/episode-format.md); both read as rows.
_ROW_FIELDS = {
    "features": ("type", "t_start", "t_end", "ap_type", "object_id", "shape", "left"),
    "edges": ("child", "parent"),
    "object_nodes": ("node", "id"),
    "route": ("row", "col"),
}


def _rows(items: List[Any], field: str) -> List[List[Any]]:
    names = _ROW_FIELDS[field]
    return [[r[k] for k in names] if isinstance(r, dict) else list(r) for r in items]


def _record(parts: Dict[str, Any]) -> Record:
    m = json.loads(parts["message"])
    g = m["graph"]
    graph = GraphFeatures(
        features=np.asarray(_rows(g["features"], "features"), dtype=np.float32).reshape(-1, 7),
        edges=np.asarray(_rows(g["edges"], "edges"), dtype=np.int64).reshape(-1, 2),
        object_nodes=np.asarray(_rows(g["object_nodes"], "object_nodes"), dtype=np.int64).reshape(
            -1, 2
        ),
    )
    demos = [
        Demonstration(
            demo=d["demo"],
            robustness=d["robustness"],
            arrays=d["arrays"],
            scalars=d["scalars"],
            route=[tuple(c) for c in _rows(d["route"], "route")],
        )
        for d in parts["demos"]
    ]
    images = {topic: px for topic, _view, _palette, px in parts["images"]}
    views = {(view, palette): topic for topic, view, palette, _px in parts["images"]}
    return Record(
        **{k: m[k] for k in _MESSAGE_FIELDS},
        file=parts["file"],
        graph=graph,
        images=images,
        calibrations={v: json.loads(c) for v, c in parts["calibrations"].items()},
        demos=demos,
        robustness=parts["robustness"],
        message=m,
        task=parts["task"],
        _views=views,
    )


class Dataset:
    """A dataset directory (``index.json`` and the episode files it names).

    ``len(ds)``, ``ds[k]`` (entry ``k`` in index order; negative ``k``
    counts from the end), iteration, and :meth:`record` by record index.
    Reads are positional and release the GIL, so threads may share one
    ``Dataset``; processes each open their own.

    Raises :class:`EpisodeError` (with ``path`` and ``offset``) for a bad
    index or a damaged file, ``IndexError`` for an entry out of range.
    """

    def __init__(self, dir: "os.PathLike[str] | str"):
        self._inner = _Dataset(os.fspath(dir))
        self.index: Dict[str, Any] = json.loads(self._inner.index_json())
        """``index.json`` as a dict: domain, files, one entry per record."""

    @property
    def dir(self) -> str:
        """The dataset directory."""
        return self._inner.dir

    @property
    def domain(self) -> str:
        """``panda`` or ``antmaze``."""
        return self.index["domain"]

    def __len__(self) -> int:
        return len(self._inner)

    def __getitem__(self, k: int) -> Record:
        n = len(self._inner)
        if not isinstance(k, (int, np.integer)):
            raise TypeError(f"dataset indices are integers, not {type(k).__name__}")
        k = int(k)
        if k < 0:
            k += n
        if not 0 <= k < n:
            raise IndexError(f"entry {k} out of range: the dataset has {n} records")
        return _record(self._inner.get(k))

    def __iter__(self) -> Iterator[Record]:
        for k in range(len(self)):
            yield self[k]

    def record(self, index: int) -> Record:
        """The record whose index (number in the dataset) is ``index``."""
        return _record(self._inner.get_record(int(index)))

    def __repr__(self) -> str:
        return f"Dataset({self.dir!r}, domain={self.domain!r}, records={len(self)})"


try:
    import torch.utils.data as _tud
except ImportError:
    _tud = None

if _tud is not None:
    # Defined at module level (not in a function) so that pickle finds it by
    # name: spawned and forkserver DataLoader workers unpickle the dataset.
    class TorchDataset(_tud.Dataset):
        """A :class:`Dataset` as a ``torch.utils.data.Dataset``.

        ``TorchDataset(dir, transform=None)``: item ``k`` is
        ``transform(record)`` (default: the :class:`Record` itself; pass a
        transform that returns tensors, or a ``collate_fn``, to batch).
        Safe with DataLoader workers under every start method (fork, spawn,
        forkserver): each process opens its own reader on first use, and the
        reader is never pickled (``transform`` must be picklable for spawn
        and forkserver, e.g. a module-level function).
        """

        def __init__(self, dir, transform: Optional[Callable[[Record], Any]] = None):
            self.dir = os.fspath(dir)
            self.transform = transform
            self._pid = None
            self._ds = None
            self._len = len(_Dataset(self.dir))

        def _dataset(self) -> Dataset:
            if self._ds is None or self._pid != os.getpid():
                self._ds, self._pid = Dataset(self.dir), os.getpid()
            return self._ds

        def __len__(self) -> int:
            return self._len

        def __getitem__(self, k):
            rec = self._dataset()[k]
            return rec if self.transform is None else self.transform(rec)

        def __getstate__(self):
            state = dict(self.__dict__)
            state["_ds"], state["_pid"] = None, None
            return state

    __all__.append("TorchDataset")
else:

    def __getattr__(name: str):
        if name == "TorchDataset":
            raise ImportError("vtla.episodes.TorchDataset needs PyTorch: `pip install torch` (torch is not importable here)")
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
