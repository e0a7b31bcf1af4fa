"""Study outputs: summary.json, front.csv, evaluations.csv, report.md and the figures.

Files are written to a temporary name and renamed into place, so an interrupted write never
leaves a half-written output where a complete one stood.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np

from workbench.archive import Archive
from workbench.modal import modal_analysis
from workbench.objectives import OBJECTIVES
from workbench.reference import paper_data
from workbench.vehicle import DESIGN_NAMES, DESIGN_UNITS, DOF_LABELS, DOF_NAMES, Design

INTEREST_ORDER = ("x_R", "x_T1", "x_T2", "x_T3", "x_TP")
INTEREST_MEANING = {"x_R": "reference design (Table 6)", "x_T1": "best comfort (min F1)",
                    "x_T2": "best road holding (min F2)", "x_T3": "least stroke (min F3)",
                    "x_TP": "weighted design of interest"}


def atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _obj(values) -> dict:
    return {n: float(v) for n, v in zip(OBJECTIVES, values)}


def summary(result) -> dict:
    study = result.study
    records = result.archive_records
    time_realizations = sum((r.realizations or 0) for r in records if r.method == "time")
    frequency = sum(1 for r in records if r.method == "frequency")
    interest = {n: {"design": v["design"], "objectives": _obj(v["objectives"]),
                    "variance": None if v["variance"] is None else _obj(v["variance"]),
                    "front_objectives": _obj(v["front_objectives"])}
                for n, v in result.interest.items() if n != "x_R"}
    ref = result.interest["x_R"]
    changes = {}
    if "x_TP" in result.interest:
        tp = result.interest["x_TP"]["objectives"]
        changes = {n: 100.0 * (float(tp[j]) - float(ref["objectives"][j])) / float(ref["objectives"][j])
                   for j, n in enumerate(OBJECTIVES)}
    headline = paper_data()["paper_headline"]
    return {
        "study": study.name,
        "description": study.description,
        "reference": {"design": ref["design"], "objectives": _obj(ref["objectives"]),
                      "variance": None if ref["variance"] is None else _obj(ref["variance"]),
                      "front_fidelity_objectives": _obj(result.reference_F)},
        "front": [{"design": Design.from_array(x).to_dict(), "objectives": _obj(f)}
                  for x, f in zip(result.front_X, result.front_F)],
        "designs_of_interest": interest,
        "designs_of_interest_note": result.interest_note,
        "x_TP_change_percent": changes,
        "paper_x_TP_change_percent": {"F1": headline["F1_change_percent"], "F2": headline["F2_change_percent"],
                                      "F3": headline["F3_change_percent"]},
        "hypervolume": result.hypervolume,
        "hypervolume_history": [{"generation": g, "value": hv, "front_size": n} for g, hv, n in result.history],
        "evaluations": {"time_realizations": time_realizations, "frequency": frequency + result.counter.trend_frequency,
                        "surrogate": result.counter.surrogate_predictions,
                        "optimisation_designs": sum(1 for r in records if r.purpose == "optimisation"),
                        "archive_records": len(records),
                        "computed_this_run": {"time_realizations": result.counter.computed_time_realizations,
                                              "frequency": result.counter.computed_frequency,
                                              "from_archive": result.counter.from_archive}},
        "seed": study.optimizer["seed"],
        "fidelity": study.fidelity,
        "optimizer": study.optimizer,
        "generations_run": result.generations_run,
        "stop_reason": result.stop_reason,
        "designs_of_interest_settings": study.designs_of_interest,
        "surrogate": {**study.surrogate, "diagnostics": result.counter.diagnostics},
        "units": {"F1": "m/s^2", "F2": "1", "F3": "mm", "design": dict(zip(DESIGN_NAMES, DESIGN_UNITS))},
    }


def _csv(rows: list[list], header: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def front_csv(result) -> str:
    rows = [[*map(repr, map(float, x)), *map(repr, map(float, f))] for x, f in zip(result.front_X, result.front_F)]
    return _csv(rows, [*DESIGN_NAMES, "F1_m_per_s2", "F2", "F3_mm"])


def evaluations_csv(records) -> str:
    rows = []
    for i, r in enumerate(records):
        var = r.variances if r.variances is not None else [None] * 3
        rows.append([i + 1, r.purpose, "" if r.generation is None else r.generation, r.method,
                     "" if r.seed is None else r.seed, "" if r.realizations is None else r.realizations,
                     *map(repr, map(float, r.design)), *map(repr, map(float, r.objectives)),
                     *("" if v is None else repr(float(v)) for v in var), f"{r.wall_time:.6f}"])
    return _csv(rows, ["index", "purpose", "generation", "method", "seed", "realizations", *DESIGN_NAMES,
                       "F1_m_per_s2", "F2", "F3_mm", "F1_var", "F2_var", "F3_var", "wall_time_s"])


def _pct(new: float, old: float) -> str:
    return f"{100.0 * (new - old) / old:+.2f} %"


def _arrow(new: float, old: float) -> str:
    if np.isclose(new, old, rtol=1e-3):
        return "="
    return "↑" if new > old else "↓"


def report_markdown(result) -> str:
    study, interest = result.study, result.interest
    doi = study.designs_of_interest
    lines = [f"# Study `{study.name}`", ""]
    if study.description:
        lines += [study.description, ""]
    fid = study.fidelity
    fid_text = (f"time domain, {fid['realizations']} realization(s) per design, seed {fid['seed']}, "
                f"{fid['initial']} start" if fid["method"] == "time" else
                f"frequency domain ({fid['discretisation']})")
    lines += [
        f"NSGA-II: population {study.optimizer['population']}, up to {study.optimizer['generations']} generations "
        f"({result.generations_run} run: {result.stop_reason}), seed {study.optimizer['seed']}. "
        f"Objectives during the search: {fid_text}. Road class {study.road.road_class} at {study.road.speed:g} m/s.",
        "",
        f"Front: {len(result.front_F)} non-dominated designs. Hypervolume {result.hypervolume['value']:.5f} "
        f"(normalised box from 0 to nadir = {np.array2string(np.array(result.hypervolume['nadir']), precision=4)}, "
        "reference point (1, 1, 1)).",
        "",
        f"Designs of interest were re-evaluated with {doi['realizations']} time-domain realizations (seed "
        f"{doi['seed']}, common random numbers); the tables below show those means.",
        "",
    ]
    if result.interest_note:
        lines += [f"**Note:** {result.interest_note}.", ""]
    names = [n for n in INTEREST_ORDER if n in interest]
    lines += ["## Designs of interest", "",
              "| design | meaning | " + " | ".join(f"{n} ({u})" for n, u in zip(DESIGN_NAMES, DESIGN_UNITS))
              + " | F1 (m/s²) | F2 | F3 (mm) |",
              "|---|---|" + "---|" * (len(DESIGN_NAMES) + 3)]
    for n in names:
        d, f = interest[n]["design"], interest[n]["objectives"]
        lines.append(f"| {n} | {INTEREST_MEANING[n]} | " + " | ".join(f"{d[k]:.1f}" for k in DESIGN_NAMES)
                     + f" | {f[0]:.4f} | {f[1]:.5f} | {f[2]:.2f} |")
    lines.append("")
    if "x_TP" in interest:
        ref, tp = interest["x_R"], interest["x_TP"]
        headline = paper_data()["paper_headline"]
        paper_change = {"F1": headline["F1_change_percent"], "F2": headline["F2_change_percent"],
                        "F3": headline["F3_change_percent"]}
        lines += ["## Objectives: x_TP against x_R", "",
                  "| objective | x_R | x_TP | change | paper's change |", "|---|---|---|---|---|"]
        for j, name in enumerate(OBJECTIVES):
            lines.append(f"| {name} | {ref['objectives'][j]:.5g} | {tp['objectives'][j]:.5g} | "
                         f"{_pct(tp['objectives'][j], ref['objectives'][j])} | {paper_change[name]:+.2f} % |")
        lines += ["", "The workbench's absolute F1 and F2 follow ISO 2631-1 and Eq. 25 as stated; the paper's "
                  "absolute values do not reproduce (README, 'Reproducing the paper'), so the relative changes "
                  "are the comparison to make.", ""]
        f_ref = modal_analysis(Design(**ref["design"]), study.vehicle).natural_frequencies
        f_tp = modal_analysis(Design(**tp["design"]), study.vehicle).natural_frequencies
        lines += ["## Natural frequencies before and after", "", "| mode | x_R (Hz) | x_TP (Hz) | change |",
                  "|---|---|---|---|"]
        for j in range(8):
            lines.append(f"| {j + 1} | {f_ref[j]:.4f} | {f_tp[j]:.4f} | {_pct(f_tp[j], f_ref[j])} |")
        lines += ["", "## Mean RMS values, x_R and x_TP", "",
                  "| DOF | RMS z x_R | RMS z x_TP | | RMS ż x_R | RMS ż x_TP | | RMS z̈ x_R | RMS z̈ x_TP | |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for i, (dof, lab) in enumerate(zip(DOF_NAMES, DOF_LABELS)):
            cells = []
            for key in ("z", "zdot", "zddot"):
                a, b = ref["rms"][key][i], tp["rms"][key][i]
                cells += [f"{a:.4g}", f"{b:.4g}", _arrow(b, a)]
            lines.append(f"| {dof} {lab} | " + " | ".join(cells) + " |")
        lines += ["", "Units: m, m/s, m/s² (z3, z4: rad, rad/s, rad/s²). ↑ higher, ↓ lower, = within 0.1 %.", ""]
    lines += ["## Figures", "", "- `front_3d.png`: the Pareto front with the designs of interest",
              "- `front_projections.png`: its three pairwise projections",
              "- `time_seat_acceleration.png`, `time_load_factors.png`, `time_strokes.png`: time histories of "
              "x_R and x_TP (paper Figs. 4-7)", ""]
    return "\n".join(lines)


def write_outputs(result, archive: Archive, *, figures: bool = True) -> None:
    out = result.out
    result.archive_records = archive.records()
    atomic_write(out / "study.json", json.dumps(result.study.settings, indent=1) + "\n")
    atomic_write(out / "summary.json", json.dumps(summary(result), indent=1, allow_nan=False) + "\n")
    atomic_write(out / "front.csv", front_csv(result))
    atomic_write(out / "evaluations.csv", evaluations_csv(result.archive_records))
    atomic_write(out / "report.md", report_markdown(result))
    if figures:
        from workbench import plotting
        plotting.write_study_figures(result)
