"""ISO 2631-1 whole-body vibration: the Wk weighting, weighted RMS and the comfort scale.

Two ways to the frequency-weighted RMS acceleration ``a_w``:

* the **band method** of the paper (Eqs. 23-24): the RMS ``a_i`` of the signal in each
  one-third-octave band i (from its periodogram integrated over the band), weighted by the
  tabulated factor ``W_i`` (ISO 2631-1 Table 3), ``a_w = sqrt(Σ (W_i a_i)²)``;
* the **filter method**: the signal passed through the analytic Wk filter (ISO 2631-1
  Annex A), then its RMS.

References
----------
ISO 2631-1:1997, Mechanical vibration and shock - Evaluation of human exposure to whole-body
vibration - Part 1: General requirements. Table 3 (Wk), Annex A (filter), Annex C (comfort).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from workbench.errors import InputError, require_positive
from workbench.realizations import mean_var
from workbench.ride import RideBands, RideMetrics

#: Nominal one-third-octave band centres of ISO 2631-1 Table 3, Hz.
WK_BAND_CENTRES = np.array([
    0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15,
    4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0])
#: Wk weighting factors of ISO 2631-1 Table 3 (printed ×1000), dimensionless.
WK_TABLE = np.array([
    31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804,
    967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132]) / 1000.0
#: Band indices n of the exact base-10 centres 10^(n/10) Hz behind the nominal ones.
_BAND_INDEX = np.arange(-10, 20)

#: ISO 2631-1 Annex A (Table A.1) parameters of Wk (f in Hz).
WK_FILTER = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91)
#: The same for We (rotational vibration at the seat): no upward step.
WE_FILTER = dict(f1=0.4, f2=100.0, f3=1.0, f4=1.0, Q4=0.63)
WEIGHTINGS = {"Wk": WK_FILTER, "We": WE_FILTER}
#: Absorbed power's filter (Pradko and Lee, SAE 660139, 1966; the US Army's "6 W" criterion) as Project Chrono
#: codes it (src/chrono/utils/ChFilters.cpp, ChAbsorbed_Power_Vertical, BSD-3; a de-facto fit, not standard
#: text): H(s) = 14.5 s (s + 44) / ((s + 63)(s² + 24 s + 750)) on the seat's vertical acceleration in ft/s²,
#: P = mean(y²) in W. Its coefficients: gain, zero, real pole, and the quadratic's s and constant terms.
ABSORBED_POWER_FILTER = dict(gain=14.5, zero=44.0, pole=63.0, s1=24.0, s0=750.0)
FOOT = 0.3048  # m: the filter takes ft/s²
#: The US Army's tolerance limit of absorbed power at the driver's seat, W.
ABSORBED_POWER_LIMIT = 6.0

#: Comfort reactions of ISO 2631-1 Annex C (paper Table 3): (lower, upper, label), m/s².
COMFORT_SCALE: tuple[tuple[float, float, str], ...] = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, np.inf, "extremely uncomfortable"),
)


def third_octave_bands() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact centres and edges of the 30 bands of Table 3.

    Returns
    -------
    centre, lower, upper : ndarray, shape (30,), Hz
        centre = 10^(n/10) for n = -10..19 (nominal 0.1..80 Hz); edges 10^((n ∓ 1/2)/10)
        (IEC 61260 base-10 bands).
    """
    centre = 10.0 ** (_BAND_INDEX / 10.0)
    return centre, 10.0 ** ((_BAND_INDEX - 0.5) / 10.0), 10.0 ** ((_BAND_INDEX + 0.5) / 10.0)


def weighting_response(f: np.ndarray, weighting: str = "Wk") -> np.ndarray:
    """Complex frequency response of the analytic Wk or We filter (ISO 2631-1 Annex A).

    Parameters
    ----------
    f : ndarray, Hz
    weighting : {'Wk', 'We'}
        Wk: vertical acceleration at the seat; We: rotational acceleration (rad/s²) at the seat.

    Returns
    -------
    ndarray, complex, same shape as ``f``
        Product of the band-limiting high-pass (f1, Q = 1/√2) and low-pass (f2, Q = 1/√2), the
        acceleration-velocity transition (f3, f4, Q4) and, for Wk, the upward step (f5, Q5, f6, Q6).
    """
    s = 2j * np.pi * np.asarray(f, dtype=float)
    h = np.ones_like(s)
    for num, den in _sections(weighting):
        h = h * np.polyval(num, s) / np.polyval(den, s)
    return h


def wk_response(f: np.ndarray) -> np.ndarray:
    """Complex frequency response of the analytic Wk filter (:func:`weighting_response`)."""
    return weighting_response(f, "Wk")


def _sections(weighting: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The analog sections of a weighting as (num, den) in s (rad/s), highest power first: Wk and We
    (ISO 2631-1 Annex A), and absorbed power's filter ``'AP'`` (:data:`ABSORBED_POWER_FILTER`, taking m/s²)."""
    if weighting == "AP":
        a = ABSORBED_POWER_FILTER
        return [(np.array([1.0, a["zero"], 0.0]), np.array([1.0, a["s1"], a["s0"]])),
                (np.array([0.0, a["gain"] / FOOT]), np.array([1.0, a["pole"]]))]
    if weighting not in WEIGHTINGS:
        raise InputError("weighting", weighting, "'Wk', 'We' or 'AP'")
    p = WEIGHTINGS[weighting]
    w = {k: 2 * np.pi * v for k, v in p.items() if k.startswith("f")}
    q = 1 / np.sqrt(2.0)
    sections = [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w["f1"] / q, w["f1"] ** 2])),            # high-pass
        (np.array([0.0, 0.0, w["f2"] ** 2]), np.array([1.0, w["f2"] / q, w["f2"] ** 2])),   # low-pass
        (np.array([0.0, 1 / w["f3"], 1.0]),
         np.array([1 / w["f4"] ** 2, 1 / (p["Q4"] * w["f4"]), 1.0])),                        # a-v transition
    ]
    if "f5" in p:
        sections.append((np.array([1 / w["f5"] ** 2, 1 / (p["Q5"] * w["f5"]), 1.0]) * (w["f5"] / w["f6"]) ** 2,
                         np.array([1 / w["f6"] ** 2, 1 / (p["Q6"] * w["f6"]), 1.0])))        # upward step
    return sections


#: The filter method runs at a sampling rate of at least this (Hz), see :func:`wk_filter`.
FILTER_RATE = 800.0


def wk_sos(dt: float, weighting: str = "Wk") -> np.ndarray:
    """Second-order sections of Wk (or We) discretised for sample step ``dt`` (s).

    Each analog section is discretised on its own by first-order hold (exact for a
    piecewise-linear input). Discretising the 8th-order product in one piece is numerically
    ill-conditioned, so it is never formed.
    """
    import scipy.signal  # about 1 s of import time, needed by the filter method only

    dt = require_positive("dt", dt)
    rows = []
    for num, den in _sections(weighting):
        numd, dend, _ = scipy.signal.cont2discrete((np.trim_zeros(num, "f"), den), dt, method="foh")
        numd, dend = (np.pad(np.ravel(c), (0, 3 - np.size(c))) for c in (numd, dend))  # a first-order section
        rows.append(np.concatenate([numd / dend[0], dend / dend[0]]))
    return np.array(rows)


def band_index(f: np.ndarray) -> np.ndarray:
    """Index (0..29) of the one-third-octave band of Table 3 holding each frequency, -1 outside.

    A frequency belongs to band i when lower_i <= f < upper_i (exact base-10 edges, see
    :func:`third_octave_bands`). The one lookup behind every band analysis of the workbench.
    """
    _, lower, upper = third_octave_bands()
    f = np.asarray(f, dtype=float)
    band = np.searchsorted(lower, f, side="right") - 1
    inside = (band >= 0) & (f < upper[np.clip(band, 0, None)])
    return np.where(inside, band, -1)


def band_weight(f: np.ndarray) -> np.ndarray:
    """Wk factor W_i (Table 3) of the band holding each frequency, 0 outside 0.1-80 Hz."""
    band = band_index(f)
    return np.where(band >= 0, WK_TABLE[np.clip(band, 0, None)], 0.0)


def band_mean_square(f: np.ndarray, power: np.ndarray) -> np.ndarray:
    """Sum of line powers (unit²) over the lines of each band of Table 3.

    Parameters
    ----------
    f : ndarray, shape (F,), Hz; line frequencies
    power : ndarray, shape (..., F); mean square carried by each line

    Returns
    -------
    ndarray, shape (..., 30), unit²
    """
    band = band_index(f)
    inside = band >= 0
    power = np.asarray(power, dtype=float)
    ms = np.zeros(power.shape[:-1] + (WK_TABLE.size,))
    kept = band[inside]
    if kept.size and np.all(np.diff(kept) >= 0):  # ascending lines: each band one contiguous run
        bands, starts = np.unique(kept, return_index=True)
        ms[..., bands] = np.add.reduceat(power[..., inside], starts, axis=-1)
    else:
        np.add.at(np.moveaxis(ms, -1, 0), kept, np.moveaxis(power[..., inside], -1, 0))
    return ms


def band_rms(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """RMS of a signal in each one-third-octave band of Table 3 (0.1-80 Hz).

    The one-sided periodogram of the whole record (rectangular window), summed over the
    Fourier lines whose frequency lies in [lower, upper) of each band; by Parseval the sum over
    all lines is the mean square of the record.

    Parameters
    ----------
    x : ndarray, shape (..., n_samples)
        Signal, e.g. seat acceleration in m/s².
    dt : float, s

    Returns
    -------
    centre : ndarray, shape (30,), Hz
    rms : ndarray, shape (..., 30), unit of ``x``
    """
    dt = require_positive("dt", dt)
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    if n < 2:
        raise InputError("signal length", n, "at least 2 samples")
    import scipy.fft  # numpy's algorithm (the same bits), on all CPUs for a batch of records
    X = scipy.fft.rfft(x, axis=-1, workers=os.cpu_count() or 1)
    power = np.abs(X) ** 2 / n**2
    power[..., 1:(n + 1) // 2] *= 2.0  # one-sided: fold the negative frequencies
    centre, _, _ = third_octave_bands()
    return centre, np.sqrt(band_mean_square(np.fft.rfftfreq(n, dt), power))


def band_rms_from_psd(f: np.ndarray, psd: np.ndarray, df: float) -> np.ndarray:
    """RMS in each one-third-octave band of Table 3 from a line PSD.

    Parameters
    ----------
    f : ndarray, shape (F,), Hz; line frequencies
    psd : ndarray, shape (..., F); one-sided PSD (unit²/Hz)
    df : float, Hz; line spacing

    Returns
    -------
    ndarray, shape (..., 30)
    """
    return np.sqrt(band_mean_square(f, np.asarray(psd, dtype=float) * df))


def weighted_rms_bands(x: np.ndarray, dt: float) -> np.ndarray:
    """Wk-weighted RMS by the band method (Eqs. 23-24), ``sqrt(Σ (W_i a_i)²)``.

    Parameters
    ----------
    x : ndarray, shape (..., n_samples), m/s²
    dt : float, s

    Returns
    -------
    ndarray, shape (...), m/s²
    """
    _, a = band_rms(x, dt)
    return np.sqrt(((WK_TABLE * a) ** 2).sum(axis=-1))


def wk_filter(x: np.ndarray, dt: float, *, periodic: bool = True, weighting: str = "Wk") -> np.ndarray:
    """Pass a signal through the analytic Wk (or We) filter in the time domain.

    The record is interpolated to at least :data:`FILTER_RATE` Hz by polyphase FIR
    interpolation (``scipy.signal.resample_poly``), filtered by the first-order-hold
    discretisation of each Wk section (:func:`wk_sos`) and sampled back at ``dt``. At the
    native 100 Hz of the paper, first-order hold alone attenuates a 16 Hz component by 8 %
    (the sinc² of linear interpolation) and a bilinear transform warps it by 6 %; at 800 Hz
    both errors are below 0.2 % up to 16 Hz.

    Parameters
    ----------
    x : ndarray, shape (..., n_samples), m/s²
    dt : float, s
    periodic : bool
        Start the filter in the state reached after filtering the record once before it
        (exact when the record is one period of a periodic signal, as the workbench's default
        steady-state records are: t = 0..T inclusive, last sample = first). With False, the
        filter starts at rest and its start-up transient stays in the output.
    weighting : {'Wk', 'We'}

    Returns
    -------
    ndarray, shape (..., n_samples), m/s²
    """
    dt = require_positive("dt", dt)
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    up = max(1, int(np.ceil(FILTER_RATE * dt - 1e-9)))
    pad = min(n - 1, 64)  # keeps the interpolation filter's edge effects off the kept samples
    if periodic:
        signal = np.concatenate([x[..., :-1], x, x[..., 1:pad + 1]], axis=-1)
    else:
        signal = np.concatenate([x, x[..., -2:-pad - 2:-1]], axis=-1)  # mirror past the end
    import scipy.signal

    fine = scipy.signal.resample_poly(signal, up, 1, axis=-1) if up > 1 else signal
    y = scipy.signal.sosfilt(wk_sos(dt / up, weighting), fine, axis=-1)[..., ::up]
    start = n - 1 if periodic else 0
    return y[..., start:start + n]


def weighted_periodic(x: np.ndarray, dt: float, weighting: str = "Wk") -> np.ndarray:
    """The Wk (or We) weighted signal of a periodic record, exactly: each DFT line of its whole
    periods times the analog weighting at its frequency (the filter's steady state).

    ``x`` holds whole periods plus the closing sample (t = 0 .. T inclusive, last = first), as the
    workbench's periodic records; so does the result.
    """
    dt = require_positive("dt", dt)
    x = np.asarray(x, dtype=float)
    N = x.shape[-1] - 1
    if N < 2:
        raise InputError("signal length", x.shape[-1], "at least 3 samples (two and the closing one)")
    X = np.fft.rfft(x[..., :N], axis=-1) * weighting_response(np.fft.rfftfreq(N, dt), weighting)
    y = np.fft.irfft(X, n=N, axis=-1)
    return np.concatenate([y, y[..., :1]], axis=-1)


def absorbed_power_gain(f: np.ndarray) -> np.ndarray:
    """K(f) = |H(j 2π f)|² / 0.3048², W per (m/s² RMS)²: the absorbed power of a sinusoid of 1 m/s² RMS at
    ``f`` (Hz); P = ∫ K(f) S_a(f) df for a seat acceleration of one-sided PSD S_a."""
    return np.abs(weighting_response(f, "AP")) ** 2


def weighted_rms_filter(x: np.ndarray, dt: float, *, periodic: bool = True) -> np.ndarray:
    """Wk-weighted RMS by the filter method: RMS of :func:`wk_filter` output, m/s²."""
    y = wk_filter(x, dt, periodic=periodic)
    return np.sqrt(np.mean(y**2, axis=-1))


def comfort_reaction(a_w: float) -> str:
    """ISO 2631-1 Annex C reaction for a weighted RMS ``a_w`` (m/s²).

    The scale's ranges overlap; where two apply both are named ("a little uncomfortable /
    fairly uncomfortable").
    """
    a = float(a_w)
    if not np.isfinite(a) or a < 0:
        raise InputError("a_w", a_w, "a finite acceleration >= 0 m/s²")
    labels = [label for lo, hi, label in COMFORT_SCALE if lo <= a < hi]
    return " / ".join(labels)


# ISO 2631-1 beyond the weighted RMS: shocks (6.3), rotations and the total value (8.2), and
# the health guidance of Directive 2002/44/EC.

#: 6.2.1: up to this crest factor the basic evaluation method (the weighted RMS) is normally enough.
CREST_FACTOR_LIMIT = 9.0
#: 6.3.3, Eqs. 9 and 10: above these ratios the additional methods (MTVV, VDV) shall be used too.
MTVV_RATIO_LIMIT = 1.5
VDV_RATIO_LIMIT = 1.75
#: 6.3.1: integration time of the running RMS behind the MTVV, s (the standard recommends 1 s).
MTVV_INTEGRATION = 1.0
#: 8.2.3: multiplying factors of the seat surface for comfort; the rotations' factors are in m/rad.
K_FACTORS = {"vertical": 1.0, "roll": 0.63, "pitch": 0.40}
#: Directive 2002/44/EC, Article 3(2): daily exposure action and limit values, A(8) in m/s²
#: and VDV in m/s^1.75.
A8_ACTION, A8_LIMIT = 0.5, 1.15
VDV_ACTION, VDV_LIMIT = 9.1, 21.0
#: The keys of :class:`ComfortMetrics` that are per-record statistics (units in COMFORT_UNITS).
COMFORT_KEYS = ("a_w", "a_roll", "a_pitch", "a_v", "vdv", "mtvv", "crest_factor", "peak", "absorbed_power")
COMFORT_UNITS = {"a_w": "m/s^2", "a_roll": "rad/s^2", "a_pitch": "rad/s^2", "a_v": "m/s^2",
                 "vdv": "m/s^1.75", "mtvv": "m/s^2", "crest_factor": "1", "peak": "m/s^2", "absorbed_power": "W"}


def _check_record(x: np.ndarray, dt: float, need: float = 0.0) -> tuple[np.ndarray, float]:
    dt = require_positive("dt", dt)
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    if n < 2 or (n - 1) * dt < need - 1e-12:
        raise InputError("signal length", f"{max(n - 1, 0) * dt:g} s ({n} samples)",
                         f"a record of at least {need:g} s and 2 samples at dt = {dt:g} s")
    return x, dt


def _integral(y: np.ndarray, dt: float) -> np.ndarray:
    """∫ y dt over the record by the trapezoid rule (exact mean over whole periods of a periodic
    record, whose closing sample equals the first)."""
    return dt * (y.sum(axis=-1) - 0.5 * (y[..., 0] + y[..., -1]))


def record_rms(a: np.ndarray, dt: float) -> np.ndarray:
    """RMS over the record's duration T = (n − 1) dt, ``sqrt(∫ a² dt / T)`` (trapezoid)."""
    a, dt = _check_record(a, dt)
    return np.sqrt(_integral(a * a, dt) / ((a.shape[-1] - 1) * dt))


def vibration_dose_value(a_w: np.ndarray, dt: float) -> np.ndarray:
    """VDV = (∫ a_w⁴ dt)^(1/4) over the record (ISO 2631-1 6.3.2, Eq. 8), m/s^1.75."""
    a_w, dt = _check_record(a_w, dt)
    return _integral(a_w ** 4, dt) ** 0.25


def mtvv(a_w: np.ndarray, dt: float, *, integration: float = MTVV_INTEGRATION) -> np.ndarray:
    """Maximum transient vibration value: the largest running RMS with linear integration over
    ``integration`` seconds (ISO 2631-1 6.3.1, Eqs. 6-7), m/s².

    The running mean square at t0 is (1/τ) ∫_{t0−τ}^{t0} a_w² dt (trapezoid), for every t0 from τ
    to the record's end (τ rounded to whole samples).
    """
    a_w, dt = _check_record(a_w, dt, integration)
    m = max(1, int(round(integration / dt)))
    sq = a_w * a_w
    cum = np.concatenate([np.zeros(sq.shape[:-1] + (1,)), np.cumsum(0.5 * (sq[..., 1:] + sq[..., :-1]), axis=-1)],
                         axis=-1) * dt
    window = (cum[..., m:] - cum[..., :-m]) / (m * dt)
    return np.sqrt(np.maximum(window, 0.0).max(axis=-1))


def crest_factor(a_w: np.ndarray, dt: float) -> np.ndarray:
    """max |a_w| / a_w,rms of the weighted signal (ISO 2631-1 6.2.1)."""
    return np.abs(a_w).max(axis=-1) / record_rms(a_w, dt)


def total_value(vertical: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """a_v = (Σ k_j² a_wj²)^(1/2) over the seat's vertical, roll and pitch (ISO 2631-1 8.2.3, Eq. 11),
    with the comfort factors :data:`K_FACTORS` (roll and pitch weighted RMS in rad/s²), m/s²."""
    k = K_FACTORS
    return np.sqrt((k["vertical"] * vertical) ** 2 + (k["roll"] * roll) ** 2 + (k["pitch"] * pitch) ** 2)


def daily_exposure(a_w: np.ndarray, hours: float) -> np.ndarray:
    """A(8) = a_w (T/8 h)^(1/2) for ``hours`` of exposure a day (Directive 2002/44/EC, Annex B), m/s²."""
    hours = require_positive("exposure hours", hours)
    return np.asarray(a_w) * np.sqrt(hours / 8.0)


def exposure_vdv(vdv: np.ndarray, record_seconds: float, hours: float) -> np.ndarray:
    """The VDV of ``hours`` of the same (stationary) vibration, VDV (T/T_record)^(1/4) (ISO 2631-1
    6.3.2: doses add in the fourth power), m/s^1.75."""
    hours = require_positive("exposure hours", hours)
    return np.asarray(vdv) * (3600.0 * hours / require_positive("record duration", record_seconds)) ** 0.25


@dataclass(frozen=True)
class ComfortMetrics:
    """ISO 2631-1 quantities of seat records, each of shape (...) (designs × realizations).

    Attributes
    ----------
    a_w : Wk-weighted RMS of the seat's vertical acceleration by the filter method, m/s²
    a_roll, a_pitch : We-weighted RMS of the body's roll and pitch acceleration, rad/s²
    a_v : total value of vertical, roll and pitch (:func:`total_value`), m/s²
    vdv : vibration dose value of the record, m/s^1.75
    mtvv : maximum transient vibration value (1 s running RMS), m/s²
    crest_factor : max |a_w| / a_w
    peak : max |a_w|, m/s²
    absorbed_power : the seat's vertical absorbed power (:data:`ABSORBED_POWER_FILTER`), W; beside F1, never in
        its place (docs/method.md)
    duration : the record's duration T, s
    ride : the primary- and secondary-ride band RMS (:mod:`workbench.ride`), when the heave record is given
    """

    a_w: np.ndarray
    a_roll: np.ndarray
    a_pitch: np.ndarray
    a_v: np.ndarray
    vdv: np.ndarray
    mtvv: np.ndarray
    crest_factor: np.ndarray
    peak: np.ndarray
    absorbed_power: np.ndarray
    duration: float
    ride: RideMetrics | None = None

    @classmethod
    def estimate(cls, values: dict, duration: float) -> "ComfortMetrics":
        """The frequency domain's estimates (``values``: name -> (D,)) in this type, each (D, 1): the
        estimate in the place of the realizations; NaN for the VDV and the MTVV, which need the record."""
        D = len(values["a_w"])
        return cls(**{k: np.asarray(values[k], dtype=float).reshape(D, 1) if k in values else np.full((D, 1), np.nan)
                      for k in COMFORT_KEYS}, duration=float(duration))

    @classmethod
    def from_records(cls, seat: np.ndarray, pitch: np.ndarray, roll: np.ndarray, dt: float, *,
                     periodic: bool, heave: np.ndarray | None = None,
                     bands: RideBands | None = None) -> "ComfortMetrics":
        """From the seat's vertical (m/s²), the body's pitch and roll (rad/s²) acceleration records,
        shape (..., n). ``periodic``: the records are whole periods plus the closing sample, weighted
        exactly line by line (:func:`weighted_periodic`); else the filters run from rest over the
        record (:func:`wk_filter`). With the body's ``heave`` record (m/s²), also the ride bands
        (``bands``, default 0.5-5-25 Hz) of the weighted seat and the body's heave, pitch and roll."""
        def weigh(x, weighting):
            return (weighted_periodic(x, dt, weighting) if periodic
                    else wk_filter(x, dt, periodic=False, weighting=weighting))
        aw = weigh(seat, "Wk")
        a_w = record_rms(aw, dt)
        a_pitch = record_rms(weigh(pitch, "We"), dt)
        a_roll = record_rms(weigh(roll, "We"), dt)
        peak = np.abs(aw).max(axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):  # no vibration: no crest factor (NaN)
            crest = np.where(a_w > 0, peak / a_w, np.nan)
        ride = None if heave is None else RideMetrics.from_records(
            np.stack([aw, heave, pitch, roll], axis=-2), dt, bands or RideBands())
        return cls(a_w=a_w, a_roll=a_roll, a_pitch=a_pitch, a_v=total_value(a_w, a_roll, a_pitch),
                   vdv=vibration_dose_value(aw, dt), mtvv=mtvv(aw, dt), crest_factor=crest, peak=peak,
                   absorbed_power=record_rms(weigh(seat, "AP"), dt) ** 2, duration=(seat.shape[-1] - 1) * dt,
                   ride=ride)

    @classmethod
    def concatenate(cls, parts: "list[ComfortMetrics]", *, axis: int) -> "ComfortMetrics":
        ride = None if parts[0].ride is None else RideMetrics.concatenate([p.ride for p in parts], axis=axis)
        return cls(**{k: np.concatenate([getattr(p, k) for p in parts], axis=axis) for k in COMFORT_KEYS},
                   duration=parts[0].duration, ride=ride)

    def to_dict(self, index: int = 0, *, exposure_hours: float = 8.0) -> dict:
        """Mean and variance over realizations of design ``index``, with the standard's verdicts."""
        out = {k: mean_var(getattr(self, k)[index]) for k in COMFORT_KEYS}
        out["units"] = dict(COMFORT_UNITS)
        out["verdicts"] = assessment(out["a_w"]["mean"], out["a_v"]["mean"], out["vdv"]["mean"],
                                     out["mtvv"]["mean"], float(np.nan_to_num(self.crest_factor[index]).max()),
                                     self.duration, exposure_hours)
        out["verdicts"]["absorbed_power"] = absorbed_power_verdict(out["absorbed_power"]["mean"])
        return out


def absorbed_power_verdict(watts: float) -> str:
    """The absorbed power against the US Army's 6 W, with the caveat that goes with it."""
    side = "above" if watts > ABSORBED_POWER_LIMIT else "below"
    return (f"{watts:.3g} W, {side} the {ABSORBED_POWER_LIMIT:g} W tolerance limit (US Army ride practice). A de-facto "
            "filter fit (Project Chrono's), a weaker predictor of discomfort than ISO 2631-1's Wk (Mansfield and "
            "Griffin): read it beside F1, never in its place")


def assessment(a_w: float, a_v: float, vdv: float, mtvv_value: float, crest: float, duration: float,
               exposure_hours: float) -> dict:
    """The standard's verdicts in plain language: is the RMS method enough, the comfort reaction
    (Annex C, to the total value), and the health guidance for ``exposure_hours`` a day."""
    if not a_w > 0:  # nothing moves: no ratios, no shocks
        mtvv_ratio = vdv_ratio = None
        shocks = False
        method = "no vibration at the seat"
    else:
        mtvv_ratio = mtvv_value / a_w
        vdv_ratio = vdv / (a_w * duration ** 0.25)
        shocks = crest > CREST_FACTOR_LIMIT or mtvv_ratio > MTVV_RATIO_LIMIT or vdv_ratio > VDV_RATIO_LIMIT
        method = (f"largest crest factor {crest:.2f} (limit {CREST_FACTOR_LIMIT:g}), MTVV/a_w {mtvv_ratio:.2f} "
                  f"(limit {MTVV_RATIO_LIMIT:g}), VDV/(a_w T^1/4) {vdv_ratio:.2f} (limit {VDV_RATIO_LIMIT:g}): ")
        method += ("shocks: judge by the VDV and the MTVV as well as by the RMS" if shocks
                   else "the weighted RMS describes this vibration (no shocks)")
    A8 = float(daily_exposure(a_w, exposure_hours))
    VDV8 = float(exposure_vdv(vdv, duration, exposure_hours))

    def against(value, action, limit, unit):
        if value > limit:
            return f"above the limit value {limit:g} {unit}"
        if value > action:
            return f"above the action value {action:g} {unit}, below the limit value {limit:g} {unit}"
        return f"below the action value {action:g} {unit}"
    return {
        "mtvv_ratio": mtvv_ratio, "vdv_ratio": vdv_ratio, "basic_method_sufficient": not shocks, "method": method,
        "comfort": comfort_reaction(a_v),
        "exposure_hours": exposure_hours, "A8": A8, "vdv_exposure": VDV8,
        "health": f"A(8) = {A8:.3g} m/s^2 is {against(A8, A8_ACTION, A8_LIMIT, 'm/s^2')}; VDV over {exposure_hours:g} h "
                  f"= {VDV8:.3g} m/s^1.75 is {against(VDV8, VDV_ACTION, VDV_LIMIT, 'm/s^1.75')} "
                  "(Directive 2002/44/EC)",
    }
