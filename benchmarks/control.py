"""Controlled suspensions (issue 36): what the controllers cost in the Newton stepper, and what the bound
costs in Ipopt.

* ``<law>_ratio``: ms per design-realization of the controlled stepper (16 designs × 4 realizations, class C
  at 20 m/s, 20 s from rest) over the passive car's on the same stepper, the same batch and the same roads,
  measured in this process (engine 'nonlinear'; target 1.5). ``..._periodic_ratio``: the same on a
  periodic start, where the controlled car also steps its 5 s pre-roll. Each ratio is the median of 9 paired
  ratios, the two calls back to back in alternating order: the best of 7 of each law, one law after the
  other, moved the ratios by up to 2× between runs. ``<law>_stepper_only_ratio``: the kernel alone on the
  same inputs, the controller's arrays made beforehand; ``<law>_synthesis_ms_per_design``: making them
  (the LQR's Riccati solve, per design).
* ``bound_<mode>_s``: the wall time of one bound on a 10 s window at dt 0.01 (x_R, class C at 20 m/s,
  seed 1; target 60 s), beside ``passive_window_ms``, the passive car's simulation of the same window.

    python -m benchmarks --only control --json
"""

from __future__ import annotations

import time

import numpy as np

#: The laws measured, by name (their defaults).
LAWS = ("skyhook", "on-off", "hybrid", "add", "lqr")


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _paired(passive, controlled, repeat: int) -> tuple[float, float, float]:
    """(best passive s, best controlled s, median of the paired ratios): each repeat times the two back to
    back, in alternating order, and their ratio; the median of the ratios is what a drift of the machine's
    speed or the order of the calls moves least."""
    times, ratios = {"p": np.inf, "c": np.inf}, []
    for k in range(repeat):
        pair = {}
        for name in ("p", "c") if k % 2 == 0 else ("c", "p"):
            t0 = time.perf_counter()
            (passive if name == "p" else controlled)()
            pair[name] = time.perf_counter() - t0
            times[name] = min(times[name], pair[name])
        ratios.append(pair["c"] / pair["p"])
    return times["p"], times["c"], float(np.median(ratios))


def stepper() -> dict:
    import workbench as wb
    from workbench.compiled import prepare_batch
    from workbench.control import LAWS as CLASSES
    from workbench.controlled import control_arrays
    from workbench.nonlinear import nonlinear_evaluation, step_newton
    X = wb.Design().to_array() * np.random.default_rng(0).uniform(0.8, 1.2, (16, 6))
    road = wb.Road(road_class="C", speed=20.0, duration=20.0)
    out: dict = {}
    for initial in ("rest", "periodic"):
        def run(controller):
            return nonlinear_evaluation(X, road=road, realizations=4, initial=initial, controller=controller)
        suffix = "" if initial == "rest" else "_periodic"
        for law in LAWS:
            run(None), run(CLASSES[law]())  # compiled and warmed
            passive, controlled, ratio = _paired(lambda: run(None), lambda: run(CLASSES[law]()), 9)
            out[f"passive{suffix}_ms_per_design_realization"] = min(
                out.get(f"passive{suffix}_ms_per_design_realization", np.inf), 1e3 * passive / 64)
            out[f"{law}{suffix}_ms_per_design_realization"] = 1e3 * controlled / 64
            out[f"{law}{suffix}_ratio"] = ratio
    # the stepper alone, from rest: the kernel on the same inputs with the controller's arrays made beforehand
    _, vehicle, elements, system, _, r, rd, _, _ = prepare_batch(X, road, None, 1, 4, "rest")
    for law in ("skyhook", "lqr"):
        controls = control_arrays(CLASSES[law](), system, vehicle, road.dt, road.speed)
        synthesis = _best(lambda: control_arrays(CLASSES[law](), system, vehicle, road.dt, road.speed), 5)

        def kernel(c):
            return step_newton(system, vehicle, r, rd, road.dt, None, None, elements, records=False,
                               accelerations=True, controls=c)
        _, _, ratio = _paired(lambda: kernel(None), lambda: kernel(controls), 9)
        out[f"{law}_stepper_only_ratio"] = ratio
        out[f"{law}_synthesis_ms_per_design"] = 1e3 * synthesis / len(X)
    out["target_ratio"] = 1.5
    return out


def bound() -> dict:
    import workbench as wb
    from workbench.bound import road_window, simulate_window
    road = wb.Road(road_class="C", speed=20.0)
    window = road_window(wb.Design(), wb.Vehicle(), road, seed=1, realization=0, duration=10.0)
    passive = _best(lambda: simulate_window(window, None), 5)
    out: dict = {"passive_window_ms": 1e3 * passive, "target_s": 60.0}
    for mode in ("active", "semi-active"):
        t0 = time.perf_counter()
        result = wb.optimal_bound(road=road, seed=1, duration=10.0, modes=(mode,))
        out[f"bound_{mode}_s"] = time.perf_counter() - t0
        out[f"bound_{mode}_F1"] = result.bounds[0].F1
        out[f"bound_{mode}_iterations"] = result.bounds[0].iterations
    return out


def run() -> dict:
    return {**stepper(), **bound()}
