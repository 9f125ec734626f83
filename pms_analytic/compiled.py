"""What every compiled (numba) kernel shares: the one decorator and the packed spring law.

Imported only where a kernel runs (``Options.engine == "compiled"``): importing numba costs
0.5-1.2 s, so ``pms solve``, ``pms modes`` and ``pms frf`` on one model never import this
module.  The kernels are compiled on first use and cached on disk (``cache=True``; numba's
``NUMBA_CACHE_DIR`` is honoured).

The spring law is the packed form of ``curves.PackedLaws`` (every law a padded piecewise
cubic), evaluated with the same arithmetic in the same order as ``PackedLaws.evaluate``, so
that the compiled and the numpy pipelines give the same numbers.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["kernel", "spring"]


def kernel(function=None, *, parallel: bool = False):
    """``numba.njit`` with the project's settings: cached on disk, no Python objects.

    Use it bare (``@kernel``) or as ``@kernel(parallel=True)``.  A serial and a parallel
    variant of one kernel must be two Python functions: numba gives two dispatchers of one
    function one cache entry."""
    decorate = njit(cache=True, parallel=parallel)
    return decorate if function is None else decorate(function)


@kernel
def spring(x: float, i: int, breakpoints: np.ndarray, origins: np.ndarray,
           coefficients: np.ndarray) -> tuple[float, float, int]:
    """Force, slope and 0-based segment of law ``i`` of a ``PackedLaws`` table at deflection
    ``x`` (segments half-open on the left: the number of breakpoints below x; +inf padding
    never counts).  The same Horner arithmetic as ``PackedLaws.evaluate_in``."""
    j = 0
    for m in range(breakpoints.shape[1]):
        j += x > breakpoints[i, m]
    c3 = coefficients[i, j, 0]
    c2 = coefficients[i, j, 1]
    c1 = coefficients[i, j, 2]
    c0 = coefficients[i, j, 3]
    t = x - origins[i, j]
    if c3 == 0.0 and c2 == 0.0:  # a straight segment: Horner's form gives exactly this
        return c1 * t + c0, c1, j
    return ((c3 * t + c2) * t + c1) * t + c0, (3.0 * c3 * t + 2.0 * c2) * t + c1, j
