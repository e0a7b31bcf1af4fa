"""The objectives F1, F2, F3 (paper section 3, docs/method.md): each defined once, used by every engine.

* F1, comfort (Eqs. 23-24), m/s²: ISO 2631-1 Wk-weighted RMS of the seat acceleration z̈1 by
  the one-third-octave band method. From a record: :func:`comfort_objective`. A periodic record
  is analysed over its whole periods. The frequency-domain engines weight each line's power by
  the same band factor (:func:`workbench.comfort.band_weight`).
* F2, road holding (Eqs. 25-33): RMS over time of the four-wheel mean of the dynamic load factor
  F_di/G_i. The mean is a row of the symbolic model (``mean_factor_*`` in
  :func:`workbench.model.symbolic_model`); F2 is its RMS (:func:`road_holding_objective`).
  The ``absolute`` convention (a reading of Eq. 25 that reproduces the paper's Table 9) takes the
  mean of the magnitudes |F_di/G_i| instead (:func:`road_holding_absolute`); the frequency domain
  gives its exact Gaussian value (:func:`road_holding_absolute_gaussian`).
* F3, suspension stroke (Eqs. 34-38), mm: 1000 × the largest per-wheel peak of the relative
  displacement f_di (:func:`stroke_objective`). Per-wheel peaks of records come from
  :func:`wheel_peaks` (signed as in the paper, or absolute); the frequency domain estimates
  them from spectral moments (:func:`peak_estimates`, numpy or CasADi).

:class:`Metrics` holds every per-design, per-realization result of a time-domain engine.

References
----------
A. G. Davenport, Note on the distribution of the largest value of a random function with
application to gust loading, Proc. Inst. Civ. Eng. 28 (1964) 187-196.
S. O. Rice, Mathematical analysis of random noise, Bell Syst. Tech. J. 23-24 (1944-45).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from workbench.comfort import weighted_rms_bands
from workbench.errors import InputError

OBJECTIVES: tuple[str, ...] = ("F1", "F2", "F3")
OBJECTIVE_UNITS: dict[str, str] = {"F1": "m/s^2", "F2": "1", "F3": "mm"}
#: The units of an evaluation's JSON object (``to_dict()``, either method): the objectives and the RMS values.
RESULT_UNITS: dict[str, str] = {**OBJECTIVE_UNITS, "z": "m (z3, z4: rad)", "zdot": "m/s (rad/s)",
                                "zddot": "m/s^2 (rad/s^2)", "stroke": "m"}
EULER_GAMMA = 0.5772156649015329
#: u/σ_ref nodes of the trapezoid rule of the smooth expected maximum (:func:`peak_estimates`).
SMOOTH_NODES = np.linspace(0.0, 12.0, 481)


#: The model's intended range: above this speed (m/s) the input is more likely km/h than a car.
SPEED_LIMIT = 70.0
#: Beyond this F3 (mm) no real suspension travels: the linear car has no stops to hold it.
STROKE_LIMIT = 250.0


#: A road holding F2 at or above this leaves the linear car's range: the Gaussian wheel load then falls below zero
#: (F_d/G < −1, a lift-off the bilateral tyre cannot make) more than 2.3 % of the time (P(z < −1/F2)).
LIFT_OFF_F2 = 0.5


def outside_linear_range(F: np.ndarray) -> np.ndarray:
    """Where objectives (..., 3) leave the linear car's range: F2 >= :data:`LIFT_OFF_F2` (the tyre would lift off)
    or F3 > :data:`STROKE_LIMIT` mm (beyond any suspension travel)."""
    F = np.asarray(F, dtype=float)
    return (F[..., 1] >= LIFT_OFF_F2) | (F[..., 2] > STROKE_LIMIT)


def range_notes(speed: float, F3: float | None = None, *, bump_stops: bool = False) -> list[str]:
    """One line for each input or result outside the range the model is meant for (empty if none)."""
    notes = []
    if speed > SPEED_LIMIT:
        notes.append(f"speed = {speed:g} m/s ({3.6 * speed:g} km/h) is above {SPEED_LIMIT:g} m/s, beyond a passenger "
                     "car's range (speeds are in m/s: did you give km/h?)")
    if F3 is not None and F3 > STROKE_LIMIT:
        notes.append(f"F3 = {F3:.4g} mm is beyond any real suspension travel ({STROKE_LIMIT:g} mm); " + (
            "check the inputs (the car's bump stops did not hold it)" if bump_stops else
            "the car has no bump stops: add them (--vehicle bump_gap=...,bump_stiffness=...) or check the inputs"))
    return notes


def rms(x: np.ndarray) -> np.ndarray:
    """Root mean square over the last (time) axis (Eqs. 19-21)."""
    return np.sqrt(np.mean(np.square(x), axis=-1))


def comfort_objective(seat_acceleration: np.ndarray, dt: float, *, period: int | None = None) -> np.ndarray:
    """F1 (m/s²) of seat-acceleration records of shape (..., n).

    With ``period`` (samples per period of a periodic record) the band analysis takes the
    record's whole periods, whose periodogram is the line spectrum exactly. The record of
    t = 0 .. duration inclusive holds one closing sample more (5 001 for a 5 000-sample period);
    analysed whole, its rectangular window spreads each line over neighbouring DFT bins and
    across band edges (up to 6e-4 relative in F1 on the paper's grid).
    """
    n = seat_acceleration.shape[-1]
    if period is not None and n >= period:
        seat_acceleration = seat_acceleration[..., :(n // period) * period]
    return weighted_rms_bands(seat_acceleration, dt)


def road_holding_objective(mean_load_factor: np.ndarray) -> np.ndarray:
    """F2 of records of the four-wheel mean load factor, shape (..., n): their RMS (Eq. 25)."""
    return rms(mean_load_factor)


#: The contact-force thresholds c of the contact probability (fractions of the static load): P(G_i + T_i <= c G_i),
#: the probability that a wheel's contact force falls to c times its static load or below (Dahlberg, J. Sound Vib.
#: 58 (1978) 179-187, road holding as a probability). 0 on a unilateral tyre is the airborne fraction.
CONTACT_THRESHOLDS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
DEFAULT_CONTACT_THRESHOLD = 0.2


def contact_threshold_index(threshold: float) -> int:
    """The index of ``threshold`` in :data:`CONTACT_THRESHOLDS` (the time-domain engines count those)."""
    for i, c in enumerate(CONTACT_THRESHOLDS):
        if threshold == c:
            return i
    raise InputError("contact_threshold", threshold, "one of " + ", ".join(f"{c:g}" for c in CONTACT_THRESHOLDS)
                     + " (the contact force as a fraction of the static load)")


def contact_fraction(factors: np.ndarray) -> np.ndarray:
    """The fraction of the samples with F_di/G_i <= c − 1 (the contact force at or below c G_i), for each c of
    :data:`CONTACT_THRESHOLDS`: records (..., 4, n) give (..., len(CONTACT_THRESHOLDS), 4)."""
    levels = np.asarray(CONTACT_THRESHOLDS)[:, None, None] - 1.0
    return (factors[..., None, :, :] <= levels).mean(axis=-1)


def contact_probability_gaussian(mean: np.ndarray, std: np.ndarray, threshold: float) -> np.ndarray:
    """P(F_di/G_i <= c − 1) of a Gaussian load factor with ``mean`` and ``std`` (Dahlberg 1978)."""
    from scipy.special import ndtr
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (threshold - 1.0 - np.asarray(mean)) / np.asarray(std)
    return ndtr(z)


def road_holding_absolute(factors: np.ndarray) -> np.ndarray:
    """F2 in the ``absolute`` convention from records of F_di/G_i, shape (..., 4, n): the RMS over
    time of the four-wheel mean of |F_di/G_i|."""
    return rms(np.abs(factors).mean(axis=-2))


def road_holding_absolute_gaussian(cov):
    """F2 in the ``absolute`` convention for zero-mean jointly Gaussian load factors with
    covariance ``cov`` (numpy (..., 4, 4), or a CasADi 4×4 matrix).

    F2² = E[(Σ|x_i|/4)²] = Σ_ij E|x_i||x_j| / 16, with E|x_i|² = σ_i² and, for i ≠ j,
    E|x_i||x_j| = (2σ_iσ_j/π)(√(1 − ρ²) + ρ arcsin ρ) (ρ the correlation of x_i and x_j).
    """
    if isinstance(cov, (ca.SX, ca.MX, ca.DM)):
        sqrt, asin, fmin, fmax = ca.sqrt, ca.asin, ca.fmin, ca.fmax
        entry = lambda i, j: cov[i, j]  # noqa: E731
    else:
        cov = np.asarray(cov, dtype=float)
        sqrt, asin, fmin, fmax = np.sqrt, np.arcsin, np.fmin, np.fmax
        entry = lambda i, j: cov[..., i, j]  # noqa: E731
    total = 0.0
    for i in range(4):
        total = total + entry(i, i)
        for j in range(i + 1, 4):
            si, sj = sqrt(entry(i, i)), sqrt(entry(j, j))
            rho = fmax(fmin(entry(i, j) / (si * sj), 1.0), -1.0)  # rounding can step just past ±1
            total = total + 2.0 * (2.0 * si * sj / np.pi) * (sqrt(1.0 - rho * rho) + rho * asin(rho))
    return sqrt(total / 16.0)


def wheel_peaks(stroke: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-wheel peaks (m) of relative-displacement records f_di of shape (..., 4, n), in both F3
    conventions: the largest f_di over time, as the paper (Eq. 34), and the largest |f_di|."""
    return stroke.max(axis=-1), np.abs(stroke).max(axis=-1)


class _NumpyOps:
    """Array operations of :func:`peak_estimates` on numpy arrays, wheels on the last axis."""

    sqrt, log, exp, fmax, abs = np.sqrt, np.log, np.exp, np.fmax, np.abs

    @staticmethod
    def max_wheels_kept(a):
        return np.max(a, axis=-1, keepdims=True)

    @staticmethod
    def wheel(a, i):  # one wheel, with a trailing axis for the integration nodes
        return a[..., i, None]

    @staticmethod
    def mean_wheels(a):
        return np.mean(a, axis=-1, keepdims=True)

    @staticmethod
    def max_wheels(a):
        return a.max(axis=-1)

    @staticmethod
    def nodes(scale):
        return scale * SMOOTH_NODES

    @staticmethod
    def trapezoid(values, step):
        return (step * (values.sum(axis=-1, keepdims=True)
                        - 0.5 * (values[..., :1] + values[..., -1:])))[..., 0]


class _CasadiOps:
    """The same operations on CasADi column vectors (one entry per wheel)."""

    sqrt, log, exp, fmax, abs = ca.sqrt, ca.log, ca.exp, ca.fmax, ca.fabs

    @staticmethod
    def max_wheels_kept(a):
        return ca.mmax(a)

    @staticmethod
    def wheel(a, i):
        return a[i]

    @staticmethod
    def mean_wheels(a):
        return ca.sum1(a) / a.numel()

    @staticmethod
    def max_wheels(a):
        return ca.mmax(a)

    @staticmethod
    def nodes(scale):
        return scale * ca.DM(SMOOTH_NODES).T

    @staticmethod
    def trapezoid(values, step):
        return step * (ca.sum2(values) - 0.5 * (values[0] + values[-1]))


def _ops(m0):
    return _CasadiOps if isinstance(m0, (ca.SX, ca.MX, ca.DM)) else _NumpyOps


def davenport_peak(m0, m2, duration: float, *, two_sided: bool = False):
    """Davenport's expected largest peak of a zero-mean Gaussian process over ``duration`` s,
    σ (√(2 ln νT) + γ/√(2 ln νT)), from its spectral moments m0 = Σ S Δf and m2 = Σ ω² S Δf;
    ν = √(m2/m0)/2π is Rice's zero up-crossing rate, doubled for the peaks of |x| (``two_sided``).
    Returns (peak, ν) for numpy arrays or CasADi expressions."""
    ops = _ops(m0)
    nu = (2.0 if two_sided else 1.0) * ops.sqrt(m2 / m0) / (2 * np.pi)
    a = ops.sqrt(2 * ops.log(ops.fmax(nu * duration, np.e)))  # the expansion needs νT > 1: floor at e
    return ops.sqrt(m0) * (a + EULER_GAMMA / a), nu


def expected_peaks(m0, m2, duration: float, *, absolute: bool = False, mean=None):
    """Davenport's expected largest peak of each wheel's f_di (or |f_di|, ``absolute``) over ``duration``
    s, shifted by its ``mean`` (|mean|), and the crossing rate ν: :func:`peak_estimates` without the
    smooth maximum over the wheels."""
    davenport, nu = davenport_peak(m0, m2, duration, two_sided=absolute)
    if mean is None:
        return davenport, nu
    if _ops(m0) is _NumpyOps:
        mean = np.asarray(mean, dtype=float)
    return (_ops(m0).abs(mean) if absolute else mean) + davenport, nu


def peak_estimates(m0, m2, duration: float, *, absolute: bool = False, mean=None):
    """Expected peaks of the four relative displacements from their spectral moments.

    Parameters
    ----------
    m0, m2 : ndarray, shape (..., 4), or CasADi column vectors (4×1)
        Spectral moments Σ S Δf and Σ ω'² S Δf of each f_di (m², m²/s²).
    duration : float, s
        Record length T_r.
    absolute : bool
        The peaks of |f_di| (F3's absolute convention): crossings of ±u, twice the rate.
    mean : ndarray, shape (..., 4), or a CasADi column vector, m, optional
        Mean of each process (a settled body): the level u is crossed at the rate of u − mean
        (and of u + mean for ``absolute``), and Davenport's peak is mean + peak (|mean| + peak).

    Returns
    -------
    davenport : (..., 4), m
        Davenport's expected largest peak of each wheel over T_r,
        σ (√(2 ln νT_r) + γ/√(2 ln νT_r)), with the zero up-crossing rate ν = √(m2/m0)/2π (Rice).
    smooth : (...), m
        The expected maximum over the four wheels together under Poisson up-crossings,
        ∫_0^∞ 1 − exp(−T_r Σ_i ν_i e^{−u²/2σ_i²}) du: a smooth function of the design for NLP
        solvers (Davenport's formula is the asymptotic expansion of the same integral for one wheel).
    crossing_rate : (..., 4), Hz
        ν of each wheel (2ν for ``absolute``).
    """
    ops = _ops(m0)
    peak, nu = expected_peaks(m0, m2, duration, absolute=absolute, mean=mean)
    sigma_ref = ops.sqrt(ops.mean_wheels(m0))  # scale of the integration nodes
    if mean is None:
        u = ops.nodes(sigma_ref)
        rate = 0.0
        for i in range(4):
            rate = rate + ops.wheel(nu, i) * ops.exp(-u**2 / (2 * ops.wheel(m0, i)))
        smooth = ops.trapezoid(1.0 - ops.exp(-duration * rate), sigma_ref * float(SMOOTH_NODES[1] - SMOOTH_NODES[0]))
        return peak, smooth, nu
    if ops is _NumpyOps:
        mean = np.asarray(mean, dtype=float)
    reach = sigma_ref + ops.max_wheels_kept(ops.abs(mean)) / SMOOTH_NODES[-1]  # nodes cover the mean
    u = ops.nodes(reach)
    rate = 0.0
    for i in range(4):
        up = ops.exp(-(u - ops.wheel(mean, i)) ** 2 / (2 * ops.wheel(m0, i)))
        if absolute:  # the two-sided rate shared by the crossings of +u and of −u
            up = 0.5 * (up + ops.exp(-(u + ops.wheel(mean, i)) ** 2 / (2 * ops.wheel(m0, i))))
        rate = rate + ops.wheel(nu, i) * up
    smooth = ops.trapezoid(1.0 - ops.exp(-duration * rate), reach * float(SMOOTH_NODES[1] - SMOOTH_NODES[0]))
    return peak, smooth, nu


def stroke_objective(peaks):
    """F3 (mm) from per-wheel peaks (m) of shape (..., 4) (numpy) or 4×1 (CasADi): the largest."""
    return 1000.0 * _ops(peaks).max_wheels(peaks)


@dataclass(frozen=True)
class Metrics:
    """Per-design, per-realization results of a time-domain analysis.

    Attributes
    ----------
    rms_z, rms_zdot, rms_zddot : ndarray, shape (D, R, 8)
        RMS of each DOF's displacement (m, rad), velocity and acceleration.
    F1 : ndarray, shape (D, R), m/s²
    F2 : ndarray, shape (D, R); Eq. 25 as printed (``signed`` convention)
    F3 : ndarray, shape (D, R), mm; the largest signed stroke (Eq. 34, the ``signed`` convention)
    F3_absolute : ndarray, shape (D, R), mm; the largest |f_di| (the ``absolute`` convention)
    rms_stroke : ndarray, shape (D, R, 4), m
    peak_load_factor : ndarray, shape (D, R, 4)
        max over time of |F_di|/G_i; above 1 the wheel leaves the road.
    F2_absolute : ndarray, shape (D, R); F2 in the ``absolute`` convention
    contact_fraction : ndarray, shape (D, R, 6, 4); the fraction of the record with each wheel's contact
        force at or below c times its static load, for each c of :data:`CONTACT_THRESHOLDS`
    """

    rms_z: np.ndarray
    rms_zdot: np.ndarray
    rms_zddot: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    F3: np.ndarray
    rms_stroke: np.ndarray
    peak_load_factor: np.ndarray
    F2_absolute: np.ndarray
    contact_fraction: np.ndarray
    F3_absolute: np.ndarray

    @classmethod
    def concatenate(cls, parts: Sequence["Metrics"], *, axis: int) -> "Metrics":
        """Join metrics of chunks along the design (0) or realization (1) axis."""
        return concatenate_fields(cls, parts, axis)


def concatenate_fields(cls, parts, axis: int):
    """A dataclass of arrays joined field by field along ``axis`` (chunks of designs or realizations)."""
    return cls(**{n: np.concatenate([getattr(p, n) for p in parts], axis=axis) for n in cls.__dataclass_fields__})


@dataclass(frozen=True)
class PeakMetrics:
    """The largest values of the records (what a road event is judged by), per design and realization.

    Attributes
    ----------
    seat_acceleration : ndarray, shape (D, R); max |z̈1|, m/s² (unweighted)
    stroke : ndarray, shape (D, R, 4); max |f_di|, m
    tyre_force : ndarray, shape (D, R, 4); max |F_di|, N (the dynamic wheel load)
    """

    seat_acceleration: np.ndarray
    stroke: np.ndarray
    tyre_force: np.ndarray

    concatenate = classmethod(concatenate_fields)

    def to_dict(self, index: int, corners: Sequence[str]) -> dict:
        """Means over realizations and the largest value, for design ``index``."""
        def stat(a: np.ndarray) -> dict:
            return {"mean": a.mean(axis=0).tolist(), "max": a.max(axis=0).tolist()}
        return {"seat_acceleration": stat(self.seat_acceleration[index]),
                "stroke": {k: dict(zip(corners, v)) for k, v in stat(self.stroke[index]).items()},
                "tyre_force": {k: dict(zip(corners, v)) for k, v in stat(self.tyre_force[index]).items()},
                "units": {"seat_acceleration": "m/s^2", "stroke": "m", "tyre_force": "N"}}
