"""What-if analyses for interactive design: everything the notebook widgets compute.

Each function answers one question in a fraction of a second from the frequency domain (the
Newmark-consistent PSD estimate of :mod:`workbench.frequency`), so that sliders can call it on
every change; :func:`time_check` runs the full time-domain evaluation behind a button.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from workbench.comfort import WK_BAND_CENTRES, WK_TABLE, band_rms_from_psd, comfort_reaction
from workbench.defaults import REALIZATIONS, SEED, WHATIF_REALIZATIONS
from workbench.errors import InputError, one_of
from workbench.evaluation import Evaluation, evaluate
from workbench.frequency import frequency_evaluate
from workbench.road import ROAD_CLASSES, Road
from workbench.transfer import alias_frequency
from workbench.objectives import OBJECTIVE_UNITS
from workbench.results import frame_html
from workbench.vehicle import DESIGN_NAMES, DESIGN_UNITS, Design, Vehicle
from workbench.settings import Execution, TimeFidelity


@dataclass(frozen=True)
class WhatIf:
    """Frequency-domain answer for one design on one road.

    Attributes
    ----------
    objectives : dict
        F1 (m/s²), F2, F3 and F3_smooth (mm).
    comfort : str
        ISO 2631-1 reaction to F1.
    f : ndarray, shape (F,), Hz;  seat_psd : ndarray, shape (F,), (m/s²)²/Hz
    band_centre : ndarray, shape (30,), Hz;  band_rms, weighted_band_rms : ndarray, shape (30,), m/s²
    rms_stroke, peak_stroke : ndarray, shape (4,), mm (FR, FL, RL, RR)
    rms_load_factor : ndarray, shape (4,)
    """

    design: Design
    road: Road
    objectives: dict
    comfort: str
    f: np.ndarray
    seat_psd: np.ndarray
    band_centre: np.ndarray
    band_rms: np.ndarray
    weighted_band_rms: np.ndarray
    rms_stroke: np.ndarray
    peak_stroke: np.ndarray
    rms_load_factor: np.ndarray

    def to_dict(self) -> dict:
        return {"design": self.design.to_dict(), "road": self.road.to_dict(), "objectives": self.objectives,
                "comfort": self.comfort, "rms_stroke_mm": self.rms_stroke.tolist(),
                "peak_stroke_mm": self.peak_stroke.tolist(), "rms_load_factor": self.rms_load_factor.tolist()}


def what_if(design: Design, *, road_class: str = "C", speed: float = 20.0, vehicle: Vehicle | None = None,
            base_road: Road | None = None) -> WhatIf:
    """Objectives, seat-acceleration PSD and band analysis of ``design`` on a class and speed
    (the paper's spatial band at that speed, :meth:`Road.at_speed`)."""
    return seat_spectrum(design, road=Road.at_speed(road_class, speed, base=base_road), vehicle=vehicle)


def seat_spectrum(design: Design, *, road: Road | None = None, vehicle: Vehicle | None = None) -> WhatIf:
    """Objectives, seat-acceleration PSD and band analysis of ``design`` on ``road`` (default the paper's)."""
    road = road or Road()
    fe = frequency_evaluate(design, road=road, vehicle=vehicle, outputs="all")
    # Bands by alias frequency, as F1 counts them: the sampled record shows harmonics above the
    # Nyquist frequency at their alias.
    bands = band_rms_from_psd(alias_frequency(fe.f, road.dt), fe.seat_acceleration_psd[0], road.df)
    obj = {"F1": float(fe.F1[0]), "F2": float(fe.F2[0]), "F3": float(fe.F3[0]), "F3_smooth": float(fe.F3_smooth[0])}
    return WhatIf(design, road, obj, comfort_reaction(obj["F1"]), fe.f, fe.seat_acceleration_psd[0],
                  WK_BAND_CENTRES.copy(), bands, WK_TABLE * bands, 1000.0 * fe.rms_stroke[0], fe.peak_stroke[0],
                  fe.rms_load_factor[0])


@dataclass(frozen=True)
class BesideReference:
    """A design beside x_R in the frequency domain.

    Attributes
    ----------
    transfer : TransferFunctions; x_R (design 0) and the design (1), the continuous model, on
        ``TRANSMISSIBILITY_LINES`` (Hz)
    reference, design : WhatIf; their seat spectra and objectives on the road
    """

    transfer: object  # a workbench.transfer.TransferFunctions
    reference: WhatIf
    design: WhatIf


#: The lines (Hz) of :func:`beside_reference`'s transmissibility: 600, log-spaced over 0.1-50 Hz.
TRANSMISSIBILITY_LINES = np.geomspace(0.1, 50.0, 600)


def beside_reference(design: Design, *, road: Road | None = None, vehicle: Vehicle | None = None) -> BesideReference:
    """The transmissibility (continuous model) and the seat spectrum of ``design`` and of x_R."""
    from workbench.transfer import transfer_functions
    reference = Design.reference()
    tf = transfer_functions([reference, design], TRANSMISSIBILITY_LINES, vehicle=vehicle, discretisation="exact")
    return BesideReference(tf, seat_spectrum(reference, road=road, vehicle=vehicle),
                           seat_spectrum(design, road=road, vehicle=vehicle))


_OBJECTIVE_COLUMNS = ("F1", "F2", "F3")


def _frozen(array) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class RoadSweep:
    """A design's objectives over road class × speed (:func:`sweep_road`; frequency domain).

    Attributes
    ----------
    design : Design
    classes : tuple of str;  speeds : ndarray, shape (S,), m/s
    objectives : ndarray, shape (C, S, 3): F1 (m/s²), F2, F3 (mm)
    """

    design: Design
    classes: tuple
    speeds: np.ndarray
    objectives: np.ndarray

    def to_frame(self):
        """DataFrame indexed by (class, speed_m_s), a column per objective; ``attrs['units']``."""
        import pandas as pd
        index = pd.MultiIndex.from_product([list(self.classes), self.speeds.tolist()], names=["class", "speed_m_s"])
        frame = pd.DataFrame(self.objectives.reshape(-1, 3), index=index, columns=list(_OBJECTIVE_COLUMNS))
        frame.attrs = {"units": dict(OBJECTIVE_UNITS), "caption": "Road class × speed, frequency domain"}
        return frame

    def to_dict(self) -> dict:
        return {"design": self.design.to_dict(), "classes": list(self.classes), "speeds_m_s": self.speeds.tolist(),
                "objectives": {k: self.objectives[..., j].tolist() for j, k in enumerate(_OBJECTIVE_COLUMNS)},
                "method": "frequency", "units": dict(OBJECTIVE_UNITS)}

    def plot(self, fig=None):
        """Each objective against speed, a line per class (:func:`workbench.plotting.road_sweep_figure`)."""
        from workbench import plotting
        return plotting.road_sweep_figure(self.objectives, self.classes, self.speeds, fig=fig)

    def _repr_html_(self) -> str:
        frame = self.to_frame()
        return frame_html(frame, frame.attrs["caption"])


@dataclass(frozen=True)
class ParameterSweep:
    """A design's objectives with one design variable swept (:func:`sweep_parameter`).

    Attributes
    ----------
    design : Design;  parameter : str
    values : ndarray, shape (n,), in the parameter's unit
    objectives : ndarray, shape (n, 3): F1 (m/s²), F2, F3 (mm)
    method : {'frequency', 'time'};  realizations, seed : int or None (time: the means' fidelity)
    """

    design: Design
    parameter: str
    values: np.ndarray
    objectives: np.ndarray
    method: str
    realizations: int | None = None
    seed: int | None = None

    @property
    def unit(self) -> str:
        return DESIGN_UNITS[DESIGN_NAMES.index(self.parameter)]

    def to_frame(self):
        """DataFrame indexed by the parameter's values, a column per objective; ``attrs['units']``."""
        import pandas as pd
        frame = pd.DataFrame(self.objectives, index=pd.Index(self.values, name=self.parameter),
                             columns=list(_OBJECTIVE_COLUMNS))
        frame.attrs = {"units": {self.parameter: self.unit, **OBJECTIVE_UNITS},
                       "caption": f"{self.parameter} swept, {self.method} domain"}
        return frame

    def to_dict(self) -> dict:
        """``workbench sweep --json``'s parameter, values, method, fidelity and objectives."""
        out = {"parameter": self.parameter, "values": self.values.tolist(), "method": self.method,
               "design": self.design.to_dict()}
        if self.method == "time":
            out.update(realizations=self.realizations, seed=self.seed)
        out["objectives"] = {k: self.objectives[:, j].tolist() for j, k in enumerate(_OBJECTIVE_COLUMNS)}
        out["units"] = {self.parameter: self.unit, **OBJECTIVE_UNITS}
        return out

    def plot(self, fig=None, *, road: Road | None = None):
        """The objectives against the parameter (:func:`workbench.plotting.parameter_sweep_figure`)."""
        from workbench import plotting
        return plotting.parameter_sweep_figure(self.parameter, self.values, self.objectives, self.unit,
                                               getattr(self.design, self.parameter), road, fig=fig)

    def _repr_html_(self) -> str:
        frame = self.to_frame()
        return frame_html(frame, frame.attrs["caption"], 5)


def sweep_road(design: Design, *, classes: Sequence[str] = tuple(ROAD_CLASSES), speeds: Sequence[float] = (
        10.0, 15.0, 20.0, 25.0, 30.0, 35.0), vehicle: Vehicle | None = None) -> RoadSweep:
    """Objectives over road class × speed (:class:`RoadSweep`, ``objectives`` of shape (n_classes,
    n_speeds, 3)), frequency domain."""
    out = np.empty((len(classes), len(speeds), 3))
    for j, v in enumerate(speeds):
        for i, c in enumerate(classes):
            road = Road.at_speed(c, v)
            out[i, j] = frequency_evaluate(design, road=road, vehicle=vehicle, outputs="objectives").objectives()[0]
    return RoadSweep(design, tuple(classes), _frozen(speeds), _frozen(out))


def sweep_parameter(design: Design, name: str, values: Sequence[float], *, road: Road | None = None,
                    vehicle: Vehicle | None = None, method: str = "frequency", realizations: int = WHATIF_REALIZATIONS,
                    seed: int = SEED, execution: Execution | None = None) -> ParameterSweep:
    """Objectives with one design variable swept (the others fixed; :class:`ParameterSweep`, ``objectives``
    of shape (n, 3)), in one batch: the frequency-domain estimate, or (``method='time'``) the time-domain
    means over ``realizations`` with common random numbers (every value on the same roads); ``execution``: the
    time domain's pool and progress (:class:`~workbench.settings.Execution`)."""
    if name not in DESIGN_NAMES:
        raise InputError("parameter", name, one_of(DESIGN_NAMES, name))
    if method not in ("frequency", "time"):
        raise InputError("method", method, "'frequency' or 'time'")
    values = np.asarray(values, dtype=float)
    X = np.tile(design.to_array(), (values.size, 1))
    X[:, DESIGN_NAMES.index(name)] = values
    if method == "time":
        fidelity = TimeFidelity(realizations=realizations, seed=seed)
        F = evaluate(X, road=road, vehicle=vehicle, fidelity=fidelity, execution=execution or Execution()).objectives()
        return ParameterSweep(design, name, _frozen(values), _frozen(F), method, fidelity.realizations, fidelity.seed)
    F = frequency_evaluate(X, road=road, vehicle=vehicle, outputs="objectives").objectives()
    return ParameterSweep(design, name, _frozen(values), _frozen(F), method)


def time_check(design: Design | Sequence[Design], *, road: Road | None = None, vehicle: Vehicle | None = None,
               realizations: int = REALIZATIONS, seed: int = SEED, progress: bool = True,
               callback: Callable[[int], None] | None = None) -> Evaluation:
    """The full time-domain evaluation of ``design`` (R realizations; several designs on the same roads, common
    random numbers, as x_R beside the sliders' design), with a tqdm progress bar; ``callback`` is told the
    design-realizations finished, chunk by chunk."""
    from tqdm.auto import tqdm
    designs = 1 if isinstance(design, Design) else len(design)
    bar = tqdm(total=realizations * designs, desc="time domain",
               unit="realization" if designs == 1 else "design-realization", disable=not progress)

    def step(n: int) -> None:
        bar.update(n)
        if callback is not None:
            callback(n)
    try:
        return evaluate(design, road=road, vehicle=vehicle, fidelity=TimeFidelity(realizations=realizations, seed=seed),
                        execution=Execution(chunk=10, progress=step))
    finally:
        bar.close()
