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

#: The most points a measured curve may have (:mod:`workbench.curves`): a dyno sheet's 15-20 velocities, or a
#: stop curve sampled every few millimetres, with room to spare.
MAX_CURVE_POINTS = 32

#: Hinges of a curve's table: its points but the two ends (where the slope does not change).
TABLE_KNOTS = MAX_CURVE_POINTS - 2

#: A curve's table: the slopes left and right of zero, then each hinge's abscissa t and its change of slope w.
TABLE_WIDTH = 2 + 2 * TABLE_KNOTS

#: A corner's parameters q beyond the formula's eight: 1 / the damper curve's slope at zero (0: no curve, the
#: formula damper), 1 with a bump-stop curve, 1 with a rebound-stop curve, then the three curves' tables.
DAMPER_SCALE, BUMP_CURVE, REBOUND_CURVE = 8, 9, 10
DAMPER_TABLE = 11
BUMP_TABLE = DAMPER_TABLE + TABLE_WIDTH
REBOUND_TABLE = BUMP_TABLE + TABLE_WIDTH
CORNER_WIDTH = REBOUND_TABLE + TABLE_WIDTH

#: :meth:`workbench.vehicle.Vehicle.element_array`'s layout: the formula's eight and the tyre's contact flag,
#: then each axle's curves, front then rear (an axle's block: a corner's parameters from DAMPER_SCALE on).
AXLE_WIDTH = CORNER_WIDTH - DAMPER_SCALE
AXLE_STARTS = (9, 9 + AXLE_WIDTH)
ELEMENT_WIDTH = 9 + 2 * AXLE_WIDTH

#: The constants the laws read, bound in each evaluation's namespace.
LAW_CONSTANTS = {"TABLE_KNOTS": TABLE_KNOTS, "TABLE_WIDTH": TABLE_WIDTH, "DAMPER_SCALE": DAMPER_SCALE,
                 "BUMP_CURVE": BUMP_CURVE, "REBOUND_CURVE": REBOUND_CURVE, "DAMPER_TABLE": DAMPER_TABLE,
                 "BUMP_TABLE": BUMP_TABLE, "REBOUND_TABLE": REBOUND_TABLE}


def sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def table_law(x, table, scale):
    """A measured curve (:mod:`workbench.curves`), piecewise linear through its points and extrapolated
    from its end segments, times ``scale``: ``(F, dF/dx, segment)``. Its ``table`` (TABLE_WIDTH) holds the slopes
    left and right of zero, s_l and s_r, and hinges (t_j, w_j): F = s_r x⁺ + s_l x⁻ + Σ_j w_j (x − t_j) over
    the hinges beyond x on their side of zero (x > t_j > 0, or x < t_j < 0), w_j the slope's change
    outwards; an unused hinge has w_j = 0. ``segment`` counts the hinges below x (a branch of the law)."""
    right = x > 0.0
    F = x * (table[1] if right else table[0])
    dF = table[1] if right else table[0]
    segment = 1 if right else 0
    for j in range(TABLE_KNOTS):
        t = table[2 + j]
        w = table[2 + TABLE_KNOTS + j]
        d = x - t
        outer = (d > 0.0) if t > 0.0 else (d < 0.0)
        F += w * d if outer else 0.0
        dF += w if outer else 0.0
        segment += 1 if d > 0.0 and w != 0.0 else 0
    return scale * F, scale * dF, segment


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
    (or its measured curve) pushes body corner and wheel apart (F < 0), the rebound stop's q[7] e_r (or
    its curve) pulls them together (F > 0)."""
    e_b, e_r, bumped, rebounded = stop_engagement(f, q)
    F = 0.0
    dF = 0.0
    if bumped:
        if q[BUMP_CURVE] > 0.0:
            bump, bump_tangent, _ = table_law(e_b, q[BUMP_TABLE:BUMP_TABLE + TABLE_WIDTH], 1.0)
        else:
            bump = q[4] * e_b + q[5] * e_b ** 3
            bump_tangent = q[4] + 3.0 * q[5] * e_b ** 2
        F -= bump
        dF += bump_tangent
    if rebounded:
        if q[REBOUND_CURVE] > 0.0:
            pull, pull_tangent, _ = table_law(e_r, q[REBOUND_TABLE:REBOUND_TABLE + TABLE_WIDTH], 1.0)
        else:
            pull = q[7] * e_r
            pull_tangent = q[7]
        F += pull
        dF += pull_tangent
    return F, dF


def suspension_law(f, v, k, c, q):
    """The suspension element: ``(F, dF/df, dF/dv)``. F (N) resists extension (> 0 pulls body corner and
    wheel together): spring, damper and stops. The damper is its axle's measured curve scaled by c over the
    curve's own slope at zero (q[DAMPER_SCALE] its reciprocal), or the formula: c_rebound / c_compression =
    q[0], their mean c; digressive beyond the knee velocity q[1] with the slope ratio q[2], continuous at
    the knee. With the defaults F = k f + c v, the paper's linear element."""
    r, v_k, p = q[0], q[1], q[2]
    rebound, beyond, speed = damper_regime(v, q)
    c_v = 2.0 * r * c / (1.0 + r) if rebound else 2.0 * c / (1.0 + r)  # c_rebound, c_compression
    if q[DAMPER_SCALE] > 0.0:
        damper, dF_dv, _ = table_law(v, q[DAMPER_TABLE:DAMPER_TABLE + TABLE_WIDTH], c * q[DAMPER_SCALE])
    elif beyond:
        damper = c_v * sign(v) * (v_k + p * (speed - v_k))
        dF_dv = c_v * p
    else:
        damper = c_v * v
        dF_dv = c_v
    stop, stop_tangent = stop_law(f, q)
    return k * f + damper + stop, k + stop_tangent, dF_dv


def curve_segments(f, v, q):
    """The segments of a corner's measured curves at (f, v), as a branch code: 32 times the hinges below the
    damper's rate and the engaged stops' deflections, one digit each."""
    e_b, e_r, bumped, rebounded = stop_engagement(f, q)
    damper = table_law(v, q[DAMPER_TABLE:DAMPER_TABLE + TABLE_WIDTH], 1.0)[2] if q[DAMPER_SCALE] > 0.0 else 0
    bump = table_law(e_b, q[BUMP_TABLE:BUMP_TABLE + TABLE_WIDTH], 1.0)[2] if bumped and q[BUMP_CURVE] > 0.0 else 0
    pull = table_law(e_r, q[REBOUND_TABLE:REBOUND_TABLE + TABLE_WIDTH], 1.0)[2] if rebounded and q[REBOUND_CURVE] > 0.0 else 0
    return 32 * (damper + (TABLE_KNOTS + 2) * (bump + (TABLE_KNOTS + 2) * pull))


def suspension_branch(f, v, q):
    """The suspension law's branch at (f, v), a bit for each regime: rebound of an asymmetric damper (1),
    beyond the knee (2), on the bump stop (4), on the rebound stop (8); and the segments of its measured
    curves (:func:`curve_segments`). Within a branch the law is linear but for a cubic bump stop."""
    rebound, beyond, _ = damper_regime(v, q)
    _, _, bumped, rebounded = stop_engagement(f, q)
    curves = curve_segments(f, v, q) if q[DAMPER_SCALE] + q[BUMP_CURVE] + q[REBOUND_CURVE] > 0.0 else 0
    return (1 if q[0] != 1.0 and rebound else 0) + (2 if beyond else 0) + (4 if bumped else 0) \
        + (8 if rebounded else 0) + curves


def tyre_law(delta, delta_dot, k_t, c_t, G, unilateral):
    """The tyre: ``(T, dT/dδ, dT/dδ̇)``, the dynamic tyre force T (N, upwards on the wheel) at tyre
    compression δ = z_road − z_wheel; with ``unilateral`` 1 the total force G + T is clipped at zero
    (a tyre cannot pull)."""
    linear = k_t * delta + c_t * delta_dot
    lifted = unilateral > 0.0 and linear < -G
    return -G if lifted else linear, 0.0 if lifted else k_t, 0.0 if lifted else c_t


#: The table of laws, each after the laws it calls. A law calls another by its name, which each evaluation
#: binds to its own version of it.
LAWS = {f.__name__: f for f in (table_law, damper_regime, stop_engagement, stop_law, suspension_law, curve_segments,
                                 suspension_branch, tyre_law)}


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
    assignments -> straight-line code and one ``if_else`` per name it assigns, ``a and b`` ->
    ``logic_and(a, b)`` (a symbolic condition has no truth value to branch on)."""

    def __init__(self) -> None:
        self._count = 0

    def visit_IfExp(self, node: ast.IfExp) -> ast.AST:
        self.generic_visit(node)
        return ast.copy_location(ast.Call(ast.Name("if_else", ast.Load()), [node.test, node.body, node.orelse], []),
                                 node)

    def _temporary(self, name: str) -> str:
        self._count += 1
        return f"_{name}_{self._count}"

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.AST:
        node.body = self._block(node.body, {a.arg for a in node.args.args})
        return node

    def _block(self, statements: list[ast.stmt], bound: set[str]) -> list[ast.stmt]:
        """A block's statements with its ``if`` blocks as straight-line code; ``bound`` the names bound
        before it."""
        out: list[ast.stmt] = []
        bound = set(bound)
        for statement in statements:
            if isinstance(statement, ast.If):
                new = self._if(statement, bound)
            elif isinstance(statement, ast.For):
                statement.iter = self.visit(statement.iter)
                statement.body = self._block(statement.body, bound | _stored(statement.target))
                new = [statement]
            else:
                new = [self.visit(statement)]
            for n in new:
                bound |= _stored(n)
            out.extend(new)
        return out

    def _if(self, node: ast.If, bound: set[str]) -> list[ast.stmt]:
        """``if c:`` / ``else:`` blocks of assignments to names: the condition is kept in a temporary, each
        block runs on temporaries of the names it assigns (a statement reads the block's own earlier values),
        and each name bound before the block, or assigned by both, becomes ``if_else(c, its value after the
        first block, its value after the second)``. Both blocks are evaluated: a symbolic graph keeps only the
        selected one's value."""
        test = self._temporary("test")
        out: list[ast.stmt] = [ast.Assign([ast.Name(test, ast.Store())], self.visit(node.test))]
        finals = []
        for block in (self._block(node.body, bound), self._block(node.orelse, bound)):
            renamed: dict[str, str] = {}
            for statement in block:
                out.append(self._renamed(statement, renamed))
            finals.append(renamed)
        names = [n for n in dict.fromkeys([*finals[0], *finals[1]])
                 if not n.startswith("_") and (n in bound or (n in finals[0] and n in finals[1]))]
        for name in names:
            branch = [ast.Name(f.get(name, name), ast.Load()) for f in finals]
            out.append(ast.Assign([ast.Name(name, ast.Store())],
                                  ast.Call(ast.Name("if_else", ast.Load()), [ast.Name(test, ast.Load()), *branch], [])))
        return [ast.copy_location(s, node) for s in out]

    def _renamed(self, statement: ast.stmt, renamed: dict[str, str]) -> ast.stmt:
        """One assignment of a block, reading the block's temporaries and writing new ones (``renamed``)."""
        reads = lambda expr: _Renamer(dict(renamed)).visit(expr)  # noqa: E731 - the names assigned so far
        if isinstance(statement, ast.AugAssign) and isinstance(statement.target, ast.Name):
            name = statement.target.id
            value = reads(ast.BinOp(ast.Name(name, ast.Load()), statement.op, statement.value))
            renamed[name] = self._temporary(name)
            return ast.Assign([ast.Name(renamed[name], ast.Store())], value)
        if isinstance(statement, ast.Assign) and len(statement.targets) == 1:
            target = statement.targets[0]
            elements = target.elts if isinstance(target, ast.Tuple) else [target]
            if all(isinstance(e, ast.Name) for e in elements):
                value = reads(statement.value)
                for e in elements:
                    renamed[e.id] = self._temporary(e.id)
                stores = [ast.Name(renamed[e.id], ast.Store()) for e in elements]
                return ast.Assign([ast.Tuple(stores, ast.Store()) if isinstance(target, ast.Tuple) else stores[0]],
                                  value)
        raise TypeError(f"a law's if-block holds assignments to names only (line {statement.lineno})")

    def visit_BoolOp(self, node: ast.BoolOp) -> ast.AST:
        self.generic_visit(node)
        if not isinstance(node.op, ast.And):
            raise TypeError("a law's conditions join with 'and' only")
        joined = node.values[0]
        for value in node.values[1:]:
            joined = ast.Call(ast.Name("logic_and", ast.Load()), [joined, value], [])
        return ast.copy_location(joined, node)


def _stored(node: ast.AST) -> set[str]:
    """The names a statement (or a target) assigns."""
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}


class _Renamer(ast.NodeTransformer):
    """Names read, replaced by the temporaries of an if-block's earlier assignments."""

    def __init__(self, names: dict[str, str]) -> None:
        self.names = names

    def visit_Name(self, node: ast.Name) -> ast.AST:
        if isinstance(node.ctx, ast.Load) and node.id in self.names:
            return ast.copy_location(ast.Name(self.names[node.id], ast.Load()), node)
        return node


@functools.cache
def symbolic_laws() -> dict:
    """Each law of :data:`LAWS` for CasADi symbols: its own source (this module's), read by
    :class:`_Selectors`, on CasADi's ``fabs``, ``sign``, ``if_else`` and ``logic_and``."""
    namespace = {"fabs": ca.fabs, "sign": ca.sign, "if_else": ca.if_else, "logic_and": ca.logic_and,
                 "range": range, **LAW_CONSTANTS}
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
    q = ca.SX.sym("q", CORNER_WIDTH)
    suspension = ca.Function("suspension_element", [f, v, k, c, q], list(law["suspension_law"](f, v, k, c, q)),
                             ["f", "v", "k", "c", "q"], ["F", "dF_df", "dF_dv"])
    d, dd, k_t, c_t, G, uni = (ca.SX.sym(n) for n in ("delta", "delta_dot", "k_t", "c_t", "G", "unilateral"))
    tyre = ca.Function("tyre", [d, dd, k_t, c_t, G, uni], list(law["tyre_law"](d, dd, k_t, c_t, G, uni)),
                       ["delta", "delta_dot", "k_t", "c_t", "G", "unilateral"], ["T", "dT_ddelta", "dT_ddelta_dot"])
    return ElementLaws(suspension, tyre)
