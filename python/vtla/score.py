"""The scorers of the core crate (``vtla::eval``), on a record's task.

The same numbers ``vtla-eval`` and the generator use: a PyTorch user scores
their model's samples exactly as the evaluation does.

- :class:`PandaScorer`: ``robustness(record, q)`` (exact robustness at
  ``t = 0`` from forward kinematics and the record's predicate table;
  ``q`` ``(65, 7)`` or a batch ``(K, 65, 7)``), ``signals(record, q)`` (the
  predicate values per step), ``check_motion(record, q, u)`` (the motion
  verdict: joint and velocity limits, ``|u| <= 1``, swept collisions with
  1 mm clearance), ``score(record, q, u)`` (both).
- :func:`antmaze_robustness` / :func:`antmaze_signals`: the AntMaze task on a
  torso path ``xy`` ``(512, 2)`` or a batch ``(K, 512, 2)``.

``record`` is a :class:`vtla.episodes.Record` or its :class:`Task`.
"""
from typing import NamedTuple

from ._vtla import MotionVerdict, Task
from ._vtla import PandaScorer as _PandaScorer
from ._vtla import antmaze_robustness_of as antmaze_robustness
from ._vtla import antmaze_signals_of as antmaze_signals

__all__ = ["MotionVerdict", "PandaScore", "PandaScorer", "Task", "antmaze_robustness", "antmaze_signals"]


class PandaScore(NamedTuple):
    """Both verdicts of :meth:`PandaScorer.score`."""

    robustness: float
    motion: MotionVerdict

    @property
    def success(self) -> bool:
        """Robustness ``> 0`` and a legal motion (``vtla-eval --strict``)."""
        return self.robustness > 0.0 and bool(self.motion)


class PandaScorer(_PandaScorer):
    __doc__ = _PandaScorer.__doc__

    def score(self, record, q, u) -> PandaScore:
        """Robustness of ``q`` ``(65, 7)`` and the motion verdict of ``q``, ``u`` ``(64, 7)``."""
        return PandaScore(self.robustness(record, q), self.check_motion(record, q, u))
