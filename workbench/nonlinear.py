"""The nonlinear car in the time domain: implicit Newmark with Newton iterations, compiled by numba.

Equation of motion, with the linear part of the model (seat element and masses) and the
element laws of :func:`workbench.vehicle.element_laws` at the four corners i:

    M z̈ + C₀ ż + K₀ z + Σ_i s_iᵀ F_i(s_i z, s_i ż) − Σ_i w_i T_i(r_i − w_iᵀ z, ṙ_i − w_iᵀ ż) = 0

where s_i is the corner's stroke row (f_di = s_i z, Eqs. 35-38), w_i the unit vector of its
wheel, F_i the suspension element's force (spring, asymmetric and digressive damper, bump and
rebound stops) and T_i the dynamic tyre force (clipped at −G_i for a unilateral tyre). For the
default vehicle F_i = k f + c ḟ and T_i = k_t δ + c_t δ̇, and the equation is the paper's Eq. 10.

Each step solves the average-acceleration Newmark equations (β = 1/4, γ = 1/2) for z_{n+1} by
Newton's method with the exact tangent of the laws. The laws are piecewise smooth; the tangent
of the current regime is exact within it, so a step converges in one iteration when no element
changes regime, and in a few when one does. A step has converged when the residual of the
equation of motion, evaluated with the laws at the iterate itself, is below ``TOL_FORCE`` times
the largest static wheel load (about 3e-6 N: a displacement error of about 1e-11 m through the
tyre stiffness); a step that does not within ``MAX_ITERATIONS`` raises :class:`NumericalError`
naming the design, the realization and the time.

The kernel is written out by hand (numba compiles it); ``tests/test_nonlinear.py`` checks its
forces and tangents against the CasADi laws to 1e-12 on a grid of states.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np

from workbench.errors import NumericalError
from workbench.objectives import concatenate_fields
from workbench.periodic import periodic_supported, realization_amplitudes
from workbench.road import Road, road_profile_parts
from workbench.timedomain import InitialState, TimeResponse, check_initial, newmark_recurrence, \
    periodic_initial_state, simulation_road
from workbench.transfer import responses, road_lines
from workbench.vehicle import (
    CORNERS, Design, SystemMatrices, Vehicle, as_design_array, corner_elements, system_matrices, vehicle_batch,
)

BETA, GAMMA = 0.25, 0.5
MAX_ITERATIONS = 50
TOL_FORCE = 1e-9  # of the largest static wheel load: ~3e-6 N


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
    """

    airborne_fraction: np.ndarray
    lift_offs: np.ndarray
    bump_fraction: np.ndarray
    rebound_fraction: np.ndarray
    peak_stop_force: np.ndarray
    newton_iterations: np.ndarray

    concatenate = classmethod(concatenate_fields)

    def to_dict(self, index: int = 0) -> dict:
        """Means over realizations for design ``index``, per wheel."""
        out = {f.name: dict(zip(CORNERS, getattr(self, f.name)[index].mean(axis=0).tolist()))
               for f in dataclasses.fields(self) if f.name != "newton_iterations"}
        out["newton_iterations_per_step"] = float(self.newton_iterations[index].mean())
        return out


@numba.njit(cache=True, inline="always")
def suspension_force(f, v, k, c, q):
    """The suspension element law (a transcription of ``element_laws().suspension``): F, dF/df, dF/dv."""
    r, v_k, p, g_b, k_b, k_b3, g_r, k_r = q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7]
    c_v = 2.0 * r * c / (1.0 + r) if v > 0.0 else 2.0 * c / (1.0 + r)
    speed = abs(v)
    if speed > v_k:
        sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        damper = c_v * sgn * (v_k + p * (speed - v_k))
        dv = c_v * p
    else:
        damper = c_v * v
        dv = c_v
    F = k * f + damper
    df = k
    e_b = -f - g_b
    if e_b > 0.0:
        F -= k_b * e_b + k_b3 * e_b ** 3
        df += k_b + 3.0 * k_b3 * e_b ** 2
    e_r = f - g_r
    if e_r > 0.0:
        F += k_r * e_r
        df += k_r
    return F, df, dv


@numba.njit(cache=True, inline="always")
def tyre_force(delta, delta_dot, k_t, c_t, G, unilateral):
    """The tyre law (a transcription of ``element_laws().tyre``): T, dT/dδ, dT/dδ̇."""
    linear = k_t * delta + c_t * delta_dot
    if unilateral > 0.0 and linear < -G:
        return -G, 0.0, 0.0
    return linear, k_t, c_t


@numba.njit(cache=True, inline="always")
def _factor4(A, perm):
    """LU factors of a 4×4 matrix in place, with partial pivoting (row order in ``perm``)."""
    for j in range(4):
        perm[j] = j
    for col in range(4):
        piv = col
        for row in range(col + 1, 4):
            if abs(A[row, col]) > abs(A[piv, col]):
                piv = row
        if piv != col:
            for j in range(4):
                A[col, j], A[piv, j] = A[piv, j], A[col, j]
            perm[col], perm[piv] = perm[piv], perm[col]
        inv = 1.0 / A[col, col]
        for row in range(col + 1, 4):
            A[row, col] *= inv
            for j in range(col + 1, 4):
                A[row, j] -= A[row, col] * A[col, j]


@numba.njit(cache=True, inline="always")
def _lu_solve4(LU, perm, b, x, y):
    """x = A⁻¹ b from the factors of :func:`_factor4` (y: work space of 4)."""
    for row in range(4):
        acc = b[perm[row]]
        for j in range(row):
            acc -= LU[row, j] * y[j]
        y[row] = acc
    for row in range(3, -1, -1):
        acc = y[row]
        for j in range(row + 1, 4):
            acc -= LU[row, j] * x[j]
        x[row] = acc / LU[row, row]


@numba.njit(cache=True, inline="always")
def _stroke(z, v, Sh, sw, i):
    """Stroke f_d and stroke rate of corner i: its row Sh[i] on DOFs 0-3 and sw[i] on wheel 4 + i."""
    f = sw[i] * z[4 + i]
    fd = sw[i] * v[4 + i]
    for m in range(4):
        f += Sh[i, m] * z[m]
        fd += Sh[i, m] * v[m]
    return f, fd


@numba.njit(cache=True, inline="always")
def _regimes(z, v, r, rd, Sh, sw, kt, ct, G, q, unilateral, codes):
    """The branch of every element law at (z, ż): 5 bits per corner. Returns True if a cubic bump
    stop is engaged (the law is then not linear within its branch)."""
    cubic = False
    for i in range(4):
        w = 4 + i
        f, fd = _stroke(z, v, Sh, sw, i)
        code = (1 if fd > 0.0 else 0) + (2 if abs(fd) > q[1] else 0)
        if -f - q[3] > 0.0:
            code += 4
            cubic = cubic or q[5] != 0.0
        if f - q[6] > 0.0:
            code += 8
        if unilateral > 0.0 and kt * (r[i] - z[w]) + ct * (rd[i] - v[w]) < -G[i]:
            code += 16
        codes[i] = code
    return cubic


@numba.njit(cache=True, inline="always")
def _residual(z, v, a, r, rd, M, C0, K0, Sh, sw, k, c, kt, ct, G, q, unilateral, res, kappa, tau, Ts, b1):
    """Residual of the equation of motion at (z, ż, z̈) into ``res``; element tangents into kappa, tau.
    Returns its largest magnitude.

    DOFs 0-3 are the seat and the body (the linear part C₀, K₀ lives there), 4-7 the wheels; the
    stroke row of corner i is Sh[i] on DOFs 0-3 and sw[i] on its wheel 4 + i.
    """
    worst = 0.0
    for j in range(4):
        acc = M[j] * a[j]
        for m in range(4):
            acc += C0[j, m] * v[m] + K0[j, m] * z[m]
        res[j] = acc
    for i in range(4):
        w = 4 + i
        f, fd = _stroke(z, v, Sh, sw, i)
        F, df, dv = suspension_force(f, fd, k[i], c[i], q)
        T, dd, ddd = tyre_force(r[i] - z[w], rd[i] - v[w], kt, ct, G[i], unilateral)
        Ts[i] = T
        kappa[i] = df + b1 * dv
        tau[i] = dd + b1 * ddd
        for m in range(4):
            res[m] += Sh[i, m] * F
        res[w] = M[w] * a[w] + sw[i] * F - T
    for j in range(8):
        worst = max(worst, abs(res[j]))
    return worst


@numba.njit(cache=True, parallel=True)
def newmark_newton(M, C0, K0, S, k, c, G, kt, ct, q, unilateral, r, rd, z0, v0, dt,
                   z_out, v_out, a_out, tyre_out, stop_out, iterations):
    """Step D designs × R realizations (in parallel over the pairs).

    M (D, 8) diagonal masses; C0, K0 (D, 8, 8) the linear part (non-zero on DOFs 0-3 only); S (D, 4, 8)
    stroke rows; k, c (D, 4); G (D, 4); q (D, 8) element parameters; r, rd (R, n, 4) road; z0, v0
    (D, R, 8). Outputs: z, ż, z̈ (D, R, 8, n), tyre forces T (D, R, 4, n), signed stop forces
    (D, R, 4, n), iterations (D, R). Returns, per pair, the first step that did not converge (-1: none).
    """
    D, R, n = M.shape[0], r.shape[0], r.shape[1]
    fail = np.full((D * R, 1), -1, dtype=np.int64)
    b0 = 1.0 / (BETA * dt * dt)
    b1 = GAMMA / (BETA * dt)
    for pair in numba.prange(D * R):
        d = pair // R
        rr = pair % R
        Md, kd, cd, Gd, qd = M[d].copy(), k[d].copy(), c[d].copy(), G[d].copy(), q[d].copy()
        C0d = np.ascontiguousarray(C0[d, :4, :4])
        K0d = np.ascontiguousarray(K0[d, :4, :4])
        Sh = np.empty((4, 4))
        sw = np.empty(4)
        for i in range(4):
            for m in range(4):
                Sh[i, m] = S[d, i, m]
            sw[i] = S[d, i, 4 + i]
        z = z0[d, rr].copy()
        v = v0[d, rr].copy()
        per_dof = np.zeros((5, 8))  # z̈, residual, predictor, previous z̈ and ż
        a, res, zp, ap, vn = per_dof[0], per_dof[1], per_dof[2], per_dof[3], per_dof[4]
        per_corner = np.zeros((6, 4))  # tangents, tyre forces, Newton work space
        kappa, tau, Ts, rhs, work, dz = (per_corner[0], per_corner[1], per_corner[2], per_corner[3],
                                         per_corner[4], per_corner[5])
        A = np.empty((4, 4))
        perm = np.zeros(4, dtype=np.int64)
        cached = np.full(8, np.nan)  # kappa and tau of the factors in A
        codes = np.zeros((2, 4), dtype=np.int64)  # element branches before and after a Newton step
        before, after = codes[0], codes[1]
        scale = TOL_FORCE * max(Gd[0], Gd[1], Gd[2], Gd[3])
        # z̈_0 from equilibrium: the residual at a = 0 is the force to balance
        _residual(z, v, a, r[rr, 0], rd[rr, 0], Md, C0d, K0d, Sh, sw, kd, cd, kt, ct, Gd, qd, unilateral,
                  res, kappa, tau, Ts, b1)
        for j in range(8):
            a[j] = -res[j] / Md[j]
        total = 0
        for step in range(n):
            if step > 0:
                # z_{n+1} = zp + β dt² a_{n+1} with zp = z_n + dt v_n + (1/2 − β) dt² a_n; predictor a_{n+1} = a_n
                for j in range(8):
                    zp[j] = z[j] + dt * v[j] + (0.5 - BETA) * dt * dt * a[j]
                    ap[j] = a[j]
                    vn[j] = v[j]
                    z[j] = zp[j] + BETA * dt * dt * a[j]
                converged = False
                for it in range(MAX_ITERATIONS):
                    total += 1
                    for j in range(8):  # Newmark: z̈ and ż of the iterate
                        a[j] = b0 * (z[j] - zp[j])
                        v[j] = vn[j] + dt * ((1.0 - GAMMA) * ap[j] + GAMMA * a[j])
                    worst = _residual(z, v, a, r[rr, step], rd[rr, step], Md, C0d, K0d, Sh, sw, kd, cd, kt,
                                      ct, Gd, qd, unilateral, res, kappa, tau, Ts, b1)
                    if it > 0 and worst <= scale:  # the residual of the laws at the iterate itself
                        converged = True
                        break
                    cubic = _regimes(z, v, r[rr, step], rd[rr, step], Sh, sw, kt, ct, Gd, qd, unilateral, before)
                    # Newton: J dz = -res. The wheels couple to DOFs 0-3 only through their stroke rows:
                    # eliminate them (a Schur complement), solve 4×4, then back-substitute. The factors
                    # are kept while the tangents are unchanged (piecewise-linear laws within a branch).
                    same = True
                    for i in range(4):
                        same = same and kappa[i] == cached[i] and tau[i] == cached[4 + i]
                    if not same:
                        for j in range(4):
                            for m in range(4):
                                A[j, m] = K0d[j, m] + b1 * C0d[j, m]
                            A[j, j] += b0 * Md[j]
                        for i in range(4):
                            jww = b0 * Md[4 + i] + kappa[i] * sw[i] * sw[i] + tau[i]
                            reduced = kappa[i] * (jww - kappa[i] * sw[i] * sw[i]) / jww
                            for j in range(4):
                                for m in range(4):
                                    A[j, m] += reduced * Sh[i, j] * Sh[i, m]
                            cached[i] = kappa[i]
                            cached[4 + i] = tau[i]
                        _factor4(A, perm)
                    for j in range(4):
                        rhs[j] = -res[j]
                    for i in range(4):
                        jww = b0 * Md[4 + i] + kappa[i] * sw[i] * sw[i] + tau[i]
                        back = kappa[i] * sw[i] * (-res[4 + i]) / jww
                        for j in range(4):
                            rhs[j] -= Sh[i, j] * back
                    _lu_solve4(A, perm, rhs, dz, work)
                    for j in range(4):
                        z[j] += dz[j]
                    for i in range(4):
                        w = 4 + i
                        jww = b0 * Md[w] + kappa[i] * sw[i] * sw[i] + tau[i]
                        coupling = 0.0
                        for m in range(4):
                            coupling += Sh[i, m] * dz[m]
                        z[w] += (-res[w] - kappa[i] * sw[i] * coupling) / jww
                    # Within one branch of piecewise-linear laws this Newton step is exact: if no element
                    # changed branch, the step has converged (its residual is rounding).
                    if not cubic:
                        for j in range(8):
                            a[j] = b0 * (z[j] - zp[j])
                            v[j] = vn[j] + dt * ((1.0 - GAMMA) * ap[j] + GAMMA * a[j])
                        if not _regimes(z, v, r[rr, step], rd[rr, step], Sh, sw, kt, ct, Gd, qd, unilateral,
                                        after):
                            stay = True
                            for i in range(4):
                                stay = stay and before[i] == after[i]
                            if stay:
                                for i in range(4):  # the tyre forces of the converged state, for the output
                                    w = 4 + i
                                    Ts[i] = tyre_force(r[rr, step, i] - z[w], rd[rr, step, i] - v[w], kt, ct, Gd[i],
                                                       unilateral)[0]
                                converged = True
                                break
                if not converged:
                    fail[pair, 0] = step
                    break
            for j in range(8):
                z_out[d, rr, j, step] = z[j]
                v_out[d, rr, j, step] = v[j]
                a_out[d, rr, j, step] = a[j]
            for i in range(4):
                tyre_out[d, rr, i, step] = Ts[i]
                f = _stroke(z, v, Sh, sw, i)[0]  # the stops' share of the element force, for contact statistics
                e_b = -f - qd[3]
                e_r = f - qd[6]
                stop_out[d, rr, i, step] = (-(qd[4] * e_b + qd[5] * e_b ** 3) if e_b > 0.0 else 0.0) \
                    + (qd[7] * e_r if e_r > 0.0 else 0.0)
        iterations[d, rr] = total
    return fail


def casadi_equation_of_motion(design: Design, vehicle: Vehicle):
    """The equation of motion of one design as one CasADi function ``(y, r, ṙ) -> ẏ`` (y = (z, ż), 16;
    r, ṙ the four road inputs), built from the CasADi element laws: the reference for an independent
    integrator (``scipy.integrate.solve_ivp`` in the tests and the benchmarks), with ``jacobian``
    its exact Jacobian in y."""
    import casadi as ca

    from workbench.vehicle import element_laws
    system = system_matrices(design, vehicle)
    C0, K0, S, k, c = (a[0] for a in _linear_part(system, vehicle))
    M, G, q = np.diag(system.M[0]), system.static_load[0], vehicle.element_array()
    laws = element_laws()
    y, r, rd = ca.SX.sym("y", 16), ca.SX.sym("r", 4), ca.SX.sym("rd", 4)
    z, v = y[:8], y[8:]
    force = -ca.DM(C0) @ v - ca.DM(K0) @ z
    for i in range(4):
        s_i = ca.DM(S[i]).T
        force = force - s_i.T * laws.suspension(s_i @ z, s_i @ v, float(k[i]), float(c[i]), ca.DM(q[:8]))[0]
        force[4 + i] += laws.tyre(r[i] - z[4 + i], rd[i] - v[4 + i], vehicle.tyre_stiffness, vehicle.tyre_damping,
                                  float(G[i]), float(q[8]))[0]
    ydot = ca.vertcat(v, force / ca.DM(M))
    return ca.Function("equation_of_motion", [y, r, rd], [ydot]), \
        ca.Function("equation_of_motion_jacobian", [y, r, rd], [ca.jacobian(ydot, y)])


def _element_rows(vehicle: Vehicle, elements: np.ndarray | None, n_designs: int) -> np.ndarray:
    """The (D, 9) element parameters of a batch: ``elements`` or ``vehicle``'s for every design."""
    if elements is None:
        return np.tile(vehicle.element_array(), (n_designs, 1))
    if elements.shape != (n_designs, 9):
        raise ValueError(f"elements of shape {elements.shape} for {n_designs} designs")
    return np.asarray(elements, dtype=float)


def _linear_part(system: SystemMatrices, vehicle: Vehicle):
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


def step_records(system: SystemMatrices, vehicle: Vehicle, r: np.ndarray, rd: np.ndarray, dt: float,
                 z0: np.ndarray | None = None, v0: np.ndarray | None = None,
                 elements: np.ndarray | None = None) -> Records:
    """Step the designs of ``system`` over road inputs r, ṙ (R, 4, n) from z0, ż0 (D, R, 8; default rest).

    ``elements`` (D, 9): per-design element parameters (:func:`workbench.vehicle.vehicle_batch`)
    in place of ``vehicle``'s; their tyre contact is ``vehicle``'s.

    The compiled Newmark-Newton kernel on any input (a sampled road, a road event, a test signal).
    Raises :class:`NumericalError` naming the design, the input and the time of a step that does
    not converge, or of a non-finite state.
    """
    D, R, n = system.n_designs, r.shape[0], r.shape[-1]
    z0 = np.zeros((D, R, 8)) if z0 is None else z0
    v0 = np.zeros((D, R, 8)) if v0 is None else v0
    C0, K0, S, k, c = _linear_part(system, vehicle)
    M = np.ascontiguousarray(np.einsum("dii->di", system.M))
    z_out, v_out, a_out = (np.empty((D, R, 8, n)) for _ in range(3))
    tyre, stops = np.empty((D, R, 4, n)), np.empty((D, R, 4, n))
    iterations = np.zeros((D, R), dtype=np.int64)
    q = _element_rows(vehicle, elements, D)
    fail = newmark_newton(M, C0, K0, S, k, c, np.ascontiguousarray(system.static_load), vehicle.tyre_stiffness,
                          vehicle.tyre_damping, np.ascontiguousarray(q[:, :8]), q[0, 8], np.ascontiguousarray(np.swapaxes(r, 1, 2)),
                          np.ascontiguousarray(np.swapaxes(rd, 1, 2)), np.ascontiguousarray(z0),
                          np.ascontiguousarray(v0), float(dt), z_out, v_out, a_out, tyre, stops, iterations)
    bad = np.flatnonzero(fail[:, 0] >= 0)
    if bad.size:
        d, rr, step = bad[0] // R, bad[0] % R, int(fail[bad[0], 0])
        raise NumericalError(f"the Newton iteration of the nonlinear Newmark step did not converge within "
                             f"{MAX_ITERATIONS} iterations at t = {step * dt:.4g} s (input {rr}) for design "
                             f"{np.array2string(system.designs[d], separator=', ')}")
    if not (np.all(np.isfinite(z_out)) and np.all(np.isfinite(a_out))):
        d = int(np.argmax(~np.isfinite(z_out).all(axis=(1, 2, 3))))
        raise NumericalError(f"the nonlinear Newmark simulation produced NaN or Inf for design "
                             f"{np.array2string(system.designs[d], separator=', ')}")
    return Records(z_out, v_out, a_out, tyre, stops, iterations / max(1, n - 1))


def simulate_nonlinear(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                       vehicle: Vehicle | Sequence[Vehicle] | None = None, seed: int = 0,
                       realizations: int | Sequence[int] = 1,
                       initial: InitialState = "periodic") -> tuple[TimeResponse, Contacts]:
    """Time histories of designs on a (possibly nonlinear) vehicle over seeded road realizations.

    ``initial='periodic'`` starts from the periodic steady state of the linear part of the vehicle
    (:meth:`Vehicle.linear_part`; exact for the linear car), ``'rest'`` from zero. The response's
    ``wheel_load`` is the dynamic tyre force (for the linear car it equals Eqs. 26-29 by the
    wheel's equilibrium) and ``load_factor`` that over G_i. ``vehicle`` may be one per design, if
    they differ in their nonlinear elements only (:func:`workbench.vehicle.vehicle_batch`).
    """
    road = road or Road()
    check_initial(initial)
    x = as_design_array(designs)
    vehicle, elements = vehicle_batch(vehicle, x.shape[0])
    system = system_matrices(x, vehicle)
    sim_road = simulation_road(road, initial)
    profile, random = road_profile_parts(sim_road, wheelbase=vehicle.wheelbase, seed=seed, realizations=realizations)
    n = road.n_samples
    r, rd = profile.displacement[..., :n], profile.velocity[..., :n]
    D, R = system.n_designs, r.shape[0]
    base = dataclasses.replace(road, events=(), random=True)  # the random part, whose periodic state starts
    if initial == "periodic" and not road.random:  # a flat road: its periodic state is rest
        s0 = np.zeros((D, R, 16))
    elif initial == "periodic" and periodic_supported(base, "periodic") is None:
        # The periodic steady state at t = 0 is the first sample of the periodic record: the road's
        # seeded line amplitudes through the recurrence's transfer function (workbench.periodic).
        lines = road_lines(base, vehicle.linear_part(), "newmark")
        Y, rows = responses(system, lines, "state")  # (D, 16, 2F), track-major columns
        a = realization_amplitudes(base, seed, profile.realizations)  # (R, 2, F)
        a = a.reshape(R, -1).T  # (2F, R)
        s0 = np.concatenate([(Y[:, rows["z"]] @ a).real, (Y[:, rows["zdot"]] @ a).real], axis=1)  # (D, 16, R)
        s0 = np.ascontiguousarray(s0.transpose(0, 2, 1))
    elif initial == "periodic":
        B = np.concatenate([system.B_disp, system.B_vel], axis=-1)
        Phi, G0, G1 = newmark_recurrence(system.M, system.C, system.K, B, road.dt)
        u = np.concatenate([random.displacement, random.velocity], axis=1)  # the random part's periodic state
        N = sim_road.period_samples
        s0 = periodic_initial_state(Phi, G0, G1, u[..., :N + 1])
    else:
        s0 = np.zeros((D, R, 16))
    rec = step_records(system, vehicle, r, rd, road.dt, s0[..., :8], s0[..., 8:], elements)
    return _response(system, vehicle, rec, profile.time[:n], profile.realizations, initial,
                     sim_road.period_samples if initial == "periodic" and road.stationary else None)


def respond_nonlinear(system: SystemMatrices, vehicle: Vehicle, profile, dt: float,
                      elements: np.ndarray | None = None) -> tuple[TimeResponse, Contacts]:
    """The nonlinear car from rest over a given :class:`~workbench.road.RoadProfile` (a measured
    profile, a road event): the compiled stepper on any input (``elements``: as :func:`step_records`)."""
    rec = step_records(system, vehicle, profile.displacement, profile.velocity, dt, elements=elements)
    return _response(system, vehicle, rec, profile.time, profile.realizations, "rest", None)


def _response(system: SystemMatrices, vehicle: Vehicle, rec: Records, time: np.ndarray, realizations, initial: str,
              period: int | None) -> tuple[TimeResponse, Contacts]:
    """The :class:`TimeResponse` and :class:`Contacts` of the stepper's records."""
    z_out, v_out, a_out, tyre, stops = rec.z, rec.zdot, rec.zddot, rec.tyre, rec.stops
    q = vehicle.element_array()  # the tyre contact, shared by the batch
    factor = tyre / system.static_load[:, None, :, None]
    stroke = np.matmul(system.stroke[:, None], z_out)
    response = TimeResponse(time, z_out, v_out, a_out, stroke, tyre, factor, factor.mean(axis=-2),
                            system.designs, realizations, initial, period)
    airborne = (tyre <= -system.static_load[:, None, :, None]) if q[8] > 0 else np.zeros(tyre.shape, dtype=bool)
    contacts = Contacts(
        airborne_fraction=airborne.mean(axis=-1),
        lift_offs=(airborne[..., 1:] & ~airborne[..., :-1]).sum(axis=-1) + airborne[..., 0],
        bump_fraction=(stops < 0).mean(axis=-1), rebound_fraction=(stops > 0).mean(axis=-1),
        peak_stop_force=np.abs(stops).max(axis=-1), newton_iterations=rec.iterations_per_step)
    return response, contacts


def contact_states(response: TimeResponse, vehicle: Vehicle) -> dict[str, np.ndarray]:
    """Sample by sample, which element is engaged (bool arrays, shape (D, R, 4, n)): ``airborne``
    (the total tyre force at zero: F_di/G_i at −1, unilateral tyres only), ``bump`` (compression
    beyond the bump stop's gap, −f_d > g_b) and ``rebound`` (extension beyond its gap, f_d > g_r),
    for marking them on time histories."""
    f = response.stroke
    never = np.zeros(f.shape, dtype=bool)
    return {"airborne": response.load_factor <= -1.0 if vehicle.tyre_contact == "unilateral" else never,
            "bump": -f > vehicle.bump_gap if vehicle.bump_gap is not None else never,
            "rebound": f > vehicle.rebound_gap if vehicle.rebound_gap is not None else never}
