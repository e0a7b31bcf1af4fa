"""The statistics a kernel streams per design-realization instead of keeping the records: sums of
squares, extremes and counts of the contact states, in one row of ``N_STATS`` numbers laid out by the
``ST_*`` offsets; :func:`decode` turns a batch of rows into named arrays.
"""

from __future__ import annotations

from typing import NamedTuple


import numpy as np

from workbench._numba import numba
from workbench.kernels.laws import corner_stroke, stop_force
from workbench.objectives import CONTACT_THRESHOLDS


# Per design-realization statistics the kernel accumulates (columns of its ``stats`` output): sums
# over the record's samples of squares (z, ż, z̈ of the 8 DOFs, the 4 strokes, the four-wheel mean
# of F_di/G_i and of |F_di/G_i|), extremes, and sample counts of the contact states.
ST_Z, ST_ZDOT, ST_ZDDOT, ST_STROKE = 0, 8, 16, 24


ST_MEAN_FACTOR, ST_MEAN_ABS_FACTOR = 28, 29


ST_PEAK_FACTOR, ST_STROKE_MAX, ST_STROKE_MIN, ST_PEAK_TYRE = 30, 34, 38, 42


ST_AIRBORNE, ST_LIFT_OFFS, ST_BUMP, ST_REBOUND, ST_PEAK_STOP = 46, 50, 54, 58, 62


ST_CONTACT = 66  # 4 wheels for each contact-force threshold of objectives.CONTACT_THRESHOLDS


CONTACT_LEVELS = tuple(c - 1.0 for c in CONTACT_THRESHOLDS)  # F/G at or below which the contact force is c G


N_STATS = ST_CONTACT + 4 * len(CONTACT_THRESHOLDS)


@numba.njit(cache=True, inline="always")
def start_statistics(st):
    """Statistics before the first sample: sums and counts 0, maxima −∞, minima +∞ (see ``ST_*``)."""
    for j in range(N_STATS):
        st[j] = 0.0
    for i in range(4):
        st[ST_STROKE_MAX + i] = -np.inf
        st[ST_STROKE_MIN + i] = np.inf


@numba.njit(cache=True, inline="always")
def accumulate(st, z, v, a, Ts, Sh, sw, G, q, unilateral, stops, airborne_before):
    """Add one sample to the statistics ``st`` (see ``ST_*``); returns the wheels' airborne bits.
    q (4, 8): each corner's element parameters; ``stops``: whether the vehicle has a bump or rebound stop. F/G by division, as the records' (a
    clipped tyre's −G/G is exactly −1)."""
    for j in range(8):
        st[ST_Z + j] += z[j] * z[j]
        st[ST_ZDOT + j] += v[j] * v[j]
        st[ST_ZDDOT + j] += a[j] * a[j]
    mean, mean_abs, airborne = 0.0, 0.0, 0
    for i in range(4):
        f = corner_stroke(z, v, Sh, sw, i)[0]
        st[ST_STROKE + i] += f * f
        st[ST_STROKE_MAX + i] = max(st[ST_STROKE_MAX + i], f)
        st[ST_STROKE_MIN + i] = min(st[ST_STROKE_MIN + i], f)
        lf = Ts[i] / G[i]
        mean += lf
        mean_abs += abs(lf)
        st[ST_PEAK_FACTOR + i] = max(st[ST_PEAK_FACTOR + i], abs(lf))
        for t in range(len(CONTACT_LEVELS)):
            if lf <= CONTACT_LEVELS[t]:
                st[ST_CONTACT + 4 * t + i] += 1.0
        st[ST_PEAK_TYRE + i] = max(st[ST_PEAK_TYRE + i], abs(Ts[i]))
        if unilateral > 0.0 and Ts[i] <= -G[i]:
            airborne |= 1 << i
            st[ST_AIRBORNE + i] += 1.0
            if not (airborne_before >> i) & 1:
                st[ST_LIFT_OFFS + i] += 1.0
        if stops:
            stop = stop_force(f, q[i])
            if stop < 0.0:
                st[ST_BUMP + i] += 1.0
            elif stop > 0.0:
                st[ST_REBOUND + i] += 1.0
            st[ST_PEAK_STOP + i] = max(st[ST_PEAK_STOP + i], abs(stop))
    st[ST_MEAN_FACTOR] += 0.0625 * mean * mean  # (Σ/4)²
    st[ST_MEAN_ABS_FACTOR] += 0.0625 * mean_abs * mean_abs
    return airborne


@numba.njit(cache=True, inline="always")
def keep_accelerations(acc_out, d, rr, step, a):
    """The accelerations ISO 2631-1 weights, of design d, realization rr at ``step``: the seat (z̈1),
    the body's pitch (z̈3) and roll (z̈4), and its heave (z̈2) where ``acc_out`` has a fourth row."""
    acc_out[d, rr, 0, step] = a[0]
    acc_out[d, rr, 1, step] = a[2]
    acc_out[d, rr, 2, step] = a[3]
    if acc_out.shape[2] > 3:  # the body's heave, for the ride bands
        acc_out[d, rr, 3, step] = a[1]


class Streamed(NamedTuple):
    """The statistics of one kernel call decoded (shapes (D, R, ·) over n samples): RMS values, F2's
    signals' RMS, extremes, shares of the time and counts."""

    rms_z: np.ndarray  # (D, R, 8)
    rms_zdot: np.ndarray  # (D, R, 8)
    rms_zddot: np.ndarray  # (D, R, 8)
    rms_stroke: np.ndarray  # (D, R, 4), m
    F2: np.ndarray  # (D, R): RMS of the four-wheel mean of F_di/G_i
    F2_absolute: np.ndarray  # (D, R): RMS of the four-wheel mean of |F_di/G_i|
    peak_load_factor: np.ndarray  # (D, R, 4): largest |F_di/G_i|
    stroke_max: np.ndarray  # (D, R, 4): largest stroke (extension), m
    stroke_min: np.ndarray  # (D, R, 4): smallest stroke (largest compression, negative), m
    peak_tyre: np.ndarray  # (D, R, 4): largest |tyre force|, N
    contact_fraction: np.ndarray  # (D, R, len(CONTACT_THRESHOLDS), 4)
    airborne_fraction: np.ndarray  # (D, R, 4)
    lift_offs: np.ndarray  # (D, R, 4), int
    bump_fraction: np.ndarray  # (D, R, 4)
    rebound_fraction: np.ndarray  # (D, R, 4)
    peak_stop_force: np.ndarray  # (D, R, 4), N


def decode(stats: np.ndarray, n: int) -> Streamed:
    """The kernel's ``stats`` (D, R, N_STATS) over records of ``n`` samples, by the ``ST_*`` layout."""
    def rms(start: int, width: int) -> np.ndarray:
        return np.sqrt(stats[..., start:start + width] / n)

    def four(start: int) -> np.ndarray:
        return stats[..., start:start + 4].copy()
    return Streamed(
        rms_z=rms(ST_Z, 8), rms_zdot=rms(ST_ZDOT, 8), rms_zddot=rms(ST_ZDDOT, 8), rms_stroke=rms(ST_STROKE, 4),
        F2=rms(ST_MEAN_FACTOR, 1)[..., 0], F2_absolute=rms(ST_MEAN_ABS_FACTOR, 1)[..., 0],
        peak_load_factor=four(ST_PEAK_FACTOR), stroke_max=four(ST_STROKE_MAX), stroke_min=four(ST_STROKE_MIN),
        peak_tyre=four(ST_PEAK_TYRE),
        contact_fraction=stats[..., ST_CONTACT:N_STATS].reshape(*stats.shape[:-1], len(CONTACT_THRESHOLDS), 4) / n,
        airborne_fraction=four(ST_AIRBORNE) / n, lift_offs=four(ST_LIFT_OFFS).astype(np.int64),
        bump_fraction=four(ST_BUMP) / n, rebound_fraction=four(ST_REBOUND) / n, peak_stop_force=four(ST_PEAK_STOP))
