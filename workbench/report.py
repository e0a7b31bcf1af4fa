"""Study and refinement reports rendered from results: JSON summaries, CSV tables, Markdown.

Every function takes a result (:class:`~workbench.optimize.StudyResult`,
:class:`~workbench.refine.Refinement`) and returns text or a dict; nothing is computed and
nothing is written here (:mod:`workbench.output` writes the files).
"""

from __future__ import annotations

import csv
import io

import numpy as np

from workbench.objectives import OBJECTIVE_UNITS, OBJECTIVES
from workbench.constraints import is_feasible
from workbench.statics import SAG_RANGE
from workbench.vehicle import DESIGN_NAMES, DOF_LABELS, DOF_NAMES

INTEREST_ORDER = ("x_R", "x_T1", "x_T2", "x_T3", "x_TP")
INTEREST_MEANING = {"x_R": "reference design (Table 6)", "x_T1": "best comfort (min F1)",
                    "x_T2": "best road holding (min F2)", "x_T3": "least stroke (min F3)",
                    "x_TP": "trade-off: lowest F1 with F1 below the comfort limit, F2 <= F2(x_R), F3 below the "
                            "stroke limit"}
#: The study figures, with what each shows.
STUDY_FIGURES = {
    "front_3d.png": "the Pareto front with the designs of interest",
    "front_projections.png": "its three pairwise projections",
    "time_seat_acceleration.png": "seat acceleration of x_R and x_TP (paper Fig. 4)",
    "time_load_factors.png": "wheel load factors of x_R and x_TP (paper Figs. 5-6)",
    "time_strokes.png": "suspension strokes of x_R and x_TP (paper Fig. 7)",
}


def search_fidelity(fidelity: dict) -> str:
    """How a study's search objectives were computed, in words (a study's or a summary's ``fidelity``)."""
    if fidelity["method"] == "time":
        return f"{fidelity['realizations']}-realization means"
    return f"frequency domain ({fidelity.get('discretisation', 'newmark')})"


def summary(result) -> dict:
    """``summary.json`` of a study: :meth:`workbench.optimize.StudyResult.to_dict`."""
    return result.to_dict()


def _csv(rows: list[list], header: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def front_csv(result, *, archive: bool = False) -> str:
    """``front.csv`` (the final population's front) or, with ``archive``, ``archive_front.csv``.
    With constraints the final front also carries each constraint's quantity and ``feasible``."""
    X, F = (result.archive_front_X, result.archive_front_F) if archive else (result.front_X, result.front_F)
    rows = [[*map(repr, map(float, x)), *map(repr, map(float, f))] for x, f in zip(X, F)]
    header = [*result.study.space.names, "F1_m_per_s2", "F2", "F3_mm"]
    if not archive and result.front_feasible is not None:
        header += [c.quantity for c in result.study.constraints] + ["feasible"]
        rows = [row + [*map(repr, map(float, values)), str(bool(ok)).lower()]
                for row, values, ok in zip(rows, result.front_constraints, result.front_feasible)]
    if not archive and result.front_conditions is not None:  # each condition's objectives and constraints
        quantities = [c.quantity for c in result.study.constraints]
        for c in result.front_conditions[0]:
            header += [f"{q}@{c['name']}" for q in ("F1_m_per_s2", "F2", "F3_mm", *quantities)]
        rows = [row + [repr(float(v)) for c in per for v in (*c["objectives"],
                                                              *(c["constraints"][q] for q in quantities))]
                for row, per in zip(rows, result.front_conditions)]
    return _csv(rows, header)


def evaluations_csv(records, constraints=(), names: tuple[str, ...] = DESIGN_NAMES) -> str:
    """``evaluations.csv``: every archived evaluation; with ``constraints`` (a study's), each
    record's constrained quantities and whether it meets them all (``feasible``); ``names``: the
    design variables (the study's space)."""
    rows = []
    for i, r in enumerate(records):
        var = r.variances if r.variances is not None else [None] * 3
        row = [i + 1, r.purpose, "" if r.generation is None else r.generation, r.method,
               "" if r.seed is None else r.seed, "" if r.realizations is None else r.realizations,
               *map(repr, map(float, r.design)), *map(repr, map(float, r.objectives)),
               *("" if v is None else repr(float(v)) for v in var), f"{r.wall_time:.6f}"]
        values = (r.rms or {}).get("constraints")
        if constraints:
            if values is None:  # x_R and the designs of interest at their fidelity carry them too
                row += [""] * (len(constraints) + 1)
            else:
                row += [repr(float(values[c.quantity])) for c in constraints]
                row.append(str(is_feasible(constraints, values)).lower())
        rows.append(row)
    header = ["index", "purpose", "generation", "method", "seed", "realizations", *names,
              "F1_m_per_s2", "F2", "F3_mm", "F1_var", "F2_var", "F3_var", "wall_time_s"]
    if constraints:
        header += [c.quantity for c in constraints] + ["feasible"]
    return _csv(rows, header)


def _value(v: float) -> str:
    """A design variable for a table: one decimal from 10 on (stiffnesses and dampings alike: 75.0
    beside 7500.0), 4 significant digits below (a damper ratio)."""
    return f"{v:.1f}" if abs(v) >= 10 else f"{v:.4g}"


def _contacts_section(result, names: list[str]) -> list[str]:
    """What the nonlinear elements did at the designs of interest (a nonlinear vehicle only)."""
    rows = [(n, result.interest[n]["rms"].get("contacts")) for n in names]
    if not any(c for _, c in rows):  # only the nonlinear engine records contacts
        return []
    study = result.study
    r = study.designs_of_interest["realizations"]
    out = ["## Contacts and lift-off at the designs of interest", "",
           f"Nonlinear time domain, {r} realizations (means over realizations; the worst wheel): the fraction "
           "of the time a wheel is airborne, its lift-offs per record, the fraction of the time a bump or "
           "rebound stop is in contact, and the largest stop force"
           + (", and whether the design meets the study's constraints at this fidelity" if study.constraints else "")
           + ".", "",
           "| design | airborne | lift-offs | bump stop | rebound stop | peak stop force (N) |"
           + (" constraints met |" if study.constraints else ""), "|---|---|---|---|---|---|"
           + ("---|" if study.constraints else "")]
    for n, c in rows:
        if c:
            values = result.interest[n]["rms"].get("constraints")
            met = "" if not study.constraints or values is None else \
                f" {'yes' if is_feasible(study.constraints, values) else 'no'} |"
            out.append(f"| {n} | {100 * c['airborne_fraction']:.2f} % | {c['lift_offs']:.1f} | "
                       f"{100 * c['bump_fraction']:.2f} % | {100 * c['rebound_fraction']:.2f} % | "
                       f"{c['peak_stop_force']:.0f} |{met}")
    return out + [""]


def _conditions_section(result, names: list[str]) -> list[str]:
    """The operating conditions, and the designs of interest at each (a study with [[condition]] tables)."""
    mission = result.study.mission
    if mission is None:
        return []
    over = ", ".join(f"{k} {v}" for k, v in mission.over.items())
    out = ["## Operating conditions", "",
           f"The objectives above aggregate over {len(mission.conditions)} conditions ({over}; docs/method.md); "
           "the constraints hold at the worst condition.", "",
           "| condition | weight | share | road | speed (m/s) | payload (kg) |", "|---|---|---|---|---|---|"]
    for c, w in zip(mission.conditions, mission.weights):
        road = f"class {c.road.road_class}" + (f" (roughness {c.road.roughness:.3g} m³)" if c.road.roughness else "")
        mass = sum(p.mass for p in c.vehicle(result.study.vehicle).payload)
        out.append(f"| {c.name} | {c.weight:g} | {100 * w:.1f} % | {road} | {c.road.speed:g} | {mass:g} |")
    out += ["", f"Designs of interest at each condition ({result.study.designs_of_interest['realizations']} "
            "realizations per condition): F1 (m/s²) / F2 / F3 (mm).", "",
            "| condition | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    per = {n: result.interest[n]["rms"]["conditions"] for n in names}
    for k, c in enumerate(mission.conditions):
        cells = [per[n][k]["objectives"] for n in names]
        out.append(f"| {c.name} | " + " | ".join(f"{f[0]:.4f} / {f[1]:.4f} / {f[2]:.1f}" for f in cells) + " |")
    return out + [""]


def _ride_section(figures: dict) -> list[str]:
    """What a ride engineer reads first, for x_R and x_TP: flat ride, wheel hop, ride bands, contact."""
    if not figures:
        return []
    names = list(figures)
    first = figures[names[0]]
    rows = [("front ride frequency (Hz)", lambda f: f["flat_ride"]["ride_frequency_front_hz"]),
            ("rear ride frequency (Hz)", lambda f: f["flat_ride"]["ride_frequency_rear_hz"]),
            ("rear / front (Olley: > 1)", lambda f: f["flat_ride"]["rear_front_ratio"]),
            ("bounce frequency (Hz)", lambda f: f["flat_ride"]["bounce_frequency_hz"]),
            ("pitch frequency (Hz)", lambda f: f["flat_ride"]["pitch_frequency_hz"]),
            ("pitch / bounce", lambda f: f["flat_ride"]["pitch_bounce_ratio"]),
            ("wheel hop FR (Hz)", lambda f: f["flat_ride"]["wheel_hop_hz"]["FR"]),
            ("wheel hop RR (Hz)", lambda f: f["flat_ride"]["wheel_hop_hz"]["RR"])]
    for band in ("primary", "secondary"):
        lo, hi = first["ride"][band]["band_hz"]
        for signal, unit in (("seat_wk", "m/s²"), ("heave", "m/s²"), ("pitch", "rad/s²"), ("roll", "rad/s²")):
            rows.append((f"{band} ride {lo:g}-{hi:g} Hz, {signal} ({unit})",
                         lambda f, b=band, s=signal: f["ride"][b][s]["mean"]))
    threshold = first["contact_probability"]["threshold"]
    rows.append((f"worst wheel P(contact force <= {threshold:g} G)",
                 lambda f: max(f["contact_probability"]["mean"].values())))
    if all("absorbed_power" in figures[n] for n in names):  # summaries written before it was kept have none
        rows.append(("absorbed power at the seat (W; US Army limit 6 W, beside F1 only)",
                     lambda f: f["absorbed_power"]["value"]))
    lines = ["## What a ride engineer reads first", "",
             f"Frequency domain on the random part of the road ({first['road']}); the flat-ride figures at "
             f"{first['flat_ride']['wheelbase_filter']['speed_m_per_s']:g} m/s (docs/method.md).", "",
             "| figure | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for label, get in rows:
        lines.append(f"| {label} | " + " | ".join(f"{get(figures[n]):.4g}" for n in names) + " |")
    lines.append("")
    for n in names:
        lines.append(f"- {n}: " + "; ".join(f"{v['criterion']}: {v['verdict']}" for v in figures[n]["flat_ride"]["verdicts"]))
    return lines + [""]


def _pct(new: float, old: float) -> str:
    return f"{100.0 * (new - old) / old:+.2f} %"


def _arrow(new: float, old: float) -> str:
    if np.isclose(new, old, rtol=1e-3):
        return "="
    return "↑" if new > old else "↓"


def report_markdown(result, figures: list[str] | None = None, warnings: "list[str] | tuple" = ()) -> str:
    """``report.md`` of a study; ``figures`` names the PNG files written beside it (None: none), ``warnings``
    the run's warnings (a section of their own, after the header)."""
    names = [n for n in INTEREST_ORDER if n in result.interest]
    lines = _header_section(result)
    if warnings:
        lines += ["## Warnings", "", *[f"- {w}" for w in warnings], ""]
    lines += _constraints_section(result) + _interest_section(result, names)
    lines += _conditions_section(result, names) + _contacts_section(result, names) + _tp_section(result)
    lines += _ride_section(result.ride_figures)
    if figures:
        lines += ["## Figures", ""] + [f"- `{name}`: {STUDY_FIGURES[name]}" for name in figures] + [""]
    return "\n".join(lines)


def _header_section(result) -> list[str]:
    """The study's title, its search, the fidelity of its objectives and its fronts' hypervolumes."""
    study = result.study
    doi = study.designs_of_interest
    lines = [f"# Study `{study.name}`", ""]
    if study.description:
        lines += [study.description, ""]
    fid = study.fidelity
    nonlinear = not study.vehicle.is_linear or study.space.has_vehicle_variables
    fid_text = (f"time domain, {fid['realizations']} realization(s) per design, seed {fid['seed']}, "
                f"{fid['initial']} start" if fid["method"] == "time" else
                f"frequency domain ({fid['discretisation']})")
    if nonlinear:
        fid_text += (" on the nonlinear car (the compiled Newmark-Newton stepper)" if fid["method"] == "time" else
                     " of the equivalent-linear car (Gaussian equivalent linearization)")
    opt, sur = study.optimizer, study.surrogate
    of_car = {"frequency": " of the equivalent-linear car" if nonlinear else "", "linear": " of the car's linear part"}
    decision = result.surrogate_decision
    screened = sur["enabled"] is True or bool(decision and decision["choice"] == "screened")
    trend = ("" if sur.get("trend") == "none" or not screened else
             f"; GP trend: the frequency-domain estimate{of_car[sur['trend']]} on every "
             f"{sur['trend_line_step']}th road line, screening only, never reported")
    search = (f"Surrogate-assisted NSGA-II (Gaussian-process screening{trend}): population {opt['population']}, budget "
              f"{sur['budget']} simulated designs ({result.generations_run} iterations: {result.stop_reason})"
              if screened else
              f"NSGA-II: population {opt['population']}, up to {opt['generations']} generations "
              f"({result.generations_run} run: {result.stop_reason})")
    if decision:
        t = decision["predicted_wall_s"]
        search += (f" (surrogate.enabled = 'auto' chose {decision['choice']}: predicted {t['plain']:.3g} s plain "
                   f"against {t['screened']:.3g} s screened, from "
                   f"{1e3 * decision['measured']['seconds_per_design']:.3g} ms per design and a first screening round)")
    lines += [
        f"{search}, seed {opt['seed']}. "
        f"Objectives during the search: {fid_text}. "
        + (f"Road class {study.road.road_class} at {study.road.speed:g} m/s." if study.mission is None else
           f"Over {len(study.mission.conditions)} operating conditions (below).")
        + (" F2 in the absolute convention (the mean of |F_di/G_i|)." if study.conventions.absolute_f2 else "")
        + ({"a_v": " Comfort objective (the F1 column): the ISO 2631-1 total value a_v (m/s²).",
            "vdv": " Comfort objective (the F1 column): the vibration dose value VDV (m/s^1.75)."}.get(study.comfort, ""))
        + _controller_text(study),
        "",
        f"Vehicle: {study.vehicle.describe()}.",
        "",
        f"Front: {len(result.front_F)} non-dominated designs of the final population (the paper's front; "
        f"`front.csv`), hypervolume {result.hypervolume['value']:.5f}. Every design the search evaluated: "
        f"{len(result.archive_front_F)} non-dominated (`archive_front.csv`), hypervolume "
        f"{result.hypervolume['archive_value']:.5f}. Both in the normalised box from 0 to the nadir "
        + _nadir_text(result.hypervolume["nadir"], study) + ", reference point (1, 1, 1).",
        "",
        f"Designs of interest were re-evaluated with {doi['realizations']} time-domain realizations (seed "
        f"{doi['seed']}, common random numbers); the tables below show those means.",
        "",
    ]
    return lines


def _constraints_section(result) -> list[str]:
    """The constraints and each front design's quantities at the search fidelity (none: no section)."""
    study, lines = result.study, []
    if study.constraints:
        n_ok = int(result.front_feasible.sum())
        lines += ["## Constraints", "",
                  "Handled by pymoo's constrained domination (feasible designs first, then the least violation): "
                  + ", ".join(f"`{c.text()}`" for c in study.constraints) + f". {n_ok} of the {len(result.front_F)} "
                  "front designs meet them all" + ("" if n_ok else ": **no design found is feasible**; the front "
                                                   "is the least infeasible") + ".", "",
                  "At the search fidelity:", "",
                  "| front design | " + " | ".join(c.text() for c in study.constraints) + " | feasible |",
                  "|---|" + "---|" * (len(study.constraints) + 1)]
        for i, (values, ok) in enumerate(zip(result.front_constraints, result.front_feasible)):
            lines.append(f"| {i} | " + " | ".join(f"{v:.4g}" for v in values) + f" | {'yes' if ok else 'no'} |")
        lines.append("")
    return lines


def _interest_section(result, names: list[str]) -> list[str]:
    """The designs of interest at the designs-of-interest fidelity (with the note of how x_TP was chosen)."""
    study, interest, lines = result.study, result.interest, []
    if result.interest_note:
        lines += [f"**Note:** {result.interest_note}.", ""]
    space = study.space
    lines += ["## Designs of interest", "",
              "| design | meaning | " + " | ".join(f"{n} ({u})" for n, u in zip(space.names, space.units))
              + " | F1 (m/s²) | F2 | F3 (mm) |",
              "|---|---|" + "---|" * (space.n_var + 3)]
    for n in names:
        d, f = interest[n]["design"], interest[n]["objectives"]
        bounds = interest[n].get("at_bounds", {})
        lines.append(f"| {n} | {INTEREST_MEANING[n]} | " + " | ".join(
            _value(d[k]) + (f" ({bounds[k]} bound)" if k in bounds else "") for k in space.names)
                     + f" | {f[0]:.4f} | {f[1]:.5f} | {f[2]:.2f} |")
    lines.append("")
    if all("static_sag" in interest[n] for n in names):
        lines += ["Static sag of each corner spring at rest (mm; the car of the study, with its [vehicle] payload): "
                  f"plausible from {1e3 * SAG_RANGE[0]:.0f} to {1e3 * SAG_RANGE[1]:.0f} mm. A value on a bound "
                  "of the box is marked in the table above: the search wanted to go further.", "",
                  "| design | FR | FL | RL | RR |", "|---|---|---|---|---|"]
        lo, hi = SAG_RANGE
        for n in names:
            cells = [f"{1e3 * s:.0f}" + ("" if lo <= s <= hi else " (implausible)") for s in interest[n]["static_sag"]]
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["To take a design away: the whole front is in [front.csv](front.csv), and each design of interest "
              "reads back into the command line exactly (with this study's car, its vehicle file or "
              "`--vehicle` fields):", "", "```sh"]
    lines += [f"workbench evaluate {space.cli_options([interest[n]['design'][k] for k in space.names])}   # {n}"
              for n in names]
    return lines + ["```", ""]


def _tp_section(result) -> list[str]:
    """x_TP against x_R: the objectives (with the paper's change where it is the paper's problem), the
    natural frequencies and the mean RMS values (none without x_TP)."""
    study, interest, lines = result.study, result.interest, []
    if "x_TP" in interest:
        ref, tp = interest["x_R"], interest["x_TP"]
        paper_change = result.paper_change_percent
        same_problem = study.is_paper_problem
        lines += ["## Objectives: x_TP against x_R", "",
                  "| objective | x_R | x_TP | change | paper's change |" if same_problem else
                  "| objective | x_R | x_TP | change |", "|---|---|---|---|---|" if same_problem else "|---|---|---|---|"]
        for j, name in enumerate(OBJECTIVES):
            lines.append(f"| {name} | {ref['objectives'][j]:.5g} | {tp['objectives'][j]:.5g} | "
                         f"{_pct(tp['objectives'][j], ref['objectives'][j])} |"
                         + (f" {paper_change[name]:+.2f} % |" if same_problem else ""))
        lines += ["", "The workbench's absolute F1 and F2 follow ISO 2631-1 and Eq. 25 as stated; the paper's "
                  "absolute values do not reproduce (docs/paper.md), so the relative changes are the comparison "
                  "to make.", ""]
        f_ref, f_tp = result.natural_frequencies["x_R"], result.natural_frequencies["x_TP"]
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
    return lines


def refined_csv(refinement) -> str:
    """``refined.csv``: one row per refined point of a :class:`~workbench.refine.Refinement`."""
    points = refinement.points
    names = points[0].names
    header = (["index", "status", "success", "iterations", "solve_time_s"]
              + [f"start_{n}" for n in names] + [f"refined_{n}" for n in names]
              + [f"eps_{n}" for n in points[0].epsilon] + [f"lambda_{n}" for n in points[0].epsilon]
              + [f"freq_start_{n}" for n in OBJECTIVES] + [f"freq_refined_{n}" for n in OBJECTIVES]
              + [f"time_start_{n}" for n in OBJECTIVES] + [f"time_refined_{n}" for n in OBJECTIVES]
              + ["dominates_start", "refined_meets_constraints"])
    rows = []
    for p in points:
        refined = p.refined if p.refined is not None else [None] * len(names)
        rows.append([p.index, p.status, p.success, p.iterations, f"{p.solve_time:.4f}", *p.start, *refined,
                    *p.epsilon.values(), *[p.multipliers.get(n, "") for n in p.epsilon],
                    *[p.frequency_start.get(n, "") for n in OBJECTIVES],
                    *[p.frequency_refined.get(n, "") for n in OBJECTIVES],
                    *[p.time_start.get(n, "") for n in OBJECTIVES], *[p.time_refined.get(n, "") for n in OBJECTIVES],
                    "" if p.dominates_start is None else p.dominates_start,
                    "" if p.meets_constraints is None else p.meets_constraints])
    return _csv(rows, header)


REPORT_START = "<!-- refinement: start -->"
REPORT_END = "<!-- refinement: end -->"


def refinement_section(refinement) -> str:
    """The ``## Ipopt refinement`` section of ``report.md``, between :data:`REPORT_START` and :data:`REPORT_END`."""
    points, minimise, realizations = refinement.points, refinement.minimise, refinement.realizations
    ok = [p for p in points if p.dominates_start is not None]
    dom = sum(p.dominates_start for p in ok)
    lines = [REPORT_START, "## Ipopt refinement", "",
             f"Minimise {minimise} subject to the other two objectives at most their start values (frequency "
             f"domain, F3 as F3_smooth), by Ipopt from {len(points)} front points. Each refined design and its "
             f"start re-evaluated with {realizations} time-domain realizations on the same roads: "
             f"{dom} of {len(ok)} refined designs dominate their start (better {minimise}, others no worse beyond "
             "the 95 % CI of the paired difference).", "",
             "| point | Ipopt status | iterations | time (s) | time-domain start → refined "
             "(F1, F2, F3) | trade-off rates | dominates start |", "|---|---|---|---|---|---|---|"]
    for p in points:
        if p.time_start:
            objs = " / ".join(f"{p.time_start[n]:.4g} → {p.time_refined[n]:.4g}" for n in OBJECTIVES)
            rates = ", ".join(f"{k} = {v:.4g}" for k, v in p.trade_off.items() if k != "units")
        else:
            objs, rates = p.explanation, ""
        lines.append(f"| {p.index} | {p.status} | {p.iterations} | {p.solve_time:.2f} | {objs} | {rates} | "
                     f"{'' if p.dominates_start is None else ('yes' if p.dominates_start else 'no')} |")
    lines += ["", "Trade-off rates are the constraint multipliers: the change of the minimised objective per unit "
              "of each constrained one (F2 dimensionless, F3 in mm), at the refined point."]
    checked = [p for p in points if p.meets_constraints is not None]
    if checked:
        lines += ["", "Ipopt does not see the study's constraints (" + ", ".join(
                  f"`{q} {c}`" for q, c in checked[0].constraints_refined.get("limits", {}).items())
                  + f"); at the time-domain check {sum(p.meets_constraints for p in checked)} of {len(checked)} "
                  "refined designs meet them: " + "; ".join(
                      f"point {p.index}: " + ", ".join(f"{q} {v:.4g}" for q, v in p.constraints_refined.items()
                                                       if q != "limits") for p in checked) + "."]
    if points and points[0].equivalent:
        lines += ["", "The objectives Ipopt minimised are the equivalent-linear car's (Gaussian equivalent "
                  "linearization, its fixed point as equality constraints of the NLP); the time-domain check is the "
                  "nonlinear car's, the truth."]
    lines += [REPORT_END, ""]
    return "\n".join(lines)


def _controller_text(study) -> str:
    """The study's controller in one sentence (docs/studies.md, "Controlled suspensions"), or nothing."""
    given = study.settings.get("controller")
    if given is None:
        return ""
    searched = [v[0] for v in study.space.controller_variables]
    fixed = ", ".join(f"{k} = {v:g}" for k, v in given.items() if k != "law" and k not in searched)
    text = f" Controller: {given['law']}" + (f" ({fixed})" if fixed else "")
    if searched:
        text += "; searched: " + ", ".join(searched)
    if study.space.controller.semi_active:
        text += "; each axle's largest damping is its design's c_front or c_rear (the semi-active damper's size)"
    return text + "."


def _nadir_text(nadir, study) -> str:
    """The hypervolume box's nadir by objective, with units: 'F1 = 0.9766 m/s², F2 = 0.2024, F3 = 64.59 mm'."""
    unit = {"vdv": " m/s^1.75"}.get(study.comfort, " m/s²")
    F1, F2, F3 = (float(v) for v in nadir)
    return f"F1 = {F1:.4g}{unit}, F2 = {F2:.4g}, F3 = {F3:.4g} mm"
