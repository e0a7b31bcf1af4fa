"""Multi-objective indicators: non-dominated sets and the normalised hypervolume (pymoo's).

The hypervolume is measured in a fixed normalised box, so that two studies of the same problem
(plain and surrogate-assisted, or two seeds) compare honestly.
"""

from __future__ import annotations

import numpy as np
from pymoo.indicators.hv import HV
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of F (minimisation), in input order."""
    if len(F) == 0:
        return np.array([], dtype=int)
    return np.sort(NonDominatedSorting().do(np.asarray(F), only_non_dominated_front=True))


def hypervolume(F: np.ndarray, ideal: np.ndarray, nadir: np.ndarray) -> float:
    """Hypervolume of F normalised to the box [ideal, nadir], reference point (1, 1, 1).

    pymoo's exact HV indicator. Points beyond the reference point contribute nothing. The
    value is the fraction of the normalised box dominated by the front.
    """
    Fn = (np.asarray(F, dtype=float) - ideal) / (nadir - ideal)
    Fn = Fn[np.all(Fn < 1.0, axis=1)]
    if len(Fn) == 0:
        return 0.0
    return float(HV(ref_point=np.ones(F.shape[1]))(Fn))
