"""Primary and secondary ride: the band RMS of the seat's and the body's accelerations.

A ride engineer splits the vibration into **primary ride**, the body moving on its springs (heave,
pitch and roll, about 0.5-5 Hz), and **secondary ride**, shake and harshness above it (about
5-25 Hz) (Guastadisegni et al., Vehicle System Dynamics 2024; Gillespie, *Fundamentals of Vehicle
Dynamics*, 1992, ch. 5). Four signals are split:

* ``seat_wk``: the seat's vertical acceleration z̈1 weighted by Wk (ISO 2631-1), m/s²;
* ``heave``, ``pitch``, ``roll``: the body's unweighted accelerations z̈2 (m/s²), z̈3, z̈4 (rad/s²).

A band [lo, hi) holds the spectral lines with lo <= f < hi. Its mean square is

* in the frequency domain, Σ S_y(f_k) Δf over the road's lines in the band (for the Newmark
  discretisation, at each line's alias frequency: where the sampled record shows it);
* in the time domain, the one-sided periodogram of the record's first n − 1 samples (one per
  step over T = (n − 1) Δt; whole periods for the periodic records) summed over its bins
  k/T in the band. By Parseval the sum over all bins is the record's mean square.

The RMS of the whole span [lo, hi) is reported beside the two bands: primary² + secondary² =
total² is an identity of the sums (to rounding).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from workbench.errors import InputError
from workbench.realizations import mean_var

#: The split signals and their units.
RIDE_SIGNALS = ("seat_wk", "heave", "pitch", "roll")
RIDE_UNITS = {"seat_wk": "m/s^2", "heave": "m/s^2", "pitch": "rad/s^2", "roll": "rad/s^2"}
#: Default band edges (lower, split, upper), Hz: primary 0.5-5 Hz, secondary 5-25 Hz.
DEFAULT_RIDE_EDGES = (0.5, 5.0, 25.0)
#: The band names, in order.
RIDE_BANDS = ("primary", "secondary", "total")


@dataclass(frozen=True)
class RideBands:
    """Band edges (lower, split, upper) in Hz: primary [lower, split), secondary [split, upper)."""

    edges: tuple[float, float, float] = DEFAULT_RIDE_EDGES

    def __post_init__(self) -> None:
        try:
            edges = tuple(float(e) for e in self.edges)
        except (TypeError, ValueError):
            raise InputError("ride_bands", self.edges, "three frequencies lower, split, upper in Hz") from None
        if len(edges) != 3 or not all(np.isfinite(edges)) or not 0.0 <= edges[0] < edges[1] < edges[2]:
            raise InputError("ride_bands", list(self.edges), "three finite frequencies 0 <= lower < split < upper, Hz")
        object.__setattr__(self, "edges", edges)

    @classmethod
    def of(cls, value: "RideBands | tuple | list | str | bool | None") -> "RideBands":
        """From a RideBands, a sequence of three edges, the CLI's 'LO,SPLIT,HI', or None or True (the
        defaults; an engine's ``comfort`` argument is True or the bands)."""
        if value is None or value is True:
            return cls()
        if isinstance(value, RideBands):
            return value
        if isinstance(value, str):
            try:
                value = tuple(float(v) for v in value.split(","))
            except ValueError:
                raise InputError("ride_bands", value, "three frequencies 'LO,SPLIT,HI' in Hz") from None
        return cls(tuple(value))

    def spans(self) -> dict[str, tuple[float, float]]:
        lo, mid, hi = self.edges
        return {"primary": (lo, mid), "secondary": (mid, hi), "total": (lo, hi)}

    def check_nyquist(self, dt: float) -> None:
        """Refuse an upper edge above the Nyquist frequency of a record sampled at ``dt``."""
        nyquist = 0.5 / dt
        if self.edges[2] > nyquist * (1 + 1e-12):
            raise InputError("ride_bands", list(self.edges), f"an upper edge <= {nyquist:g} Hz, the Nyquist "
                             f"frequency of the road's dt = {dt:g} s (the record holds nothing above it)")

    def masks(self, f: np.ndarray, df: float) -> np.ndarray:
        """(3, F) booleans: the lines of ``f`` (spacing ``df``) in primary, secondary and total.
        Edges are compared with a tolerance of 1e-9 Δf, so that a line on an edge belongs to the
        band above it whatever its rounding."""
        f = np.asarray(f, dtype=float)
        eps = 1e-9 * df
        return np.stack([(f >= lo - eps) & (f < hi - eps) for lo, hi in self.spans().values()])


@dataclass(frozen=True)
class RideMetrics:
    """Band RMS of the four signals of :data:`RIDE_SIGNALS`.

    Attributes
    ----------
    bands : RideBands
    rms : ndarray, shape (..., 3, 4): band (primary, secondary, total) × signal; (D,) or
        (D, R) (designs × realizations) in front. m/s² (seat_wk, heave), rad/s² (pitch, roll).
    """

    bands: RideBands
    rms: np.ndarray = field(repr=False)

    @classmethod
    def from_line_powers(cls, f: np.ndarray, power: np.ndarray, df: float, bands: RideBands) -> "RideMetrics":
        """From each line's mean square, ``power`` of shape (..., 4, F), at frequencies ``f``."""
        masks = bands.masks(f, df).astype(float)  # (3, F)
        return cls(bands, np.sqrt(np.einsum("...sf,bf->...bs", np.asarray(power, dtype=float), masks)))

    @classmethod
    def from_records(cls, records: np.ndarray, dt: float, bands: RideBands) -> "RideMetrics":
        """From records of shape (..., 4, n) sampled at ``dt``: the periodogram of the first n − 1 samples."""
        bands.check_nyquist(dt)
        x = np.asarray(records, dtype=float)[..., :-1]
        n = x.shape[-1]
        if n < 2:
            raise InputError("record length", n + 1, "at least 3 samples for a ride-band split")
        import scipy.fft  # numpy's algorithm, on all CPUs for a batch of records
        X = scipy.fft.rfft(x, axis=-1, workers=os.cpu_count() or 1)
        power = (X.real**2 + X.imag**2) / n**2
        power[..., 1:(n + 1) // 2] *= 2.0  # one-sided: fold the negative frequencies
        return cls.from_line_powers(np.fft.rfftfreq(n, dt), power, 1.0 / (n * dt), bands)

    @classmethod
    def concatenate(cls, parts: "list[RideMetrics]", *, axis: int) -> "RideMetrics":
        return cls(parts[0].bands, np.concatenate([p.rms for p in parts], axis=axis))

    def band(self, name: str) -> dict[str, np.ndarray]:
        """The signals' RMS in band ``name`` ('primary', 'secondary' or 'total'), each (...)."""
        if name not in RIDE_BANDS:
            raise InputError("band", name, f"one of {', '.join(RIDE_BANDS)}")
        b = RIDE_BANDS.index(name)
        return {s: self.rms[..., b, i] for i, s in enumerate(RIDE_SIGNALS)}

    def to_dict(self, index: int = 0) -> dict:
        """The ``ride`` object of ``evaluate --json`` for design ``index``: per band and signal, the
        mean and the variance over realizations (:func:`workbench.realizations.mean_var`: None for one
        realization, 0 for the frequency domain's noise-free value, which has no realization axis)."""
        out = {"edges_hz": list(self.bands.edges)}
        for name, span in self.bands.spans().items():
            out[name] = {"band_hz": list(span), **{s: mean_var(v[index], exact=np.ndim(v[index]) == 0)
                                                    for s, v in self.band(name).items()}}
        out["units"] = dict(RIDE_UNITS)
        out["note"] = ("band RMS: seat_wk is the seat's Wk-weighted vertical acceleration, heave, pitch and roll the "
                       "body's unweighted accelerations; primary^2 + secondary^2 = total^2")
        return out
