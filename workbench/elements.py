"""The nonlinear force laws of a corner, written once: the suspension element (spring, asymmetric and
digressive damper, bump and rebound stops) and the tyre (bilateral or unilateral), each with its
exact tangent; docs/method.md "The nonlinear car".

The laws below are the table both engines read. Each is plain arithmetic on its arguments and four
selectors named as CasADi's (``if_else``, ``fabs``, ``sign``, ``logic_and``), so that one source
evaluates

* symbolically here (the globals below are CasADi's): :func:`element_laws`, for the statics, the
  reference integrator and the tests;
* compiled in the kernels: :mod:`workbench.kernels.laws` binds the same code objects to numba
  versions of the four selectors (an ``if_else`` that selects, so that the unselected branch of an
  absent stop, ``0 × inf``, never reaches the result).

Arguments (SI units): f the stroke f_d (m, Eqs. 35-38, > 0 in extension), v its rate (m/s); k, c the
design's spring and mean damping; q the first eight entries of :meth:`Vehicle.element_array`
(r = c_rebound / c_compression, knee velocity, knee slope, bump gap, linear and cubic bump stiffness,
rebound gap and stiffness; an absent knee or stop is an infinite velocity or gap).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
from casadi import fabs, if_else, logic_and, sign  # the selectors of the laws (module globals, see above)

__all__ = ["ElementLaws", "LAWS", "element_laws", "suspension_law", "tyre_law"]


def suspension_law(f, v, k, c, q):
    """The suspension element: ``(F, dF/df, dF/dv, branch)``. F (N) resists extension (> 0 pulls body
    corner and wheel together); with the defaults F = k f + c v, the paper's linear element. ``branch``
    has a bit for each regime: rebound of an asymmetric damper (1), beyond the knee (2), on the bump
    stop (4), on the rebound stop (8)."""
    r, v_k, p, g_b, k_b, k_b3, g_r, k_r = q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7]
    rebound = v > 0.0  # extension
    c_v = if_else(rebound, 2.0 * r * c / (1.0 + r), 2.0 * c / (1.0 + r))  # the design's c is their mean
    speed = fabs(v)
    beyond = speed > v_k
    damper = c_v * if_else(beyond, sign(v) * (v_k + p * (speed - v_k)), v)  # continuous at the knee
    e_b = -f - g_b  # bump-stop compression beyond its gap
    bumped = e_b > 0.0
    e_r = f - g_r  # rebound-stop extension beyond its gap
    rebounded = e_r > 0.0
    F = (k * f + damper - if_else(bumped, k_b * e_b + k_b3 * e_b ** 3, 0.0)  # the bump stop pushes them apart
         + if_else(rebounded, k_r * e_r, 0.0))  # the rebound stop pulls them together
    dF_df = k + if_else(bumped, k_b + 3.0 * k_b3 * e_b ** 2, 0.0) + if_else(rebounded, k_r, 0.0)
    dF_dv = if_else(beyond, c_v * p, c_v)
    branch = (if_else(logic_and(r != 1.0, rebound), 1, 0) + if_else(beyond, 2, 0) + if_else(bumped, 4, 0)
              + if_else(rebounded, 8, 0))
    return F, dF_df, dF_dv, branch


def tyre_law(delta, delta_dot, k_t, c_t, G, unilateral):
    """The tyre: ``(T, dT/dδ, dT/dδ̇)``, the dynamic tyre force T (N, upwards on the wheel) at tyre
    compression δ = z_road − z_wheel; with ``unilateral`` 1 the total force G + T is clipped at zero
    (a tyre cannot pull)."""
    linear = k_t * delta + c_t * delta_dot
    lifted = logic_and(unilateral > 0.0, linear < -G)
    return if_else(lifted, -G, linear), if_else(lifted, 0.0, k_t), if_else(lifted, 0.0, c_t)


#: The table of laws: name -> the function both engines evaluate.
LAWS = {"suspension": suspension_law, "tyre": tyre_law}


@dataclass(frozen=True)
class ElementLaws:
    """The element laws as CasADi functions.

    Attributes
    ----------
    suspension : casadi.Function
        ``(f, v, k, c, q) -> (F, dF_df, dF_dv, branch)`` of :func:`suspension_law`.
    tyre : casadi.Function
        ``(delta, delta_dot, k_t, c_t, G, unilateral) -> (T, dT_ddelta, dT_ddelta_dot)`` of :func:`tyre_law`.
    """

    suspension: ca.Function
    tyre: ca.Function


@functools.cache
def element_laws() -> ElementLaws:
    """The laws of :data:`LAWS` as CasADi functions (built once per process)."""
    f, v, k, c = ca.SX.sym("f"), ca.SX.sym("v"), ca.SX.sym("k"), ca.SX.sym("c")
    q = ca.SX.sym("q", 8)
    suspension = ca.Function("suspension_element", [f, v, k, c, q], list(suspension_law(f, v, k, c, q)),
                             ["f", "v", "k", "c", "q"], ["F", "dF_df", "dF_dv", "branch"])
    d, dd, k_t, c_t, G, uni = (ca.SX.sym(n) for n in ("delta", "delta_dot", "k_t", "c_t", "G", "unilateral"))
    tyre = ca.Function("tyre", [d, dd, k_t, c_t, G, uni], list(tyre_law(d, dd, k_t, c_t, G, uni)),
                       ["delta", "delta_dot", "k_t", "c_t", "G", "unilateral"], ["T", "dT_ddelta", "dT_ddelta_dot"])
    return ElementLaws(suspension, tyre)
