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

import numpy as np

from workbench.errors import InputError, require_positive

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

#: ISO 2631-1 Annex A parameters of Wk (f in Hz).
WK_FILTER = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91)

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


def wk_response(f: np.ndarray) -> np.ndarray:
    """Complex frequency response of the analytic Wk filter (ISO 2631-1 Annex A).

    Parameters
    ----------
    f : ndarray, Hz

    Returns
    -------
    ndarray, complex, same shape as ``f``
        Product of the band-limiting high-pass (f1, Q = 1/√2) and low-pass (f2, Q = 1/√2), the
        acceleration-velocity transition (f3, f4, Q4) and the upward step (f5, Q5, f6, Q6).
    """
    p = WK_FILTER
    s = 2j * np.pi * np.asarray(f, dtype=float)
    w = {k: 2 * np.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    q = 1 / np.sqrt(2.0)
    h_high = s**2 / (s**2 + w["f1"] * s / q + w["f1"] ** 2)
    h_low = w["f2"] ** 2 / (s**2 + w["f2"] * s / q + w["f2"] ** 2)
    h_trans = (1 + s / w["f3"]) / (1 + s / (p["Q4"] * w["f4"]) + s**2 / w["f4"] ** 2)
    h_step = ((1 + s / (p["Q5"] * w["f5"]) + s**2 / w["f5"] ** 2)
              / (1 + s / (p["Q6"] * w["f6"]) + s**2 / w["f6"] ** 2)) * (w["f5"] / w["f6"]) ** 2
    return h_high * h_low * h_trans * h_step


def _wk_sections() -> list[tuple[np.ndarray, np.ndarray]]:
    """The four analog second-order sections of Wk as (num, den) in s (rad/s), highest power first."""
    p = WK_FILTER
    w = {k: 2 * np.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    q = 1 / np.sqrt(2.0)
    return [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w["f1"] / q, w["f1"] ** 2])),            # high-pass
        (np.array([0.0, 0.0, w["f2"] ** 2]), np.array([1.0, w["f2"] / q, w["f2"] ** 2])),   # low-pass
        (np.array([0.0, 1 / w["f3"], 1.0]),
         np.array([1 / w["f4"] ** 2, 1 / (p["Q4"] * w["f4"]), 1.0])),                        # a-v transition
        (np.array([1 / w["f5"] ** 2, 1 / (p["Q5"] * w["f5"]), 1.0]) * (w["f5"] / w["f6"]) ** 2,
         np.array([1 / w["f6"] ** 2, 1 / (p["Q6"] * w["f6"]), 1.0])),                        # upward step
    ]


#: The filter method runs at a sampling rate of at least this (Hz), see :func:`wk_filter`.
FILTER_RATE = 800.0


def wk_sos(dt: float) -> np.ndarray:
    """Second-order sections of Wk discretised for sample step ``dt`` (s).

    Each analog section is discretised on its own by first-order hold (exact for a
    piecewise-linear input). Discretising the 8th-order product in one piece is numerically
    ill-conditioned, so it is never formed.
    """
    import scipy.signal  # about 1 s of import time, needed by the filter method only

    dt = require_positive("dt", dt)
    rows = []
    for num, den in _wk_sections():
        numd, dend, _ = scipy.signal.cont2discrete((np.trim_zeros(num, "f"), den), dt, method="foh")
        numd = np.ravel(numd)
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
    np.add.at(np.moveaxis(ms, -1, 0), band[inside], np.moveaxis(power[..., inside], -1, 0))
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
    X = np.fft.rfft(x, axis=-1)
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


def wk_filter(x: np.ndarray, dt: float, *, periodic: bool = True) -> np.ndarray:
    """Pass a signal through the analytic Wk filter in the time domain.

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
    y = scipy.signal.sosfilt(wk_sos(dt / up), fine, axis=-1)[..., ::up]
    start = n - 1 if periodic else 0
    return y[..., start:start + n]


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
