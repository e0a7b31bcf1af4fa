"""The International Roughness Index (IRI): the Golden Car quarter car over a profile or a spectrum.

The IRI is the accumulated suspension motion of the standard "Golden Car" driven over the
profile at 80 km/h, divided by the distance travelled (m/km). The quarter car, normalised by the
sprung mass, with the profile smoothed by a 250 mm moving average:

    z̈_s = −k2 (z_s − z_u) − c (ż_s − ż_u)
    μ z̈_u = k2 (z_s − z_u) + c (ż_s − ż_u) − k1 (z_u − y)

with k1 = 653 s⁻², k2 = 63.3 s⁻², c = 6.0 s⁻¹, μ = 0.15, and IRI = (1/L) ∫ |ż_s − ż_u| dt.

Two ways, tested against each other (``tests/test_road.py``):

* :func:`profile_iri`: simulate a sampled profile, either generated or measured. The
  recurrence is exact for a profile that is linear between samples (the state transition
  matrix, as in ASTM E1926), started from the profile's first 11 m as the standard does.
* :func:`spectrum_iri`: the closed form for a stationary Gaussian profile of spatial PSD G_d(n)
  (an ISO 8608 road's: :func:`workbench.road.iri_from_psd`, :meth:`workbench.road.Road.from_iri`).
  The relative velocity is then Gaussian, so E|ż_s − ż_u| = √(2/π) σ, with
  σ² = ∫ |H(2π n v)|² sinc²(π n b) G_d(n) dn. Here H is the Golden Car's response from elevation
  to relative velocity and b the 250 mm base of the moving average.

References
----------
M. W. Sayers, On the calculation of International Roughness Index from longitudinal road
profile, Transportation Research Record 1501 (1995) 1-12.
ASTM E1926-08, Standard practice for computing International Roughness Index of roads from
longitudinal profile measurements.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.errors import InputError

#: The Golden Car (Sayers 1995): spring rates and damping per unit sprung mass, and μ = m_u/m_s.
K1, K2, C, MU = 653.0, 63.3, 6.0, 0.15
SPEED = 80.0 / 3.6  # m/s
BASE = 0.25  # m, the moving average of the profile (the tyre's footprint)
INIT_LENGTH = 11.0  # m of profile that sets the initial state (ASTM E1926)

def _matrices() -> tuple[np.ndarray, np.ndarray]:
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-K2, -C, K2, C],
                  [0.0, 0.0, 0.0, 1.0],
                  [K2 / MU, C / MU, -(K1 + K2) / MU, -C / MU]])
    B = np.array([0.0, 0.0, 0.0, K1 / MU])
    return A, B


def golden_car_response(n: np.ndarray, speed: float = SPEED) -> np.ndarray:
    """Complex response of the relative velocity ż_s − ż_u to profile elevation at spatial
    frequency n (cycles/m) at ``speed`` (m/s), (m/s)/m."""
    A, B = _matrices()
    s = 2j * np.pi * np.asarray(n, dtype=float) * speed
    x = np.linalg.solve(s[..., None, None] * np.eye(4) - A, np.broadcast_to(B[:, None], s.shape + (4, 1)))[..., 0]
    return x[..., 1] - x[..., 3]


def spectrum_iri(n: np.ndarray, G: np.ndarray, dn: np.ndarray) -> float:
    """Closed-form IRI (m/km) of a stationary Gaussian profile whose spatial PSD is ``G`` (m³) on the
    lines ``n`` (cycles/m) of widths ``dn``: √(2/π) σ / v, σ² = Σ |H|² sinc²(n b) G dn."""
    sigma2 = np.sum(np.abs(golden_car_response(n)) ** 2 * np.sinc(n * BASE) ** 2 * G * dn)
    return 1000.0 * math.sqrt(2.0 / math.pi) * math.sqrt(sigma2) / SPEED


def moving_average(y: np.ndarray, dx: float, base: float = BASE) -> np.ndarray:
    """The profile averaged over ``base`` metres ahead of each point (ASTM E1926). The last
    points, with less profile ahead than the base, are dropped."""
    k = max(1, int(round(base / dx)))
    if y.shape[-1] <= k:
        raise InputError("profile length", float(y.shape[-1] * dx), f"more than the {base} m moving average")
    c = np.cumsum(np.concatenate([np.zeros(y.shape[:-1] + (1,)), y], axis=-1), axis=-1)
    return (c[..., k:] - c[..., :-k]) / k


def profile_iri(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """IRI (m/km) of profiles sampled at equal spacing: x (m, shape (n,)), y (m, shape (..., n)).

    The profile is smoothed by the 250 mm moving average, and the Golden Car runs over it at
    80 km/h. Its recurrence is the exact solution for an elevation linear between samples. It
    starts with both masses on the profile at its first point, moving with the mean slope of
    the first 11 m (ASTM E1926). The IRI is the mean |ż_s − ż_u| over the run, divided by the
    speed.
    """
    import scipy.linalg

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 1 or x.size < 3 or y.shape[-1] != x.size:
        raise InputError("profile", x.size, "at least 3 points, one elevation per distance")
    dx = float(np.diff(x).mean())
    if not np.all(np.isfinite(y)) or not np.allclose(np.diff(x), dx, rtol=1e-6, atol=1e-9) or dx <= 0:
        raise InputError("profile distances", dx, "finite elevations at equally spaced, increasing distances")
    if x[-1] - x[0] < 2 * INIT_LENGTH:
        raise InputError("profile length", float(x[-1] - x[0]), f"at least {2 * INIT_LENGTH:g} m")
    p = moving_average(y, dx)
    dt = dx / SPEED
    A, B = _matrices()
    # Exact step for an input linear over the step: x_{k+1} = Φ x_k + Γ0 y_k + Γ1 y_{k+1}, from the
    # exponential of the augmented matrix [[A, B, 0], [0, 0, 1/dt], [0, 0, 0]].
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4], M[4, 5] = A, B, 1.0 / dt
    E = scipy.linalg.expm(M * dt)
    Phi, G1 = E[:4, :4], E[:4, 5]
    G0 = E[:4, 4] - G1
    m = int(round(INIT_LENGTH / dx))
    state = np.zeros(p.shape[:-1] + (4,))
    state[..., 0] = state[..., 2] = p[..., 0]
    state[..., 1] = state[..., 3] = SPEED * (p[..., m] - p[..., 0]) / (m * dx)
    total = np.zeros(p.shape[:-1])
    for k in range(p.shape[-1] - 1):
        state = state @ Phi.T + p[..., k, None] * G0 + p[..., k + 1, None] * G1
        total += np.abs(state[..., 1] - state[..., 3])
    return 1000.0 * total * dt / ((p.shape[-1] - 1) * dx)
