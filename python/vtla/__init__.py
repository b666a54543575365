"""vtla from Python: the Rust core of Vision-TL-Action one import away.

- :mod:`vtla.stl`: parse STL formulas, exact robustness of numpy signals
  ``(T,)`` / ``(N, T)`` (also at every step), smooth robustness with exact
  gradients; batches run in parallel with the GIL released.
- :mod:`vtla.episodes`: read MCAP episode datasets written by ``datagen``
  (``Dataset``: records with numpy arrays; ``TorchDataset`` when torch is
  installed).
- :mod:`vtla.score`: the Panda and AntMaze scorers that ``vtla-eval`` and the
  generator use, on a record's task.

Built from the crate ``python/`` of the vtla repository (``pip install
./python``); it links the core library only.
"""
from . import episodes, score, stl

__all__ = ["episodes", "score", "stl"]
