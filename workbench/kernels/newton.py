"""The nonlinear car's step: implicit Newmark with Newton iterations, compiled by numba.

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

The kernel is written out by hand (numba compiles it), with the laws of :mod:`workbench.kernels.laws`
(the code of :data:`workbench.elements.LAWS`, compiled).
"""

from __future__ import annotations

import numpy as np

from workbench._numba import in_chunks, numba, read_only
from workbench.elements import CORNER_WIDTH
from workbench.kernels.control import active_forces, clip_update, semi_active_update
from workbench.kernels.laws import branch_code, corner_stroke, stop_force, stroke_rows, suspension_force, tyre_force
from workbench.kernels.linalg import factor4, lu_solve4
from workbench.kernels.stack import KERNEL_MATH, stack_array
from workbench.kernels.statistics import N_STATS, accumulate, keep_accelerations, start_statistics
from workbench.newmark import BETA, GAMMA


MAX_ITERATIONS = 50


TOL_FORCE = 1e-9  # of the largest static wheel load: ~3e-6 N


@numba.njit(cache=True, inline="always")
def _state(z, v, a, zp, vn, ap, b0, dt):
    """z̈ and ż of the Newmark iterate z_{n+1}: z̈ = (z − zp)/(β dt²), ż = ż_n + dt((1 − γ) z̈_n + γ z̈)."""
    for j in range(8):
        a[j] = b0 * (z[j] - zp[j])
        v[j] = vn[j] + dt * ((1.0 - GAMMA) * ap[j] + GAMMA * a[j])


@numba.njit(cache=True, inline="always")
def _residual(z, v, a, r, rd, M, C0, K0, Sh, sw, k, c, kt, ct, G, q, P, unilateral, res, kappa, tau, Ts, b1, codes, u):
    """Residual of the equation of motion at (z, ż, z̈) into ``res``; element tangents into kappa, tau;
    tyre forces into Ts; the branch of every element law into ``codes`` (a bit each for rebound,
    beyond the knee, bump stop, rebound stop and lift-off). Returns the residual's largest
    magnitude and whether a cubic bump stop is engaged (the law is then not linear in its branch).

    DOFs 0-3 are the seat and the body (the linear part C₀, K₀ lives there), 4-7 the wheels; the
    stroke row of corner i is Sh[i] on DOFs 0-3 and sw[i] on its wheel 4 + i; q[i] its element
    parameters and P[i] its stops' force at rest (the laden position, :mod:`workbench.statics`); u[i] an
    actuator's tension in parallel (0 without one).
    """
    cubic = False
    for j in range(4):
        acc = M[j] * a[j]
        for m in range(4):
            acc += C0[j, m] * v[m] + K0[j, m] * z[m]
        res[j] = acc
    for i in range(4):
        w = 4 + i
        f, fd = corner_stroke(z, v, Sh, sw, i)
        F, df, dv = suspension_force(f, fd, k[i], c[i], q[i])
        F += u[i] - P[i]
        delta, delta_dot = r[i] - z[w], rd[i] - v[w]
        T, dd, ddd = tyre_force(delta, delta_dot, kt, ct, G[i], unilateral)
        Ts[i] = T
        kappa[i] = df + b1 * dv
        tau[i] = dd + b1 * ddd
        for m in range(4):
            res[m] += Sh[i, m] * F
        res[w] = M[w] * a[w] + sw[i] * F - T
        codes[i], engaged = branch_code(f, fd, q[i], unilateral > 0.0 and dd == 0.0)  # a clipped tyre has no tangent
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
        f, fd = corner_stroke(z, v, Sh, sw, i)
        code, cubic = branch_code(f, fd, q[i], unilateral > 0.0 and kt * (r[i] - z[w]) + ct * (rd[i] - v[w]) < -G[i])
        if cubic or code != codes[i]:
            return False
    return True


#: Entries of the Newton kernel's table of factors, indexed by the corners' branch codes (a power of
#: two): more entries rebuild the factors less often when the corners change branch, for 256 bytes of
#: the kernel thread's stack each; a larger table costs compile time (LLVM's instruction combiner on the
#: stack arrays). The size is chosen in benchmarks/README.md.
FACTOR_SLOTS = 256


_SLOT_BITS = FACTOR_SLOTS.bit_length() - 1


_SLOTS_4, _SLOTS_8, _SLOTS_16 = 4 * FACTOR_SLOTS, 8 * FACTOR_SLOTS, 16 * FACTOR_SLOTS  # the table's sizes, as literals


_Q_SIZE = 4 * CORNER_WIDTH  # the corners' element parameters, as a literal


@numba.njit(cache=True, inline="always")
def _factor_slot(codes):
    """The table entry of the four corners' branch codes: a multiplicative hash (the formula's 5 bits a
    corner, and its curves' segments above them, folded in)."""
    key = codes[0] ^ (codes[1] << 5) ^ (codes[2] << 10) ^ (codes[3] << 15)
    key ^= (codes[0] >> 5) * 40503 + (codes[1] >> 5) * 50929 + (codes[2] >> 5) * 62791 + (codes[3] >> 5) * 65497
    return ((key * 2654435761) & 0xFFFFFFFF) >> (32 - _SLOT_BITS)  # the top bits of a 32-bit product


@numba.njit(cache=True, inline="always")
def _newton_update(z, res, kappa, tau, Md, C0d, K0d, Sh, sw, b0, b1, A, perm, jww, cached, rhs, dz, work):
    """One Newton update of z by J dz = −res. The wheels couple to DOFs 0-3 only through their stroke
    rows: they are eliminated (a Schur complement), the 4 × 4 system solved, and the wheels
    back-substituted. The factors (A, perm, the wheels' 1 / Schur diagonal jww) depend on the tangents
    alone, constant within a branch of piecewise-linear laws: the table entry's are kept, and rebuilt
    only when the tangents it was built with (``cached``) differ."""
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
        factor4(A, perm)
    for j in range(4):
        rhs[j] = -res[j]
    for i in range(4):
        back = kappa[i] * sw[i] * (-res[4 + i]) * jww[i]
        for j in range(4):
            rhs[j] -= Sh[i, j] * back
    lu_solve4(A, perm, rhs, dz, work)
    for j in range(4):
        z[j] += dz[j]
    for i in range(4):
        w = 4 + i
        coupling = 0.0
        for m in range(4):
            coupling += Sh[i, m] * dz[m]
        z[w] += (-res[w] - kappa[i] * sw[i] * coupling) * jww[i]


@numba.njit(cache=True, inline="always")
def _keep_record(z_out, v_out, a_out, tyre_out, stop_out, d, rr, step, z, v, a, Ts, Sh, sw, qd):
    """The state, tyre forces and stop forces of design d, realization rr at ``step`` into the records."""
    for j in range(8):
        z_out[d, rr, j, step] = z[j]
        v_out[d, rr, j, step] = v[j]
        a_out[d, rr, j, step] = a[j]
    for i in range(4):
        tyre_out[d, rr, i, step] = Ts[i]
        stop_out[d, rr, i, step] = stop_force(corner_stroke(z, v, Sh, sw, i)[0], qd[i])


@numba.njit(cache=True, inline="always")
def _control_statistics(control, force_out, records, d, rr, step, z, v, Sh, sw, cd, u, semi):
    """A controlled step's corner forces F (the damper's c·v, or the actuator's u) into the records, and its
    counts: samples with F·v < 0 at a corner (a passivity violation), the energy the actuators put in
    (the positive part of −Σ F_i v_i, times dt later) and the energy dissipated (Σ F_i v_i)."""
    power = 0.0
    for i in range(4):
        fd = corner_stroke(z, v, Sh, sw, i)[1]
        F = cd[i] * fd if semi else u[i]
        if F * fd < 0.0 and semi:
            control[0] += 1.0
        power += F * fd
        if records:
            force_out[d, rr, i, step] = F
    control[1] += max(-power, 0.0)
    control[2] += power


@numba.njit(cache=True, inline="always")
def _newton_iterations(per_dof, per_corner, square, sw, qd, Pd, codes, factors, pivots, inverse_wheel, tangents,
                       ri, rdi, kt, ct, unilateral, b0, b1, dt, scale, active, gd, gq, ctl, dense, dperm, dvec, pl):
    """One step's Newton iterations from the predictor in z (the work arrays are the caller's, on its stack;
    fewer than 30 arguments, numba's limit for inlining): ``(converged, iterations)``, with z, ż, z̈ and the
    tyre forces Ts of the converged state. With ``active`` (an LQR, gain gd), the actuator tensions ctl[0]
    (clipped from their arguments ctl[1] at ±ctl[2]) join the residual, and :func:`clip_update` (on the
    dense work arrays) adds their part to the passive update, exact, as that is, within one branch of
    piecewise-linear laws."""
    z, v, a, res, zp, ap, vn, Md = per_dof[0], per_dof[1], per_dof[2], per_dof[3], per_dof[4], per_dof[5], \
        per_dof[6], per_dof[7]
    kappa, tau, Ts, rhs, work, dz, kd, cd, Gd = per_corner[0], per_corner[1], per_corner[2], per_corner[3], \
        per_corner[4], per_corner[5], per_corner[6], per_corner[7], per_corner[8]
    C0d, K0d, Sh = square[0], square[1], square[2]
    for it in range(MAX_ITERATIONS):
        _state(z, v, a, zp, vn, ap, b0, dt)
        if active:
            active_forces(z, v, ri, gd, ctl[2], ctl[0], ctl[1])
        worst, cubic = _residual(z, v, a, ri, rdi, Md, C0d, K0d, Sh, sw, kd, cd, kt, ct, Gd, qd, Pd,
                                 unilateral, res, kappa, tau, Ts, b1, codes, ctl[0])
        if it > 0 and worst <= scale:  # the residual of the laws at the iterate itself
            return True, it + 1
        if active:  # the passive update of the residual without the tensions; clip_update adds theirs
            for i in range(4):
                for j in range(4):
                    res[j] -= Sh[i, j] * ctl[0, i]
                res[4 + i] -= sw[i] * ctl[0, i]
            for j in range(8):
                dvec[3, j] = z[j]
        # Newton (_newton_update), with the factors of the table entry of the corners' branches
        slot = _factor_slot(codes)
        _newton_update(z, res, kappa, tau, Md, C0d, K0d, Sh, sw, b0, b1, factors[slot], pivots[slot],
                       inverse_wheel[slot], tangents[slot], rhs, dz, work)
        if active and not clip_update(z, dvec[3], ctl[1], kappa, tau, Md, C0d, K0d, Sh, sw, b0, b1, gd, gq,
                                      ctl[2], dense, dperm, dvec, pl):
            return False, it + 1
        # Within one branch of piecewise-linear laws this Newton step is exact: if no element
        # changed branch, the step has converged (its residual is rounding).
        if not cubic:
            _state(z, v, a, zp, vn, ap, b0, dt)
            if _same_branches(z, v, ri, rdi, Sh, sw, kt, ct, Gd, qd, unilateral, codes):
                if active:  # the tensions of the converged state: the clip's solution (linear in z within it)
                    for i in range(4):
                        ctl[0, i], ctl[1, i] = pl[3, 1, i], pl[2, 1, i]
                for i in range(4):  # the tyre forces of the converged state
                    w = 4 + i
                    Ts[i] = tyre_force(ri[i] - z[w], rdi[i] - v[w], kt, ct, Gd[i], unilateral)[0]
                return True, it + 1
    return False, MAX_ITERATIONS


@numba.njit(cache=True, nogil=True, fastmath=KERNEL_MATH)
def _newton_pairs(lo, hi, fail, M, C0, K0, S, k, c, G, kt, ct, q, P, unilateral, r, rd, z0, v0, dt, records,
                  accelerations, z_out, v_out, a_out, tyre_out, stop_out, acc_out, stats, final, iterations, cp, gain,
                  force_out, ctl_out):
    """The pairs lo to hi - 1 of :func:`newmark_newton`, serially, without the GIL."""
    R, n = r.shape[0], r.shape[1]
    b0 = 1.0 / (BETA * dt * dt)
    b1 = GAMMA / (BETA * dt)
    for pair in range(lo, hi):
        d = pair // R
        rr = pair % R
        # work arrays on the stack (see stack_array), filled by explicit loops (a slice assignment costs
        # seconds of compile time)
        per_dof = numba.carray(stack_array(64, np.float64), (8, 8))  # z, ż, z̈, residual, predictor, z̈_n, ż_n, M
        z, v, a, res, zp, ap, vn, Md = (per_dof[0], per_dof[1], per_dof[2], per_dof[3], per_dof[4], per_dof[5],
                                        per_dof[6], per_dof[7])
        for j in range(8):
            for m in range(8):
                per_dof[j, m] = 0.0
        for j in range(8):
            z[j], v[j], Md[j] = z0[d, rr, j], v0[d, rr, j], M[d, j]
        # tangents, tyre forces, Newton work space, springs, dampings, static loads
        per_corner = numba.carray(stack_array(36, np.float64), (9, 4))
        kappa, tau, Ts, kd, cd, Gd = (per_corner[0], per_corner[1], per_corner[2], per_corner[6], per_corner[7],
                                      per_corner[8])  # rows 3-5: the Newton work space (_newton_iterations)
        for j in range(9):
            for i in range(4):
                per_corner[j, i] = 0.0
        for i in range(4):
            kd[i], cd[i], Gd[i] = k[d, i], c[d, i], G[d, i]
        qd = numba.carray(stack_array(_Q_SIZE, np.float64), (4, CORNER_WIDTH))  # each corner's element parameters
        Pd = numba.carray(stack_array(4, np.float64), 4)  # and its stops' force at rest
        for i in range(4):
            Pd[i] = P[d, i]
            for j in range(CORNER_WIDTH):
                qd[i, j] = q[d, i, j]
        square = numba.carray(stack_array(48, np.float64), (3, 4, 4))  # C₀, K₀ on DOFs 0-3, stroke rows
        C0d, K0d, Sh = square[0], square[1], square[2]
        for j in range(4):
            for m in range(4):
                C0d[j, m], K0d[j, m] = C0[d, j, m], K0[d, j, m]
        sw = numba.carray(stack_array(4, np.float64), 4)
        stroke_rows(S, d, Sh, sw)
        # the table of Newton factors (see _factor_slot): LU of the 4 × 4 matrix, its row order, the wheels'
        # 1 / Schur diagonal and the tangents kappa, tau they were built with (NaN: none yet)
        factors = numba.carray(stack_array(_SLOTS_16, np.float64), (FACTOR_SLOTS, 4, 4))
        pivots = numba.carray(stack_array(_SLOTS_4, np.int64), (FACTOR_SLOTS, 4))
        inverse_wheel = numba.carray(stack_array(_SLOTS_4, np.float64), (FACTOR_SLOTS, 4))
        tangents = numba.carray(stack_array(_SLOTS_8, np.float64), (FACTOR_SLOTS, 8))
        for j in range(FACTOR_SLOTS):
            for m in range(8):
                tangents[j, m] = np.nan
        codes = numba.carray(stack_array(4, np.int64), 4)  # element branches at the Newton step's linearization point
        for i in range(4):
            codes[i] = 0
        # the controller: each corner's parameters, the LQR's gain, its tensions, saturation flags and limits,
        # and the dense Newton step's work arrays
        law = int(cp[d, 0, 7])
        semi, active = 1 <= law <= 3, law == 5
        cpd = numba.carray(stack_array(32, np.float64), (4, 8))
        gd = numba.carray(stack_array(80, np.float64), (4, 20))
        ctl = numba.carray(stack_array(12, np.float64), (3, 4))  # u, its argument before the clip, f_max
        gq = numba.carray(stack_array(32, np.float64), (4, 8))  # ∂u_i/∂z_m before the clip, −(K_im + b₁ K_i,8+m)
        for i in range(4):
            for j in range(8):
                cpd[i, j] = cp[d, i, j]
            for j in range(20):
                gd[i, j] = gain[d, i, j] if active else 0.0
            for j in range(8):
                gq[i, j] = -(gd[i, j] + b1 * gd[i, 8 + j])
            ctl[0, i], ctl[1, i], ctl[2, i] = 0.0, 0.0, cpd[i, 6]
        dense = numba.carray(stack_array(64, np.float64), (8, 8))
        dperm = numba.carray(stack_array(12, np.int64), 12)
        dvec = numba.carray(stack_array(64, np.float64), (8, 8))
        pl = numba.carray(stack_array(64, np.float64), (4, 4, 4))
        for j in range(8):
            dvec[1, j] = np.nan  # the tangents clip_update's factors were built with: none yet
        control = numba.carray(stack_array(3, np.float64), 3)  # violations, energy put in, energy dissipated
        for j in range(3):
            control[j] = 0.0
        if semi:
            semi_active_update(z, v, a, Sh, sw, cpd, cd, True)
        if active:
            active_forces(z, v, r[rr, 0], gd, ctl[2], ctl[0], ctl[1])
        st = numba.carray(stack_array(N_STATS, np.float64), N_STATS)
        start_statistics(st)
        stops = False
        for i in range(4):
            stops = stops or qd[i, 3] < np.inf or qd[i, 6] < np.inf
        scale = TOL_FORCE * max(Gd[0], Gd[1], Gd[2], Gd[3])
        # z̈_0 from equilibrium: the residual at a = 0 is the force to balance
        _residual(z, v, a, r[rr, 0], rd[rr, 0], Md, C0d, K0d, Sh, sw, kd, cd, kt, ct, Gd, qd, Pd, unilateral,
                  res, kappa, tau, Ts, b1, codes, ctl[0])
        for j in range(8):
            a[j] = -res[j] / Md[j]
        total = 0
        airborne = 0
        for step in range(n):
            if step > 0:
                if semi:  # the command from the last step's state, held over this one
                    semi_active_update(z, v, a, Sh, sw, cpd, cd, False)
                ri, rdi = r[rr, step], rd[rr, step]
                # z_{n+1} = zp + β dt² a_{n+1} with zp = z_n + dt v_n + (1/2 − β) dt² a_n; predictor a_{n+1} = a_n
                for j in range(8):
                    zp[j] = z[j] + dt * v[j] + (0.5 - BETA) * dt * dt * a[j]
                    ap[j] = a[j]
                    vn[j] = v[j]
                    z[j] = zp[j] + BETA * dt * dt * a[j]
                converged, used = _newton_iterations(per_dof, per_corner, square, sw, qd, Pd, codes, factors, pivots,
                                                     inverse_wheel, tangents, ri, rdi, kt, ct, unilateral, b0, b1, dt,
                                                     scale, active, gd, gq, ctl, dense, dperm, dvec, pl)
                total += used
                if not converged:
                    fail[pair, 0] = step
                    break
            airborne = accumulate(st, z, v, a, Ts, Sh, sw, Gd, qd, unilateral, stops, airborne)
            if accelerations:
                keep_accelerations(acc_out, d, rr, step, a)
            if records:
                _keep_record(z_out, v_out, a_out, tyre_out, stop_out, d, rr, step, z, v, a, Ts, Sh, sw, qd)
            if semi or active:
                _control_statistics(control, force_out, records, d, rr, step, z, v, Sh, sw, cd, ctl[0], semi)
        for j in range(8):  # the last state (a pre-roll's start), the statistics
            final[d, rr, j], final[d, rr, 8 + j] = z[j], v[j]
        for j in range(N_STATS):
            stats[d, rr, j] = st[j]
        for j in range(3):
            ctl_out[d, rr, j] = control[j]
        iterations[d, rr] = total


def newmark_newton(M, C0, K0, S, k, c, G, kt, ct, q, P, unilateral, r, rd, z0, v0, dt, records, accelerations,
                   z_out, v_out, a_out, tyre_out, stop_out, acc_out, stats, final, iterations, cp, gain, force_out,
                   ctl_out):
    """Step D designs × R realizations (in parallel over the pairs).

    M (D, 8) diagonal masses; C0, K0 (D, 8, 8) the linear part (non-zero on DOFs 0-3 only); S (D, 4, 8)
    stroke rows; k, c (D, 4); G (D, 4); q (D, 4, CORNER_WIDTH) each corner's element parameters and P (D, 4) its
    stops' force at rest (:func:`workbench.statics.corner_element_parameters`); r, rd (R, n, 4) road; z0, v0
    (D, R, 8). Outputs, always: ``stats`` (D, R, N_STATS), the state (z, ż) after the last step
    ``final`` (D, R, 16), Newton ``iterations`` (D, R); with ``accelerations``: z̈ of the seat, pitch
    and roll ``acc_out`` (D, R, 3, n); with ``records``: z, ż, z̈ (D, R, 8, n), tyre forces T
    (D, R, 4, n), signed stop forces (D, R, 4, n). Returns, per pair, the first step that did not
    converge (-1: none).

    The controller: cp (D, 4, 8) each corner's parameters (:data:`workbench.control.CORNER_PARAMETERS`; law
    0 the passive car), gain (D, 4, 20) the LQR's; outputs ``ctl_out`` (D, R, 3) the passivity violations,
    and the sums over the samples of the power the actuators put in and of the power dissipated; with
    ``records``, ``force_out`` (D, R, 4, n) each corner's controlled force.
    """
    fail = np.full((M.shape[0] * r.shape[0], 1), -1, dtype=np.int64)
    M, C0, K0, S, k, c, G, q, P, r, rd, z0, v0, cp, gain = read_only(M, C0, K0, S, k, c, G, q, P, r, rd, z0, v0, cp,
                                                                      gain)
    in_chunks(_newton_pairs, len(fail), fail, M, C0, K0, S, k, c, G, float(kt), float(ct), q, P, float(unilateral),
              r, rd, z0, v0, float(dt), bool(records), bool(accelerations), z_out, v_out, a_out, tyre_out, stop_out,
              acc_out, stats, final, iterations, cp, gain, force_out, ctl_out)
    return fail
