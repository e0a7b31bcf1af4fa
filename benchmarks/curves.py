"""Measured curves against the formulas they replace, in the compiled Newmark-Newton stepper.

Three cars on the same road, designs and seeds, in one process: the formula car (an asymmetric digressive
damper, linear bump and rebound stops, unilateral tyres), the same car with its damper and stops sampled
into curves at their knees and at zero (the same physics: ``tests/test_curves.py`` finds its objectives
equal to 1e-12), and the shipped dyno example (``studies/vehicles/dyno-example.toml``: 9-point damper
sheets, a 9-point bump stop, a 5-point rebound stop) with unilateral tyres. Reported: ms per
design-realization of each, and the ratios of the curve cars to the formula car (the cost of reading a
table: its hinges are a loop of ``TABLE_KNOTS`` in the law, and each hinge crossed is a branch of the
factor table).

    python -m benchmarks --only curves
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
R, V_K, P, C = 3.0, 0.25, 0.4, 2500.0  # the formula damper: rebound 3 × compression, digressive beyond 0.25 m/s
GAPS, STIFFNESS = (0.03, 0.04), (1e5, 8e4)


def _sampled(vehicle):
    """The formula's damper at x_R's c (2500 N s/m) and its stops, as curves through their knees and zero."""
    from workbench.curves import Curve
    from workbench.elements import suspension_law
    q = vehicle.corner_parameters()[0]
    v = np.array([-1.0, -V_K, 0.0, V_K, 1.0])
    damper = Curve("damper", v, [suspension_law(0.0, x, 0.0, C, q)[0] for x in v])
    e = np.array([0.0, 0.05, 0.1])
    bump, rebound = (Curve("stop", e, k * e) for k in STIFFNESS)
    return dict(damper_curve_front=damper, damper_curve_rear=damper, bump_curve_front=bump, bump_curve_rear=bump,
                rebound_curve_front=rebound, rebound_curve_rear=rebound)


def bench_curves() -> dict:
    from benchmarks.runner import best_time
    from workbench.evaluation import evaluate
    from workbench.road import Road
    from workbench.settings import TimeFidelity
    from workbench.vehicle import Design, Vehicle
    from workbench.vehiclefile import load_vehicle_file
    formula = Vehicle(damper_ratio=R, damper_knee_velocity=V_K, damper_knee_slope=P, bump_gap=GAPS[0],
                      bump_stiffness=STIFFNESS[0], rebound_gap=GAPS[1], rebound_stiffness=STIFFNESS[1],
                      tyre_contact="unilateral")
    tables = Vehicle(bump_gap=GAPS[0], rebound_gap=GAPS[1], tyre_contact="unilateral", **_sampled(formula))
    dyno = load_vehicle_file(ROOT / "studies" / "vehicles" / "dyno-example.toml").replace(tyre_contact="unilateral")
    road = Road(road_class="D")
    X = Design().to_array() * np.random.default_rng(0).uniform(0.8, 1.2, (16, 6))
    fidelity = TimeFidelity(seed=1, realizations=4)
    out = {}
    for name, car in (("formula", formula), ("sampled_tables", tables), ("dyno_example", dyno)):
        evaluate(X[:1], road=road, vehicle=car, fidelity=TimeFidelity(seed=1, realizations=1))  # compiled, cached
        seconds = best_time(lambda car=car: evaluate(X, road=road, vehicle=car, fidelity=fidelity), repeat=3)
        contacts = evaluate(X, road=road, vehicle=car, fidelity=fidelity).contacts
        out[f"{name}_ms_per_design_realization"] = 1e3 * seconds / 64
        out[f"{name}_newton_iterations_per_step"] = float(contacts.newton_iterations.mean())
        out[f"{name}_bump_fraction"] = float(contacts.bump_fraction.mean())
    for name in ("sampled_tables", "dyno_example"):
        out[f"{name}_over_formula"] = (out[f"{name}_ms_per_design_realization"]
                                       / out["formula_ms_per_design_realization"])
    return out
