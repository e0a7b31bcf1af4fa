"""How a study evaluates a batch of designs: its fidelity (time or frequency domain, over its
conditions), its objectives in F1's place (``comfort``), its constraints' quantities, and the archive
in front of it (:class:`ArchivedEvaluator`: every design looked up first, the missing ones evaluated
in one batch and stored in one transaction), counted by :class:`EvaluationCounter`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from dataclasses import dataclass, field
from functools import partial
from typing import Callable

import numpy as np

from workbench.archive import Archive, Record
from workbench.comfort import COMFORT_KEYS
from workbench.evaluation import evaluate, resolve_engine, time_quantity
from workbench.settings import TimeFidelity
from workbench.frequency import frequency_evaluate
from workbench.objectives import OBJECTIVES
from workbench.parallel import map_designs
from workbench.constraints import violations
from workbench.study import Study
from workbench.errors import InputError
from workbench.road import Road
from workbench.vehicle import Vehicle


Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None, list[dict], float]]


def time_engine(study: Study, fidelity: dict | None = None) -> str:
    """The time-domain engine of the study's evaluations at ``fidelity`` (the study's by default).

    It must not depend on how a batch is split over workers (serial and Dask give the same
    numbers): 'auto' decides by the vehicle alone (the compiled recurrence for the linear car, the
    Newton kernel for a nonlinear one), never by the number of designs.
    """
    f = study.fidelity if fidelity is None else fidelity
    return resolve_engine("auto", study.road, f["initial"], study.vehicle, controlled=study.space.controller is not None)


def make_evaluator(study: Study, *, fidelity: dict | None = None, pool=None) -> Evaluator:
    """A batch evaluator for the study's fidelity: X (n, 6) -> (means (n, 3), variances or None,
    rms dicts, wall time per design). With a ``pool`` (see :mod:`workbench.parallel`) the batch
    is split over its workers; the results are the same."""
    fidelity = fidelity or study.fidelity
    if pool is not None and pool.n_workers > 1:
        study.road.warn_nyquist()  # once, here: the workers stay quiet

        def run_parallel(X: np.ndarray):
            t0 = time.perf_counter()
            parts = map_designs(partial(_evaluate_chunk, study=study, fidelity=fidelity), X, pool)
            F = np.concatenate([p[0] for p in parts])
            var = None if parts[0][1] is None else np.concatenate([p[1] for p in parts])
            rms = [r for p in parts for r in p[2]]
            return F, var, rms, (time.perf_counter() - t0) / len(X)
        return run_parallel

    quantities = sorted({c.quantity for c in study.constraints})
    comfort = study.comfort != "a_w" or any(q in COMFORT_KEYS for q in quantities)

    def run_group(X: np.ndarray, vehicle, controller, road, seed) -> tuple[np.ndarray, np.ndarray | None, list[dict]]:
        """One batch of suspension designs (n, 6) on one vehicle or one per design, with their controllers
        (None: passive), on one road."""
        if fidelity["method"] == "frequency":
            F, var, rms, value = _frequency_group(study, fidelity, X, vehicle, controller, road)
        else:
            F, var, rms, value = _time_group(study, fidelity, X, vehicle, controller, road, seed, comfort)
        if quantities:  # archived with the record: feasibility is read back, never recomputed
            for i, r in enumerate(rms):
                r["constraints"] = {q: value(q, i) for q in quantities}
        return F, var, rms

    def run_mission(X: np.ndarray, vehicle, controller) -> tuple[np.ndarray, np.ndarray | None, list[dict]]:
        """The batch over the study's conditions: each condition's objectives, constraints and contacts are
        kept in the records (``rms["conditions"]``); the objectives and constraints aggregate over them."""
        mission = study.mission
        seeds = mission.seeds(fidelity.get("seed", 0))
        parts = []
        for c, s in zip(mission.conditions, seeds):
            with c.named(study.path):
                parts.append(run_group(X, c.vehicle(vehicle), controller, c.road, s))
        return aggregate_records(study, parts, seeds)

    def run(X: np.ndarray):
        t0 = time.perf_counter()
        X = study.space.check(X)
        F, var, rms = np.empty((len(X), 3)), None, [None] * len(X)
        for idx, X6, vehicle in study.space.groups(X, study.vehicle):
            controller = study.space.controllers(X[idx])
            if study.mission is None:
                with _payload_named(study.path):
                    Fg, vg, rg = run_group(X6, vehicle, controller, study.road, fidelity.get("seed"))
            else:
                Fg, vg, rg = run_mission(X6, vehicle, controller)
            F[idx] = Fg
            if vg is not None:
                var = np.empty((len(X), 3)) if var is None else var
                var[idx] = vg
            for i, r in zip(idx, rg):
                rms[i] = r
        return F, var, rms, (time.perf_counter() - t0) / len(X)

    return run


def _frequency_group(study: Study, fidelity: dict, X: np.ndarray, vehicle, controller, road: Road):
    """A batch in the frequency domain: ``(F, None, rms dicts, value(quantity, i))``."""
    fe = frequency_evaluate(X, road=road, vehicle=vehicle, discretisation=fidelity["discretisation"],
                            conventions=study.conventions, controller=controller)
    F = frequency_objectives(study, fe)
    rms = [{"z": fe.rms_z[i].tolist(), "zdot": fe.rms_zdot[i].tolist(), "zddot": fe.rms_zddot[i].tolist(),
            "stroke": fe.rms_stroke[i].tolist()} for i in range(len(X))]

    def value(q: str, i: int) -> float:
        if q in OBJECTIVES:
            return float(F[i, OBJECTIVES.index(q)])
        if q == "contact_probability":
            return float(fe.contact_probability()[i].max())
        return float(getattr(fe.comfort, q)[i, 0])
    return F, None, rms, value


def _time_group(study: Study, fidelity: dict, X: np.ndarray, vehicle, controller, road: Road, seed, comfort: bool):
    """A batch in the time domain: ``(F, variances, rms dicts, value(quantity, i))``."""
    ev = evaluate(X, road=road, vehicle=vehicle, fidelity=TimeFidelity(
        realizations=fidelity["realizations"], seed=seed, initial=fidelity["initial"],
        engine=time_engine(study, fidelity)), conventions=study.conventions, comfort=comfort, controller=controller)
    F, var = time_objectives(study, ev)
    lift = ev.wheel_lift()
    rms = [{"z": ev.mean("rms_z")[i].tolist(), "zdot": ev.mean("rms_zdot")[i].tolist(),
            "zddot": ev.mean("rms_zddot")[i].tolist(), "stroke": ev.mean("rms_stroke")[i].tolist(),
            "wheel_lift": lift[i].tolist()} for i in range(len(X))]
    if ev.contacts is not None:  # what the nonlinear elements did, for the report
        rms = [{**r, "contacts": _contact_summary(ev.contacts, i)} for i, r in enumerate(rms)]
    return F, var, rms, partial(time_quantity, ev, F)


def time_objectives(study: Study, ev) -> tuple[np.ndarray, np.ndarray | None]:
    """(D, 3) means and variances of a time-domain evaluation in the study's conventions: F1 is the
    study's comfort objective (a_w, or a_v or the VDV from ``ev.comfort``)."""
    F, var = ev.objectives(), ev.objective_variances()
    if study.comfort != "a_w":  # the study's comfort objective in F1's place
        per = getattr(ev.comfort, study.comfort)
        F[:, 0] = per.mean(axis=1)
        if var is not None:
            var[:, 0] = per.var(axis=1, ddof=1)
    return F, var


def aggregate_records(study: Study, parts: list, seeds: tuple) -> tuple[np.ndarray, np.ndarray | None, list[dict]]:
    """Combine per-condition batch results ``(F (n, 3), var or None, rms dicts)`` over the study's mission.

    The objectives by the mission's rules (the VDV by its fourth-power rule), their variances by
    first-order propagation, the constraint quantities at the worst condition (the largest for a
    ``<=`` limit, the smallest for ``>=``), the RMS values as energy-equivalent values
    sqrt(Σ wᵢ rmsᵢ²), wheel lift in any condition and the contact figures at the worst condition.
    """
    mission = study.mission
    w = mission.weights
    F_c = np.stack([p[0] for p in parts], axis=1)  # (n, C, 3)
    V_c = np.stack([p[1] for p in parts], axis=1) if all(p[1] is not None for p in parts) else None
    F, var = mission.aggregate(F_c, V_c, vdv=study.comfort == "vdv")
    ops = {c.quantity: c.op for c in study.constraints}
    rms = []
    for i in range(F.shape[0]):
        per = [p[2][i] for p in parts]
        record = {key: np.sqrt(np.einsum("c,cj->j", w, np.square([r[key] for r in per]))).tolist()
                  for key in ("z", "zdot", "zddot", "stroke")}
        if "wheel_lift" in per[0]:
            record["wheel_lift"] = np.any([r["wheel_lift"] for r in per], axis=0).tolist()
        if "contacts" in per[0]:
            record["contacts"] = {k: max(r["contacts"][k] for r in per) for k in per[0]["contacts"]}
        if "constraints" in per[0]:
            pick = {q: (max if ops[q] == "<=" else min) for q in per[0]["constraints"]}
            record["constraints"] = {q: pick[q](r["constraints"][q] for r in per) for q in per[0]["constraints"]}
        record["conditions"] = [{"name": c.name, "seed": s, "objectives": F_c[i, k].tolist(),
                                 "variances": None if var is None else V_c[i, k].tolist(),
                                 **{key: r[key] for key in ("constraints", "contacts", "wheel_lift") if key in r}}
                                for k, (c, s, r) in enumerate(zip(mission.conditions, seeds, per))]
        rms.append(record)
    return F, var, rms


def _contact_summary(contacts, i: int) -> dict:
    """A design's contact statistics for its archive record: means over realizations, worst wheel."""
    return {"airborne_fraction": float(contacts.airborne_fraction[i].mean(axis=0).max()),
            "lift_offs": float(contacts.lift_offs[i].mean(axis=0).max()),
            "bump_fraction": float(contacts.bump_fraction[i].mean(axis=0).max()),
            "rebound_fraction": float(contacts.rebound_fraction[i].mean(axis=0).max()),
            "peak_stop_force": float(contacts.peak_stop_force[i].max())}


def frequency_objectives(study: Study, fe) -> np.ndarray:
    """(D, 3) objectives of a frequency evaluation in the study's conventions: F1 is the study's
    comfort objective (a_v from the We/Wk-weighted spectra; the VDV has no frequency-domain value)."""
    F = fe.objectives()
    if study.comfort == "a_v":
        F[:, 0] = fe.comfort.a_v[:, 0]
    elif study.comfort == "vdv":
        raise InputError("objectives.comfort", study.comfort, "'a_w' or 'a_v' in the frequency domain")
    return F


def study_frequency_objectives(study: Study, X: np.ndarray, *, line_step: int = 1) -> np.ndarray:
    """(n, 3) frequency-domain objectives of design vectors of the study's space, in the study's
    conventions (the equivalent-linear estimate for a nonlinear vehicle): on the random part of the
    study's road, or of each of its conditions' roads, aggregated by the mission's rules; on every
    ``line_step``-th line of the road's grid."""
    X = study.space.check(X)

    def on(road, vehicle_of) -> np.ndarray:
        road = dataclasses.replace(road, events=(), random=True, df=road.df * line_step)
        F = np.empty((len(X), 3))
        for idx, X6, vehicle in study.space.groups(X, study.vehicle):
            F[idx] = frequency_objectives(study, frequency_evaluate(
                X6, road=road, vehicle=vehicle_of(vehicle), conventions=study.conventions,
                outputs="objectives" if study.comfort == "a_w" else "all", controller=study.space.controllers(X[idx])))
        return F
    if study.mission is None:
        return on(study.road, lambda v: v)
    return study.mission.aggregate(np.stack([on(c.road, c.vehicle) for c in study.mission.conditions], axis=1))[0]


def constraint_violations(study: Study, records) -> np.ndarray | None:
    """pymoo's G (n, k) of archived records (None without constraints): feasible where every g <= 0."""
    if not study.constraints:
        return None
    return np.array([violations(study.constraints, r.rms["constraints"]) for r in records])


def _evaluate_chunk(X: np.ndarray, *, study: Study, fidelity: dict):
    """Worker task: evaluate a chunk of designs (module-level, so that Dask can ship it)."""
    import warnings

    from workbench.errors import NyquistWarning
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)  # the driving process warns
        return make_evaluator(study, fidelity=fidelity)(X)


@dataclass
class EvaluationCounter:
    """What a study computed in this run and what it found in the archive."""

    computed_time_realizations: int = 0
    computed_frequency: int = 0
    from_archive: int = 0
    surrogate_predictions: int = 0
    trend_frequency: int = 0  # frequency-domain trend evaluations of the surrogate (not archived)
    diagnostics: dict = field(default_factory=dict)
    # Where a surrogate study's wall time went (s): the simulations, the trend, the GP fits and the
    # screening NSGA-II (GP predictions and pymoo, its trend excluded).
    timing: dict = field(default_factory=lambda: dict.fromkeys(("simulation", "trend", "gp_fit", "screening"), 0.0))


class ArchivedEvaluator:
    """Look designs up in the archive; evaluate and store the missing ones in one transaction."""

    def __init__(self, archive: Archive, fidelity_key: dict, fidelity: dict, evaluator: Evaluator,
                 counter: EvaluationCounter, roads: int = 1) -> None:
        self.archive, self.key, self.fidelity, self.evaluator, self.counter = (
            archive, fidelity_key, fidelity, evaluator, counter)
        self.roads = roads  # conditions per design: each is simulated with the fidelity's realizations

    def __call__(self, X: np.ndarray, *, generation: int | None, purpose: str) -> list[Record]:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        found = self.archive.lookup(self.key, X)
        missing = [i for i, r in enumerate(found) if r is None]
        self.counter.from_archive += len(X) - len(missing)
        if missing:
            F, var, rms, wall = self.evaluator(X[missing])
            method = self.fidelity["method"]
            new = [Record(X[i], F[j], None if var is None else var[j], rms[j], method,
                          self.fidelity.get("seed") if method == "time" else None,
                          self.fidelity.get("realizations") if method == "time" else None,
                          wall, generation, purpose) for j, i in enumerate(missing)]
            self.archive.store(self.key, new)
            for j, i in enumerate(missing):
                found[i] = new[j]
            if method == "time":
                self.counter.computed_time_realizations += len(missing) * self.fidelity["realizations"] * self.roads
            else:
                self.counter.computed_frequency += len(missing)
        return found  # type: ignore[return-value]


@contextlib.contextmanager
def _payload_named(path: str):
    """Name the study file's [vehicle] payload in a refusal of a laden design that would lift a wheel."""
    try:
        yield
    except InputError as exc:
        if exc.parameter != "payload":
            raise
        raise InputError(f"{path}: vehicle.payload", exc.value, exc.accepted) from None


def normalisation(study: Study) -> tuple[np.ndarray, np.ndarray]:
    """Fixed HV box: ideal 0, nadir = nadir_factor × the frequency-domain objectives of x_R.

    Deterministic and independent of the run, so two studies of the same problem share it. It takes
    the exact road velocity, whatever the study's, and the study's own car: a nonlinear car's
    equivalent linearization (its stops, damper asymmetry and payload included), so that the box
    holds x_R as the study evaluates it (a car resting on its bump stops rides twice as harshly as
    its linear part, whose box would leave x_R outside).
    """
    def reference(road: Road, vehicle: Vehicle) -> np.ndarray:
        road = dataclasses.replace(road, velocity="analytic", events=(), random=True)  # the random road's scale
        fe = frequency_evaluate(study.reference, road=road, vehicle=vehicle,
                                conventions=study.conventions,
                                outputs="objectives" if study.comfort == "a_w" else "all")
        ref = fe.objectives()[0]
        if study.comfort == "a_v":
            ref[0] = fe.comfort.a_v[0, 0]
        elif study.comfort == "vdv":  # the Gaussian VDV of x_R, (3 σ⁴ T)^(1/4) with σ = a_w: a scale only
            ref[0] = (3.0 * road.duration) ** 0.25 * fe.comfort.a_w[0, 0]
        return ref

    mission = study.mission
    if mission is None:
        ref = reference(study.road, study.vehicle)
    else:  # each condition's, aggregated by the mission's rules
        per = np.stack([reference(c.road, c.vehicle(study.vehicle)) for c in mission.conditions])  # (C, 3)
        ref = mission.aggregate(per, vdv=study.comfort == "vdv")[0]
    return np.zeros(3), study.hypervolume["nadir_factor"] * ref
