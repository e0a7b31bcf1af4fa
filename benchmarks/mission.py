"""One operating condition is not enough, measured: the single-condition optimum over the mission.

Runs studies/nonlinear.toml (the nonlinear car tuned at one condition: class D at 12 m/s, unladen)
and studies/mission.toml (the same car and design variables over six conditions), then evaluates,
at the mission's designs-of-interest fidelity (10 realizations per condition, seeds from 101, which
neither search used):

* x_TP of the single-condition study over the mission's conditions;
* every design of the mission's front, of which it keeps the lowest aggregate F1 among those with a
  worst-case F3 and an energy F2 no higher than x_TP's, meeting the airborne constraint at every
  condition.

Prints both, condition by condition, and writes benchmarks/results/mission.json.

    python -m benchmarks.mission
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> dict:
    from workbench.optimize import run_study
    from workbench.studyeval import make_evaluator
    from workbench.constraints import violations
    from workbench.study import load_study

    single, mission = load_study(ROOT / "studies" / "nonlinear.toml"), load_study(ROOT / "studies" / "mission.toml")
    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        results = {}
        for name, study in (("nonlinear", single), ("mission", mission)):
            t0 = time.perf_counter()
            results[name] = run_study(study, out=Path(tmp) / name, progress=False, log=lambda m: None)
            walls[name] = time.perf_counter() - t0
    doi = mission.designs_of_interest
    fidelity = {"method": "time", "realizations": doi["realizations"], "seed": doi["seed"],
                "initial": mission.fidelity["initial"]}
    verify = make_evaluator(mission, fidelity=fidelity)
    tp = np.array([results["nonlinear"].interest["x_TP"]["design"][k] for k in mission.space.names])
    front = results["mission"].front_X
    F, _, rms, _ = verify(np.vstack([tp, front]))
    feasible = np.array([all(g <= 0 for g in violations(mission.constraints, r["constraints"])) for r in rms])
    ok = feasible[1:] & (F[1:, 2] <= F[0, 2]) & (F[1:, 1] <= F[0, 1])
    pick = int(np.flatnonzero(ok)[np.argmin(F[1:][ok, 0])]) + 1 if ok.any() else None

    def row(i: int) -> dict:
        return {"design": mission.space.to_dict(np.vstack([tp, front])[i]), "aggregate": F[i].tolist(),
                "feasible": bool(feasible[i]), "constraints": rms[i]["constraints"],
                "conditions": {c["name"]: c["objectives"] for c in rms[i]["conditions"]}}
    out = {"fidelity": fidelity, "wall_time_s": walls, "single_condition_x_TP": row(0),
           "mission_choice": None if pick is None else row(pick),
           "mission_front_size": int(len(front)), "candidates_meeting_x_TP": int(ok.sum())}
    path = ROOT / "benchmarks" / "results" / "mission.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{'condition':<26} {'x_TP of nonlinear.toml':>26} {'mission choice':>26}   F1 m/s² / F2 / F3 mm")
    names = [c.name for c in mission.mission.conditions]
    for n in names + ["aggregate"]:
        cells = []
        for r in (out["single_condition_x_TP"], out["mission_choice"]):
            f = None if r is None else (r["aggregate"] if n == "aggregate" else r["conditions"][n])
            cells.append("-" if f is None else f"{f[0]:.4f} / {f[1]:.4f} / {f[2]:5.1f}")
        print(f"{n:<26} {cells[0]:>26} {cells[1]:>26}")
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
