"""The numbers a ride engineer reads first, for one design (computed, not drawn): its modes and static
position with Olley's flat-ride figures (:func:`modal_report`), and on one road (:func:`ride_figures`,
a :class:`RideFigures`) Olley's flat-ride figures and
the wheel hop (:func:`workbench.modal.flat_ride`), the primary- and secondary-ride bands
(:mod:`workbench.ride`) and the contact-force probability, from the frequency-domain estimate (cheap
and noise-free; the equivalent-linear car for a nonlinear vehicle).

A road with events, or whose velocity is a finite difference, has its random, analytic part used:
the frequency domain has no discrete obstacle.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from workbench.comfort import absorbed_power_verdict
from workbench.frequency import frequency_evaluate
from workbench.modal import FlatRide, ModalResult, flat_ride, modal_analysis
from workbench.objectives import DEFAULT_CONTACT_THRESHOLD
from workbench.ride import RideMetrics
from workbench.road import Road
from workbench.vehicle import CORNERS, Design, Vehicle


@dataclasses.dataclass(frozen=True)
class RideFigures:
    """One design's ride figures on one road (:func:`ride_figures`).

    Attributes
    ----------
    flat_ride : FlatRide
        Olley's flat-ride figures and the wheel hop at the road's speed.
    ride : RideMetrics
        The primary- and secondary-ride band RMS values (frequency domain, one design).
    contact_threshold : float
        C of P(contact force <= C × static load).
    contact_probability : ndarray, shape (4,)
        That probability per wheel (FR, FL, RL, RR), Gaussian (frequency domain).
    road : str
        The road in words (its random, analytic part).
    absorbed_power : float
        The seat's vertical absorbed power, W (frequency domain; :data:`workbench.comfort.ABSORBED_POWER_FILTER`).
    """

    flat_ride: FlatRide
    ride: RideMetrics
    contact_threshold: float
    contact_probability: np.ndarray
    road: str
    absorbed_power: float

    def to_frame(self):
        """The ride bands' RMS values (index band; a column per signal; m/s², pitch and roll rad/s²)."""
        import pandas as pd
        record = self.ride.to_dict(0)
        bands = ("primary", "secondary", "total")
        frame = pd.DataFrame({s: [record[b][s]["mean"] for b in bands] for s in record["units"]},
                             index=pd.Index([f"{b} {record[b]['band_hz'][0]:g}-{record[b]['band_hz'][1]:g} Hz"
                                             for b in bands], name="band"))
        frame.attrs = {"units": dict(record["units"]), "caption": f"Ride bands on {self.road} (frequency domain)"}
        return frame

    def _repr_html_(self) -> str:
        from workbench.results import frame_html
        flat = self.flat_ride.to_dict()
        contact = ", ".join(f"{w} {p:.2%}" for w, p in zip(CORNERS, self.contact_probability))
        frame = self.to_frame()
        return (frame_html(frame, frame.attrs["caption"])
                + f"<p>Ride frequencies: front {flat['ride_frequency_front_hz']:.3g} Hz, rear "
                f"{flat['ride_frequency_rear_hz']:.3g} Hz; P(contact force <= {self.contact_threshold:g} G): "
                f"{contact}</p>")

    def to_dict(self) -> dict:
        """``{"flat_ride", "ride", "contact_probability", "road", "absorbed_power"}``, as ``summary.json`` keeps them."""
        return {"flat_ride": self.flat_ride.to_dict(), "ride": self.ride.to_dict(0),
                "contact_probability": {"threshold": self.contact_threshold, "method": "Gaussian (frequency domain)",
                                        "mean": dict(zip(CORNERS, self.contact_probability.tolist()))},
                "road": self.road, "absorbed_power": {"value": self.absorbed_power, "unit": "W",
                                                      "verdict": absorbed_power_verdict(self.absorbed_power)}}


def ride_figures(design: Design, vehicle: Vehicle, road: Road, *,
                 contact_threshold: float = DEFAULT_CONTACT_THRESHOLD) -> RideFigures:
    """The flat-ride figures, ride bands and contact probability of one design on ``road``'s random part."""
    random_part = dataclasses.replace(road, events=(), random=True, velocity="analytic")
    fe = frequency_evaluate(design, road=random_part, vehicle=vehicle)
    probability = fe.contact_probability(contact_threshold)[0]
    probability.setflags(write=False)
    return RideFigures(flat_ride(design, vehicle, speed=road.speed), fe.ride, contact_threshold, probability,
                       random_part.label, float(fe.comfort.absorbed_power[0, 0]))


@dataclasses.dataclass(frozen=True)
class ModalReport:
    """One design's modes and static position (:class:`~workbench.modal.ModalResult`) with its flat-ride
    figures at one speed (:class:`~workbench.modal.FlatRide`)."""

    modes: ModalResult
    flat_ride: FlatRide

    def to_dict(self) -> dict:
        """The modes' JSON object with the flat-ride figures under ``flat_ride``."""
        return {**self.modes.to_dict(), "flat_ride": self.flat_ride.to_dict()}

    def to_frame(self):
        """The modes' frame (:meth:`workbench.modal.ModalResult.to_frame`)."""
        return self.modes.to_frame()

    def _repr_html_(self) -> str:
        flat = self.flat_ride.to_dict()
        return self.modes._repr_html_() + (f"<p>Ride frequencies: front {flat['ride_frequency_front_hz']:.3g} Hz, "
                                           f"rear {flat['ride_frequency_rear_hz']:.3g} Hz</p>")

    def plot(self, fig=None):
        return self.modes.plot(fig=fig)


def modal_report(design: Design, vehicle: Vehicle, *, speed: float) -> ModalReport:
    """The modal analysis of ``design`` on ``vehicle`` and its flat-ride figures at ``speed`` (m/s)."""
    return ModalReport(modal_analysis(design, vehicle), flat_ride(design, vehicle, speed=speed))
