"""Operating conditions and missions: objectives aggregated over a usage spectrum (docs/method.md).

A :class:`Condition` is a named operating point (a road at a speed, a payload) with a weight, its
share of the usage. A :class:`Mission` is a set of conditions with the rule that combines each
objective over them (``over_conditions``):

* ``energy``: the energy-equivalent value sqrt(Σ wᵢ Fᵢ²) of RMS quantities (ISO 2631-1 Annex B's
  energy-equivalent acceleration of exposures of durations in proportion to wᵢ); for the VDV the
  fourth-power rule (Σ wᵢ (T/Tᵢ) VDVᵢ⁴)^¼ (ISO 2631-1 6.3.2: doses add as fourth powers), T the
  usage-weighted record duration Σ wᵢ Tᵢ, so that equal records give (Σ wᵢ VDVᵢ⁴)^¼;
* ``weighted``: the usage-weighted mean Σ wᵢ Fᵢ;
* ``worst``: the largest value over the conditions.

Weights must be positive and are normalised to sum to 1. Constraints hold at the worst condition
(every condition must meet them). Each condition has its own seeds: conditions on the same road
share them (common random numbers across payloads), different roads take the next seeds.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from workbench.errors import InputError, one_of
from workbench.results import ResultTable
from workbench.road import Road
from workbench.settings import Conventions
from workbench.statics import Payload, as_payloads
from workbench.vehicle import Vehicle

AGGREGATIONS = ("energy", "weighted", "worst")
DEFAULT_OVER_CONDITIONS = {"F1": "energy", "F2": "energy", "F3": "worst"}


@dataclass(frozen=True)
class Condition:
    """A named operating point with its share of the usage.

    Attributes
    ----------
    name : str
    weight : float; > 0, normalised over the mission
    road : Road; the road, speed and record of this condition
    payload : tuple of Payload; added to the mission's vehicle
    """

    name: str
    weight: float
    road: Road = field(default_factory=Road)
    payload: tuple[Payload, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError("condition.name", self.name, "a non-empty string")
        w = self.weight
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w <= 0:
            raise InputError(f"condition '{self.name}'.weight", w, "a finite number > 0 (its share of the usage)")
        if not isinstance(self.road, Road):
            raise InputError(f"condition '{self.name}'.road", self.road, "a workbench.road.Road")
        object.__setattr__(self, "weight", float(w))
        object.__setattr__(self, "payload", as_payloads(self.payload))

    def vehicle(self, base: "Vehicle | Sequence[Vehicle] | None") -> "Vehicle | list[Vehicle]":
        """The mission's vehicle (default the paper's car), or one per design, with this condition's payload."""
        if base is not None and not isinstance(base, Vehicle):
            return [self.vehicle(v) for v in base]
        base = base or Vehicle()
        return base.with_payload(*self.payload) if self.payload else base

    def to_dict(self) -> dict:
        return {"name": self.name, "weight": self.weight, "road": self.road.to_dict(),
                "payload": [p.to_dict() for p in self.payload]}

    @contextlib.contextmanager
    def named(self, source: str | None = None):
        """Name this condition (and ``source``, its file) in a payload's refusal raised inside: a laden car
        that would lift a wheel says where its payload was given."""
        try:
            yield
        except InputError as exc:
            if exc.parameter != "payload":
                raise
            where = f"{source}: " if source else ""
            raise InputError(f"{where}condition '{self.name}'.payload", exc.value, exc.accepted) from None


def check_rule(objective: str, rule: str) -> str:
    if rule not in AGGREGATIONS:
        raise InputError(f"over_conditions.{objective}", rule, one_of(AGGREGATIONS, rule))
    return rule


@dataclass(frozen=True)
class Mission:
    """Conditions and the rule of each objective over them (see the module docstring)."""

    conditions: tuple[Condition, ...]
    over: Mapping[str, str] = field(default_factory=lambda: dict(DEFAULT_OVER_CONDITIONS))

    def __post_init__(self) -> None:
        conditions = tuple(self.conditions)
        if not conditions or not all(isinstance(c, Condition) for c in conditions):
            raise InputError("conditions", f"{len(conditions)} entries", "one or more workbench.conditions.Condition")
        names = [c.name for c in conditions]
        for n in names:
            if names.count(n) > 1:
                raise InputError("condition.name", n, "a name used by one condition only")
        over = dict(DEFAULT_OVER_CONDITIONS)
        for objective, rule in dict(self.over).items():
            if objective not in DEFAULT_OVER_CONDITIONS:
                raise InputError("over_conditions", objective, one_of(tuple(DEFAULT_OVER_CONDITIONS), objective))
            over[objective] = check_rule(objective, rule)
        object.__setattr__(self, "conditions", conditions)
        object.__setattr__(self, "over", over)

    @classmethod
    def of(cls, conditions: "Mission | Sequence[Condition]") -> "Mission":
        return conditions if isinstance(conditions, Mission) else cls(tuple(conditions))

    @property
    def weights(self) -> np.ndarray:
        """The normalised weights, shape (C,), summing to 1."""
        w = np.array([c.weight for c in self.conditions])
        return w / w.sum()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.conditions)

    def seeds(self, seed: int) -> tuple[int, ...]:
        """Each condition's seed: ``seed`` for the first road, ``seed + 1`` for the next distinct road..."""
        roads: list[Road] = []
        out = []
        for c in self.conditions:
            if c.road not in roads:
                roads.append(c.road)
            out.append(seed + roads.index(c.road))
        return tuple(out)

    def rules(self, objectives: Sequence[str] = ("F1", "F2", "F3")) -> tuple[str, ...]:
        return tuple(self.over[o] for o in objectives)

    def aggregate(self, F: np.ndarray, variances: np.ndarray | None = None, *,
                  vdv: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """Each condition's objectives combined by the mission's rules: the one place they are applied.

        Parameters
        ----------
        F : ndarray, shape (..., C, 3)
            F1, F2, F3 per condition, in the mission's order.
        variances : ndarray, shape (..., C, 3), optional
            Their variances over realizations.
        vdv : bool
            F1 is a VDV: its ``energy`` rule is the fourth-power one, over the conditions' durations.

        Returns
        -------
        aggregate : ndarray, shape (..., 3)
        variance : ndarray, shape (..., 3), or None without ``variances`` (first-order propagation)
        """
        F, w = np.asarray(F, dtype=float), self.weights
        durations = np.array([c.road.duration for c in self.conditions])
        fourth = (vdv, False, False)
        A = np.stack([aggregate(F[..., j], w, rule, fourth_power=fourth[j], durations=durations)
                      for j, rule in enumerate(self.rules())], axis=-1)
        if variances is None:
            return A, None
        V = np.asarray(variances, dtype=float)
        return A, np.stack([aggregate_variance(F[..., j], V[..., j], w, rule, fourth_power=fourth[j],
                                               durations=durations) for j, rule in enumerate(self.rules())], axis=-1)

    def to_dict(self) -> dict:
        return {"over_conditions": dict(self.over),
                "conditions": [{**c.to_dict(), "normalised_weight": float(w)}
                               for c, w in zip(self.conditions, self.weights)]}


def aggregate(values: np.ndarray, weights: np.ndarray, rule: str, *, fourth_power: bool = False,
              durations: np.ndarray | None = None) -> np.ndarray:
    """Combine per-condition values (last axis, C) by ``rule`` with normalised ``weights`` (C,).

    ``fourth_power``: the values are VDVs of records of ``durations`` (s, (C,)), and ``energy`` is
    the fourth-power rule (see the module docstring).
    """
    v = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    if rule == "worst":
        return v.max(axis=-1)
    if rule == "weighted":
        return v @ w
    if fourth_power:
        T = np.asarray(durations, dtype=float)
        return ((v**4) @ (w * (w @ T) / T)) ** 0.25
    return np.sqrt((v**2) @ w)


def aggregate_variance(values: np.ndarray, variances: np.ndarray, weights: np.ndarray, rule: str, *,
                       fourth_power: bool = False, durations: np.ndarray | None = None) -> np.ndarray:
    """The variance of :func:`aggregate` by first-order propagation (the conditions' realizations are
    independent): Σᵢ (∂A/∂Fᵢ)² varᵢ; for ``worst`` the variance of the worst condition."""
    v, s2, w = (np.asarray(a, dtype=float) for a in (values, variances, weights))
    if rule == "worst":
        return np.take_along_axis(s2, v.argmax(axis=-1)[..., None], axis=-1)[..., 0]
    if rule == "weighted":
        grad = np.broadcast_to(w, v.shape)
    else:
        A = aggregate(v, w, rule, fourth_power=fourth_power, durations=durations)[..., None]
        with np.errstate(invalid="ignore", divide="ignore"):
            if fourth_power:
                T = np.asarray(durations, dtype=float)
                grad = np.where(A > 0, (w * (w @ T) / T) * v**3 / A**3, 0.0)
            else:
                grad = np.where(A > 0, w * v / A, 0.0)
    return (grad**2 * s2).sum(axis=-1)


@dataclass(frozen=True)
class MissionResult(ResultTable):
    """An evaluation over a mission: the aggregate and each condition's own result.

    :meth:`to_frame` has a row per design and condition (index ``design``, ``condition``), the
    aggregate under the condition ``"mission"``.

    Attributes
    ----------
    mission : Mission
    results : tuple; one evaluation per condition (:class:`workbench.evaluation.Evaluation` or
        :class:`workbench.frequency.FrequencyEvaluation`), in the mission's order
    seeds : tuple of int or None; each condition's seed (None in the frequency domain)
    """

    mission: Mission
    results: tuple
    seeds: tuple

    @property
    def designs(self) -> np.ndarray:
        return self.results[0].designs

    def per_condition(self) -> np.ndarray:
        """Each condition's objectives, shape (D, C, 3): F1 (m/s²), F2, F3 (mm)."""
        return np.stack([r.objectives() for r in self.results], axis=1)

    def per_condition_variances(self) -> np.ndarray | None:
        """Each condition's objective variances over realizations, (D, C, 3); None with one realization."""
        v = [getattr(r, "objective_variances", lambda: None)() for r in self.results]
        return None if any(x is None for x in v) else np.stack(v, axis=1)

    def per_condition_intervals(self) -> np.ndarray | None:
        """Half-widths of the 95 % confidence intervals of each condition's mean objectives, (D, C, 3)
        (:meth:`~workbench.results.ResultTable.objective_intervals` of each condition's result)."""
        v = [r.objective_intervals() for r in self.results]
        return None if any(x is None for x in v) else np.stack(v, axis=1)

    def objectives(self) -> np.ndarray:
        """The aggregate objectives, shape (D, 3), by the mission's rules (:meth:`Mission.aggregate`)."""
        return self.mission.aggregate(self.per_condition())[0]

    def objective_variances(self) -> np.ndarray | None:
        """Variances of the aggregate objectives (first-order propagation), (D, 3); None without."""
        V = self.per_condition_variances()
        return None if V is None else self.mission.aggregate(self.per_condition(), V)[1]

    def samples(self) -> int:
        return self.results[0].samples()

    def _rule(self, name: str) -> str:
        """The rule a statistic aggregates by: its objective's, or energy (an RMS over the usage)."""
        objective = {"F2_absolute": "F2", "F3_absolute": "F3"}.get(name, name)
        return self.mission.over.get(objective, "energy")

    def mean(self, name: str) -> np.ndarray:
        """The mission's value of a statistic (:data:`workbench.results.STATISTICS`), shape (D, ...): an
        objective by its rule (F1 to F3: :meth:`objectives`' columns), an RMS value energy-equivalent,
        sqrt(Σ w_c rms_c²)."""
        per = np.stack([r.mean(name) for r in self.results], axis=-1)
        return aggregate(per, self.mission.weights, self._rule(name))

    def var(self, name: str) -> np.ndarray | None:
        """The variance of :meth:`mean` by first-order propagation of each condition's; None where a
        condition has none (one realization)."""
        per_var = [r.var(name) for r in self.results]
        if any(v is None for v in per_var):
            return None
        per = np.stack([r.mean(name) for r in self.results], axis=-1)
        return aggregate_variance(per, np.stack(per_var, axis=-1), self.mission.weights, self._rule(name))

    def caption(self) -> str:
        names = ", ".join(f"{c.name} ({w:.3g})" for c, w in zip(self.mission.conditions, self.mission.weights))
        return f"Mission of {len(self.results)} conditions, normalised weights: {names}. " + \
            self.results[0].caption().split(";")[0]

    def to_frame(self):
        """DataFrame indexed by (design, condition): each condition's objectives, then the aggregate ("mission")."""
        import pandas as pd
        parts = [r.to_frame() for r in self.results] + [ResultTable.to_frame(self)]
        frame = pd.concat(parts, keys=[c.name for c in self.mission.conditions] + ["mission"], names=["condition"])
        frame = frame.reorder_levels(["design", "condition"]).sort_index(level="design", sort_remaining=False)
        frame.attrs = {"units": parts[-1].attrs["units"], "caption": self.caption()}
        return frame

    def to_dict(self, index: int = 0) -> dict:
        """The aggregate as ``objectives`` and each condition's JSON object under ``conditions``."""
        agg, var = self.objectives()[index], self.objective_variances()
        first = self.results[0].to_dict(index)
        shared = ("design", "method", "realizations", "initial", "engine", *Conventions().to_dict(),
                  "discretisation", "out_of_bounds", "units")
        out = {k: first[k] for k in shared if k in first}  # the settings every condition shares
        out["objectives"] = {n: {"mean": float(agg[j]), "var": None if var is None else float(var[index, j])}
                             for j, n in enumerate(("F1", "F2", "F3"))}
        out["over_conditions"] = dict(self.mission.over)
        conditions = []
        for c, w, s, r in zip(self.mission.conditions, self.mission.weights, self.seeds, self.results):
            d = r.to_dict(index)
            conditions.append({"name": c.name, "weight": c.weight, "normalised_weight": float(w), "seed": s,
                               "road": d["road"], "payload": [p.to_dict() for p in c.payload],
                               "objectives": d["objectives"], "rms": d.get("rms"),
                               **{k: d[k] for k in ("wheel_lift", "peak_load_factor", "contacts", "peaks", "comfort")
                                  if k in d}})
        out["conditions"] = conditions
        return out
