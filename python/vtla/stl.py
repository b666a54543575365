"""Signal Temporal Logic: formulas, exact and smooth robustness.

>>> import numpy as np
>>> from vtla import stl
>>> f = stl.parse("F[0,2] a")
>>> f.robustness({"a": np.array([-1.0, 0.5, 2.0, 9.0])})
2.0

Conventions (those of the Rust engine, ``vtla::stl::Monitor``): discrete
steps ``t = 0 .. T-1``; ``F[a,b]`` / ``G[a,b]`` windows ``[t+a, t+b]`` clipped
at the last sample; an empty ``F`` / ``U`` window is ``-inf``, an empty ``G``
window ``+inf``; ``phi U[a,b] psi`` takes the left side's minimum over
``[t, t']`` *including* ``t'``; ``true`` / ``false`` are ``+inf`` / ``-inf``;
success is robustness ``> 0`` at ``t = 0``. See :class:`Formula`.
"""
from ._vtla import Formula, FormulaError, parse

__all__ = ["Formula", "FormulaError", "parse"]
