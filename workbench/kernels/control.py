"""The controllers in the kernels: the semi-active command of :func:`workbench.control.semi_active_command`
(one source, compiled as the element laws are), the LQR's saturated force and the dense Newton update the
full-state feedback needs (its force couples every DOF, so the corner-wise elimination of
:func:`workbench.kernels.newton._newton_update` does not apply).
"""

from __future__ import annotations

import types

from workbench import control
from workbench._numba import numba
from workbench.kernels.linalg import factor8, lu_solve8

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
def active_forces(z, v, ri, gd, f_max, u, saturated, flips):
    """The LQR tensions u = −K [z; ż; r] at the iterate, each clipped at ±f_max[i] (``saturated``: 1 where
    clipped, which removes its row from the Newton tangent; ``flips`` counts a corner's changes of regime
    within the step)."""
    for i in range(4):
        acc = 0.0
        for j in range(8):
            acc -= gd[i, j] * z[j] + gd[i, 8 + j] * v[j]
        for j in range(4):
            acc -= gd[i, 16 + j] * ri[j]
        clipped = 1.0 if abs(acc) > f_max[i] else 0.0
        if clipped != saturated[i]:
            flips[i] += 1.0
        saturated[i] = clipped
        u[i] = f_max[i] if acc > f_max[i] else (-f_max[i] if acc < -f_max[i] else acc)


@numba.njit(cache=True, inline="always")
def dense_update(z, res, kappa, tau, Md, C0d, K0d, Sh, sw, b0, b1, gd, saturated, flips, J, perm, rhs, dz, work):
    """One Newton update of z by J dz = −res with the full 8 × 8 tangent: the passive car's (masses, the
    linear part, each corner's element tangent kappa on its stroke row and the tyre's tau on its wheel)
    plus each unsaturated LQR row s_i ∂u_i/∂z, ∂u_i/∂z_j = −(K_ij + b₁ K_i,8+j). A corner that has changed
    regime twice in the step sits at its kink: it takes half its row (a generalized derivative of the
    clip, between its two regimes), which ends the cycle between them."""
    for j in range(8):
        for m in range(8):
            J[j, m] = 0.0
        J[j, j] = b0 * Md[j]
    for j in range(4):
        for m in range(4):
            J[j, m] += K0d[j, m] + b1 * C0d[j, m]
    for i in range(4):
        w = 4 + i
        J[w, w] += tau[i]
        for j in range(8):  # the stroke row s_i: Sh[i] on DOFs 0-3, sw[i] on the wheel
            sj = Sh[i, j] if j < 4 else (sw[i] if j == w else 0.0)
            if sj == 0.0:
                continue
            share = 0.5 if flips[i] >= 2.0 else 1.0 - saturated[i]
            for m in range(8):
                sm = Sh[i, m] if m < 4 else (sw[i] if m == w else 0.0)
                J[j, m] += kappa[i] * sj * sm - share * sj * (gd[i, m] + b1 * gd[i, 8 + m])
    factor8(J, perm)
    for j in range(8):
        rhs[j] = -res[j]
    lu_solve8(J, perm, rhs, dz, work)
    for j in range(8):
        z[j] += dz[j]
