"""Time-domain evaluation: objectives and RMS statistics of designs over seeded road realizations.

:func:`evaluate` chooses an engine, splits the work into blocks of designs × realizations and
runs them serially or on a :mod:`workbench.parallel` pool. The engines compute the same
Newmark records to rounding:

* ``recurrence`` (:mod:`workbench.timedomain`) steps the method; it handles every start and
  road, and its cost per step is shared by a batch of designs;
* ``periodic`` (:mod:`workbench.periodic`) computes the periodic records from the recurrence's
  own transfer function; its cost is mostly per design and shared by realizations;
* ``compiled`` (:mod:`workbench.nonlinear`) is the recurrence compiled (numba), for the linear car:
  the statistics accumulate as it steps, and a periodic start comes from a pre-roll over the end
  of the road's period; the recurrence's numbers to rounding (1e-13), the fastest ('auto');
* ``nonlinear`` (:mod:`workbench.nonlinear`) is implicit Newmark with Newton iterations on the
  element laws, compiled: the only engine for a nonlinear vehicle (bump and rebound stops,
  asymmetric or digressive dampers, unilateral tyres), and equal to the recurrence on the linear car.

Statistics are taken over R independent realizations with common random numbers: realization
r is the same road for every design. Variances are sample variances (ddof = 1), undefined
(``None``) for R = 1.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from workbench.blas import serial_blas
from workbench.comfort import COMFORT_KEYS, ComfortMetrics
from workbench.control import controller_batch
from workbench.defaults import INITIAL, METHODS, SEED
from workbench.results import ResultTable, check_statistic
from workbench.ride import RideBands
from workbench.conditions import Condition, Mission, MissionResult  # noqa: F401  (Condition: the signature's)
from workbench.errors import InputError, NyquistWarning, one_of, require_fits, require_positive
from workbench.realizations import mean_var
from workbench.objectives import (
    DEFAULT_CONTACT_THRESHOLD, OBJECTIVES, RESULT_UNITS, Metrics, PeakMetrics, contact_threshold_index,
)
from workbench.settings import Conventions, Execution, FrequencyFidelity, TimeFidelity
from workbench.frequency import FrequencyEvaluation, frequency_evaluate
from workbench.periodic import periodic_evaluation, periodic_supported
from workbench.profiles import RoadProfile
from workbench.road import Road
from workbench.newmark import check_time_step
from workbench.timedomain import (
    InitialState, TimeResponse, record_metrics, record_peaks, simulate_profile,
)
from workbench.timedomain import simulate as simulate_linear
from workbench.model import system_matrices
from workbench.vehicle import CORNERS, Design, Vehicle, as_design_array, vehicle_batch

if TYPE_CHECKING:
    from workbench.compiled import Contacts
    from workbench.control import Controller

# 'auto' on the linear car takes the compiled recurrence, the fastest engine at every batch size measured
# (benchmarks/README.md). The periodic engine stays on request and as a second method.
# Realizations per periodic block: the per-design transfer functions are shared within a block
# (about 7 % of its cost at this size), and blocks are the unit of work on a cluster.
PERIODIC_REALIZATION_BLOCK = 128
#: Bytes a design-realization's results take (the Metrics fields, and the contacts), for refusing
#: an evaluation that cannot fit in memory before it starts.
RESULT_BYTES = 8 * (8 * 3 + 4 + 4 + 4 + 5 * 4 + 1 + 6 * 4)
#: Measured seconds per design-realization of each engine (benchmarks/README.md), for estimates.
SECONDS_PER_DESIGN_REALIZATION = {"periodic": 1.2e-3, "recurrence": 5e-3, "compiled": 1e-3, "nonlinear": 1.5e-3}


def check_size(n_designs: int, realizations: int) -> None:
    """Refuse an evaluation whose results cannot fit in memory (one line, with the estimate)."""
    require_fits("realizations", realizations, RESULT_BYTES * n_designs * realizations,
                 f"the results of {n_designs} design(s) × {realizations} realizations")


#: Measured seconds per design-realization of the ISO 2631-1 quantities (``comfort=True``: three
#: records weighted by FFT when periodic, through the Wk and We filters at 800 Hz otherwise), on
#: the paper's grid.
COMFORT_SECONDS_PER_DESIGN_REALIZATION = {"periodic": 1e-3, "recurrence": 1e-3, "compiled": 1e-3, "nonlinear": 1.8e-2}


def estimate_seconds(engine: str, n_designs: int, realizations: int, *, comfort: bool = False) -> float:
    """About how long :func:`evaluate` takes with ``engine`` on the paper's grid (seconds)."""
    per = SECONDS_PER_DESIGN_REALIZATION[engine] + (COMFORT_SECONDS_PER_DESIGN_REALIZATION[engine] if comfort else 0.0)
    return per * n_designs * realizations


def mean_confidence(per_realization: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean over realizations (axis 0) and the half-width of its 95 % confidence interval.

    Student's t with R − 1 degrees of freedom on the sample standard deviation (ddof = 1); the
    half-width is NaN for a single realization.
    """
    import scipy.stats  # a few hundred ms of import time, for this quantile only

    x = np.asarray(per_realization, dtype=float)
    R = x.shape[0]
    mean = x.mean(axis=0)
    if R < 2:
        return mean, np.full(np.shape(mean), np.nan)
    return mean, scipy.stats.t.ppf(0.975, R - 1) * x.std(axis=0, ddof=1) / np.sqrt(R)


def _var(x: np.ndarray) -> np.ndarray | None:
    return np.var(x, axis=1, ddof=1) if x.shape[1] > 1 else None


@dataclass(frozen=True)
class Evaluation(ResultTable):
    """Time-domain evaluation of D designs over R realizations, with the settings used.

    Use :meth:`mean` and :meth:`var` for statistics over realizations, :meth:`to_frame` for a
    DataFrame (:mod:`workbench.results`) and :meth:`to_dict` for the CLI's JSON schema.
    """

    designs: np.ndarray
    metrics: Metrics
    road: Road
    vehicle: Vehicle
    seed: int
    realizations: tuple[int, ...]
    initial: str
    conventions: Conventions = Conventions()  # how F2 and F3 are read, and what is flagged (workbench.settings)
    engine: str = "recurrence"
    contacts: "Contacts | None" = None  # what the nonlinear elements did (engine 'nonlinear'; workbench.nonlinear)
    comfort: ComfortMetrics | None = None  # ISO 2631-1 beyond F1 (evaluate(comfort=True))
    profile: dict | None = None  # a given road profile (evaluate_profile): its source and length, in place of ``road``
    peaks: PeakMetrics | None = None  # the records' largest values (a road with events, or a given profile)
    vehicles: tuple[Vehicle, ...] | None = None  # one per design, when they differ (``vehicle`` is then a nonlinear one)
    contact_threshold: float = DEFAULT_CONTACT_THRESHOLD  # the c of to_dict's contact_probability
    controllers: "tuple[Controller, ...] | None" = None  # one per design (workbench.control); None: passive

    @property
    def n_realizations(self) -> int:
        return len(self.realizations)

    def mean(self, name: str) -> np.ndarray:
        """Mean over realizations of a statistic (:data:`workbench.results.STATISTICS`), shape (D, ...)."""
        return getattr(self.metrics, check_statistic(name)).mean(axis=1)

    def var(self, name: str) -> np.ndarray | None:
        """Sample variance (ddof = 1) over realizations; None when R = 1."""
        return _var(getattr(self.metrics, check_statistic(name)))

    def samples(self) -> int:
        return self.n_realizations

    def caption(self) -> str:
        road = f"profile {self.profile['profile']}" if self.profile is not None else \
            f"{self.road.label} at {self.road.speed:g} m/s, {self.road.duration:g} s"
        return (f"Time domain: {len(self.designs)} design(s), {self.n_realizations} realization(s) from seed "
                f"{self.seed}, {self.engine} engine, {self.initial} start; road {road}")

    def objectives(self) -> np.ndarray:
        """Mean objectives, shape (D, 3): F1 (m/s²), F2 and F3 (mm) in the evaluation's :attr:`conventions`."""
        return np.stack([self.mean(self.conventions.field(n)) for n in OBJECTIVES], axis=-1)

    def objective_variances(self) -> np.ndarray | None:
        """Sample variances of the objectives over realizations, shape (D, 3); None when R = 1."""
        v = [self.var(self.conventions.field(n)) for n in OBJECTIVES]
        return None if v[0] is None else np.stack(v, axis=-1)

    def wheel_lift(self) -> np.ndarray:
        """Whether each wheel left the road in any realization, shape (D, 4), bool."""
        return (self.metrics.peak_load_factor > 1.0).any(axis=1)

    def contact_probability(self, threshold: float = DEFAULT_CONTACT_THRESHOLD) -> np.ndarray:
        """The fraction of the time each wheel's contact force is at or below ``threshold`` times its
        static load, mean over realizations, shape (D, 4) (:data:`workbench.objectives.CONTACT_THRESHOLDS`)."""
        return self.metrics.contact_fraction[:, :, contact_threshold_index(threshold)].mean(axis=1)

    def _contact_dict(self, index: int) -> dict:
        """Each wheel's measured contact-force fraction at ``contact_threshold``, with its 95 % interval
        (Student's t over the realizations; NaN for one)."""
        t = contact_threshold_index(self.contact_threshold)
        mean, half = mean_confidence(self.metrics.contact_fraction[index, :, t])
        return {"threshold": self.contact_threshold, "method": "measured fraction of the time",
                "mean": dict(zip(CORNERS, mean.tolist())), "ci95": dict(zip(CORNERS, np.atleast_1d(half).tolist()))}

    def _controller_dict(self, index: int) -> dict:
        """The controller of design ``index``: its law and parameters, the passivity violations (samples ×
        corners over every realization) and the mean power the actuators put in and the forces dissipate."""
        c = self.contacts.control
        return {**self.controllers[index].to_dict(), "passivity_violations": int(c.passivity_violations[index].sum()),
                "mean_power_W": mean_var(c.power_in[index]), "dissipated_power_W": mean_var(c.power_dissipated[index])}

    def to_dict(self, index: int = 0) -> dict:
        """The ``workbench evaluate --json`` object for design ``index``."""
        def stat(name: str) -> dict:
            return mean_var(getattr(self.metrics, check_statistic(name))[index])

        design = Design.from_array(self.designs[index])
        return {
            "design": design.to_dict(),
            "vehicle": (self.vehicle if self.vehicles is None else self.vehicles[index]).record(),
            "method": "time",
            "realizations": self.n_realizations,
            "seed": self.seed,
            "initial": self.initial,
            "engine": self.engine,
            **self.conventions.to_dict(),
            "road": self.road.to_dict() if self.profile is None else self.profile,
            "objectives": {n: stat(self.conventions.field(n)) for n in OBJECTIVES},
            "rms": {"z": stat("rms_z"), "zdot": stat("rms_zdot"), "zddot": stat("rms_zddot"),
                    "stroke": stat("rms_stroke")},
            "wheel_lift": dict(zip(CORNERS, map(bool, self.wheel_lift()[index]))),
            "contact_probability": self._contact_dict(index),
            "peak_load_factor": {"max": dict(zip(CORNERS, self.metrics.peak_load_factor[index].max(axis=0).tolist()))},
            "out_of_bounds": list(design.out_of_bounds(self.conventions.bounds)),
            **({"contacts": self.contacts.to_dict(index)} if self.contacts is not None else {}),
            **({"controller": self._controller_dict(index)} if self.controllers is not None else {}),
            **({"comfort": self.comfort.to_dict(index, exposure_hours=self.conventions.exposure_hours)}
               if self.comfort is not None else {}),
            **({"ride": self.comfort.ride.to_dict(index)} if self.comfort is not None and self.comfort.ride else {}),
            **({"peaks": self.peaks.to_dict(index, CORNERS)} if self.peaks is not None else {}),
            "units": dict(RESULT_UNITS),
        }


def evaluate(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
             vehicle: Vehicle | Sequence[Vehicle] | None = None,
             conditions: "Mission | Sequence[Condition] | None" = None, method: str | None = None,
             fidelity: "TimeFidelity | FrequencyFidelity | None" = None, conventions: Conventions = Conventions(),
             comfort: "bool | RideBands" = False, execution: Execution = Execution(),
             controller: "Controller | Sequence[Controller] | None" = None,
             ) -> "Evaluation | FrequencyEvaluation | MissionResult":
    """Time-domain objectives and RMS statistics of designs over seeded realizations, or with
    ``method='frequency'`` the frequency-domain estimates (:func:`workbench.frequency.frequency_evaluate`).

    Both results share one protocol (:mod:`workbench.results`): ``objectives()``, ``mean(name)``,
    ``var(name)``, ``to_frame()`` and a notebook table.

    Parameters
    ----------
    designs : Design, sequence of Design or array_like, shape (D, 6)
    road, vehicle : optional
        Defaults: the paper's. ``vehicle`` may be one per design if they differ in their nonlinear
        elements only (:func:`workbench.vehicle.vehicle_batch`).
    conditions : Mission or sequence of Condition, optional
        Over operating conditions instead of one ``road`` (each its road, payload and seed,
        :meth:`Mission.seeds`): a :class:`MissionResult` of the aggregate and each condition.
    method : {'time', 'frequency'}, optional
        'frequency': noise-free estimates on the road's lines. Default: the ``fidelity``'s method, else 'time'.
    fidelity : TimeFidelity or FrequencyFidelity, optional
        The time method's realizations, seed, start and engine (:class:`workbench.settings.TimeFidelity`:
        realization r of R is drawn from (seed, r), common random numbers across designs; each engine in
        docs/method.md, 'auto' takes 'nonlinear' for a nonlinear vehicle, else 'compiled'), or the
        frequency method's discretisation (:class:`workbench.settings.FrequencyFidelity`).
    conventions : Conventions
        F2's and F3's conventions, the health guidance's daily exposure and the bounds flagged
        (:class:`workbench.settings.Conventions`); they change no computed record, only what is read from it.
    comfort : bool or RideBands
        Also compute the ISO 2631-1 quantities beyond F1 (:class:`workbench.comfort.ComfortMetrics`)
        and the primary- and secondary-ride band RMS (:mod:`workbench.ride`) at 0.5-5-25 Hz, or at
        the edges of a :class:`workbench.ride.RideBands` given as ``comfort``.
    execution : Execution
        A :mod:`workbench.parallel` pool (e.g. a Dask cluster), the designs per block and a progress
        callback (:class:`workbench.settings.Execution`): the same numbers as serial, bit for bit.
    controller : Controller, or one per design, optional
        A controlled suspension (:mod:`workbench.control`: :class:`~workbench.control.Skyhook`,
        :class:`~workbench.control.LQR`, ...), stepped by the engine 'nonlinear'; the frequency method
        takes the LQR's unsaturated closed loop.

    Returns
    -------
    Evaluation (FrequencyEvaluation), or MissionResult with ``conditions``
    """
    method, fidelity = _method_fidelity(method, fidelity)
    _check_type("conventions", conventions, Conventions)
    _check_type("execution", execution, Execution)
    if method == "frequency" and execution != _SERIAL:
        raise InputError("execution", execution, "the default with method='frequency' (the frequency domain "
                         "runs in one process, in its own blocks)")

    def one(road: Road | None, vehicle, seed: int | None):
        """The evaluation on one road: each condition's, or the one road's."""
        if method == "frequency":
            return frequency_evaluate(designs, road=road, vehicle=vehicle, discretisation=fidelity.discretisation,
                                      conventions=conventions, ride_bands=comfort if isinstance(comfort, RideBands)
                                      else None, controller=controller)
        return _evaluate_time(designs, road or Road(), vehicle, dataclasses.replace(fidelity, seed=seed), conventions,
                              comfort, execution, controller)
    if conditions is None:
        return one(road, vehicle, None if method == "frequency" else fidelity.seed)
    if road is not None:  # the one loop over conditions, for both methods
        raise InputError("road", road, "none with conditions (each condition has its own road)")
    mission = Mission.of(conditions)
    seeds = (None,) * len(mission.conditions) if method == "frequency" else mission.seeds(fidelity.seed)
    parts = []
    for c, s in zip(mission.conditions, seeds):
        with c.named():
            parts.append(one(c.road, c.vehicle(vehicle), s))
    return MissionResult(mission, tuple(parts), seeds)


_SERIAL = Execution()


def _method_fidelity(method: str | None, fidelity) -> tuple[str, "TimeFidelity | FrequencyFidelity"]:
    """The method and its fidelity: each given, or the other's default; a mismatch is refused."""
    kinds = {"time": TimeFidelity, "frequency": FrequencyFidelity}
    if method is not None and method not in METHODS:
        raise InputError("method", method, one_of(METHODS, method))
    if fidelity is None:
        return method or "time", kinds[method or "time"]()
    given = next((m for m, kind in kinds.items() if isinstance(fidelity, kind)), None)
    if given is None:
        raise InputError("fidelity", fidelity, "a workbench.TimeFidelity or a workbench.FrequencyFidelity")
    if method is not None and method != given:
        raise InputError("fidelity", fidelity, f"a {kinds[method].__name__} with method={method!r} (the "
                         "frequency domain has no realizations, start or engine; the time domain steps Newmark)")
    return given, fidelity


def _check_type(name: str, value, kind: type) -> None:
    if not isinstance(value, kind):
        raise InputError(name, value, f"a workbench.{kind.__name__}")


def _evaluate_time(designs, road: Road, vehicle, fidelity: TimeFidelity, conventions: Conventions, comfort,
                   execution: Execution, controller=None) -> Evaluation:
    """:func:`evaluate` on one road in the time domain: checked settings, the blocks, their results gathered."""
    x = as_design_array(designs)
    vehicle_in = vehicle
    vehicle, elements = vehicle_batch(vehicle, x.shape[0])
    per_design = None if elements is None else tuple(vehicle_in)
    R, chunk = fidelity.realizations, execution.chunk
    controllers = controller_batch(controller, x.shape[0])
    engine = resolve_engine(fidelity.engine, road, fidelity.initial, vehicle, controlled=controllers is not None)
    check_size(x.shape[0], R)
    check_time_step(system_matrices(x, vehicle, elements), road.dt)  # refuses, or warns, a coarse dt
    road.warn_nyquist()  # once, from the driving process; the blocks (and Dask workers) stay quiet
    if comfort:  # the ride bands' edges: True for the defaults, or a RideBands
        comfort = RideBands.of(comfort)
        comfort.check_nyquist(road.dt)
    starts = range(0, x.shape[0], chunk)
    plan = [_realization_batches(engine, R, x[d0:d0 + chunk].shape[0], chunk) for d0 in starts]
    tasks = [_Block(x[d0:d0 + chunk], indices, road, vehicle if per_design is None else per_design[d0:d0 + chunk],
                    fidelity.seed, fidelity.initial, engine, comfort or False,
                    None if controllers is None else controllers[d0:d0 + chunk])
             for d0, batches in zip(starts, plan) for indices in batches]
    results = _run_blocks(tasks, execution.pool, execution.progress, x.shape[0] * R)
    metrics, contacts, comforts, peaks = _gather(plan, results, engine, bool(comfort), road.stationary)
    return Evaluation(designs=x, metrics=metrics, road=road, vehicle=vehicle, seed=fidelity.seed,
                      realizations=tuple(range(R)), initial=fidelity.initial, conventions=conventions, engine=engine,
                      contacts=contacts, comfort=comforts, peaks=peaks, vehicles=per_design, controllers=controllers)


def _run_blocks(tasks: list, pool, progress, total: int) -> list:
    """Each block's results, in order: serially (``progress`` after each) or on ``pool``."""
    if pool is not None:
        results = pool.map(_run_block, tasks)
        if progress is not None:
            progress(total)
        return results
    results = []
    for task in tasks:
        results.append(_run_block(task))
        if progress is not None:
            progress(len(task.indices) * task.x.shape[0])
    return results


def _gather(plan: list, results: list, engine: str, comfort: bool, stationary: bool):
    """The blocks' (metrics, contacts, comfort, peaks) joined: realization batches along axis 1 within a
    design block, design blocks along axis 0; None for what was not computed."""
    blocks, contacts, comforts, peaks, k = [], [], [], [], 0
    if engine == "nonlinear":
        from workbench.compiled import Contacts  # numba: imported only where the compiled stepper runs
    for batches in plan:  # the realization batches of each design block, in order
        part = results[k:k + len(batches)]
        blocks.append(Metrics.concatenate([m for m, _, _, _ in part], axis=1))
        if engine == "nonlinear":
            contacts.append(Contacts.concatenate([c for _, c, _, _ in part], axis=1))
        if comfort:
            comforts.append(ComfortMetrics.concatenate([c for _, _, c, _ in part], axis=1))
        if not stationary:
            peaks.append(PeakMetrics.concatenate([p for _, _, _, p in part], axis=1))
        k += len(batches)
    return (Metrics.concatenate(blocks, axis=0), Contacts.concatenate(contacts, axis=0) if contacts else None,
            ComfortMetrics.concatenate(comforts, axis=0) if comforts else None,
            PeakMetrics.concatenate(peaks, axis=0) if peaks else None)


def simulate(designs: Design | Sequence[Design] | np.ndarray, *, road: Road | None = None,
             vehicle: Vehicle | Sequence[Vehicle] | None = None, seed: int = SEED,
             realizations: int | Sequence[int] = 1, initial: InitialState = INITIAL,
             controller: "Controller | Sequence[Controller] | None" = None) -> TimeResponse:
    """Time histories of designs over seeded road realizations, on the engine the vehicle needs:
    the linear Newmark recurrence (:func:`workbench.timedomain.simulate`) for the linear car, the
    Newmark-Newton stepper (:func:`workbench.nonlinear.simulate_nonlinear`) for a nonlinear one,
    whose :class:`TimeResponse` then carries its ``contacts``; a ``controller`` takes the stepper too, and the
    response's ``corner_force`` holds its forces. Arguments as those functions'."""
    vehicles = vehicle if isinstance(vehicle, Sequence) and not isinstance(vehicle, Vehicle) else [vehicle]
    if all(v is None or v.is_linear for v in vehicles) and len(vehicles) == 1 and controller is None:
        return simulate_linear(designs, road=road, vehicle=vehicle, seed=seed, realizations=realizations,
                               initial=initial)
    from workbench.nonlinear import simulate_nonlinear  # numba: imported only for the nonlinear car
    response, contacts = simulate_nonlinear(designs, road=road, vehicle=vehicle, seed=seed,
                                            realizations=realizations, initial=initial, controller=controller)
    return dataclasses.replace(response, contacts=contacts)


def warm_up() -> dict[str, float]:
    """Run every compiled kernel once on a small problem, so that numba compiles (or loads) them now:
    the linear car's recurrence, the nonlinear car's Newton kernel and the road's synthesis.
    Returns the seconds each took (a compile on the first use in an installation, then cached)."""
    import time
    out = {}
    road = Road(duration=10.0, f_min=0.2, df=0.1)
    nonlinear = Vehicle(damper_ratio=2.0, bump_gap=0.05, bump_stiffness=1e5, rebound_gap=0.05,
                        rebound_stiffness=1e5, tyre_contact="unilateral")
    for name, vehicle in (("linear car (compiled recurrence, road synthesis)", Vehicle()),
                          ("nonlinear car (Newton kernel)", nonlinear)):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NyquistWarning)
            evaluate(Design(), road=road, vehicle=vehicle, fidelity=TimeFidelity(realizations=2, seed=0))
        out[name] = time.perf_counter() - t0
    return out


def evaluate_profile(designs: Design | Sequence[Design] | np.ndarray, profile: RoadProfile, *, dt: float,
                     speed: float, vehicle: Vehicle | None = None, conventions: Conventions = Conventions(),
                     comfort: bool = True, source: str = "profile") -> Evaluation:
    """Objectives, RMS values and (``comfort``) ISO 2631-1 quantities of designs driven from rest
    over one given road profile (:func:`workbench.profiles.profile_inputs` of a measured profile, or a
    road event): one realization, the recurrence (linear car) or the nonlinear stepper.

    ``source`` names the profile in the results (``to_dict()['road']``).
    """
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    _check_type("conventions", conventions, Conventions)
    dt = require_positive("dt", dt)
    system = system_matrices(x, vehicle)
    check_time_step(system, dt)
    with serial_blas():
        if vehicle.is_linear:
            response, contacts = simulate_profile(system, profile, dt, initial="rest"), None
        else:
            from workbench.nonlinear import respond_nonlinear  # numba: imported only where it runs
            response, contacts = respond_nonlinear(system, vehicle, profile, dt)
        metrics = record_metrics(response, dt)
        iso = _comfort(response, dt, comfort) if comfort else None
    road = Road(speed=speed, dt=dt, duration=max(dt, (profile.time.size - 1) * dt))  # the record's grid
    info = {"profile": source, "speed": speed, "dt": dt, "duration": float(profile.time[-1]),
            "distance_m": float(profile.time[-1] * speed)}
    return Evaluation(designs=x, metrics=metrics, road=road, vehicle=vehicle, seed=0, realizations=(0,),
                      initial="rest", conventions=conventions,
                      engine="recurrence" if vehicle.is_linear else "nonlinear",
                      contacts=contacts, comfort=iso, profile=info, peaks=record_peaks(response))


def resolve_engine(engine: str, road: Road, initial: str, vehicle: Vehicle | None = None, *,
                   controlled: bool = False) -> str:
    """The engine :func:`evaluate` uses: 'periodic', 'recurrence', 'compiled' or 'nonlinear' (see its
    ``engine``, one of :data:`workbench.defaults.ENGINES`); every engine gives the ISO 2631-1 quantities.
    A controlled car runs in the 'nonlinear' stepper only."""
    if controlled:
        if engine not in ("auto", "nonlinear"):
            raise InputError("engine", engine, "'nonlinear' or 'auto' for a controlled suspension (the controller "
                             "runs in the Newton stepper)")
        return "nonlinear"
    if vehicle is not None and not vehicle.is_linear:
        if engine not in ("auto", "nonlinear"):
            raise InputError("engine", engine, "'nonlinear' or 'auto' for a vehicle with nonlinear elements")
        return "nonlinear"
    if engine == "auto":
        return "compiled"
    if engine == "periodic" and (reason := periodic_supported(road, initial)) is not None:
        raise InputError("engine", engine, f"'compiled', 'recurrence' or 'auto' here: {reason}")
    return engine


def _realization_batches(engine: str, R: int, n_designs: int, chunk: int) -> list[tuple[int, ...]]:
    """Realization indices of each block of one design block (depends on the inputs only)."""
    size = PERIODIC_REALIZATION_BLOCK if engine == "periodic" else max(1, chunk // n_designs)
    return [tuple(range(r0, min(R, r0 + size))) for r0 in range(0, R, size)]


@dataclass(frozen=True, eq=False)
class _Block:
    """One unit of work of :func:`evaluate`: designs × realization indices (picklable, for Dask)."""

    x: np.ndarray
    indices: tuple[int, ...]
    road: Road
    vehicle: "Vehicle | tuple[Vehicle, ...]"  # one, or one per design of x
    seed: int
    initial: str
    engine: str
    comfort: "RideBands | bool" = False  # the ride bands when the ISO 2631-1 quantities are asked for
    controllers: "tuple[Controller, ...] | None" = None  # one per design of x


def _comfort(response, dt: float, bands: "RideBands | bool" = True) -> ComfortMetrics:
    """The ISO 2631-1 quantities of records (seat z̈1, pitch z̈3, roll z̈4) and the ride bands (with the
    heave z̈2); periodic records (the linear car's, from its periodic state) weighted line by line."""
    bands = RideBands.of(bands)
    return ComfortMetrics.from_records(response.seat_acceleration, response.zddot[:, :, 2], response.zddot[:, :, 3],
                                       dt, periodic=response.period is not None, heave=response.zddot[:, :, 1],
                                       bands=bands)


def _peaks(response, b: _Block) -> PeakMetrics | None:
    """The records' largest values, for a road with events."""
    return None if b.road.stationary else record_peaks(response)


def _run_block(b: _Block) -> tuple[Metrics, "Contacts | None", ComfortMetrics | None, PeakMetrics | None]:
    """Compute one block (module-level, so that Dask can ship it)."""
    with serial_blas(), warnings.catch_warnings():  # the same bits here and on a Dask worker
        warnings.simplefilter("ignore", NyquistWarning)  # evaluate() said it once
        if b.engine == "periodic":
            metrics, iso = periodic_evaluation(b.x, b.road, b.vehicle, b.seed, b.indices, comfort=b.comfort)
            return metrics, None, iso, None
        if b.engine in ("nonlinear", "compiled"):  # numba: imported only when it runs
            if b.engine == "compiled":
                from workbench.compiled import compiled_evaluation as compiled
            else:
                from workbench.nonlinear import nonlinear_evaluation as compiled
            controlled = {} if b.controllers is None else {"controller": b.controllers}
            return compiled(b.x, road=b.road, vehicle=b.vehicle, seed=b.seed, realizations=list(b.indices),
                            initial=b.initial, comfort=b.comfort, **controlled)
        response = simulate_linear(b.x, road=b.road, vehicle=b.vehicle, seed=b.seed, realizations=list(b.indices),
                            initial=b.initial)
        return (record_metrics(response, b.road.dt), None,
                _comfort(response, b.road.dt, b.comfort) if b.comfort else None, _peaks(response, b))


def time_quantity(ev, F: np.ndarray, quantity: str, i: int) -> float:
    """The value of a constraint quantity (:data:`workbench.constraints.CONSTRAINT_QUANTITIES`) for design i
    of a time-domain evaluation: a mean over realizations, the worst wheel where there are four."""
    if quantity in OBJECTIVES:
        return float(F[i, OBJECTIVES.index(quantity)])
    if quantity in COMFORT_KEYS:
        return float(getattr(ev.comfort, quantity)[i].mean())
    if quantity == "peak_load_factor":
        return float(ev.metrics.peak_load_factor[i].max())
    if quantity == "contact_probability":
        return float(ev.contact_probability(DEFAULT_CONTACT_THRESHOLD)[i].max())
    return float(getattr(ev.contacts, quantity)[i].mean(axis=0).max())
