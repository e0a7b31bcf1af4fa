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
from workbench.determinism import serial_blas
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
# Realizations per spectral block: the per-design transfer functions are shared within a block
# (about 7 % of its cost at this size), and blocks are the unit of work on a cluster.
SPECTRAL_REALIZATION_BLOCK = 128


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
             progress: "Callable[[int], None] | None" = None, engine: Engine = "auto",
             pool=None) -> Evaluation:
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
        Designs per block (the recurrence simulates about ``chunk`` design-realizations at once,
        about 3 MB each on the paper's grid).
    progress : callable, optional
        Called with the number of design-realizations finished after each block (for a
        progress bar).
    engine : {'auto', 'spectral', 'recurrence'}
        How the Newmark records are computed; both give the same numbers to rounding.
        'recurrence' steps the method; 'spectral' computes the periodic records from the
        recurrence's transfer function (:mod:`workbench.spectral`; periodic initial state on a
        commensurate grid only). 'auto' takes the spectral engine where it applies, except
        for one realization of ``RECURRENCE_MIN_DESIGNS`` or more designs (the spectral cost is
        mostly per design and shared by realizations; the recurrence's is per step, shared by
        the batch).
    pool : executor, optional
        Runs the blocks (designs × realization batches) on a :mod:`workbench.parallel`
        executor, e.g. a Dask cluster. The blocks do not depend on the pool, so the numbers
        are the same as serial, bit for bit.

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
    if initial not in ("periodic", "rest"):
        raise InputError("initial", initial, "'periodic' or 'rest'")
    engine = resolve_engine(engine, road, initial, x.shape[0], R)
    design_blocks = [x[d0:d0 + chunk] for d0 in range(0, x.shape[0], chunk)]
    plan = [_realization_batches(engine, R, xb.shape[0], chunk) for xb in design_blocks]
    tasks = [_Block(xb, indices, road, vehicle, seed, initial, stroke, engine)
             for xb, batches in zip(design_blocks, plan) for indices in batches]
    if pool is None:
        results = []
        for task in tasks:
            results.append(_run_block(task))
            if progress is not None:
                progress(len(task.indices) * task.x.shape[0])
    else:
        results = pool.map(_run_block, tasks)
        if progress is not None:
            progress(x.shape[0] * R)
    blocks, k = [], 0
    for batches in plan:  # the realization batches of each design block, in order
        blocks.append(Metrics.concatenate(results[k:k + len(batches)], axis=1))
        k += len(batches)
    return Evaluation(x, Metrics.concatenate(blocks, axis=0), road, vehicle, seed, tuple(range(R)), initial,
                      stroke, bounds or PAPER_BOUNDS, engine)


def resolve_engine(engine: str, road: Road, initial: str, n_designs: int, realizations: int) -> str:
    """The engine :func:`evaluate` uses: 'spectral' or 'recurrence' (see its ``engine``)."""
    if engine not in ("auto", "spectral", "recurrence"):
        raise InputError("engine", engine, "'auto', 'spectral' or 'recurrence'")
    # Imported here: workbench.spectral builds on workbench.frequency, which imports this module.
    from workbench.spectral import spectral_supported
    reason = spectral_supported(road, initial)
    if engine == "spectral" and reason is not None:
        raise InputError("engine", engine, f"'recurrence' or 'auto' here: {reason}")
    if engine == "auto":
        pays = realizations >= 2 or n_designs < RECURRENCE_MIN_DESIGNS
        return "spectral" if reason is None and pays else "recurrence"
    return engine


def _realization_batches(engine: str, R: int, n_designs: int, chunk: int) -> list[tuple[int, ...]]:
    """Realization indices of each block of one design block (depends on the inputs only)."""
    size = SPECTRAL_REALIZATION_BLOCK if engine == "spectral" else max(1, chunk // n_designs)
    return [tuple(range(r0, min(R, r0 + size))) for r0 in range(0, R, size)]


@dataclass(frozen=True, eq=False)
class _Block:
    """One unit of work of :func:`evaluate`: designs × realization indices (picklable, for Dask)."""

    x: np.ndarray
    indices: tuple[int, ...]
    road: Road
    vehicle: Vehicle
    seed: int
    initial: str
    stroke: str
    engine: str


def _run_block(b: _Block) -> Metrics:
    """Compute one block (module-level, so that Dask can ship it)."""
    with serial_blas():  # the same bits here and on a Dask worker
        if b.engine == "spectral":
            from workbench.spectral import spectral_metrics
            return spectral_metrics(b.x, b.road, b.vehicle, b.seed, b.indices, b.stroke)
        response = simulate(b.x, road=b.road, vehicle=b.vehicle, seed=b.seed, realizations=list(b.indices),
                            initial=b.initial)
        return response_metrics(response, b.road.dt, stroke=b.stroke)


__all__ = [
    "DESIGN_NAMES", "Evaluation", "Metrics", "OBJECTIVES", "comfort_objective", "evaluate", "resolve_engine",
    "response_metrics", "rms", "road_holding_objective", "stroke_objective",
]
