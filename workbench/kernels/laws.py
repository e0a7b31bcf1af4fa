"""The element laws in the kernels: the code of :data:`workbench.elements.LAWS` (one source), compiled
by numba with the selectors below in place of CasADi's; and the corner strokes f_di = s_i z.
``tests/test_nonlinear.py`` checks the compiled laws against the symbolic ones and their tangents
against CasADi's derivatives of the force.
"""

from __future__ import annotations

import types

from workbench import elements
from workbench._numba import numba


@numba.njit(cache=True, inline="always")
def if_else(cond, a, b):
    """``a`` where ``cond``, else ``b`` (a select: the other is never used)."""
    return a if cond else b


@numba.njit(cache=True, inline="always")
def logic_and(a, b):
    return a and b


@numba.njit(cache=True, inline="always")
def sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


fabs = abs


def _compiled(law):
    """``law`` (a function of :data:`workbench.elements.LAWS`) compiled with this module's selectors: its
    own code object, bound to these globals."""
    return numba.njit(cache=True, inline="always")(types.FunctionType(law.__code__, globals(), law.__name__))


#: ``(f, v, k, c, q) -> (F, dF/df, dF/dv, branch)``: :func:`workbench.elements.suspension_law`.
suspension_force = _compiled(elements.suspension_law)
#: ``(delta, delta_dot, k_t, c_t, G, unilateral) -> (T, dT/dδ, dT/dδ̇)``: :func:`workbench.elements.tyre_law`.
tyre_force = _compiled(elements.tyre_law)


@numba.njit(cache=True, inline="always")
def stop_force(f, q):
    """The stops' share of the suspension force at stroke f: < 0 bump (compression), > 0 rebound (the
    suspension law without spring and damper)."""
    return suspension_force(f, 0.0, 0.0, 0.0, q)[0]


@numba.njit(cache=True, inline="always")
def branch_code(branch, q, lifted):
    """The kernel's branch code of a corner: the suspension law's ``branch`` bits and a bit for lift-off
    (16); and whether a cubic bump stop is engaged (the law is then not linear within its branch)."""
    return branch + (16 if lifted else 0), (branch & 4) != 0 and q[5] != 0.0


@numba.njit(cache=True, inline="always")
def stroke_rows(S, d, Sh, sw):
    """The stroke rows of design d split as :func:`corner_stroke` reads them, into Sh (4 × 4) and sw (4):
    Sh[i] on DOFs 0-3 and sw[i] on corner i's wheel 4 + i."""
    for i in range(4):
        for m in range(4):
            Sh[i, m] = S[d, i, m]
        sw[i] = S[d, i, 4 + i]


@numba.njit(cache=True, inline="always")
def corner_stroke(z, v, Sh, sw, i):
    """Stroke f_d and stroke rate of corner i: its row Sh[i] on DOFs 0-3 and sw[i] on wheel 4 + i."""
    f = sw[i] * z[4 + i]
    fd = sw[i] * v[4 + i]
    for m in range(4):
        f += Sh[i, m] * z[m]
        fd += Sh[i, m] * v[m]
    return f, fd
