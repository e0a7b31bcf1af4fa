"""The designs of interest (paper section 4) and what the report shows of them.

x_T1, x_T2, x_T3 minimise F1, F2, F3 on the front; x_TP is the lowest F1 on the front with
F1 < comfort_limit, F2 ≤ F2(x_R) and F3 < stroke_limit (falling back, with a note, to the lowest F1
meeting the last two). Each is re-evaluated with ``designs_of_interest.realizations`` time-domain
realizations beside x_R (common random numbers), and those means are the reported objectives. The
verified front is re-evaluated on seeds the search never used (:func:`verification_seed`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from workbench.modal import modal_analysis
from workbench.objectives import OBJECTIVES
from workbench.paper import paper_data
from workbench.ridefigures import ride_figures
from workbench.study import Study
from workbench.timedomain import TimeResponse, simulate
from workbench.vehicle import Design, Vehicle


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


def analyse_designs_of_interest(result) -> None:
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
