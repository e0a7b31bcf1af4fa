"""The protocol every evaluation result shares, in both methods and over conditions.

``objectives()`` (D, 3); ``mean(name)`` and ``var(name)`` by the same names (:data:`STATISTICS`);
``to_frame()``, a pandas DataFrame with a row per design (and per condition, with the aggregate,
where there are conditions); ``_repr_html_``, that frame as a compact table in a notebook.

A frequency-domain estimate is noise-free: its ``var`` is zero. A time-domain mean over one
realization has no sample variance: its ``var`` is None, and NaN in the frame.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InputError
from workbench.objectives import OBJECTIVE_UNITS, OBJECTIVES
from workbench.vehicle import DESIGN_NAMES, DESIGN_UNITS

#: The statistics both methods give by name (per design: a value, or (8,) for the DOFs, (4,) for the strokes).
STATISTICS = ("F1", "F2", "F3", "F2_absolute", "F3_absolute", "rms_z", "rms_zdot", "rms_zddot", "rms_stroke")

#: Rows shown by ``_repr_html_`` before the table is cut (``to_frame()`` has them all).
HTML_ROWS = 20


def frame_html(frame, caption: str, digits: int = 4) -> str:
    """A result's notebook table: its caption over its frame, numbers to ``digits`` significant figures."""
    return f"<p>{caption}</p>" + frame.to_html(float_format=lambda v: f"{v:.{digits}g}")


def check_statistic(name: str) -> str:
    if name not in STATISTICS:
        raise InputError("name", name, f"one of {', '.join(STATISTICS)}")
    return name


def design_units() -> dict[str, str]:
    return dict(zip(DESIGN_NAMES, DESIGN_UNITS))


class ResultTable:
    """What every evaluation result gives beyond its ``objectives()``: the frame and its notebook table.

    A subclass has ``designs`` (D, 6), ``objectives()``, ``objective_variances()`` (None when unknown)
    and ``caption()``, one line saying what was evaluated and how.
    """

    def objective_variances(self) -> np.ndarray | None:  # the noise-free default: overridden where sampled
        return np.zeros_like(self.objectives())

    def objective_standard_errors(self) -> np.ndarray | None:
        """± one standard error of each mean objective, (D, 3): zero for a noise-free estimate, None
        where it is unknown (one realization)."""
        V = self.objective_variances()
        return None if V is None else np.sqrt(V / self.samples())

    def objective_intervals(self) -> np.ndarray | None:
        """Half-widths of the 95 % confidence intervals of the mean objectives, (D, 3): Student's t with R − 1
        degrees of freedom on the standard errors (zero for a noise-free estimate, None for one realization)."""
        se = self.objective_standard_errors()
        if se is None or self.samples() < 2:
            return None if se is None else np.zeros_like(se)
        import scipy.stats  # a few hundred ms of import time, for this quantile only
        return scipy.stats.t.ppf(0.975, self.samples() - 1) * se

    def samples(self) -> int:
        """Realizations behind each mean (1 for a noise-free estimate)."""
        return 1

    def plot(self, fig=None):
        """F1, F2 and F3 of each design, one panel each (:func:`workbench.plotting.objectives_figure`)."""
        from workbench import plotting
        return plotting.objectives_figure(self, fig=fig)

    def to_frame(self):
        """pandas DataFrame, one row per design (index ``design``): the design variables, F1, F2, F3 and
        their variances ``F1_var``, ``F2_var``, ``F3_var``; the units in ``frame.attrs['units']``."""
        import pandas as pd
        F, V = self.objectives(), self.objective_variances()
        V = np.full_like(F, np.nan) if V is None else V
        columns = {n: self.designs[:, i] for i, n in enumerate(DESIGN_NAMES)}
        columns |= {n: F[:, j] for j, n in enumerate(OBJECTIVES)}
        columns |= {f"{n}_var": V[:, j] for j, n in enumerate(OBJECTIVES)}
        frame = pd.DataFrame(columns, index=pd.RangeIndex(len(F), name="design"))
        frame.attrs["units"] = {**design_units(), **OBJECTIVE_UNITS,
                                **{f"{n}_var": f"({OBJECTIVE_UNITS[n]})^2" for n in OBJECTIVES}}
        frame.attrs["caption"] = self.caption()
        return frame

    def _repr_html_(self) -> str:
        frame = self.to_frame()
        units = frame.attrs["units"]
        shown = frame.head(HTML_ROWS).rename(columns=lambda c: f"{c} [{units[c]}]")
        more = "" if len(frame) <= HTML_ROWS else f" (the first {HTML_ROWS} of {len(frame)} rows: .to_frame() has all)"
        return f"<p>{self.caption()}{more}</p>" + shown.to_html(float_format=lambda v: f"{v:.5g}")
