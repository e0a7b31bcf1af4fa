"""The road's realizations: harmonic synthesis of both tracks, the wheelbase delay, events added, and
measured profiles read from CSV.

Fossati et al. 2019, Eqs. 1-9 (docs/method.md). A realization is the harmonic sum

    z(t) = Σ_k sqrt(2 G(f_k) Δf) cos(2π f_k t + ψ_k)                        (Eq. 8)

with independent uniform phases ψ_k, one set per track. On a commensurate grid (f_k/Δf and
1/(Δf Δt) integers, as in the paper) the sampled sum is evaluated *exactly* by one inverse FFT
of length N = 1/(Δf Δt): each harmonic falls on DFT bin m_k = f_k/Δf (mod N), which includes
the aliasing of harmonics above the Nyquist frequency exactly as the direct sum samples them.

References
----------
ISO 8608:2016, Mechanical vibration - Road surface profiles - Reporting of measured data.
M. Shinozuka, C.-M. Jan, Digital simulation of random processes and its applications,
J. Sound Vib. 25 (1972) 111-128.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from workbench.errors import InputError, require_int, require_positive
from workbench.road import Road, SynthesisMethod


@dataclass(frozen=True)
class RoadProfile:
    """Sampled road inputs at the four wheels.

    Attributes
    ----------
    time : ndarray, shape (n_samples,), s
    displacement : ndarray, shape (R, 4, n_samples), m
        Wheels in :data:`TRACKS` order: FR = right track, FL = left track, RL = left track
        delayed by T, RR = right track delayed by T.
    velocity : ndarray, shape (R, 4, n_samples), m/s
    realizations : tuple of int
        Realization indices r (the common-random-number key), length R.
    """

    time: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    realizations: tuple[int, ...]


def realization_rng(seed: int, realization: int) -> np.random.Generator:
    """Generator of realization r of a study with ``seed``.

    Realization r is independent of how many realizations are drawn and of the design, so a
    batch of designs evaluated on realizations 0..R-1 sees common random numbers.
    """
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(realization),)))


def draw_phases(road: Road, seed: int, realizations: Sequence[int]) -> np.ndarray:
    """Independent uniform phases, shape (R, 2, K): [:, 0] right track, [:, 1] left track, rad."""
    K = road.n_harmonics
    out = np.empty((len(realizations), 2, K))
    for i, r in enumerate(realizations):
        rng = realization_rng(seed, r)
        out[i, 0] = rng.uniform(0.0, 2.0 * np.pi, K)
        out[i, 1] = rng.uniform(0.0, 2.0 * np.pi, K)
    return out


def unit_phasors(phase: np.ndarray) -> np.ndarray:
    """e^{iψ} of an array of phases, written into one complex array (no temporaries)."""
    phase = np.asarray(phase, dtype=float)
    out = np.empty(phase.shape, dtype=complex)
    np.cos(phase, out=out.real)
    np.sin(phase, out=out.imag)
    return out


def harmonic_sum_direct(f: np.ndarray, amplitude: np.ndarray, phase: np.ndarray, t: np.ndarray,
                        *, derivative: bool = False, chunk: int = 256) -> np.ndarray:
    """Evaluate Σ_k A_k cos(2π f_k t + ψ_k) (or its time derivative) term by term.

    The reference method (slow: O(n_t K)). ``phase`` may carry leading batch axes,
    shape (..., K); the result has shape (..., n_t).
    """
    f = np.asarray(f, dtype=float)
    phase = np.asarray(phase, dtype=float)
    t = np.asarray(t, dtype=float)
    out = np.empty(phase.shape[:-1] + t.shape)
    omega = 2.0 * np.pi * f
    for start in range(0, t.size, chunk):
        arg = omega[None, :] * t[start:start + chunk, None]  # (n_chunk, K)
        arg = arg[..., :] + phase[..., None, :]  # (..., n_chunk, K)
        if derivative:
            out[..., start:start + chunk] = -(np.sin(arg) * (amplitude * omega)).sum(axis=-1)
        else:
            out[..., start:start + chunk] = (np.cos(arg) * amplitude).sum(axis=-1)
    return out


def harmonic_sum_fft(road: Road, amplitude: np.ndarray, phase: np.ndarray,
                     *, derivative: bool = False) -> np.ndarray:
    """Evaluate the sampled harmonic sum exactly with one inverse FFT per record.

    Requires a commensurate grid (:attr:`Road.period_samples`). Harmonic k lands on DFT bin
    m_k mod N with m_k = f_k/Δf, so aliasing above the Nyquist frequency is reproduced exactly.
    ``phase`` has shape (..., K); the result has shape (..., n_samples).
    """
    return harmonic_sums_fft(road, amplitude, phase, derivative=derivative)[int(derivative)]


@functools.lru_cache(maxsize=32)
def _fold_plan(road: Road) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Where each harmonic's coefficient goes in the half spectrum of a real inverse FFT.

    The sampled sum is Re Σ_k c_k e^{2πi m_k t/N}, m_k = f_k/Δf mod N. Bin m > N/2 is the
    conjugate of bin N − m, so each harmonic adds c_k/2 (or its conjugate, folded) to one bin
    0 < b < N/2, and its real part to bin 0 or N/2: then irfft(Z)·N is that real sum exactly.
    Returns the weights (N/2 or N: the inverse FFT's 1/N folded in), the sign of each harmonic's
    imaginary part (−1 where it is folded, conjugated), its bin and N.
    """
    N = road.period_samples
    bins = np.rint(road.frequencies / road.df).astype(np.int64) % N
    folded = bins > N // 2
    target = np.where(folded, N - bins, bins)
    weight = N * np.where((target == 0) | (2 * target == N), 1.0, 0.5)
    sign = np.where(folded, -1.0, 1.0)
    for array in (weight, sign, target):
        array.setflags(write=False)
    return weight, sign, target, N


def harmonic_sums_fft(road: Road, amplitude: np.ndarray, phase: np.ndarray, *,
                      derivative: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """The sampled harmonic sum and, with ``derivative``, its time derivative, exactly: one real
    inverse FFT per record of the folded half spectrum (:func:`_fold_plan`), which a compiled
    kernel fills (:func:`workbench._synthesis.fold_harmonics`; the FFTs run on all CPUs, which
    changes no bit: each record is transformed on its own). Shapes as :func:`harmonic_sum_fft`."""
    road.require_period("road grid", (road.f_min, road.df, road.dt), "method='direct' (the FFT synthesis needs a period)")
    import scipy.fft

    from workbench._synthesis import fold_harmonics
    weight, sign, target, N = _fold_plan(road)
    phase = np.asarray(phase, dtype=float)
    shape = np.broadcast_shapes(phase.shape, np.shape(amplitude))
    K = shape[-1]
    phase = np.ascontiguousarray(np.broadcast_to(phase, shape).reshape(-1, K))
    scale = np.ascontiguousarray(np.broadcast_to(amplitude * weight, shape).reshape(-1, K))
    half = np.zeros((1 + bool(derivative), phase.shape[0], N // 2 + 1), dtype=complex)
    fold_harmonics(phase, scale, sign, 2.0 * np.pi * road.frequencies * sign, target, bool(derivative), N % 2 == 0,
                   half)
    n = road.n_samples
    reps, rest = divmod(n, N)
    records = np.empty(half.shape[:-1] + (n,))
    period = scipy.fft.irfft(half, n=N, axis=-1, workers=os.cpu_count() or 1)
    if reps == 0:
        records[...] = period[..., :n]
    else:  # whole periods, then the samples beyond them (the closing sample of a periodic record)
        for k in range(reps):
            records[..., k * N:(k + 1) * N] = period
        records[..., reps * N:] = period[..., :rest]
    records = records.reshape((records.shape[0],) + shape[:-1] + (n,))
    return records[0], (records[1] if derivative else None)


def road_profile(road: Road, *, wheelbase: float, seed: int,
                 realizations: int | Sequence[int] = 1,
                 method: SynthesisMethod = "auto") -> RoadProfile:
    """Synthesize road inputs at the four wheels for realizations of a seeded road.

    Parameters
    ----------
    road : Road
    wheelbase : float, m
        l_f + l_r; the rear wheels see the front tracks delayed by T = wheelbase/speed (Eq. 9).
    seed : int
        Study seed; realization r uses :func:`realization_rng` (seed, r).
    realizations : int or sequence of int
        A count R (realizations 0..R-1) or the explicit indices.
    method : {'auto', 'fft', 'direct'}
        'auto' uses the exact FFT on a commensurate grid and the direct sum otherwise.

    Returns
    -------
    RoadProfile
        The random road (zero on a flat road) plus the road's events.
    """
    return road_profile_parts(road, wheelbase=wheelbase, seed=seed, realizations=realizations, method=method)[0]


def road_profile_parts(road: Road, *, wheelbase: float, seed: int, realizations: int | Sequence[int] = 1,
                       method: SynthesisMethod = "auto") -> tuple[RoadProfile, RoadProfile]:
    """:func:`road_profile` and its random part alone (zero on a flat road; the same profile when
    the road has no events), synthesized once: the random part's periodic state starts a record
    with events."""
    if isinstance(realizations, (int, np.integer)):
        indices = tuple(range(require_int("realizations", realizations, 1)))
    else:
        indices = tuple(require_int("realization index", r, 0) for r in realizations)
        if not indices:
            raise InputError("realizations", list(realizations), "at least one realization index")
    seed = require_int("seed", seed, 0)
    if method not in ("auto", "fft", "direct"):
        raise InputError("method", method, "'auto', 'fft' or 'direct'")
    if road.random:
        road.warn_nyquist()
        if len(indices) * 4 * road.n_samples <= SYNTHESIS_CACHE_VALUES:
            z, zdot = _shared_random_inputs(road, float(wheelbase), seed, indices, method)
        else:
            z, zdot = _random_inputs(road, wheelbase, seed, indices, method)
    else:  # a flat road: the events alone
        z = np.zeros((len(indices), 4, road.n_samples))
        zdot = np.zeros_like(z)
    random = RoadProfile(road.time, z, zdot, indices)
    if not road.events:
        return random, random
    z, zdot = z.copy(), zdot.copy()
    add_events(road, z, zdot, wheelbase)
    return RoadProfile(road.time, z, zdot, indices), random


#: The random inputs of a road, seed and realizations are synthesized once and shared (read-only)
#: while they hold at most this many values (8 MB an array): by every generation of a study (its
#: designs share the seeds) and by the operating conditions on one road (they share seeds too).
SYNTHESIS_CACHE_VALUES = 1_000_000


@functools.lru_cache(maxsize=8)
def _shared_random_inputs(road: Road, wheelbase: float, seed: int, indices: tuple[int, ...],
                          method: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_random_inputs`, computed once per (road, wheelbase, seed, realizations), read-only."""
    z, zdot = _random_inputs(road, wheelbase, seed, indices, method)
    z.flags.writeable = False
    zdot.flags.writeable = False
    return z, zdot


def _random_inputs(road: Road, wheelbase: float, seed: int, indices: tuple[int, ...],
                   method: str) -> tuple[np.ndarray, np.ndarray]:
    """The random road's displacements and velocities at the four wheels, (R, 4, n) each."""
    T = road.delay(wheelbase)
    f = road.frequencies
    amp_right, amp_left = road.amplitudes()
    psi = draw_phases(road, seed, indices)  # (R, 2, K)
    # Tracks FR, FL, RL, RR: z_d(t), z_dc(t), z_dc(t - T), z_d(t - T).
    lag = 2.0 * np.pi * f * T
    amps = np.stack([amp_right, amp_left, amp_left, amp_right])  # (4, K)
    use_fft = method == "fft" or (method == "auto" and road.period_samples is not None)
    lag_samples = T / road.dt
    analytic = road.velocity == "analytic"
    if use_fft and abs(lag_samples - round(lag_samples)) < 1e-9 and road.n_samples >= (road.period_samples or 0):
        # The rear wheels' delay is whole samples: on a record of at least one period it is a circular
        # shift of the front tracks' records (the same harmonic sum at t − T), two FFTs instead of four.
        zf, zdotf = harmonic_sums_fft(road, amps[:2], psi, derivative=analytic)
        z, zdot = (None if x is None else _with_rear(x, int(round(lag_samples)), road.period_samples)
                   for x in (zf, zdotf))
    elif use_fft:
        z, zdot = harmonic_sums_fft(road, amps, _track_phases(psi, lag), derivative=analytic)
    else:
        t, phases = road.time, _track_phases(psi, lag)
        z = np.stack([harmonic_sum_direct(f, amps[j], phases[:, j], t) for j in range(4)], axis=1)
        zdot = (np.stack([harmonic_sum_direct(f, amps[j], phases[:, j], t, derivative=True) for j in range(4)],
                         axis=1) if analytic else None)
    if zdot is None:
        zdot = np.gradient(z, road.dt, axis=-1, edge_order=2)
    return z, zdot


def _track_phases(psi: np.ndarray, lag: np.ndarray) -> np.ndarray:
    """The phases of the four wheels' harmonics (R, 4, K) from the two tracks' (R, 2, K) and the rear
    wheels' phase lag 2πf T."""
    return np.stack([psi[:, 0], psi[:, 1], psi[:, 1] - lag, psi[:, 0] - lag], axis=1)


def _with_rear(front: np.ndarray, lag: int, N: int) -> np.ndarray:
    """Records FR, FL, RL, RR (R, 4, n) from the periodic records of the right and left tracks (R, 2, n)
    and the rear wheels' delay of ``lag`` samples: x(t − T) is x at sample j − lag, modulo the period N
    (slices of the periodic record: sample j ≥ lag reads j − lag, sample j < lag reads N + j − lag)."""
    R, _, n = front.shape
    out = np.empty((R, 4, n))
    out[:, :2] = front
    lag %= N
    head = min(lag, n)
    for rear, track in ((2, 1), (3, 0)):
        out[:, rear, :head] = front[:, track, N - lag:N - lag + head]
        out[:, rear, head:] = front[:, track, :n - head]
    return out


def add_events(road: Road, z: np.ndarray, zdot: np.ndarray, wheelbase: float) -> None:
    """Add the road's events to wheel inputs z, ż of shape (R, 4, n) in place: the front axle is at
    v t, the rear a wheelbase behind; right-track events under FR and RR, left under FL and RL."""
    x_front = road.speed * road.time[:z.shape[-1]]
    for e in road.events:
        for wheels, x in (((0, 1), x_front), ((3, 2), x_front - wheelbase)):  # (right, left) of each axle
            y, slope = e.elevation(x)
            for side, wheel in zip(("right", "left"), wheels):
                if e.track in ("both", side):
                    z[:, wheel] += y
                    zdot[:, wheel] += road.speed * slope


def profile_spatial_psd(road: Road, profile: RoadProfile, *, realization: int = 0,
                        track: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """One-sided spatial PSD of one wheel input of a synthesized profile, from its periodogram.

    One period of the record (the whole record on a non-periodic grid or one shorter than a
    period), lines inside the road's band and below the Nyquist frequency.

    Returns
    -------
    n : ndarray, cycles/m;  psd : ndarray, m³ (G_d(n) = v G_d(f))
    """
    n = profile.displacement.shape[-1]
    N = road.period_samples if road.period_samples and road.period_samples <= n else n
    x = profile.displacement[realization, track, :N]
    f = np.fft.rfftfreq(N, road.dt)
    psd_f = 2.0 * np.abs(np.fft.rfft(x)) ** 2 * road.dt / N  # one-sided, m² s
    keep = (f >= road.f_min) & (f <= min(road.f_max, road.nyquist))
    return f[keep] / road.speed, psd_f[keep] * road.speed


#: A measured profile's largest size, in points (about 10 km at 1 cm).
PROFILE_MAX_POINTS = 1_000_000


#: What a profile file's data line holds.
PROFILE_COLUMNS = "distance (m), elevation (m); or distance, left track, right track (m)"


def read_profile_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """A measured longitudinal profile from a CSV: distance (m) and elevation (m), one line under both tracks;
    or distance, left track, right track (m), two lines: ``(x, y)`` with y of shape (n,) or (n, 2).

    A first line that is not numbers is taken as a header; '#' starts a comment. The file is
    data only (read by numpy, nothing executed). Distances must increase strictly, every line have
    the first data line's columns and every value be finite; the error names the file, the line and
    the value otherwise.
    """
    from pathlib import Path

    path = Path(path)
    x, y = [], []
    columns = None  # the first data line's: 2 (one line under both tracks) or 3 (left and right)
    for number, line, values in _csv_rows(path, "profile", PROFILE_COLUMNS):
        columns = columns or (len(values) if len(values) in (2, 3) else None)
        if len(values) != columns or not all(math.isfinite(v) for v in values):
            raise InputError(f"{path}: line {number}", line, "finite numbers, " + (
                PROFILE_COLUMNS if columns is None else f"{columns} as on the first data line ({PROFILE_COLUMNS})"))
        if x and values[0] <= x[-1]:
            raise InputError(f"{path}: line {number}", values[0], f"a distance above the previous {x[-1]:g} m")
        x.append(values[0])
        y.append(values[1:] if columns == 3 else values[1])
        if len(x) > PROFILE_MAX_POINTS:
            raise InputError("profile", str(path), f"at most {PROFILE_MAX_POINTS} points")
    if len(x) < 3:
        raise InputError("profile", str(path), "at least 3 points of distance, elevation")
    return np.array(x), np.array(y)


def profile_inputs(x: np.ndarray, y: np.ndarray, *, speed: float, dt: float, wheelbase: float) -> RoadProfile:
    """The wheel inputs of a measured profile driven at ``speed``: ``y`` of shape (n,), one line under both
    tracks, or (n, 2), the left and the right track; the rear wheels on them a wheelbase behind the front.

    The car starts with its rear axle at the first point (front axle a wheelbase ahead) and
    stops when the front axle reaches the last point; each track's elevation is taken relative to
    its first point (one offset per track keeps the four contact points in a plane: a rigid motion
    of the car, which changes no response). Each track is interpolated linearly, and the road
    velocity is v dy/dx of that interpolation's central differences.
    """
    speed, dt, wheelbase = (require_positive(n, v) for n, v in (("speed", speed), ("dt", dt),
                                                                 ("wheelbase", wheelbase)))
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim not in (1, 2) or len(y) != len(x) or (y.ndim == 2 and y.shape[1] != 2):
        raise InputError("profile elevations", f"shape {y.shape}", f"({len(x)},) or ({len(x)}, 2): one line, or "
                         "the left and right tracks, at each distance")
    left, right = (y, y) if y.ndim == 1 else (y[:, 0], y[:, 1])
    span = x[-1] - x[0] - wheelbase
    if span <= 10 * speed * dt:
        raise InputError("profile length", float(x[-1] - x[0]), f"more than the wheelbase {wheelbase:g} m plus ten steps")
    t = dt * np.arange(int(math.floor(span / (speed * dt) + 1e-9)) + 1)
    rear = x[0] + speed * t
    front = rear + wheelbase
    disp, vel = [], []
    for track, at in ((right, front), (left, front), (left, rear), (right, rear)):  # FR, FL, RL, RR
        track = track - float(track[0])
        disp.append(np.interp(at, x, track))
        vel.append(speed * np.interp(at, x, np.gradient(track, x)))
    return RoadProfile(t, np.stack(disp)[None], np.stack(vel)[None], (0,))


#: A four-post rig file's columns: time (s), then each corner's input displacement (m), TRACKS order.
RIG_HEADER = "time_s,FR_m,FL_m,RL_m,RR_m"


def rig_csv(profile: RoadProfile, index: int = 0) -> str:
    """The four wheel inputs of realization ``index`` of ``profile`` as a rig file (:data:`RIG_HEADER`), every
    value printed to round-trip exactly."""
    rows = np.column_stack([profile.time, profile.displacement[index].T]).tolist()
    return RIG_HEADER + "\n" + "".join(",".join(repr(v) for v in row) + "\n" for row in rows)


def _csv_rows(path, option: str, words: str):
    """The data lines of a workbench CSV file (a measured profile, a rig drive file) as ``(line number, line,
    numbers)``, read one by one so that a huge file is refused early and small: '#' starts a comment and
    only the first non-empty line may be a header. A missing or unreadable file is an InputError naming
    ``option``, a line that is not numbers one naming the file, the line and ``words`` (the columns)."""
    try:
        with path.open(encoding="utf-8-sig") as lines:
            header_allowed = True
            for number, line in enumerate(lines, start=1):
                line = line.rstrip("\r\n")
                text = line.split("#", 1)[0].strip()
                if not text:
                    continue
                try:
                    values = [float(c) for c in text.split(",")]
                except ValueError:
                    if header_allowed:
                        header_allowed = False
                        continue
                    raise InputError(f"{path}: line {number}", line, words) from None
                header_allowed = False
                yield number, line, values
    except FileNotFoundError:
        raise InputError(option, str(path), "an existing CSV file") from None
    except (IsADirectoryError, UnicodeDecodeError):
        raise InputError(option, str(path), f"a UTF-8 CSV file of {words}") from None


def read_rig_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """A four-post rig drive file: time (s) and the FR, FL, RL, RR displacements (m); ``(t, z)`` with z of shape
    (4, n). A first line that is not numbers is a header; '#' starts a comment; data only. Times must
    increase strictly and every value be finite; an error names the file, the line and the value."""
    from pathlib import Path

    path = Path(path)
    rows: list[list[float]] = []
    for number, line, values in _csv_rows(path, "rig", RIG_COLUMNS):
        if len(values) != 5 or not all(math.isfinite(v) for v in values):
            raise InputError(f"{path}: line {number}", line, "five finite numbers: " + RIG_COLUMNS)
        if rows and values[0] <= rows[-1][0]:
            raise InputError(f"{path}: line {number}", values[0], f"a time after the previous {rows[-1][0]:g} s")
        rows.append(values)
        if len(rows) > PROFILE_MAX_POINTS:
            raise InputError("rig", str(path), f"at most {PROFILE_MAX_POINTS} samples")
    if len(rows) < 3:
        raise InputError("rig", str(path), "at least 3 samples of " + RIG_COLUMNS)
    data = np.array(rows)
    return data[:, 0], data[:, 1:].T.copy()


RIG_COLUMNS = "time (s), FR, FL, RL, RR displacement (m)"


def rig_inputs(t: np.ndarray, z: np.ndarray, *, dt: float) -> RoadProfile:
    """The wheel inputs of a rig file on the engines' grid t₀ + k dt, up to its last time: its own samples when
    they lie on that grid (within 1e-9 dt), else linear interpolation of each corner; the velocity is the
    second-order differences of the displacement (``numpy.gradient``, as a road of ``velocity = 'difference'``).
    The car starts from rest while the posts are already displaced, as a road's rest start."""
    dt = require_positive("dt", dt)
    t, z = np.asarray(t, dtype=float), np.asarray(z, dtype=float)
    n = int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    if n < 11:
        raise InputError("rig duration", float(t[-1] - t[0]), f"at least ten steps of dt = {dt:g} s")
    grid = t[0] + dt * np.arange(n)
    on_grid = t.size == n and np.all(np.abs(t - grid) <= 1e-9 * dt)
    disp = z.copy() if on_grid else np.stack([np.interp(grid, t, corner) for corner in z])
    return RoadProfile(grid - t[0], disp[None], np.gradient(disp, dt, axis=-1, edge_order=2)[None], (0,))
