"""Statistics over road realizations, as every result's JSON record gives them.

One rule for every result: the mean over the realizations and their sample variance (ddof = 1). A mean
over one realization has no sample variance: ``var`` is None (``null`` in the JSON, NaN in a frame). A
frequency-domain estimate is noise-free: its ``var`` is 0.
"""

from __future__ import annotations

import numpy as np


def mean_var(values, *, exact: bool = False) -> dict:
    """``{"mean", "var"}`` of a statistic over realizations for a JSON record.

    Parameters
    ----------
    values : array_like, shape (R, ...)
        One row per realization; with ``exact``, the estimate itself (any shape), not realizations.
    exact : bool
        A noise-free estimate (the frequency domain): its value and a variance of 0.

    Returns
    -------
    dict
        ``mean`` and ``var`` as floats or nested lists (of the trailing shape); ``var`` None for one
        realization; both None where a realization is not finite (the crest factor of no vibration).
    """
    x = np.asarray(values, dtype=float)
    if exact:
        return {"mean": _plain(x), "var": _plain(np.zeros_like(x))}
    x = np.atleast_1d(x)
    if not np.all(np.isfinite(x)):
        return {"mean": None, "var": None}
    return {"mean": _plain(x.mean(axis=0)), "var": _plain(x.var(axis=0, ddof=1)) if x.shape[0] > 1 else None}


def _plain(x: np.ndarray):
    return x.tolist() if x.ndim else float(x)
