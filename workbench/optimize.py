"""Run a design study: NSGA-II over the six design variables, archived, resumable.

:func:`run_study` returns a :class:`StudyResult` holding everything the report, the figures and
the notebooks show; it writes nothing but its archive (``workbench.output`` writes the output
folder). It drives pymoo's NSGA-II by ask/tell. Every candidate is first looked up in
the study archive; only missing designs are evaluated (in one batch per generation) and stored
in one transaction. With the same study file and seed, a re-run, after a completed or an
interrupted run, evaluates nothing twice and arrives at the same front.

Stopping: after ``optimizer.generations``, or earlier when the normalised hypervolume of the
current front has improved by less than ``optimizer.tolerance`` (relative) over the last
``optimizer.stall_generations`` generations (a decrease counts as no improvement). The paper's
MATLAB tool measures stall on the spread of the front; the hypervolume is used here because it
is measured against a fixed reference box, so a front that merely spreads, or shifts its
crowding-truncated points, does not count as progress. (It is not monotone: NSGA-II keeps at
most one population of front points, and crowding truncation can drop volume.)

Designs of interest (paper section 4): x_T1, x_T2, x_T3 minimise F1, F2, F3 on the front; x_TP
is the lowest F1 on the front with F1 < comfort_limit, F2 ≤ F2(x_R) and F3 < stroke_limit
(falling back, with a note, to the lowest F1 meeting the last two). Each is re-evaluated
with ``designs_of_interest.realizations`` time-domain realizations beside x_R (common random
numbers), and those means are the reported objectives.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np

from workbench.archive import Archive, ArchiveError, Record, move_aside
from workbench.comfort import COMFORT_KEYS
from workbench.conditions import aggregate, aggregate_variance
from workbench.evaluation import evaluate, resolve_engine, time_quantity
from workbench.frequency import frequency_evaluate
from workbench.indicators import hypervolume, non_dominated
from workbench.modal import modal_analysis
from workbench.nsga import PaperVariation, SuspensionProblem
from workbench.objectives import OBJECTIVES
from workbench.paper import paper_data
from workbench.parallel import map_designs
from workbench.ridefigures import ride_figures
from workbench.study import Study, linear_counterpart, violations
from workbench.switch import FirstRound, decision as switch_decision
from workbench.timedomain import TimeResponse, simulate
from workbench.errors import InputError
from workbench.road import Road
from workbench.vehicle import Design, Vehicle

#: Seconds of the time histories kept for the figures (paper Figs. 4-7).
HISTORY_WINDOW = 10.0

Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None, list[dict], float]]


def time_engine(study: Study, fidelity: dict | None = None) -> str:
    """The time-domain engine of the study's evaluations at ``fidelity`` (the study's by default).

    It must not depend on how a batch is split over workers (serial and Dask give the same
    numbers): 'auto' decides by the vehicle alone (the compiled recurrence for the linear car, the
    Newton kernel for a nonlinear one), never by the number of designs.
    """
    f = study.fidelity if fidelity is None else fidelity
    return resolve_engine("auto", study.road, f["initial"], study.vehicle)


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

    def run_group(X: np.ndarray, vehicle, road, seed) -> tuple[np.ndarray, np.ndarray | None, list[dict]]:
        """One batch of suspension designs (n, 6) on one vehicle or one per design, on one road."""
        if fidelity["method"] == "frequency":
            fe = frequency_evaluate(X, road=road, vehicle=vehicle,
                                    discretisation=fidelity["discretisation"], stroke_mode=study.stroke_mode,
                                    bounds=study.bounds, load_factor=study.load_factor)
            F = frequency_objectives(study, fe)
            rms = [{"z": fe.rms_z[i].tolist(), "zdot": fe.rms_zdot[i].tolist(), "zddot": fe.rms_zddot[i].tolist(),
                    "stroke": fe.rms_stroke[i].tolist()} for i in range(len(X))]
            var = None
            def value(q: str, i: int) -> float:
                if q in OBJECTIVES:
                    return float(F[i, OBJECTIVES.index(q)])
                if q == "contact_probability":
                    return float(fe.contact_probability()[i].max())
                return float(getattr(fe.comfort, q)[i, 0])
        else:
            engine = time_engine(study, fidelity)
            ev = evaluate(X, road=road, vehicle=vehicle, seed=seed,
                          realizations=fidelity["realizations"], initial=fidelity["initial"],
                          stroke_mode=study.stroke_mode, bounds=study.bounds, engine=engine,
                          load_factor=study.load_factor, comfort=comfort)
            F = ev.objectives()
            var = ev.objective_variances()
            if study.comfort != "a_w":  # the study's comfort objective in F1's place
                per = getattr(ev.comfort, study.comfort)
                F[:, 0] = per.mean(axis=1)
                if var is not None:
                    var[:, 0] = per.var(axis=1, ddof=1)
            lift = ev.wheel_lift()
            rms = [{"z": ev.mean("rms_z")[i].tolist(), "zdot": ev.mean("rms_zdot")[i].tolist(),
                    "zddot": ev.mean("rms_zddot")[i].tolist(), "stroke": ev.mean("rms_stroke")[i].tolist(),
                    "wheel_lift": lift[i].tolist()} for i in range(len(X))]
            if ev.contacts is not None:  # what the nonlinear elements did, for the report
                rms = [{**r, "contacts": _contact_summary(ev.contacts, i)} for i, r in enumerate(rms)]
            value = partial(time_quantity, ev, F)
        if quantities:  # archived with the record: feasibility is read back, never recomputed
            for i, r in enumerate(rms):
                r["constraints"] = {q: value(q, i) for q in quantities}
        return F, var, rms

    def run_mission(X: np.ndarray, vehicle) -> tuple[np.ndarray, np.ndarray | None, list[dict]]:
        """The batch over the study's conditions: each condition's objectives, constraints and contacts are
        kept in the records (``rms["conditions"]``); the objectives and constraints aggregate over them."""
        mission = study.mission
        seeds = mission.seeds(fidelity.get("seed", 0))
        parts = [run_group(X, c.vehicle(vehicle), c.road, s) for c, s in zip(mission.conditions, seeds)]
        return aggregate_records(study, parts, seeds)

    def run(X: np.ndarray):
        t0 = time.perf_counter()
        X = study.space.check(X)
        F, var, rms = np.empty((len(X), 3)), None, [None] * len(X)
        for idx, X6, vehicle in study.space.groups(X, study.vehicle):
            if study.mission is None:
                Fg, vg, rg = run_group(X6, vehicle, study.road, fidelity.get("seed"))
            else:
                Fg, vg, rg = run_mission(X6, vehicle)
            F[idx] = Fg
            if vg is not None:
                var = np.empty((len(X), 3)) if var is None else var
                var[idx] = vg
            for i, r in zip(idx, rg):
                rms[i] = r
        return F, var, rms, (time.perf_counter() - t0) / len(X)

    return run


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
    durations = np.array([c.road.duration for c in mission.conditions])
    vdv = [study.comfort == "vdv", False, False]
    F = np.stack([aggregate(F_c[:, :, j], w, rule, fourth_power=vdv[j], durations=durations)
                  for j, rule in enumerate(mission.rules())], axis=-1)
    var = None
    if all(p[1] is not None for p in parts):
        V_c = np.stack([p[1] for p in parts], axis=1)
        var = np.stack([aggregate_variance(F_c[:, :, j], V_c[:, :, j], w, rule, fourth_power=vdv[j],
                                           durations=durations) for j, rule in enumerate(mission.rules())], axis=-1)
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
                X6, road=road, vehicle=vehicle_of(vehicle), stroke_mode=study.stroke_mode,
                outputs="objectives" if study.comfort == "a_w" else "all", load_factor=study.load_factor))
        return F
    if study.mission is None:
        return on(study.road, lambda v: v)
    per = np.stack([on(c.road, c.vehicle) for c in study.mission.conditions], axis=1)
    w = study.mission.weights
    return np.stack([aggregate(per[:, :, j], w, rule) for j, rule in enumerate(study.mission.rules())], axis=-1)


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


@dataclass
class StudyResult:
    """Everything a finished (or resumed) study found, for the report, the figures and notebooks.

    Attributes
    ----------
    study : Study
    out : Path, or None for a study run in memory (``run_study(archive=None)``); the output folder (it holds the archive)
    front_X, front_F : ndarray, shape (n, 6) and (n, 3); the final front, at the search fidelity
    reference_F : ndarray, shape (3,); x_R at the search fidelity
    interest : dict
        name -> {"design", "objectives" (means at the designs-of-interest fidelity), "variance",
        "rms", "front_index", "front_objectives"}
    interest_note : str or None
    hypervolume : dict; value, box and its definition
    history : list of (generation, hypervolume, front size)
    counter : EvaluationCounter
    generations_run : int
    stop_reason : str
    archive_records : list of Record; every archived evaluation
    natural_frequencies : dict; name -> ndarray (8,), Hz, of x_R and x_TP
    ride_figures : dict; name -> the flat-ride figures, ride bands and contact probability of x_R and
        x_TP (:func:`workbench.ridefigures.ride_figures`; the first condition's road with conditions)
    time_histories : TimeResponse or None
        x_R and x_TP (in ``time_history_names`` order) on realization 0 of the designs-of-interest
        seed, first :data:`HISTORY_WINDOW` seconds.
    time_history_names : tuple of str
    archive_front_X, archive_front_F : ndarray
        The non-dominated set of every design the search evaluated (the archive at the search
        fidelity); ``front_X, front_F`` are the final population's non-dominated designs (the paper's
        semantics, which crowding truncation can leave smaller). ``hypervolume`` holds both values.
    paper_change_percent : dict; the paper's x_TP against x_R (Table 9), for comparison
    surrogate_json : str or None; the last surrogate model (``surrogate.json``)
    surrogate_decision : dict or None
        With ``surrogate.enabled = 'auto'``: the choice, what was measured and both predicted wall times.
    verified_F, verified_feasible : ndarray or None
        The verified front: each front design's objectives re-evaluated at the designs-of-interest
        fidelity on seeds the search never used (:func:`verification_seed`), and with constraints
        whether it meets them there; ``hypervolume["verified"]`` is their hypervolume.
    front_conditions : list or None
        With ``[[condition]]``: each front design's list of per-condition figures (name, seed,
        objectives, variances, constraints, contacts), as archived.
    front_constraints, front_feasible : ndarray or None
        With ``[constraints]``: each front design's constrained quantities (the study's order)
        and whether it meets them all. The front is the feasible one when any design is feasible
        (pymoo's constrained domination), else the least infeasible designs.
    """

    study: Study
    out: Path | None
    front_X: np.ndarray
    front_F: np.ndarray
    reference_F: np.ndarray
    interest: dict
    interest_note: str | None
    hypervolume: dict
    history: list[tuple[int, float, int]]
    counter: EvaluationCounter
    generations_run: int
    stop_reason: str
    archive_records: list[Record] = field(default_factory=list)
    natural_frequencies: dict = field(default_factory=dict)
    ride_figures: dict = field(default_factory=dict)  # x_R and x_TP: workbench.ridefigures.ride_figures
    time_histories: TimeResponse | None = None
    time_history_names: tuple[str, ...] = ()
    paper_change_percent: dict = field(default_factory=dict)
    surrogate_json: str | None = None
    archive_front_X: np.ndarray | None = None
    archive_front_F: np.ndarray | None = None
    front_constraints: np.ndarray | None = None  # (n, k): each front design's constraint quantities (study order)
    front_feasible: np.ndarray | None = None  # (n,) bool: every constraint met
    front_conditions: list | None = None  # with conditions: each front design's per-condition figures (its record's)
    surrogate_decision: dict | None = None  # surrogate.enabled = 'auto': the switch's choice (workbench.switch)
    verified_F: np.ndarray | None = None  # (n, 3): the front at the designs-of-interest fidelity, unseen seeds
    verified_feasible: np.ndarray | None = None  # (n,) with constraints: feasible at that fidelity

    def to_frame(self):
        """The front as a pandas DataFrame, a row per front design (index ``front``): the design
        variables, the search objectives F1-F3, the verified ones (``F1_verified``...), the designs
        of interest by name (``interest``) and, with constraints, ``feasible``."""
        import pandas as pd
        columns = {n: self.front_X[:, j] for j, n in enumerate(self.study.space.names)}
        columns |= {n: self.front_F[:, j] for j, n in enumerate(OBJECTIVES)}
        if self.verified_F is not None:
            columns |= {f"{n}_verified": self.verified_F[:, j] for j, n in enumerate(OBJECTIVES)}
        columns["interest"] = [", ".join(n for n, i in self.interest.items() if i.get("front_index") == row)
                               for row in range(len(self.front_F))]  # x_T1 and x_TP may be one design
        if self.front_feasible is not None:
            columns["feasible"] = self.front_feasible
        frame = pd.DataFrame(columns, index=pd.RangeIndex(len(self.front_F), name="front"))
        frame.attrs["caption"] = self.caption()
        return frame

    def caption(self) -> str:
        hv = self.hypervolume
        return (f"Study {self.study.name}: {len(self.front_F)} front designs after {self.generations_run} generations "
                f"({self.stop_reason}); hypervolume {hv['value']:.4g}, verified {hv.get('verified', float('nan')):.4g}; "
                + ("in memory" if self.out is None else f"folder {self.out}"))

    def plot(self, ax=None):
        """The 3-D front with the designs of interest on ``ax``, a 3-D axes
        (:func:`workbench.plotting.study_front_plot`); returns the axes."""
        from workbench import plotting
        return plotting.study_front_plot(self, ax=ax)

    def _repr_html_(self) -> str:
        return f"<p>{self.caption()}</p>" + self.to_frame().to_html(float_format=lambda v: f"{v:.5g}")


def _normalisation(study: Study) -> tuple[np.ndarray, np.ndarray]:
    """Fixed HV box: ideal 0, nadir = nadir_factor × the frequency-domain objectives of x_R.

    Deterministic and independent of the run, so two studies of the same problem share it. (It
    takes the exact road velocity, whatever the study's, and the linear part of the vehicle.)
    """
    def reference(road: Road, vehicle: Vehicle) -> np.ndarray:
        road = dataclasses.replace(road, velocity="analytic", events=(), random=True)  # the random road's scale
        fe = frequency_evaluate(study.reference, road=road, vehicle=vehicle.linear_part(),
                                stroke_mode=study.stroke_mode, outputs="objectives" if study.comfort == "a_w" else "all",
                                load_factor=study.load_factor)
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
        durations = np.array([c.road.duration for c in mission.conditions])
        ref = np.array([aggregate(per[:, j], mission.weights, rule, fourth_power=j == 0 and study.comfort == "vdv",
                                  durations=durations) for j, rule in enumerate(mission.rules())])
    return np.zeros(3), study.hypervolume["nadir_factor"] * ref


#: The verified front's seed is the search's plus this (a mission's conditions take the next ones from there).
VERIFY_SEED_OFFSET = 1000


def verification_seed(study: Study) -> int:
    """The first seed of the verified front: none of the search's (nor of its conditions')."""
    return int(study.fidelity.get("seed", study.designs_of_interest["seed"])) + VERIFY_SEED_OFFSET


def select_designs_of_interest(F: np.ndarray, F_ref: np.ndarray, *, comfort_limit: float,
                               stroke_limit: float) -> tuple[dict[str, int | None], str | None]:
    """Front indices of x_T1, x_T2, x_T3 and x_TP (paper section 4), and a note when x_TP falls back."""
    idx: dict[str, int | None] = {f"x_T{j + 1}": int(np.argmin(F[:, j])) for j in range(3)}
    ok = (F[:, 1] <= F_ref[1]) & (F[:, 2] < stroke_limit)
    comfy = ok & (F[:, 0] < comfort_limit)
    note = None
    if comfy.any():
        pool = np.flatnonzero(comfy)
    elif ok.any():
        pool = np.flatnonzero(ok)
        note = (f"no front point has F1 < {comfort_limit:g} m/s² (not uncomfortable) with F2 <= F2(x_R) and "
                f"F3 < {stroke_limit:g} mm; x_TP is the lowest F1 meeting the last two")
    else:
        pool = np.array([], dtype=int)
        note = f"no front point has F2 <= F2(x_R) and F3 < {stroke_limit:g} mm: x_TP does not exist"
    idx["x_TP"] = int(pool[np.argmin(F[pool, 0])]) if pool.size else None
    return idx, note


def prepare_output(study: Study, out: Path, *, force: bool) -> Path | None:
    """Create the output folder; with ``force`` move an existing one aside (nothing is deleted)."""
    moved = None
    if force and out.exists():
        moved = move_aside(out)
    elif out.exists() and not out.is_dir():
        raise ArchiveError("--out", str(out), "a folder (this path is a file)")
    elif out.exists() and any(out.iterdir()) and not (out / "archive.sqlite").exists():
        raise ArchiveError("--out", str(out), "an empty folder or a study folder with an archive.sqlite; this one "
                           "holds other files, which would be overwritten (use --force to move it aside)")
    out.mkdir(parents=True, exist_ok=True)
    return moved


def _nsga_loop(study: Study, evaluate_opt: "ArchivedEvaluator", archive: Archive, ideal: np.ndarray,
               nadir: np.ndarray, counter: EvaluationCounter, *, progress: bool, extend_to: int | None = None):
    """Plain NSGA-II by ask/tell: every offspring is simulated (or found in the archive). ``extend_to``:
    run that many generations, the stall test off (the mutation schedule stays the file's)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator as PymooEvaluator
    from pymoo.operators.mutation.nom import NoMutation
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.problems.static import StaticProblem
    from tqdm.auto import tqdm  # a widget in a notebook, a text bar in a terminal

    opt = study.optimizer
    problem = SuspensionProblem(study.space, n_constraints=len(study.constraints))
    algorithm = NSGA2(pop_size=opt["population"], sampling=FloatRandomSampling(),
                      crossover=PaperVariation(crossover_probability=opt["crossover_probability"],
                                               ratio=opt["crossover_ratio"], scale=opt["mutation_scale"],
                                               shrink=opt["mutation_shrink"], generations=opt["generations"]),
                      mutation=NoMutation(), eliminate_duplicates=True)
    total = opt["generations"] if extend_to is None else extend_to
    algorithm.setup(problem, termination=("n_gen", total), seed=opt["seed"], verbose=False)
    history: list[tuple[int, float, int]] = []
    stop_reason = f"completed {total} generations" + ("" if extend_to is None else
                                                      f" (extended from the study's {opt['generations']})")
    bar = tqdm(total=total, desc=f"{study.name}", unit="gen", disable=not progress, file=sys.stderr)
    generation = 0
    first_feasible = None  # the first generation whose population holds a feasible design
    try:
        while algorithm.has_next():
            pop = algorithm.ask()
            generation += 1
            records = evaluate_opt(pop.get("X"), generation=generation, purpose="optimisation")
            F = np.stack([r.objectives for r in records])
            G = constraint_violations(study, records)  # pymoo's constrained domination: feasible first
            PymooEvaluator().eval(StaticProblem(problem, F=F, **({} if G is None else {"G": G})), pop)
            algorithm.tell(infills=pop)
            front_F = algorithm.opt.get("F")
            hv = hypervolume(front_F, ideal, nadir)
            history.append((generation, hv, len(front_F)))
            archive.record_generation(generation, hv, len(front_F))
            bar.set_postfix(population_hv=f"{hv:.4f}", front=len(front_F))  # the final population's front
            bar.update(1)
            stall = opt["stall_generations"]
            # With constraints the stall test starts once the population holds a feasible design: before,
            # the front is the least infeasible point, whose volume says nothing of the falling violation.
            if first_feasible is None and (G is None or bool(np.any(algorithm.opt.get("CV") <= 0.0))):
                first_feasible = generation
            if extend_to is None and first_feasible is not None and generation - first_feasible >= stall:
                old = history[-1 - stall][1]
                if hv - old <= opt["tolerance"] * max(hv, 1e-300):
                    stop_reason = (f"stalled: hypervolume improved by less than {opt['tolerance']:g} (relative) "
                                   f"over {stall} generations")
                    break
    finally:
        bar.close()
    opt_pop = algorithm.opt  # with constraints: the feasible front, or the least infeasible if none is feasible
    return opt_pop.get("X"), opt_pop.get("F"), history, generation, stop_reason


def surrogate_trend(study: Study) -> "Callable[[np.ndarray], np.ndarray] | None":
    """The trend of a screened study's GPs, X (n, n_var) -> (n, 3), or None (``surrogate.trend = 'none'``):
    the frequency-domain objectives of the study (``'frequency'``) or of its linear counterpart
    (``'linear'``) on the random part of the study's road, or of each condition's (events have no
    frequency domain), on every ``trend_line_step``-th line; the same at training and prediction, so
    that the GP stays consistent (and :mod:`workbench.sensitivity` predicts as the study did)."""
    sur = study.surrogate
    if sur["trend"] == "none":
        return None
    trend_study = study if sur["trend"] == "frequency" else linear_counterpart(study)
    columns = [study.space.names.index(n) for n in trend_study.space.names]
    return lambda X: study_frequency_objectives(trend_study, np.asarray(X)[:, columns], line_step=sur["trend_line_step"])


def _surrogate_choice(study: Study, archive: Archive, log: Callable[[str], None]):
    """``(screened, decide, decision)``: whether to start the screened loop, the auto switch's callback
    for it (None unless the choice is still to make) and a decision already archived by an earlier run
    of the same study (a resume keeps it), else None."""
    mode = study.surrogate_mode
    if mode != "auto":
        return mode == "on", None, None
    stored = archive.meta("surrogate_decision")
    if stored is not None:
        decision = {**json.loads(stored), "from_archive": True}
        log(f"surrogate auto: the archived choice, {decision['choice']} (predicted "
            f"{decision['predicted_wall_s']['plain']:.3g} s plain, {decision['predicted_wall_s']['screened']:.3g} s "
            "screened)")
        return decision["choice"] == "screened", None, decision

    def decide(m: FirstRound) -> bool:
        decide.decision = d = switch_decision(study, m, time_engine(study, {"initial": study.fidelity.get("initial", "periodic")}))
        archive.set_meta("surrogate_decision", json.dumps(d))
        t = d["predicted_wall_s"]
        log(f"surrogate auto: {m.seconds_per_design * 1e3:.3g} ms per design, first screening round "
            f"{m.gp_fit + m.screening + m.trend_per_design * m.trended:.3g} s: predicted {t['plain']:.3g} s plain "
            f"against {t['screened']:.3g} s screened: {d['choice']}")
        return d["choice"] == "screened"
    decide.decision = None
    return True, decide, None


def _surrogate_loop(study: Study, evaluate_opt: "ArchivedEvaluator", archive: Archive, ideal: np.ndarray,
                    nadir: np.ndarray, counter: EvaluationCounter, *, progress: bool,
                    decide: "Callable[[FirstRound], bool] | None" = None):
    """Surrogate-assisted NSGA-II (see :mod:`surrogates.screening`).

    The initial population is the one plain NSGA-II would start from (same sampling, same seed).
    Then, until the budget of simulated designs is spent: fit one GP per objective to every
    simulated design (with the frequency-domain estimate as trend, by default); run NSGA-II on
    the GPs' lower confidence bounds, seeded with the simulated front, so that many more
    candidates are screened than simulated; simulate the ``infill`` candidates with the largest
    greedy hypervolume contribution; archive them.

    ``decide`` (``surrogate.enabled = 'auto'``): after the first round's screening, before its picks are
    simulated, it gets what that round cost (:class:`workbench.switch.FirstRound`); if it returns False
    the loop stops and returns None (plain NSGA-II then starts from the same, archived, population).
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.operators.mutation.nom import NoMutation
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.optimize import minimize
    from tqdm.auto import tqdm  # a widget in a notebook, a text bar in a terminal

    from surrogates.gp import SurrogateModel  # scikit-learn: imported only by surrogate studies
    from surrogates.screening import lower_confidence_bound, select_infill

    opt, sur = study.optimizer, study.surrogate
    problem = SuspensionProblem(study.space)
    rng_sampling = np.random.default_rng(opt["seed"])
    X0 = FloatRandomSampling()(problem, opt["population"], random_state=rng_sampling).get("X")
    study_trend = surrogate_trend(study)
    use_trend = study_trend is not None

    known_trend: dict[bytes, np.ndarray] = {}  # the trend of the simulated designs, computed once each

    def trend(X: np.ndarray, *, keep: bool = False) -> np.ndarray | None:
        if not use_trend:
            return None
        t0 = time.perf_counter()
        keys = [x.tobytes() for x in X]
        new = [i for i, key in enumerate(keys) if key not in known_trend]
        values = np.array([known_trend.get(key, np.full(3, np.nan)) for key in keys]).reshape(len(X), 3)
        if new:
            counter.trend_frequency += len(new)
            values[new] = study_trend(X[new])
            if keep:
                known_trend.update((keys[i], values[i]) for i in new)
        counter.timing["trend"] += time.perf_counter() - t0
        return values

    def simulate(X: np.ndarray, generation: int) -> list[Record]:
        t0 = time.perf_counter()
        out = evaluate_opt(X, generation=generation, purpose="optimisation")
        counter.timing["simulation"] += time.perf_counter() - t0
        return out

    variation = PaperVariation(crossover_probability=opt["crossover_probability"], ratio=opt["crossover_ratio"],
                               scale=opt["mutation_scale"], shrink=opt["mutation_shrink"],
                               generations=sur["screening_generations"])
    history: list[tuple[int, float, int]] = []
    evaluated = simulate(X0, 0)
    iteration = 0
    bar = tqdm(total=sur["budget"], initial=len(evaluated), desc=f"{study.name} (surrogate)", unit="sim",
               disable=not progress, file=sys.stderr)
    model = None
    quantities = [c.quantity for c in study.constraints]
    constraint_model, estimated_at = None, 0
    try:
        while True:
            X, Y, var = _training_set(evaluated)
            keep = _simulated_front(study, evaluated, Y)
            hv = hypervolume(Y[keep], ideal, nadir)
            history.append((iteration, hv, len(keep)))
            archive.record_generation(iteration, hv, len(keep))
            bar.set_postfix(hv=f"{hv:.4f}", front=len(keep))
            if len(evaluated) >= sur["budget"]:
                break
            iteration += 1
            T = trend(X, keep=True)
            t0 = time.perf_counter()
            # With surrogate.warm_start each GP's hyper-parameters start from the previous iteration's:
            # the likelihood moves little when a few designs are added, so its optimiser stops sooner.
            warm = sur["warm_start"]
            # Re-estimate the hyper-parameters once the designs have grown by refit_growth since the last
            # estimate; in between, condition on every design with the last ones (one Cholesky per GP).
            estimate = model is None or len(X) >= (1.0 + sur["refit_growth"]) * estimated_at
            estimated_at = len(X) if estimate else estimated_at
            frozen = None if estimate else model
            model = SurrogateModel(problem.xl, problem.xu, n_restarts=sur["restarts"],
                                   random_state=opt["seed"] + 1000 * iteration).fit(
                X, Y, noise_var=var, trend=T, warm_start=model if warm and estimate else None, frozen=frozen)
            if quantities:  # one GP per constrained quantity, on the same simulated designs
                constraint_model = SurrogateModel(problem.xl, problem.xu, n_restarts=sur["restarts"],
                                                  random_state=opt["seed"] + 1000 * iteration + 500,
                                                  names=tuple(quantities)).fit(
                    X, np.array([[r.rms["constraints"][q] for q in quantities] for r in evaluated]),
                    warm_start=constraint_model if warm and estimate else None,
                    frozen=None if estimate else constraint_model)
            counter.timing["gp_fit"] += time.perf_counter() - t0
            t_screen = time.perf_counter()
            trend_before = counter.timing["trend"]

            def predicted_violations(Xc: np.ndarray) -> np.ndarray:
                """pymoo's G of the constraint GPs' mean predictions (n, k)."""
                mean = constraint_model.predict(Xc)[0]
                return np.stack([c.violation(mean[:, j]) for j, c in enumerate(study.constraints)], axis=-1)

            class Screen(Problem):
                def __init__(self):
                    super().__init__(n_var=problem.n_var, n_obj=3, n_ieq_constr=len(quantities), xl=problem.xl,
                                     xu=problem.xu)

                def _evaluate(self, Xc, out, *args, **kwargs):
                    mean, std = model.predict(Xc, trend=trend(Xc))
                    counter.surrogate_predictions += len(Xc)
                    out["F"] = lower_confidence_bound(mean, std, sur["kappa"])
                    if quantities:
                        out["G"] = predicted_violations(Xc)

            start = X[keep][: sur["candidates"]]
            if len(start) < sur["candidates"]:  # fill the screening population with random designs
                fill = FloatRandomSampling()(problem, sur["candidates"] - len(start),
                                             random_state=np.random.default_rng(opt["seed"] + iteration)).get("X")
                start = np.vstack([start, fill])
            res = minimize(Screen(), NSGA2(pop_size=sur["candidates"], sampling=start, crossover=variation,
                                           mutation=NoMutation(), eliminate_duplicates=True),
                           ("n_gen", sur["screening_generations"]), seed=opt["seed"] + iteration, verbose=False)
            cand = res.pop.get("X")
            pred = res.pop.get("F")
            counter.timing["screening"] += time.perf_counter() - t_screen - (counter.timing["trend"] - trend_before)
            n = min(sur["infill"], sur["budget"] - len(evaluated))
            if quantities:  # candidates predicted feasible first, then the least predicted violation
                G = np.maximum(predicted_violations(cand), 0.0).sum(axis=1)
                ok = np.flatnonzero(G <= 0.0)
                picks = [int(ok[i]) for i in select_infill(cand[ok], pred[ok], Y[keep], n, ideal=ideal, nadir=nadir,
                                                           known=X)]
                picks += [int(i) for i in np.argsort(G, kind="stable") if G[i] > 0.0][: n - len(picks)]
            else:
                picks = select_infill(cand, pred, Y[keep], n, ideal=ideal, nadir=nadir, known=X)
            if not picks:
                break
            if decide is not None:  # 'auto': measure this first round, then continue or hand over to plain
                if not decide(_first_round(problem, evaluated, X, Y, var, T, model, counter)):
                    bar.close()
                    return None
                decide = None
            new = simulate(cand[picks], iteration)
            evaluated.extend(new)
            bar.update(len(new))
    finally:
        bar.close()
    X, Y, _ = _training_set(evaluated)
    keep = _simulated_front(study, evaluated, Y)
    if model is not None:
        counter.diagnostics = {k: v.to_dict() for k, v in model.diagnostics(warn=True).items()}
    if constraint_model is not None:
        counter.diagnostics.update({k: v.to_dict() for k, v in constraint_model.diagnostics(warn=True).items()})
    stop = f"spent the budget of {sur['budget']} simulated designs in {iteration} surrogate iterations"
    return X[keep], Y[keep], history, iteration, stop, model


def _first_round(problem, evaluated: list[Record], X, Y, var, T, model, counter: EvaluationCounter) -> FirstRound:
    """What the first screening round cost, for the auto switch; the conditioning time is measured here,
    by one refit of the same designs with the round's hyper-parameters kept."""
    from surrogates.gp import SurrogateModel
    t0 = time.perf_counter()
    SurrogateModel(problem.xl, problem.xu, n_restarts=0).fit(X, Y, noise_var=var, trend=T, frozen=model)
    conditioning = time.perf_counter() - t0
    return FirstRound(seconds_per_design=float(np.mean([r.wall_time for r in evaluated])), initial=len(evaluated),
                      gp_fit=counter.timing["gp_fit"], conditioning=conditioning,
                      screening=counter.timing["screening"],
                      trend_per_design=counter.timing["trend"] / max(1, counter.trend_frequency),
                      trended=counter.trend_frequency)


def _simulated_front(study: Study, records: list[Record], Y: np.ndarray) -> np.ndarray:
    """Indices of the simulated front: the non-dominated feasible designs (with constraints: pymoo's
    constrained domination on the simulated values; if none is feasible, the least infeasible one)."""
    if not study.constraints:
        return non_dominated(Y)
    violation = np.maximum(constraint_violations(study, records), 0.0).sum(axis=1)
    feasible = np.flatnonzero(violation <= 0.0)
    if feasible.size == 0:
        return np.array([int(np.argmin(violation))])
    return feasible[non_dominated(Y[feasible])]


def _training_set(records: list[Record]):
    """The GP training set of archived records (:func:`surrogates.screening.training_set`)."""
    from surrogates.screening import training_set
    if not records:
        return training_set(np.empty((0, 6)), np.empty((0, 3)))
    time_stats = all(r.variances is not None and r.realizations for r in records)
    return training_set(np.stack([r.design for r in records]), np.stack([r.objectives for r in records]),
                        np.stack([r.variances for r in records]) if time_stats else None,
                        np.array([r.realizations for r in records]) if time_stats else None)


def run_study(study: Study, *, out: str | Path | None = None, force: bool = False,
              progress: bool = True, log: Callable[[str], None] | None = None,
              pool=None, generations: int | None = None, archive: bool | None = True) -> StudyResult:
    """Run (or resume) a study; return its :class:`StudyResult`. See the module docstring.

    It writes its archive, ``archive.sqlite`` in the output folder, and nothing else. ``archive``
    None (or False): the study runs in memory, with the same numbers, and writes nothing; it cannot
    resume, and its result has no folder (``out`` None; ``workbench.output.write_study`` refuses it).
    ``pool``: a :mod:`workbench.parallel` executor for the population evaluations (default serial).
    ``generations``: extend the study to this many generations in all, more than its file's: NSGA-II
    replays the file's generations from the archive (the same seed, the same mutation schedule, so
    nothing is recomputed) and goes on, without the stall test (plain NSGA-II only).
    """
    if generations is not None:
        if study.surrogate_mode != "off":
            raise InputError("--generations", generations, "no value for a surrogate study or surrogate.enabled = "
                             "'auto' (a screened study runs to its budget)")
        if generations <= study.optimizer["generations"]:
            raise InputError("--generations", generations, f"more than the study's optimizer.generations = "
                             f"{study.optimizer['generations']} (it extends a study)")
    if archive not in (True, False, None):
        raise InputError("archive", archive, "True (the study folder's archive.sqlite) or None (in memory)")
    if not archive and (out is not None or force):
        raise InputError("out" if out is not None else "force", out if out is not None else force,
                         "no value with archive=None: a study in memory has no folder")
    log = log or (lambda msg: print(f"workbench: {msg}", file=sys.stderr))
    out_dir = Path(out or study.output or Path("out") / study.name) if archive else None
    moved = prepare_output(study, out_dir, force=force) if archive else None
    if moved is not None:
        log(f"moved the previous study folder aside to {moved}")
    counter = EvaluationCounter()
    path = out_dir / "archive.sqlite" if archive else None
    with Archive(path, signature=study.signature(), study_name=study.name) as archive:
        resumed = archive.count() > 0
        if resumed:
            log(f"resuming from {archive.count()} archived evaluations in {path}")
        evaluate_opt = ArchivedEvaluator(archive, study.fidelity_key(), study.fidelity,
                                         make_evaluator(study, pool=pool), counter, len(study.roads))
        ideal, nadir = _normalisation(study)
        reference_F = evaluate_opt(study.reference_vector, generation=None, purpose="reference")[0].objectives

        model, searched = None, None
        screened, decide, decision = _surrogate_choice(study, archive, log)
        if screened:
            searched = _surrogate_loop(study, evaluate_opt, archive, ideal, nadir, counter, progress=progress,
                                       decide=decide)
            decision = decision or getattr(decide, "decision", None)
        if searched is not None:
            front_X, front_F, history, generation, stop_reason, model = searched
        else:
            front_X, front_F, history, generation, stop_reason = _nsga_loop(
                study, evaluate_opt, archive, ideal, nadir, counter, progress=progress, extend_to=generations)

        doi = study.designs_of_interest
        # comfort_limit is an acceleration (m/s²): it applies to a_w and a_v, not to a dose in m/s^1.75
        limit = doi["comfort_limit"] if study.comfort != "vdv" else np.inf
        picks, note = select_designs_of_interest(front_F, reference_F, comfort_limit=limit,
                                                 stroke_limit=doi["stroke_limit_mm"])
        if study.constraints:  # designs of interest are named among feasible designs only
            G = constraint_violations(study, evaluate_opt(front_X, generation=None, purpose="optimisation"))
            if not np.any(np.all(G <= 0.0, axis=1)):
                picks = {}
                note = (f"no design found meets the constraints ({', '.join(c.text() for c in study.constraints)}): "
                        "no design of interest is named; the front holds the least infeasible designs")
        log(f"re-evaluating x_R and the designs of interest with {doi['realizations']} realizations ...")
        doi_fidelity = {"method": "time", "realizations": doi["realizations"], "seed": doi["seed"],
                        "initial": study.fidelity.get("initial", "periodic")}
        doi_key = {**doi_fidelity, "stroke": study.stroke_mode, "road": study.settings["road"],
                   "vehicle": study.vehicle.to_dict(),  # and the conventions that are not the defaults:
                   **{k: v for k, v in study.fidelity_key().items()
                      if k in ("load_factor", "comfort", "constraint_quantities", "conditions", "over_conditions")}}
        evaluate_doi = ArchivedEvaluator(archive, doi_key, doi_fidelity,
                                         make_evaluator(study, fidelity=doi_fidelity, pool=pool), counter,
                                         len(study.roads))
        names = ["x_R"] + [n for n, i in picks.items() if i is not None]
        X_doi = np.stack([study.reference_vector] + [front_X[picks[n]] for n in names[1:]])
        recs = evaluate_doi(X_doi, generation=None, purpose="interest")
        interest = {}
        for n, r in zip(names, recs):
            interest[n] = {"design": study.space.to_dict(r.design), "objectives": r.objectives,
                           "variance": r.variances, "rms": r.rms,
                           "front_index": None if n == "x_R" else picks[n],
                           "front_objectives": reference_F if n == "x_R" else front_F[picks[n]]}
        # The verified front: every front design again at the designs-of-interest fidelity, on seeds the
        # search never used, so that fronts found on noisy estimates compare on what they truly give.
        verify_fidelity = {**doi_fidelity, "seed": verification_seed(study)}
        evaluate_verify = ArchivedEvaluator(archive, {**doi_key, "seed": verify_fidelity["seed"]}, verify_fidelity,
                                            make_evaluator(study, fidelity=verify_fidelity, pool=pool), counter,
                                            len(study.roads))
        log(f"verifying the {len(front_X)} front designs with {doi['realizations']} realizations (seed "
            f"{verify_fidelity['seed']}) ...")
        verified = evaluate_verify(front_X, generation=None, purpose="verification")
        result = StudyResult(study, out_dir, front_X, front_F, reference_F, interest, note,
                             {"value": hypervolume(front_F, ideal, nadir), "reference_point": nadir.tolist(),
                              "ideal": ideal.tolist(), "nadir": nadir.tolist(),
                              "normalisation": "(F - ideal) / (nadir - ideal); reference point (1, 1, 1); "
                                               "nadir = nadir_factor x frequency-domain F(x_R)"},
                             history, counter, generation, stop_reason, archive.records(),
                             surrogate_json=None if model is None else model.to_json(), surrogate_decision=decision)
        result.verified_F = np.stack([r.objectives for r in verified])
        ok = np.ones(len(verified), bool) if not study.constraints else \
            np.all(constraint_violations(study, verified) <= 0.0, axis=1)
        result.verified_feasible = None if not study.constraints else ok
        result.hypervolume["verified"] = hypervolume(result.verified_F[ok], ideal, nadir) if ok.any() else 0.0
        result.hypervolume["verified_fidelity"] = {**verify_fidelity, "definition": (
            "the final front re-evaluated at the designs-of-interest fidelity on seeds the search never used "
            f"(the search's seed + {VERIFY_SEED_OFFSET}); its feasible designs' hypervolume in the same box")}
    searched = [r for r in result.archive_records if r.purpose == "optimisation"]
    if study.mission is not None:  # each front design's objectives, constraints and contacts at each condition
        by_design = {r.design.tobytes(): r for r in searched}
        result.front_conditions = [by_design[np.asarray(x, dtype=float).tobytes()].rms["conditions"]
                                   for x in result.front_X]
    if study.constraints:  # the archive's front among the feasible designs, if any is feasible
        G = constraint_violations(study, searched)
        feasible = np.all(G <= 0.0, axis=1)
        if feasible.any():
            searched = [r for r, ok in zip(searched, feasible) if ok]
        by_design = {r.design.tobytes(): r for r in result.archive_records if r.purpose == "optimisation"}
        front_records = [by_design[np.asarray(x, dtype=float).tobytes()] for x in result.front_X]
        result.front_constraints = np.array([[r.rms["constraints"][c.quantity] for c in study.constraints]
                                             for r in front_records])
        result.front_feasible = np.all(constraint_violations(study, front_records) <= 0.0, axis=1)
    F_all = np.stack([r.objectives for r in searched])
    keep = non_dominated(F_all)
    result.archive_front_X = np.stack([searched[i].design for i in keep])
    result.archive_front_F = F_all[keep]
    result.hypervolume["archive_value"] = hypervolume(result.archive_front_F, ideal, nadir)
    _analyse_designs_of_interest(result)
    return result


def _analyse_designs_of_interest(result: StudyResult) -> None:
    """Natural frequencies and time histories of x_R and x_TP, and the paper's changes, for the report."""
    study = result.study
    names = tuple(n for n in ("x_R", "x_TP") if n in result.interest)
    X = np.array([[result.interest[n]["design"][k] for k in study.space.names] for n in names])
    X6, vehicles = study.space.split(X, study.vehicle)
    per = [vehicles] * len(names) if isinstance(vehicles, Vehicle) else vehicles
    result.natural_frequencies = {n: modal_analysis(Design.from_array(x), v).natural_frequencies
                                  for n, x, v in zip(names, X6, per)}
    # With conditions: the time histories and the ride figures of the first condition (its road and payload).
    first = None if study.mission is None else study.mission.conditions[0]
    road_first = study.road if first is None else first.road
    result.ride_figures = {n: ride_figures(Design.from_array(x), v if first is None else first.vehicle(v), road_first)
                           for n, x, v in zip(names, X6, per)}
    kwargs = dict(road=study.road if first is None else first.road, seed=study.designs_of_interest["seed"],
                  realizations=[0], initial=study.fidelity.get("initial", "periodic"))
    vehicle = study.vehicle if first is None else first.vehicle(study.vehicle)
    parts = []
    for idx, Xg, vg in study.space.groups(X, vehicle):  # one batch unless the linear model is searched
        if all(v.is_linear for v in ([vg] if isinstance(vg, Vehicle) else vg)):
            parts.append(simulate(Xg, vehicle=vg if isinstance(vg, Vehicle) else vg[0], **kwargs))
        else:
            from workbench.nonlinear import simulate_nonlinear  # numba: imported only for the nonlinear car
            parts.append(simulate_nonlinear(Xg, vehicle=vg, **kwargs)[0])
    response = parts[0] if len(parts) == 1 else _join_responses(parts)
    result.time_histories = response.window(HISTORY_WINDOW)
    result.time_history_names = names
    headline = paper_data()["paper_headline"]
    result.paper_change_percent = {n: headline[f"{n}_change_percent"] for n in OBJECTIVES}


def _join_responses(parts: list[TimeResponse]) -> TimeResponse:
    """Responses of design groups on one road and time grid, joined along the design axis."""
    per_design = ("z", "zdot", "zddot", "stroke", "wheel_load", "load_factor", "mean_load_factor", "designs")
    return dataclasses.replace(parts[0], **{f: np.concatenate([getattr(p, f) for p in parts]) for f in per_design})
