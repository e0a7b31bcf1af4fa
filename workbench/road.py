"""ISO 8608 random road: spectra, left/right coherence, harmonic synthesis, wheelbase delay.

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

import dataclasses
import functools
import math
import os
import warnings
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from workbench.defaults import ROAD_VELOCITIES
from workbench.errors import InputError, NyquistWarning, require_int, require_positive

#: Geometric-mean G_d(n0) of the ISO 8608 classes (paper Table 1), m³.
ROAD_CLASSES: dict[str, float] = {
    "A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6,
    "E": 4096e-6, "F": 16384e-6, "G": 65536e-6, "H": 262144e-6,
}
N0 = 0.1  # reference spatial frequency, cycles/m
SPATIAL_BAND = (0.011, 2.83)  # ISO 8608 band used by the paper, cycles/m
TRACKS: tuple[str, ...] = ("FR", "FL", "RL", "RR")

VelocityMethod = Literal["analytic", "difference"]
_WARNED_GRIDS: set[tuple[float, float]] = set()  # (f_max, dt) already warned about in this process
SynthesisMethod = Literal["auto", "fft", "direct"]


def class_level(road_class: str) -> float:
    """G_d(n0) of an ISO 8608 class 'A'..'H', m³."""
    key = str(road_class).strip().upper()
    if key not in ROAD_CLASSES:
        raise InputError("road_class", road_class, "one of " + ", ".join(ROAD_CLASSES))
    return ROAD_CLASSES[key]


def class_of(level: float) -> str:
    """The ISO 8608 class whose range holds G_d(n0) = ``level`` (m³): each class spans a factor of 4
    around its geometric mean (A below 32e-6, H above 131 072e-6)."""
    for name, mean in ROAD_CLASSES.items():
        if level < 2.0 * mean:
            return name
    return "H"


def spatial_psd(n: np.ndarray, road_class: str = "C", *, waviness: float = 2.0,
                level: float | None = None) -> np.ndarray:
    """Displacement PSD ``G_d(n) = G_d(n0) (n/n0)^(-w)`` (Eq. 1).

    Parameters
    ----------
    n : ndarray, cycles/m
    road_class : {'A', ..., 'H'}
    waviness : float
        Exponent w (ISO 8608: 2).
    level : float, m³, optional
        G_d(n0) in place of the class's geometric mean.

    Returns
    -------
    ndarray, same shape as ``n``, m³
    """
    n = np.asarray(n, dtype=float)
    return (class_level(road_class) if level is None else level) * (n / N0) ** (-waviness)


def temporal_psd(f: np.ndarray, road_class: str = "C", speed: float = 20.0, *,
                 waviness: float = 2.0, level: float | None = None) -> np.ndarray:
    """Displacement PSD in temporal frequency at speed v, ``G_d(f) = G_d(n)/v`` with n = f/v (Eqs. 2-5).

    Returns
    -------
    ndarray, same shape as ``f`` (Hz), m² s
    """
    speed = require_positive("speed", speed)
    f = np.asarray(f, dtype=float)
    return spatial_psd(f / speed, road_class, waviness=waviness, level=level) / speed


def coherence(f: np.ndarray, speed: float = 20.0, *, cutoff: float = 0.2) -> np.ndarray:
    """The paper's left/right coherence ``γ(f) = v_l² / (v_l² + (f/v)²)`` (Eq. 7).

    The left track's PSD is ``γ(f) G_d(f)`` (Eq. 6). ``cutoff`` is v_l in 1/m.
    """
    speed = require_positive("speed", speed)
    f = np.asarray(f, dtype=float)
    return cutoff**2 / (cutoff**2 + (f / speed) ** 2)


#: Road events (ISO 8608 roads carry none): each kind's parameters, with their defaults (None:
#: required). Lengths in m; ``at`` is where the obstacle starts, measured from the front axle's
#: position at t = 0; ``track`` is 'both', 'right' or 'left'.
EVENT_KINDS: dict[str, dict[str, float | None]] = {
    "bump": {"height": None, "length": None},                        # half-sine
    "hump": {"height": None, "length": None, "ramp": None},           # trapezoid; ramp default length/3
    "pothole": {"depth": None, "length": None, "ramp": 0.05},         # trapezoidal dip, ramp each side
    "cleat": {"height": None, "length": None, "ramp": 0.005},         # a short sharp bar
}


@dataclass(frozen=True)
class RoadEvent:
    """One discrete obstacle on the road (docs/method.md, "Road events").

    ``bump``: y = h sin(π s/L) for 0 <= s <= L. ``hump`` and ``cleat``: linear ramps of ``ramp``
    up to h, a plateau, and back down, over L in all. ``pothole``: the same shape downwards, depth
    d. s is the distance from ``at``; the rear wheels meet it a wheelbase later, as the random road.
    """

    kind: str
    at: float
    height: float  # m; for a pothole its depth (the surface drops by it)
    length: float
    ramp: float | None = None
    track: str = "both"

    def __post_init__(self) -> None:
        if self.kind not in EVENT_KINDS:
            raise InputError("event kind", self.kind, "one of " + ", ".join(EVENT_KINDS))
        name = "depth" if self.kind == "pothole" else "height"
        for key, value in ((name, self.height), ("length", self.length)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise InputError(f"{self.kind}.{key}", value, "a finite length > 0 m")
        if self.height > 0.5:
            raise InputError(f"{self.kind}.{name}", self.height, "at most 0.5 m (an obstacle, not a wall)")
        if isinstance(self.at, bool) or not isinstance(self.at, (int, float)) or not math.isfinite(self.at) \
                or self.at < 0:
            raise InputError(f"{self.kind}.at", self.at, "a distance >= 0 m")
        if self.track not in ("both", "right", "left"):
            raise InputError(f"{self.kind}.track", self.track, "'both', 'right' or 'left'")
        if self.kind == "bump":
            if self.ramp is not None:
                raise InputError("bump.ramp", self.ramp, "no value (a half-sine bump has no ramps)")
            return
        ramp = self.length / 3.0 if self.ramp is None else self.ramp
        if isinstance(ramp, bool) or not isinstance(ramp, (int, float)) or not 0 < ramp <= self.length / 2:
            raise InputError(f"{self.kind}.ramp", ramp, f"a ramp in (0, length/2 = {self.length / 2:g}] m")
        object.__setattr__(self, "ramp", float(ramp))

    def elevation(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Elevation (m) and its slope dy/ds at distances ``s`` (m) from the road's start."""
        u = np.asarray(s, dtype=float) - self.at
        inside = (u >= 0) & (u <= self.length)
        if self.kind == "bump":
            k = np.pi / self.length
            return (np.where(inside, self.height * np.sin(k * u), 0.0),
                    np.where(inside, self.height * k * np.cos(k * u), 0.0))
        sign = -1.0 if self.kind == "pothole" else 1.0
        up = (u >= 0) & (u < self.ramp)
        down = (u > self.length - self.ramp) & (u <= self.length)
        y = np.where(up, u / self.ramp, np.where(down, (self.length - u) / self.ramp, np.where(inside, 1.0, 0.0)))
        dy = np.where(up, 1.0 / self.ramp, np.where(down, -1.0 / self.ramp, 0.0))
        return sign * self.height * y, sign * self.height * dy

    def to_dict(self) -> dict:
        out = {"kind": self.kind, "at": self.at, "depth" if self.kind == "pothole" else "height": self.height,
               "length": self.length, "track": self.track}
        if self.ramp is not None:
            out["ramp"] = self.ramp
        return out

    @classmethod
    def from_mapping(cls, values: dict, *, where: str = "event") -> "RoadEvent":
        """From ``{kind, at, height|depth, length, ramp, track}`` (a study table or a parsed --event)."""
        values = dict(values)
        kind = values.pop("kind", None)
        if kind not in EVENT_KINDS:
            raise InputError(f"{where}.kind", kind, "one of " + ", ".join(EVENT_KINDS))
        allowed = set(EVENT_KINDS[kind]) | {"at", "track"}
        for key in values:
            if key not in allowed:
                raise InputError(f"{where}.{key}", values[key], f"a parameter of {kind}: " + ", ".join(sorted(allowed)))
        for key, default in EVENT_KINDS[kind].items():
            if default is None and key not in values and not (kind == "hump" and key == "ramp"):
                raise InputError(f"{where}.{key}", "(missing)", f"a value: {kind} needs " + ", ".join(
                    k for k, d in EVENT_KINDS[kind].items() if d is None and not (kind == "hump" and k == "ramp")))
        if "at" not in values:
            raise InputError(f"{where}.at", "(missing)", "where the obstacle starts, m along the road")
        size = values.pop("depth" if kind == "pothole" else "height")
        ramp = values.pop("ramp", EVENT_KINDS[kind].get("ramp"))
        return cls(kind, values.pop("at"), size, values.pop("length"), ramp, values.pop("track", "both"))


def parse_event(text: str) -> RoadEvent:
    """``KIND:name=value,...`` (the CLI's ``--event``), e.g. ``hump:height=0.075,length=3.7,at=20``."""
    kind, _, rest = str(text).partition(":")
    values: dict = {"kind": kind.strip()}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        name, eq, value = item.partition("=")
        if not eq:
            raise InputError("--event", text, "KIND:name=value,... (for example hump:height=0.075,length=3.7,at=20)")
        name = name.strip()
        if name == "track":
            values[name] = value.strip()
            continue
        try:
            values[name] = float(value)
        except ValueError:
            raise InputError(f"--event {kind}.{name}", value, "a number (m)") from None
    return RoadEvent.from_mapping(values, where=f"--event {kind.strip()}")


@dataclass(frozen=True, slots=True)
class Road:
    """Road and record settings (paper §3.1 defaults: class C at 20 m/s, 0.22-56.6 Hz, 50 s).

    Attributes
    ----------
    road_class : {'A', ..., 'H'}
    speed : float, m/s
    f_min, f_max, df : float, Hz
        The harmonic grid f_k = f_min + k·df, k = 0 .. K-1, up to f_max.
    duration, dt : float, s
        Record from t = 0 to ``duration`` inclusive, step ``dt``.
    waviness : float
        ISO 8608 exponent w.
    coherence_cutoff : float, 1/m
        v_l in the coherence function.
    roughness : float, m³, optional
        G_d(n0) in place of the class's geometric mean (for a road given by its IRI:
        :func:`workbench.iri.roughness_for_iri`); ``road_class`` then names the class it falls in.
    events : tuple of RoadEvent
        Discrete obstacles on top of the random road (time domain only).
    random : bool
        False: a flat road, the events alone.
    velocity : {'analytic', 'difference'}
        Road velocity fed to the tyre dampers: the exact derivative of the harmonic sum
        (default), or the paper's finite differences of the sampled displacement
        (``numpy.gradient``, second order).
    """

    road_class: str = "C"
    speed: float = 20.0
    f_min: float = 0.22
    f_max: float = 56.6
    df: float = 0.02
    duration: float = 50.0
    dt: float = 0.01
    waviness: float = 2.0
    coherence_cutoff: float = 0.2
    velocity: VelocityMethod = "analytic"
    roughness: float | None = None
    events: tuple = ()
    random: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "events", tuple(self.events))
        if not all(isinstance(e, RoadEvent) for e in self.events):
            raise InputError("road.events", self.events, "RoadEvent values (workbench.road.parse_event)")
        if not self.random and not self.events:
            raise InputError("road.random", self.random, "True unless the road has events (a flat road alone "
                             "excites nothing)")
        object.__setattr__(self, "road_class", str(self.road_class).strip().upper())
        class_level(self.road_class)
        if self.roughness is not None:
            level = require_positive("road.roughness", self.roughness)
            object.__setattr__(self, "roughness", level)
            object.__setattr__(self, "road_class", class_of(level))
        for name in ("speed", "f_min", "f_max", "df", "duration", "dt", "waviness", "coherence_cutoff"):
            object.__setattr__(self, name, require_positive(f"road.{name}", getattr(self, name)))
        if self.f_max < self.f_min:
            raise InputError("road.f_max", self.f_max, f"a frequency >= road.f_min = {self.f_min} Hz")
        if self.f_min >= self.nyquist:
            raise InputError("road.f_min", self.f_min, f"a frequency below the Nyquist frequency {self.nyquist:g} Hz "
                             f"of dt = {self.dt:g} s (every harmonic would alias)")
        if self.duration < self.dt:
            raise InputError("road.duration", self.duration, f"a duration >= road.dt = {self.dt} s")
        if self.velocity not in ROAD_VELOCITIES:
            raise InputError("road.velocity", self.velocity, "'analytic' or 'difference'")
        if self.speed > MAX_SPEED:
            raise InputError("road.speed", self.speed, f"a speed > 0 and at most {MAX_SPEED:g} m/s "
                             f"({3.6 * MAX_SPEED:g} km/h, beyond any passenger car's)")
        length = self.speed * self.duration
        for e in self.events:  # an event must lie on the record, so that it acts
            if e.at + e.length > length:
                raise InputError(f"{e.kind}.at", e.at, f"an event that ends within the record: at + length <= "
                                 f"{length:g} m (speed {self.speed:g} m/s × duration {self.duration:g} s)")
        # Check the ratios before they become integers (1e300/1e-300 overflows to infinity).
        if not (self.f_max - self.f_min) / self.df < 200_000:
            raise InputError("road.df", self.df, f"a step giving at most 200000 harmonics in "
                             f"[{self.f_min}, {self.f_max}] Hz")
        if not self.duration / self.dt < 10_000_000:
            raise InputError("road.dt", self.dt, f"a step giving at most 1e7 samples over {self.duration} s")

    # -- grids -------------------------------------------------------------------------------
    @property
    def n_harmonics(self) -> int:
        """Number of harmonics K (2 820 on the paper's grid)."""
        return int(math.floor((self.f_max - self.f_min) / self.df + 1e-9)) + 1

    @property
    def frequencies(self) -> np.ndarray:
        """Harmonic frequencies f_k, shape (K,), Hz."""
        return self.f_min + self.df * np.arange(self.n_harmonics)

    @property
    def n_samples(self) -> int:
        """Samples in the record, t = 0 .. duration inclusive (5 001 on the paper's grid)."""
        return int(math.floor(self.duration / self.dt + 1e-9)) + 1

    @property
    def time(self) -> np.ndarray:
        """Sample times, shape (n_samples,), s."""
        return self.dt * np.arange(self.n_samples)

    @property
    def nyquist(self) -> float:
        """1/(2 dt), Hz."""
        return 0.5 / self.dt

    @property
    def period_samples(self) -> int | None:
        """N = 1/(df dt) when the grid is commensurate (f_min/df and 1/(df dt) integers), else None.

        On such a grid the sampled road is exactly periodic with N samples and the FFT
        synthesis is exact.
        """
        n_period = 1.0 / (self.df * self.dt)
        m0 = self.f_min / self.df
        if abs(n_period - round(n_period)) > 1e-6 or abs(m0 - round(m0)) > 1e-6:
            return None
        return int(round(n_period))

    def delay(self, wheelbase: float) -> float:
        """Rear-wheel delay T = wheelbase / v (Eq. 9), s."""
        return require_positive("wheelbase", wheelbase) / self.speed

    # -- spectra -----------------------------------------------------------------------------
    @property
    def label(self) -> str:
        """The road in words: its class, or its G_d(n0) and the class that holds it."""
        if self.roughness is None:
            return f"class {self.road_class}"
        return f"G_d(n0) = {self.roughness:.3g} m³ (in class {self.road_class})"

    @property
    def level(self) -> float:
        """G_d(n0), m³: ``roughness`` if given, else the class's geometric mean."""
        return self.roughness if self.roughness is not None else class_level(self.road_class)

    def psd_right(self, f: np.ndarray | None = None) -> np.ndarray:
        """Right-track displacement PSD G_d(f), m² s (on the harmonic grid by default)."""
        f = self.frequencies if f is None else np.asarray(f, dtype=float)
        return temporal_psd(f, self.road_class, self.speed, waviness=self.waviness, level=self.roughness)

    def psd_left(self, f: np.ndarray | None = None) -> np.ndarray:
        """Left-track displacement PSD γ(f) G_d(f) (Eq. 6), m² s."""
        f = self.frequencies if f is None else np.asarray(f, dtype=float)
        return coherence(f, self.speed, cutoff=self.coherence_cutoff) * self.psd_right(f)

    def amplitudes(self) -> tuple[np.ndarray, np.ndarray]:
        """Harmonic amplitudes sqrt(2 G(f_k) Δf) of the right and left tracks, each shape (K,), m."""
        return np.sqrt(2.0 * self.psd_right() * self.df), np.sqrt(2.0 * self.psd_left() * self.df)

    def warn_nyquist(self) -> bool:
        """Return True when f_max exceeds the Nyquist frequency, and warn (:class:`NyquistWarning`)
        the first time this process meets that grid (once per f_max and dt)."""
        if self.f_max <= self.nyquist:
            return False
        key = (self.f_max, self.dt)
        if key not in _WARNED_GRIDS:
            _WARNED_GRIDS.add(key)
            paper = " (the paper's setting, reproduced on purpose)" if key == (56.6, 0.01) else ""
            warnings.warn(
                f"road harmonics up to {self.f_max:g} Hz exceed the Nyquist frequency "
                f"{self.nyquist:g} Hz of dt = {self.dt:g} s: components above it alias when sampled{paper}",
                NyquistWarning, stacklevel=3)
        return True

    def to_dict(self) -> dict[str, float | str]:
        out = {n: getattr(self, n) for n in self.__slots__}
        out["events"] = [e.to_dict() for e in self.events]
        return out

    @property
    def stationary(self) -> bool:
        """The random road alone (no events): what the periodic and frequency-domain engines need."""
        return self.random and not self.events

    @classmethod
    def at_speed(cls, road_class: str, speed: float, *, base: "Road | None" = None) -> "Road":
        """The road of ``base`` (default: the paper's) at another class and speed, keeping the
        spatial band of the paper (0.011-2.83 cycles/m) rather than the frequency band.

        The band edges n·v are snapped to the line grid (multiples of df), so that the grid stays
        commensurate and the FFT synthesis exact; at 20 m/s this gives the paper's 0.22-56.6 Hz.
        """
        base = base or cls()
        speed = require_positive("speed", speed)
        f_min = max(1, round(SPATIAL_BAND[0] * speed / base.df)) * base.df
        f_max = max(f_min, round(SPATIAL_BAND[1] * speed / base.df) * base.df)
        return dataclasses.replace(base, road_class=road_class, speed=speed, f_min=f_min, f_max=f_max)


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
    if road.period_samples is None:
        raise InputError("road grid", (road.f_min, road.df, road.dt),
                         "f_min/df and 1/(df dt) integers for the FFT synthesis (use method='direct')")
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
#: The highest speed a road accepts, m/s.
MAX_SPEED = 100.0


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


def read_profile_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """A measured longitudinal profile from a two-column CSV: distance (m), elevation (m).

    A first line that is not numbers is taken as a header; '#' starts a comment. The file is
    data only (read by numpy, nothing executed). Distances must increase strictly and both
    columns be finite; the error names the file, the line and the value otherwise.
    """
    from pathlib import Path

    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError("profile", str(path), "an existing CSV file") from None
    except (IsADirectoryError, UnicodeDecodeError):
        raise InputError("profile", str(path), "a UTF-8 CSV file of distance, elevation") from None
    x, y = [], []
    header_allowed = True  # only the first non-empty line may be a header
    for number, line in enumerate(lines, start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        cells = [c.strip() for c in text.split(",")]
        try:
            values = [float(c) for c in cells]
        except ValueError:
            if header_allowed:
                header_allowed = False
                continue
            raise InputError(f"{path}: line {number}", line, "two numbers: distance (m), elevation (m)") from None
        header_allowed = False
        if len(values) != 2 or not all(math.isfinite(v) for v in values):
            raise InputError(f"{path}: line {number}", line, "two finite numbers: distance (m), elevation (m)")
        if x and values[0] <= x[-1]:
            raise InputError(f"{path}: line {number}", values[0], f"a distance above the previous {x[-1]:g} m")
        x.append(values[0])
        y.append(values[1])
        if len(x) > PROFILE_MAX_POINTS:
            raise InputError("profile", str(path), f"at most {PROFILE_MAX_POINTS} points")
    if len(x) < 3:
        raise InputError("profile", str(path), "at least 3 points of distance, elevation")
    return np.array(x), np.array(y)


def profile_inputs(x: np.ndarray, y: np.ndarray, *, speed: float, dt: float, wheelbase: float) -> RoadProfile:
    """The wheel inputs of a measured profile driven at ``speed``: the same profile under both
    tracks (a single measured line), the rear wheels on it a wheelbase behind the front.

    The car starts with its rear axle at the first point (front axle a wheelbase ahead) and
    stops when the front axle reaches the last point; the elevation is taken relative to the
    first point (a rigid offset, which changes no response). The profile is interpolated
    linearly, and the road velocity is v dy/dx of that interpolation's central differences.
    """
    speed, dt, wheelbase = (require_positive(n, v) for n, v in (("speed", speed), ("dt", dt),
                                                                 ("wheelbase", wheelbase)))
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float) - float(y[0])
    span = x[-1] - x[0] - wheelbase
    if span <= 10 * speed * dt:
        raise InputError("profile length", float(x[-1] - x[0]), f"more than the wheelbase {wheelbase:g} m plus ten steps")
    t = dt * np.arange(int(math.floor(span / (speed * dt) + 1e-9)) + 1)
    rear = x[0] + speed * t
    front = rear + wheelbase
    slope = np.gradient(y, x)
    zf, zr = np.interp(front, x, y), np.interp(rear, x, y)
    vf, vr = speed * np.interp(front, x, slope), speed * np.interp(rear, x, slope)
    disp = np.stack([zf, zf, zr, zr])[None]  # FR, FL, RL, RR
    vel = np.stack([vf, vf, vr, vr])[None]
    return RoadProfile(t, disp, vel, (0,))
