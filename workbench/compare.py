"""Time domain beside frequency domain for one design: every RMS value and objective.

For a vehicle with nonlinear elements the time domain (the compiled Newmark-Newton stepper) is
the truth and the frequency-domain value the equivalent-linear estimate (:mod:`workbench.equivalent`);
their difference is that estimate's error.

The time-domain mean over R realizations carries a 95 % confidence interval from Student's t
(R − 1 degrees of freedom). The frequency-domain value is the stationary expectation of the
Newmark recurrence (``newmark``) or of the continuous model (``exact``); their difference is the
integration error of Δt, which the paper does not report.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.comfort import COMFORT_UNITS
from workbench.defaults import SEED
from workbench.errors import InputError
from workbench.evaluation import Evaluation, evaluate, mean_confidence
from workbench.frequency import FrequencyEvaluation, frequency_evaluate
from workbench.road import Road
from workbench.settings import Conventions, Execution, TimeFidelity
from workbench.vehicle import CORNERS, DOF_NAMES, Design, Vehicle

QUANTITIES: tuple[tuple[str, str, tuple[str, ...], str], ...] = (
    # (group, Evaluation/FrequencyEvaluation field, labels, unit)
    ("objective", "F1", ("F1",), "m/s²"),
    ("objective", "F2", ("F2",), "-"),
    ("objective", "F3", ("F3",), "mm"),
    ("rms z", "rms_z", DOF_NAMES, "m|rad"),
    ("rms zdot", "rms_zdot", DOF_NAMES, "m/s|rad/s"),
    ("rms zddot", "rms_zddot", DOF_NAMES, "m/s²|rad/s²"),
    ("rms stroke", "rms_stroke", CORNERS, "m"),
)
#: ISO 2631-1 rows (workbench.comfort.ComfortMetrics); the VDV and the MTVV have no frequency-domain
#: estimate (they need the record), so their frequency columns are empty.
COMFORT_ROWS: tuple[str, ...] = ("a_w", "a_roll", "a_pitch", "a_v", "peak", "crest_factor", "vdv", "mtvv",
                                  "absorbed_power")


def _number(x: float) -> float | None:
    return None if not np.isfinite(x) else x


@dataclass(frozen=True)
class ComparisonRow:
    group: str
    name: str
    time_mean: float
    ci_low: float
    ci_high: float
    frequency: float
    exact: float
    unit: str = ""

    @property
    def relative_difference(self) -> float:
        """(time mean − frequency) / frequency."""
        return (self.time_mean - self.frequency) / self.frequency

    @property
    def discretisation_error(self) -> float:
        """(Newmark − exact) / exact: what Δt costs in this quantity."""
        return (self.frequency - self.exact) / self.exact

    @property
    def within_ci(self) -> bool:
        return self.ci_low <= self.frequency <= self.ci_high

    def to_dict(self) -> dict:
        """JSON row; the frequency columns are null where the quantity has no frequency-domain estimate."""
        return {"group": self.group, "name": self.name, "time_mean": self.time_mean,
                "time_ci95": [_number(self.ci_low), _number(self.ci_high)], "frequency": _number(self.frequency),
                "frequency_exact": _number(self.exact), "relative_difference": _number(self.relative_difference),
                "newmark_vs_exact": _number(self.discretisation_error),
                "frequency_within_ci": self.within_ci if np.isfinite(self.frequency) else None}


@dataclass(frozen=True)
class Comparison:
    rows: tuple[ComparisonRow, ...]
    time: Evaluation
    frequency: FrequencyEvaluation
    exact: FrequencyEvaluation

    def to_markdown(self) -> str:
        """Every quantity: time mean with its 95 % CI, frequency value, difference, Newmark vs exact."""
        lines = ["| quantity | time mean | 95 % CI | frequency (Newmark) | difference | Newmark vs exact |",
                 "|---|---|---|---|---|---|"]
        for r in self.rows:
            if not np.isfinite(r.frequency):
                lines.append(f"| {r.group} {r.name} | {r.time_mean:.4g} | [{r.ci_low:.4g}, {r.ci_high:.4g}] | "
                             "no frequency-domain estimate (needs the record) | | |")
                continue
            lines.append(f"| {r.group} {r.name} | {r.time_mean:.4g} | [{r.ci_low:.4g}, {r.ci_high:.4g}] | "
                         f"{r.frequency:.4g} | {100 * r.relative_difference:+.2f} % | "
                         f"{100 * r.discretisation_error:+.2f} % |")
        return "\n".join(lines)

    def to_frame(self):
        """pandas DataFrame, a row per quantity (index ``group``, ``quantity``): its unit, the time-domain
        mean and 95 % interval, the frequency-domain value (Newmark; NaN where it has none), their
        difference and the Newmark-against-exact difference (%), and whether the interval holds it."""
        import pandas as pd
        frame = pd.DataFrame([{"group": r.group, "quantity": r.name, "unit": r.unit, "time mean": r.time_mean,
                               "CI low": r.ci_low, "CI high": r.ci_high, "frequency": r.frequency,
                               "difference %": 100 * r.relative_difference, "Newmark vs exact %":
                               100 * r.discretisation_error, "in CI": r.within_ci if np.isfinite(r.frequency) else None}
                              for r in self.rows]).set_index(["group", "quantity"])
        return frame

    def _repr_html_(self) -> str:
        held = sum(r.within_ci for r in self.rows if np.isfinite(r.frequency))
        estimated = sum(np.isfinite(r.frequency) for r in self.rows)
        return (f"<p>{self.time.caption()}: the frequency-domain value inside the time domain's 95 % interval for "
                f"{held} of {estimated} quantities</p>" + self.to_frame().to_html(float_format=lambda v: f"{v:.4g}"))

    def to_dict(self) -> dict:
        return {"design": Design.from_array(self.time.designs[0]).to_dict(),
                "realizations": self.time.n_realizations, "seed": self.time.seed,
                "initial": self.time.initial, "engine": self.time.engine, **self.time.conventions.to_dict(),
                "discretisation": "newmark", "road": self.time.road.to_dict(),
                "rows": [r.to_dict() for r in self.rows],
                **({"contacts": self.time.contacts.to_dict()} if self.time.contacts is not None else {}),
                **({"equivalent_linear": self.frequency.equivalent[0].to_dict()} if self.frequency.equivalent else {}),
                "F3_smooth": {"frequency": float(self.frequency.F3_smooth[0]),
                              "frequency_exact": float(self.exact.F3_smooth[0])}}


def require_interval(fidelity: TimeFidelity) -> TimeFidelity:
    """The rule of :func:`compare`'s fidelity: at least two realizations (Student's interval needs a
    sample variance)."""
    if fidelity.realizations < 2:
        raise InputError("realizations", fidelity.realizations, "an integer >= 2 (a confidence interval needs two)")
    return fidelity


def compare(design: Design | None = None, *, road: Road | None = None, vehicle: Vehicle | None = None,
            fidelity: TimeFidelity = TimeFidelity(), conventions: Conventions = Conventions(),
            execution: Execution = Execution()) -> Comparison:
    """Time-domain statistics beside the frequency-domain values for one design.

    ``fidelity``: the time method's realizations, seed, start and engine (:func:`workbench.evaluation.evaluate`);
    ``execution``: its pool and progress (:class:`~workbench.settings.Execution`);
    ``conventions``: those of the F2 and F3 rows (the frequency domain's absolute F2 is its exact
    Gaussian value, its absolute F3 Davenport's peak of |f_di|).
    """
    design = design or Design()
    require_interval(fidelity)
    road = road or Road()
    road.require_stationary("in compare (beside the frequency domain)")
    vehicle = vehicle or Vehicle()
    time = evaluate(design, road=road, vehicle=vehicle, fidelity=fidelity, conventions=conventions, comfort=True,
                    execution=execution)
    freq, exact = (frequency_evaluate(design, road=road, vehicle=vehicle, discretisation=d, conventions=conventions)
                   for d in ("newmark", "exact"))
    rows = []
    for group, field, labels, unit in QUANTITIES:
        field = conventions.field(field)  # F2_absolute, F3_absolute in the absolute conventions
        mean, half = mean_confidence(getattr(time.metrics, field)[0])  # per realization: (R,) or (R, n)
        fv = np.atleast_1d(freq.mean(field)[0])
        ev = np.atleast_1d(exact.mean(field)[0])
        for i, label in enumerate(labels):
            m, h = np.atleast_1d(mean)[i], np.atleast_1d(half)[i]
            linear, angular = (unit.split("|") * 2)[:2]  # pitch z3 and roll z4 in rad
            rows.append(ComparisonRow(group, label, float(m), float(m - h), float(m + h), float(fv[i]), float(ev[i]),
                                      angular if label in ("z3", "z4") else linear))
    for key in COMFORT_ROWS:
        m, h = mean_confidence(getattr(time.comfort, key)[0])
        fv, ev = (float(getattr(f.comfort, key)[0, 0]) for f in (freq, exact))  # NaN: no estimate (VDV, MTVV)
        rows.append(ComparisonRow("iso 2631", key, float(m), float(m - h), float(m + h), fv, ev, COMFORT_UNITS[key]))
    return Comparison(tuple(rows), time, freq, exact)


@dataclass(frozen=True)
class Convergence:
    """Running mean of a per-realization quantity with its 95 % confidence half-width.

    Attributes
    ----------
    realizations : ndarray, shape (R,); 1 .. R
    mean, half_width : ndarray, shape (R,); after r realizations (half-width NaN at r = 1)
    """

    realizations: np.ndarray
    mean: np.ndarray
    half_width: np.ndarray


def convergence(per_realization: np.ndarray) -> Convergence:
    """How the time-domain mean of a quantity settles as realizations are added."""
    x = np.asarray(per_realization, dtype=float).ravel()
    parts = [mean_confidence(x[:k]) for k in range(1, x.size + 1)]
    return Convergence(np.arange(1, x.size + 1), np.array([m for m, _ in parts]), np.array([h for _, h in parts]))


@dataclass(frozen=True)
class EquivalentSweep:
    """The equivalent-linear estimate against the nonlinear time domain over road classes and speeds.

    Attributes
    ----------
    classes : tuple of str;  speeds : tuple of float, m/s
    time, time_half_width : ndarray, shape (C, S, 3); F1, F2, F3 time-domain means and their 95 % CI half-widths
    frequency : ndarray, shape (C, S, 3); the equivalent-linear estimates
    airborne_fraction, bump_fraction, rebound_fraction : ndarray, shape (C, S); the worst wheel's, time domain
    lift_probability : ndarray, shape (C, S); the worst wheel's Gaussian P(F_d/G < −1) of the estimate
    """

    classes: tuple[str, ...]
    speeds: tuple[float, ...]
    time: np.ndarray
    time_half_width: np.ndarray
    frequency: np.ndarray
    airborne_fraction: np.ndarray
    bump_fraction: np.ndarray
    rebound_fraction: np.ndarray
    lift_probability: np.ndarray

    @property
    def relative_error(self) -> np.ndarray:
        """(estimate − time mean) / time mean, shape (C, S, 3)."""
        return (self.frequency - self.time) / self.time

    @property
    def contact_fraction(self) -> np.ndarray:
        """The largest of the airborne, bump-stop and rebound-stop fractions, shape (C, S)."""
        return np.maximum(self.airborne_fraction, np.maximum(self.bump_fraction, self.rebound_fraction))

    def to_frame(self):
        """pandas DataFrame, a row per (road class, speed): the share of the time the elements act and the
        estimate's Gaussian lift-off probability (worst wheel, %), and each objective's estimate error (%)."""
        import pandas as pd
        index = pd.MultiIndex.from_product([self.classes, self.speeds], names=["class", "speed (m/s)"])
        err = 100.0 * self.relative_error.reshape(-1, 3)
        return pd.DataFrame({"engaged (% of time)": 100.0 * self.contact_fraction.ravel(),
                             "Gaussian P(lift) (%)": 100.0 * self.lift_probability.ravel(),
                             **{f"{n} error (%)": err[:, j] for j, n in enumerate(("F1", "F2", "F3"))}}, index=index)


def equivalent_sweep(design: Design, vehicle: Vehicle, *, classes=("A", "B", "C", "D", "E"), speeds=(10.0, 20.0, 30.0),
                     realizations: int = 10, seed: int = SEED, duration: float = 50.0) -> EquivalentSweep:
    """Where linear theory breaks: the equivalent-linear F1, F2, F3 of ``design`` on a nonlinear
    ``vehicle`` against its nonlinear time domain, on each road class at each speed (the paper's
    grid, ``duration`` seconds; common random numbers within each road)."""
    C, S = len(classes), len(speeds)
    shape = (C, S)
    t, h, f = np.empty(shape + (3,)), np.empty(shape + (3,)), np.empty(shape + (3,))
    air, bump, reb, lift = (np.zeros(shape) for _ in range(4))
    for i, cls in enumerate(classes):
        for j, v in enumerate(speeds):
            road = Road(road_class=cls, speed=float(v), duration=duration)
            ev = evaluate(design, road=road, vehicle=vehicle,
                          fidelity=TimeFidelity(realizations=realizations, seed=seed))
            per = np.stack([ev.metrics.F1[0], ev.metrics.F2[0], ev.metrics.F3[0]], axis=-1)
            t[i, j], h[i, j] = mean_confidence(per)
            fe = frequency_evaluate(design, road=road, vehicle=vehicle, outputs="objectives")
            f[i, j] = fe.objectives()[0]
            if ev.contacts is not None:
                c = ev.contacts
                air[i, j], bump[i, j], reb[i, j] = (getattr(c, n)[0].mean(axis=0).max() for n in
                                                    ("airborne_fraction", "bump_fraction", "rebound_fraction"))
            if fe.equivalent:
                lift[i, j] = fe.equivalent[0].lift_probability[0].max()
    return EquivalentSweep(tuple(classes), tuple(float(s) for s in speeds), t, h, f, air, bump, reb, lift)


def contrasting_pairs(front_a_X: np.ndarray, front_a_F: np.ndarray, front_b_X: np.ndarray, front_b_F: np.ndarray, *,
                      lower: np.ndarray, upper: np.ndarray, nadir: np.ndarray, n: int = 3) -> list[tuple[int, int]]:
    """Pairs (index in front a, index in front b) of designs with close objectives and the most different
    suspension designs: each b design's nearest a design in objective space (scaled by ``nadir``); of the
    closer half of those pairs, the ``n`` whose six suspension variables differ most (log scale over the
    bounds ``lower``, ``upper``)."""
    scale = np.log(np.asarray(upper[:6], dtype=float) / np.asarray(lower[:6], dtype=float))
    Fa, Fb = np.asarray(front_a_F) / nadir, np.asarray(front_b_F) / nadir
    d_obj = np.linalg.norm(Fb[:, None, :] - Fa[None, :, :], axis=-1)
    nearest = np.argmin(d_obj, axis=1)
    close = d_obj[np.arange(len(Fb)), nearest]
    d_design = np.linalg.norm(np.log(np.asarray(front_b_X)[:, :6] / np.asarray(front_a_X)[nearest, :6]) / scale, axis=1)
    candidates = np.flatnonzero(close <= np.median(close))
    best = candidates[np.argsort(-d_design[candidates], kind="stable")][:n]
    return [(int(nearest[i]), int(i)) for i in best]
