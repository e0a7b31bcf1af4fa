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
:func:`workbench.vehicle.element_laws`; ``tests/test_equivalent.py`` checks them by quadrature of
the CasADi laws. A unilateral tyre has no linear counterpart: its Gaussian probability of lift-off,
P(F_d/G < −1), is reported per wheel, and the tyre is kept linear.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import NumericalError
from workbench.road import Road
from workbench.transfer import Discretisation, responses, road_lines
from workbench.vehicle import CORNERS, SystemMatrices, Vehicle, corner_elements

MAX_ITERATIONS = 200
TOLERANCE = 1e-9
_SQRT2 = math.sqrt(2.0)
_SQRT2PI = math.sqrt(2.0 * math.pi)


def _pdf(x):
    return np.exp(-0.5 * x * x) / _SQRT2PI


def _cdf(x):
    from scipy.special import ndtr
    return ndtr(x)


def _ramp_moments(m: np.ndarray, s: np.ndarray):
    """E[e], E[e²], E[e³] and P(e > 0) of e = max(0, u), u ~ N(m, s²) (s > 0)."""
    a = m / s
    P, phi = _cdf(a), _pdf(a)
    e1 = m * P + s * phi
    e2 = (m * m + s * s) * P + m * s * phi
    e3 = (m ** 3 + 3 * m * s * s) * P + (m * m + 2 * s * s) * s * phi
    return e1, e2, e3, P


def element_expectations(mu_f, sigma_f, sigma_v, k, c, q):
    """Gaussian expectations of the suspension element law, per corner.

    Parameters
    ----------
    mu_f, sigma_f : ndarray; mean and standard deviation of the stroke f_d, m
    sigma_v : ndarray; standard deviation of the stroke rate, m/s (its mean is zero)
    k, c : ndarray; the design's spring (N/m) and mean damping (N s/m)
    q : ndarray, shape (8,); the element parameters (:meth:`Vehicle.element_array`)

    Returns
    -------
    mean_force, k_eq, c_eq : ndarray; E[F] (N), E[∂F/∂f] (N/m), E[∂F/∂ḟ] (N s/m)
    bump_probability, rebound_probability : ndarray; P(stop in contact)
    """
    r, v_k, p, g_b, k_b, k_b3, g_r, k_r = q
    c_comp, c_reb = 2 * c / (1 + r), 2 * r * c / (1 + r)
    sv = np.maximum(sigma_v, 1e-300)
    # Damper: D(v) = c_v v below |v| = v_k, slope p c_v above (continuous), c_v = c_reb for v > 0.
    if math.isinf(v_k):
        tail, half = 0.0, sv / _SQRT2PI  # P(v > v_k); E[D⁺]/c_v = E[v; v > 0]
    else:
        a = v_k / sv
        tail = 1.0 - _cdf(a)
        half = sv * (_pdf(0.0) - _pdf(a)) + (1 - p) * v_k * tail + p * sv * _pdf(a)
    c_eq = 0.5 * (c_comp + c_reb) * ((1 - 2 * tail) + 2 * p * tail)
    mean_damper = (c_reb - c_comp) * half  # rebound minus compression: the jacking force
    sf = np.maximum(sigma_f, 1e-300)
    mean_force = k * mu_f + mean_damper
    k_eq = np.broadcast_to(np.asarray(k, dtype=float), np.shape(mu_f)).copy()
    P_bump = np.zeros(np.shape(mu_f))
    P_reb = np.zeros(np.shape(mu_f))
    if not math.isinf(g_b):  # e = max(0, −f − g_b): force −(k_b e + k_b3 e³)
        e1, e2, e3, P_bump = _ramp_moments(-mu_f - g_b, sf)
        mean_force = mean_force - (k_b * e1 + k_b3 * e3)
        k_eq = k_eq + k_b * P_bump + 3 * k_b3 * e2
    if not math.isinf(g_r):  # e = max(0, f − g_r): force k_r e
        e1, _, _, P_reb = _ramp_moments(mu_f - g_r, sf)
        mean_force = mean_force + k_r * e1
        k_eq = k_eq + k_r * P_reb
    return mean_force, k_eq, np.broadcast_to(c_eq, np.shape(mu_f)).copy(), P_bump, P_reb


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
    iterations : int; fixed-point iterations to :data:`TOLERANCE`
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
    iterations: int

    def to_dict(self, index: int = 0) -> dict:
        per = lambda a: dict(zip(CORNERS, np.asarray(a)[index].tolist()))  # noqa: E731
        return {"k_eq": per(self.k_eq), "c_eq": per(self.c_eq), "mean_stroke_m": per(self.mean_stroke),
                "mean_body_heave_m": float(self.mean_state[index, 1]),
                "bump_probability": per(self.bump_probability), "rebound_probability": per(self.rebound_probability),
                "lift_probability": per(self.lift_probability), "iterations": self.iterations,
                "units": {"k_eq": "N/m", "c_eq": "N s/m"}}


def _with_elements(system: SystemMatrices, outer: np.ndarray, k: np.ndarray, c: np.ndarray, k_eq: np.ndarray,
                   c_eq: np.ndarray) -> SystemMatrices:
    """The linear model with each corner's spring and damper replaced by (k_eq, c_eq); ``outer`` the
    s_iᵀ s_i of the corners (:func:`workbench.vehicle.corner_elements`)."""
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
                             discretisation: Discretisation = "newmark") -> EquivalentLinear:
    """The equivalent-linear car of the designs in ``system`` (see the module docstring)."""
    lines = road_lines(road, vehicle.linear_part(), discretisation)
    q = vehicle.element_array()
    _, K0, outer, k, c = corner_elements(system, vehicle)  # K0: the seat element only
    D = system.n_designs
    S = system.stroke
    W = np.zeros((8, 8))
    W[np.arange(4, 8), np.arange(4, 8)] = vehicle.tyre_stiffness
    G = np.concatenate([lines.G_right, lines.G_left]) * lines.df
    w_rate = G * np.tile(lines.omega_sys, 2) ** 2
    k_eq, c_eq, mu = k.copy(), c.copy(), np.zeros((D, 8))
    for iteration in range(1, MAX_ITERATIONS + 1):
        eq = _with_elements(system, outer, k, c, k_eq, c_eq)
        Y, rows = responses(eq, lines, "objectives")
        S2 = np.abs(Y[:, rows["stroke"]]) ** 2
        sigma_f, sigma_v = np.sqrt(S2 @ G), np.sqrt(S2 @ w_rate)
        for _ in range(20):  # the mean equation, by Newton (its Jacobian is the equivalent stiffness)
            mu_f = np.einsum("dij,dj->di", S, mu)
            mean_F, k_new, c_new, P_b, P_r = element_expectations(mu_f, sigma_f, sigma_v, k, c, q[:8])
            residual = np.einsum("djk,dk->dj", K0, mu) + np.einsum("dij,di->dj", S, mean_F) + mu @ W
            J = K0 + np.einsum("di,dijk->djk", k_new, outer) + W
            step = np.linalg.solve(J, residual[..., None])[..., 0]
            mu = mu - step
            if np.all(np.abs(step) <= 1e-13 + 1e-10 * np.abs(mu)):
                break
        mu_f = np.einsum("dij,dj->di", S, mu)
        _, k_new, c_new, P_b, P_r = element_expectations(mu_f, sigma_f, sigma_v, k, c, q[:8])
        change = max(np.max(np.abs(k_new - k_eq) / k_eq), np.max(np.abs(c_new - c_eq) / c_eq))
        k_eq, c_eq = k_new, c_new
        if change <= TOLERANCE:
            break
    else:
        raise NumericalError(f"the equivalent linearization did not reach a fixed point in {MAX_ITERATIONS} "
                             f"iterations (relative change {change:.2e}) for design "
                             f"{np.array2string(system.designs[0], separator=', ')}")
    eq = _with_elements(system, outer, k, c, k_eq, c_eq)
    Y, rows = responses(eq, lines, "all")
    sigma_lf = np.sqrt(np.abs(Y[:, rows["load_factor"]]) ** 2 @ G)
    mean_tyre = -vehicle.tyre_stiffness * mu[:, 4:]  # the road's mean is zero
    mean_lf = mean_tyre / system.static_load
    lift = _cdf((-1.0 - mean_lf) / np.maximum(sigma_lf, 1e-300))
    return EquivalentLinear(eq, k_eq, c_eq, mu, mu_f, mean_lf, P_b, P_r, lift, iteration)
