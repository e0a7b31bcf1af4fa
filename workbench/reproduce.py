"""Tables 8-11 of the paper reproduced: the workbench's values for x_R beside the paper's.

:func:`reproduce` computes the natural frequencies, mode shapes, RMS statistics and objectives
of x_R with the paper's settings and pairs them row by row with :func:`workbench.paper.paper_data`,
with the relative difference. The rows that do not reproduce carry the reason
(:data:`workbench.paper.NOT_REPRODUCED`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.evaluation import Evaluation, evaluate
from workbench.modal import modal_analysis
from workbench.paper import NOT_REPRODUCED, paper_data
from workbench.road import Road
from workbench.settings import Conventions, TimeFidelity
from workbench.vehicle import DOF_NAMES, Design, Vehicle

@dataclass(frozen=True)
class Row:
    """One compared quantity, with the tolerance it is held to (see :data:`TOLERANCES`)."""

    table: str
    quantity: str
    paper: float
    workbench: float
    note: str = ""
    tolerance: str = ""
    bound: float = 0.0  # relative difference, or for a "factor" tolerance the largest ratio either way

    @property
    def relative_difference(self) -> float:
        return (self.workbench - self.paper) / self.paper if self.paper else float("nan")

    @property
    def within(self) -> bool | None:
        """Whether the row is within its tolerance (None: a row that does not reproduce, see ``note``)."""
        if not self.tolerance:
            return None
        if self.tolerance.startswith("factor"):
            return abs(math.log(self.workbench / self.paper)) <= math.log(self.bound)
        return abs(self.relative_difference) <= self.bound

    def to_dict(self) -> dict:
        return {"table": self.table, "quantity": self.quantity, "paper": self.paper,
                "workbench": self.workbench, "relative_difference": self.relative_difference,
                "tolerance": self.tolerance, "within_tolerance": self.within, "note": self.note}


# What each row is held to, and why: the paper's printed digits for Table 10 (1e-4); the acceptance
# figures for means (8 %: rounding and the paper's own realization scatter; 10 % for a maximum); for
# variances, four standard deviations of the log ratio of two sample variances, the paper's over 50
# realizations and the workbench's over R (√(2/49 + 2/(R − 1)): a factor of 3.1 at R = 50).


def _variance_factor(realizations: int) -> float:
    return math.exp(4 * math.sqrt(2 / 49 + 2 / max(1, realizations - 1)))
ALIASED = ("the paper's grid folds the harmonics above the 50 Hz Nyquist frequency onto 43-50 Hz; their "
           "random interference scatters the wheel accelerations' power from one realization to the next. "
           "Without the fold (Road(dt=0.005)) var z̈5 = 5.8e-6 and var z̈8 = 1.95e-5 (paper 4.4e-6, 1.97e-5): "
           "the paper's record did not fold them (docs/paper.md)")


@dataclass(frozen=True)
class Reproduction:
    """Tables 8-11 of the paper beside the workbench's values for x_R."""

    rows: tuple[Row, ...]
    mode_shape_max_abs_error: np.ndarray  # shape (8,), after aligning each mode's sign
    evaluation: Evaluation

    def table(self, name: str) -> list[Row]:
        return [r for r in self.rows if r.table == name]

    def to_markdown(self) -> str:
        """Tables 8-11, workbench beside the paper, as a Markdown table (notebooks, reports): every
        row with its tolerance, flagged where it is outside, with the reason."""
        lines = ["| table | quantity | paper | workbench | difference | tolerance | |", "|---|---|---|---|---|---|---|"]
        for row in self.rows:
            flag = {True: "✔", False: "**✘ outside**", None: "**does not reproduce**"}[row.within]
            lines.append(f"| {row.table} | {row.quantity} | {row.paper:.5g} | {row.workbench:.5g} | "
                         f"{100 * row.relative_difference:+.2f} % | {row.tolerance or '-'} | {flag}"
                         + (f": {row.note}" if row.note and row.within is not True else "") + " |")
        lines.append("| 11 | mode shapes, largest abs. difference per mode | | "
                     + ", ".join(f"{e:.1e}" for e in self.mode_shape_max_abs_error) + " | | 1e-4 (4 decimals) | "
                     + ("✔" if np.all(self.mode_shape_max_abs_error <= 1e-4) else "**✘ outside**") + " |")
        return "\n".join(lines)

    def to_frame(self):
        """pandas DataFrame, a row per compared quantity: table, quantity, paper, workbench, difference (%),
        tolerance, verdict ('within', 'outside', 'does not reproduce') and the reason where not within."""
        import pandas as pd
        verdict = {True: "within", False: "outside", None: "does not reproduce"}
        return pd.DataFrame([{"table": r.table, "quantity": r.quantity, "paper": r.paper, "workbench": r.workbench,
                              "difference %": 100 * r.relative_difference, "tolerance": r.tolerance or "-",
                              "verdict": verdict[r.within], "note": "" if r.within is True else r.note}
                             for r in self.rows])

    def _repr_html_(self) -> str:
        counts = {v: sum(1 for r in self.rows if r.within is k) for k, v in ((True, "within"), (False, "outside"),
                                                                               (None, "do not reproduce"))}
        shapes = "within" if np.all(self.mode_shape_max_abs_error <= 1e-4) else "outside"
        return (f"<p>Tables 8-11, {len(self.rows)} quantities: " + ", ".join(f"{n} {k}" for k, n in counts.items())
                + f"; Table 11's mode shapes {shapes} 1e-4 (largest difference "
                f"{self.mode_shape_max_abs_error.max():.1e}). {self.evaluation.caption()}</p>"
                + self.to_frame().to_html(index=False, float_format=lambda v: f"{v:.5g}"))

    def to_dict(self) -> dict:
        return {
            "settings": {"realizations": self.evaluation.n_realizations, "seed": self.evaluation.seed,
                         "initial": self.evaluation.initial, **self.evaluation.conventions.to_dict(),
                         "road": self.evaluation.road.to_dict(), "vehicle": self.evaluation.vehicle.to_dict()},
            "rows": [r.to_dict() for r in self.rows],
            "table_11_max_abs_error_per_mode": self.mode_shape_max_abs_error.tolist(),
            "notes": NOT_REPRODUCED,
        }


def align_mode_shapes(shapes: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Flip the sign of each mode (row) of ``shapes`` to best match ``reference``."""
    signs = np.sign(np.einsum("ij,ij->i", shapes, reference))
    signs[signs == 0] = 1.0
    return shapes * signs[:, None]


#: The absolute-convention F2 against Table 9: the 50-realization mean scatters by about 0.2 % and
#: the paper's record has details it does not state (its aliasing, its realizations); 3 % is the
#: acceptance figure of this reading of Eq. 25, which is not fitted to the paper.
F2_ABSOLUTE_TOLERANCE = 0.03
F2_ABSOLUTE_VARIANCE = ("the paper's F2 variance (2.7e-6) is that of the signed convention (2.0e-6), not of the "
                        "absolute one (3.9e-7): its mean reads as the absolute convention, its variance as the signed")


def reproduce(*, fidelity: TimeFidelity = TimeFidelity(), road: Road | None = None, vehicle: Vehicle | None = None,
              conventions: Conventions = Conventions()) -> Reproduction:
    """Compute Tables 8-11 for x_R and pair them with the paper's values (the time method at ``fidelity``).

    Table 9's F2 is shown in both conventions (Eq. 25 as printed, and the mean of |F_di/G_i|); the
    ``conventions``' F2 comes first and is the evaluation's. F3 is the paper's signed maximum (Eq. 34)."""
    data = paper_data()
    vehicle = vehicle or Vehicle()
    design = Design.reference()
    modes = modal_analysis(design, vehicle)
    rows: list[Row] = []
    for i, (p, w) in enumerate(zip(data["table_10_natural_frequencies_hz"], modes.natural_frequencies)):
        rows.append(Row("10", f"f{i + 1} (Hz)", p, float(w), tolerance="1e-4", bound=1e-4))
    ref_shapes = np.array(data["table_11_mode_shapes_columns"])
    aligned = align_mode_shapes(modes.mode_shapes, ref_shapes)
    shape_err = np.abs(aligned - ref_shapes).max(axis=1)

    ev = evaluate(design, road=road, vehicle=vehicle, fidelity=fidelity, conventions=conventions)
    factor = _variance_factor(fidelity.realizations)
    var_tol = dict(tolerance=f"factor {factor:.2g}", bound=factor)
    t8 = data["table_8_reference_rms"]
    for key, field, unit in (("z", "rms_z", "m|rad"), ("zdot", "rms_zdot", "m/s|rad/s"),
                             ("zddot", "rms_zddot", "m/s²|rad/s²")):
        mean, var = ev.mean(field)[0], ev.var(field)
        for i, dof in enumerate(DOF_NAMES):
            u = unit.split("|")[1 if i in (2, 3) else 0]
            rows.append(Row("8", f"RMS {key} {dof} ({u}) mean", t8["mean"][key][i], float(mean[i]),
                            tolerance="8 %", bound=0.08))
            if var is not None:
                rows.append(Row("8", f"RMS {key} {dof} var", t8["var"][key][i], float(var[0, i]),
                                ALIASED if key == "zddot" and i >= 4 else "", **var_tol))
    t9 = data["table_9_reference_objectives"]
    f2_rows = {"signed": ("F2", "F2 (signed, Eq. 25)"), "absolute": ("F2_absolute", "F2 (absolute |F_di/G_i|)")}
    order = ["absolute", "signed"] if conventions.absolute_f2 else ["signed", "absolute"]
    objectives = [("F1", "F1", "F1_m_per_s2")] + [(f2_rows[m][0], f2_rows[m][1], "F2") for m in order] \
        + [("F3", "F3", "F3_mm")]
    for field, label, key in objectives:
        if field == "F2_absolute":
            rows.append(Row("9", f"{label} mean", t9[key]["mean"], float(ev.mean(field)[0]), "",
                            f"{100 * F2_ABSOLUTE_TOLERANCE:g} %", F2_ABSOLUTE_TOLERANCE))
        else:
            rows.append(Row("9", f"{label} mean", t9[key]["mean"], float(ev.mean(field)[0]),
                            NOT_REPRODUCED.get(field, ""), "" if field in NOT_REPRODUCED else "10 %", 0.10))
        var = ev.var(field)
        if var is not None:
            if field == "F1":
                rows.append(Row("9", f"{label} var", t9[key]["var"], float(var[0]), NOT_REPRODUCED["F1_var"]))
            else:
                note = F2_ABSOLUTE_VARIANCE if field == "F2_absolute" else ""
                rows.append(Row("9", f"{label} var", t9[key]["var"], float(var[0]), note, **var_tol))
    return Reproduction(tuple(rows), shape_err, ev)
