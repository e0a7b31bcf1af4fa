"""The designs of interest (paper section 4) and what the report shows of them.

x_T1, x_T2, x_T3 minimise F1, F2, F3 on the front; x_TP is the lowest F1 on the front with
F1 < comfort_limit, F2 ≤ F2(x_R) and F3 < stroke_limit (falling back, with a note, to the lowest F1
meeting the last two). Each is re-evaluated with ``designs_of_interest.realizations`` time-domain
realizations beside x_R (common random numbers), and those means are the reported objectives. The
verified front is re-evaluated on seeds the search never used (:func:`verification_seed`).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from workbench.defaults import INITIAL
from workbench.errors import PlausibilityWarning, StudyWarning
from workbench.indicators import hypervolume
from workbench.modal import modal_analysis
from workbench.model import laden_statics
from workbench.objectives import OBJECTIVES
from workbench.paper import paper_data
from workbench.ridesummary import ride_figures
from workbench.study import Study
from workbench.studyeval import ArchivedEvaluator, constraint_violations, make_evaluator
from workbench.timedomain import TimeResponse, simulate
from workbench.statics import rest_notes
from workbench.vehicle import CORNERS, Design, Vehicle


#: Seconds of the time histories kept for the figures (paper Figs. 4-7).
HISTORY_WINDOW = 10.0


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


def warn_at_rest(study: Study, names, X: np.ndarray, *, sag: bool) -> list[str]:
    """Warn (:class:`~workbench.errors.PlausibilityWarning`) for each design of ``X`` (named ``names``) that rests
    on a stop at rest, at each condition's payload, and (``sag``) that sags outside the plausible range."""
    X6, vehicles = study.space.split(np.atleast_2d(X), study.vehicle)
    per = [vehicles] * len(X6) if isinstance(vehicles, Vehicle) else vehicles
    conditions = [None] if study.mission is None else list(study.mission.conditions)
    notes = []
    for name, x, v in zip(names, X6, per):
        where: dict[str, list[str]] = {}  # each note's text after the name, and the conditions that give it
        for c in conditions:
            for note in rest_notes(laden_statics(x[None], v if c is None else c.vehicle(v)), [name], CORNERS, sag=sag):
                where.setdefault(note[len(name):], []).append("" if c is None else f"'{c.name}'")
        for rest, at in where.items():  # one line for the conditions that put the design on its stop alike
            named = [a for a in at if a]
            notes.append(name + (f" at condition{'s' if len(named) > 1 else ''} {', '.join(named)}" if named else "")
                         + rest)
    for note in notes:
        warnings.warn(note, PlausibilityWarning, stacklevel=2)
    return notes


def warn_outside_box(reference_F: np.ndarray, nadir: np.ndarray) -> None:
    """Warn (:class:`~workbench.errors.StudyWarning`) when x_R, as the study evaluates it, lies outside the
    hypervolume box: hypervolumes then leave out the part of the front beyond it."""
    out = [f"{n} = {f:.4g} (nadir {b:.4g})" for n, f, b in zip(OBJECTIVES, reference_F, nadir) if not f < b]
    if out:
        warnings.warn("x_R lies outside the hypervolume box, " + ", ".join(out) + ": the front beyond it adds no "
                      "hypervolume; raise [hypervolume] nadir_factor", StudyWarning, stacklevel=2)


#: The keys of a study's fidelity key that its search's fidelity sets (the designs of interest set their own).
_SEARCH_FIDELITY = ("method", "realizations", "seed", "initial", "discretisation")


def analyse_designs_of_interest(study: Study, interest: dict) -> dict:
    """Natural frequencies, ride figures and time histories of x_R and x_TP, and the paper's changes, for
    the report: the :class:`~workbench.optimize.StudyResult` fields ``natural_frequencies``,
    ``ride_figures``, ``time_histories``, ``time_history_names`` and ``paper_change_percent``."""
    names = tuple(n for n in ("x_R", "x_TP") if n in interest)
    X = np.array([[interest[n]["design"][k] for k in study.space.names] for n in names])
    X6, vehicles = study.space.split(X, study.vehicle)
    per = [vehicles] * len(names) if isinstance(vehicles, Vehicle) else vehicles
    natural_frequencies = {n: modal_analysis(Design.from_array(x), v).natural_frequencies
                           for n, x, v in zip(names, X6, per)}
    # With conditions: the time histories and the ride figures of the first condition (its road and payload).
    first = None if study.mission is None else study.mission.conditions[0]
    road_first = study.road if first is None else first.road
    figures = {n: ride_figures(Design.from_array(x), v if first is None else first.vehicle(v), road_first).to_dict()
               for n, x, v in zip(names, X6, per)}
    kwargs = dict(road=study.road if first is None else first.road, seed=study.designs_of_interest["seed"],
                  realizations=[0], initial=study.fidelity.get("initial", INITIAL))
    vehicle = study.vehicle if first is None else first.vehicle(study.vehicle)
    parts = []
    for idx, Xg, vg in study.space.groups(X, vehicle):  # one batch unless the linear model is searched
        controller = study.space.controllers(X[idx])
        if controller is None and all(v.is_linear for v in ([vg] if isinstance(vg, Vehicle) else vg)):
            parts.append(simulate(Xg, vehicle=vg if isinstance(vg, Vehicle) else vg[0], **kwargs))
        else:
            from workbench.nonlinear import simulate_nonlinear  # numba: only for the nonlinear or controlled car
            parts.append(simulate_nonlinear(Xg, vehicle=vg, controller=controller, **kwargs)[0])
    response = parts[0] if len(parts) == 1 else _join_responses(parts)
    headline = paper_data()["paper_headline"]
    return {"natural_frequencies": natural_frequencies, "ride_figures": figures,
            "time_histories": response.window(HISTORY_WINDOW), "time_history_names": names,
            "paper_change_percent": {n: headline[f"{n}_change_percent"] for n in OBJECTIVES}}


def _join_responses(parts: list[TimeResponse]) -> TimeResponse:
    """Responses of design groups on one road and time grid, joined along the design axis."""
    per_design = ("z", "zdot", "zddot", "stroke", "wheel_load", "wheel_load_factor", "mean_load_factor", "designs")
    return dataclasses.replace(parts[0], **{f: np.concatenate([getattr(p, f) for p in parts]) for f in per_design})


def designs_of_interest(study: Study, archive, evaluate_opt, front_X: np.ndarray, front_F: np.ndarray,
                        reference_F: np.ndarray, counter, *, pool=None, log) -> tuple[dict, str, dict, dict]:
    """x_R and the designs of interest of the front, re-evaluated at the designs-of-interest fidelity
    (archived): ``(interest, note, fidelity, archive key)``; none is named when no front design meets
    the constraints."""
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
                    "initial": study.fidelity.get("initial", INITIAL)}
    # the study's key (its road, vehicle, conventions and quantities) at the designs of interest's fidelity
    doi_key = {**{k: v for k, v in study.fidelity_key().items() if k not in _SEARCH_FIDELITY}, **doi_fidelity}
    evaluate_doi = ArchivedEvaluator(archive, doi_key, doi_fidelity, make_evaluator(study, fidelity=doi_fidelity,
                                                                                    pool=pool),
                                     counter, len(study.roads))
    names = ["x_R"] + [n for n, i in picks.items() if i is not None]
    X_doi = np.stack([study.reference_vector] + [front_X[picks[n]] for n in names[1:]])
    if len(names) > 1:
        warn_at_rest(study, names[1:], X_doi[1:], sag=False)  # x_R's were given as the study started
    interest = {}
    sags = static_sags(study, X_doi)
    for n, r, x, sag in zip(names, evaluate_doi(X_doi, generation=None, purpose="interest"), X_doi, sags):
        interest[n] = {"design": study.space.to_dict(r.design), "objectives": r.objectives,
                       "variance": r.variances, "rms": r.rms,
                       "front_index": None if n == "x_R" else picks[n],
                       "front_objectives": reference_F if n == "x_R" else front_F[picks[n]],
                       "static_sag": sag, "at_bounds": study.space.at_bounds(x)}
    return interest, note, doi_fidelity, doi_key


def static_sags(study: Study, X: np.ndarray) -> np.ndarray:
    """Each design's static sag at each corner (m, FR, FL, RL, RR; shape (n, 4)), on the study's car with its
    [vehicle] payload (a mission's conditions add theirs: see the warnings for stops at rest)."""
    X6, vehicles = study.space.split(np.atleast_2d(X), study.vehicle)
    per = [vehicles] * len(X6) if isinstance(vehicles, Vehicle) else vehicles
    return np.stack([laden_statics(x[None], v).static_sag[0] for x, v in zip(X6, per)])


def verify_front(study: Study, archive, front_X: np.ndarray, counter, doi_fidelity: dict, doi_key: dict,
                 ideal: np.ndarray, nadir: np.ndarray, *, pool=None, log) -> tuple[dict, dict]:
    """The verified front: every front design again at the designs-of-interest fidelity, on seeds the
    search never used, so that fronts found on noisy estimates compare on what they truly give:
    ``(fields, hypervolume)``, the :class:`~workbench.optimize.StudyResult` fields ``verified_F`` and
    ``verified_feasible``, and the hypervolume's ``verified`` and ``verified_fidelity`` entries."""
    verify_fidelity = {**doi_fidelity, "seed": verification_seed(study)}
    evaluate_verify = ArchivedEvaluator(archive, {**doi_key, "seed": verify_fidelity["seed"]}, verify_fidelity,
                                        make_evaluator(study, fidelity=verify_fidelity, pool=pool), counter,
                                        len(study.roads))
    log(f"verifying the {len(front_X)} front designs with {doi_fidelity['realizations']} realizations "
        f"(seed {verify_fidelity['seed']}) ...")
    verified = evaluate_verify(front_X, generation=None, purpose="verification")
    verified_F = np.stack([r.objectives for r in verified])
    ok = np.ones(len(verified), bool) if not study.constraints else \
        np.all(constraint_violations(study, verified) <= 0.0, axis=1)
    fields = {"verified_F": verified_F, "verified_feasible": None if not study.constraints else ok}
    return fields, {"verified": hypervolume(verified_F[ok], ideal, nadir) if ok.any() else 0.0, "verified_fidelity": {
        **verify_fidelity, "definition": (
        "the final front re-evaluated at the designs-of-interest fidelity on seeds the search never used "
        f"(the search's seed + {VERIFY_SEED_OFFSET}); its feasible designs' hypervolume in the same box")}}
