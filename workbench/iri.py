"""The International Roughness Index (IRI) of a road profile: the Golden Car quarter car.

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
* :func:`iri_from_psd`: the closed form for a stationary Gaussian profile with an ISO 8608 PSD.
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
from dataclasses import dataclass

import numpy as np

from workbench.defaults import SEED
from workbench.errors import InputError, require_positive
from workbench.road import ROAD_CLASSES, SPATIAL_BAND, Road, spatial_psd

#: The Golden Car (Sayers 1995): spring rates and damping per unit sprung mass, and μ = m_u/m_s.
K1, K2, C, MU = 653.0, 63.3, 6.0, 0.15
SPEED = 80.0 / 3.6  # m/s
BASE = 0.25  # m, the moving average of the profile (the tyre's footprint)
INIT_LENGTH = 11.0  # m of profile that sets the initial state (ASTM E1926)
#: Sample spacing at which generated profiles are simulated, m. At 25 mm the linear
#: interpolation loses under 0.5 % of amplitude at the band's top (2.83 cycles/m), where the
#: moving average has already cut it to 0.36.
GENERATED_SPACING = 0.025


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


def iri_from_psd(roughness: float, *, waviness: float = 2.0, band: tuple[float, float] = SPATIAL_BAND,
                 lines: int = 4000) -> float:
    """Closed-form IRI (m/km) of a stationary Gaussian profile G_d(n) = roughness (n/n0)^(−w) over
    ``band`` (cycles/m), by the midpoint rule on ``lines`` logarithmically spaced lines."""
    roughness = require_positive("roughness", roughness)
    edges = np.geomspace(band[0], band[1], lines + 1)
    n = np.sqrt(edges[1:] * edges[:-1])
    dn = np.diff(edges)
    G = spatial_psd(n, waviness=waviness, level=roughness)
    sigma2 = np.sum(np.abs(golden_car_response(n)) ** 2 * np.sinc(n * BASE) ** 2 * G * dn)
    return 1000.0 * math.sqrt(2.0 / math.pi) * math.sqrt(sigma2) / SPEED


def roughness_for_iri(iri: float, *, waviness: float = 2.0, band: tuple[float, float] = SPATIAL_BAND) -> float:
    """The G_d(n0) (m³) whose closed-form IRI is ``iri`` (m/km): the IRI scales with √G_d(n0)."""
    iri = require_positive("iri", iri)
    if iri > 100.0:
        raise InputError("iri", iri, "an IRI in m/km up to 100 (a profile's IRI is 1-20 m/km on roads)")
    return (iri / iri_from_psd(1.0, waviness=waviness, band=band)) ** 2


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


def generated_profile(road: Road, *, length: float = 1000.0, seed: int = SEED, realization: int = 0,
                      spacing: float = GENERATED_SPACING) -> tuple[np.ndarray, np.ndarray]:
    """One track of a seeded realization of ``road`` in space: the harmonics (spatial frequencies
    f_k / v and amplitudes) and phases of the time domain's right track, ``length`` metres at
    ``spacing``. Returns x (m) and y (m).

    Space is the time of a road driven at 1 m/s, so the exact FFT synthesis of the time domain
    applies whenever the spatial grid is commensurate; otherwise the harmonics are summed directly.
    """
    import dataclasses

    from workbench.profiles import road_profile

    length = require_positive("length", length)
    spacing = require_positive("spacing", spacing)
    space = dataclasses.replace(road, speed=1.0, f_min=road.f_min / road.speed, f_max=road.f_max / road.speed,
                                df=road.df / road.speed, dt=spacing, duration=length)
    profile = road_profile(space, wheelbase=1.0, seed=seed, realizations=[realization])
    return profile.time, profile.displacement[0, 0]


@dataclass(frozen=True)
class RoadSummary:
    """What ``workbench road`` reports for a road: its ISO 8608 class limits and statistics."""

    road: Road
    roughness: float  # G_d(n0), m³
    class_limits: tuple[float, float]  # the class's G_d(n0) range, m³ (A from 0, H to infinity)
    rms_elevation: float  # m, over the road's spatial band
    rms_slope: float  # rad (m/m), over the band
    iri: float  # m/km, closed form
    iri_simulated: float  # m/km, over a generated profile
    simulated_length: float  # m

    def to_dict(self) -> dict:
        lo, hi = self.class_limits
        return {"road": self.road.to_dict(), "roughness_m3": self.roughness,
                "class_limits_m3": [lo, hi if math.isfinite(hi) else None],  # class H has no upper limit
                "spatial_band_cycles_per_m": [self.road.f_min / self.road.speed, self.road.f_max / self.road.speed],
                "rms_elevation_m": self.rms_elevation, "rms_slope": self.rms_slope, "iri": self.iri,
                "iri_simulated": self.iri_simulated, "simulated_length_m": self.simulated_length,
                "units": {"iri": "m/km", "roughness_m3": "G_d(n0) at n0 = 0.1 cycles/m"}}


def summarize_road(road: Road, *, seed: int = SEED, length: float = 1000.0) -> RoadSummary:
    """Class limits, RMS elevation and slope over the road's band, and its IRI (closed form and
    simulated over a ``length`` m realization)."""
    level = road.level
    geometric = ROAD_CLASSES[road.road_class]
    band = (road.f_min / road.speed, road.f_max / road.speed)
    n = road.frequencies / road.speed
    dn = road.df / road.speed
    G = spatial_psd(n, waviness=road.waviness, level=level)
    x, y = generated_profile(road, length=length, seed=seed)
    limits = (0.0 if road.road_class == "A" else geometric / 2.0, math.inf if road.road_class == "H" else 2.0 * geometric)
    return RoadSummary(road, level, limits, float(np.sqrt(np.sum(G * dn))),
                       float(np.sqrt(np.sum((2 * np.pi * n) ** 2 * G * dn))),
                       iri_from_psd(level, waviness=road.waviness, band=band), float(profile_iri(x, y)), length)
