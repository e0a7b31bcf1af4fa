"""Benchmark study: plain against surrogate-assisted NSGA-II on the paper problem, over 5 seeds.

For each seed, the paper study (20 × 30, 1 realization per design) and the same study with
``[surrogate]`` (studies/paper-surrogate.toml: budget 60 designs) run from scratch in temporary folders. Both
fronts are measured with the same fixed hypervolume box (0 to 2 × the frequency-domain objectives
of x_R), so the numbers compare. Reports the hypervolume against the number of simulated designs
(JSON, and a PNG figure), and the acceptance figure: the median over seeds of the surrogate's
final hypervolume as a fraction of plain NSGA-II's, with the median fraction of evaluations.
"""

from __future__ import annotations

import json
import sqlite3
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _history(out: Path) -> list[tuple[int, float]]:
    """(simulated designs so far, hypervolume) after each generation or iteration."""
    db = sqlite3.connect(out / "archive.sqlite")
    gens = db.execute("SELECT generation, hypervolume FROM generations ORDER BY generation").fetchall()
    counts = dict(db.execute("SELECT generation, COUNT(*) FROM evaluations WHERE purpose = 'optimisation' "
                             "GROUP BY generation").fetchall())
    db.close()
    total, out_rows = 0, []
    for g, hv in gens:
        total += counts.get(g, 0)
        out_rows.append((total, hv))
    return out_rows


def run(seeds=(1, 2, 3, 4, 5), figure: Path | None = None) -> dict:
    from workbench.optimize import run_study
    from workbench.study import load_study, replace_settings
    plain_study = load_study(ROOT / "studies" / "paper.toml")
    sur_study = load_study(ROOT / "studies" / "paper-surrogate.toml")
    result = {"seeds": list(seeds), "runs": []}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            row = {"seed": seed}
            for name, base in (("plain", plain_study), ("surrogate", sur_study)):
                study = replace_settings(base, optimizer={"seed": seed})
                out = Path(tmp) / f"{name}-{seed}"
                t0 = time.perf_counter()
                res = run_study(study, out=out, progress=False, log=lambda m: None)
                hist = _history(out)
                row[name] = {"hypervolume": res.hypervolume["value"], "designs": hist[-1][0],
                             "archive_hypervolume": res.hypervolume["archive_value"],
                             "history": hist, "wall_s": time.perf_counter() - t0}
            row["hv_fraction"] = row["surrogate"]["hypervolume"] / row["plain"]["hypervolume"]
            # against every design plain NSGA-II evaluated, not only its final population
            row["hv_fraction_of_plain_archive"] = row["surrogate"]["hypervolume"] / row["plain"]["archive_hypervolume"]
            row["evaluation_fraction"] = row["surrogate"]["designs"] / row["plain"]["designs"]
            result["runs"].append(row)
    summarise(result)
    result["hypervolume_box"] = "0 .. 2 x frequency-domain F(x_R), reference point (1, 1, 1), as stored in summary.json"
    if figure is not None:
        from matplotlib.figure import Figure
        fig = Figure(figsize=(7, 4.5), layout="constrained")
        ax = fig.subplots()
        for r in result["runs"]:
            for name, colour in (("plain", "tab:blue"), ("surrogate", "tab:red")):
                h = np.array(r[name]["history"])
                ax.plot(h[:, 0], h[:, 1], color=colour, alpha=0.6,
                        label=f"{name} NSGA-II" if r["seed"] == result["seeds"][0] else None)
        ax.set(xlabel="time-domain designs simulated", ylabel="hypervolume (normalised)",
               title="Plain against surrogate-assisted NSGA-II, paper problem, 5 seeds")
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig.savefig(figure, dpi=110)
        result["figure"] = str(figure)
    return result


def designs_to_reach(history, target: float) -> int | None:
    """Simulated designs after which a run's hypervolume first reaches ``target`` (None: never)."""
    for designs, hv in history:
        if hv >= target:
            return int(designs)
    return None


def summarise(result: dict) -> dict:
    """The acceptance figures: the surrogate's final hypervolume as a fraction of plain NSGA-II's,
    and the time-domain designs it needs to reach 98 % of plain's final hypervolume, as a fraction
    of the designs plain NSGA-II simulated (medians over seeds)."""
    fr, reach = [], []
    for r in result["runs"]:
        n = designs_to_reach(r["surrogate"]["history"], 0.98 * r["plain"]["hypervolume"])
        r["surrogate_designs_to_98pct"] = n
        r["fraction_of_plain_designs_to_98pct"] = None if n is None else n / r["plain"]["designs"]
        fr.append(r["hv_fraction"])
        reach.append(np.inf if n is None else n / r["plain"]["designs"])
    result["median_hv_fraction"] = float(np.median(fr))
    result["median_hv_fraction_of_plain_archive"] = float(np.median([r["hv_fraction_of_plain_archive"]
                                                                     for r in result["runs"]]))
    result["median_fraction_of_plain_designs_to_98pct"] = float(np.median(reach))
    result["median_final_evaluation_fraction"] = float(np.median([r["evaluation_fraction"] for r in result["runs"]]))
    result["acceptance"] = {"target": "98 % of plain NSGA-II's final hypervolume with at most 30 % of its "
                                      "time-domain designs (median over seeds)",
                            "met": bool(np.median(reach) <= 0.30)}
    return result


if __name__ == "__main__":
    import sys
    fig = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "benchmarks" / "surrogate_benchmark.png"
    data = run(figure=fig)
    print(json.dumps(data))
