"""The element laws in the kernels: the code of :data:`workbench.elements.LAWS` (one source), compiled
by numba on the ``fabs`` and ``sign`` below and on each other; and the corner strokes f_di = s_i z.
``tests/test_nonlinear.py`` checks the compiled laws against the symbolic ones and their tangents
against CasADi's derivatives of the forces.
"""

from __future__ import annotations

import types

from workbench import elements
from workbench._numba import numba


@numba.njit(cache=True, inline="always")
def sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


fabs = abs
globals().update(elements.LAW_CONSTANTS)  # the constants the laws read: compile-time constants for numba


#: Laws compiled as functions of their own, called rather than inlined: a curve's table is a loop, and inlined
#: at each of the kernels' calls it multiplied the Newton kernel's compile time (15 s to 78 s on two cores).
_CALLED = ("table_law", "curve_segments")


def _compile_laws() -> dict:
    """Each law of :data:`workbench.elements.LAWS`, in its order, compiled: its own code object bound to this
    module's globals, where it finds ``fabs``, ``sign`` and the laws compiled before it by their names."""
    for name, law in elements.LAWS.items():
        inline = "never" if name in _CALLED else "always"
        globals()[name] = numba.njit(cache=True, inline=inline)(types.FunctionType(law.__code__, globals(), name))
    return {name: globals()[name] for name in elements.LAWS}


_LAWS = _compile_laws()
#: ``(f, v, k, c, q) -> (F, dF/df, dF/dv)``: :func:`workbench.elements.suspension_law`.
suspension_force = _LAWS["suspension_law"]
#: ``(delta, delta_dot, k_t, c_t, G, unilateral) -> (T, dT/dδ, dT/dδ̇)``: :func:`workbench.elements.tyre_law`.
tyre_force = _LAWS["tyre_law"]
_stop_law, _suspension_branch = _LAWS["stop_law"], _LAWS["suspension_branch"]


@numba.njit(cache=True, inline="always")
def stop_force(f, q):
    """The stops' share of the suspension force at stroke f: < 0 bump (compression), > 0 rebound."""
    return _stop_law(f, q)[0]


@numba.njit(cache=True, inline="always")
def branch_code(f, fd, q, lifted):
    """The kernel's branch code of a corner: the suspension law's branch bits
    (:func:`workbench.elements.suspension_branch`) and a bit for lift-off (16); and whether a cubic bump
    stop is engaged (the law is then not linear within its branch)."""
    branch = _suspension_branch(f, fd, q)
    return branch + (16 if lifted else 0), (branch & 4) != 0 and q[5] != 0.0 and q[BUMP_CURVE] <= 0.0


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
