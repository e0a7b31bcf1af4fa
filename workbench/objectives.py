"""Objectives F1, F2, F3 and RMS statistics over seeded road realizations (spec section 3).

* F1, comfort (Eqs. 23-24), m/s²: ISO 2631-1 Wk-weighted RMS of the seat acceleration z̈1 by
  the one-third-octave band method (:func:`workbench.comfort.weighted_rms_bands`). A periodic
  record is analysed over its whole periods (see :func:`comfort_objective`).
* F2, road holding (Eqs. 25-33): RMS over time of the mean over the four wheels of the dynamic
  load factor F_di/G_i.
* F3, suspension stroke (Eqs. 34-38), mm: 1000 × the maximum over wheels and time of the
  relative displacement f_di, signed as in the paper (default) or absolute.

Statistics are taken over R independent realizations with common random numbers: realization
r is the same road for every design. Variances are sample variances (ddof = 1), undefined
(``None``) for R = 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Literal, Sequence

import numpy as np

from workbench.comfort import weighted_rms_bands
from workbench.errors import InputError, require_int
from workbench.road import Road
from workbench.timedomain import InitialState, TimeResponse, simulate
from workbench.vehicle import (
    CORNERS, DESIGN_NAMES, Design, PAPER_BOUNDS, DesignBounds, Vehicle, as_design_array,
)

StrokeMode = Literal["signed", "absolute"]
Engine = Literal["auto", "spectral", "recurrence"]
OBJECTIVES: tuple[str, ...] = ("F1", "F2", "F3")
# 'auto' steps the recurrence only for single realizations of more than this many designs, where
# its batching beats the spectral engine's per-design cost (measured crossover, README "Performance").
RECURRENCE_MIN_DESIGNS = 5
SPECTRAL_REALIZATION_BLOCK = 256  # realizations per spectral call: about 17 MB of factors each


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


def road_holding_objective(load_factor: np.ndarray) -> np.ndarray:
    """F2 of load-factor records F_di/G_i of shape (..., 4, n): RMS of the four-wheel mean (Eq. 25)."""
    return rms(load_factor.mean(axis=-2))


def stroke_objective(stroke: np.ndarray, mode: StrokeMode = "signed") -> np.ndarray:
    """F3 (mm) of relative-displacement records f_di (m) of shape (..., 4, n) (Eq. 34)."""
    if mode == "signed":
        return 1000.0 * stroke.max(axis=(-2, -1))
    if mode == "absolute":
        return 1000.0 * np.abs(stroke).max(axis=(-2, -1))
    raise InputError("stroke", mode, "'signed' or 'absolute'")


@dataclass(frozen=True)
class Metrics:
    """Per-design, per-realization results of a time-domain analysis.

    Attributes
    ----------
    rms_z, rms_zdot, rms_zddot : ndarray, shape (D, R, 8)
        RMS of each DOF's displacement (m, rad), velocity and acceleration.
    F1 : ndarray, shape (D, R), m/s²
    F2 : ndarray, shape (D, R)
    F3 : ndarray, shape (D, R), mm
    rms_stroke : ndarray, shape (D, R, 4), m
    peak_load_factor : ndarray, shape (D, R, 4)
        max over time of |F_di|/G_i; above 1 the wheel leaves the road.
    """

    rms_z: np.ndarray
    rms_zdot: np.ndarray
    rms_zddot: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    F3: np.ndarray
    rms_stroke: np.ndarray
    peak_load_factor: np.ndarray

    @classmethod
    def concatenate(cls, parts: Sequence["Metrics"], *, axis: int) -> "Metrics":
        """Join metrics of chunks along the design (0) or realization (1) axis."""
        return cls(**{n: np.concatenate([getattr(p, n) for p in parts], axis=axis) for n in cls.__dataclass_fields__})


def response_metrics(response: TimeResponse, dt: float, *, stroke: StrokeMode = "signed") -> Metrics:
    """Objectives and RMS values of every design and realization of a :class:`TimeResponse`."""
    return Metrics(
        rms_z=rms(response.z), rms_zdot=rms(response.zdot), rms_zddot=rms(response.zddot),
        F1=comfort_objective(response.seat_acceleration, dt, period=response.period),
        F2=road_holding_objective(response.load_factor),
        F3=stroke_objective(response.stroke, stroke),
        rms_stroke=rms(response.stroke),
        peak_load_factor=np.abs(response.load_factor).max(axis=-1),
    )


def _var(x: np.ndarray) -> np.ndarray | None:
    return np.var(x, axis=1, ddof=1) if x.shape[1] > 1 else None


@dataclass(frozen=True)
class Evaluation:
    """Time-domain evaluation of D designs over R realizations, with the settings used.

    Use :meth:`mean` and :meth:`var` for statistics over realizations and :meth:`to_dict`
    for the CLI's JSON schema.
    """

    designs: np.ndarray
    metrics: Metrics
    road: Road
    vehicle: Vehicle
    seed: int
    realizations: tuple[int, ...]
    initial: str
    stroke: str
    bounds: DesignBounds = field(default=PAPER_BOUNDS)
    engine: str = "recurrence"

    @property
    def n_realizations(self) -> int:
        return len(self.realizations)

    def mean(self, name: str) -> np.ndarray:
        """Mean over realizations of a :class:`Metrics` field, shape (D, ...)."""
        return getattr(self.metrics, name).mean(axis=1)

    def var(self, name: str) -> np.ndarray | None:
        """Sample variance (ddof = 1) over realizations; None when R = 1."""
        return _var(getattr(self.metrics, name))

    def objectives(self) -> np.ndarray:
        """Mean objectives, shape (D, 3): F1 (m/s²), F2, F3 (mm)."""
        return np.stack([self.mean(n) for n in OBJECTIVES], axis=-1)

    def wheel_lift(self) -> np.ndarray:
        """Whether each wheel left the road in any realization, shape (D, 4), bool."""
        return (self.metrics.peak_load_factor > 1.0).any(axis=1)

    def to_dict(self, index: int = 0) -> dict:
        """The ``workbench evaluate --json`` object for design ``index``."""
        def stat(name: str) -> dict:
            var = self.var(name)
            return {"mean": _tolist(self.mean(name)[index]), "var": None if var is None else _tolist(var[index])}

        design = Design.from_array(self.designs[index])
        return {
            "design": design.to_dict(),
            "method": "time",
            "realizations": self.n_realizations,
            "seed": self.seed,
            "initial": self.initial,
            "engine": self.engine,
            "stroke": self.stroke,
            "road": self.road.to_dict(),
            "objectives": {n: stat(n) for n in OBJECTIVES},
            "rms": {"z": stat("rms_z"), "zdot": stat("rms_zdot"), "zddot": stat("rms_zddot"),
                    "stroke": stat("rms_stroke")},
            "wheel_lift": dict(zip(CORNERS, map(bool, self.wheel_lift()[index]))),
            "peak_load_factor": {"max": dict(zip(CORNERS, self.metrics.peak_load_factor[index].max(axis=0).tolist()))},
            "out_of_bounds": list(design.out_of_bounds(self.bounds)),
            "units": {"F1": "m/s^2", "F2": "1", "F3": "mm", "z": "m (z3, z4: rad)",
                      "zdot": "m/s (rad/s)", "zddot": "m/s^2 (rad/s^2)", "stroke": "m"},
        }


def _tolist(x):
    return x.tolist() if isinstance(x, np.ndarray) else float(x)


def evaluate(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
             vehicle: Vehicle | None = None, seed: int = 0, realizations: int = 50,
             initial: InitialState = "periodic", stroke: StrokeMode = "signed",
             bounds: DesignBounds | None = None, chunk: int = 64,
             progress: "Callable[[int], None] | None" = None, engine: Engine = "auto") -> Evaluation:
    """Time-domain objectives and RMS statistics of designs over seeded realizations.

    Parameters
    ----------
    designs : Design, sequence of Design or array_like, shape (D, 6)
    road, vehicle : optional
        Defaults: the paper's road and vehicle.
    seed : int
        Realization r is drawn from (seed, r): common random numbers across designs.
    realizations : int
        R >= 1.
    initial : {'periodic', 'rest'}
    stroke : {'signed', 'absolute'}
        F3 variant.
    bounds : DesignBounds, optional
        For the out-of-bounds flag only; default the paper's.
    chunk : int
        Design-realization pairs simulated at once (bounds memory: about 3 MB each on the
        paper's grid).
    progress : callable, optional
        Called with the number of design-realizations finished after each chunk (for a
        progress bar).
    engine : {'auto', 'spectral', 'recurrence'}
        How the Newmark records are computed; both give the same numbers to rounding.
        'recurrence' steps the method; 'spectral' computes the periodic records from the
        recurrence's transfer function (:mod:`workbench.spectral`; periodic initial state on a
        commensurate grid only). 'auto' takes the spectral engine where it applies, except
        for one realization of ``RECURRENCE_MIN_DESIGNS`` or more designs (the spectral cost is
        mostly per design and shared by realizations; the recurrence's is per step, shared by
        the batch).

    Returns
    -------
    Evaluation
    """
    road = road or Road()
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    R = require_int("realizations", realizations, 1)
    seed = require_int("seed", seed, 0)
    chunk = require_int("chunk", chunk, 1)
    if stroke not in ("signed", "absolute"):
        raise InputError("stroke", stroke, "'signed' or 'absolute'")
    if engine not in ("auto", "spectral", "recurrence"):
        raise InputError("engine", engine, "'auto', 'spectral' or 'recurrence'")
    # Imported here: workbench.spectral builds on workbench.frequency, which imports this module.
    from workbench.spectral import spectral_metrics, spectral_supported
    reason = spectral_supported(road, initial)
    if engine == "spectral" and reason is not None:
        raise InputError("engine", engine, f"'recurrence' or 'auto' here: {reason}")
    spectral_pays = R >= 2 or x.shape[0] < RECURRENCE_MIN_DESIGNS
    if engine == "spectral" or (engine == "auto" and reason is None and spectral_pays):
        blocks = []
        for d0 in range(0, x.shape[0], chunk):
            parts = []
            for r0 in range(0, R, SPECTRAL_REALIZATION_BLOCK):  # bounds the realization factors' memory
                indices = tuple(range(r0, min(R, r0 + SPECTRAL_REALIZATION_BLOCK)))
                parts.append(spectral_metrics(x[d0:d0 + chunk], road, vehicle, seed, indices, stroke))
                if progress is not None:
                    progress(len(indices) * parts[-1].F1.shape[0])
            blocks.append(Metrics.concatenate(parts, axis=1))
        return Evaluation(x, Metrics.concatenate(blocks, axis=0), road, vehicle, seed, tuple(range(R)), initial,
                          stroke, bounds or PAPER_BOUNDS, "spectral")
    blocks = []
    for d0 in range(0, x.shape[0], chunk):  # design blocks, then realization chunks within each
        xb = x[d0:d0 + chunk]
        per_chunk = max(1, chunk // xb.shape[0])
        parts = []
        for start in range(0, R, per_chunk):
            indices = list(range(start, min(R, start + per_chunk)))
            response = simulate(xb, road=road, vehicle=vehicle, seed=seed, realizations=indices, initial=initial)
            parts.append(response_metrics(response, road.dt, stroke=stroke))
            if progress is not None:
                progress(len(indices) * xb.shape[0])
        blocks.append(Metrics.concatenate(parts, axis=1))
    metrics = Metrics.concatenate(blocks, axis=0)
    return Evaluation(x, metrics, road, vehicle, seed, tuple(range(R)), initial, stroke,
                      bounds or PAPER_BOUNDS, "recurrence")


__all__ = [
    "DESIGN_NAMES", "Evaluation", "Metrics", "OBJECTIVES", "comfort_objective", "evaluate",
    "response_metrics", "rms", "road_holding_objective", "stroke_objective",
]
