"""ISO 8608 random road: the class levels, spectra and left/right coherence (Fossati et al. 2019,
Eqs. 1-7; docs/method.md), discrete road events, and :class:`Road`, the road and its harmonic grid.
Its realizations are synthesized by :mod:`workbench.profiles`.

References
----------
ISO 8608:2016, Mechanical vibration - Road surface profiles - Reporting of measured data.
"""

from __future__ import annotations

import dataclasses
import math
import types
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from workbench.defaults import ROAD_VELOCITIES
from workbench.errors import InputError, NyquistWarning, require_positive
from workbench.iri import spectrum_iri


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


#: The IRIs a road may be given by, m/km: a profile's is 1-20 on roads; beyond 100 no ISO 8608 road.
MAX_IRI = 100.0


def check_iri(iri: float) -> float:
    """An IRI (m/km) a road may be given by: > 0 and at most :data:`MAX_IRI`."""
    iri = require_positive("road.iri", iri)
    if iri > MAX_IRI:
        raise InputError("road.iri", iri, f"an IRI in m/km up to {MAX_IRI:g} (a profile's IRI is 1-20 m/km on roads)")
    return iri


def iri_from_psd(roughness: float, *, waviness: float = 2.0, band: tuple[float, float] = SPATIAL_BAND,
                 lines: int = 4000) -> float:
    """Closed-form IRI (m/km) of a stationary Gaussian profile G_d(n) = roughness (n/n0)^(−w) over
    ``band`` (cycles/m), by the midpoint rule on ``lines`` logarithmically spaced lines
    (:func:`workbench.iri.spectrum_iri`)."""
    roughness = require_positive("roughness", roughness)
    edges = np.geomspace(band[0], band[1], lines + 1)
    n = np.sqrt(edges[1:] * edges[:-1])
    return spectrum_iri(n, spatial_psd(n, waviness=waviness, level=roughness), np.diff(edges))


def roughness_for_iri(iri: float, *, waviness: float = 2.0, band: tuple[float, float] = SPATIAL_BAND) -> float:
    """The G_d(n0) (m³) whose closed-form IRI is ``iri`` (m/km): the IRI scales with √G_d(n0)."""
    return (check_iri(iri) / iri_from_psd(1.0, waviness=waviness, band=band)) ** 2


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
        :meth:`Road.from_iri`); ``road_class`` then names the class it falls in.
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
        class_level(self.road_class)  # refuses an unknown class as given
        object.__setattr__(self, "road_class", str(self.road_class).strip().upper())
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
        finest = self.f_max / self.speed  # the band's shortest wavelength, in cycles/m
        if self.random and finest > MAX_WAVENUMBER:
            raise InputError("road.speed", self.speed, f"a speed of at least {self.f_max / MAX_WAVENUMBER:g} m/s for "
                             f"the band up to road.f_max = {self.f_max:g} Hz: slower, the band reaches {finest:.3g} "
                             f"cycles/m, wavelengths under {100.0 / MAX_WAVENUMBER:g} cm, which no tyre follows "
                             "(ISO 8608 gives road profiles up to 2.83 cycles/m)")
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
            raise InputError("road.duration", self.duration, f"a record of at most 1e7 samples: at most "
                             f"{1e7 * self.dt:g} s at road.dt = {self.dt:g} s")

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

    # -- the road's rules, checked where an analysis needs them -----------------------------------
    def require_stationary(self, purpose: str) -> "Road":
        """This road, or refuse its events ``purpose`` (e.g. 'in the frequency domain'): a discrete
        obstacle is not a stationary random process."""
        if not self.stationary:
            raise InputError("road.events", [e.to_dict() for e in self.events], f"none {purpose} (a discrete "
                             "obstacle is not a stationary random process: use the time domain)")
        return self

    def require_analytic_velocity(self, purpose: str = "for a frequency-domain analysis") -> "Road":
        """This road, or refuse a finite-difference velocity ``purpose``: a transfer function needs the
        exact ṙ = iωr."""
        if self.velocity != "analytic":
            raise InputError("road.velocity", self.velocity, f"'analytic' {purpose} (the transfer functions use "
                             "the exact road velocity; finite differences exist only in the time domain)")
        return self

    def require_period(self, parameter: str, value, instead: str) -> int:
        """The period N (:attr:`period_samples`), or refuse ``parameter`` = ``value`` (``instead``: what
        works) on a grid that is not periodic."""
        if self.period_samples is None:
            raise InputError(parameter, value, f"{instead} on a road grid that is not periodic (periodic needs "
                             "f_min/df and 1/(df dt) integers)")
        return self.period_samples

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
    def from_iri(cls, iri: float, *, road_class: str | None = None, **fields) -> "Road":
        """The road whose closed-form IRI is ``iri`` (m/km; :func:`roughness_for_iri` on its waviness and
        the paper's spatial band), with the other ``fields`` of :class:`Road`. The IRI stands for a class:
        ``road_class`` must not be given too."""
        if road_class is not None:
            raise InputError("road.iri", iri, "no value with a road class (the IRI stands for a class)")
        return cls(roughness=roughness_for_iri(iri, waviness=fields.get("waviness", 2.0)), **fields)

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


#: Each :class:`Road` field's default: the study schema's and the command line's defaults are read here.
ROAD_DEFAULTS = types.MappingProxyType({f.name: f.default for f in dataclasses.fields(Road)})


#: The highest speed a road accepts, m/s.
MAX_SPEED = 100.0
#: The finest road wavenumber a random road may reach, cycles/m: a wavelength of 1 cm, ten times shorter than
#: a passenger tyre's contact patch (which envelops it) and 35 times ISO 8608's 2.83 cycles/m. The paper's
#: band (56.6 Hz) reaches it at 0.57 m/s.
MAX_WAVENUMBER = 100.0
