"""The controllers in the kernels: the semi-active command of :func:`workbench.control.semi_active_command`
(one source, compiled as the element laws are), the LQR's saturated force and the dense Newton update the
full-state feedback needs (its force couples every DOF: the corner-wise elimination of
:func:`workbench.kernels.newton._newton_update` solves the passive part, :func:`clip_update` the rest).
"""

from __future__ import annotations

import types

from workbench import control
from workbench._numba import numba
from workbench.kernels.linalg import factor4, factor8, lu_solve4, lu_solve8

#: :func:`workbench.control.semi_active_command`, compiled from its own code object.
command = numba.njit(cache=True, inline="always")(
    types.FunctionType(control.semi_active_command.__code__, globals(), "semi_active_command"))


@numba.njit(cache=True, inline="always")
def semi_active_update(z, v, a, Sh, sw, cpd, cd, first):
    """Each corner's damping coefficient cd[i] for the coming step, from the last step's state: the law's
    command (row cpd[i] of :data:`workbench.control.CORNER_PARAMETERS`), through the actuator's lag
    (``first``: the command itself)."""
    for i in range(4):
        vb = 0.0
        ab = 0.0
        for m in range(4):
            vb += Sh[i, m] * v[m]
            ab += Sh[i, m] * a[m]
        vw = v[4 + i]
        c_cmd = command(cpd[i, 7], vb + sw[i] * vw, vb, vw, ab, cpd[i, 0], cpd[i, 1], cpd[i, 2], cpd[i, 3], cpd[i, 4])
        cd[i] = c_cmd if first else c_cmd + (cd[i] - c_cmd) * cpd[i, 5]


@numba.njit(cache=True, inline="always")
def active_forces(z, v, ri, gd, f_max, u, raw):
    """The LQR tensions u = clip(−K [z; ż; r], ±f_max[i]) at the iterate, and their arguments ``raw``."""
    for i in range(4):
        acc = 0.0
        for j in range(8):
            acc -= gd[i, j] * z[j] + gd[i, 8 + j] * v[j]
        for j in range(4):
            acc -= gd[i, 16 + j] * ri[j]
        raw[i] = acc
        u[i] = f_max[i] if acc > f_max[i] else (-f_max[i] if acc < -f_max[i] else acc)


@numba.njit(cache=True, inline="always")
def _regime_solve(P, q, f, pattern, A4, perm4, rhs4, y, work4):
    """y of y = q + P clip(y) in one saturation regime (pattern[i]: 0 within ±f[i], ±1 clipped at ±f[i]),
    (I − P D) y = q + P (I − D) s f; returns whether y lies in that regime."""
    for i in range(4):
        acc = q[i]
        for j in range(4):
            A4[i, j] = (1.0 if i == j else 0.0) - (P[i, j] if pattern[j] == 0.0 else 0.0)
            acc += P[i, j] * pattern[j] * f[j]
        rhs4[i] = acc
    factor4(A4, perm4)
    lu_solve4(A4, perm4, rhs4, y, work4)
    inside = True
    for i in range(4):
        p = pattern[i]
        inside = inside and ((p == 0.0 and abs(y[i]) <= f[i]) or (p == 1.0 and y[i] >= f[i])
                             or (p == -1.0 and y[i] <= -f[i]))
    return inside


@numba.njit(cache=True)  # not inlined: rarely run, and a second copy of _regime_solve in the Newton kernel
def _every_regime(P, q, f, pattern, A4, perm4, rhs4, y, work4):
    """:func:`_regime_solve` over the 3⁴ regimes in turn, until one holds its solution: whether one does."""
    for code in range(81):
        rest = code
        for i in range(4):
            pattern[i] = float(rest % 3 - 1)
            rest //= 3
        if _regime_solve(P, q, f, pattern, A4, perm4, rhs4, y, work4):
            return True
    return False


@numba.njit(cache=True, inline="always")
def _clipped_solve(P, q, f, pl, perm4):
    """The solution y of the piecewise-linear y = q + P clip(y, ±f) into pl[2, 1], and clip(y) into pl[3, 1].
    Each regime's linear solve is exact: the regime of the last solution is tried next, and if that
    cycles, the 3⁴ regimes in turn (the equation has one solution when, as here, every I − P D has
    the same sign of determinant). Returns whether a solution was found."""
    A4, pattern = pl[0], pl[3, 0]
    rhs4, y, work4 = pl[2, 0], pl[2, 1], pl[2, 2]
    for i in range(4):
        pattern[i] = 0.0 if abs(q[i]) <= f[i] else (1.0 if q[i] > 0.0 else -1.0)
    found = False
    for _ in range(4):  # each guess the last solution's regime
        found = _regime_solve(P, q, f, pattern, A4, perm4, rhs4, y, work4)
        if found:
            break
        for i in range(4):
            pattern[i] = 0.0 if abs(y[i]) <= f[i] else (1.0 if y[i] > 0.0 else -1.0)
    if not found:  # the guesses cycle: every regime in turn
        found = _every_regime(P, q, f, pattern, A4, perm4, rhs4, y, work4)
    for i in range(4):
        pl[3, 1, i] = f[i] if y[i] > f[i] else (-f[i] if y[i] < -f[i] else y[i])
    return found


@numba.njit(cache=True)  # not inlined: it runs when the tangents change (inlined: 23 s of compile time, not 17)
def _passive_tangent(kappa, tau, Md, C0d, K0d, Sh, sw, b0, b1, gd, J, perm, vec, pl):
    """The LU factors of the passive car's 8 × 8 tangent J_p into J, perm (masses, the linear part, each
    corner's element tangent kappa on its stroke row s_i and the tyre's tau on its wheel), the columns
    J_p⁻¹ s_iᵀ into vec[4 + i] and P = −G J_p⁻¹ Sᵀ into pl[1] (see :func:`clip_update`)."""
    for j in range(8):
        for m in range(8):
            J[j, m] = 0.0
        J[j, j] = b0 * Md[j]
    for j in range(4):
        for m in range(4):
            J[j, m] += K0d[j, m] + b1 * C0d[j, m]
    for i in range(4):
        w = 4 + i
        J[w, w] += tau[i] + kappa[i] * sw[i] * sw[i]
        for j in range(4):
            J[j, w] += kappa[i] * Sh[i, j] * sw[i]
            J[w, j] += kappa[i] * sw[i] * Sh[i, j]
            for m in range(4):
                J[j, m] += kappa[i] * Sh[i, j] * Sh[i, m]
    factor8(J, perm)
    rhs, work = vec[0], vec[2]
    for i in range(4):
        for j in range(8):
            rhs[j] = Sh[i, j] if j < 4 else (sw[i] if j == 4 + i else 0.0)
        lu_solve8(J, perm, rhs, vec[4 + i], work)
    P = pl[1]
    for i in range(4):
        for k in range(4):
            acc = 0.0
            for m in range(8):
                acc += (gd[i, m] + b1 * gd[i, 8 + m]) * vec[4 + k, m]
            P[i, k] = acc


# not inlined: inlined, the Newton kernel compiled in 17 s instead of 15 (and the LQR's step took a quarter less)
@numba.njit(cache=True)
def clip_update(z, start, raw, kappa, tau, Md, C0d, K0d, Sh, sw, b0, b1, gd, gq, f_max, J, perm, vec, pl):
    """The LQR's part of one Newton update, exact for linear element laws. On entry z is ``start`` moved by
    the passive car's update of the residual without the tensions, z = start − J_p⁻¹ (res − Σ s_iᵀ u_i)
    (J_p the passive tangent: masses, the linear part, each corner's element tangent kappa on its stroke
    row s_i and the tyre's tau on its wheel; the caller's Schur elimination). The tensions' arguments after
    the update, y = raw + G dz (G = ∂raw/∂z, ``gq``: G_im = −(K_im + b₁ K_i,8+m)), then solve the
    4-dimensional piecewise-linear y = q + P clip(y) with P = −G J_p⁻¹ Sᵀ (:func:`_clipped_solve`), and z
    moves by −J_p⁻¹ Sᵀ clip(y). A Newton step that linearizes the clip cycles between the saturated
    regimes when the gain is stiff (the step then ignores the gain). J_p's factors (J, perm), J_p⁻¹ Sᵀ
    (vec[4:8]) and P (pl[1]) are rebuilt only when the tangents differ from those they were built with
    (vec[1]: kappa, then tau; NaN: none yet). Work arrays: vec (8, 8), pl (4, 4, 4), perm (12): J_p's row
    order, then the regime's. Returns whether the clip's equation was solved."""
    cached = vec[1]
    same = True
    for i in range(4):
        same = same and kappa[i] == cached[i] and tau[i] == cached[4 + i]
    if not same:
        _passive_tangent(kappa, tau, Md, C0d, K0d, Sh, sw, b0, b1, gd, J, perm, vec, pl)
        for i in range(4):
            cached[i], cached[4 + i] = kappa[i], tau[i]
    P, q = pl[1], pl[2, 3]
    for i in range(4):  # q = raw + G (z − start)
        acc = raw[i]
        for m in range(8):
            acc += gq[i, m] * (z[m] - start[m])
        q[i] = acc
    found = _clipped_solve(P, q, f_max, pl, perm[8:])
    for j in range(8):
        acc = 0.0
        for k in range(4):
            acc += vec[4 + k, j] * pl[3, 1, k]
        z[j] -= acc
    return found
