"""Modal analysis of the 8-DOF model: natural frequencies and mass-normalised mode shapes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from workbench.errors import InputError, NumericalError, require_positive
from workbench.statics import Statics
from workbench.model import laden_statics, system_matrices
from workbench.vehicle import DOF_NAMES, VEHICLE_FIELDS, Design, Vehicle, as_design_array


@dataclass(frozen=True)
class ModalResult:
    """Undamped modes of one design about its static equilibrium.

    Attributes
    ----------
    natural_frequencies : ndarray, shape (8,), Hz, ascending
    mode_shapes : ndarray, shape (8, 8)
        ``mode_shapes[j]`` is mode j over z1..z8, mass-normalised (Φᵀ M Φ = I), signed so that
        its largest-magnitude entry is positive.
    damping_ratios : ndarray, shape (8,)
        Modal damping ratio ζ_j = φ_jᵀ C φ_j / (2 ω_j) of each undamped mode (the diagonal of
        the modal damping matrix; C is not proportional, so this is the classical
        approximation).
    static : Statics
        The static equilibrium the modes are about (:func:`workbench.model.laden_statics`): the
        corner loads, and with a payload the laden deflections and stop preloads.
    """

    natural_frequencies: np.ndarray
    mode_shapes: np.ndarray
    damping_ratios: np.ndarray
    static: Statics | None = None

    def to_dict(self) -> dict:
        return {
            "natural_frequencies_hz": self.natural_frequencies.tolist(),
            "mode_shapes": self.mode_shapes.tolist(),
            "damping_ratios": self.damping_ratios.tolist(),
            "dofs": list(DOF_NAMES),
            **({} if self.static is None else {"static": self.static.to_dict()}),
        }

    def to_frame(self):
        """DataFrame of the modes (index ``mode`` 1-8): natural frequency (Hz), damping ratio and the
        mass-normalised shape over the DOFs z1..z8."""
        import pandas as pd
        frame = pd.DataFrame({"frequency_hz": self.natural_frequencies, "damping_ratio": self.damping_ratios,
                              **{dof: self.mode_shapes[:, j] for j, dof in enumerate(DOF_NAMES)}},  # row k: mode k
                             index=pd.Index(range(1, len(self.natural_frequencies) + 1), name="mode"))
        frame.attrs = {"units": {"frequency_hz": "Hz", "damping_ratio": "1",
                                 **{dof: "mass-normalised" for dof in DOF_NAMES}},
                       "caption": "Natural frequencies, damping ratios and mode shapes"}
        return frame

    def _repr_html_(self) -> str:
        from workbench.results import frame_html
        frame = self.to_frame()
        return frame_html(frame, frame.attrs["caption"])

    def plot(self, fig=None):
        """Each mode shape's bars over the DOFs (:func:`workbench.plotting.mode_shape_figure`)."""
        from workbench import plotting
        return plotting.mode_shape_figure(self, fig=fig)


def _one_design(design) -> Design:
    """The one design of a modal analysis: a batch of several is refused, never cut to its first."""
    if design is None:
        return Design()
    x = as_design_array(design)
    if x.shape[0] != 1:
        raise InputError("design", f"{x.shape[0]} designs", "one design (the modal analysis takes one; call it "
                         "for each design)")
    return Design.from_array(x[0])


def modal_analysis(design: Design | None = None, vehicle: Vehicle | None = None) -> ModalResult:
    """Solve K φ = ω² M φ for one design (default x_R) with the matrices of the CasADi model, about the
    static equilibrium: with a payload the laden car's, its stops in contact at rest with their
    tangent stiffness."""
    design, vehicle = _one_design(design), vehicle or Vehicle()
    system = system_matrices(design, vehicle)
    static = laden_statics(design, vehicle)
    M, C = system.M[0], system.C[0]
    K = system.K[0] + np.einsum("i,ij,ik->jk", static.stop_stiffness[0], system.stroke[0], system.stroke[0])
    omega2, phi = scipy.linalg.eigh(K, M)  # eigh normalises Φᵀ M Φ = I
    if np.any(omega2 <= 0) or not np.all(np.isfinite(omega2)):
        raise NumericalError(f"stiffness matrix is not positive definite for design {system.designs[0].tolist()}")
    shapes = phi.T.copy()
    peak = np.argmax(np.abs(shapes), axis=1)
    shapes *= np.sign(shapes[np.arange(8), peak])[:, None]
    omega = np.sqrt(omega2)
    zeta = np.einsum("ji,ik,jk->j", shapes, C, shapes) / (2.0 * omega)
    return ModalResult(omega / (2.0 * np.pi), shapes, zeta, static)



#: Olley's flat-ride guidelines as summarised by Gillespie (*Fundamentals of Vehicle Dynamics*, SAE
#: 1992, ch. 5) and revisited by Crolla and King (*Olley's flat ride revisited*, 1999): the front ride
#: frequency below the rear's; pitch and bounce frequencies close (ratio at most 1.2); neither above
#: 1.3 Hz. A passenger car's body frequencies lie at about 1-1.5 Hz.
PITCH_BOUNCE_RATIO_MAX = 1.2
BODY_FREQUENCY_MAX_HZ = 1.3


@dataclass(frozen=True)
class FlatRide:
    """What a ride engineer reads first from a car's modes (one design; frequencies in Hz).

    Attributes
    ----------
    ride_frequency_front, ride_frequency_rear : each axle's ride frequency, (1/2π) sqrt(2 k_ride / m_axle),
        k_ride = k k_t / (k + k_t) the corner rate in series with the tyre and m_axle the sprung mass
        (body and seat with driver, by the lever rule at their positions) the axle carries
    ratio : rear over front ride frequency
    bounce_frequency, pitch_frequency : the body modes with the largest share of their kinetic energy in
        heave (z2) and in pitch (z3); ``pitch_bounce_ratio`` the larger over the smaller
    wheel_hop : per corner FR, FL, RL, RR, (1/2π) sqrt((k + k_t) / m_u), and ``wheel_hop_modal`` the full
        model's wheel modes (the mode with most of its kinetic energy in each wheel)
    lag_s : the wheelbase time lag L / v at ``speed`` (m/s), s; ``cancel_hz`` and ``add_hz`` the first
        frequencies at which the front and rear inputs cancel (1/(2τ)) and add (1/τ) in heave
    verdicts : list of {criterion, value, range, source, verdict}
    """

    ride_frequency_front: float
    ride_frequency_rear: float
    ratio: float
    bounce_frequency: float
    pitch_frequency: float
    pitch_bounce_ratio: float
    wheel_hop: tuple[float, float, float, float]
    wheel_hop_modal: tuple[float, float, float, float]
    speed: float
    lag_s: float
    cancel_hz: float
    add_hz: float
    verdicts: tuple

    def to_dict(self) -> dict:
        corners = ("FR", "FL", "RL", "RR")
        return {"ride_frequency_front_hz": self.ride_frequency_front, "ride_frequency_rear_hz": self.ride_frequency_rear,
                "rear_front_ratio": self.ratio, "bounce_frequency_hz": self.bounce_frequency,
                "pitch_frequency_hz": self.pitch_frequency, "pitch_bounce_ratio": self.pitch_bounce_ratio,
                "wheel_hop_hz": dict(zip(corners, self.wheel_hop)),
                "wheel_hop_modal_hz": dict(zip(corners, self.wheel_hop_modal)),
                "wheelbase_filter": {"speed_m_per_s": self.speed, "lag_s": self.lag_s,
                                     "first_cancel_hz": self.cancel_hz, "first_add_hz": self.add_hz},
                "verdicts": list(self.verdicts)}


def flat_ride(design: Design | None = None, vehicle: Vehicle | None = None, *, speed: float = 20.0) -> FlatRide:
    """Olley's flat-ride figures, the wheel hop and the wheelbase filter of one design (:class:`FlatRide`)."""
    design, vehicle = _one_design(design), vehicle or Vehicle()
    speed = require_positive("speed", speed)
    p = dict(zip(VEHICLE_FIELDS, vehicle.to_array()))  # the laden body's figures when there is a payload
    L = p["l_f"] + p["l_r"]
    kt = p["tyre_stiffness"]
    m_front = p["body_mass"] * p["l_r"] / L + p["seat_mass"] * (p["l_r"] + p["l_s"]) / L
    m_rear = p["body_mass"] + p["seat_mass"] - m_front
    ride = [np.sqrt(2 * k * kt / (k + kt) / m) / (2 * np.pi) for k, m in ((design.k_front, m_front),
                                                                        (design.k_rear, m_rear))]
    masses = (p["wheel_mass_front"],) * 2 + (p["wheel_mass_rear"],) * 2
    springs = (design.k_front,) * 2 + (design.k_rear,) * 2
    hop = tuple(float(np.sqrt((k + kt) / m) / (2 * np.pi)) for k, m in zip(springs, masses))
    modes = modal_analysis(design, vehicle)
    M = np.diag(system_matrices(design, vehicle).M[0])
    energy = modes.mode_shapes**2 * M  # each mode's kinetic-energy share per DOF (Φᵀ M Φ = I: rows sum to 1)
    bounce = float(modes.natural_frequencies[np.argmax(energy[:, 1])])
    pitch = float(modes.natural_frequencies[np.argmax(energy[:, 2])])
    hop_modal = tuple(float(modes.natural_frequencies[np.argmax(energy[:, 4 + i])]) for i in range(4))
    lag = L / speed
    ratio = ride[1] / ride[0]
    pb = max(bounce, pitch) / min(bounce, pitch)
    source = "Olley, in Gillespie, Fundamentals of Vehicle Dynamics (1992) ch. 5; Crolla and King (1999)"
    verdicts = (
        {"criterion": "rear ride frequency above the front's", "value": ratio, "range": "> 1", "source": source,
         "verdict": "met" if ratio > 1 else "not met: the front runs higher, the body pitches on a bump"},
        {"criterion": "pitch and bounce frequencies close", "value": pb, "range": f"<= {PITCH_BOUNCE_RATIO_MAX}",
         "source": source, "verdict": "met" if pb <= PITCH_BOUNCE_RATIO_MAX else "not met"},
        {"criterion": "bounce and pitch frequencies low", "value": max(bounce, pitch),
         "range": f"<= {BODY_FREQUENCY_MAX_HZ} Hz", "source": source,
         "verdict": "met" if max(bounce, pitch) <= BODY_FREQUENCY_MAX_HZ else "not met"},
    )
    return FlatRide(float(ride[0]), float(ride[1]), float(ratio), bounce, pitch, float(pb), hop, hop_modal, speed,
                    lag, 1 / (2 * lag), 1 / lag, verdicts)
