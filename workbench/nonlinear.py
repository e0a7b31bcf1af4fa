"""The nonlinear car in the time domain: implicit Newmark with Newton iterations, compiled by numba.

Equation of motion, with the linear part of the model (seat element and masses) and the
element laws of :func:`workbench.elements.element_laws` at the four corners i:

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

import llvmlite.ir
import numpy as np

from workbench._numba import cgutils, in_chunks, numba, types
from workbench.comfort import ComfortMetrics
from workbench.defaults import SEED
from workbench.ride import RideBands
from workbench.errors import InputError, NumericalError
from workbench.objectives import (
    CONTACT_THRESHOLDS, Metrics, PeakMetrics, StrokeMode, check_stroke_mode, comfort_objective, concatenate_fields,
    stroke_objective,
)
from workbench.road import Road, road_profile_parts
from workbench.statics import corner_element_parameters
from workbench.timedomain import InitialState, TimeResponse, check_initial, newmark_recurrence, simulation_road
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


#: The kernels' floating-point contract: a multiply and an add may fuse into one FMA (one rounding
#: instead of two; it halves the latency of the step's chained products). No reassociation and no
#: assumption of finite values: the element laws compare against infinite gaps.
KERNEL_MATH = {"contract"}


@numba.extending.intrinsic
def _stack(typingctx, n, dtype):
    """A pointer to ``n`` (a literal) items of ``dtype`` on the stack of the compiled function.

    The kernels' work arrays (``numba.carray`` views of it) live on the stack instead of the heap:
    the compiler then knows they alias nothing else and keeps them in registers and vectorizes
    the products over them (1.3 to 1.8 times faster steps, ``benchmarks/README.md``). Only for
    arrays that never leave the kernel's body."""
    if not isinstance(n, types.IntegerLiteral) or not isinstance(dtype, types.NumberClass):
        raise numba.core.errors.TypingError("_stack(n, dtype) takes a literal size and a numpy scalar type")
    item = dtype.instance_type

    def codegen(context, builder, signature, args):
        ty = context.get_value_type(item)
        return builder.bitcast(cgutils.alloca_once(builder, llvmlite.ir.ArrayType(ty, n.literal_value)),
                               ty.as_pointer())
    return types.CPointer(item)(n, dtype), codegen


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
    """LU factors of a 4×4 matrix in place, with partial pivoting (row order in ``perm``); the
    diagonal of U holds its reciprocals (the solve multiplies)."""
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
    for col in range(4):
        A[col, col] = 1.0 / A[col, col]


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
        x[row] = acc * LU[row, row]


@numba.njit(cache=True, inline="always")
def _copy(source, target):
    """target[...] = source for 2-D arrays, written out (array assignment costs seconds of compile time)."""
    for i in range(source.shape[0]):
        for j in range(source.shape[1]):
            target[i, j] = source[i, j]


@numba.njit(cache=True, inline="always")
def _stroke_rows(S, d, Sh, sw):
    """The stroke rows of design d split as :func:`_stroke` reads them, into Sh (4 × 4) and sw (4):
    Sh[i] on DOFs 0-3 and sw[i] on corner i's wheel 4 + i."""
    for i in range(4):
        for m in range(4):
            Sh[i, m] = S[d, i, m]
        sw[i] = S[d, i, 4 + i]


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
def _branch(f, fd, q, lifted):
    """The branch of corner i's element laws at stroke f, rate ḟ: a bit each for rebound (only if the
    damper is asymmetric), beyond the knee, bump stop, rebound stop and lift-off; and whether a cubic
    bump stop is engaged (the law is then not linear within its branch)."""
    code = (1 if q[0] != 1.0 and fd > 0.0 else 0) + (2 if abs(fd) > q[1] else 0)
    cubic = False
    if -f - q[3] > 0.0:
        code += 4
        cubic = q[5] != 0.0
    if f - q[6] > 0.0:
        code += 8
    if lifted:
        code += 16
    return code, cubic


@numba.njit(cache=True, inline="always")
def _stop_force(f, q):
    """The stops' share of the suspension force at stroke f: < 0 bump (compression), > 0 rebound."""
    e_b = -f - q[3]
    e_r = f - q[6]
    return (-(q[4] * e_b + q[5] * e_b ** 3) if e_b > 0.0 else 0.0) + (q[7] * e_r if e_r > 0.0 else 0.0)


@numba.njit(cache=True, inline="always")
def _state(z, v, a, zp, vn, ap, b0, dt):
    """z̈ and ż of the Newmark iterate z_{n+1}: z̈ = (z − zp)/(β dt²), ż = ż_n + dt((1 − γ) z̈_n + γ z̈)."""
    for j in range(8):
        a[j] = b0 * (z[j] - zp[j])
        v[j] = vn[j] + dt * ((1.0 - GAMMA) * ap[j] + GAMMA * a[j])


@numba.njit(cache=True, inline="always")
def _residual(z, v, a, r, rd, M, C0, K0, Sh, sw, k, c, kt, ct, G, q, P, unilateral, res, kappa, tau, Ts, b1, codes):
    """Residual of the equation of motion at (z, ż, z̈) into ``res``; element tangents into kappa, tau;
    tyre forces into Ts; the branch of every element law into ``codes`` (a bit each for rebound,
    beyond the knee, bump stop, rebound stop and lift-off). Returns the residual's largest
    magnitude and whether a cubic bump stop is engaged (the law is then not linear in its branch).

    DOFs 0-3 are the seat and the body (the linear part C₀, K₀ lives there), 4-7 the wheels; the
    stroke row of corner i is Sh[i] on DOFs 0-3 and sw[i] on its wheel 4 + i; q[i] its element
    parameters and P[i] its stops' force at rest (the laden position, :mod:`workbench.statics`).
    """
    cubic = False
    for j in range(4):
        acc = M[j] * a[j]
        for m in range(4):
            acc += C0[j, m] * v[m] + K0[j, m] * z[m]
        res[j] = acc
    for i in range(4):
        w = 4 + i
        f, fd = _stroke(z, v, Sh, sw, i)
        F, df, dv = suspension_force(f, fd, k[i], c[i], q[i])
        F -= P[i]
        delta, delta_dot = r[i] - z[w], rd[i] - v[w]
        T, dd, ddd = tyre_force(delta, delta_dot, kt, ct, G[i], unilateral)
        Ts[i] = T
        kappa[i] = df + b1 * dv
        tau[i] = dd + b1 * ddd
        for m in range(4):
            res[m] += Sh[i, m] * F
        res[w] = M[w] * a[w] + sw[i] * F - T
        codes[i], engaged = _branch(f, fd, q[i], unilateral > 0.0 and dd == 0.0)  # a clipped tyre has no tangent
        cubic = cubic or engaged
    worst = 0.0
    for j in range(8):
        worst = max(worst, abs(res[j]))
    return worst, cubic


@numba.njit(cache=True, inline="always")
def _same_branches(z, v, r, rd, Sh, sw, kt, ct, G, q, unilateral, codes):
    """Whether every element law at (z, ż) is in the branch ``codes`` recorded (and no cubic stop is
    engaged); the tyre forces are not needed here."""
    for i in range(4):
        w = 4 + i
        f, fd = _stroke(z, v, Sh, sw, i)
        code, cubic = _branch(f, fd, q[i], unilateral > 0.0 and kt * (r[i] - z[w]) + ct * (rd[i] - v[w]) < -G[i])
        if cubic or code != codes[i]:
            return False
    return True


#: Entries of the Newton kernel's table of factors, indexed by the corners' branches (a power of two).
#: On the class D benchmark a design-realization visits about 320 combinations of the four corners'
#: branches: 64 entries rebuilt the factors 0.40 times a step, 256 0.18 and 1 024 0.11 (8-10 %
#: faster steps than 64), for 256 kB of the kernel thread's stack.
FACTOR_SLOTS = 1024
_SLOT_BITS = FACTOR_SLOTS.bit_length() - 1
_SLOTS_4, _SLOTS_8, _SLOTS_16 = 4 * FACTOR_SLOTS, 8 * FACTOR_SLOTS, 16 * FACTOR_SLOTS  # the table's sizes, as literals


@numba.njit(cache=True, inline="always")
def _factor_slot(codes):
    """The table entry of the four corners' branch codes (5 bits each): a multiplicative hash."""
    key = codes[0] | (codes[1] << 5) | (codes[2] << 10) | (codes[3] << 15)
    return ((key * 2654435761) & 0xFFFFFFFF) >> (32 - _SLOT_BITS)  # the top bits of a 32-bit product


# Per design-realization statistics the kernel accumulates (columns of its ``stats`` output): sums
# over the record's samples of squares (z, ż, z̈ of the 8 DOFs, the 4 strokes, the four-wheel mean
# of F_di/G_i and of |F_di/G_i|), extremes, and sample counts of the contact states.
ST_Z, ST_ZDOT, ST_ZDDOT, ST_STROKE = 0, 8, 16, 24
ST_MEAN_FACTOR, ST_MEAN_ABS_FACTOR = 28, 29
ST_PEAK_FACTOR, ST_STROKE_MAX, ST_STROKE_MIN, ST_PEAK_TYRE = 30, 34, 38, 42
ST_AIRBORNE, ST_LIFT_OFFS, ST_BUMP, ST_REBOUND, ST_PEAK_STOP = 46, 50, 54, 58, 62
ST_CONTACT = 66  # 4 wheels for each contact-force threshold of objectives.CONTACT_THRESHOLDS
_CONTACT_LEVELS = tuple(c - 1.0 for c in CONTACT_THRESHOLDS)  # F/G at or below which the contact force is c G
N_STATS = ST_CONTACT + 4 * len(CONTACT_THRESHOLDS)


@numba.njit(cache=True, inline="always")
def _start_statistics(st):
    """Statistics before the first sample: sums and counts 0, maxima −∞, minima +∞ (see ``ST_*``)."""
    for j in range(N_STATS):
        st[j] = 0.0
    for i in range(4):
        st[ST_STROKE_MAX + i] = -np.inf
        st[ST_STROKE_MIN + i] = np.inf


@numba.njit(cache=True, inline="always")
def _accumulate(st, z, v, a, Ts, Sh, sw, G, q, unilateral, stops, airborne_before):
    """Add one sample to the statistics ``st`` (see ``ST_*``); returns the wheels' airborne bits.
    q (4, 8): each corner's element parameters; ``stops``: whether the vehicle has a bump or rebound stop. F/G by division, as the records' (a
    clipped tyre's −G/G is exactly −1)."""
    for j in range(8):
        st[ST_Z + j] += z[j] * z[j]
        st[ST_ZDOT + j] += v[j] * v[j]
        st[ST_ZDDOT + j] += a[j] * a[j]
    mean, mean_abs, airborne = 0.0, 0.0, 0
    for i in range(4):
        f = _stroke(z, v, Sh, sw, i)[0]
        st[ST_STROKE + i] += f * f
        st[ST_STROKE_MAX + i] = max(st[ST_STROKE_MAX + i], f)
        st[ST_STROKE_MIN + i] = min(st[ST_STROKE_MIN + i], f)
        lf = Ts[i] / G[i]
        mean += lf
        mean_abs += abs(lf)
        st[ST_PEAK_FACTOR + i] = max(st[ST_PEAK_FACTOR + i], abs(lf))
        for t in range(len(_CONTACT_LEVELS)):
            if lf <= _CONTACT_LEVELS[t]:
                st[ST_CONTACT + 4 * t + i] += 1.0
        st[ST_PEAK_TYRE + i] = max(st[ST_PEAK_TYRE + i], abs(Ts[i]))
        if unilateral > 0.0 and Ts[i] <= -G[i]:
            airborne |= 1 << i
            st[ST_AIRBORNE + i] += 1.0
            if not (airborne_before >> i) & 1:
                st[ST_LIFT_OFFS + i] += 1.0
        if stops:
            stop = _stop_force(f, q[i])
            if stop < 0.0:
                st[ST_BUMP + i] += 1.0
            elif stop > 0.0:
                st[ST_REBOUND + i] += 1.0
            st[ST_PEAK_STOP + i] = max(st[ST_PEAK_STOP + i], abs(stop))
    st[ST_MEAN_FACTOR] += 0.0625 * mean * mean  # (Σ/4)²
    st[ST_MEAN_ABS_FACTOR] += 0.0625 * mean_abs * mean_abs
    return airborne


@numba.njit(cache=True, nogil=True, fastmath=KERNEL_MATH)
def _newton_pairs(lo, hi, fail, M, C0, K0, S, k, c, G, kt, ct, q, P, unilateral, r, rd, z0, v0, dt, records,
                  accelerations, z_out, v_out, a_out, tyre_out, stop_out, acc_out, stats, final, iterations):
    """The pairs lo to hi - 1 of :func:`newmark_newton`, serially, without the GIL."""
    R, n = r.shape[0], r.shape[1]
    b0 = 1.0 / (BETA * dt * dt)
    b1 = GAMMA / (BETA * dt)
    for pair in range(lo, hi):
        d = pair // R
        rr = pair % R
        # work arrays on the stack (see _stack)
        per_dof = numba.carray(_stack(64, np.float64), (8, 8))  # z, ż, z̈, residual, predictor, z̈_n, ż_n, M
        z, v, a, res, zp, ap, vn, Md = (per_dof[0], per_dof[1], per_dof[2], per_dof[3], per_dof[4], per_dof[5],
                                        per_dof[6], per_dof[7])
        per_dof[:] = 0.0
        z[:], v[:], Md[:] = z0[d, rr], v0[d, rr], M[d]
        # tangents, tyre forces, Newton work space, springs, dampings, static loads
        per_corner = numba.carray(_stack(36, np.float64), (9, 4))
        kappa, tau, Ts, rhs, work, dz, kd, cd, Gd = (per_corner[0], per_corner[1], per_corner[2], per_corner[3],
                                                     per_corner[4], per_corner[5], per_corner[6], per_corner[7],
                                                     per_corner[8])
        per_corner[:] = 0.0
        kd[:], cd[:], Gd[:] = k[d], c[d], G[d]
        qd = numba.carray(_stack(32, np.float64), (4, 8))  # each corner's element parameters
        Pd = numba.carray(_stack(4, np.float64), 4)  # and its stops' force at rest
        for i in range(4):
            Pd[i] = P[d, i]
            for j in range(8):
                qd[i, j] = q[d, i, j]
        square = numba.carray(_stack(48, np.float64), (3, 4, 4))  # C₀, K₀ on DOFs 0-3, stroke rows
        C0d, K0d, Sh = square[0], square[1], square[2]
        C0d[:], K0d[:] = C0[d, :4, :4], K0[d, :4, :4]
        sw = numba.carray(_stack(4, np.float64), 4)
        _stroke_rows(S, d, Sh, sw)
        # the table of Newton factors (see _factor_slot): LU of the 4 × 4 matrix, its row order, the wheels'
        # 1 / Schur diagonal and the tangents kappa, tau they were built with (NaN: none yet)
        factors = numba.carray(_stack(_SLOTS_16, np.float64), (FACTOR_SLOTS, 4, 4))
        pivots = numba.carray(_stack(_SLOTS_4, np.int64), (FACTOR_SLOTS, 4))
        inverse_wheel = numba.carray(_stack(_SLOTS_4, np.float64), (FACTOR_SLOTS, 4))
        tangents = numba.carray(_stack(_SLOTS_8, np.float64), (FACTOR_SLOTS, 8))
        tangents[:] = np.nan
        codes = numba.carray(_stack(4, np.int64), 4)  # element branches at the Newton step's linearization point
        codes[:] = 0
        st = numba.carray(_stack(N_STATS, np.float64), N_STATS)
        _start_statistics(st)
        stops = False
        for i in range(4):
            stops = stops or qd[i, 3] < np.inf or qd[i, 6] < np.inf
        scale = TOL_FORCE * max(Gd[0], Gd[1], Gd[2], Gd[3])
        # z̈_0 from equilibrium: the residual at a = 0 is the force to balance
        _residual(z, v, a, r[rr, 0], rd[rr, 0], Md, C0d, K0d, Sh, sw, kd, cd, kt, ct, Gd, qd, Pd, unilateral,
                  res, kappa, tau, Ts, b1, codes)
        for j in range(8):
            a[j] = -res[j] / Md[j]
        total = 0
        airborne = 0
        for step in range(n):
            if step > 0:
                ri, rdi = r[rr, step], rd[rr, step]
                # z_{n+1} = zp + β dt² a_{n+1} with zp = z_n + dt v_n + (1/2 − β) dt² a_n; predictor a_{n+1} = a_n
                for j in range(8):
                    zp[j] = z[j] + dt * v[j] + (0.5 - BETA) * dt * dt * a[j]
                    ap[j] = a[j]
                    vn[j] = v[j]
                    z[j] = zp[j] + BETA * dt * dt * a[j]
                converged = False
                for it in range(MAX_ITERATIONS):
                    total += 1
                    _state(z, v, a, zp, vn, ap, b0, dt)
                    worst, cubic = _residual(z, v, a, ri, rdi, Md, C0d, K0d, Sh, sw, kd, cd, kt, ct, Gd, qd, Pd,
                                             unilateral, res, kappa, tau, Ts, b1, codes)
                    if it > 0 and worst <= scale:  # the residual of the laws at the iterate itself
                        converged = True
                        break
                    # Newton: J dz = -res. The wheels couple to DOFs 0-3 only through their stroke rows:
                    # eliminate them (a Schur complement), solve 4×4, then back-substitute. The factors
                    # depend on the tangents alone, which are constant within a branch of piecewise-linear
                    # laws: they are kept in a table indexed by the four corners' branches, and rebuilt
                    # only when the tangents found there differ (another branch on the slot, a cubic stop).
                    slot = _factor_slot(codes)
                    A, perm, jww, cached = factors[slot], pivots[slot], inverse_wheel[slot], tangents[slot]
                    same = True
                    for i in range(4):
                        same = same and kappa[i] == cached[i] and tau[i] == cached[4 + i]
                    if not same:
                        for j in range(4):
                            for m in range(4):
                                A[j, m] = K0d[j, m] + b1 * C0d[j, m]
                            A[j, j] += b0 * Md[j]
                        for i in range(4):
                            jww[i] = 1.0 / (b0 * Md[4 + i] + kappa[i] * sw[i] * sw[i] + tau[i])  # its reciprocal
                            reduced = kappa[i] * (1.0 - kappa[i] * sw[i] * sw[i] * jww[i])
                            for j in range(4):
                                for m in range(4):
                                    A[j, m] += reduced * Sh[i, j] * Sh[i, m]
                            cached[i] = kappa[i]
                            cached[4 + i] = tau[i]
                        _factor4(A, perm)
                    for j in range(4):
                        rhs[j] = -res[j]
                    for i in range(4):
                        back = kappa[i] * sw[i] * (-res[4 + i]) * jww[i]
                        for j in range(4):
                            rhs[j] -= Sh[i, j] * back
                    _lu_solve4(A, perm, rhs, dz, work)
                    for j in range(4):
                        z[j] += dz[j]
                    for i in range(4):
                        w = 4 + i
                        coupling = 0.0
                        for m in range(4):
                            coupling += Sh[i, m] * dz[m]
                        z[w] += (-res[w] - kappa[i] * sw[i] * coupling) * jww[i]
                    # Within one branch of piecewise-linear laws this Newton step is exact: if no element
                    # changed branch, the step has converged (its residual is rounding).
                    if not cubic:
                        _state(z, v, a, zp, vn, ap, b0, dt)
                        if _same_branches(z, v, ri, rdi, Sh, sw, kt, ct, Gd, qd, unilateral, codes):
                            for i in range(4):  # the tyre forces of the converged state
                                w = 4 + i
                                Ts[i] = tyre_force(ri[i] - z[w], rdi[i] - v[w], kt, ct, Gd[i], unilateral)[0]
                            converged = True
                            break
                if not converged:
                    fail[pair, 0] = step
                    break
            airborne = _accumulate(st, z, v, a, Ts, Sh, sw, Gd, qd, unilateral, stops, airborne)
            if accelerations:
                acc_out[d, rr, 0, step] = a[0]
                acc_out[d, rr, 1, step] = a[2]
                acc_out[d, rr, 2, step] = a[3]
                if acc_out.shape[2] > 3:  # the body's heave, for the ride bands
                    acc_out[d, rr, 3, step] = a[1]
            if records:
                for j in range(8):
                    z_out[d, rr, j, step] = z[j]
                    v_out[d, rr, j, step] = v[j]
                    a_out[d, rr, j, step] = a[j]
                for i in range(4):
                    tyre_out[d, rr, i, step] = Ts[i]
                    stop_out[d, rr, i, step] = _stop_force(_stroke(z, v, Sh, sw, i)[0], qd[i])
        for j in range(8):
            final[d, rr, j] = z[j]
            final[d, rr, 8 + j] = v[j]
        for j in range(N_STATS):
            stats[d, rr, j] = st[j]
        iterations[d, rr] = total


def newmark_newton(M, C0, K0, S, k, c, G, kt, ct, q, P, unilateral, r, rd, z0, v0, dt, records, accelerations,
                   z_out, v_out, a_out, tyre_out, stop_out, acc_out, stats, final, iterations):
    """Step D designs × R realizations (in parallel over the pairs).

    M (D, 8) diagonal masses; C0, K0 (D, 8, 8) the linear part (non-zero on DOFs 0-3 only); S (D, 4, 8)
    stroke rows; k, c (D, 4); G (D, 4); q (D, 4, 8) each corner's element parameters and P (D, 4) its
    stops' force at rest (:func:`workbench.statics.corner_element_parameters`); r, rd (R, n, 4) road; z0, v0
    (D, R, 8). Outputs, always: ``stats`` (D, R, N_STATS), the state (z, ż) after the last step
    ``final`` (D, R, 16), Newton ``iterations`` (D, R); with ``accelerations``: z̈ of the seat, pitch
    and roll ``acc_out`` (D, R, 3, n); with ``records``: z, ż, z̈ (D, R, 8, n), tyre forces T
    (D, R, 4, n), signed stop forces (D, R, 4, n). Returns, per pair, the first step that did not
    converge (-1: none).
    """
    fail = np.full((M.shape[0] * r.shape[0], 1), -1, dtype=np.int64)
    in_chunks(_newton_pairs, len(fail), fail, M, C0, K0, S, k, c, G, kt, ct, q, P, unilateral, r, rd, z0, v0, dt,
                records, accelerations, z_out, v_out, a_out, tyre_out, stop_out, acc_out, stats, final, iterations)
    return fail


@numba.njit(cache=True, nogil=True, fastmath=KERNEL_MATH)
def _linear_pairs(lo, hi, KhatT, CT, K, M, S, G, kt, ct, r, rd, first, n, period, s0, dt, statistics, accelerations,
                  acc_out, stats, final):
    """The pairs lo to hi - 1 of :func:`linear_newmark`, serially, without the GIL."""
    R = r.shape[0]
    b0, b1, b2 = 4.0 / (dt * dt), 2.0 / dt, 4.0 / dt
    no_stops = np.empty((4, 8))  # the linear car's element laws, at each corner
    for i in range(4):
        no_stops[i, 0], no_stops[i, 1], no_stops[i, 2], no_stops[i, 3] = 1.0, np.inf, 1.0, np.inf
        no_stops[i, 4], no_stops[i, 5], no_stops[i, 6], no_stops[i, 7] = 0.0, 0.0, np.inf, 0.0
    for pair in range(lo, hi):
        d = pair // R
        rr = pair % R
        Kh, Cd = numba.carray(_stack(64, np.float64), (8, 8)), numba.carray(_stack(64, np.float64), (8, 8))
        Kh[:], Cd[:] = KhatT[d], CT[d]
        Sh, sw = numba.carray(_stack(16, np.float64), (4, 4)), numba.carray(_stack(4, np.float64), 4)
        _stroke_rows(S, d, Sh, sw)
        per_dof = numba.carray(_stack(48, np.float64), (6, 8))  # z, ż, z̈, right-hand side, work, masses
        z, v, a, rhs, w, Md = per_dof[0], per_dof[1], per_dof[2], per_dof[3], per_dof[4], per_dof[5]
        z[:], v[:], Md[:] = s0[d, rr, :8], s0[d, rr, 8:], M[d]
        per_corner = numba.carray(_stack(8, np.float64), (2, 4))  # tyre forces, static loads
        Ts, Gd = per_corner[0], per_corner[1]
        Gd[:] = G[d]
        st = numba.carray(_stack(N_STATS, np.float64), N_STATS)
        _start_statistics(st)
        ru, rdu = r[rr], rd[rr]
        j0 = first[d] % period
        for i in range(8):  # z̈_0 by equilibrium
            acc = kt * ru[i - 4, j0] + ct * rdu[i - 4, j0] if i >= 4 else 0.0
            for j in range(8):
                acc -= Cd[j, i] * v[j] + K[d, i, j] * z[j]
            a[i] = acc / Md[i]
        k = j0 - 1
        for step in range(n[d]):
            k = k + 1 if k + 1 < period else 0  # the road's sample
            if step > 0:
                for i in range(8):
                    w[i] = b1 * z[i] + v[i]
                    rhs[i] = Md[i] * (b0 * z[i] + b2 * v[i] + a[i])
                for i in range(4):
                    rhs[4 + i] += kt * ru[i, k] + ct * rdu[i, k]
                for j in range(8):
                    wj = w[j]
                    for i in range(8):
                        rhs[i] += Cd[j, i] * wj
                for i in range(8):
                    w[i] = 0.0
                for j in range(8):
                    rj = rhs[j]
                    for i in range(8):
                        w[i] += Kh[j, i] * rj
                for i in range(8):
                    dz = w[i] - z[i]
                    a[i] = b0 * dz - b2 * v[i] - a[i]
                    v[i] = b1 * dz - v[i]
                    z[i] = w[i]
            if not statistics:
                continue
            for i in range(4):
                Ts[i] = kt * (ru[i, k] - z[4 + i]) + ct * (rdu[i, k] - v[4 + i])
            _accumulate(st, z, v, a, Ts, Sh, sw, Gd, no_stops, 0.0, False, 0)
            if accelerations:
                acc_out[d, rr, 0, step] = a[0]
                acc_out[d, rr, 1, step] = a[2]
                acc_out[d, rr, 2, step] = a[3]
                if acc_out.shape[2] > 3:  # the body's heave, for the ride bands
                    acc_out[d, rr, 3, step] = a[1]
        for j in range(8):
            final[d, rr, j] = z[j]
            final[d, rr, 8 + j] = v[j]
        for j in range(N_STATS):
            stats[d, rr, j] = st[j]


def linear_newmark(KhatT, CT, K, M, S, G, kt, ct, r, rd, first, n, period, s0, dt, statistics, accelerations,
                   acc_out, stats, final):
    """The linear car's Newmark step (β = 1/4, γ = 1/2) in its effective-stiffness form, for D designs ×
    R realizations in parallel over the pairs:

        K̂ z_{n+1} = P_{n+1} + M (b₀ z_n + (4/dt) ż_n + z̈_n) + C (b₁ z_n + ż_n),   K̂ = K + b₁ C + b₀ M,
        ż_{n+1} = b₁ (z_{n+1} − z_n) − ż_n,   z̈_{n+1} = b₀ (z_{n+1} − z_n) − (4/dt) ż_n − z̈_n,

    with b₀ = 4/dt², b₁ = 2/dt: the recurrence of :func:`workbench.timedomain.newmark_recurrence`
    rearranged (two 8 × 8 products a step instead of its 16 × 16 and input matrices).

    KhatT (D, 8, 8) K̂⁻¹ transposed and CT (D, 8, 8) C transposed (the products then run down
    contiguous columns); K (D, 8, 8) for z̈_0 by equilibrium; M (D, 8) diagonal masses; S (D, 4, 8)
    stroke rows; G (D, 4) static wheel loads; k_t, c_t the tyre, whose force P = k_t r + c_t ṙ on the
    wheels is the road's input; r, rd (R, 4, ·) the road at the four wheels, of which design d steps
    the n[d] samples from first[d] on, modulo ``period`` (a pre-roll wraps around the road's period);
    s0 (D, R, 16). Outputs as :func:`newmark_newton`'s ``stats``, ``final``, ``acc_out``; without
    ``statistics`` only ``final`` (a pre-roll).
    """
    in_chunks(_linear_pairs, KhatT.shape[0] * r.shape[0], KhatT, CT, K, M, S, G, kt, ct, r, rd, first, n, period,
                s0, dt, statistics, accelerations, acc_out, stats, final)


def casadi_equation_of_motion(design: Design, vehicle: Vehicle):
    """The equation of motion of one design as one CasADi function ``(y, r, ṙ) -> ẏ`` (y = (z, ż), 16;
    r, ṙ the four road inputs), built from the CasADi element laws: the reference for an independent
    integrator (``scipy.integrate.solve_ivp`` in the tests and the benchmarks), with ``jacobian``
    its exact Jacobian in y."""
    import casadi as ca

    from workbench.elements import element_laws
    system = system_matrices(design, vehicle)
    C0, K0, S, k, c = (a[0] for a in _linear_part(system, vehicle))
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


@dataclass(frozen=True)
class _Stepped:
    """What one call of the kernel returns (see :func:`newmark_newton`)."""

    stats: np.ndarray  # (D, R, N_STATS)
    final: np.ndarray  # (D, R, 16)
    accelerations: np.ndarray  # (D, R, 3, n): seat, pitch, roll (and heave: 4 rows); empty if not asked for
    iterations_per_step: np.ndarray  # (D, R): mean Newton iterations per step
    records: Records | None


def _step(system: SystemMatrices, vehicle: Vehicle, r: np.ndarray, rd: np.ndarray, dt: float,
          z0: np.ndarray | None, v0: np.ndarray | None, elements: np.ndarray | None, *,
          records: bool, accelerations: bool, heave: bool = False) -> _Stepped:
    """Run the kernel over road inputs r, ṙ (R, 4, n) from z0, ż0 (D, R, 8; default rest)."""
    D, R, n = system.n_designs, r.shape[0], r.shape[-1]
    z0 = np.zeros((D, R, 8)) if z0 is None else z0
    v0 = np.zeros((D, R, 8)) if v0 is None else v0
    C0, K0, S, k, c = _linear_part(system, vehicle)
    M = np.ascontiguousarray(np.einsum("dii->di", system.M))
    empty = np.empty((0, 0, 0, 0))
    z_out, v_out, a_out = (np.empty((D, R, 8, n)) if records else empty for _ in range(3))
    tyre, stops = (np.empty((D, R, 4, n)) if records else empty for _ in range(2))
    acc = np.empty((D, R, 4 if heave else 3, n)) if accelerations else empty
    stats, final = np.empty((D, R, N_STATS)), np.empty((D, R, 16))
    iterations = np.zeros((D, R), dtype=np.int64)
    q = _element_rows(vehicle, elements, D)
    fail = newmark_newton(M, C0, K0, S, k, c, np.ascontiguousarray(system.static_load), vehicle.tyre_stiffness,
                          vehicle.tyre_damping, np.ascontiguousarray(corner_element_parameters(q, system.static_stroke)),
                          np.ascontiguousarray(system.static_stop_force), q[0, 8],
                          np.ascontiguousarray(np.swapaxes(r, 1, 2)), np.ascontiguousarray(np.swapaxes(rd, 1, 2)),
                          np.ascontiguousarray(z0), np.ascontiguousarray(v0), float(dt), records, accelerations,
                          z_out, v_out, a_out, tyre, stops, acc, stats, final, iterations)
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
    return _Stepped(stats, final, acc, per_step,
                    Records(z_out, v_out, a_out, tyre, stops, per_step) if records else None)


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
    return _step(system, vehicle, r, rd, dt, z0, v0, elements, records=True, accelerations=False).records


#: The periodic start's pre-roll runs until the transient it starts from rest has decayed below this
#: fraction of the state (the norm of the recurrence's power, :func:`preroll_lengths`): far below the
#: 1e-10 to which the engines must agree.
PREROLL_TOLERANCE = 1e-13
#: Longest pre-roll, in road periods: beyond it a mode is (nearly) undamped over a period, and the
#: periodic state is ill-defined (as :func:`workbench.timedomain.periodic_initial_state` refuses it).
PREROLL_MAX_PERIODS = 20


def _step_linear(system: SystemMatrices, vehicle: Vehicle, r: np.ndarray, rd: np.ndarray, dt: float,
                 s0: np.ndarray | None, *, statistics: bool, accelerations: bool, first: np.ndarray | None = None,
                 steps: np.ndarray | None = None, period: int | None = None, heave: bool = False) -> _Stepped:
    """The compiled linear recurrence over road inputs r, ṙ (R, 4, n) from s0 (D, R, 16; default rest):
    the linear car's counterpart of :func:`_step` (one linear solve per step, no Newton iteration).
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
    return _Stepped(stats, final, acc, np.ones((D, R)), None)


@numba.njit(cache=True, fastmath=KERNEL_MATH)
def _product(A, B, out):
    """out = A B for square matrices, written out (numba's BLAS binding takes seconds to compile)."""
    m = A.shape[0]
    for i in range(m):
        for j in range(m):
            out[i, j] = 0.0
        for k in range(m):
            a = A[i, k]
            for j in range(m):
                out[i, j] += a * B[k, j]


@numba.njit(cache=True)
def _frobenius(A):
    """‖A‖_F."""
    total = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            total += A[i, j] * A[i, j]
    return np.sqrt(total)


@numba.njit(cache=True)
def _decay_steps(Phi, tolerance, longest):
    """Per stacked matrix Φ (D, m, m): the smallest n with ‖Φⁿ‖_F ≤ ``tolerance`` where the norm
    decreases with n, and in any case an n at which it holds (checked, not assumed); −1 if none is
    found within ``longest`` steps. Squaring gives Φ^(2^k) up to the first K that is small enough;
    bisection over the lower bits then finds the last n < 2^K that is not, and n + 1 is checked.
    Serial, about 20 µs a design; no array assignment, which would cost seconds of compile time."""
    D, m = Phi.shape[0], Phi.shape[1]
    out = np.full(D, -1, dtype=np.int64)
    squarings = 1
    while (1 << (squarings - 1)) < longest:
        squarings += 1
    powers = np.empty((squarings, m, m))  # Φ^(2^k)
    Q, trial = np.empty((m, m)), np.empty((m, m))
    for d in range(D):
        _copy(Phi[d], powers[0])
        K = -1
        for k in range(squarings):
            if k > 0:
                _product(powers[k - 1], powers[k - 1], powers[k])
            if _frobenius(powers[k]) <= tolerance:
                K = k
                break
        if K <= 0:
            out[d] = 1 if K == 0 else -1
            continue
        _copy(powers[K - 1], Q)  # the norm at 2^(K-1) is above the tolerance
        n = 1 << (K - 1)
        for j in range(K - 2, -1, -1):
            _product(Q, powers[j], trial)
            if _frobenius(trial) > tolerance:
                _copy(trial, Q)
                n += 1 << j
        _product(Q, Phi[d], trial)
        out[d] = n + 1 if _frobenius(trial) <= tolerance else 1 << K
    return out


def preroll_lengths(system: SystemMatrices, dt: float, period: int) -> np.ndarray:
    """Steps after which a start from rest has forgotten its initial state to ``PREROLL_TOLERANCE``,
    per design: an n with ‖Φⁿ‖_F ≤ tolerance, Φ the linear part's Newmark recurrence (the Frobenius
    norm bounds the free response's gain on any state), the smallest where the norm decays
    monotonically (:func:`_decay_steps`: by squaring and bisection, checked at the n it returns)."""
    B = np.concatenate([system.B_disp, system.B_vel], axis=-1)
    Phi = newmark_recurrence(system.M, system.C, system.K, B, dt)[0]
    n = _decay_steps(np.ascontiguousarray(Phi), PREROLL_TOLERANCE, PREROLL_MAX_PERIODS * period)
    if np.any(n < 0):
        raise NumericalError("the periodic initial state is ill-defined: the free response of the linear part "
                             f"does not decay over {PREROLL_MAX_PERIODS} road periods (a mode is (nearly) "
                             "undamped); use initial='rest'")
    return n


def periodic_start(system: SystemMatrices, vehicle: Vehicle, random, period: int, dt: float) -> np.ndarray:
    """The periodic steady state (z, ż) at t = 0 of the linear part of ``vehicle`` (D, R, 16) on the
    periodic road inputs ``random`` (a :class:`~workbench.road.RoadProfile` holding at least one period).

    The state at t = 0 of a periodic record is its state at t = N dt. The linear part stepped from
    rest over the ``preroll_lengths`` samples of the period before it (wrapped around as often as
    needed) reaches it to ``PREROLL_TOLERANCE``: the transient of the rest start is the free
    response Φⁿ s, decayed. The same recurrence as the periodic engine's transfer-function start,
    for the cost of stepping a few seconds of the compiled linear recurrence (``tests/test_nonlinear.py``
    compares them).
    """
    n = preroll_lengths(system, dt, period)
    first = np.mod(period - n, period)
    return _step_linear(system, vehicle.linear_part(), random.displacement[..., :period], random.velocity[..., :period],
                        dt, None, statistics=False, accelerations=False, first=first, steps=n + 1,
                        period=period).final


def _initial_states(system: SystemMatrices, vehicle: Vehicle, road: Road, initial: str, random, period) -> np.ndarray:
    """z, ż at t = 0 (D, R, 16): rest, or the periodic state of the linear part on the random part of
    the road (a flat road's periodic state is rest)."""
    D, R = system.n_designs, random.displacement.shape[0]
    if initial != "periodic" or not road.random:
        return np.zeros((D, R, 16))
    return periodic_start(system, vehicle, random, period, road.dt)


def _prepare(designs, road: Road | None, vehicle, seed: int, realizations, initial: str):
    """The batch, its system, the road inputs r, ṙ of the record and the initial states."""
    road = road or Road()
    check_initial(initial)
    x = as_design_array(designs)
    vehicle, elements = vehicle_batch(vehicle, x.shape[0])
    system = system_matrices(x, vehicle, elements)
    sim_road = simulation_road(road, initial)
    profile, random = road_profile_parts(sim_road, wheelbase=vehicle.wheelbase, seed=seed, realizations=realizations)
    s0 = _initial_states(system, vehicle, road, initial, random, sim_road.period_samples)
    period = sim_road.period_samples if initial == "periodic" and road.stationary else None
    n = road.n_samples  # the record (the synthesized road may be a period longer)
    return road, vehicle, elements, system, profile, profile.displacement[..., :n], profile.velocity[..., :n], s0, period


def simulate_nonlinear(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                       vehicle: Vehicle | Sequence[Vehicle] | None = None, seed: int = SEED,
                       realizations: int | Sequence[int] = 1,
                       initial: InitialState = "periodic") -> tuple[TimeResponse, Contacts]:
    """Time histories of designs on a (possibly nonlinear) vehicle over seeded road realizations.

    ``initial='periodic'`` starts from the periodic steady state of the linear part of the vehicle
    (:meth:`Vehicle.linear_part`, :func:`periodic_start`; exact for the linear car), ``'rest'`` from
    zero. The response's ``wheel_load`` is the dynamic tyre force (for the linear car it equals
    Eqs. 26-29 by the wheel's equilibrium) and ``load_factor`` that over G_i. ``vehicle`` may be one
    per design, if they differ in their nonlinear elements only (:func:`workbench.vehicle.vehicle_batch`).
    """
    road, vehicle, elements, system, profile, r, rd, s0, period = _prepare(designs, road, vehicle, seed,
                                                                            realizations, initial)
    n = road.n_samples
    rec = step_records(system, vehicle, r, rd, road.dt, s0[..., :8], s0[..., 8:], elements)
    return _response(system, vehicle, rec, profile.time[:n], profile.realizations, initial, period)


def nonlinear_evaluation(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                         vehicle: Vehicle | Sequence[Vehicle] | None = None, seed: int = SEED,
                         realizations: int | Sequence[int] = 1, initial: InitialState = "periodic",
                         stroke_mode: StrokeMode = "signed", comfort: bool = False, newton: bool = True
                         ) -> tuple[Metrics, Contacts, ComfortMetrics | None, PeakMetrics | None]:
    """What :func:`workbench.timedomain.record_metrics`, :class:`Contacts`, the ISO 2631-1 quantities
    (``comfort``) and, on a road with events, :func:`workbench.timedomain.record_peaks` give on the
    records of :func:`simulate_nonlinear`, without the records: the kernel accumulates the sums of
    squares, extremes and contact counts as it steps, and keeps only the seat's, pitch and roll
    accelerations (for F1's ISO 2631-1 weighting). Equal to the records' numbers to rounding
    (``tests/test_nonlinear.py``).

    ``newton=False`` (the linear car only) steps the compiled linear recurrence (:func:`linear_newmark`)
    instead of the Newton kernel: the engine 'compiled' of :func:`workbench.evaluation.evaluate`."""
    road, vehicle, elements, system, profile, r, rd, s0, period = _prepare(designs, road, vehicle, seed,
                                                                            realizations, initial)
    n = road.n_samples
    if not newton:
        if not vehicle.is_linear or elements is not None:
            raise InputError("engine", "compiled", "'nonlinear' for a vehicle with nonlinear elements")
        out = _step_linear(system, vehicle, r, rd, road.dt, s0, statistics=True, accelerations=True,
                           heave=bool(comfort))
    else:
        out = _step(system, vehicle, r, rd, road.dt, s0[..., :8], s0[..., 8:], elements, records=False,
                    accelerations=True, heave=bool(comfort))
    st, seat = out.stats, out.accelerations[:, :, 0]

    def rms(start: int, width: int = 1) -> np.ndarray:
        sums = st[..., start:start + width]
        return np.sqrt(sums / n) if width > 1 else np.sqrt(sums[..., 0] / n)
    stroke_max, stroke_min = st[..., ST_STROKE_MAX:ST_STROKE_MAX + 4], st[..., ST_STROKE_MIN:ST_STROKE_MIN + 4]
    largest = np.maximum(stroke_max, -stroke_min)
    metrics = Metrics(
        rms_z=rms(ST_Z, 8), rms_zdot=rms(ST_ZDOT, 8), rms_zddot=rms(ST_ZDDOT, 8),
        F1=comfort_objective(seat, road.dt, period=period), F2=rms(ST_MEAN_FACTOR),
        F3=stroke_objective(stroke_max if check_stroke_mode(stroke_mode) == "signed" else largest),
        rms_stroke=rms(ST_STROKE, 4), peak_load_factor=st[..., ST_PEAK_FACTOR:ST_PEAK_FACTOR + 4].copy(),
        F2_absolute=rms(ST_MEAN_ABS_FACTOR),
        contact_fraction=st[..., ST_CONTACT:N_STATS].reshape(*st.shape[:-1], len(CONTACT_THRESHOLDS), 4) / n)
    four = lambda start: st[..., start:start + 4]  # noqa: E731
    contacts = Contacts(airborne_fraction=four(ST_AIRBORNE) / n, lift_offs=four(ST_LIFT_OFFS).astype(np.int64),
                        bump_fraction=four(ST_BUMP) / n, rebound_fraction=four(ST_REBOUND) / n,
                        peak_stop_force=four(ST_PEAK_STOP).copy(), newton_iterations=out.iterations_per_step)
    acc = out.accelerations
    periodic = period is not None and not newton  # only the linear car's periodic records are periodic
    iso = ComfortMetrics.from_records(seat, acc[:, :, 1], acc[:, :, 2], road.dt, periodic=periodic, heave=acc[:, :, 3],
                                      bands=RideBands.of(comfort)) if comfort else None
    peaks = None if road.stationary else PeakMetrics(
        seat_acceleration=np.abs(seat).max(axis=-1), stroke=largest, tyre_force=four(ST_PEAK_TYRE).copy())
    return metrics, contacts, iso, peaks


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
