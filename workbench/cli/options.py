"""The options the commands share, and their parsing into the library's inputs (designs, vehicles, roads,
executors); each bad value is an :class:`~workbench.errors.InputError` naming the option as typed.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from workbench.defaults import (
    ENGINE, ENGINES, INITIAL, LOAD_FACTOR_MODES, REALIZATIONS, ROAD_VELOCITIES, SEED, STROKE_MODES,
)
from workbench.settings import Conventions, TimeFidelity
from workbench.newmark import INITIAL_STATES
from workbench.errors import InputError, one_of, require_positive


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        self.exit(2, f"workbench: error: {message} (see '{self.prog} --help')\n")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.2g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


#: Work estimated at more than this (s) is announced before it starts; at more than LONG_WORK_CONFIRM it
#: starts only with --yes.
LONG_WORK_NOTICE, LONG_WORK_CONFIRM = 600.0, 3600.0


def _add_yes_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--yes", action="store_true", help="start work estimated at more than an hour (without it, "
                                                      "such work is refused with its estimate)")


def _long_work(args, seconds: float, what: str, option: str, value) -> None:
    """Announce work estimated at over 10 minutes, and refuse work over an hour without ``--yes``, naming the
    option that sized it (``option`` = ``value``) and the estimate."""
    import sys
    if seconds <= LONG_WORK_NOTICE:
        return
    if seconds > LONG_WORK_CONFIRM and not getattr(args, "yes", False):
        raise InputError(option, value, f"work of at most an hour, or --yes to start it: {what}, about "
                                        f"{_duration(seconds)} on one core by the workbench's measured rates")
    print(f"workbench: long work ahead: {what}, about {_duration(seconds)} on one core (measured rates; "
          "progress below)", file=sys.stderr)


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


def _point(args) -> tuple[dict, dict]:
    """``--point``, a design point as the workbench prints it (summary.json's and refined.json's
    ``design``, or ``NAME=VALUE,...``): its design variables and the vehicle fields a study searches,
    apart."""
    import json

    from workbench.space import VARIABLE_FIELDS
    from workbench.vehicle import DESIGN_NAMES
    text = getattr(args, "point", None)
    if text is None:
        return {}, {}
    names = DESIGN_NAMES + VARIABLE_FIELDS
    if text.strip().startswith("{"):
        try:
            values = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError("--point", text, f"a JSON object of numbers by name ({exc.msg})") from None
        if not isinstance(values, dict):
            raise InputError("--point", text, "a JSON object of numbers by name")
        for name, value in values.items():
            if name not in names:
                raise InputError("design point", name, one_of(names, name))
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"--point {name}", value, "a number")
        values = {k: float(v) for k, v in values.items()}
    else:
        values = parse_assignments(text, option="--point", prefix="point", names=names,
                                   example="k_seat=12000,damper_ratio=2.5", kind="design point")
    return ({k: v for k, v in values.items() if k in DESIGN_NAMES},
            {k: v for k, v in values.items() if k not in DESIGN_NAMES})


def _design(args):
    """The design of ``--design`` (repeatable: the options merge in order, each name given once) and
    of ``--point``'s design variables."""
    from workbench.vehicle import DESIGN_NAMES, Design
    point = _point(args)[0]
    if args.design is None and not point:
        return Design.reference()
    given = {} if args.design is None else parse_assignments(
        ",".join(args.design), option="--design", prefix="design", names=DESIGN_NAMES,
        example="k_seat=12000,c_front=3000", kind="design variable")
    return Design.from_mapping({**given, **point})  # the point last: it is the design as printed


def _vehicle(args, base=None):
    """The vehicle of ``--vehicle-file`` or ``base`` (default the paper's car), with ``--vehicle``'s fields on top and
    the ``--payload`` masses."""
    from workbench.curves import CURVE_FIELDS
    from workbench.statics import Payload
    from workbench.vehicle import ALL_VEHICLE_FIELDS, OVERALL_FIELDS, Vehicle
    vehicle = base or Vehicle()
    if getattr(args, "vehicle_file", None) is not None:
        from workbench.vehiclefile import load_vehicle_file
        if base is not None:
            raise InputError("--vehicle-file", args.vehicle_file, "no vehicle file with --conditions (the conditions "
                             "file's [vehicle] is the car: give it 'file = ...' there)")
        vehicle = load_vehicle_file(args.vehicle_file)
    point = _point(args)[1]
    if args.vehicle is not None or point:
        values = {} if args.vehicle is None else parse_assignments(
            ",".join(args.vehicle), option="--vehicle", prefix="vehicle", names=ALL_VEHICLE_FIELDS + OVERALL_FIELDS,
            example="b_r=0.25", kind="vehicle parameter", strings=("tyre_contact", *CURVE_FIELDS))
        values = {**values, **point}  # the point's searched fields over the car of --vehicle
        overall = {k: values.pop(k) for k in OVERALL_FIELDS if k in values}
        vehicle = Vehicle.from_overall(base=vehicle, **overall, **values)
    payloads = [Payload.parse(text) for text in (getattr(args, "payload", None) or [])]
    return vehicle.with_payload(*payloads) if payloads else vehicle


def _checked(designs, vehicle, labels=None) -> None:
    """Flag (warnings, listed in the JSON) designs outside the paper's box, a vehicle outside a passenger
    car's range, and designs that rest on a stop or sag implausibly on it."""
    from workbench.model import warn_implausible
    from workbench.vehicle import Design
    for design in [designs] if isinstance(designs, Design) else designs:
        design.warn_if_out_of_bounds()
    warn_implausible(designs, vehicle, labels)


def _road(args):
    from workbench.road import Road
    kwargs = {"speed": require_positive("--speed", args.speed)}
    if args.duration is not None:
        kwargs["duration"] = require_positive("--duration", args.duration)
    if args.dt is not None:
        kwargs["dt"] = require_positive("--dt", args.dt)
    kwargs["velocity"] = args.road_velocity
    if getattr(args, "flat", False) and not getattr(args, "event", None):
        raise InputError("--flat", "(without --event)", "--flat with one or more --event (a flat road alone "
                         "excites nothing)")
    if getattr(args, "event", None) or getattr(args, "flat", False):
        from workbench.road import parse_event
        kwargs["events"] = tuple(parse_event(text) for text in (args.event or []))
        kwargs["random"] = not args.flat
    if getattr(args, "iri", None) is not None:  # its rules are Road.from_iri's, named by the option
        return Road.from_iri(args.iri, road_class=args.road_class, **kwargs)
    return Road(road_class="C" if args.road_class is None else args.road_class, **kwargs)  # checked by Road


def _add_vehicle_file_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--vehicle-file", default=None, metavar="CAR.toml",
                   help="the car from a vehicle file (a [vehicle] table of every field, SI units, e.g. "
                        "studies/vehicles/reference.toml); --vehicle and --payload apply on top")


def _add_design_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="NAME=VALUE,...", action="append", default=None,
                   help="override entries of the reference design x_R, e.g. k_seat=12000,c_front=3000 (SI units); "
                        "repeatable, merged in order (each name once)")
    p.add_argument("--vehicle", metavar="NAME=VALUE,...", action="append", default=None,
                   help="override vehicle parameters, e.g. b_r=0.25 (SI units; see workbench.Vehicle); repeatable, "
                        "merged in order (each name once)")
    _add_vehicle_file_option(p)
    p.add_argument("--point", metavar="DESIGN", default=None,
                   help="a design point as the workbench prints it: the 'design' object of summary.json, "
                        "refined.json or a front explorer, as JSON ('{\"k_seat\": 12000, \"damper_ratio\": 2.5}') or "
                        "NAME=VALUE,...; applied last, its design variables over x_R and --design, its vehicle fields over "
                        "--vehicle")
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
    p.add_argument("--road-velocity", choices=ROAD_VELOCITIES, default="analytic",
                   help="road velocity at the tyre dampers: exact derivative (default) or finite differences")
    p.add_argument("--event", action="append", default=None, metavar="KIND:NAME=VALUE,...",
                   help="a road event on top of the random road, repeatable (time domain): bump:height,length; "
                        "hump:height,length[,ramp]; pothole:depth,length[,ramp]; cleat:height,length[,ramp]; each "
                        "with at= (m along the road) and track=both|right|left, e.g. hump:height=0.075,length=3.7,at=20")
    p.add_argument("--flat", action="store_true", help="no random road under the events: the events alone")


def _add_conventions_options(p: argparse.ArgumentParser, *, stroke: bool = True, exposure: bool = False) -> None:
    """The options of :class:`workbench.settings.Conventions` a command reads (:func:`_conventions`)."""
    p.add_argument("--load-factor", choices=LOAD_FACTOR_MODES, default="signed",
                   help="F2 convention: Eq. 25 as printed (default) or the mean of |F_di/G_i| (docs/method.md)")
    if stroke:
        p.add_argument("--stroke", choices=STROKE_MODES, default="signed",
                       help="F3 convention: the paper's signed maximum (default) or the absolute stroke")
    if exposure:
        p.add_argument("--exposure", type=float, default=8.0, metavar="HOURS",
                       help="time method: daily exposure of the ISO 2631-1 / 2002/44/EC health guidance (default 8 h)")


def _conventions(args) -> Conventions:
    """The command's :class:`~workbench.settings.Conventions` (the defaults for the options it has not)."""
    given = {"stroke": getattr(args, "stroke", None), "load_factor": getattr(args, "load_factor", None),
             "exposure_hours": getattr(args, "exposure", None)}
    return Conventions(**{k: v for k, v in given.items() if v is not None})


def _time_fidelity(args) -> TimeFidelity:
    """The command's :class:`~workbench.settings.TimeFidelity` from --realizations, --seed, --initial and
    --engine (the defaults for those not given): TimeFidelity checks them, its errors named by the options."""
    realizations, seed = getattr(args, "realizations", None), getattr(args, "seed", None)
    return TimeFidelity(realizations=REALIZATIONS if realizations is None else realizations,
                        seed=SEED if seed is None else seed, initial=getattr(args, "initial", None) or INITIAL,
                        engine=getattr(args, "engine", None) or ENGINE)


def _add_statistics_options(p: argparse.ArgumentParser, realizations: int = REALIZATIONS, seed: int = SEED, *,
                            unset: bool = False) -> None:
    """``unset``: the options default to None, so that a command can tell which were given."""
    p.add_argument("--realizations", default=None if unset else str(realizations), metavar="R",
                   help=f"independent road realizations (default {realizations})")
    p.add_argument("--seed", default=None if unset else str(seed), metavar="S",
                   help=f"random seed, integer >= 0 (default {seed})")
    p.add_argument("--initial", choices=INITIAL_STATES, default=None if unset else INITIAL,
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
    p.add_argument("--engine", choices=ENGINES,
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


def _with_contact_threshold(args, result):
    """The result with the command's contact-probability threshold (checked against the thresholds counted)."""
    import dataclasses
    from workbench.objectives import contact_threshold_index
    contact_threshold_index(args.contact_threshold)
    return dataclasses.replace(result, contact_threshold=float(args.contact_threshold))


def _design_argument(text: str):
    from workbench.vehicle import DESIGN_NAMES, Design
    if text.strip() == "x_R":
        return Design.reference()
    return Design.from_mapping(parse_assignments(text, option="DESIGN", prefix="design", names=DESIGN_NAMES,
                                                 example="k_seat=12000,c_front=3000", kind="design variable"))
