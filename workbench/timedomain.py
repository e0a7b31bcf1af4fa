"""Newmark time integration of the 8-DOF model, batched over designs and road realizations.

With a constant step the Newmark method is a linear time-invariant recurrence. Writing the
state as s_n = (z_n, ż_n) and eliminating z̈_n through the equation of motion at step n,

    s_{n+1} = Φ s_n + Γ0 u_n + Γ1 u_{n+1},     u_n = (r_n, ṙ_n)  (road displacements, velocities)

which is the textbook method step for step (Newmark 1959; average acceleration β = 1/4,
γ = 1/2, unconditionally stable, no numerical damping). z̈_n then follows from equilibrium,
M z̈_n = P_n − C ż_n − K z_n (Eq. 10), exactly as the method itself computes it.

Initial states (docs/method.md):

* ``periodic`` (default): the road is periodic with N = 1/(Δf Δt) samples, so the recurrence
  has a periodic steady state. Its initial state solves s_0 = Φ^N s_0 + s_N^rest, i.e.
  s_0 = (I − Φ^N)^{-1} s_N^rest, where s_N^rest is the state after one period from rest.
  No start-up transient.
* ``rest``: z = ż = 0 at t = 0 while the road is already displaced; the start-up transient
  stays in the record.

References
----------
N. M. Newmark, A method of computation for structural dynamics, J. Eng. Mech. Div. ASCE 85
(1959) 67-94.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from workbench.defaults import SEED
from workbench.errors import InputError, NumericalError
from workbench.newmark import BETA, GAMMA, INITIAL_STATES
from workbench.objectives import (
    Metrics, PeakMetrics, comfort_objective, contact_fraction, rms, road_holding_absolute,
    road_holding_objective, stroke_objective, wheel_peaks,
)
from workbench.profiles import RoadProfile, road_profile_parts
from workbench.road import Road
from workbench.model import SystemMatrices, check_linear, system_matrices
from workbench.vehicle import CORNERS, DOF_NAMES, Design, Vehicle

InitialState = Literal["periodic", "rest"]
_SIGNALS = ("z", "zdot", "zddot", "stroke", "wheel_load", "wheel_load_factor", "mean_load_factor")


def check_initial(initial: str) -> str:
    """Return ``initial`` if it is an initial state, else raise :class:`InputError` naming it."""
    if initial not in INITIAL_STATES:
        raise InputError("initial", initial, "'periodic' or 'rest'")
    return initial


def newmark_recurrence(M: np.ndarray, C: np.ndarray, K: np.ndarray, B: np.ndarray, dt: float,
                       *, beta: float = BETA, gamma: float = GAMMA
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matrices of the Newmark step for M z̈ + C ż + K z = B u.

    Parameters
    ----------
    M, C, K : ndarray, shape (..., n, n)
    B : ndarray, shape (..., n, m)
        Input matrix: the force is P = B u.
    dt : float, s
    beta, gamma : float
        Newmark parameters (default: average acceleration).

    Returns
    -------
    Phi : ndarray, shape (..., 2n, 2n)
    G0, G1 : ndarray, shape (..., 2n, m)
        s_{n+1} = Phi s_n + G0 u_n + G1 u_{n+1} with s = (z, ż).
    """
    n = M.shape[-1]
    eye = np.broadcast_to(np.eye(n), M.shape)
    Minv = np.linalg.inv(M)
    S = M + gamma * dt * C + beta * dt**2 * K  # effective mass of the step
    Q = (1 - gamma) * dt * C + (0.5 - beta) * dt**2 * K
    Sinv = np.linalg.inv(S)
    # a_n = az z_n + av v_n + au u_n (equilibrium at step n)
    az, av, au = -Minv @ K, -Minv @ C, Minv @ B
    # a_{n+1} = Sinv [B u_{n+1} − K z_n − (C + dt K) v_n − Q a_n]
    Az = -Sinv @ K - Sinv @ Q @ az
    Av = -Sinv @ (C + dt * K) - Sinv @ Q @ av
    Au0 = -Sinv @ Q @ au
    Au1 = Sinv @ B
    h2 = dt**2
    Phi = np.concatenate([
        np.concatenate([eye + h2 * ((0.5 - beta) * az + beta * Az), dt * eye + h2 * ((0.5 - beta) * av + beta * Av)], -1),
        np.concatenate([dt * ((1 - gamma) * az + gamma * Az), eye + dt * ((1 - gamma) * av + gamma * Av)], -1),
    ], -2)
    G0 = np.concatenate([h2 * ((0.5 - beta) * au + beta * Au0), dt * ((1 - gamma) * au + gamma * Au0)], -2)
    G1 = np.concatenate([h2 * beta * Au1, dt * gamma * Au1], -2)
    return Phi, G0, G1


def run_recurrence(Phi: np.ndarray, G0: np.ndarray, G1: np.ndarray, u: np.ndarray, s0: np.ndarray,
                   *, store: bool = True) -> np.ndarray:
    """Iterate s_{n+1} = Φ s_n + Γ0 u_n + Γ1 u_{n+1}.

    Parameters
    ----------
    Phi : ndarray, shape (D, S, S)
    G0, G1 : ndarray, shape (D, S, m)
    u : ndarray, shape (R, m, n_steps + 1)
        Inputs, common to the D systems (common random numbers).
    s0 : ndarray, shape (D, R, S)
    store : bool
        Return all states (shape (D, R, n_steps + 1, S)) or only the last (shape (D, R, S)).
    """
    n = u.shape[-1]
    ut = np.ascontiguousarray(np.swapaxes(u, -1, -2))  # (R, n, m)
    # Input terms of every step at once: w_k = Γ0 u_k + Γ1 u_{k+1}, shape (D, R, n-1, S).
    # (matmul broadcasting runs BLAS per design)
    G0T, G1T = np.swapaxes(G0, -1, -2)[:, None], np.swapaxes(G1, -1, -2)[:, None]  # (D, 1, m, S)
    w = np.matmul(ut[None, :, :-1], G0T)
    w += np.matmul(ut[None, :, 1:], G1T)
    PhiT = np.ascontiguousarray(np.swapaxes(Phi, -1, -2))
    s = np.array(s0, dtype=float)
    if store:
        out = np.empty(s.shape[:-1] + (n, s.shape[-1]))
        out[:, :, 0] = s
    for k in range(n - 1):
        s = np.matmul(s, PhiT)
        s += w[:, :, k]
        if store:
            out[:, :, k + 1] = s
    return out if store else s


def periodic_initial_state(Phi: np.ndarray, G0: np.ndarray, G1: np.ndarray, u_period: np.ndarray) -> np.ndarray:
    """Exact periodic initial state s_0 = (I − Φ^N)^{-1} s_N^rest of the recurrence.

    Parameters
    ----------
    u_period : ndarray, shape (R, m, N + 1)
        One period of input plus the closing sample (u_N = u_0).

    Returns
    -------
    ndarray, shape (D, R, S)
    """
    N = u_period.shape[-1] - 1
    D, S = Phi.shape[0], Phi.shape[-1]
    s_rest = run_recurrence(Phi, G0, G1, u_period, np.zeros((D, u_period.shape[0], S)), store=False)
    PhiN = np.linalg.matrix_power(Phi, N)
    lhs = np.eye(S) - PhiN  # (D, S, S)
    cond = np.linalg.cond(lhs)
    if not np.all(np.isfinite(cond)) or np.any(cond > 1e12):
        raise NumericalError("the periodic initial state is ill-defined: a mode is (nearly) undamped over "
                             "one road period; use initial='rest'")
    return np.linalg.solve(lhs[:, None], s_rest[..., None])[..., 0]


@dataclass(frozen=True)
class TimeResponse:
    """Newmark response of D designs to R road realizations.

    Attributes
    ----------
    time : ndarray, shape (n,), s
    z, zdot, zddot : ndarray, shape (D, R, 8, n)
        DOF displacements (m, rad), velocities and accelerations.
    stroke : ndarray, shape (D, R, 4, n), m
        Relative displacements f_d1..f_d4 (body corner − wheel; Eqs. 35-38).
    wheel_load : ndarray, shape (D, R, 4, n), N
        Dynamic wheel loads F_d1..F_d4 (Eqs. 26-29).
    wheel_load_factor : ndarray, shape (D, R, 4, n)
        F_di / G_i.
    mean_load_factor : ndarray, shape (D, R, n)
        The four-wheel mean of F_di / G_i (the signal of F2).
    designs : ndarray, shape (D, 6)
    realizations : tuple of int, length R
    initial : {'periodic', 'rest'}
    period : int or None
        Samples per period of a periodic record (``initial='periodic'``), else None.
    contacts : Contacts or None
        What the nonlinear elements did (:class:`workbench.nonlinear.Contacts`), for a nonlinear
        vehicle simulated by :func:`workbench.evaluation.simulate`; None for the linear car.
    corner_force : ndarray, shape (D, R, 4, n), N, or None
        A controlled car's corner forces (:mod:`workbench.control`): the semi-active damper's tension
        c·v, or the actuator's tension u; None for the passive car.
    """

    time: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    zddot: np.ndarray
    stroke: np.ndarray
    wheel_load: np.ndarray
    wheel_load_factor: np.ndarray
    mean_load_factor: np.ndarray
    designs: np.ndarray
    realizations: tuple[int, ...]
    initial: str
    period: int | None = None
    contacts: "Contacts | None" = None  # noqa: F821  (workbench.nonlinear's, not imported here)
    corner_force: np.ndarray | None = None

    @property
    def seat_acceleration(self) -> np.ndarray:
        """z̈1, shape (D, R, n), m/s²."""
        return self.zddot[:, :, 0]

    def plot(self, ax=None, *, signal: str = "seat", design: int = 0, realization: int = 0, wheel: int = 0):
        """One signal against time on ``ax`` (:func:`workbench.plotting.response_plot`): 'seat', 'stroke'
        or 'wheel_load_factor' (of ``wheel``), of one design and realization; returns the axes."""
        from workbench import plotting
        return plotting.response_plot(self, ax=ax, signal=signal, design=design, realization=realization,
                                      wheel=wheel)

    def to_frame(self, design: int = 0, realization: int = 0):
        """One design's and realization's histories as a DataFrame indexed by time (s): the DOFs' z, ż, z̈
        (z1..z8: m, m/s, m/s²; z3 and z4 in rad), the strokes (m), the dynamic wheel loads (N) and their
        load factors, one column each; ``attrs['units']`` the unit of every column. ``design`` and
        ``realization`` are positions in ``designs`` and ``realizations``, as :meth:`plot` takes them."""
        import pandas as pd
        d, r = design, realization
        columns, units = {}, {}
        for name, signal, unit in (("z", self.z, "m"), ("zdot", self.zdot, "m/s"), ("zddot", self.zddot, "m/s²")):
            for j, dof in enumerate(DOF_NAMES):
                columns[f"{name} {dof}"] = signal[d, r, j]
                units[f"{name} {dof}"] = unit.replace("m", "rad", 1) if dof in ("z3", "z4") else unit
        signals = [("stroke", self.stroke, "m"), ("wheel_load", self.wheel_load, "N"),
                   ("wheel_load_factor", self.wheel_load_factor, "1")]
        if self.corner_force is not None:
            signals.append(("corner_force", self.corner_force, "N"))
        for name, signal, unit in signals:
            for i, corner in enumerate(CORNERS):
                columns[f"{name} {corner}"] = signal[d, r, i]
                units[f"{name} {corner}"] = unit
        frame = pd.DataFrame(columns, index=pd.Index(self.time, name="time_s"))
        frame.attrs = {"units": units, "caption": f"{self.caption()}; design {d}, realization {self.realizations[r]}"}
        return frame

    def to_dict(self) -> dict:
        """The record's shape and each design's and realization's RMS values (the histories are
        :meth:`to_frame`'s): seat acceleration (m/s²), strokes (m), wheel load factors, (D, R, ...)."""
        return {"samples": int(self.time.size), "duration_s": float(self.time[-1] - self.time[0]),
                "designs": [Design.from_array(x).to_dict() for x in self.designs],
                "realizations": list(self.realizations), "initial": self.initial,
                "rms": {"seat_acceleration": _rms(self.seat_acceleration).tolist(), "stroke": _rms(self.stroke).tolist(),
                        "wheel_load_factor": _rms(self.wheel_load_factor).tolist()},
                "units": {"seat_acceleration": "m/s²", "stroke": "m", "wheel_load_factor": "1"}}

    def caption(self) -> str:
        return (f"Time histories: {len(self.designs)} design(s) × {len(self.realizations)} realization(s), "
                f"{self.time.size} samples over {self.time[-1] - self.time[0]:g} s, {self.initial} start")

    def _repr_html_(self) -> str:
        """The notebook table: each design's and realization's RMS of the seat acceleration, the strokes and
        the wheel load factors (the histories are ``to_frame()``'s)."""
        import pandas as pd

        from workbench.results import frame_html
        seat, stroke, load = _rms(self.seat_acceleration), _rms(self.stroke), _rms(self.wheel_load_factor)
        rows = {}
        for d in range(len(self.designs)):
            for k, r in enumerate(self.realizations):
                row = {"seat z̈1 [m/s²]": seat[d, k]}
                row.update({f"stroke {c} [m]": v for c, v in zip(CORNERS, stroke[d, k])})
                row.update({f"F_d/G {c} [1]": v for c, v in zip(CORNERS, load[d, k])})
                rows[(d, r)] = row
        frame = pd.DataFrame.from_dict(rows, orient="index")
        frame.index.names = ["design", "realization"]
        return frame_html(frame, f"{self.caption()} (RMS over the record)")

    def window(self, t_end: float) -> "TimeResponse":
        """The response up to ``t_end`` seconds (copies, so the full record can be freed)."""
        n = int(np.searchsorted(self.time, t_end, side="right"))
        return dataclasses.replace(self, time=self.time[:n].copy(),
                                   **{f: getattr(self, f)[..., :n].copy() for f in _SIGNALS},
                                   corner_force=None if self.corner_force is None else self.corner_force[..., :n].copy())


def _rms(x: np.ndarray) -> np.ndarray:
    """RMS over the last (time) axis."""
    return np.sqrt(np.mean(np.square(x), axis=-1))


def simulate_profile(system: SystemMatrices, profile: RoadProfile, dt: float, *,
                     initial: InitialState = "periodic", period: int | None = None,
                     stationary: RoadProfile | None = None) -> TimeResponse:
    """Newmark response of the designs in ``system`` to a sampled road ``profile``.

    ``period`` (samples) is required for ``initial='periodic'``; the profile must then hold at
    least ``period + 1`` samples. ``stationary``: for a road with events, its random part alone,
    whose periodic state starts the record (the events come later); the record is then stepped
    whole, not repeated.
    """
    check_initial(initial)
    B = np.concatenate([system.B_disp, system.B_vel], axis=-1)  # P = B u, u = (r, ṙ)
    Phi, G0, G1 = newmark_recurrence(system.M, system.C, system.K, B, dt)
    u = np.concatenate([profile.displacement, profile.velocity], axis=1)  # (R, 8, n)
    D, R, n = system.n_designs, u.shape[0], u.shape[-1]
    if initial == "periodic" and stationary is not None:
        if period is None or period + 1 > n:
            raise InputError("initial", initial, "'rest' unless the road is periodic and the profile spans a period")
        us = np.concatenate([stationary.displacement, stationary.velocity], axis=1)
        s0 = periodic_initial_state(Phi, G0, G1, us[..., :period + 1])
        steps = n
    elif initial == "periodic":
        if period is None or period + 1 > n:
            raise InputError("initial", initial, "'rest' unless the road is periodic and the profile spans a period")
        s0 = periodic_initial_state(Phi, G0, G1, u[..., :period + 1])
        steps = min(n, period + 1)
    else:
        s0 = np.zeros((D, R, Phi.shape[-1]))
        steps = n
    states = run_recurrence(Phi, G0, G1, u[..., :steps], s0)  # (D, R, steps, 16)
    states = np.moveaxis(states, -1, -2)  # (D, R, 16, steps)
    if steps < n:  # the periodic response repeats with the road
        reps = -(-n // period)
        states = np.concatenate([states[..., :period]] * reps, axis=-1)[..., :n]
    z, zdot = states[:, :, :8], states[:, :, 8:]

    def apply(A: np.ndarray, X: np.ndarray) -> np.ndarray:  # (D, i, j) @ (D, R, j, n) by BLAS
        return np.matmul(A[:, None], X)

    force = np.matmul(B[:, None], u[None])
    zddot = apply(np.linalg.inv(system.M), force - apply(system.C, zdot) - apply(system.K, z))
    stroke = apply(system.stroke, z)
    load = apply(system.load_z, z) + apply(system.load_v, zdot) + apply(system.load_a, zddot)
    factor = apply(system.factor_z, z) + apply(system.factor_v, zdot) + apply(system.factor_a, zddot)
    mean_factor = (apply(system.mean_factor_z, z) + apply(system.mean_factor_v, zdot)
                   + apply(system.mean_factor_a, zddot))[:, :, 0]
    response = TimeResponse(profile.time, z, zdot, zddot, stroke, load, factor, mean_factor, system.designs,
                            profile.realizations, initial,
                            period if initial == "periodic" and stationary is None else None)
    _check_finite(response)
    return response


def _check_finite(response: TimeResponse) -> None:
    for name in ("z", "zdot", "zddot"):
        arr = getattr(response, name)
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr).all(axis=(1, 2, 3)))
            design = response.designs[bad[0, 0]] if bad.size else response.designs[0]
            raise NumericalError(f"the Newmark simulation produced NaN or Inf in {name} for design "
                                 f"{np.array2string(design, separator=', ')}")


def simulation_road(road: Road, initial: InitialState) -> Road:
    """The road to synthesize for a record: at least one full period when the start is periodic."""
    if initial == "periodic":
        period_duration = road.require_period("initial", initial, "'rest'") * road.dt
        if road.duration < period_duration:
            return dataclasses.replace(road, duration=period_duration)
    return road


def simulate(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
             vehicle: Vehicle | None = None, seed: int = SEED,
             realizations: int | Sequence[int] = 1,
             initial: InitialState = "periodic") -> TimeResponse:
    """Time histories of designs driven over seeded road realizations.

    Parameters
    ----------
    designs : Design, sequence of Design or array_like, shape (D, 6)
    road : Road, optional
        Default: the paper's (class C, 20 m/s, 0.22-56.6 Hz, 50 s at 0.01 s).
    vehicle : Vehicle, optional
    seed : int
    realizations : int or sequence of int
        A count R (realizations 0..R-1) or explicit indices; realization r is the same road
        for every design (common random numbers).
    initial : {'periodic', 'rest'}

    Returns
    -------
    TimeResponse
    """
    road = road or Road()
    vehicle = check_linear(vehicle or Vehicle(), "the linear Newmark recurrence (use workbench.nonlinear)")
    system = system_matrices(designs, vehicle)
    sim_road = simulation_road(road, initial)
    profile, random = road_profile_parts(sim_road, wheelbase=vehicle.wheelbase, seed=seed, realizations=realizations)
    # with events, the periodic state of the random part alone starts the record
    stationary = random if initial == "periodic" and not road.stationary else None
    response = simulate_profile(system, profile, road.dt, initial=initial, period=sim_road.period_samples,
                                stationary=stationary)
    if sim_road is not road:
        n = road.n_samples
        response = dataclasses.replace(response, time=response.time[:n],
                                       **{f: getattr(response, f)[..., :n] for f in _SIGNALS})
    return response


def record_metrics(response: TimeResponse, dt: float) -> Metrics:
    """Objectives (F2 and F3 in both conventions) and RMS values of every design and realization of a
    :class:`TimeResponse`."""
    signed, absolute = wheel_peaks(response.stroke)
    return Metrics(
        rms_z=rms(response.z), rms_zdot=rms(response.zdot), rms_zddot=rms(response.zddot),
        F1=comfort_objective(response.seat_acceleration, dt, period=response.period),
        F2=road_holding_objective(response.mean_load_factor),
        F3=stroke_objective(signed), F3_absolute=stroke_objective(absolute),
        rms_stroke=rms(response.stroke),
        peak_load_factor=np.abs(response.wheel_load_factor).max(axis=-1),
        F2_absolute=road_holding_absolute(response.wheel_load_factor),
        contact_fraction=contact_fraction(response.wheel_load_factor),
    )


def record_peaks(response: TimeResponse) -> PeakMetrics:
    """The largest |z̈1|, |f_di| and |F_di| of every design and realization (road events)."""
    return PeakMetrics(seat_acceleration=np.abs(response.seat_acceleration).max(axis=-1),
                       stroke=np.abs(response.stroke).max(axis=-1), tyre_force=np.abs(response.wheel_load).max(axis=-1))
