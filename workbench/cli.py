"""Command-line interface: ``workbench <command>`` (also ``python -m workbench``).

Conventions: ``--json`` prints exactly one JSON object on stdout; progress, warnings and logs go
to stderr. Bad input (and a damaged archive) exits with status 2 and one line naming the parameter;
a numerical failure exits with status 3; a full disk with status 4, saying what was kept. No traceback reaches the user unless ``WORKBENCH_DEBUG=1`` is set.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import warnings
from pathlib import Path
from typing import Sequence

from workbench.defaults import ENGINE, INITIAL, REALIZATIONS, SEED, WHATIF_REALIZATIONS
from workbench.errors import InputError, NumericalError, one_of, require_int, require_positive


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        self.exit(2, f"workbench: error: {message} (see '{self.prog} --help')\n")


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


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.2g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


#: The workbench's warnings of the running command (each changes how a number should be read): printed
#: on stderr as they come, and listed in the JSON object's ``warnings``.
_WARNINGS: list[str] = []


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if category.__module__.split(".")[0] in ("workbench", "surrogates") and str(message) not in _WARNINGS:
        _WARNINGS.append(str(message))
    _PREVIOUS_SHOWWARNING[-1](message, category, filename, lineno, file, line)


_PREVIOUS_SHOWWARNING: list = []


def emit_json(obj: dict) -> None:
    if _WARNINGS and isinstance(obj, dict):
        obj = {**obj, "warnings": list(dict.fromkeys([*obj.get("warnings", []), *_WARNINGS]))}
    sys.stdout.write(json.dumps(_finite_json(obj), default=_json_default, allow_nan=False) + "\n")


# -- option parsing --------------------------------------------------------------------------

def parse_assignments(text: str, *, option: str, prefix: str, names: Sequence[str], example: str,
                      kind: str, strings: Sequence[str] = ()) -> dict[str, float | str]:
    """Parse ``"name=value,name=value"`` (a CLI override) into floats (``strings``: kept as text),
    each name known and given once."""
    accepted = f"name=value pairs separated by commas, e.g. {example}"
    if not text.strip():
        raise InputError(option, text, accepted)
    values: dict[str, float] = {}
    for item in text.split(","):
        name, sep, raw = item.partition("=")
        name, raw = name.strip(), raw.strip()
        if not sep or not name or not raw:
            raise InputError(option, text, accepted)
        if name not in names:
            raise InputError(kind, name, one_of(names, name))
        if name in values:
            raise InputError(option, text, f"each name at most once ({name} repeated)")
        if name in strings:
            values[name] = raw
            continue
        try:
            values[name] = float(raw)
        except ValueError:
            raise InputError(f"{prefix}.{name}", raw, "a finite number > 0") from None
    return values


def _design(args):
    """The design of ``--design`` (repeatable: the options merge in order, each name given once)."""
    from workbench.vehicle import DESIGN_NAMES, Design
    if args.design is None:
        return Design.reference()
    return Design.from_mapping(parse_assignments(",".join(args.design), option="--design", prefix="design",
                                                 names=DESIGN_NAMES, example="k_seat=12000,c_front=3000",
                                                 kind="design variable"))


def _vehicle(args, base=None):
    """The vehicle of ``--vehicle`` (fields of ``base``, default the paper's car) with the ``--payload`` masses."""
    from workbench.statics import Payload
    from workbench.vehicle import ALL_VEHICLE_FIELDS, OVERALL_FIELDS, Vehicle
    vehicle = base or Vehicle()
    if args.vehicle is not None:
        values = parse_assignments(",".join(args.vehicle), option="--vehicle", prefix="vehicle",
                                   names=ALL_VEHICLE_FIELDS + OVERALL_FIELDS, example="b_r=0.25",
                                   kind="vehicle parameter", strings=("tyre_contact",))
        overall = {k: values.pop(k) for k in OVERALL_FIELDS if k in values}
        vehicle = Vehicle.from_overall(base=vehicle, **overall, **values)
    payloads = [Payload.parse(text) for text in (getattr(args, "payload", None) or [])]
    return vehicle.with_payload(*payloads) if payloads else vehicle


def _road(args):
    from workbench.road import ROAD_CLASSES, Road
    road_class = "C" if args.road_class is None else args.road_class
    if road_class.strip().upper() not in ROAD_CLASSES:
        raise InputError("--road-class", road_class, "one of " + ", ".join(ROAD_CLASSES))
    kwargs = {"road_class": road_class, "speed": require_positive("--speed", args.speed)}
    if getattr(args, "iri", None) is not None:
        from workbench.iri import roughness_for_iri
        if args.road_class is not None:
            raise InputError("--iri", args.iri, "no value with a road class (the IRI stands for a class)")
        kwargs["roughness"] = roughness_for_iri(args.iri)
    if args.duration is not None:
        kwargs["duration"] = require_positive("--duration", args.duration)
    if args.dt is not None:
        kwargs["dt"] = require_positive("--dt", args.dt)
    kwargs["velocity"] = args.road_velocity
    if getattr(args, "event", None) or getattr(args, "flat", False):
        from workbench.road import parse_event
        kwargs["events"] = tuple(parse_event(text) for text in (args.event or []))
        kwargs["random"] = not args.flat
    return Road(**kwargs)


def _add_design_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="NAME=VALUE,...", action="append", default=None,
                   help="override entries of the reference design x_R, e.g. k_seat=12000,c_front=3000 (SI units); "
                        "repeatable, merged in order (each name once)")
    p.add_argument("--vehicle", metavar="NAME=VALUE,...", action="append", default=None,
                   help="override vehicle parameters, e.g. b_r=0.25 (SI units; see workbench.Vehicle); repeatable, "
                        "merged in order (each name once)")
    p.add_argument("--payload", action="append", default=None, metavar="MASS[@X,Y]",
                   help="a payload on the body, repeatable: MASS kg at X m ahead of and Y m left of the unladen "
                        "centre of gravity (default 0,0), e.g. 300@-0.6,0; the car is analysed about its laden "
                        "static position")


def _add_road_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--road-class", default=None, metavar="A..H", help="ISO 8608 road class (default C)")
    p.add_argument("--iri", type=float, default=None, metavar="M_PER_KM",
                   help="the road by its International Roughness Index instead of a class: the ISO 8608 G_d(n0) "
                        "(w = 2) whose IRI this is")
    p.add_argument("--speed", type=float, default=20.0, metavar="M_PER_S", help="vehicle speed, m/s (default 20)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="record length, s (default 50)")
    p.add_argument("--dt", type=float, default=None, metavar="S", help="time step, s (default 0.01)")
    p.add_argument("--road-velocity", choices=("analytic", "difference"), default="analytic",
                   help="road velocity at the tyre dampers: exact derivative (default) or finite differences")
    p.add_argument("--event", action="append", default=None, metavar="KIND:NAME=VALUE,...",
                   help="a road event on top of the random road, repeatable (time domain): bump:height,length; "
                        "hump:height,length[,ramp]; pothole:depth,length[,ramp]; cleat:height,length[,ramp]; each "
                        "with at= (m along the road) and track=both|right|left, e.g. hump:height=0.075,length=3.7,at=20")
    p.add_argument("--flat", action="store_true", help="no random road under the events: the events alone")


def _add_load_factor_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--load-factor", choices=("signed", "absolute"), default="signed",
                   help="F2 convention: Eq. 25 as printed (default) or the mean of |F_di/G_i| (docs/method.md)")


def _add_statistics_options(p: argparse.ArgumentParser, realizations: int = REALIZATIONS, seed: int = SEED, *,
                            unset: bool = False) -> None:
    """``unset``: the options default to None, so that a command can tell which were given."""
    p.add_argument("--realizations", default=None if unset else str(realizations), metavar="R",
                   help=f"independent road realizations (default {realizations})")
    p.add_argument("--seed", default=None if unset else str(seed), metavar="S",
                   help=f"random seed, integer >= 0 (default {seed})")
    p.add_argument("--initial", choices=("periodic", "rest"), default=None if unset else INITIAL,
                   help=f"initial state: periodic steady state or rest (default {INITIAL})")


#: evaluate's options that belong to one method only, with the default of the method they belong to.
_TIME_ONLY = {"realizations": str(REALIZATIONS), "seed": str(SEED), "initial": INITIAL, "engine": ENGINE, "dask": None}
_FREQUENCY_ONLY = {"discretisation": "newmark"}


def _method_options(args) -> None:
    """Refuse an option of the other method (one line, exit 2); fill in the defaults of this one."""
    mine, other = (_TIME_ONLY, _FREQUENCY_ONLY) if args.method == "time" else (_FREQUENCY_ONLY, _TIME_ONLY)
    for name in other:
        if getattr(args, name) is not None:
            raise InputError(f"--{name}", getattr(args, name), f"no value with --method {args.method} (it applies "
                             f"to --method {'frequency' if args.method == 'time' else 'time'} only)")
    for name, default in mine.items():
        if getattr(args, name) is None:
            setattr(args, name, default)


def _add_engine_option(p: argparse.ArgumentParser, *, unset: bool = False) -> None:
    p.add_argument("--engine", choices=("auto", "periodic", "recurrence", "compiled", "nonlinear"),
                   default=None if unset else ENGINE,
                   help="time method: how the Newmark records are computed (the same numbers to rounding on the "
                        "linear car): periodic records by the DFT, stepping the recurrence in numpy, the compiled "
                        "recurrence (linear car), or the compiled Newmark-Newton stepper (the only one for "
                        "nonlinear elements); auto (default) picks the fastest")


def _add_dask_options(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--dask", metavar="ADDRESS",
                   help=what + "'local' (a LocalCluster on loopback), 'local-tls' (the same, encrypted and "
                        "authenticated with temporary TLS credentials), tls://HOST:PORT (certificates from the Dask "
                        "configuration or --dask-tls) or tcp://HOST:PORT (plain: warned about unless on loopback)")
    p.add_argument("--dask-tls", metavar="CA,CERT,KEY",
                   help="certificate files for a tls:// scheduler: the CA, this client's certificate and its key")


def _pool(args):
    """The executor of --dask (and --dask-tls), validated."""
    from workbench.parallel import executor
    tls = None
    if args.dask_tls is not None:
        parts = [x.strip() for x in args.dask_tls.split(",")]
        if len(parts) != 3 or not all(parts):
            raise InputError("--dask-tls", args.dask_tls, "three comma-separated paths: CA,CERT,KEY")
        for part in parts:
            if not Path(part).is_file():
                raise InputError("--dask-tls", part, "an existing certificate or key file")
        if not (args.dask or "").startswith("tls://"):
            raise InputError("--dask-tls", args.dask_tls, "no value unless --dask is a tls:// address")
        tls = tuple(parts)
    return executor(args.dask, tls=tls)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="workbench", description="Suspension design workbench (8-DOF full-car model).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    p = sub.add_parser("modal", help="natural frequencies and mass-normalised mode shapes, flat-ride figures")
    _add_design_options(p)
    p.add_argument("--speed", default="20", metavar="M_PER_S",
                   help="speed of the wheelbase filter in the flat-ride figures, m/s (default 20)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("evaluate", help="objectives F1, F2, F3 and RMS statistics of one design")
    _add_design_options(p)
    _add_road_options(p)
    _add_statistics_options(p, unset=True)
    _add_load_factor_option(p)
    p.add_argument("--stroke", choices=("signed", "absolute"), default="signed",
                   help="F3 variant: the paper's signed maximum (default) or the absolute stroke")
    p.add_argument("--method", choices=("time", "frequency"), default="time",
                   help="time: Newmark over road realizations (default); frequency: stationary PSD estimate")
    p.add_argument("--discretisation", choices=("newmark", "exact"), default=None,
                   help="frequency method: response of the Newmark recurrence at dt (default) or the continuous model")
    p.add_argument("--exposure", type=float, default=8.0, metavar="HOURS",
                   help="time method: daily exposure of the ISO 2631-1 / 2002/44/EC health guidance (default 8 h)")
    p.add_argument("--contact-threshold", type=float, default=0.2, metavar="C",
                   help="the contact probability's threshold: P(contact force <= C × static load), per wheel "
                        "(time: the measured fraction; frequency: the Gaussian estimate); C in 0, 0.1, ..., 0.5 "
                        "(default 0.2)")
    p.add_argument("--ride-bands", default=None, metavar="LO,SPLIT,HI",
                   help="edges of the primary [LO, SPLIT) and secondary [SPLIT, HI) ride bands, Hz (default "
                        "0.5,5,25): the band RMS of the Wk-weighted seat and the body's heave, pitch and roll")
    p.add_argument("--conditions", default=None, metavar="FILE.toml",
                   help="evaluate over the [[condition]] tables of a study or conditions file (each its own road, "
                        "speed, payload and seed; its [road] as their base, its [vehicle] as the car, its "
                        "[objectives] over_conditions): each condition's objectives and the aggregate")
    p.add_argument("--profile", default=None, metavar="FILE.csv",
                   help="time method: drive a measured profile (CSV of distance m, elevation m; both tracks) from "
                        "rest instead of a random road")
    _add_engine_option(p, unset=True)
    _add_dask_options(p, "time method: run the realization batches on a dask.distributed cluster (same numbers "
                         "as serial): ")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar on stderr (shown for work estimated above a second)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("compare", help="time-domain mean (95%% CI) beside the frequency-domain value, per quantity")
    _add_design_options(p)
    _add_road_options(p)
    _add_statistics_options(p)
    p.add_argument("--stroke", choices=("signed", "absolute"), default="signed", help="F3 variant")
    _add_load_factor_option(p)
    _add_engine_option(p)
    p.add_argument("--plot", metavar="DIR", help="also write transmissibility and seat-PSD figures (PNG) to DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("optimize", help="run or resume an NSGA-II design study from a study file")
    p.add_argument("study", metavar="STUDY.toml", help="study file (data only), e.g. studies/paper.toml")
    p.add_argument("--out", metavar="DIR", help="output folder (default: the study's [study] output)")
    p.add_argument("--force", action="store_true",
                   help="move an existing output folder of a different configuration aside and start over")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures and report.html")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    _add_dask_options(p, "evaluate populations on a dask.distributed cluster (same front as serial): ")
    p.add_argument("--generations", default=None, metavar="N",
                   help="extend a study to N generations in all (more than its file's): the search replays from "
                        "its archive, recomputing nothing, and goes on; the stall test is off")
    p.add_argument("--surrogate", choices=("auto", "on", "off"), default=None,
                   help="override surrogate.enabled: on (GP screening), off (plain NSGA-II) or auto (measure the "
                        "first population and screening round, predict both wall times, run the faster)")
    p.add_argument("--json", action="store_true", help="print summary.json on stdout")

    p = sub.add_parser("compare-designs", help="two or more designs side by side on one road (common random numbers)")
    p.add_argument("designs", nargs="+", metavar="DESIGN",
                   help="'x_R' or NAME=VALUE,... overrides of x_R, e.g. k_seat=10000 k_front=12000,c_front=3000")
    p.add_argument("--vehicle", metavar="NAME=VALUE,...", action="append", default=None,
                   help="override vehicle parameters (as for evaluate)")
    p.add_argument("--payload", action="append", default=None, metavar="MASS[@X,Y]", help="a payload (as for evaluate)")
    _add_road_options(p)
    _add_statistics_options(p, realizations=20)
    p.add_argument("--method", choices=("time", "frequency"), default="time", help="time (default) or frequency")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("sweep", help="F1, F2, F3 with one design variable swept, the others at x_R or --design")
    p.add_argument("parameter", metavar="PARAM", help="a design variable, e.g. k_seat")
    p.add_argument("--from", dest="start", required=True, metavar="VALUE", help="first value (SI units)")
    p.add_argument("--to", dest="stop", required=True, metavar="VALUE", help="last value (SI units)")
    p.add_argument("--n", default="9", metavar="N", help="values, evenly spaced (default 9)")
    _add_design_options(p)
    _add_road_options(p)
    _add_statistics_options(p, realizations=WHATIF_REALIZATIONS)
    p.add_argument("--method", choices=("frequency", "time"), default="frequency",
                   help="frequency (default, noise-free) or time (common random numbers over the values)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("sensitivity", help="Sobol first-order and total indices of a study's objectives and "
                                           "constraints over its design space and conditions (SALib)")
    p.add_argument("study", metavar="STUDY.toml", help="study file (data only), e.g. studies/paper.toml")
    p.add_argument("--samples", default="512", metavar="N",
                   help="SALib's base sample, a power of 2 (default 512): N (k + 2) evaluations for k variables")
    p.add_argument("--method", choices=("frequency", "time", "surrogate"), default="frequency",
                   help="frequency: the noise-free estimate (default); time: the study's time-domain fidelity; "
                        "surrogate: the GP a screened study saved (--surrogate)")
    p.add_argument("--surrogate", default=None, metavar="FILE.json",
                   help="with --method surrogate: the surrogate.json in a screened study's output folder")
    p.add_argument("--seed", default=str(SEED), metavar="SEED", help=f"seed of the sample and of the bootstrap (default {SEED})")
    p.add_argument("--plot", default=None, metavar="DIR", help="write the bar chart sensitivity.png into DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("refine", help="refine front points of a finished study by Ipopt (epsilon constraints)")
    p.add_argument("out_dir", metavar="STUDY_OUT_DIR", help="output folder of 'workbench optimize'")
    p.add_argument("--points", default="5", metavar="N", help="front points to refine, spread along the front")
    p.add_argument("--minimise", choices=("F1", "F2", "F3"), default="F1",
                   help="objective to minimise; the other two are constrained to their start values (default F1)")
    p.add_argument("--realizations", default=None, metavar="R",
                   help="time-domain realizations of the paired check (default: the study's designs_of_interest)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("archive", help="check a study's archive, or salvage the intact records of a damaged one")
    p.add_argument("action", choices=("check", "salvage"),
                   help="check: SQLite's integrity check and every record's checksum; salvage: copy every intact "
                        "record into a fresh archive and move the damaged file aside")
    p.add_argument("out_dir", metavar="STUDY_OUT_DIR", help="output folder of 'workbench optimize'")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("report", help="a finished study's report: report.md on stdout, or --html, one "
                                      "self-contained page with the interactive 3-D front")
    p.add_argument("out_dir", metavar="STUDY_OUT_DIR", help="output folder of 'workbench optimize'")
    p.add_argument("--html", action="store_true", help="write STUDY_OUT_DIR/report.html (works offline)")

    p = sub.add_parser("road", help="an ISO 8608 road: class limits, profile statistics and its IRI")
    p.add_argument("--class", dest="road_class", default=None, metavar="A..H", help="ISO 8608 road class (default C)")
    p.add_argument("--iri", type=float, default=None, metavar="M_PER_KM",
                   help="the road by its IRI instead of a class (the G_d(n0) whose closed-form IRI this is)")
    p.add_argument("--speed", type=float, default=20.0, metavar="M_PER_S",
                   help="the speed whose harmonic grid spans the band (default 20 m/s: 0.011-2.83 cycles/m)")
    p.add_argument("--length", type=float, default=1000.0, metavar="M",
                   help="length of the generated profile whose IRI is simulated (default 1000 m)")
    p.add_argument("--seed", default=str(SEED), metavar="S", help=f"seed of the generated profile (default {SEED})")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("warmup", help="compile (or load) every numba kernel now, instead of at their first use")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("reference", help="reproduce the paper's Tables 8-11 beside the workbench's values")
    _add_statistics_options(p)
    _add_load_factor_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    return parser


# -- commands --------------------------------------------------------------------------------

def cmd_modal(args) -> int:
    from workbench.modal import flat_ride, modal_analysis
    from workbench.vehicle import DOF_LABELS, DOF_NAMES
    design = _design(args)
    design.warn_if_out_of_bounds()
    result = modal_analysis(design, _vehicle(args))
    ride = flat_ride(design, _vehicle(args), speed=require_positive("--speed", args.speed))
    if args.json:
        emit_json({"design": design.to_dict(), "vehicle": _vehicle(args).record(), **result.to_dict(),
                   "flat_ride": ride.to_dict()})
        return 0
    print(f"Natural frequencies and mass-normalised mode shapes of {_design_text(design)}")
    print(f"vehicle: {_vehicle(args).describe()}")
    print(f"{'mode':>4} {'f (Hz)':>9} {'zeta':>6}  " + " ".join(f"{n:>10}" for n in DOF_NAMES))
    for j in range(8):
        print(f"{j + 1:>4} {result.natural_frequencies[j]:9.4f} {result.damping_ratios[j]:6.3f}  "
              + " ".join(f"{v:10.3e}" for v in result.mode_shapes[j]))
    print("DOFs: " + ", ".join(f"{n} {lab}" for n, lab in zip(DOF_NAMES, DOF_LABELS)))
    print("zeta: modal damping ratio of each undamped mode (diagonal of the modal damping matrix)")
    print()
    r = ride.to_dict()
    print(f"flat ride: ride frequencies front {r['ride_frequency_front_hz']:.3f} Hz, rear {r['ride_frequency_rear_hz']:.3f} "
          f"Hz (rear/front {r['rear_front_ratio']:.3f}); bounce {r['bounce_frequency_hz']:.3f} Hz, pitch "
          f"{r['pitch_frequency_hz']:.3f} Hz (ratio {r['pitch_bounce_ratio']:.3f})")
    for v in r["verdicts"]:
        print(f"  {v['criterion']} ({v['range']}): {v['value']:.3f}, {v['verdict']}")
    print("wheel hop (Hz): " + ", ".join(f"{c} {f:.2f}" for c, f in r["wheel_hop_hz"].items())
          + " (sqrt((k + k_t)/m_u)/2π; modes " + ", ".join(f"{f:.2f}" for f in r["wheel_hop_modal_hz"].values()) + ")")
    w = r["wheelbase_filter"]
    print(f"wheelbase filter at {w['speed_m_per_s']:g} m/s: lag {w['lag_s']:.4f} s, front and rear inputs cancel in "
          f"heave from {w['first_cancel_hz']:.2f} Hz and add from {w['first_add_hz']:.2f} Hz")
    print(f"  (source: {r['verdicts'][0]['source']})")
    static = result.static.to_dict()
    payload = _vehicle(args).payload
    print()
    print(f"static equilibrium{' with ' + ', '.join(f'{p.mass:g} kg at ({p.x:g}, {p.y:g}) m' for p in payload) if payload else ''}: "
          f"sprung mass {static['mass']:g} kg, centre of gravity {static['cg'][0]:+.4f} m ahead, "
          f"{static['cg'][1]:+.4f} m left of the unladen one")
    print(f"{'corner':<8} {'load (N)':>10} {'deflection change (mm)':>23} {'stop preload (N)':>17}")
    for i, c in enumerate(("FR", "FL", "RL", "RR")):
        print(f"{c:<8} {static['corner_loads'][i]:10.1f} {1000 * static['deflection_change'][i]:23.2f} "
              f"{static['stop_preload'][i]:17.1f}")
    return 0


def _design_text(design) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in design.to_dict().items())


def _print_rms_table(out: dict) -> None:
    """The mean RMS of every DOF from an evaluation's JSON object."""
    from workbench.vehicle import DOF_LABELS, DOF_NAMES
    print(f"{'DOF':<16} {'RMS z':>11} {'RMS zdot':>11} {'RMS zddot':>11}   (m, m/s, m/s²; z3, z4 in rad)")
    for i, (n, lab) in enumerate(zip(DOF_NAMES, DOF_LABELS)):
        print(f"{n + ' ' + lab:<16} {out['rms']['z']['mean'][i]:11.4e} {out['rms']['zdot']['mean'][i]:11.4e} "
              f"{out['rms']['zddot']['mean'][i]:11.4e}")


def _analysis_inputs(args, min_realizations: int):
    """Design, vehicle, road, realizations and seed of an analysis command, validated."""
    design = _design(args)
    vehicle = _vehicle(args)
    road = _road(args)
    realizations = require_int("--realizations", args.realizations, min_realizations)
    seed = require_int("--seed", args.seed, 0)
    design.warn_if_out_of_bounds()
    return design, vehicle, road, realizations, seed


def _evaluate_profile(args):
    """``evaluate --profile FILE``: the design from rest over a measured profile (one run)."""
    from workbench.evaluation import evaluate_profile
    from workbench.road import profile_inputs, read_profile_csv
    given = [f"--{n.replace('_', '-')}" for n in ("realizations", "seed", "initial", "engine", "road_class", "iri",
                                                   "duration", "discretisation") if getattr(args, n) is not None]
    if args.method != "time" or args.dask or given:
        raise InputError("--profile", args.profile, "no --method frequency, --dask or "
                         + (", ".join(given) if given else "road-realization options") + " with a measured profile "
                         "(one run from rest over it)")
    design, vehicle = _design(args), _vehicle(args)
    design.warn_if_out_of_bounds()
    dt = 0.01 if args.dt is None else require_positive("--dt", args.dt)
    x, y = read_profile_csv(args.profile)
    profile = profile_inputs(x, y, speed=require_positive("--speed", args.speed), dt=dt, wheelbase=vehicle.wheelbase)
    print(f"workbench: driving {args.profile} ({x[-1] - x[0]:g} m) at {args.speed:g} m/s ...", file=sys.stderr)
    ev = evaluate_profile(design, profile, dt=dt, speed=args.speed, vehicle=vehicle, stroke_mode=args.stroke,
                          load_factor=args.load_factor, comfort=args.ride_bands, exposure_hours=args.exposure,
                          source=str(args.profile))
    return design, ev


def cmd_evaluate(args) -> int:
    from workbench.objectives import contact_threshold_index
    from workbench.ride import RideBands
    contact_threshold_index(args.contact_threshold)  # before any work
    args.ride_bands = RideBands.of(args.ride_bands)
    if args.profile is not None:
        design, ev = _evaluate_profile(args)
        return _print_evaluation(args, design, ev, ev.road, 1, 0)
    _method_options(args)
    if args.conditions is not None:
        return _evaluate_conditions(args)
    if args.method == "frequency":
        design, vehicle, road = _design(args), _vehicle(args), _road(args)
        design.warn_if_out_of_bounds()
        return _evaluate_frequency(args, design, vehicle, road)
    design, vehicle, road, realizations, seed = _analysis_inputs(args, 1)
    from workbench.evaluation import evaluate
    from workbench.evaluation import check_size, estimate_seconds, resolve_engine
    check_size(1, realizations)
    engine = resolve_engine(args.engine, road, args.initial, vehicle)
    seconds = estimate_seconds(engine, 1, realizations, comfort=True)
    print(f"workbench: simulating {realizations} realization(s) of {road.n_samples} samples "
          f"(about {_duration(seconds)}) ...", file=sys.stderr)
    pool = _pool(args)
    if args.dask:
        print(f"workbench: evaluating on Dask at {pool.address} ({pool.n_workers} workers)", file=sys.stderr)
    from tqdm import tqdm
    bar = tqdm(total=realizations, desc="evaluate", unit="realization", file=sys.stderr,
               disable=args.no_progress or seconds < 1.0)
    try:
        ev = evaluate(design, road=road, vehicle=vehicle, seed=seed, realizations=realizations,
                      initial=args.initial, stroke_mode=args.stroke, engine=args.engine,
                      pool=pool if args.dask else None, progress=bar.update, comfort=args.ride_bands,
                      exposure_hours=args.exposure, load_factor=args.load_factor)
    finally:
        bar.close()
        pool.close()
    return _print_evaluation(args, design, ev, road, realizations, seed)


def _evaluate_conditions(args) -> int:
    """``evaluate --conditions FILE``: the design over a file's operating conditions."""
    from workbench.evaluation import evaluate
    from workbench.frequency import frequency_evaluate
    from workbench.study import load_conditions
    given = [f"--{n.replace('_', '-')}" for n in ("road_class", "iri", "duration", "dt", "event") if getattr(args, n)]
    if given or args.speed != 20.0 or args.flat or args.road_velocity != "analytic":
        raise InputError("--conditions", args.conditions, "no road options (" + (", ".join(given) or "--speed")
                         + ") with --conditions: each condition has its own road")
    mission, base = load_conditions(args.conditions)
    design, vehicle = _design(args), _vehicle(args, base)
    design.warn_if_out_of_bounds()
    if args.method == "frequency":
        result = frequency_evaluate(design, vehicle=vehicle, discretisation=args.discretisation,
                                    load_factor=args.load_factor, stroke_mode=args.stroke, conditions=mission,
                                    ride_bands=args.ride_bands)
    else:
        realizations = require_int("--realizations", args.realizations, 1)
        seed = require_int("--seed", args.seed, 0)
        print(f"workbench: simulating {realizations} realization(s) at each of {len(mission.conditions)} "
              "conditions ...", file=sys.stderr)
        pool = _pool(args)
        try:
            result = evaluate(design, vehicle=vehicle, seed=seed, realizations=realizations, initial=args.initial,
                              stroke_mode=args.stroke, engine=args.engine, pool=pool if args.dask else None,
                              comfort=args.ride_bands, exposure_hours=args.exposure, load_factor=args.load_factor,
                              conditions=mission)
        finally:
            pool.close()
    out = {**result.to_dict(), "vehicle": vehicle.to_dict(), "conditions_file": str(args.conditions)}
    if args.json:
        emit_json(out)
        return 0
    print(f"{'Time' if args.method == 'time' else 'Frequency'}-domain evaluation of {_design_text(design)} over "
          f"{len(mission.conditions)} operating conditions ({args.conditions})")
    rules = ", ".join(f"{k} {v}" for k, v in mission.over.items())
    print(f"{'condition':<28} {'share':>6} {'seed':>5} {'payload kg':>10} {'F1 m/s²':>9} {'F2':>8} {'F3 mm':>8}")
    for c in out["conditions"]:
        o = c["objectives"]
        mass = sum(p["mass"] for p in c["payload"]) + sum(p.mass for p in vehicle.payload)
        print(f"{c['name']:<28} {100 * c['normalised_weight']:5.1f}% {'' if c['seed'] is None else c['seed']:>5} "
              f"{mass:10g} {o['F1']['mean']:9.4f} {o['F2']['mean']:8.5f} {o['F3']['mean']:8.2f}")
    o = out["objectives"]
    print(f"{'aggregate (' + rules + ')':<52} {o['F1']['mean']:9.4f} {o['F2']['mean']:8.5f} {o['F3']['mean']:8.2f}")
    return 0


def _with_contact_threshold(args, result):
    """The result with the command's contact-probability threshold (checked against the thresholds counted)."""
    import dataclasses
    from workbench.objectives import contact_threshold_index
    contact_threshold_index(args.contact_threshold)
    return dataclasses.replace(result, contact_threshold=float(args.contact_threshold))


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
    if ev.profile is not None:
        print(f"measured profile {ev.profile['profile']}: {ev.profile['distance_m']:.1f} m at {road.speed:g} m/s "
              f"from rest, dt = {road.dt:g} s (the same profile under both tracks)")
    else:
        print(f"road {road.label} at {road.speed:g} m/s, {road.duration:g} s at dt = {road.dt:g} s; "
              f"{realizations} realization(s), seed {seed}, initial state {args.initial}")
    print()
    print(f"{'objective':<28} {'mean':>12} {'variance':>12}")
    labels = {"F1": "F1 comfort (m/s²)", "F2": f"F2 road holding, {args.load_factor}",
              "F3": f"F3 stroke, {args.stroke} (mm)"}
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
              "peak": "peak |a_w|"}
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


def _evaluate_frequency(args, design, vehicle, road) -> int:
    from workbench.comfort import comfort_reaction
    from workbench.frequency import frequency_evaluate
    fe = frequency_evaluate(design, road=road, vehicle=vehicle, discretisation=args.discretisation,
                            load_factor=args.load_factor, stroke_mode=args.stroke, ride_bands=args.ride_bands)
    fe = _with_contact_threshold(args, fe)
    out = _with_range_notes(fe.to_dict(), road.speed, vehicle)
    if args.json:
        emit_json(out)
        return 0
    print(f"Frequency-domain evaluation ({args.discretisation}) of {_design_text(design)}")
    print(f"vehicle: {vehicle.describe()}")
    print(f"road {road.label} at {road.speed:g} m/s, {road.n_harmonics} lines of {road.df:g} Hz; "
          f"F3 over {road.duration:g} s")
    print()
    o = out["objectives"]
    print(f"F1 comfort (m/s²)          {o['F1']['mean']:12.4f}   {comfort_reaction(o['F1']['mean'])}")
    print(f"{'F2 road holding (' + args.load_factor + ')':<27}{o['F2']['mean']:12.5f}")
    print(f"F3 stroke, {args.stroke} (mm)   {o['F3']['mean']:12.3f}   (smooth variant {o['F3_smooth']['mean']:.3f})")
    cp = out.get("contact_probability")
    if cp is not None:
        print(f"P(contact force <= {cp['threshold']:g} × static load), Gaussian: "
              + ", ".join(f"{c} {v:.4g}" for c, v in cp["mean"].items()))
    if "equivalent_linear" in out:
        _print_equivalent(out["equivalent_linear"])
    _print_ride(out["ride"])
    print()
    _print_rms_table(out)
    return 0


def cmd_compare(args) -> int:
    from workbench.compare import compare
    design, vehicle, road, realizations, seed = _analysis_inputs(args, 2)
    if args.plot is not None:
        from workbench.output import writable_folder
        writable_folder(args.plot, "--plot")  # before the work, not after it
    print(f"workbench: simulating {realizations} realization(s) and the frequency-domain estimate ...", file=sys.stderr)
    comp = compare(design, road=road, vehicle=vehicle, realizations=realizations, seed=seed,
                   initial=args.initial, stroke_mode=args.stroke, engine=args.engine, load_factor=args.load_factor)
    if args.plot:
        for path in _write_frequency_figures(design, Path(args.plot), road=road, vehicle=vehicle):
            print(f"workbench: wrote {path}", file=sys.stderr)
    if args.json:
        emit_json({**comp.to_dict(), "vehicle": vehicle.record()})
        return 0
    print(f"Time domain ({realizations} realizations, seed {seed}, {args.initial} start) beside frequency domain "
          f"for {_design_text(design)}")
    print(f"vehicle: {vehicle.describe()}; road {road.label} at {road.speed:g} m/s, dt = {road.dt:g} s")
    print(f"{'quantity':<21} {'time mean':>11} {'95% CI':>25} {'frequency':>11} {'diff':>8} {'Newmark vs exact':>17}")
    for r in comp.rows:
        head = f"{r.group + ' ' + r.name:<21} {r.time_mean:11.4e} [{r.ci_low:11.4e}, {r.ci_high:11.4e}] "
        if r.frequency != r.frequency:  # NaN: no frequency-domain estimate
            print(head + "  no frequency-domain estimate (it needs the record)")
            continue
        print(head + f"{r.frequency:11.4e} {100 * r.relative_difference:7.2f}% {100 * r.discretisation_error:16.2f}%")
    print("diff: (time − frequency)/frequency. Newmark vs exact: what dt = "
          f"{road.dt:g} s costs (frequency domain, Newmark recurrence against the continuous model).")
    print("F3 and the ISO 2631-1 peak in the frequency domain are extreme-value estimates (Davenport's expected "
          "peak over the record); iso 2631: a_w by the Wk filter method, roll and pitch by We (rad/s²).")
    if comp.frequency.equivalent:
        _print_equivalent(comp.frequency.equivalent[0].to_dict())
        print("The vehicle is nonlinear: the time domain is the truth and 'diff' the error of the equivalent-linear "
              "estimate.")
    return 0


def _print_equivalent(eq: dict) -> None:
    from workbench.vehicle import CORNERS
    print(f"equivalent-linear car ({eq['iterations']} fixed-point iterations): " + "; ".join(
        f"{c} k_eq {eq['k_eq'][c]:.0f} N/m, c_eq {eq['c_eq'][c]:.0f} N s/m, mean stroke "
        f"{1000 * eq['mean_stroke_m'][c]:.2f} mm, P(lift-off) {eq['lift_probability'][c]:.3g}" for c in CORNERS))


def _write_frequency_figures(design, folder: Path, *, road, vehicle) -> list[Path]:
    """Transmissibility and seat-PSD figures of ``design`` beside x_R, as PNG files in ``folder``."""
    import numpy as np

    from workbench import plotting
    from workbench.output import save_figure
    from workbench.transfer import transfer_functions
    from workbench.vehicle import Design
    from workbench.whatif import seat_spectrum
    folder.mkdir(parents=True, exist_ok=True)
    designs = [Design.reference(), design]
    tf = transfer_functions(designs, np.geomspace(0.1, 50.0, 600), vehicle=vehicle, discretisation="exact")
    spectra = [seat_spectrum(d, road=road, vehicle=vehicle) for d in designs]
    return [save_figure(plotting.transmissibility_figure(tf, ["x_R", "design"]), folder / "transmissibility.png"),
            save_figure(plotting.what_if_figure(spectra[1], spectra[0]), folder / "seat_psd.png")]


def _study_estimate(study) -> str:
    """At most how many designs a study evaluates, and about how long that takes (serially)."""
    from workbench.evaluation import estimate_seconds
    from workbench.optimize import time_engine
    opt, fid = study.optimizer, study.fidelity
    designs = study.surrogate["budget"] if study.surrogate_mode == "on" else opt["population"] * opt["generations"]
    if fid["method"] == "time":
        seconds = estimate_seconds(time_engine(study), designs, fid["realizations"]) * len(study.roads)
    else:
        seconds = 1.2e-3 * designs * len(study.roads)  # the frequency-domain objectives, per design and road
    mode = study.surrogate_mode
    note = ("plus the Gaussian-process screening, about 2 s per iteration" if mode == "on" else
            "the stall criterion may stop it sooner" if mode == "off" else
            f"plain NSGA-II; {study.surrogate['budget']} with GP screening, which surrogate.enabled = 'auto' "
            "chooses if it predicts it faster")
    return f"at most {designs} designs to evaluate, about {_duration(seconds)} of simulation ({note})"


def cmd_optimize(args) -> int:
    from workbench.optimize import run_study
    from workbench.output import write_study
    from workbench.study import load_study
    study = load_study(args.study, surrogate=args.surrogate)
    out = Path(args.out) if args.out is not None else Path(study.output or Path("out") / study.name)
    if out.is_dir() or not out.exists():  # a file there is the study driver's to refuse, or move aside (--force)
        from workbench.output import writable_folder
        writable_folder(out, "--out" if args.out is not None else f"{args.study}: study.output")
    print(f"workbench: {_study_estimate(study)}", file=sys.stderr)
    pool = _pool(args)
    if args.dask:
        print(f"workbench: evaluating on Dask at {pool.address} ({pool.n_workers} workers)", file=sys.stderr)
    try:
        generations = None if args.generations is None else require_int("--generations", args.generations, 1)
        result = run_study(study, out=out, force=args.force, progress=not args.no_progress, pool=pool,
                           generations=generations)
        try:
            write_study(result, figures=not args.no_figures, warnings=list(_WARNINGS))
        except OSError as exc:
            if exc.errno != 28:
                raise
            raise OSError(28, f"the disk is full while writing the study's outputs in {out}/: every evaluation is "
                              f"kept in {out / 'archive.sqlite'} ({len(result.archive_records)} records); free some "
                              "space and run the same command again to write the outputs (nothing is recomputed)")
    except BaseException as exc:
        if not _interrupted(exc):
            raise
        print(f"workbench: interrupted; every finished evaluation is in {out / 'archive.sqlite'}. "
              f"Run the same command again to resume.", file=sys.stderr)
        return 130
    finally:
        pool.close()
    try:
        _print_study(result, study, out, args.json)
    except BaseException as exc:
        if not _interrupted(exc):
            raise
        print(f"workbench: interrupted while printing the summary; the study's outputs in {out}/ are complete",
              file=sys.stderr)
        return 130
    return 0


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


def cmd_refine(args) -> int:
    from workbench.output import load_study_output, write_refinement
    from workbench.refine import refine_front
    points = require_int("--points", args.points, 1)
    saved = load_study_output(args.out_dir)
    study, front_X, front_F = saved.study, saved.front_X, saved.front_F
    realizations = (study.designs_of_interest["realizations"] if args.realizations is None
                    else require_int("--realizations", args.realizations, 2))
    log = (lambda msg: print(f"workbench: {msg}", file=sys.stderr))
    log(f"refining {min(points, len(front_X))} front point(s) of '{study.name}' by Ipopt ...")
    refinement = refine_front(study, front_X, front_F, points=points, minimise=args.minimise,
                              realizations=realizations, seed=study.designs_of_interest["seed"], log=log)
    write_refinement(args.out_dir, refinement)
    data = refinement.to_dict()
    if args.json:
        emit_json(data)
        return 0
    print(f"Ipopt refinement of '{study.name}': minimise {args.minimise}, {realizations}-realization paired check")
    print(f"{'point':>5} {'status':<28} {'it':>4} {'time':>6}  {'F1 start→refined':>20} {'F2':>19} "
          f"{'F3':>17}  dominates")
    for p in refinement.points:
        if p.time_start:
            cells = refined_cells(p.time_start, p.time_refined)
        else:
            cells = p.explanation
        print(f"{p.index:5d} {p.status:<28} {p.iterations:4d} {p.solve_time:5.2f}s  {cells}  "
              f"{'' if p.dominates_start is None else ('yes' if p.dominates_start else 'no')}")
    checked = [p for p in refinement.points if p.meets_constraints is not None]
    if checked:
        print(f"{sum(p.meets_constraints for p in checked)} of {len(checked)} refined designs meet the study's "
              f"constraints in the time domain (Ipopt does not see them)")
    print(f"{100 * data['dominating_fraction']:.0f} % of the refined points dominate their start; "
          f"written: refined.csv, refined.json, refined.png and a section of report.md in {args.out_dir}")
    return 0


def cmd_reference(args) -> int:
    from workbench.paper import NOT_REPRODUCED
    from workbench.reproduce import reproduce
    realizations = require_int("--realizations", args.realizations, 1)
    seed = require_int("--seed", args.seed, 0)
    print(f"workbench: reproducing Tables 8-11 with {realizations} realization(s) ...", file=sys.stderr)
    rep = reproduce(realizations=realizations, seed=seed, initial=args.initial, load_factor=args.load_factor)
    if args.json:
        emit_json(rep.to_dict())
        return 0
    print("Paper (Fossati et al. 2019) beside the workbench, reference design x_R")
    print(f"{realizations} realization(s), seed {seed}, initial state {args.initial}, b_r = 0.5 m "
          "(Table 5 prints 0.25 m; only 0.5 m reproduces Tables 10-11)")
    titles = {"10": "Table 10: natural frequencies", "8": "Table 8: RMS values over realizations",
              "9": "Table 9: objectives"}
    for table in ("10", "8", "9"):
        print()
        print(titles[table])
        print(f"  {'quantity':<34} {'paper':>12} {'workbench':>12} {'diff':>9}")
        for r in rep.table(table):
            mark = " *" if r.within is None else ("" if r.within else " !")
            print(f"  {r.quantity:<34} {r.paper:12.5g} {r.workbench:12.5g} {100 * r.relative_difference:8.2f}%{mark}")
    print()
    print("Table 11: mode shapes, largest |workbench - paper| per mode after sign alignment")
    print("  " + "  ".join(f"mode {j + 1}: {e:.1e}" for j, e in enumerate(rep.mode_shape_max_abs_error)))
    print()
    print("! outside its tolerance: the wheel-acceleration variances, from the aliasing of the paper's grid "
          "(docs/paper.md); the absolute-convention F2 variance: the paper's F2 variance is the signed convention's")
    print("* does not reproduce:")
    for key in ("F1", "F2"):
        print(f"  {key}: {NOT_REPRODUCED[key]}")
    print("  Starting from rest (--initial rest) adds a start-up transient: see docs/method.md, 'Time integration'.")
    return 0


def cmd_archive(args) -> int:
    from workbench.archive import check, salvage
    if args.action == "check":
        report = check(args.out_dir)
        ok = report["sqlite"] == "ok" and not report["damaged"]
        if args.json:
            emit_json({**report, "ok": ok})
        else:
            print(f"{report['archive']}: SQLite {report['sqlite']}; {report['intact']} of {report['records']} readable "
                  f"records intact" + (f"; damaged records {report['damaged']}" if report["damaged"] else ""))
            if not ok:
                print(f"run 'workbench archive salvage {args.out_dir}' to keep the intact records and resume")
        return 0 if ok else 2
    kept = salvage(args.out_dir)
    if args.json:
        emit_json(kept)
    else:
        print(f"kept {kept['kept']} intact records in {kept['archive']} ({kept['lost']} readable but damaged "
              f"left behind); the damaged file is {kept['damaged_file']}. Run the same 'workbench optimize' "
              "command to resume.")
    return 0


def cmd_report(args) -> int:
    from workbench.output import write_html_report
    folder = Path(args.out_dir)
    if args.html:
        print(f"written: {write_html_report(folder)}")
        return 0
    if not (folder / "report.md").is_file():
        raise InputError("STUDY_OUT_DIR", str(folder), "a finished study's folder, with its report.md")
    print((folder / "report.md").read_text(encoding="utf-8"), end="")
    return 0


def cmd_road(args) -> int:
    from workbench.iri import summarize_road
    from workbench.road import Road
    args.duration = args.dt = None
    args.road_velocity = "analytic"
    given = _road(args)
    road = Road.at_speed(given.road_class, given.speed, base=given)
    length = require_positive("--length", args.length)
    if length > 100_000:
        raise InputError("--length", length, "at most 100000 m")
    summary = summarize_road(road, seed=require_int("--seed", args.seed, 0), length=length)
    out = summary.to_dict()
    if args.json:
        emit_json(out)
        return 0
    lo, hi = out["class_limits_m3"]
    n_lo, n_hi = out["spatial_band_cycles_per_m"]
    print(f"ISO 8608 road {road.label}, waviness w = {road.waviness:g}")
    upper = "" if hi is None else f" to {1e6 * hi:g}e-6"
    print(f"class {road.road_class} limits: G_d(n0) from {1e6 * lo:g}e-6{upper} m³ "
          f"(n0 = 0.1 cycles/m); this road: {1e6 * summary.roughness:.4g}e-6 m³")
    print(f"band {n_lo:.4g}-{n_hi:.4g} cycles/m (wavelengths {1 / n_hi:.3g}-{1 / n_lo:.3g} m)")
    print(f"RMS elevation {1000 * summary.rms_elevation:.2f} mm, RMS slope {1000 * summary.rms_slope:.2f} mm/m")
    print(f"IRI {summary.iri:.3f} m/km (closed form, Golden Car at 80 km/h); {summary.iri_simulated:.3f} m/km "
          f"simulated over {length:g} m of a generated profile (seed {args.seed})")
    return 0


def _design_argument(text: str):
    from workbench.vehicle import DESIGN_NAMES, Design
    if text.strip() == "x_R":
        return Design.reference()
    return Design.from_mapping(parse_assignments(text, option="DESIGN", prefix="design", names=DESIGN_NAMES,
                                                 example="k_seat=12000,c_front=3000", kind="design variable"))


def cmd_compare_designs(args) -> int:
    from workbench.evaluation import evaluate
    from workbench.frequency import frequency_evaluate
    designs = [_design_argument(t) for t in args.designs]
    if len(designs) < 2:
        raise InputError("DESIGN", args.designs, "two or more designs to compare")
    vehicle, road = _vehicle(args), _road(args)
    if args.method == "time":
        realizations = require_int("--realizations", args.realizations, 1)
        seed = require_int("--seed", args.seed, 0)
        result = evaluate(designs, road=road, vehicle=vehicle, realizations=realizations, seed=seed,
                          initial=args.initial)
    else:
        result = frequency_evaluate(designs, road=road, vehicle=vehicle)
    rows = [result.to_dict(i) for i in range(len(designs))]
    if args.json:
        emit_json({"designs": rows, "vehicle": vehicle.record(), "road": road.to_dict(), "method": args.method})
        return 0
    what = (f"{args.method} domain" + (f", {rows[0]['realizations']} realizations (seed {rows[0]['seed']}, the same "
                                       "roads for every design)" if args.method == "time" else ""))
    print(f"{len(designs)} designs on road {road.label} at {road.speed:g} m/s, {what}; vehicle: {vehicle.describe()}")
    width = 11
    print(f"{'':<14}" + "".join(f"{'design ' + str(i + 1):>{width}}" for i in range(len(rows))))
    from workbench.vehicle import DESIGN_NAMES
    for n in DESIGN_NAMES:
        print(f"{n:<14}" + "".join(f"{r['design'][n]:>{width}.6g}" for r in rows))
    for n, label, fmt in (("F1", "F1 (m/s²)", ".4f"), ("F2", "F2", ".5f"), ("F3", "F3 (mm)", ".2f")):
        print(f"{label:<14}" + "".join(f"{r['objectives'][n]['mean']:>{width}{fmt}}" for r in rows))
    return 0


def cmd_sensitivity(args) -> int:
    from workbench.sensitivity import check_samples, sensitivity
    from workbench.study import load_study
    samples, seed = check_samples(args.samples), require_int("--seed", args.seed, 0)
    study = load_study(args.study)
    if args.plot is not None:
        from workbench.output import writable_folder
        writable_folder(args.plot, "--plot")  # before the work, not after it
    n = samples * (study.space.n_var + 2)
    print(f"workbench: {n} {args.method} evaluations of {study.name} for the Sobol indices ...", file=sys.stderr)
    result = sensitivity(study, samples=samples, method=args.method, seed=seed, surrogate=args.surrogate)
    out = result.to_dict()
    if args.plot is not None:
        from workbench import plotting
        from workbench.output import save_figure
        out["figure"] = str(save_figure(plotting.sensitivity_figure(result), Path(args.plot) / "sensitivity.png"))
    if args.json:
        emit_json(out)
        return 0
    print(f"Sobol indices of {study.name} ({args.method}, N = {samples}: {result.evaluations} evaluations in "
          f"{result.seconds['evaluation']:.1f} s)" + (f" over {len(result.conditions)} conditions"
                                                     if result.conditions else ""))
    print("first order S1 / total ST (± 95 % half-width)")
    print(f"{'input':<14} " + " ".join(f"{o:>22}" for o in result.outputs))
    for i, name in enumerate(result.inputs):
        print(f"{name:<14} " + " ".join(
            f"{result.S1[j, i]:6.3f}±{result.S1_conf[j, i]:.3f}/{result.ST[j, i]:5.3f}±{result.ST_conf[j, i]:.3f}"
            .rjust(22) for j in range(len(result.outputs))))
    if "figure" in out:
        print(f"figure: {out['figure']}")
    return 0


def cmd_sweep(args) -> int:
    from workbench.vehicle import DESIGN_NAMES
    from workbench.whatif import sweep_parameter
    import numpy as np
    if args.parameter not in DESIGN_NAMES:
        raise InputError("PARAM", args.parameter, one_of(DESIGN_NAMES, args.parameter))
    start, stop = (require_positive(o, v) for o, v in (("--from", args.start), ("--to", args.stop)))
    n = require_int("--n", args.n, 2)
    if n > 1000:
        raise InputError("--n", n, "at most 1000 values")
    design, vehicle, road = _design(args), _vehicle(args), _road(args)
    values = np.linspace(start, stop, n)
    kwargs = {}
    if args.method == "time":
        kwargs = {"realizations": require_int("--realizations", args.realizations, 1),
                  "seed": require_int("--seed", args.seed, 0)}
    F = sweep_parameter(design, args.parameter, values, road=road, vehicle=vehicle, method=args.method, **kwargs)
    if args.json:
        emit_json({"parameter": args.parameter, "values": values.tolist(), "method": args.method,
                   "design": design.to_dict(), "vehicle": vehicle.record(), "road": road.to_dict(), **kwargs,
                   "objectives": {k: F[:, j].tolist() for j, k in enumerate(("F1", "F2", "F3"))}})
        return 0
    print(f"{args.parameter} swept from {start:g} to {stop:g} ({n} values), {args.method} domain, road {road.label} "
          f"at {road.speed:g} m/s; the other variables of {_design_text(design)}; vehicle: {vehicle.describe()}")
    print(f"{args.parameter:>12} {'F1 (m/s²)':>10} {'F2':>9} {'F3 (mm)':>9}")
    for v, f in zip(values, F):
        print(f"{v:12.6g} {f[0]:10.4f} {f[1]:9.5f} {f[2]:9.2f}")
    return 0


def cmd_warmup(args) -> int:
    from workbench.evaluation import warm_up
    print("workbench: running every compiled kernel once (a first use in an installation compiles them: about "
          "30 s; later runs load them from numba's cache) ...", file=sys.stderr)
    seconds = warm_up()
    if args.json:
        emit_json({"seconds": seconds})
        return 0
    for name, t in seconds.items():
        print(f"{name}: {t:.1f} s")
    return 0


COMMANDS = {"modal": cmd_modal, "evaluate": cmd_evaluate, "compare": cmd_compare, "optimize": cmd_optimize,
            "refine": cmd_refine, "archive": cmd_archive, "reference": cmd_reference, "road": cmd_road,
            "warmup": cmd_warmup, "compare-designs": cmd_compare_designs, "sweep": cmd_sweep,
            "sensitivity": cmd_sensitivity, "report": cmd_report}


def run() -> None:
    """Console-script entry point: :func:`main`, then exit with its status.

    Once the command has returned, its results are complete (or its interruption handled), so
    a Ctrl-C during interpreter shutdown must not turn the exit into a crash: SIGINT is
    ignored from then on. (Not in :func:`main`, which tests call in-process.)
    """
    sys.unraisablehook = _quiet_after_interrupt
    try:
        code = main()
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except KeyboardInterrupt:  # in main's last bytecodes, after the command had returned
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print("workbench: interrupted after the command had finished; its outputs are complete", file=sys.stderr)
        code = 130
    if code == 130 or _SIGINTS:  # interrupted: 130, or 143 and 129 for SIGTERM and SIGHUP
        _exit_without_finalizers(code)
    sys.exit(code)


def _quiet_after_interrupt(unraisable) -> None:
    """The console script's hook for errors in finalizers: none is printed once a Ctrl-C has reached
    the command. An interrupt can leave a library's object half closed (llvmlite's ``ObjectRef``,
    between freeing its LLVM object and marking it closed); the garbage collector, finalizing it
    while the command cleans up, then raised an AttributeError in ``detach`` below the resume
    message. ``WORKBENCH_DEBUG=1`` prints them all."""
    if (_SIGINTS or issubclass(unraisable.exc_type, KeyboardInterrupt)) and not os.environ.get("WORKBENCH_DEBUG"):
        return
    sys.__unraisablehook__(unraisable)


def _exit_without_finalizers(code: int) -> None:
    """Leave after a Ctrl-C without finalizing the libraries' objects.

    A KeyboardInterrupt lands between any two bytecodes, so it can leave a library's object half
    closed: llvmlite's ``ObjectRef.close`` interrupted after freeing its LLVM object but before
    marking it closed frees it again when the interpreter finalizes it at exit (seen as a
    traceback after the resume message, and a double free). The command's outputs are complete by
    now (archive committed and unlocked, files written), so the process flushes its streams, runs
    the ``atexit`` callbacks (the CasADi JIT's temporary folder is removed there) and exits.
    """
    import atexit
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more reaches it anyway
            pass
    atexit._run_exitfuncs()
    os._exit(code)


_SIGINTS: list[int] = []  # one entry per Ctrl-C that reached the running command


_REDELIVER_AFTER_S = 0.02  # long enough for the finalizer that dropped the Ctrl-C to have returned


def _on_sigint(signum, frame):
    _SIGINTS.append(signum)
    raise KeyboardInterrupt


#: The signals that stop a command as a Ctrl-C does (the same resume message), with their exit status
#: 128 + signal number: SIGINT 130, SIGTERM 143, SIGHUP 129.
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))


def _exit_status(code: int) -> int:
    """130 for an interrupted command becomes 128 + the number of the signal that stopped it."""
    stops = [s for s in _SIGINTS if s in STOP_SIGNALS]
    return 128 + int(stops[0]) if code == 130 and stops else code


def _on_unraisable(unraisable) -> None:
    """Deliver again a Ctrl-C that Python dropped because it arrived inside a finalizer.

    A KeyboardInterrupt raised in a ``__del__``, a weakref callback or a garbage-collector
    callback cannot propagate: Python prints it as "Exception ignored in ..." and the command
    runs on (llvmlite's ``ObjectRef.__del__`` during a numba compile is such a window). Here it
    is sent again from a helper thread a moment later, when the main thread runs ordinary code
    once more; should it land in a finalizer again, this repeats. Other unraisable errors go to
    the hook that was there before.
    """
    if issubclass(unraisable.exc_type, KeyboardInterrupt):
        timer = threading.Timer(_REDELIVER_AFTER_S, _redeliver)
        timer.daemon = True
        timer.start()
        return
    _PREVIOUS_UNRAISABLEHOOK[-1](unraisable)


def _redeliver() -> None:
    if _PREVIOUS_UNRAISABLEHOOK:  # the command still runs (its handler may be numba's import guard)
        import _thread
        _thread.interrupt_main(signal.SIGINT)


_PREVIOUS_UNRAISABLEHOOK: list = []  # the hook main replaced, while a command runs


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is the command's answer to a Ctrl-C.

    Not only a KeyboardInterrupt: one raised inside a library call may come out as that
    library's own error (CasADi's typemaps turn it into a TypeError and drop it; numba's import
    into an ImportError), so any error after a Ctrl-C reached the command counts as the interruption.
    """
    if _SIGINTS:
        return True
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


#: The library's names of parameters that the command line takes as options, as the user typed them.
CLI_NAMES = {"exposure_hours": "--exposure", "dt": "--dt", "road.dt": "--dt", "road.speed": "--speed",
             "road.duration": "--duration", "signal length": "--duration (the record, in samples)",
             "road.roughness": "--iri", "realizations": "--realizations", "seed": "--seed",
             "stroke_mode": "--stroke", "load_factor": "--load-factor", "engine": "--engine",
             "contact_threshold": "--contact-threshold"}


def _refuse_empty_values(parser: argparse.ArgumentParser, args) -> None:
    """An option given an empty value is an error (never silently its default), named as typed."""
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    names = {a.dest: (a.option_strings[0] if a.option_strings else a.metavar or a.dest)
             for a in commands[args.command]._actions}
    for dest, value in vars(args).items():
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, str) and not item.strip():
                raise InputError(names.get(dest, dest), item, "a non-empty value")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous_format = warnings.formatwarning
    warnings.formatwarning = _format_warning
    _WARNINGS.clear()
    _PREVIOUS_SHOWWARNING.append(warnings.showwarning)
    warnings.showwarning = _show_warning
    previous_handler = None
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        previous_handler = signal.signal(signal.SIGINT, _on_sigint)  # Python's own handler, counting
        previous_stops = {s: signal.signal(s, _on_sigint) for s in STOP_SIGNALS
                          if signal.getsignal(s) in (signal.SIG_DFL, None)}
        _PREVIOUS_UNRAISABLEHOOK.append(sys.unraisablehook)
        sys.unraisablehook = _on_unraisable
    _SIGINTS.clear()
    try:
        _refuse_empty_values(parser, args)
        return _exit_status(COMMANDS[args.command](args))
    except InputError as exc:
        name = CLI_NAMES.get(exc.parameter)
        text = str(exc) if name is None else str(InputError(name, exc.value, exc.accepted))
        print(f"workbench: error: {text}", file=sys.stderr)
        return 2
    except NumericalError as exc:
        print(f"workbench: numerical error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("workbench: interrupted", file=sys.stderr)
        return _exit_status(130)
    except Exception as exc:  # noqa: BLE001 - no traceback for CLI users
        if _interrupted(exc):  # a library that re-raised a Ctrl-C as its own error
            print("workbench: interrupted", file=sys.stderr)
            return _exit_status(130)
        if isinstance(exc, OSError) and exc.errno == 28:  # ENOSPC: the disk is full (archive or outputs)
            text = exc.strerror or str(exc)
            print(f"workbench: {text}" + ("" if "free some space" in text else
                                          "; free some space and run the same command again"), file=sys.stderr)
            return 4
        if os.environ.get("WORKBENCH_DEBUG"):
            raise
        print(f"workbench: internal error: {type(exc).__name__}: {exc} (set WORKBENCH_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 1
    finally:
        warnings.formatwarning = previous_format
        warnings.showwarning = _PREVIOUS_SHOWWARNING.pop()
        if previous_handler is not None:
            signal.signal(signal.SIGINT, previous_handler)
            for s, handler in previous_stops.items():
                signal.signal(s, handler)
            sys.unraisablehook = _PREVIOUS_UNRAISABLEHOOK.pop()
