"""Training sets from a study archive, and GP screening of NSGA-II candidates.

Screening criterion: the lower confidence bound μ − κσ of each objective (minimisation). It is
optimistic where the model is uncertain, so it explores as well as exploits, and it costs one
GP prediction per candidate. Expected hypervolume improvement is the more principled criterion,
but in three objectives it needs a piecewise integration per candidate that would dominate the
cost of a screening generation. The candidates that go to full simulation are picked greedily by
their hypervolume contribution, in LCB values, to the front of the designs already simulated:
each pick is added to the front before the next one, so the picks spread along it rather than
cluster.
"""

from __future__ import annotations

import numpy as np

from workbench.indicators import hypervolume, non_dominated


def training_set(designs: np.ndarray, means: np.ndarray, variances: np.ndarray | None = None,
                 realizations: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Designs X (n, d), objective means Y (n, 3) and variances of the means (n, 3) or None.

    ``variances`` are the realization variances of the objectives, ``realizations`` the count R
    behind each mean; with R realizations per design the variance of the mean is the realization
    variance / R: the noise level the GP must allow for. Without them (noise-free objectives,
    or single realizations) the variance is None.
    """
    X = np.atleast_2d(np.asarray(designs, dtype=float))
    Y = np.atleast_2d(np.asarray(means, dtype=float))
    if variances is None or realizations is None:
        return X, Y, None
    return X, Y, np.asarray(variances, dtype=float) / np.asarray(realizations, dtype=float)[:, None]


def lower_confidence_bound(mean: np.ndarray, std: np.ndarray, kappa: float) -> np.ndarray:
    """μ − κσ, elementwise."""
    return mean - kappa * std


def select_infill(candidates: np.ndarray, predicted: np.ndarray, front: np.ndarray, n: int, *,
                  ideal: np.ndarray, nadir: np.ndarray, known: np.ndarray | None = None) -> list[int]:
    """Indices of up to ``n`` candidates with the largest greedy hypervolume contribution.

    ``predicted`` are the candidates' screening values (LCB), ``front`` the objectives of the
    simulated front. Candidates identical to a ``known`` (already simulated) design are skipped.
    When no candidate adds volume, the remaining picks are those farthest (in normalised
    objective space) from the front, to keep exploring.
    """
    picked: list[int] = []
    current = np.asarray(front, dtype=float)
    scale = nadir - ideal
    known_keys = set() if known is None else {tuple(np.round(k, 9)) for k in np.atleast_2d(known)}
    available = [i for i in range(len(candidates)) if tuple(np.round(candidates[i], 9)) not in known_keys]
    base = hypervolume(current, ideal, nadir)
    while len(picked) < n and available:
        gains = np.array([hypervolume(np.vstack([current, predicted[i]]), ideal, nadir) - base for i in available])
        if gains.max() <= 0:
            d = np.array([np.min(np.linalg.norm((current - predicted[i]) / scale, axis=1)) for i in available])
            best = available[int(np.argmax(d))]
        else:
            best = available[int(np.argmax(gains))]
        picked.append(best)
        available.remove(best)
        current = np.vstack([current, predicted[best]])
        current = current[non_dominated(current)]
        base = hypervolume(current, ideal, nadir)
    return picked
