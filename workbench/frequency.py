"""Frequency-domain estimates: stationary, noise-free RMS values and objectives from PSDs.

The expected one-sided PSD of any linear output y = h(ω)ᵀ r is S_y = hᵀ S_u h̄ with the input
cross-spectrum S_u of :mod:`workbench.transfer`, so the expected mean square of y is
Σ_k S_y(f_k) Δf over the road's harmonic lines: the same sum of lines that the time synthesis
realizes with random phases. With ``discretisation='newmark'`` and the periodic initial state,
the expected time-domain mean square equals this value; what remains is the random cross-track
terms of finite realizations.

* F1: the seat acceleration's line powers weighted by the Wk factor of each line's band (the
  band method of :mod:`workbench.objectives`, at each line's alias frequency for ``newmark``).
* F2: the RMS of the model's four-wheel mean load factor.
* F3: the expected peaks of the spectral moments m0, m2 of each relative displacement
  (:func:`workbench.objectives.peak_estimates`): Davenport's peak maximised over the wheels,
  and ``F3_smooth``, the smooth Poisson maximum for NLP solvers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from workbench.blas import serial_blas
from workbench.comfort import (
    COMFORT_KEYS, COMFORT_UNITS, ComfortMetrics, absorbed_power_gain, absorbed_power_verdict, comfort_reaction,
    total_value, weighting_response,
)
from workbench.equivalent import equivalent_linearization
from workbench.errors import InputError, NumericalError
from workbench.realizations import mean_var
from workbench.objectives import (
    DEFAULT_CONTACT_THRESHOLD, contact_probability_gaussian,
    RESULT_UNITS, davenport_peak,
    expected_peaks, peak_estimates, road_holding_absolute_gaussian, stroke_objective,
)
from workbench.road import Road
from workbench.newmark import check_time_step
from workbench.transfer import (
    DESIGN_BATCH, Discretisation, RoadLines, alias_frequency, responses, road_lines,
)
from workbench.results import ResultTable, check_statistic
from workbench.ride import RideBands, RideMetrics
from workbench.control import controller_batch
from workbench.model import SystemMatrices, check_linear, system_matrices
from workbench.settings import Conventions
from workbench.vehicle import CORNERS, Design, Vehicle, as_design_array, vehicle_batch


#: Designs per batch of the equivalent linearization: its fixed-point iterations cost mostly per
#: call, so a larger batch pays (measured: 3.1 ms a design at 64 against 3.8 ms at 16 and more at 4,
#: class D at 20 m/s on every 20th line).
EQUIVALENT_BATCH = 64


@dataclass(frozen=True)
class FrequencyEvaluation(ResultTable):
    """Stationary, noise-free frequency-domain estimates for D designs.

    :meth:`mean` and :meth:`var` take the time method's names (:data:`workbench.results.STATISTICS`):
    the estimate, and zero, since it has no sampling noise; :meth:`to_frame` is a DataFrame.

    Attributes
    ----------
    rms_z, rms_zdot, rms_zddot : ndarray, shape (D, 8), or None with ``outputs='objectives'``
    rms_stroke : ndarray, shape (D, 4), m
    rms_load_factor : ndarray, shape (D, 4); RMS of F_di/G_i (None with ``outputs='objectives'``)
    F1 : ndarray, shape (D,), m/s²
    F2 : ndarray, shape (D,)
    F3 : ndarray, shape (D,), mm; max over wheels of Davenport's expected peak, in ``conventions.stroke``
    F3_absolute : ndarray, shape (D,), mm; the same of |f_di| (the absolute convention)
    F3_smooth : ndarray, shape (D,), mm; Poisson expected maximum over the four wheels
    peak_stroke : ndarray, shape (D, 4), mm; Davenport's expected peak per wheel
    crossing_rate : ndarray, shape (D, 4), Hz; zero up-crossing rate of each f_di (×2 for absolute)
    f : ndarray, shape (F,), Hz
    seat_acceleration_psd : ndarray, shape (D, F), (m/s²)²/Hz (one-sided, at the true line frequency),
        or None with ``outputs='objectives'``
    comfort : ComfortMetrics, or None with ``outputs='objectives'``
        The time method's type (:class:`workbench.comfort.ComfortMetrics`), each field of shape (D, 1):
        the estimate in the place of the realizations.
        ISO 2631-1 estimates: a_w (Wk filter method), a_roll and a_pitch (We), a_v (total value),
        peak (Davenport's expected largest |a_w|) and crest_factor (peak / a_w). The VDV and the
        MTVV have no frequency-domain estimate (they need the record).
    ride : RideMetrics, or None with ``outputs='objectives'``
        The band RMS of the Wk-weighted seat and the body's heave, pitch and roll accelerations
        (:mod:`workbench.ride`), shape (D, 3, 4).
    """

    designs: np.ndarray
    rms_z: np.ndarray
    rms_zdot: np.ndarray
    rms_zddot: np.ndarray
    rms_stroke: np.ndarray
    rms_load_factor: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    F3: np.ndarray
    F3_absolute: np.ndarray
    F3_smooth: np.ndarray
    peak_stroke: np.ndarray
    crossing_rate: np.ndarray
    f: np.ndarray
    seat_acceleration_psd: np.ndarray
    road: Road
    vehicle: Vehicle
    discretisation: str
    conventions: Conventions = Conventions()  # how F2 and F3 are read (F3's estimates are of conventions.stroke)
    equivalent: list | None = None  # per design, the EquivalentLinear car of a nonlinear vehicle
    comfort: ComfortMetrics | None = None
    F2_absolute: np.ndarray | None = None  # F2 in the 'absolute' convention (linear vehicle, outputs='all')
    contact_threshold: float = DEFAULT_CONTACT_THRESHOLD  # the c of to_dict's contact_probability
    ride: RideMetrics | None = None  # the ride bands (outputs='all'; workbench.ride)
    controllers: tuple | None = None  # one LQR per design (workbench.control): the unsaturated closed loop

    def objectives(self) -> np.ndarray:
        """(D, 3): F1 (m/s²), F2 and F3 (mm) in the result's :attr:`conventions`."""
        return np.stack([self.F1, self.F2_absolute if self.conventions.absolute_f2 else self.F2, self.F3], axis=-1)

    def mean(self, name: str) -> np.ndarray:
        """The estimate of a statistic by the time method's name, shape (D, ...)."""
        value = getattr(self, check_statistic(name))
        if value is None:
            raise InputError("name", name, "a statistic this evaluation computed (the per-DOF RMS values need "
                             "outputs='all'; F2_absolute a linear vehicle)")
        return value

    def var(self, name: str) -> np.ndarray:
        """Zero, of the statistic's shape: the estimate has no sampling variance."""
        return np.zeros_like(self.mean(name))

    def caption(self) -> str:
        return (f"Frequency domain ({self.discretisation}): {len(self.designs)} design(s), noise-free estimates; road "
                f"{self.road.label} at {self.road.speed:g} m/s")

    def contact_probability(self, threshold: float = DEFAULT_CONTACT_THRESHOLD) -> np.ndarray:
        """P(contact force <= ``threshold`` × static load) per wheel, shape (D, 4): the Gaussian estimate
        from each load factor's mean (the equivalent-linear car's; 0 for the linear car) and its standard
        deviation, sqrt(RMS² − mean²) (Dahlberg 1978). Needs ``outputs='all'``."""
        if self.rms_load_factor is None:
            raise InputError("outputs", "objectives", "'all' for the contact probability (it needs the load factors)")
        mean = (np.zeros_like(self.rms_load_factor) if not self.equivalent else
                np.stack([e.mean_load_factor[0] for e in self.equivalent]))
        std = np.sqrt(np.maximum(self.rms_load_factor**2 - mean**2, 0.0))
        return contact_probability_gaussian(mean, std, float(threshold))

    def to_dict(self, index: int = 0) -> dict:
        """The ``workbench evaluate --method frequency --json`` object (same schema as the time method)."""
        def stat(value) -> dict | None:
            return None if value is None else mean_var(np.asarray(value)[index], exact=True)

        design = Design.from_array(self.designs[index])
        return {
            "design": design.to_dict(),
            "vehicle": self.vehicle.record(),
            "method": "frequency",
            "discretisation": self.discretisation,
            "realizations": None,  # the keys shared with the time method come first, null where they do not apply
            "seed": None,
            "initial": None,
            "engine": None,
            **self.conventions.to_dict(),
            "road": self.road.to_dict(),
            "objectives": {"F1": stat(self.F1), "F2": stat(self.objectives()[:, 1]), "F3": stat(self.F3),
                           "F3_smooth": stat(self.F3_smooth)},
            "rms": {"z": stat(self.rms_z), "zdot": stat(self.rms_zdot), "zddot": stat(self.rms_zddot),
                    "stroke": stat(self.rms_stroke), "wheel_load_factor": stat(self.rms_load_factor)},
            "wheel_lift": dict.fromkeys(CORNERS),
            **({} if self.rms_load_factor is None else {"contact_probability": {
                "threshold": self.contact_threshold, "method": "Gaussian, from each load factor's mean and RMS",
                "mean": dict(zip(CORNERS, self.contact_probability(self.contact_threshold)[index].tolist())),
                "ci95": None}}),
            "peak_load_factor": {"max": dict.fromkeys(CORNERS)},
            "peak_stroke_mm": dict(zip(CORNERS, self.peak_stroke[index].tolist())),
            "crossing_rate_hz": dict(zip(CORNERS, self.crossing_rate[index].tolist())),
            "out_of_bounds": list(design.out_of_bounds(self.conventions.bounds)),
            **({"equivalent_linear": self.equivalent[index].to_dict()} if self.equivalent else {}),
            **({"controller": {**self.controllers[index].to_dict(), "passivity_violations": None,
                               "mean_power_W": None, "note": "the unsaturated closed loop"}}
               if self.controllers is not None else {}),
            **({"comfort": self._comfort_dict(index)} if self.comfort is not None else {}),
            **({"ride": self.ride.to_dict(index)} if self.ride is not None else {}),
            "units": dict(RESULT_UNITS),
        }


    def _comfort_dict(self, index: int) -> dict:
        values = {k: float(getattr(self.comfort, k)[index, 0]) for k in COMFORT_KEYS}
        out = {k: ({"mean": v, "var": 0.0} if np.isfinite(v) else None) for k, v in values.items()}
        out["units"] = dict(COMFORT_UNITS)
        out["verdicts"] = {"comfort": comfort_reaction(values["a_v"]),
                           "absorbed_power": absorbed_power_verdict(values["absorbed_power"])}
        out["note"] = ("stationary Gaussian estimates; the VDV and the MTVV have no frequency-domain estimate "
                       "(they need the record: use the time method)")
        return out


def frequency_evaluate(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
                       vehicle: Vehicle | Sequence[Vehicle] | None = None, discretisation: Discretisation = "newmark",
                       conventions: Conventions = Conventions(), outputs: str = "all", chunk: int = DESIGN_BATCH,
                       ride_bands: "RideBands | Sequence[float] | None" = None, controller=None
                       ) -> "FrequencyEvaluation":
    """Frequency-domain RMS values and objectives of a batch of designs.

    Parameters
    ----------
    designs : Design, sequence of Design or array_like, shape (D, 6)
    road, vehicle : optional
        Defaults: the paper's. The road velocity must be ``analytic``. ``vehicle`` may be one per
        design if they differ in their nonlinear elements only (:func:`workbench.vehicle.vehicle_batch`).
    discretisation : {'newmark', 'exact'}
        'newmark' (default) equals the expected time-domain value at the road's Δt;
        'exact' is the continuous response.
    conventions : Conventions
        How F2 and F3 are read (:class:`workbench.settings.Conventions`). F3's estimates (Davenport's
        peak, the smooth maximum, the crossing rates) are of the stroke convention's process. F2's
        absolute convention is the exact Gaussian value
        (:func:`workbench.objectives.road_holding_absolute_gaussian`) from the covariance of the four
        load factors; it needs zero-mean load factors, so a linear vehicle, and their rows (it
        computes ``outputs='all'``).
    outputs : {'all', 'objectives'}
        'objectives' computes F1, F2, F3 and the stroke statistics only (about 3× less work,
        for optimisers and sweeps); the per-DOF RMS fields are then None.
    chunk : int
        Designs per batch (about 4 MB of work arrays per design on the paper's grid; small
        batches stay in cache).
    ride_bands : RideBands or (lower, split, upper), optional
        The edges of the primary and secondary ride bands (default 0.5, 5, 25 Hz; ``outputs='all'``).
    controller : LQR, or one per design, optional
        The active car's unsaturated closed loop (:func:`workbench.lqr.closed_loop`); the semi-active laws
        are refused by name (they are nonlinear: evaluate them in the time domain).
    """
    road = (road or Road()).require_analytic_velocity().require_stationary("in the frequency domain")
    x = as_design_array(designs)
    vehicle, elements = vehicle_batch(vehicle, x.shape[0])
    if conventions.absolute_f2:
        if not vehicle.is_linear:
            conventions.require_zero_mean_f2("the frequency domain of a vehicle with nonlinear elements")
        outputs = "all"
    lines = road_lines(road, vehicle.linear_part(), discretisation)
    if outputs not in ("all", "objectives"):
        raise InputError("outputs", outputs, "'all' or 'objectives'")
    system = system_matrices(x, vehicle, elements)  # one CasADi call for the batch (per chunk it costs 3x more)
    bands = RideBands.of(ride_bands)
    band_f = lines.f  # where each line shows: for the Newmark records, at its alias frequency
    if discretisation == "newmark":  # the estimate of the Newmark records at the road's dt
        check_time_step(system, road.dt)
        bands.check_nyquist(road.dt)
        band_f = alias_frequency(lines.f, road.dt)
    ride = (bands, bands.masks(band_f, lines.df).astype(float))
    controllers, road_factor = controller_batch(controller, x.shape[0]), None
    if controllers is not None:
        system, road_factor = _closed_loop(system, vehicle, controllers, road)
    with serial_blas():  # the same bits here and on a Dask worker
        parts, equivalent = _evaluate_blocks(system, lines, road, vehicle, elements, discretisation,
                                             conventions.absolute_f3, outputs, ride, chunk, road_factor)
    fields = {k: None if parts[0][k] is None else np.concatenate([p[k] for p in parts], axis=0)
              for k in parts[0] if k != "comfort"}
    fields["comfort"] = None if parts[0]["comfort"] is None else ComfortMetrics.estimate(
        {k: np.concatenate([p["comfort"][k] for p in parts]) for k in parts[0]["comfort"]}, road.duration)
    fields["ride"] = None if fields["ride"] is None else RideMetrics(bands, fields["ride"])
    return FrequencyEvaluation(x, f=lines.f, road=road, vehicle=vehicle, discretisation=discretisation,
                               conventions=conventions, equivalent=equivalent, controllers=controllers, **fields)


def _closed_loop(system: SystemMatrices, vehicle: Vehicle, controllers: tuple, road: Road):
    """The LQR's closed loop and its road feedforward in the load factors; the semi-active laws refused."""
    if controllers[0].semi_active:
        raise InputError("controller", controllers[0].law, "'lqr' in the frequency domain: the semi-active laws "
                         "switch and clip, so they have no transfer function (and no equivalent-linear "
                         "car is offered for them); evaluate them with method='time'")
    check_linear(vehicle, "the LQR's frequency domain")
    from workbench.lqr import closed_loop, lqr_gains
    return closed_loop(system, lqr_gains(system, vehicle, controllers, road.speed))


def _evaluate_blocks(system: SystemMatrices, lines: RoadLines, road: Road, vehicle: Vehicle, elements,
                     discretisation: str, absolute: bool, outputs: str, ride: tuple, chunk: int,
                     road_factor: np.ndarray | None = None):
    """The blocks' estimates (``chunk`` designs each) and, for a nonlinear vehicle, each design's
    equivalent-linear car (each design to its own fixed point, in batches): ``(parts, equivalent)``."""
    if vehicle.is_linear:
        return [_evaluate_block(system[i:i + chunk], lines, absolute, outputs, ride=ride,
                                road_factor=None if road_factor is None else road_factor[i:i + chunk])
                for i in range(0, system.n_designs, chunk)], None
    size = max(chunk, EQUIVALENT_BATCH)
    batches = [equivalent_linearization(system[i:i + size], road, vehicle, discretisation,
                                        None if elements is None else elements[i:i + size])
               for i in range(0, system.n_designs, size)]
    return ([_evaluate_block(eq.system, lines, absolute, outputs, eq, ride=ride) for eq in batches],
            [eq.design(i) for eq in batches for i in range(eq.system.n_designs)])


def _evaluate_block(system: SystemMatrices, lines: RoadLines, absolute: bool, outputs: str,
                    equivalent=None, *, ride: tuple, road_factor: np.ndarray | None = None) -> dict:
    """Objectives and RMS values of a block of designs; with ``equivalent`` (the equivalent-linear
    car of one design) the mean state is added to the fluctuations (RMS² = mean² + variance).
    ``ride``: the RideBands and their (3, F) line masks."""
    x = system.designs
    mean = (lambda name, default: default) if equivalent is None else {  # noqa: E731
        "stroke": equivalent.mean_stroke, "z": equivalent.mean_state, "wheel_load_factor": equivalent.mean_load_factor,
        "mean_load_factor": equivalent.mean_load_factor.mean(axis=-1)}.get
    Y, rows = responses(system, lines, outputs, road_factor)  # (D, r, 2·F)
    F, df = lines.f.size, lines.df
    G = np.concatenate([lines.G_right, lines.G_left])  # track PSD of each (track-major) column
    # Every total is Σ_columns |y|² w with a weight per column: one matrix-vector product each.
    w_ms = G * df  # mean square
    w_rate = G * np.tile(lines.omega_sys, 2) ** 2 * df  # mean square of the time derivative (ż = iω_s z)
    w_f1 = G * np.tile(lines.band_weight, 2) ** 2 * df  # Wk band weights (Eqs. 23-24)
    Y2 = Y.real**2 + Y.imag**2
    seat2 = Y2[:, rows["seat_acceleration"].start]
    S2 = Y2[:, rows["stroke"]]
    m0, m2 = S2 @ w_ms, S2 @ w_rate
    mean_stroke = None if equivalent is None else equivalent.mean_stroke
    dav, smooth, nu = peak_estimates(m0, m2, lines.duration, absolute=absolute, mean=mean_stroke)
    dav_abs = dav if absolute else expected_peaks(m0, m2, lines.duration, absolute=True, mean=mean_stroke)[0]
    out = {
        "F1": np.sqrt(seat2 @ w_f1),
        "F2": np.sqrt(Y2[:, rows["mean_load_factor"].start] @ w_ms + np.square(mean("mean_load_factor", 0.0))),
        "F3": stroke_objective(dav), "F3_absolute": stroke_objective(dav_abs), "F3_smooth": 1000.0 * smooth,
        "peak_stroke": 1000.0 * dav,
        "crossing_rate": nu, "rms_stroke": np.sqrt(m0 + np.square(mean("stroke", 0.0))),
        "seat_acceleration_psd": None, "comfort": None, "F2_absolute": None,
        "rms_z": None, "rms_zdot": None, "rms_zddot": None, "rms_load_factor": None, "ride": None,
    }
    if outputs == "all":  # per-line spectra and the RMS table; 'objectives' keeps a sweep's memory small
        out["seat_acceleration_psd"] = (seat2 * G).reshape(-1, 2, F).sum(axis=-2)
        Z2 = Y2[:, rows["z"]]
        out["comfort"] = _comfort_estimates(Y2, rows, lines, G, w_rate / w_ms, lines.duration)
        out["ride"] = _ride_bands(Y2, rows, lines, G, ride[1])
        if equivalent is None:  # zero-mean load factors: the exact Gaussian absolute-convention F2
            L = Y[:, rows["wheel_load_factor"]]  # (D, 4, 2F)
            cov = np.einsum("dic,djc,c->dij", L, L.conj(), w_ms).real
            out["F2_absolute"] = road_holding_absolute_gaussian(cov)
        out.update(rms_z=np.sqrt(Z2 @ w_ms + np.square(mean("z", 0.0))), rms_zdot=np.sqrt(Z2 @ w_rate),
                   rms_zddot=np.sqrt(Y2[:, rows["zddot"]] @ w_ms),
                   rms_load_factor=np.sqrt(Y2[:, rows["wheel_load_factor"]] @ w_ms
                                           + np.square(mean("wheel_load_factor", 0.0))))
    for name in ("F1", "F2", "F3", "F3_smooth"):
        bad = ~np.isfinite(out[name])
        if bad.any():
            raise NumericalError(f"the frequency-domain {name} is NaN or Inf for design "
                                 f"{np.array2string(x[np.argmax(bad)], separator=', ')}")
    return out


def _comfort_estimates(Y2: np.ndarray, rows: dict, lines: RoadLines, G: np.ndarray, omega2: np.ndarray,
                       duration: float) -> dict:
    """ISO 2631-1 quantities of the seat from the line spectra (``FrequencyEvaluation.comfort``):
    each weighted mean square is Σ |W(f)|² S Δf over the lines, at the lines' true frequencies."""
    wk2 = np.tile(np.abs(weighting_response(lines.f, "Wk")) ** 2, 2) * G * lines.df
    we2 = np.tile(np.abs(weighting_response(lines.f, "We")) ** 2, 2) * G * lines.df
    seat = Y2[:, rows["seat_acceleration"].start]
    zddot = Y2[:, rows["zddot"]]
    m0, m2 = seat @ wk2, seat @ (wk2 * omega2)
    peak, _ = davenport_peak(m0, m2, duration, two_sided=True)
    a_w, a_pitch, a_roll = np.sqrt(m0), np.sqrt(zddot[:, 2] @ we2), np.sqrt(zddot[:, 3] @ we2)
    absorbed = seat @ (np.tile(absorbed_power_gain(lines.f), 2) * G * lines.df)  # ∫ K(f) S_a(f) df
    return {"a_w": a_w, "a_roll": a_roll, "a_pitch": a_pitch, "a_v": total_value(a_w, a_roll, a_pitch),
            "peak": peak, "crest_factor": peak / a_w, "absorbed_power": absorbed}


def _ride_bands(Y2: np.ndarray, rows: dict, lines: RoadLines, G: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """(D, 3, 4) band RMS of the Wk-weighted seat and the body's heave, pitch and roll accelerations:
    each line's mean square Σ_tracks |y|² G Δf (the seat's weighted by |Wk|² at the line's frequency,
    as the comfort estimate), summed over the lines of each band's ``masks`` (3, F)."""
    F = lines.f.size
    wk2 = np.tile(np.abs(weighting_response(lines.f, "Wk")) ** 2, 2)
    zddot = Y2[:, rows["zddot"]]
    signals = np.stack([Y2[:, rows["seat_acceleration"].start] * wk2, zddot[:, 1], zddot[:, 2], zddot[:, 3]], axis=1)
    power = (signals * (G * lines.df)).reshape(*signals.shape[:2], 2, F).sum(axis=-2)  # (D, 4, F)
    return np.sqrt(np.einsum("dsf,bf->dbs", power, masks))
