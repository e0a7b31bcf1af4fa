"""The nonlinear force laws of a corner, written once: the suspension element (spring, asymmetric and
digressive damper, bump and rebound stops) and the tyre (bilateral or unilateral), each with its
exact tangent; docs/method.md "The nonlinear car".

The laws below are the table every engine reads (:data:`LAWS`): plain Python on floats, each calling
``fabs``, ``sign`` and the laws before it by name, with conditional expressions and ``if`` blocks of
assignments for its branches. One
source, three evaluations:

* as written, on floats (the functions of this module);
* compiled in the kernels: :mod:`workbench.kernels.laws` binds the same code objects to numba's
  ``fabs``, ``sign`` and compiled laws; a branch is taken lazily, as in hand-written kernel code
  (the arithmetic of the former hand-written kernel laws, bit for bit);
* symbolically (:func:`symbolic_laws`, :func:`element_laws`, for the statics, the reference integrator
  and the tests): each law's source with ``a if c else b`` and the ``if`` blocks of assignments read as
  CasADi's ``if_else(c, a, b)`` and ``a and b`` as ``logic_and(a, b)``, on CasADi's ``fabs`` and ``sign``. CasADi's ``if_else`` selects: the
  unselected branch of an absent stop (``0 × inf``) never reaches a force.

Arguments (SI units): f the stroke f_d (m, Eqs. 35-38, > 0 in extension), v its rate (m/s); k, c the
design's spring and mean damping; q the first eight entries of :meth:`Vehicle.element_array`
(r = c_rebound / c_compression, knee velocity, knee slope, bump gap, linear and cubic bump stiffness,
rebound gap and stiffness; an absent knee or stop is an infinite velocity or gap).
"""

from __future__ import annotations

import ast
import functools
import inspect
import textwrap
import types
from dataclasses import dataclass

import casadi as ca

__all__ = ["ElementLaws", "LAWS", "element_laws", "symbolic_laws", "damper_regime", "stop_engagement", "stop_law",
           "suspension_law", "suspension_branch", "tyre_law"]

fabs = abs


def sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def damper_regime(v, q):
    """The damper's regime at stroke rate v: ``(rebound, beyond, speed)``, whether it extends (v > 0),
    whether |v| is beyond the knee velocity q[1], and |v|."""
    speed = fabs(v)
    return v > 0.0, speed > q[1], speed


def stop_engagement(f, q):
    """The stops at stroke f: ``(e_b, e_r, bumped, rebounded)``, the compression beyond the bump gap q[3],
    the extension beyond the rebound gap q[6], and whether each stop is engaged (> 0)."""
    e_b, e_r = -f - q[3], f - q[6]
    return e_b, e_r, e_b > 0.0, e_r > 0.0


def stop_law(f, q):
    """The stops' force at stroke f and its tangent: ``(F, dF/df)``; the bump stop's q[4] e_b + q[5] e_b³
    pushes body corner and wheel apart (F < 0), the rebound stop's q[7] e_r pulls them together (F > 0)."""
    e_b, e_r, bumped, rebounded = stop_engagement(f, q)
    F = 0.0
    dF = 0.0
    if bumped:
        F -= q[4] * e_b + q[5] * e_b ** 3
        dF += q[4] + 3.0 * q[5] * e_b ** 2
    if rebounded:
        F += q[7] * e_r
        dF += q[7]
    return F, dF


def suspension_law(f, v, k, c, q):
    """The suspension element: ``(F, dF/df, dF/dv)``. F (N) resists extension (> 0 pulls body corner and
    wheel together): spring, damper (c_rebound / c_compression = q[0], their mean c; digressive beyond the
    knee velocity q[1] with the slope ratio q[2], continuous at the knee) and stops. With the defaults
    F = k f + c v, the paper's linear element."""
    r, v_k, p = q[0], q[1], q[2]
    rebound, beyond, speed = damper_regime(v, q)
    c_v = 2.0 * r * c / (1.0 + r) if rebound else 2.0 * c / (1.0 + r)  # c_rebound, c_compression
    if beyond:
        damper = c_v * sign(v) * (v_k + p * (speed - v_k))
        dF_dv = c_v * p
    else:
        damper = c_v * v
        dF_dv = c_v
    stop, stop_tangent = stop_law(f, q)
    return k * f + damper + stop, k + stop_tangent, dF_dv


def suspension_branch(f, v, q):
    """The suspension law's branch at (f, v), a bit for each regime: rebound of an asymmetric damper (1),
    beyond the knee (2), on the bump stop (4), on the rebound stop (8). Within a branch the law is linear
    but for a cubic bump stop."""
    rebound, beyond, _ = damper_regime(v, q)
    _, _, bumped, rebounded = stop_engagement(f, q)
    return ((1 if q[0] != 1.0 and rebound else 0) + (2 if beyond else 0) + (4 if bumped else 0)
            + (8 if rebounded else 0))


def tyre_law(delta, delta_dot, k_t, c_t, G, unilateral):
    """The tyre: ``(T, dT/dδ, dT/dδ̇)``, the dynamic tyre force T (N, upwards on the wheel) at tyre
    compression δ = z_road − z_wheel; with ``unilateral`` 1 the total force G + T is clipped at zero
    (a tyre cannot pull)."""
    linear = k_t * delta + c_t * delta_dot
    lifted = unilateral > 0.0 and linear < -G
    return -G if lifted else linear, 0.0 if lifted else k_t, 0.0 if lifted else c_t


#: The table of laws, each after the laws it calls. A law calls another by its name, which each evaluation
#: binds to its own version of it.
LAWS = {f.__name__: f for f in (damper_regime, stop_engagement, stop_law, suspension_law, suspension_branch, tyre_law)}


@dataclass(frozen=True)
class ElementLaws:
    """The element laws as CasADi functions.

    Attributes
    ----------
    suspension : casadi.Function
        ``(f, v, k, c, q) -> (F, dF_df, dF_dv)`` of :func:`suspension_law`.
    tyre : casadi.Function
        ``(delta, delta_dot, k_t, c_t, G, unilateral) -> (T, dT_ddelta, dT_ddelta_dot)`` of :func:`tyre_law`.
    """

    suspension: ca.Function
    tyre: ca.Function


class _Selectors(ast.NodeTransformer):
    """A law's branches as CasADi's selectors: ``a if c else b`` -> ``if_else(c, a, b)``, an ``if`` block of
    assignments -> one ``if_else`` per name, ``a and b`` -> ``logic_and(a, b)`` (a symbolic condition has no
    truth value to branch on)."""

    def visit_IfExp(self, node: ast.IfExp) -> ast.AST:
        self.generic_visit(node)
        return ast.copy_location(ast.Call(ast.Name("if_else", ast.Load()), [node.test, node.body, node.orelse], []),
                                 node)

    def visit_If(self, node: ast.If) -> list[ast.AST]:
        """``if c:`` / ``else:`` blocks of assignments to names, each name once a block and no block reading
        what it assigns: each name becomes ``name = if_else(c, its value if c, its value otherwise)``."""
        self.generic_visit(node)
        branches = [self._assignments(node.body), self._assignments(node.orelse)]
        names = list(dict.fromkeys([*branches[0], *branches[1]]))
        keep = lambda name: ast.Name(name, ast.Load())  # noqa: E731 - a name a block does not assign keeps its value
        return [ast.copy_location(ast.Assign([ast.Name(name, ast.Store())], ast.Call(
            ast.Name("if_else", ast.Load()), [node.test, branches[0].get(name) or keep(name),
                                              branches[1].get(name) or keep(name)], [])), node) for name in names]

    @staticmethod
    def _assignments(block: list[ast.stmt]) -> dict[str, ast.expr]:
        values: dict[str, ast.expr] = {}
        for statement in block:
            if isinstance(statement, ast.Assign) and len(statement.targets) == 1 \
                    and isinstance(statement.targets[0], ast.Name):
                name, value = statement.targets[0].id, statement.value
            elif isinstance(statement, ast.AugAssign) and isinstance(statement.target, ast.Name):
                name = statement.target.id
                value = ast.BinOp(ast.Name(name, ast.Load()), statement.op, statement.value)
            else:
                raise TypeError(f"a law's if-block holds assignments to names only (line {statement.lineno})")
            read = {n.id for n in ast.walk(value) if isinstance(n, ast.Name)}
            if name in values or read & (set(values) - {name}):
                raise TypeError(f"a law's if-block assigns {name} once and reads nothing it assigns "
                                f"(line {statement.lineno})")
            values[name] = value
        return values

    def visit_BoolOp(self, node: ast.BoolOp) -> ast.AST:
        self.generic_visit(node)
        if not isinstance(node.op, ast.And):
            raise TypeError("a law's conditions join with 'and' only")
        joined = node.values[0]
        for value in node.values[1:]:
            joined = ast.Call(ast.Name("logic_and", ast.Load()), [joined, value], [])
        return ast.copy_location(joined, node)


@functools.cache
def symbolic_laws() -> dict:
    """Each law of :data:`LAWS` for CasADi symbols: its own source (this module's), read by
    :class:`_Selectors`, on CasADi's ``fabs``, ``sign``, ``if_else`` and ``logic_and``."""
    namespace = {"fabs": ca.fabs, "sign": ca.sign, "if_else": ca.if_else, "logic_and": ca.logic_and}
    for name, law in LAWS.items():
        tree = ast.parse(textwrap.dedent(inspect.getsource(law)))
        ast.increment_lineno(tree, law.__code__.co_firstlineno - 1)  # tracebacks point into this file
        module = compile(ast.fix_missing_locations(_Selectors().visit(tree)), inspect.getsourcefile(law), "exec")
        code = next(c for c in module.co_consts if isinstance(c, types.CodeType) and c.co_name == name)
        namespace[name] = types.FunctionType(code, namespace, name)  # finds the laws before it in ``namespace``
    return {name: namespace[name] for name in LAWS}


@functools.cache
def element_laws() -> ElementLaws:
    """The suspension and tyre laws as CasADi functions (:func:`symbolic_laws`; built once per process)."""
    law = symbolic_laws()
    f, v, k, c = ca.SX.sym("f"), ca.SX.sym("v"), ca.SX.sym("k"), ca.SX.sym("c")
    q = ca.SX.sym("q", 8)
    suspension = ca.Function("suspension_element", [f, v, k, c, q], list(law["suspension_law"](f, v, k, c, q)),
                             ["f", "v", "k", "c", "q"], ["F", "dF_df", "dF_dv"])
    d, dd, k_t, c_t, G, uni = (ca.SX.sym(n) for n in ("delta", "delta_dot", "k_t", "c_t", "G", "unilateral"))
    tyre = ca.Function("tyre", [d, dd, k_t, c_t, G, uni], list(law["tyre_law"](d, dd, k_t, c_t, G, uni)),
                       ["delta", "delta_dot", "k_t", "c_t", "G", "unilateral"], ["T", "dT_ddelta", "dT_ddelta_dot"])
    return ElementLaws(suspension, tyre)
