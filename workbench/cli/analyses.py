"""The analysis commands, each its parser and its body: ``modal``, ``evaluate``, ``compare``,
``compare-designs``, ``sweep``, ``road`` and ``warmup``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from workbench.cli.options import (
    _add_conventions_options, _add_dask_options, _add_design_options, _add_engine_option, _add_road_options,
    _add_statistics_options, _conventions, _design, _design_argument, _duration, _method_options, _pool, _road,
    _add_vehicle_file_option, _add_yes_option, _checked, _long_work, _time_fidelity, _vehicle, _with_contact_threshold,
)
from workbench.cli.render import (
    _design_text, _print_equivalent, _print_evaluation, _print_ride, _print_rms_table, _with_range_notes,
    emit_json,
)
from workbench.defaults import METHODS, SEED, WHATIF_REALIZATIONS
from workbench.settings import Execution, FrequencyFidelity
from workbench.newmark import DISCRETISATIONS
from workbench.errors import InputError, one_of, require_int, require_positive


def add_evaluate_parser(sub) -> None:
    """The ``evaluate`` command's options."""
    p = sub.add_parser("evaluate", help="objectives F1, F2, F3 and RMS statistics of one design")
    _add_design_options(p)
    _add_road_options(p)
    _add_statistics_options(p, unset=True)
    _add_conventions_options(p, exposure=True)
    p.add_argument("--method", choices=METHODS, default="time",
                   help="time: Newmark over road realizations (default); frequency: stationary PSD estimate")
    p.add_argument("--discretisation", choices=DISCRETISATIONS, default=None,
                   help="frequency method: response of the Newmark recurrence at dt (default) or the continuous model")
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
                   help="time method: drive a measured profile from rest instead of a random road: a CSV of "
                        "distance m, elevation m (one line under both tracks), or of distance, left, right m")
    p.add_argument("--rig", default=None, metavar="FILE.csv",
                   help="time method: replay a four-post rig drive file from rest instead of a road: a CSV of time s "
                        "and the FR, FL, RL, RR displacements m (its own samples when on the --dt grid, else linearly "
                        "interpolated; velocities by second-order differences); e.g. from 'workbench road --rig-out'")
    _add_engine_option(p, unset=True)
    add_controller_option(p)
    _add_dask_options(p, "time method: run the realization batches on a dask.distributed cluster (same numbers "
                         "as serial): ")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar on stderr (shown for work estimated above a second)")
    _add_yes_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def add_controller_option(p) -> None:
    p.add_argument("--controller", default=None, metavar="LAW[:KEY=VALUE,...]",
                   help="a controlled suspension: skyhook, on-off, groundhook, hybrid, add (semi-active dampers: "
                        "c_min, c_max, c_min_front, c_min_rear, c_max_front, c_max_rear N s/m, tau s, and the "
                        "law's c_sky, c_ground N s/m, alpha) or lqr (active: tyre, stroke, force, f_max N, "
                        "road_wavenumber cycles/m), e.g. skyhook:c_sky=3000,c_max=4000")


def _controller(args):
    """The ``--controller`` of the command line, or None (the passive car)."""
    from workbench.control import parse_controller
    return None if getattr(args, "controller", None) is None else parse_controller(args.controller)


def add_parsers(sub) -> None:
    """The analyses' commands: modal, compare, compare-designs, sweep, road, warmup (and evaluate)."""
    add_evaluate_parser(sub)
    p = sub.add_parser("modal", help="natural frequencies and mass-normalised mode shapes, flat-ride figures")
    _add_design_options(p)
    p.add_argument("--speed", default="20", metavar="M_PER_S",
                   help="speed of the wheelbase filter in the flat-ride figures, m/s (default 20)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("compare", help="time-domain mean (95%% CI) beside the frequency-domain value, per quantity")
    _add_design_options(p)
    _add_road_options(p)
    _add_statistics_options(p)
    _add_conventions_options(p)
    _add_engine_option(p)
    p.add_argument("--plot", metavar="DIR", help="also write transmissibility and seat-PSD figures (PNG) to DIR")
    _add_yes_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("compare-designs", help="two or more designs side by side on one road (common random numbers)")
    p.add_argument("designs", nargs="+", metavar="DESIGN",
                   help="'x_R' or NAME=VALUE,... overrides of x_R, e.g. k_seat=10000 k_front=12000,c_front=3000")
    p.add_argument("--vehicle", metavar="NAME=VALUE,...", action="append", default=None,
                   help="override vehicle parameters (as for evaluate)")
    _add_vehicle_file_option(p)
    p.add_argument("--payload", action="append", default=None, metavar="MASS[@X,Y]", help="a payload (as for evaluate)")
    _add_road_options(p)
    _add_statistics_options(p, realizations=20)
    p.add_argument("--method", choices=METHODS, default="time", help="time (default) or frequency")
    _add_yes_option(p)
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
    _add_yes_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("road", help="an ISO 8608 road: class limits, profile statistics and its IRI")
    p.add_argument("--class", dest="road_class", default=None, metavar="A..H", help="ISO 8608 road class (default C)")
    p.add_argument("--iri", type=float, default=None, metavar="M_PER_KM",
                   help="the road by its IRI instead of a class (the G_d(n0) whose closed-form IRI this is)")
    p.add_argument("--speed", type=float, default=20.0, metavar="M_PER_S",
                   help="the speed whose harmonic grid spans the band (default 20 m/s: 0.011-2.83 cycles/m)")
    p.add_argument("--length", type=float, default=1000.0, metavar="M",
                   help="length of the generated profile whose IRI is simulated (default 1000 m)")
    p.add_argument("--seed", default=str(SEED), metavar="S", help=f"seed of the generated profile (default {SEED})")
    p.add_argument("--rig-out", default=None, metavar="FILE.csv",
                   help="also write the four wheel inputs of realization 0 of this seed as a rig drive file (time s, "
                        "FR, FL, RL, RR m; 'evaluate --rig' replays it), over --rig-duration s at --rig-dt s with "
                        "the rear wheels --wheelbase m behind")
    p.add_argument("--rig-duration", type=float, default=50.0, metavar="S",
                   help="the rig file's duration (default 50 s)")
    p.add_argument("--rig-dt", type=float, default=0.01, metavar="S", help="the rig file's time step (default 0.01 s)")
    p.add_argument("--wheelbase", type=float, default=2.6, metavar="M",
                   help="the rig file's wheelbase, the rear wheels' lag (default the paper's car, 2.6 m)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    p = sub.add_parser("warmup", help="compile (or load) every numba kernel now, instead of at their first use")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def cmd_modal(args) -> int:
    from workbench.ridesummary import modal_report
    from workbench.vehicle import DOF_LABELS, DOF_NAMES
    design, vehicle = _design(args), _vehicle(args)  # a vehicle file read once
    _checked(design, vehicle)
    report = modal_report(design, vehicle, speed=require_positive("--speed", args.speed))
    result, ride = report.modes, report.flat_ride
    if args.json:
        emit_json({"design": design.to_dict(), "vehicle": vehicle.record(), **report.to_dict()})
        return 0
    print(f"Natural frequencies and mass-normalised mode shapes of {_design_text(design)}")
    print(f"vehicle: {vehicle.describe()}")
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
    payload = vehicle.payload
    print()
    print(f"static equilibrium{' with ' + ', '.join(f'{p.mass:g} kg at ({p.x:g}, {p.y:g}) m' for p in payload) if payload else ''}: "
          f"sprung mass {static['mass']:g} kg, centre of gravity {static['cg'][0]:+.4f} m ahead, "
          f"{static['cg'][1]:+.4f} m left of the unladen one")
    print(f"{'corner':<8} {'load (N)':>10} {'deflection change (mm)':>23} {'stop preload (N)':>17}")
    for i, c in enumerate(("FR", "FL", "RL", "RR")):
        print(f"{c:<8} {static['corner_loads'][i]:10.1f} {1000 * static['deflection_change'][i]:23.2f} "
              f"{static['stop_preload'][i]:17.1f}")
    return 0


def _analysis_inputs(args):
    """Design, vehicle, road and time fidelity of an analysis command, each checked by its owner."""
    design = _design(args)
    vehicle = _vehicle(args)
    road = _road(args)
    fidelity = _time_fidelity(args)
    _checked(design, vehicle)
    return design, vehicle, road, fidelity


def _evaluate_profile(args):
    """``evaluate --profile FILE`` or ``--rig FILE``: the design from rest over a measured profile, or under a
    four-post rig's drive file (one run)."""
    from workbench.evaluation import evaluate_profile
    from workbench.profiles import profile_inputs, read_profile_csv, read_rig_csv, rig_inputs
    option, path = ("--rig", args.rig) if args.rig is not None else ("--profile", args.profile)
    if args.rig is not None and args.profile is not None:
        raise InputError("--rig", args.rig, "no --profile with it (the rig's posts replace the road)")
    given = [f"--{n.replace('_', '-')}" for n in ("realizations", "seed", "initial", "engine", "road_class", "iri",
                                                   "duration", "discretisation") if getattr(args, n) is not None]
    if args.method != "time" or args.dask or given:
        raise InputError(option, path, "no --method frequency, --dask or " + (", ".join(given) if given else
                         "road-realization options") + f" with {'a rig file' if args.rig else 'a measured profile'} "
                         "(one run from rest)")
    design, vehicle = _design(args), _vehicle(args)
    _checked(design, vehicle)
    from workbench.road import ROAD_DEFAULTS
    dt = ROAD_DEFAULTS["dt"] if args.dt is None else require_positive("--dt", args.dt)
    speed = require_positive("--speed", args.speed)
    if args.rig is not None:
        t, z = read_rig_csv(path)
        profile = rig_inputs(t, z, dt=dt)
        print(f"workbench: replaying {path} ({t[-1] - t[0]:g} s) on the posts ...", file=sys.stderr)
    else:
        x, y = read_profile_csv(path)
        profile = profile_inputs(x, y, speed=speed, dt=dt, wheelbase=vehicle.wheelbase)
        print(f"workbench: driving {path} ({x[-1] - x[0]:g} m) at {speed:g} m/s ...", file=sys.stderr)
    ev = evaluate_profile(design, profile, dt=dt, speed=speed, vehicle=vehicle, conventions=_conventions(args),
                          comfort=args.ride_bands, source=("rig " if args.rig is not None else "") + str(path))
    return design, ev


def cmd_evaluate(args) -> int:
    from workbench.objectives import contact_threshold_index
    from workbench.ride import RideBands
    contact_threshold_index(args.contact_threshold)  # before any work
    args.ride_bands = RideBands.of(args.ride_bands)
    controller = _controller(args)
    if controller is not None and (args.profile is not None or args.rig is not None or args.conditions is not None):
        raise InputError("--controller", args.controller, "no --profile, --rig or --conditions with a controller (a "
                         "controlled car runs on a random road: use 'workbench bound' for a known profile)")
    if args.profile is not None or args.rig is not None:
        design, ev = _evaluate_profile(args)
        return _print_evaluation(args, design, ev, ev.road, 1, 0)
    _method_options(args)
    if args.conditions is not None:
        return _evaluate_conditions(args)
    if args.method == "frequency":
        design, vehicle, road = _design(args), _vehicle(args), _road(args)
        _checked(design, vehicle)
        return _evaluate_frequency(args, design, vehicle, road, controller)
    design, vehicle, road, fidelity = _analysis_inputs(args)
    realizations, seed = fidelity.realizations, fidelity.seed
    from workbench.evaluation import evaluate
    from workbench.evaluation import check_size, estimate_seconds, resolve_engine
    check_size(1, realizations)
    engine = resolve_engine(args.engine, road, args.initial, vehicle, controlled=controller is not None)
    seconds = estimate_seconds(engine, 1, realizations, comfort=True)
    print(f"workbench: simulating {realizations} realization(s) of {road.n_samples} samples "
          f"(about {_duration(seconds)}) ...", file=sys.stderr)
    _long_work(args, seconds, f"{realizations} realizations", "--realizations", realizations)
    pool = _pool(args)
    if args.dask:
        print(f"workbench: evaluating on Dask at {pool.address} ({pool.n_workers} workers)", file=sys.stderr)
    from tqdm import tqdm
    bar = tqdm(total=realizations, desc="evaluate", unit="realization", file=sys.stderr,
               disable=args.no_progress or seconds < 1.0)
    try:
        ev = evaluate(design, road=road, vehicle=vehicle, fidelity=fidelity,
                      conventions=_conventions(args), comfort=args.ride_bands,
                      execution=Execution(pool=pool if args.dask else None, progress=bar.update),
                      controller=controller)
    finally:
        bar.close()
        pool.close()
    return _print_evaluation(args, design, ev, road, realizations, seed)


def _evaluate_conditions(args) -> int:
    """``evaluate --conditions FILE``: the design over a file's operating conditions."""
    from workbench.evaluation import evaluate
    from workbench.study import load_conditions
    given = [f"--{n.replace('_', '-')}" for n in ("road_class", "iri", "duration", "dt", "event") if getattr(args, n)]
    if given or args.speed != 20.0 or args.flat or args.road_velocity != "analytic":
        raise InputError("--conditions", args.conditions, "no road options (" + (", ".join(given) or "--speed")
                         + ") with --conditions: each condition has its own road")
    mission, base = load_conditions(args.conditions)
    design, vehicle = _design(args), _vehicle(args, base)
    for c in mission.conditions:
        _checked(design, c.vehicle(vehicle), [f"the design at condition '{c.name}' ({args.conditions})"])
    if args.method == "frequency":
        result = evaluate(design, vehicle=vehicle, fidelity=FrequencyFidelity(args.discretisation),
                          conventions=_conventions(args), conditions=mission, comfort=args.ride_bands or False)
    else:
        fidelity = _time_fidelity(args)
        from workbench.evaluation import estimate_seconds, resolve_engine
        seconds = sum(estimate_seconds(resolve_engine(args.engine or "auto", c.road, fidelity.initial,
                                                      c.vehicle(vehicle)), 1, fidelity.realizations, comfort=True)
                      for c in mission.conditions)
        print(f"workbench: simulating {fidelity.realizations} realization(s) at each of {len(mission.conditions)} "
              f"conditions (about {_duration(seconds)}) ...", file=sys.stderr)
        _long_work(args, seconds, f"{fidelity.realizations} realizations at {len(mission.conditions)} conditions",
                   "--realizations", fidelity.realizations)
        pool = _pool(args)
        try:
            result = evaluate(design, vehicle=vehicle, fidelity=fidelity,
                              conventions=_conventions(args), comfort=args.ride_bands, conditions=mission,
                              execution=Execution(pool=pool if args.dask else None))
        finally:
            pool.close()
    out = {**result.to_dict(), "vehicle": vehicle.record(), "conditions_file": str(args.conditions)}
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


def _evaluate_frequency(args, design, vehicle, road, controller=None) -> int:
    from workbench.comfort import comfort_reaction
    from workbench.evaluation import evaluate
    fe = evaluate(design, road=road, vehicle=vehicle, fidelity=FrequencyFidelity(args.discretisation),
                  conventions=_conventions(args), comfort=args.ride_bands or False, controller=controller)
    fe = _with_contact_threshold(args, fe)
    out = _with_range_notes(fe.to_dict(), road.speed, vehicle)
    if args.json:
        emit_json(out)
        return 0
    print(f"Frequency-domain evaluation ({args.discretisation}) of {_design_text(design)}")
    print(f"vehicle: {vehicle.describe()}")
    if controller is not None:
        print(f"controller: {controller.describe()} (the unsaturated closed loop)")
    print(f"road {road.label} at {road.speed:g} m/s, {road.n_harmonics} lines of {road.df:g} Hz; "
          f"F3 over {road.duration:g} s")
    print()
    o = out["objectives"]
    print(f"F1 comfort (m/s²)          {o['F1']['mean']:12.4f}   {comfort_reaction(o['F1']['mean'])}")
    print(f"{'F2 road holding (' + fe.conventions.convention('F2') + ')':<27}{o['F2']['mean']:12.5f}")
    print(f"F3 stroke, {fe.conventions.convention('F3')} (mm)   {o['F3']['mean']:12.3f}   (smooth variant "
          f"{o['F3_smooth']['mean']:.3f})")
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
    from workbench.compare import compare, require_interval
    design, vehicle, road, fidelity = _analysis_inputs(args)
    realizations, seed = require_interval(fidelity).realizations, fidelity.seed
    if args.plot is not None:
        from workbench.output import writable_folder
        writable_folder(args.plot, "--plot")  # before the work, not after it
    from workbench.evaluation import estimate_seconds, resolve_engine
    seconds = estimate_seconds(resolve_engine(args.engine, road, fidelity.initial, vehicle), 1, realizations)
    print(f"workbench: simulating {realizations} realization(s) (about {_duration(seconds)}) and the "
          "frequency-domain estimate ...", file=sys.stderr)
    _long_work(args, seconds, f"{realizations} realizations", "--realizations", realizations)
    from tqdm import tqdm
    with tqdm(total=realizations, desc="compare", unit="realization", file=sys.stderr, disable=seconds < 1.0) as bar:
        comp = compare(design, road=road, vehicle=vehicle, fidelity=fidelity, conventions=_conventions(args),
                       execution=Execution(progress=bar.update))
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


def _write_frequency_figures(design, folder: Path, *, road, vehicle) -> list[Path]:
    """Transmissibility and seat-PSD figures of ``design`` beside x_R, as PNG files in ``folder``."""
    from workbench.output import write_frequency_figures
    from workbench.whatif import beside_reference
    return write_frequency_figures(beside_reference(design, road=road, vehicle=vehicle), folder)


def cmd_road(args) -> int:
    from workbench.roadsummary import summarize_road
    from workbench.road import Road
    args.duration = args.dt = None
    args.road_velocity = "analytic"
    given = _road(args)
    road = Road.at_speed(given.road_class, given.speed, base=given)
    length = require_positive("--length", args.length)
    if length > 100_000:
        raise InputError("--length", length, "at most 100000 m")
    seed = require_int("--seed", args.seed, 0)
    rig = None if args.rig_out is None else _write_rig(args, road, seed)
    summary = summarize_road(road, seed=seed, length=length)
    out = {**summary.to_dict(), **({} if rig is None else {"rig_out": rig})}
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


def _write_rig(args, road, seed: int) -> dict:
    """``road --rig-out FILE``: realization 0 of ``seed`` at the four wheels, as a rig drive file."""
    import dataclasses

    from workbench.output import atomic_write, writable_folder
    from workbench.profiles import rig_csv, road_profile
    path = Path(args.rig_out)
    writable_folder(path.parent if str(path.parent) else Path("."), "--rig-out")
    rig_road = dataclasses.replace(road, duration=require_positive("--rig-duration", args.rig_duration),
                                   dt=require_positive("--rig-dt", args.rig_dt), velocity="difference")
    profile = road_profile(rig_road, wheelbase=require_positive("--wheelbase", args.wheelbase), seed=seed,
                           realizations=[0])
    atomic_write(path, rig_csv(profile))
    print(f"workbench: wrote {path}: {profile.time.size} samples of the four wheel inputs (seed {seed}, "
          f"realization 0, {rig_road.duration:g} s at {rig_road.dt:g} s)", file=sys.stderr)
    return {"file": str(path), "samples": int(profile.time.size), "seed": seed, "realization": 0,
            "duration_s": rig_road.duration, "dt_s": rig_road.dt, "wheelbase_m": float(args.wheelbase)}


def cmd_compare_designs(args) -> int:
    from workbench.evaluation import evaluate
    designs = [_design_argument(t) for t in args.designs]
    if len(designs) < 2:
        raise InputError("DESIGN", args.designs, "two or more designs to compare")
    vehicle, road = _vehicle(args), _road(args)
    _checked(designs, vehicle)
    if args.method == "time":
        from workbench.evaluation import estimate_seconds, resolve_engine
        fidelity = _time_fidelity(args)
        seconds = estimate_seconds(resolve_engine("auto", road, fidelity.initial, vehicle), len(designs),
                                   fidelity.realizations)
        _long_work(args, seconds, f"{len(designs)} designs × {fidelity.realizations} realizations", "--realizations",
                   fidelity.realizations)
        from tqdm import tqdm
        with tqdm(total=len(designs) * fidelity.realizations, desc="compare-designs", unit="realization",
                  file=sys.stderr, disable=seconds < 1.0) as bar:
            result = evaluate(designs, road=road, vehicle=vehicle, fidelity=fidelity,
                              execution=Execution(progress=bar.update))
    else:
        result = evaluate(designs, road=road, vehicle=vehicle, method="frequency")
    rows = [result.to_dict(i) for i in range(len(designs))]
    if args.json:
        emit_json({"designs": rows, "vehicle": vehicle.record(), "road": road.to_dict(), "method": args.method,
                   "units": rows[0]["units"]})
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


def cmd_sweep(args) -> int:
    from workbench.vehicle import DESIGN_NAMES
    from workbench.whatif import sweep_parameter
    import numpy as np
    if args.parameter not in DESIGN_NAMES:
        raise InputError("PARAM", args.parameter, one_of(DESIGN_NAMES, args.parameter))
    start, stop = (require_positive(o, v) for o, v in (("--from", args.start), ("--to", args.stop)))
    if start == stop:
        raise InputError("--to", stop, "a value other than --from's (a sweep spans a range; evaluate takes one value)")
    n = require_int("--n", args.n, 2)
    if n > 1000:
        raise InputError("--n", n, "at most 1000 values")
    design, vehicle, road = _design(args), _vehicle(args), _road(args)
    _checked(design, vehicle, ["the base design"])
    values = np.linspace(start, stop, n)
    kwargs, seconds = {}, 0.0
    if args.method == "time":
        from workbench.evaluation import estimate_seconds, resolve_engine
        fidelity = _time_fidelity(args)
        kwargs = {"realizations": fidelity.realizations, "seed": fidelity.seed}
        seconds = estimate_seconds(resolve_engine("auto", road, fidelity.initial, vehicle), n, fidelity.realizations)
        _long_work(args, seconds, f"{n} values × {fidelity.realizations} realizations", "--n", n)
    from tqdm import tqdm
    with tqdm(total=n * kwargs.get("realizations", 0), desc="sweep", unit="realization", file=sys.stderr,
              disable=args.method != "time" or seconds < 1.0) as bar:
        sweep = sweep_parameter(design, args.parameter, values, road=road, vehicle=vehicle, method=args.method,
                                execution=Execution(progress=bar.update), **kwargs)
    F = sweep.objectives
    if args.json:
        emit_json({**sweep.to_dict(), "vehicle": vehicle.record(), "road": road.to_dict()})
        return 0
    print(f"{args.parameter} swept from {start:g} to {stop:g} ({n} values), {args.method} domain, road {road.label} "
          f"at {road.speed:g} m/s; the other variables of {_design_text(design)}; vehicle: {vehicle.describe()}")
    print(f"{args.parameter:>12} {'F1 (m/s²)':>10} {'F2':>9} {'F3 (mm)':>9}")
    for v, f in zip(values, F):
        print(f"{v:12.6g} {f[0]:10.4f} {f[1]:9.5f} {f[2]:9.2f}")
    return 0


def cmd_warmup(args) -> int:
    from workbench.evaluation import warm_up
    print("workbench: running every compiled kernel once (a first use on this machine compiles them: about "
          "18 s; later runs load them from numba's cache) ...", file=sys.stderr)
    seconds = warm_up()
    if args.json:
        emit_json({"seconds": seconds})
        return 0
    for name, t in seconds.items():
        print(f"{name}: {t:.1f} s")
    return 0
