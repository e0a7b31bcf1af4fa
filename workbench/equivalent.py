"""Statistical (Gaussian) equivalent linearization of the nonlinear car, for the frequency domain.

Each corner's suspension element F(f, ḟ) is replaced by the linear element that matches it in
the mean under the Gaussian response of the current linearized car (Stein's lemma):

    F ≈ E[F] + k_eq (f − μ_f) + c_eq ḟ,   k_eq = E[∂F/∂f],   c_eq = E[∂F/∂ḟ],

with f ~ N(μ_f, σ_f²) and ḟ ~ N(0, σ_v²) independent (a stationary process and its derivative
are uncorrelated at one time). The moments come from the frequency domain of the linearized car
(:mod:`workbench.transfer`, the Newmark discretisation by default), and the mean state μ_z from
the mean equation K₀ μ_z + Σ s_iᵀ E[F_i] + k_t Σ w_i w_iᵀ μ_z = 0 (Newton's method, whose Jacobian
is the equivalent stiffness). An asymmetric damper has E[F] ≠ 0 at zero mean velocity: the body
settles ("jacking"), and the mean stroke shifts the stops' engagement. Iterated to a fixed point
of (k_eq, c_eq, μ_z): at most :data:`MAX_ITERATIONS`, to :data:`TOLERANCE` relative.

The Gaussian expectations are closed forms (:func:`element_expectations`) of the laws of
:func:`workbench.elements.element_laws`; ``tests/test_equivalent.py`` checks them by quadrature of
the CasADi laws. A unilateral tyre has no linear counterpart: its Gaussian probability of lift-off,
P(F_d/G < −1), is reported per wheel, and the tyre is kept linear.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.elements import (
    BUMP_CURVE, BUMP_TABLE, DAMPER_SCALE, DAMPER_TABLE, REBOUND_CURVE, REBOUND_TABLE, TABLE_KNOTS, TABLE_WIDTH,
)
from workbench.errors import NumericalError
from workbench.road import Road
from workbench.transfer import Discretisation, responses, road_lines
from workbench.statics import corner_element_parameters
from workbench.model import SystemMatrices, corner_elements
from workbench.vehicle import CORNERS, Vehicle

MAX_ITERATIONS = 200
TOLERANCE = 1e-9
_SQRT2 = math.sqrt(2.0)
_SQRT2PI = math.sqrt(2.0 * math.pi)


def _pdf(x):
    return np.exp(-0.5 * x * x) / _SQRT2PI


def _cdf(x):
    from scipy.special import ndtr
    return ndtr(x)


class _NumpyOps:
    """Array arithmetic for :func:`gaussian_element`: per-design presence masks select elementwise."""

    pdf, cdf, fmax = staticmethod(_pdf), staticmethod(_cdf), np.maximum
    sel = blend = staticmethod(np.where)


class _CasadiOps:
    """CasADi arithmetic for :func:`gaussian_element` (the Ipopt refinement): presence is known per vehicle."""

    fmax = ca.fmax

    @staticmethod
    def pdf(x):
        return ca.exp(-0.5 * x * x) / _SQRT2PI

    @staticmethod
    def cdf(x):
        return 0.5 * (1.0 + ca.erf(x / _SQRT2))

    @staticmethod
    def sel(mask: bool, a, b):
        return a if mask else b

    @staticmethod
    def blend(mask, a, b):
        """a where ``mask`` (numbers: one a corner), else b."""
        m = ca.DM(np.asarray(mask, dtype=float))
        return m * a + (1.0 - m) * b


def _ramp_moments(m, s, ops=_NumpyOps):
    """E[e], E[e²], E[e³] and P(e > 0) of e = max(0, u), u ~ N(m, s²) (s > 0)."""
    a = m / s
    P, phi = ops.cdf(a), ops.pdf(a)
    e1 = m * P + s * phi
    e2 = (m * m + s * s) * P + m * s * phi
    e3 = (m ** 3 + 3 * m * s * s) * P + (m * m + 2 * s * s) * s * phi
    return e1, e2, e3, P


def _nonzero(w) -> bool:
    return bool(np.any(np.asarray(w, dtype=float) != 0.0))


def _curve_expectations(m, s, table, ops, damper: bool):
    """Gaussian expectations of a measured curve's table (:func:`workbench.elements.table_law`; ``table`` its
    TABLE_WIDTH columns): for a damper E[T(v)] and E[T'(v)] with v ~ N(0, s²); for a stop E[T(e); e > 0] and
    E[T'(e); e > 0] with e = u, u ~ N(m, s²). Each hinge (t, w) adds w E[(x − t); beyond t] and w P(beyond t):
    ramp moments (:func:`_ramp_moments`)."""
    left, right = table[0], table[1]
    if damper:  # E[v⁺] = −E[v⁻] = s/√(2π), P(v > 0) = 1/2
        mean, slope = (right - left) * s / _SQRT2PI, 0.5 * (left + right)
    else:
        e1, _, _, P = _ramp_moments(m, s, ops)
        mean, slope = right * e1, right * P
    for j in range(TABLE_KNOTS):
        t, w = table[2 + j], table[2 + TABLE_KNOTS + j]
        if not _nonzero(w):
            continue
        if damper:  # a hinge at t > 0 acts above it, one at t < 0 below it: E[(v − t)⁻] = −E[(t − v)⁺]
            up = np.asarray(t, dtype=float) > 0.0
            e_up, _, _, p_up = _ramp_moments(-t, s, ops)
            e_down, _, _, p_down = _ramp_moments(t, s, ops)
            mean = mean + w * ops.blend(up, e_up, -e_down)
            slope = slope + w * ops.blend(up, p_up, p_down)
        else:
            e1, _, _, P = _ramp_moments(m - t, s, ops)
            mean, slope = mean + w * e1, slope + w * P
    return mean, slope


def _curves(mean_damper, c_eq, stops, c, q, mu_f, sigma_f, sigma_v, ops):
    """The damper's and the stops' expectations with the measured curves where a corner has them (``q`` the
    columns of a corner's parameters, :mod:`workbench.elements` layout), each in place of its formula's;
    ``stops`` the bump and rebound stops' ``(E[force], E[tangent])``."""
    scale = q[DAMPER_SCALE]
    if _nonzero(scale):
        mean, slope = _curve_expectations(0.0, sigma_v, q[DAMPER_TABLE:DAMPER_TABLE + TABLE_WIDTH], ops, True)
        has = np.asarray(scale, dtype=float) > 0.0
        mean_damper = ops.blend(has, c * scale * mean, mean_damper)
        c_eq = ops.blend(has, c * scale * slope, c_eq)
    out = []
    for (force, tangent), flag, at, gap, sign in zip(stops, (q[BUMP_CURVE], q[REBOUND_CURVE]),
                                                      (BUMP_TABLE, REBOUND_TABLE), (q[3], q[6]), (-1.0, 1.0)):
        if _nonzero(flag):  # e = ∓f − gap: the force ∓T(e), its tangent T'(e)
            has = np.asarray(flag, dtype=float) > 0.0
            gap = ops.blend(has, gap, 0.0)  # a corner without the curve: finite numbers, not selected
            mean, slope = _curve_expectations(sign * mu_f - gap, sigma_f, q[at:at + TABLE_WIDTH], ops, False)
            force, tangent = ops.blend(has, sign * mean, force), ops.blend(has, slope, tangent)
        out.append((force, tangent))
    return mean_damper, c_eq, out


def gaussian_element(mu_f, sigma_f, sigma_v, k, c, q, present, ops=_NumpyOps):
    """The Gaussian expectations of the suspension element law: the one set of formulas, for numpy
    arrays and for CasADi expressions (``ops``).

    ``q``: a corner's parameters (:data:`workbench.elements.CORNER_WIDTH` columns, each a number, an array
    broadcasting against ``mu_f``, or a CasADi expression; the curves' entries numbers or arrays);
    ``present``: whether the knee, the bump stop and the rebound stop of the formula exist (booleans, or
    boolean arrays for numpy). Returns E[F], E[∂F/∂f], E[∂F/∂ḟ], P(bump), P(rebound).
    """
    r, v_k, p, g_b, k_b, k_b3, g_r, k_r = q[:8]
    knee, bump, rebound = present
    sel = ops.sel
    c_comp, c_reb = 2 * c / (1 + r), 2 * r * c / (1 + r)
    sv = ops.fmax(sigma_v, 1e-300)
    # Damper: D(v) = c_v v below |v| = v_k, slope p c_v above (continuous), c_v = c_reb for v > 0.
    # Without a knee: P(v > v_k) = 0 and E[D⁺]/c_v = E[v; v > 0] = σ_v/√(2π).
    vk = sel(knee, v_k, 0.0)
    a = vk / sv
    tail = sel(knee, 1.0 - ops.cdf(a), 0.0)
    half = sel(knee, sv * (_pdf(0.0) - ops.pdf(a)) + (1 - p) * vk * tail + p * sv * ops.pdf(a), sv / _SQRT2PI)
    c_eq = 0.5 * (c_comp + c_reb) * ((1 - 2 * tail) + 2 * p * tail)
    mean_damper = (c_reb - c_comp) * half  # rebound minus compression: the jacking force
    sf = ops.fmax(sigma_f, 1e-300)
    # Stops (absent: no contribution): e = max(0, −f − g_b) with force −(k_b e + k_b3 e³), and
    # e = max(0, f − g_r) with force k_r e; the shares ``(E[force], E[tangent])`` of each.
    e1, e2, e3, P = _ramp_moments(-mu_f - sel(bump, g_b, 0.0), sf, ops)
    P_bump = sel(bump, P, 0.0 * mu_f)
    stops = [(sel(bump, -(k_b * e1 + k_b3 * e3), 0.0), sel(bump, k_b * P + 3 * k_b3 * e2, 0.0))]
    e1, _, _, P = _ramp_moments(mu_f - sel(rebound, g_r, 0.0), sf, ops)
    P_reb = sel(rebound, P, 0.0 * mu_f)
    stops.append((sel(rebound, k_r * e1, 0.0), sel(rebound, k_r * P, 0.0)))
    if len(q) > 8:  # the measured curves, where a corner has them
        mean_damper, c_eq, stops = _curves(mean_damper, c_eq, stops, c, q, mu_f, sf, sv, ops)
    mean_force = k * mu_f + mean_damper + stops[0][0] + stops[1][0]
    k_eq = k + stops[0][1] + stops[1][1] + 0.0 * mu_f
    return mean_force, k_eq, c_eq + 0.0 * mu_f, P_bump, P_reb


def element_expectations(mu_f, sigma_f, sigma_v, k, c, q):
    """Gaussian expectations of the suspension element law, per corner (numpy).

    Parameters
    ----------
    mu_f, sigma_f : ndarray; mean and standard deviation of the stroke f_d, m
    sigma_v : ndarray; standard deviation of the stroke rate, m/s (its mean is zero)
    k, c : ndarray; the design's spring (N/m) and mean damping (N s/m)
    q : ndarray, shape (W,), (D, W) or (D, 4, W); the element parameters (W = 8: the formula's; W = CORNER_WIDTH:
        a corner's with its curves),
        one set for all, one per design (row d applies to row d of ``mu_f``, shape (D, 4)) or one per
        corner (:func:`workbench.statics.corner_element_parameters`); an absent knee or stop is an
        infinite knee velocity or gap

    Returns
    -------
    mean_force, k_eq, c_eq : ndarray; E[F] (N), E[∂F/∂f] (N/m), E[∂F/∂ḟ] (N s/m)
    bump_probability, rebound_probability : ndarray; P(stop in contact)
    """
    q = np.asarray(q, dtype=float)
    cols = [q[j] if q.ndim == 1 else q[:, j, None] if q.ndim == 2 else q[:, :, j] for j in range(q.shape[-1])]
    present = tuple(np.isfinite(cols[j]) for j in (1, 3, 6))
    shape = np.shape(mu_f)
    with np.errstate(invalid="ignore", over="ignore"):  # the branches of absent elements are discarded
        out = gaussian_element(np.asarray(mu_f, dtype=float), sigma_f, sigma_v, k, c, cols, present)
    return tuple(np.broadcast_to(o, shape).copy() for o in out)


@dataclass(frozen=True)
class EquivalentLinear:
    """The equivalent-linear car of D designs on one road.

    Attributes
    ----------
    system : SystemMatrices; the equivalent linear model (C, K and the wheel-load rows replaced)
    k_eq, c_eq : ndarray, shape (D, 4); equivalent spring (N/m) and damping (N s/m) per corner
    mean_state : ndarray, shape (D, 8); the mean DOF positions (m, rad): the settling of the body
    mean_stroke : ndarray, shape (D, 4), m;  mean_load_factor : ndarray, shape (D, 4)
    bump_probability, rebound_probability : ndarray, shape (D, 4); Gaussian P(stop in contact)
    lift_probability : ndarray, shape (D, 4); Gaussian P(F_d/G < −1)
    iterations : ndarray, shape (D,), int; fixed-point iterations of each design to :data:`TOLERANCE`
    """

    system: SystemMatrices
    k_eq: np.ndarray
    c_eq: np.ndarray
    mean_state: np.ndarray
    mean_stroke: np.ndarray
    mean_load_factor: np.ndarray
    bump_probability: np.ndarray
    rebound_probability: np.ndarray
    lift_probability: np.ndarray
    iterations: np.ndarray

    def design(self, index: int) -> "EquivalentLinear":
        """The equivalent-linear car of design ``index`` alone (a batch of one)."""
        sl = slice(index, index + 1)
        return EquivalentLinear(self.system[sl], *(getattr(self, f.name)[sl] for f in dataclasses.fields(self)[1:]))

    def to_dict(self, index: int = 0) -> dict:
        per = lambda a: dict(zip(CORNERS, np.asarray(a)[index].tolist()))  # noqa: E731
        return {"k_eq": per(self.k_eq), "c_eq": per(self.c_eq), "mean_stroke_m": per(self.mean_stroke),
                "mean_body_heave_m": float(self.mean_state[index, 1]),
                "bump_probability": per(self.bump_probability), "rebound_probability": per(self.rebound_probability),
                "lift_probability": per(self.lift_probability), "iterations": int(self.iterations[index]),
                "units": {"k_eq": "N/m", "c_eq": "N s/m"}}


def _with_elements(system: SystemMatrices, outer: np.ndarray, k: np.ndarray, c: np.ndarray, k_eq: np.ndarray,
                   c_eq: np.ndarray) -> SystemMatrices:
    """The linear model with each corner's spring and damper replaced by (k_eq, c_eq); ``outer`` the
    s_iᵀ s_i of the corners (:func:`workbench.model.corner_elements`)."""
    K = system.K + np.einsum("di,dijk->djk", k_eq - k, outer)
    C = system.C + np.einsum("di,dijk->djk", c_eq - c, outer)
    # Dynamic wheel loads F_di = k (z_w − z_corner) + c (...) + m z̈_w: rows scale with the element.
    load_z = system.load_z * (k_eq / k)[:, :, None]
    load_v = system.load_v * (c_eq / c)[:, :, None]
    inv_g = 1.0 / system.static_load[:, :, None]
    fz, fv = load_z * inv_g, load_v * inv_g
    return dataclasses.replace(system, K=K, C=C, load_z=load_z, load_v=load_v, factor_z=fz, factor_v=fv,
                               mean_factor_z=fz.mean(axis=1, keepdims=True), mean_factor_v=fv.mean(axis=1, keepdims=True))


def equivalent_linearization(system: SystemMatrices, road: Road, vehicle: Vehicle,
                             discretisation: Discretisation = "newmark",
                             elements: np.ndarray | None = None) -> EquivalentLinear:
    """The equivalent-linear car of the designs in ``system`` (see the module docstring).

    The designs are iterated together, each to its own fixed point: a design leaves the batch when
    it has converged, so its result does not depend on the others in the batch. ``elements``
    (D, ELEMENT_WIDTH): per-design element parameters (:func:`workbench.vehicle.vehicle_batch`) in place of
    ``vehicle``'s.
    """
    lines = road_lines(road, vehicle.linear_part(), discretisation)
    D = system.n_designs
    q9 = np.tile(vehicle.element_array(), (D, 1)) if elements is None else np.asarray(elements, dtype=float)
    q = corner_element_parameters(q9, system.static_stroke)  # about the laden rest position
    P = system.static_stop_force
    _, K0, outer, k, c = corner_elements(system, vehicle)  # K0: the seat element only
    S = system.stroke
    W = np.zeros((8, 8))
    W[np.arange(4, 8), np.arange(4, 8)] = vehicle.tyre_stiffness
    G = np.concatenate([lines.G_right, lines.G_left]) * lines.df
    w_rate = G * np.tile(lines.omega_sys, 2) ** 2
    k_eq, c_eq, mu = k.copy(), c.copy(), np.zeros((D, 8))
    P_b, P_r, iterations = np.zeros((D, 4)), np.zeros((D, 4)), np.zeros(D, dtype=int)
    active = np.arange(D)
    for iteration in range(1, MAX_ITERATIONS + 1):
        a = active
        eq = _with_elements(system[a], outer[a], k[a], c[a], k_eq[a], c_eq[a])
        Y, rows = responses(eq, lines, "objectives")
        S2 = np.abs(Y[:, rows["stroke"]]) ** 2
        sigma_f, sigma_v = np.sqrt(S2 @ G), np.sqrt(S2 @ w_rate)
        m = _mean_state(mu[a], sigma_f, sigma_v, K0[a], S[a], outer[a], W, k[a], c[a], q[a], P[a])
        _, k_new, c_new, P_b[a], P_r[a] = element_expectations(np.einsum("dij,dj->di", S[a], m), sigma_f, sigma_v,
                                                               k[a], c[a], q[a])
        change = np.maximum(np.max(np.abs(k_new - k_eq[a]) / k_eq[a], axis=1),
                            np.max(np.abs(c_new - c_eq[a]) / c_eq[a], axis=1))
        k_eq[a], c_eq[a], mu[a], iterations[a] = k_new, c_new, m, iteration
        active = a[change > TOLERANCE]
        if active.size == 0:
            break
    else:
        worst = active[0]
        raise NumericalError(f"the equivalent linearization did not reach a fixed point in {MAX_ITERATIONS} "
                             f"iterations (relative change {change.max():.2e}) for design "
                             f"{np.array2string(system.designs[worst], separator=', ')}")
    eq = _with_elements(system, outer, k, c, k_eq, c_eq)
    Y, rows = responses(eq, lines, "all")
    sigma_lf = np.sqrt(np.abs(Y[:, rows["wheel_load_factor"]]) ** 2 @ G)
    mean_tyre = -vehicle.tyre_stiffness * mu[:, 4:]  # the road's mean is zero
    mean_lf = mean_tyre / system.static_load
    lift = _cdf((-1.0 - mean_lf) / np.maximum(sigma_lf, 1e-300))
    mu_f = np.einsum("dij,dj->di", S, mu)
    return EquivalentLinear(eq, k_eq, c_eq, mu, mu_f, mean_lf, P_b, P_r, lift, iterations)


def _mean_state(mu, sigma_f, sigma_v, K0, S, outer, W, k, c, q, P) -> np.ndarray:
    """The mean DOF positions of the equation K₀ μ + Σ sᵢᵀ (E[Fᵢ] − Pᵢ) + W μ = 0, by Newton's method (its
    Jacobian is the equivalent stiffness), each design to its own convergence; Pᵢ the stops' force at
    rest (the laden position)."""
    mu = mu.copy()
    todo = np.arange(mu.shape[0])
    for _ in range(20):
        t = todo
        mean_F, k_new, _, _, _ = element_expectations(np.einsum("dij,dj->di", S[t], mu[t]), sigma_f[t], sigma_v[t],
                                                      k[t], c[t], q[t])
        residual = np.einsum("djk,dk->dj", K0[t], mu[t]) + np.einsum("dij,di->dj", S[t], mean_F - P[t]) + mu[t] @ W
        J = K0[t] + np.einsum("di,dijk->djk", k_new, outer[t]) + W
        step = np.linalg.solve(J, residual[..., None])[..., 0]
        mu[t] = mu[t] - step
        todo = t[~np.all(np.abs(step) <= 1e-13 + 1e-10 * np.abs(mu[t]), axis=1)]
        if todo.size == 0:
            break
    return mu
