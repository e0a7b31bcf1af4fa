"""The nonlinear car in the time domain: asymmetric digressive dampers, bump and rebound stops and
tyres that lift off, stepped by implicit Newmark with Newton iterations (:mod:`workbench.kernels.newton`).

:func:`simulate_nonlinear` gives the records, :func:`nonlinear_evaluation` the statistics without
them, :func:`respond_nonlinear` the response to a given profile and :func:`contact_states` which
element acts when; :func:`casadi_equation_of_motion` is the same car as one CasADi function, the
reference for an independent integrator.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from workbench.comfort import ComfortMetrics
from workbench.compiled import (
    Contacts, ControlStatistics, Records, Stepped, element_rows, prepare_batch, split_linear_part, streamed_results,
)
from workbench.defaults import SEED
from workbench.errors import NumericalError
from workbench.kernels.newton import MAX_ITERATIONS, newmark_newton
from workbench.kernels.statistics import N_STATS
from workbench.objectives import Metrics, PeakMetrics
from workbench.road import Road
from workbench.statics import corner_element_parameters
from workbench.timedomain import InitialState, TimeResponse
from workbench.model import SystemMatrices, system_matrices
from workbench.elements import AXLE_STARTS
from workbench.vehicle import Design, Vehicle


def casadi_equation_of_motion(design: Design, vehicle: Vehicle):
    """The equation of motion of one design as one CasADi function ``(y, r, ṙ) -> ẏ`` (y = (z, ż), 16;
    r, ṙ the four road inputs), built from the CasADi element laws: the reference for an independent
    integrator (``scipy.integrate.solve_ivp`` in the tests and the benchmarks), with ``jacobian``
    its exact Jacobian in y."""
    import casadi as ca

    from workbench.elements import element_laws
    system = system_matrices(design, vehicle)
    C0, K0, S, k, c = (a[0] for a in split_linear_part(system, vehicle))
    M, G, q = np.diag(system.M[0]), system.static_load[0], vehicle.element_array()
    Q, P = corner_element_parameters(q[None, :], system.static_stroke)[0], system.static_stop_force[0]
    laws = element_laws()
    y, r, rd = ca.SX.sym("y", 16), ca.SX.sym("r", 4), ca.SX.sym("rd", 4)
    z, v = y[:8], y[8:]
    force = -ca.DM(C0) @ v - ca.DM(K0) @ z
    for i in range(4):
        s_i = ca.DM(S[i]).T
        force = force - s_i.T * (laws.suspension(s_i @ z, s_i @ v, float(k[i]), float(c[i]), ca.DM(Q[i]))[0] - P[i])
        force[4 + i] += laws.tyre(r[i] - z[4 + i], rd[i] - v[4 + i], vehicle.tyre_stiffness, vehicle.tyre_damping,
                                  float(G[i]), float(q[8]))[0]
    ydot = ca.vertcat(v, force / ca.DM(M))
    return ca.Function("equation_of_motion", [y, r, rd], [ydot]), \
        ca.Function("equation_of_motion_jacobian", [y, r, rd], [ca.jacobian(ydot, y)])


def step_newton(system: SystemMatrices, vehicle: Vehicle, r: np.ndarray, rd: np.ndarray, dt: float,
          z0: np.ndarray | None, v0: np.ndarray | None, elements: np.ndarray | None, *,
          records: bool, accelerations: bool, heave: bool = False, controls=None) -> Stepped:
    """Run the kernel over road inputs r, ṙ (R, 4, n) from z0, ż0 (D, R, 8; default rest); ``controls``
    the controller's arrays (cp, gain) of :func:`workbench.controlled.control_arrays` (None: passive)."""
    D, R, n = system.n_designs, r.shape[0], r.shape[-1]
    z0 = np.zeros((D, R, 8)) if z0 is None else z0
    v0 = np.zeros((D, R, 8)) if v0 is None else v0
    C0, K0, S, k, c = split_linear_part(system, vehicle)
    M = np.ascontiguousarray(np.einsum("dii->di", system.M))
    empty = np.empty((0, 0, 0, 0))
    z_out, v_out, a_out = (np.empty((D, R, 8, n)) if records else empty for _ in range(3))
    tyre, stops = (np.empty((D, R, 4, n)) if records else empty for _ in range(2))
    acc = np.empty((D, R, 4 if heave else 3, n)) if accelerations else empty
    stats, final = np.empty((D, R, N_STATS)), np.empty((D, R, 16))
    iterations = np.zeros((D, R), dtype=np.int64)
    q = element_rows(vehicle, elements, D)
    if controls is None:
        controls = (np.zeros((D, 4, 8)), np.zeros((D, 4, 20)))
    cp, gain = controls
    controlled = bool(np.any(cp[:, :, 7] != 0))
    if controlled and np.any((cp[:, :, 7] >= 1) & (cp[:, :, 7] <= 3)):  # a semi-active damper replaces the damper
        q = q.copy()
        q[:, 0], q[:, 1] = 1.0, np.inf  # its law is c(t)·v: symmetric, without a knee, and no damper curve
        q[:, list(AXLE_STARTS)] = 0.0  # each axle's block starts with its DAMPER_SCALE
    force = np.empty((D, R, 4, n)) if records and controlled else empty
    ctl = np.zeros((D, R, 3))
    fail = newmark_newton(M, C0, K0, S, k, c, np.ascontiguousarray(system.static_load), vehicle.tyre_stiffness,
                          vehicle.tyre_damping, np.ascontiguousarray(corner_element_parameters(q, system.static_stroke)),
                          np.ascontiguousarray(system.static_stop_force), q[0, 8],
                          np.ascontiguousarray(np.swapaxes(r, 1, 2)), np.ascontiguousarray(np.swapaxes(rd, 1, 2)),
                          np.ascontiguousarray(z0), np.ascontiguousarray(v0), float(dt), records, accelerations,
                          z_out, v_out, a_out, tyre, stops, acc, stats, final, iterations,
                          np.ascontiguousarray(cp, dtype=float), np.ascontiguousarray(gain, dtype=float), force, ctl)
    bad = np.flatnonzero(fail[:, 0] >= 0)
    if bad.size:
        d, rr, step = bad[0] // R, bad[0] % R, int(fail[bad[0], 0])
        raise NumericalError(f"the Newton iteration of the nonlinear Newmark step did not converge within "
                             f"{MAX_ITERATIONS} iterations at t = {step * dt:.4g} s (input {rr}) for design "
                             f"{np.array2string(system.designs[d], separator=', ')}")
    finite = np.isfinite(stats).all(axis=(1, 2)) & np.isfinite(final).all(axis=(1, 2))
    if not finite.all():  # a NaN or Inf anywhere in a record reaches its sums of squares
        raise NumericalError(f"the nonlinear Newmark simulation produced NaN or Inf for design "
                             f"{np.array2string(system.designs[int(np.argmin(finite))], separator=', ')}")
    per_step = iterations / max(1, n - 1)
    control = ControlStatistics(ctl[..., 0], ctl[..., 1] / n, ctl[..., 2] / n) if controlled else None
    return Stepped(stats, final, acc, per_step,
                   Records(z_out, v_out, a_out, tyre, stops, per_step, force if controlled else None)
                   if records else None, control)


def step_records(system: SystemMatrices, vehicle: Vehicle, r: np.ndarray, rd: np.ndarray, dt: float,
                 z0: np.ndarray | None = None, v0: np.ndarray | None = None,
                 elements: np.ndarray | None = None, controls=None) -> Records:
    """Step the designs of ``system`` over road inputs r, ṙ (R, 4, n) from z0, ż0 (D, R, 8; default rest).

    ``elements`` (D, 9): per-design element parameters (:func:`workbench.vehicle.vehicle_batch`)
    in place of ``vehicle``'s; their tyre contact is ``vehicle``'s.

    The compiled Newmark-Newton kernel on any input (a sampled road, a road event, a test signal).
    Raises :class:`NumericalError` naming the design, the input and the time of a step that does
    not converge, or of a non-finite state.
    """
    return step_newton(system, vehicle, r, rd, dt, z0, v0, elements, records=True, accelerations=False,
                       controls=controls).records


def simulate_nonlinear(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                       vehicle: Vehicle | Sequence[Vehicle] | None = None, seed: int = SEED,
                       realizations: int | Sequence[int] = 1,
                       initial: InitialState = "periodic", controller=None) -> tuple[TimeResponse, Contacts]:
    """Time histories of designs on a (possibly nonlinear) vehicle over seeded road realizations.

    ``initial='periodic'`` starts from the periodic steady state of the linear part of the vehicle
    (:meth:`Vehicle.linear_part`, :func:`periodic_start`; exact for the linear car), ``'rest'`` from
    zero. The response's ``wheel_load`` is the dynamic tyre force (for the linear car it equals
    Eqs. 26-29 by the wheel's equilibrium) and ``wheel_load_factor`` that over G_i. ``vehicle`` may be one
    per design, if they differ in their nonlinear elements only (:func:`workbench.vehicle.vehicle_batch`).
    ``controller`` (:mod:`workbench.control`, one or one per design) replaces the dampers or adds actuators;
    the response's ``corner_force`` holds their forces.
    """
    road, vehicle, elements, system, profile, r, rd, s0, period, controls = _controlled_batch(
        designs, road, vehicle, seed, realizations, initial, controller)
    n = road.n_samples
    rec = step_records(system, vehicle, r, rd, road.dt, s0[..., :8], s0[..., 8:], elements, controls)
    return _response(system, vehicle, rec, profile.time[:n], profile.realizations, initial, period)


def _controlled_batch(designs, road, vehicle, seed, realizations, initial, controller):
    """:func:`workbench.compiled.prepare_batch`, with the controller's arrays and, on a periodic start, the
    controlled car's state at t = 0 (:func:`workbench.controlled.controlled_start`)."""
    if controller is None:
        return (*prepare_batch(designs, road, vehicle, seed, realizations, initial), None)
    from workbench.controlled import control_arrays, controlled_start
    road = road or Road()
    made = {}

    def arrays(system, vehicle):
        if "controls" not in made:
            made["controls"] = control_arrays(controller, system, vehicle, road.dt, road.speed)
        return made["controls"]

    def periodic_state(system, vehicle, elements, random, period):
        return controlled_start(step_newton, system, vehicle, elements, random, period, road.dt,
                                arrays(system, vehicle))
    batch = prepare_batch(designs, road, vehicle, seed, realizations, initial, periodic_state=periodic_state)
    return (*batch, arrays(batch[3], batch[1]))


def nonlinear_evaluation(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                         vehicle: Vehicle | Sequence[Vehicle] | None = None, seed: int = SEED,
                         realizations: int | Sequence[int] = 1, initial: InitialState = "periodic",
                         comfort: bool = False, newton: bool = True, controller=None
                         ) -> tuple[Metrics, Contacts, ComfortMetrics | None, PeakMetrics | None]:
    """What :func:`workbench.timedomain.record_metrics`, :class:`Contacts`, the ISO 2631-1 quantities
    (``comfort``) and, on a road with events, :func:`workbench.timedomain.record_peaks` give on the
    records of :func:`simulate_nonlinear`, without the records: the kernel accumulates the sums of
    squares, extremes and contact counts as it steps, and keeps only the seat's, pitch and roll
    accelerations (for F1's ISO 2631-1 weighting). Equal to the records' numbers to rounding
    (``tests/test_nonlinear.py``).

    ``newton=False`` (the linear car only) is :func:`workbench.compiled.compiled_evaluation`, the engine
    'compiled' of :func:`workbench.evaluation.evaluate`."""
    if not newton:  # the engine 'compiled': the linear car's recurrence
        from workbench.compiled import compiled_evaluation
        return compiled_evaluation(designs, road=road, vehicle=vehicle, seed=seed, realizations=realizations,
                                   initial=initial, comfort=comfort)
    road, vehicle, elements, system, profile, r, rd, s0, period, controls = _controlled_batch(
        designs, road, vehicle, seed, realizations, initial, controller)
    out = step_newton(system, vehicle, r, rd, road.dt, s0[..., :8], s0[..., 8:], elements, records=False,
                      accelerations=True, heave=bool(comfort), controls=controls)
    return streamed_results(out, road, period, comfort, periodic=False)


def respond_nonlinear(system: SystemMatrices, vehicle: Vehicle, profile, dt: float,
                      elements: np.ndarray | None = None) -> tuple[TimeResponse, Contacts]:
    """The nonlinear car from rest over a given :class:`~workbench.profiles.RoadProfile` (a measured
    profile, a road event): the compiled stepper on any input (``elements``: as :func:`step_records`)."""
    rec = step_records(system, vehicle, profile.displacement, profile.velocity, dt, elements=elements)
    return _response(system, vehicle, rec, profile.time, profile.realizations, "rest", None)


def _response(system: SystemMatrices, vehicle: Vehicle, rec: Records, time: np.ndarray, realizations, initial: str,
              period: int | None) -> tuple[TimeResponse, Contacts]:
    """The :class:`TimeResponse` and :class:`Contacts` of the stepper's records."""
    z_out, v_out, a_out, tyre, stops = rec.z, rec.zdot, rec.zddot, rec.tyre, rec.stops
    factor = tyre / system.static_load[:, None, :, None]
    stroke = np.matmul(system.stroke[:, None], z_out)
    response = TimeResponse(time, z_out, v_out, a_out, stroke, tyre, factor, factor.mean(axis=-2),
                            system.designs, realizations, initial, period, corner_force=rec.force)
    airborne = _airborne(response, vehicle)
    contacts = Contacts(
        airborne_fraction=airborne.mean(axis=-1),
        lift_offs=(airborne[..., 1:] & ~airborne[..., :-1]).sum(axis=-1) + airborne[..., 0],
        bump_fraction=(stops < 0).mean(axis=-1), rebound_fraction=(stops > 0).mean(axis=-1),
        peak_stop_force=np.abs(stops).max(axis=-1), newton_iterations=rec.iterations_per_step)
    return response, contacts


def _airborne(response: TimeResponse, vehicle: Vehicle) -> np.ndarray:
    """Sample by sample, whether each wheel is off the road: its total tyre force at zero (F_di/G_i at
    −1), which only a unilateral tyre reaches; shape (D, R, 4, n), bool."""
    if vehicle.tyre_contact != "unilateral":
        return np.zeros(response.wheel_load_factor.shape, dtype=bool)
    return response.wheel_load_factor <= -1.0


def contact_states(response: TimeResponse, vehicle: Vehicle) -> dict[str, np.ndarray]:
    """Sample by sample, which element is engaged (bool arrays, shape (D, R, 4, n)): ``airborne``
    (the total tyre force at zero: F_di/G_i at −1, unilateral tyres only), ``bump`` (compression
    beyond the bump stop's gap, −f_d > g_b) and ``rebound`` (extension beyond its gap, f_d > g_r),
    for marking them on time histories."""
    f = response.stroke
    never = np.zeros(f.shape, dtype=bool)
    return {"airborne": _airborne(response, vehicle),
            "bump": -f > vehicle.bump_gap if vehicle.bump_gap is not None else never,
            "rebound": f > vehicle.rebound_gap if vehicle.rebound_gap is not None else never}
