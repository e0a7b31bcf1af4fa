"""The compiled time-domain engines' common ground and the linear car's compiled engine.

Both compiled engines (this one, 'compiled', and the nonlinear car's Newton stepper,
:mod:`workbench.nonlinear`) prepare a batch the same way (:func:`prepare_batch`: designs, system,
road inputs, initial states), start periodic records from the periodic state of the car's linear
part (:func:`periodic_start`: the compiled recurrence stepped from rest over a pre-roll) and turn
the statistics their kernels stream into results (:func:`streamed_results`).
:func:`compiled_evaluation` is the engine 'compiled' of :func:`workbench.evaluation.evaluate`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from workbench.comfort import ComfortMetrics
from workbench.defaults import SEED
from workbench.errors import InputError, NumericalError
from workbench._numba import call_kernel
from workbench.kernels.recurrence import decay_steps, linear_newmark
from workbench.kernels.statistics import N_STATS, decode
from workbench.objectives import (
    Metrics, PeakMetrics, comfort_objective, concatenate_fields, stroke_objective,
)
from workbench.ride import RideBands
from workbench.profiles import road_profile_parts
from workbench.road import Road
from workbench.timedomain import InitialState, check_initial, newmark_recurrence, simulation_road
from workbench.model import SystemMatrices, corner_elements, system_matrices
from workbench.elements import ELEMENT_WIDTH
from workbench.vehicle import CORNERS, Design, Vehicle, as_design_array, vehicle_batch


@dataclass(frozen=True)
class ControlStatistics:
    """What a controller did, per design and realization (shape (D, R)).

    Attributes
    ----------
    passivity_violations : samples × corners at which a semi-active damper's tension F and stroke rate v
        had F·v < 0 (a force the damper cannot make; 0 for every semi-active law)
    power_in : W; the mean over the samples of the positive part of the power the actuators put into the
        car, −Σ_i F_i v_i (F the corner tension)
    power_dissipated : W; the mean of Σ_i F_i v_i, the power the controlled forces take out
    """

    passivity_violations: np.ndarray
    power_in: np.ndarray
    power_dissipated: np.ndarray

    concatenate = classmethod(concatenate_fields)


@dataclass(frozen=True)
class Contacts:
    """What the nonlinear elements did, per design and realization (shape (D, R, 4): FR, FL, RL, RR).

    Attributes
    ----------
    airborne_fraction : fraction of the samples with the total tyre force at zero (unilateral)
    lift_offs : number of times the wheel left the road
    bump_fraction, rebound_fraction : fraction of the samples with the stop in contact
    peak_stop_force : largest force of either stop, N
    newton_iterations : shape (D, R); mean Newton iterations per step
    control : ControlStatistics or None; what a controller did (None: the passive car)
    """

    airborne_fraction: np.ndarray
    lift_offs: np.ndarray
    bump_fraction: np.ndarray
    rebound_fraction: np.ndarray
    peak_stop_force: np.ndarray
    newton_iterations: np.ndarray
    control: "ControlStatistics | None" = None

    @classmethod
    def concatenate(cls, parts, *, axis: int) -> "Contacts":
        joined = {n: np.concatenate([getattr(p, n) for p in parts], axis=axis) for n in cls.__dataclass_fields__
                  if n != "control"}
        control = None if parts[0].control is None else ControlStatistics.concatenate([p.control for p in parts],
                                                                                      axis=axis)
        return cls(**joined, control=control)

    def to_dict(self, index: int = 0) -> dict:
        """Means over realizations for design ``index``, per wheel."""
        out = {f.name: dict(zip(CORNERS, getattr(self, f.name)[index].mean(axis=0).tolist()))
               for f in dataclasses.fields(self) if f.name not in ("newton_iterations", "control")}
        out["newton_iterations_per_step"] = float(self.newton_iterations[index].mean())
        return out

    def to_frame(self, index: int = 0):
        """pandas DataFrame of design ``index``, a row per wheel: the means over realizations of the
        airborne, bump-stop and rebound-stop shares of the time (%), the lift-offs and the peak stop
        force (N)."""
        import pandas as pd
        mean = {f: getattr(self, f)[index].mean(axis=0) for f in
                ("airborne_fraction", "lift_offs", "bump_fraction", "rebound_fraction", "peak_stop_force")}
        return pd.DataFrame({"airborne (%)": 100.0 * mean["airborne_fraction"], "lift-offs": mean["lift_offs"],
                             "bump stop (%)": 100.0 * mean["bump_fraction"],
                             "rebound stop (%)": 100.0 * mean["rebound_fraction"],
                             "peak stop force (N)": mean["peak_stop_force"]},
                            index=pd.Index(CORNERS, name="wheel"))


def element_rows(vehicle: Vehicle, elements: np.ndarray | None, n_designs: int) -> np.ndarray:
    """The (D, ELEMENT_WIDTH) element parameters of a batch: ``elements`` or ``vehicle``'s for every design."""
    if elements is None:
        return np.tile(vehicle.element_array(), (n_designs, 1))
    if elements.shape != (n_designs, ELEMENT_WIDTH):
        raise ValueError(f"elements of shape {elements.shape} for {n_designs} designs")
    return np.asarray(elements, dtype=float)


def split_linear_part(system: SystemMatrices, vehicle: Vehicle):
    """C₀, K₀ (the model without suspension elements and tyres), corner rows, springs and dampings."""
    C0, K0, _, k, c = corner_elements(system, vehicle)
    return np.ascontiguousarray(C0), np.ascontiguousarray(K0), np.ascontiguousarray(system.stroke), k, c


@dataclass(frozen=True)
class Records:
    """Raw output of the compiled stepper (shapes (D, R, ·, n)): z, ż, z̈ (8), tyre forces T (4, N),
    signed stop forces (4, N; < 0 bump, > 0 rebound) and Newton iterations per step (D, R)."""

    z: np.ndarray
    zdot: np.ndarray
    zddot: np.ndarray
    tyre: np.ndarray
    stops: np.ndarray
    iterations_per_step: np.ndarray
    force: np.ndarray | None = None  # (D, R, 4, n), N: each corner's controlled force (a controller's only)


@dataclass(frozen=True)
class Stepped:
    """What one call of the kernel returns (see :func:`newmark_newton`)."""

    stats: np.ndarray  # (D, R, N_STATS)
    final: np.ndarray  # (D, R, 16)
    accelerations: np.ndarray  # (D, R, 3, n): seat, pitch, roll (and heave: 4 rows); empty if not asked for
    iterations_per_step: np.ndarray  # (D, R): mean Newton iterations per step
    records: Records | None
    control: "ControlStatistics | None" = None  # a controller's, over the samples


#: The periodic start's pre-roll runs until the transient it starts from rest has decayed below this
#: fraction of the state (the norm of the recurrence's power, :func:`preroll_lengths`): far below the
#: 1e-10 to which the engines must agree.
PREROLL_TOLERANCE = 1e-13


#: Longest pre-roll, in road periods: beyond it a mode is (nearly) undamped over a period, and the
#: periodic state is ill-defined (as :func:`workbench.timedomain.periodic_initial_state` refuses it).
PREROLL_MAX_PERIODS = 20


def step_linear(system: SystemMatrices, vehicle: Vehicle, r: np.ndarray, rd: np.ndarray, dt: float,
                 s0: np.ndarray | None, *, statistics: bool, accelerations: bool, first: np.ndarray | None = None,
                 steps: np.ndarray | None = None, period: int | None = None, heave: bool = False) -> Stepped:
    """The compiled linear recurrence over road inputs r, ṙ (R, 4, n) from s0 (D, R, 16; default rest):
    the linear car's counterpart of :func:`step_newton` (one linear solve per step, no Newton iteration).
    Design d steps ``steps[d]`` samples from ``first[d]`` on, modulo ``period`` (default: all n
    samples from the first)."""
    D, R, n = system.n_designs, r.shape[0], r.shape[-1]
    s0 = np.zeros((D, R, 16)) if s0 is None else np.ascontiguousarray(s0)
    first = np.zeros(D, dtype=np.int64) if first is None else first
    steps = np.full(D, n, dtype=np.int64) if steps is None else steps
    wheels = np.zeros((8, 4))
    wheels[4:] = np.eye(4)
    if not (np.array_equal(system.B_disp, np.broadcast_to(vehicle.tyre_stiffness * wheels, system.B_disp.shape))
            and np.array_equal(system.B_vel, np.broadcast_to(vehicle.tyre_damping * wheels, system.B_vel.shape))):
        raise ValueError("the road enters the model other than through its tyres")  # the kernel assumes it
    M = np.ascontiguousarray(np.einsum("dii->di", system.M))
    Khat = system.K + (2.0 / dt) * system.C + (4.0 / dt**2) * system.M
    n_out = int(steps.max())
    acc = np.empty((D, R, 4 if heave else 3, n_out)) if accelerations else np.empty((0, 0, 0, 0))
    stats, final = np.empty((D, R, N_STATS)), np.empty((D, R, 16))
    linear_newmark(np.ascontiguousarray(np.swapaxes(np.linalg.inv(Khat), 1, 2)),
                   np.ascontiguousarray(np.swapaxes(system.C, 1, 2)), np.ascontiguousarray(system.K), M,
                   np.ascontiguousarray(system.stroke), np.ascontiguousarray(system.static_load),
                   vehicle.tyre_stiffness, vehicle.tyre_damping, np.ascontiguousarray(r), np.ascontiguousarray(rd),
                   first, steps, period or n, s0, float(dt), statistics, accelerations, acc, stats, final)
    finite = np.isfinite(final).all(axis=(1, 2)) & (np.isfinite(stats).all(axis=(1, 2)) if statistics else True)
    if not np.all(finite):
        raise NumericalError(f"the Newmark simulation produced NaN or Inf for design "
                             f"{np.array2string(system.designs[int(np.argmin(finite))], separator=', ')}")
    return Stepped(stats, final, acc, np.ones((D, R)), None)


def preroll_lengths(system: SystemMatrices, dt: float, period: int) -> np.ndarray:
    """Steps after which a start from rest has forgotten its initial state to ``PREROLL_TOLERANCE``,
    per design: an n with ‖Φⁿ‖_F ≤ tolerance, Φ the linear part's Newmark recurrence (the Frobenius
    norm bounds the free response's gain on any state), the smallest where the norm decays
    monotonically (:func:`decay_steps`: by squaring and bisection, checked at the n it returns)."""
    B = np.concatenate([system.B_disp, system.B_vel], axis=-1)
    Phi = newmark_recurrence(system.M, system.C, system.K, B, dt)[0]
    n = call_kernel(decay_steps, np.ascontiguousarray(Phi), PREROLL_TOLERANCE, int(PREROLL_MAX_PERIODS * period))
    if np.any(n < 0):
        raise NumericalError("the periodic initial state is ill-defined: the free response of the linear part "
                             f"does not decay over {PREROLL_MAX_PERIODS} road periods (a mode is (nearly) "
                             "undamped); use initial='rest'")
    return n


def periodic_start(system: SystemMatrices, vehicle: Vehicle, random, period: int, dt: float, at: int = 0
                   ) -> np.ndarray:
    """The periodic steady state (z, ż) at t = 0 (at sample ``at``) of the linear part of ``vehicle`` (D, R, 16) on the
    periodic road inputs ``random`` (a :class:`~workbench.profiles.RoadProfile` holding at least one period).

    The state at t = 0 of a periodic record is its state at t = N dt. The linear part stepped from
    rest over the ``preroll_lengths`` samples of the period before it (wrapped around as often as
    needed) reaches it to ``PREROLL_TOLERANCE``: the transient of the rest start is the free
    response Φⁿ s, decayed. The same recurrence as the periodic engine's transfer-function start,
    for the cost of stepping a few seconds of the compiled linear recurrence (``tests/test_nonlinear.py``
    compares them).
    """
    n = preroll_lengths(system, dt, period)
    first = np.mod(at - n, period)
    return step_linear(system, vehicle.linear_part(), random.displacement[..., :period], random.velocity[..., :period],
                        dt, None, statistics=False, accelerations=False, first=first, steps=n + 1,
                        period=period).final


def initial_states(system: SystemMatrices, vehicle: Vehicle, road: Road, initial: str, random, period) -> np.ndarray:
    """z, ż at t = 0 (D, R, 16): rest, or the periodic state of the linear part on the random part of
    the road (a flat road's periodic state is rest)."""
    D, R = system.n_designs, random.displacement.shape[0]
    if initial != "periodic" or not road.random:
        return np.zeros((D, R, 16))
    return periodic_start(system, vehicle, random, period, road.dt)


def prepare_batch(designs, road: Road | None, vehicle, seed: int, realizations, initial: str, *,
                  periodic_state=None):
    """The batch, its system, the road inputs r, ṙ of the record and the initial states. ``periodic_state``
    ``(system, vehicle, elements, random, period) -> (D, R, 16)``: the caller's own state at t = 0 on a
    periodic start, in place of the linear part's (a controlled car's), from the same synthesized road."""
    road = road or Road()
    check_initial(initial)
    x = as_design_array(designs)
    vehicle, elements = vehicle_batch(vehicle, x.shape[0])
    system = system_matrices(x, vehicle, elements)
    sim_road = simulation_road(road, initial)
    profile, random = road_profile_parts(sim_road, wheelbase=vehicle.wheelbase, seed=seed, realizations=realizations)
    if periodic_state is not None and initial == "periodic" and road.random:
        s0 = periodic_state(system, vehicle, elements, random, sim_road.period_samples)
    else:
        s0 = initial_states(system, vehicle, road, initial, random, sim_road.period_samples)
    period = sim_road.period_samples if initial == "periodic" and road.stationary else None
    n = road.n_samples  # the record (the synthesized road may be a period longer)
    return road, vehicle, elements, system, profile, profile.displacement[..., :n], profile.velocity[..., :n], s0, period


def streamed_results(out: Stepped, road: Road, period: int | None, comfort,
                     *, periodic: bool) -> tuple[Metrics, Contacts, ComfortMetrics | None, PeakMetrics | None]:
    """Metrics, contacts, the ISO 2631-1 quantities (``comfort``) and, on a road with events, the peaks
    of a kernel call that streamed its statistics (:func:`workbench.kernels.statistics.decode`) and kept
    the seat's, pitch, roll (and heave) accelerations. ``periodic``: the records are periodic (the linear
    car on a periodic start), so that the ISO weighting is exact line by line."""
    n = road.n_samples
    st, seat = decode(out.stats, n), out.accelerations[:, :, 0]
    largest = np.maximum(st.stroke_max, -st.stroke_min)
    metrics = Metrics(
        rms_z=st.rms_z, rms_zdot=st.rms_zdot, rms_zddot=st.rms_zddot,
        F1=comfort_objective(seat, road.dt, period=period), F2=st.F2,
        F3=stroke_objective(st.stroke_max), F3_absolute=stroke_objective(largest),
        rms_stroke=st.rms_stroke, peak_load_factor=st.peak_load_factor, F2_absolute=st.F2_absolute,
        contact_fraction=st.contact_fraction)
    contacts = Contacts(airborne_fraction=st.airborne_fraction, lift_offs=st.lift_offs, bump_fraction=st.bump_fraction,
                        rebound_fraction=st.rebound_fraction, peak_stop_force=st.peak_stop_force,
                        newton_iterations=out.iterations_per_step, control=out.control)
    acc = out.accelerations
    iso = ComfortMetrics.from_records(seat, acc[:, :, 1], acc[:, :, 2], road.dt, periodic=periodic, heave=acc[:, :, 3],
                                      bands=RideBands.of(comfort)) if comfort else None
    peaks = None if road.stationary else PeakMetrics(
        seat_acceleration=np.abs(seat).max(axis=-1), stroke=largest, tyre_force=st.peak_tyre)
    return metrics, contacts, iso, peaks


def compiled_evaluation(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                        vehicle: Vehicle | None = None, seed: int = SEED, realizations: int | Sequence[int] = 1,
                        initial: InitialState = "periodic", comfort=False
                        ) -> tuple[Metrics, Contacts, ComfortMetrics | None, PeakMetrics | None]:
    """The linear car's compiled engine ('compiled' of :func:`workbench.evaluation.evaluate`): the Newmark
    recurrence stepped by :func:`workbench.kernels.recurrence.linear_newmark`, which accumulates the
    statistics as it steps and keeps only the accelerations F1 and ISO 2631-1 weight. The same numbers
    as the records of :func:`workbench.timedomain.simulate` to rounding (``tests/test_golden.py``)."""
    road, vehicle, elements, system, profile, r, rd, s0, period = prepare_batch(designs, road, vehicle, seed,
                                                                                realizations, initial)
    if not vehicle.is_linear or elements is not None:
        raise InputError("engine", "compiled", "'nonlinear' for a vehicle with nonlinear elements")
    out = step_linear(system, vehicle, r, rd, road.dt, s0, statistics=True, accelerations=True, heave=bool(comfort))
    return streamed_results(out, road, period, comfort, periodic=period is not None)
