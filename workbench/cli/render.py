"""What the commands print: one strict JSON object (``--json``) or text tables, from the results'
``to_dict()``; the workbench's warnings of the running command, listed in the JSON.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from workbench.cli.options import _with_contact_threshold


def _format_warning(message, category, filename, lineno, line=None) -> str:
    return f"workbench: warning: {message}\n"


def _json_default(value):
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _finite_json(obj):
    """Replace non-finite floats by None so that stdout is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_json(v) for v in obj]
    return obj


def _with_range_notes(out: dict, speed: float, vehicle=None) -> dict:
    """Warn (one line each) where an input or result leaves the model's range; list them in the JSON."""
    from workbench.objectives import range_notes
    notes = range_notes(speed, out["objectives"]["F3"]["mean"],
                        bump_stops=vehicle is not None and vehicle.bump_gap is not None)
    for note in notes:
        print(f"workbench: warning: {note}", file=sys.stderr)
    return {**out, "warnings": notes}


#: The workbench's warnings of the running command (each changes how a number should be read): printed
#: on stderr as they come, and listed in the JSON object's ``warnings``.
_WARNINGS: list[str] = []


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if category.__module__.split(".")[0] in ("workbench", "surrogates") and str(message) not in _WARNINGS:
        _WARNINGS.append(str(message))
    _PREVIOUS_SHOWWARNING[-1](message, category, filename, lineno, file, line)


_PREVIOUS_SHOWWARNING: list = []


def emit_json(obj: dict) -> None:
    """Write one strict JSON object; a command's object always has ``warnings`` (empty: none)."""
    if isinstance(obj, dict):
        obj = {**obj, "warnings": list(dict.fromkeys([*obj.get("warnings", []), *_WARNINGS]))}
    sys.stdout.write(json.dumps(_finite_json(obj), default=_json_default, allow_nan=False) + "\n")


def _design_text(design) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in design.to_dict().items())


def _print_rms_table(out: dict) -> None:
    """The mean RMS of every DOF from an evaluation's JSON object."""
    from workbench.vehicle import DOF_LABELS, DOF_NAMES
    print(f"{'DOF':<16} {'RMS z':>11} {'RMS zdot':>11} {'RMS zddot':>11}   (m, m/s, m/s²; z3, z4 in rad)")
    for i, (n, lab) in enumerate(zip(DOF_NAMES, DOF_LABELS)):
        print(f"{n + ' ' + lab:<16} {out['rms']['z']['mean'][i]:11.4e} {out['rms']['zdot']['mean'][i]:11.4e} "
              f"{out['rms']['zddot']['mean'][i]:11.4e}")


def _print_evaluation(args, design, ev, road, realizations: int, seed: int) -> int:
    from workbench.comfort import comfort_reaction
    from workbench.vehicle import CORNERS
    ev = _with_contact_threshold(args, ev)
    out = _with_range_notes(ev.to_dict(), road.speed, ev.vehicle)
    if args.json:
        emit_json(out)
        return 0
    print(f"Time-domain evaluation of {_design_text(design)}")
    print(f"vehicle: {ev.vehicle.describe()}; engine {ev.engine}")
    if "controller" in out:
        c = out["controller"]
        print(f"controller: {ev.controllers[0].describe()}; passivity violations {c['passivity_violations']}, "
              f"actuator power {c['mean_power_W']['mean']:.4g} W in, {c['dissipated_power_W']['mean']:.4g} W "
              "dissipated")
    if ev.profile is not None:
        print(f"measured profile {ev.profile['profile']}: {ev.profile['distance_m']:.1f} m at {road.speed:g} m/s "
              f"from rest, dt = {road.dt:g} s (the same profile under both tracks)")
    else:
        print(f"road {road.label} at {road.speed:g} m/s, {road.duration:g} s at dt = {road.dt:g} s; "
              f"{realizations} realization(s), seed {seed}, initial state {args.initial}")
    print()
    print(f"{'objective':<28} {'mean':>12} {'variance':>12}")
    labels = {"F1": "F1 comfort (m/s²)", "F2": f"F2 road holding, {ev.conventions.convention('F2')}",
              "F3": f"F3 stroke, {ev.conventions.convention('F3')} (mm)"}
    for name, label in labels.items():
        o = out["objectives"][name]
        var = "n/a" if o["var"] is None else f"{o['var']:.4e}"
        print(f"{label:<28} {o['mean']:12.4f} {var:>12}")
    print(f"ISO 2631-1 comfort reaction: {comfort_reaction(out['objectives']['F1']['mean'])}")
    lift = [c for c in CORNERS if out["wheel_lift"][c]]
    print("wheel lift (|F_d|/G > 1): " + (", ".join(lift) if lift else "none"))
    cp = out["contact_probability"]
    print(f"contact force <= {cp['threshold']:g} × static load, fraction of the time: "
          + ", ".join(f"{c} {cp['mean'][c]:.4g}" for c in CORNERS))
    if "contacts" in out:
        con = out["contacts"]
        print(f"{'nonlinear elements':<28} " + " ".join(f"{c:>7}" for c in CORNERS) + "   (means over realizations)")
        for key, label in (("airborne_fraction", "airborne fraction"), ("lift_offs", "lift-offs"),
                           ("bump_fraction", "bump-stop contact fraction"),
                           ("rebound_fraction", "rebound-stop contact fraction"),
                           ("peak_stop_force", "peak stop force (N)")):
            print(f"{label:<28} " + " ".join(f"{con[key][c]:7.4g}" for c in CORNERS))
        print(f"Newton iterations per step: {con['newton_iterations_per_step']:.3f}")
    _print_iso2631(out["comfort"])
    if "ride" in out:
        _print_ride(out["ride"])
    if "peaks" in out:
        pk = out["peaks"]
        print(f"peaks (largest over realizations): seat acceleration {pk['seat_acceleration']['max']:.4g} m/s²; "
              "stroke (mm) " + ", ".join(f"{c} {1000 * pk['stroke']['max'][c]:.1f}" for c in CORNERS)
              + "; tyre force (N) " + ", ".join(f"{c} {pk['tyre_force']['max'][c]:.0f}" for c in CORNERS))
    print()
    _print_rms_table(out)
    return 0


def _print_ride(ride: dict) -> None:
    """The ride-band block of ``evaluate``: the band RMS of each signal (means over realizations)."""
    print()
    heads = {"seat_wk": "seat Wk", "heave": "heave", "pitch": "pitch", "roll": "roll"}
    print(f"{'ride bands (RMS)':<28} " + " ".join(f"{h:>10}" for h in heads.values()))
    for band in ("primary", "secondary", "total"):
        lo, hi = ride[band]["band_hz"]
        print(f"{f'{band} {lo:g}-{hi:g} Hz':<28} " + " ".join(f"{ride[band][k]['mean']:10.4f}" for k in heads))
    print(f"{'units':<28} " + " ".join(f"{ride['units'][k]:>10}" for k in heads))


def _print_iso2631(comfort: dict) -> None:
    """The ISO 2631-1 block of ``evaluate``: every quantity with its unit, then the verdicts."""
    labels = {"a_w": "a_w, Wk filter method", "a_roll": "roll, We", "a_pitch": "pitch, We",
              "a_v": "total value a_v", "vdv": "VDV", "mtvv": "MTVV (1 s)", "crest_factor": "crest factor",
              "peak": "peak |a_w|", "absorbed_power": "absorbed power"}
    print()
    print(f"{'ISO 2631-1 at the seat':<28} {'mean':>12} {'variance':>12}")
    for key, label in labels.items():
        o = comfort[key]
        var = "n/a" if o["var"] is None else f"{o['var']:.4e}"
        mean = "n/a" if o["mean"] is None else f"{o['mean']:.4f}"
        print(f"{label + ' (' + comfort['units'][key] + ')':<28} {mean:>12} {var:>12}")
    v = comfort["verdicts"]
    print(f"method: {v['method']}")
    print(f"comfort (total value, Annex C): {v['comfort']}")
    print(f"health, {v['exposure_hours']:g} h a day: {v['health']}")
    print(f"absorbed power: {v['absorbed_power']}")


def _print_equivalent(eq: dict) -> None:
    from workbench.vehicle import CORNERS
    print(f"equivalent-linear car ({eq['iterations']} fixed-point iterations): " + "; ".join(
        f"{c} k_eq {eq['k_eq'][c]:.0f} N/m, c_eq {eq['c_eq'][c]:.0f} N s/m, mean stroke "
        f"{1000 * eq['mean_stroke_m'][c]:.2f} mm, P(lift-off) {eq['lift_probability'][c]:.3g}" for c in CORNERS))


def _print_study(result, study, out: Path, as_json: bool) -> None:
    from workbench.report import summary
    data = summary(result)
    if as_json:
        emit_json(data)
        return
    print(f"Study '{study.name}': {len(result.front_F)} front designs after {result.generations_run} generations "
          f"({result.stop_reason}); outputs in {out}/")
    print(f"hypervolume {result.hypervolume['value']:.5f} (final population), "
          f"{result.hypervolume['archive_value']:.5f} (the {len(result.archive_front_F)} non-dominated designs of all "
          f"evaluated); time-domain realizations {data['evaluations']['time_realizations']}, frequency evaluations "
          f"{data['evaluations']['frequency']}")
    if "verified" in result.hypervolume:
        v = result.hypervolume["verified_fidelity"]
        print(f"verified front: hypervolume {result.hypervolume['verified']:.5f} (the front again at {v['realizations']} "
              f"realizations, seed {v['seed']}, which the search never used)")
    if result.interest_note:
        print(f"note: {result.interest_note}")
    comfort_head = {"a_w": "F1 (m/s²)", "a_v": "a_v (m/s²)", "vdv": "VDV"}[study.comfort]
    units = {"vdv": "; VDV in m/s^1.75"}.get(study.comfort, "")
    print(f"{'design':<6} {comfort_head:>10} {'F2':>9} {'F3 (mm)':>9}   ({study.designs_of_interest['realizations']}"
          f"-realization means{units})")
    for name in ("x_R", "x_T1", "x_T2", "x_T3", "x_TP"):
        if name in result.interest:
            f = result.interest[name]["objectives"]
            print(f"{name:<6} {f[0]:10.4f} {f[1]:9.5f} {f[2]:9.2f}")
    if data["x_TP_change_percent"]:
        ch, paper = data["x_TP_change_percent"], data["paper_x_TP_change_percent"]
        same_problem = study.is_paper_problem
        print("x_TP against x_R: " + ", ".join(f"{k} {ch[k]:+.2f} %" + (f" (paper {paper[k]:+.2f} %)" if same_problem
                                                                          else "") for k in ch))
    if result.front_feasible is not None:
        print(f"constraints {', '.join(c.text() for c in study.constraints)}: {int(result.front_feasible.sum())} of "
              f"{len(result.front_F)} front designs feasible")


def refined_cells(start: dict, refined: dict) -> str:
    """``start→refined`` of F1, F2, F3 in one format per objective (F3 35.00 beside 35.76, never 35)."""
    digits = {"F1": 4, "F2": 5, "F3": 2}
    return " ".join(f"{start[n]:9.{d}f}→{refined[n]:<9.{d}f}" for n, d in digits.items())
