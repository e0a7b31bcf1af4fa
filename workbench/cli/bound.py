"""The ``bound`` command: the best any controller could do on one known road, and the ladder of controllers
beside it (:func:`workbench.bound.optimal_bound`)."""

from __future__ import annotations

import sys

from workbench.cli.options import _add_design_options, _checked, _design, _vehicle
from workbench.cli.render import emit_json
from workbench.errors import InputError, require_int, require_positive


def add_parser(sub) -> None:
    p = sub.add_parser("bound", help="the best any controller could do on one known road (CasADi + Ipopt), "
                                      "beside the passive car, the semi-active laws and the LQR")
    _add_design_options(p)
    p.add_argument("--road-class", default="C", metavar="A..H", help="ISO 8608 road class (default C)")
    p.add_argument("--speed", type=float, default=20.0, metavar="M_PER_S", help="vehicle speed, m/s (default 20)")
    p.add_argument("--seed", type=int, default=1, help="the road realization's seed (default 1)")
    p.add_argument("--realization", type=int, default=0, help="its index (default 0)")
    p.add_argument("--duration", type=float, default=10.0, metavar="S", help="the window, s (default 10)")
    p.add_argument("--dt", type=float, default=None, metavar="S", help="time step, s (default the road's 0.01)")
    p.add_argument("--controller", default=None, metavar="LAW[:KEY=VALUE,...]",
                   help="the semi-active hardware (a semi-active law: its c_min, c_max, per-axle ranges and tau; "
                        "default skyhook's 500-5000 N s/m), e.g. skyhook:c_min=300,c_max=6000")
    p.add_argument("--f-max", type=float, default=3000.0, metavar="N",
                   help="the active bound's force limit and the LQR's saturation, N (default 3000)")
    p.add_argument("--mode", choices=("semi-active", "active", "both"), default="both",
                   help="which bounds to solve (default both)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def cmd_bound(args) -> int:
    from workbench.bound import MODES, optimal_bound
    from workbench.control import SemiActive, parse_controller
    from workbench.road import Road
    damper = None if args.controller is None else parse_controller(args.controller)
    if damper is not None and not isinstance(damper, SemiActive):
        raise InputError("--controller", args.controller, "a semi-active law (its damper range is the hardware)")
    duration = require_positive("--duration", args.duration)
    road = Road(road_class=args.road_class, speed=require_positive("--speed", args.speed),
                duration=max(50.0, duration), **({} if args.dt is None else {"dt": require_positive("--dt", args.dt)}))
    design, vehicle = _design(args), _vehicle(args)
    _checked(design, vehicle)
    modes = MODES if args.mode == "both" else (args.mode,)
    print(f"workbench: solving the bound{'s' if len(modes) > 1 else ''} on a {duration:g} s window "
          f"(Ipopt, about a minute each) ...", file=sys.stderr)
    result = optimal_bound(design, vehicle=vehicle, road=road, seed=require_int("--seed", args.seed, 0),
                           realization=require_int("--realization", args.realization, 0), duration=duration,
                           damper=damper, f_max=require_positive("--f-max", args.f_max), modes=modes)
    out = result.to_dict()
    if args.json:
        emit_json(out)
        return 0
    print(result.caption())
    print(f"{'entry':<20} {'F1 m/s²':>9} {'change':>8} {'F2':>8} {'F3 mm':>8}  within limits")
    F1_passive = out["ladder"][0]["F1"]
    for e in out["ladder"]:
        tuned = e.get("controller")
        print(f"{e['name']:<20} {e['F1']:9.4f} {100 * (e['F1'] / F1_passive - 1):7.1f}% {e['F2']:8.4f} "
              f"{e['F3']:8.2f}  {'yes' if e['within_limits'] else 'no'}"
              + ("" if tuned is None else "  (" + ", ".join(f"{k}={v:g}" for k, v in tuned.items()
                                                            if k in ("c_min_front", "c_max_front", "c_min_rear", "c_max_rear", "c_sky", "tyre", "stroke",
                                                                     "force")) + ")"))
    for b in out["bound"]:
        print(f"{b['mode']} bound: Ipopt {b['status']}, {b['iterations']} iterations, {b['seconds']:.1f} s")
    return 0
