"""Payloads on the body, and the laden static equilibrium (docs/method.md "Payloads and the laden car").

A payload is a point mass rigidly fixed to the body, ``x`` m ahead of and ``y`` m left of the
unladen centre of gravity. It adds its mass to the body, moves the centre of gravity to
X = Σ mⱼxⱼ / (m_b + Σ mⱼ), Y = Σ mⱼyⱼ / (m_b + Σ mⱼ), re-measures every distance of the model
from there and raises the pitch and roll inertias by the parallel-axis terms of the payloads and
of the body's own shift: I_p' = I_p + m_b X² + Σ mⱼ (xⱼ − X)², I_r' = I_r + m_b Y² + Σ mⱼ (yⱼ − Y)².

The laden static position is found from the model's stiffness, not by a lever rule: the payloads'
weight on the body's heave, pitch and roll, K Δz + Σᵢ sᵢᵀ Sᵢ(sᵢ Δz) = ΔF, where K is the laden
car's stiffness matrix (seat, springs and tyres), sᵢ the corner's stroke row and Sᵢ the force of
its stops (the CasADi law of :func:`workbench.elements.element_laws` with k = c = 0). The stroke
is measured from the **unladen** static position, as the stops' gaps are: a stop is fixed to the
body, so a laden corner's extra compression uses up its bump gap and adds to its rebound gap.
Without stops in contact the equation is linear and one solve is exact; otherwise Newton's method
with the laws' exact tangents converges in a few iterations (they are piecewise smooth and
monotone). The static loads of the unladen car are the paper's Eqs. 30-33 (the body's weight,
the seat and wheels neglected); the laden ones add each corner's change of spring and stop force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

from workbench.elements import AXLE_STARTS, AXLE_WIDTH, CORNER_WIDTH, DAMPER_SCALE, element_laws
from workbench.errors import InputError, NumericalError, keyword_checked, require_positive

#: Largest payload (kg) and position (m) accepted: a passenger car's, with margin.
MAX_PAYLOAD_MASS = 3000.0
MAX_PAYLOAD_X, MAX_PAYLOAD_Y = 5.0, 2.5
#: The body's fields that a payload changes (the rest of the model is unchanged).
LADEN_FIELDS = ("body_mass", "pitch_inertia", "roll_inertia", "l_s", "l_f", "l_r", "b_s", "b_l", "b_r")
MAX_ITERATIONS = 50


@keyword_checked("payload")
@dataclass(frozen=True, slots=True)
class Payload:
    """A point mass fixed to the body: ``mass`` kg, ``x`` m ahead of and ``y`` m left of the unladen
    centre of gravity (negative: behind, right)."""

    mass: float
    x: float = 0.0
    y: float = 0.0

    def __post_init__(self) -> None:
        mass = require_positive("payload.mass", self.mass)
        if mass > MAX_PAYLOAD_MASS:
            raise InputError("payload.mass", self.mass, f"a mass > 0 and at most {MAX_PAYLOAD_MASS:g} kg")
        object.__setattr__(self, "mass", mass)
        for name, limit in (("x", MAX_PAYLOAD_X), ("y", MAX_PAYLOAD_Y)):
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise InputError(f"payload.{name}", value, f"a number of metres in [-{limit:g}, {limit:g}]") from None
            if isinstance(value, bool) or not math.isfinite(number) or abs(number) > limit:
                raise InputError(f"payload.{name}", value, f"a number of metres in [-{limit:g}, {limit:g}]")
            object.__setattr__(self, name, number)

    @classmethod
    def parse(cls, text: str) -> "Payload":
        """``MASS`` or ``MASS@X,Y`` (kg, m): the command line's ``--payload``."""
        words = "MASS or MASS@X,Y (kg; m ahead of and left of the unladen centre of gravity), e.g. 300@-0.6,0"
        mass, at, position = str(text).strip().partition("@")
        x, comma, y = position.partition(",")
        try:
            values = [float(mass)] if not at else [float(mass), float(x), float(y)]
        except ValueError:
            raise InputError("--payload", text, words) from None
        if at and not comma:
            raise InputError("--payload", text, words)
        return cls(*values)

    @classmethod
    def from_mapping(cls, table: Mapping, where: str = "payload") -> "Payload":
        """A payload from a study file's table ``{mass = 300, x = -0.6, y = 0.0}``."""
        if not isinstance(table, Mapping):
            raise InputError(where, table, "a table {mass = ..., x = ..., y = ...}")
        for key, value in table.items():
            if key not in ("mass", "x", "y"):
                raise InputError(f"{where}.{key}", "(unknown key)", "mass, x or y")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{where}.{key}", value, "a number (kg or m)")
        if "mass" not in table:
            raise InputError(f"{where}.mass", "(missing)", "a mass in kg")
        return cls(**table)

    def to_dict(self) -> dict[str, float]:
        return {"mass": self.mass, "x": self.x, "y": self.y}


def as_payloads(payloads: "Payload | Iterable[Payload | Mapping] | None") -> tuple[Payload, ...]:
    """A tuple of payloads from one, a sequence of them or of study-file tables."""
    if payloads is None:
        return ()
    if isinstance(payloads, Payload):
        return (payloads,)
    out = []
    for i, p in enumerate(payloads):
        out.append(p if isinstance(p, Payload) else Payload.from_mapping(p, where=f"payload[{i}]"))
    return tuple(out)


def centre_of_gravity(body_mass: float, payloads: tuple[Payload, ...]) -> tuple[float, float]:
    """The laden centre of gravity's x (ahead) and y (left) from the unladen one, m."""
    total = body_mass + sum(p.mass for p in payloads)
    return (sum(p.mass * p.x for p in payloads) / total, sum(p.mass * p.y for p in payloads) / total)


def laden_fields(fields: Mapping[str, float], payloads: tuple[Payload, ...]) -> dict[str, float]:
    """The values of :data:`LADEN_FIELDS` of the laden body (see the module docstring)."""
    m_b = fields["body_mass"]
    X, Y = centre_of_gravity(m_b, payloads)
    out = {
        "body_mass": m_b + sum(p.mass for p in payloads),
        "pitch_inertia": fields["pitch_inertia"] + m_b * X**2 + sum(p.mass * (p.x - X) ** 2 for p in payloads),
        "roll_inertia": fields["roll_inertia"] + m_b * Y**2 + sum(p.mass * (p.y - Y) ** 2 for p in payloads),
        "l_s": fields["l_s"] - X, "l_f": fields["l_f"] - X, "l_r": fields["l_r"] + X,
        "b_s": fields["b_s"] - Y, "b_l": fields["b_l"] - Y, "b_r": fields["b_r"] + Y,
    }
    for name, side in (("l_f", "ahead of the rear axle"), ("l_r", "behind the front axle"),
                       ("b_l", "right of the left wheels"), ("b_r", "left of the right wheels")):
        if not out[name] > 0.0:
            raise InputError("payload", [p.to_dict() for p in payloads],
                             f"payloads that keep the laden centre of gravity {side} (laden {name} = {out[name]:.3g} m)")
    return out


def payload_force(payloads: tuple[Payload, ...], body_mass: float, g: float) -> np.ndarray:
    """The payloads' weight as generalized forces on the 8 DOFs of the laden car, N (N m), shape (8,).

    A vertical force F at a body point ξ behind and η right of the laden centre of gravity does
    work on z2 + ξ z3 + η z4 (the model's attachment vectors): its generalized force is F (1, ξ, η).
    """
    X, Y = centre_of_gravity(body_mass, payloads)
    out = np.zeros(8)
    for p in payloads:
        weight = -p.mass * g  # downwards
        out[1:4] += weight * np.array([1.0, -(p.x - X), -(p.y - Y)])
    return out


@dataclass(frozen=True)
class Statics:
    """The laden static equilibrium of D designs; per corner FR, FL, RL, RR (shape (D, 4)).

    Attributes
    ----------
    corner_loads : N; the static load each corner's suspension carries (spring and stop), the
        static wheel load G_i of the laden car (F2's normalisation, the tyre's lift-off)
    deflection_change : m; each corner spring's laden minus unladen static compression
    stop_preload : N; the stops' static force on the corner (bump > 0, rebound < 0)
    static_stroke : m; the stroke f_d of the laden position from the unladen one (< 0 compression)
    stop_force : N; the stops' share of the element law at rest, in the law's sign (the dynamics
        about the laden position subtract it)
    stop_stiffness : N/m; the stops' tangent stiffness at rest (the linearised car about the laden position)
    static_sag : m; each corner spring's static compression from its free length, laden (the unladen
        load over the spring, Eqs. 30-33, plus ``deflection_change``)
    displacement : shape (D, 8); the DOFs' laden static position from the unladen one (m, rad)
    mass : kg; the sprung (body) mass with the payloads
    cg : (x, y), m; the laden centre of gravity from the unladen one (ahead, left)
    iterations : shape (D,); Newton iterations (1: linear, no stop in contact)
    """

    corner_loads: np.ndarray
    deflection_change: np.ndarray
    stop_preload: np.ndarray
    static_stroke: np.ndarray
    stop_force: np.ndarray
    stop_stiffness: np.ndarray
    static_sag: np.ndarray
    displacement: np.ndarray
    mass: float
    cg: tuple[float, float]
    iterations: np.ndarray

    def to_dict(self, index: int = 0) -> dict:
        """The ``static`` object of ``workbench modal --json`` for design ``index``."""
        return {"corner_loads": self.corner_loads[index].tolist(),
                "deflection_change": self.deflection_change[index].tolist(),
                "stop_preload": self.stop_preload[index].tolist(),
                "stop_stiffness": self.stop_stiffness[index].tolist(),
                "static_sag": self.static_sag[index].tolist(), "mass": self.mass, "cg": list(self.cg),
                "units": {"corner_loads": "N (FR, FL, RL, RR)", "deflection_change": "m (compression > 0)",
                          "stop_preload": "N (bump > 0, rebound < 0)", "stop_stiffness": "N/m",
                          "static_sag": "m (the spring's compression from free length)", "mass": "kg",
                          "cg": "m (ahead, left)"}}


def _stop_law(f: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stops' force (law's sign) and its tangent at strokes f (D, 4), with each corner's parameters q
    (D, 4, CORNER_WIDTH)."""
    D = f.shape[0]
    law = element_laws().suspension.map(4 * D)
    zeros = np.zeros((1, 4 * D))
    F, dF, _ = law(f.reshape(1, -1), zeros, zeros, zeros, q.reshape(4 * D, -1).T)
    return np.asarray(F).reshape(D, 4), np.asarray(dF).reshape(D, 4)


def static_equilibrium(K: np.ndarray, stroke: np.ndarray, springs: np.ndarray, unladen_loads: np.ndarray,
                       force: np.ndarray, q: np.ndarray, *, mass: float, cg: tuple[float, float],
                       corners: tuple[str, ...] = ("FR", "FL", "RL", "RR")) -> Statics:
    """Solve K Δz + Σᵢ sᵢᵀ Sᵢ(sᵢ Δz) = ΔF for D designs (see the module docstring).

    Parameters
    ----------
    K : ndarray, shape (D, 8, 8), the laden car's stiffness, N/m
    stroke : ndarray, shape (D, 4, 8), the stroke rows sᵢ
    springs : ndarray, shape (D, 4), the corner springs kᵢ, N/m
    unladen_loads : ndarray, shape (4,), the unladen static loads (Eqs. 30-33), N
    force : ndarray, shape (8,), the payloads' generalized weight ΔF (:func:`payload_force`)
    q : ndarray, shape (D, ELEMENT_WIDTH), the element parameters (``Vehicle.element_array()``)
    """
    D = K.shape[0]
    q = corner_element_parameters(q, np.zeros((D, 4)))  # each corner's, about the unladen rest position
    dz = np.linalg.solve(K, np.broadcast_to(force, (D, 8))[..., None])[..., 0]
    has_stops = bool(np.any(np.isfinite(q[:, :, 3]) | np.isfinite(q[:, :, 6])))
    iterations = np.ones(D, dtype=int)
    scale = max(1.0, float(np.abs(force).max()))
    if has_stops:
        # Each design iterates until its own residual is small, then stops: its numbers do not depend on
        # the other designs of the batch (a batch's design once took Newton steps until the worst converged,
        # which moved its last bits: a study's designs then differed serial and on Dask, chunked otherwise).
        active = np.ones(D, dtype=bool)
        for it in range(MAX_ITERATIONS):
            s_a, z_a = stroke[active], dz[active]
            S, dS = _stop_law(np.einsum("dij,dj->di", s_a, z_a), q[active])
            residual = np.einsum("djk,dk->dj", K[active], z_a) + np.einsum("dij,di->dj", s_a, S) - force
            done = np.abs(residual).max(axis=1) <= 1e-12 * scale
            rows = np.flatnonzero(active)
            active[rows[done]] = False
            if not active.any():
                break
            keep = ~done
            s_a = stroke[active]
            J = K[active] + np.einsum("di,dij,dik->djk", dS[keep], s_a, s_a)
            dz[active] = dz[active] - np.linalg.solve(J, residual[keep][..., None])[..., 0]
            iterations[active] = it + 2
        else:
            raise NumericalError(f"the laden static equilibrium did not converge in {MAX_ITERATIONS} Newton "
                                 f"iterations (residual {np.abs(residual).max():.3g} N)")
    f = np.einsum("dij,dj->di", stroke, dz)
    S, dS = _stop_law(f, q) if has_stops else (np.zeros_like(f), np.zeros_like(f))
    loads = unladen_loads[None, :] - springs * f - S  # compression positive: the element pushes the body up
    if np.any(loads <= 0.0):
        d, i = np.argwhere(loads <= 0.0)[0]
        error = InputError("payload", f"a static load of {loads[d, i]:.4g} N at the {corners[i]} corner",
                           "payloads that leave every corner loaded at rest (the wheel would lift off)")
        error.design_index = int(d)
        raise error
    sag = unladen_loads[None, :] / springs - f
    return Statics(loads, 0.0 - f, 0.0 - S, f, S, dS, sag, dz, mass, cg, iterations)  # 0.0 - x: no -0.0 printed


#: A corner spring's plausible static sag, m: a corner ride frequency √(g/δ)/2π from 2.9 Hz (a race car's
#: stiffest) to 0.79 Hz (below a soft limousine's 0.9-1 Hz; Gillespie, Fundamentals of Vehicle Dynamics,
#: 1992, ch. 5: passenger cars 1-1.5 Hz).
SAG_RANGE = (0.03, 0.40)


def rest_notes(statics: Statics, labels, corners: tuple[str, ...] = ("FR", "FL", "RL", "RR"), *,
               sag: bool = True) -> list[str]:
    """One line for each design (``labels``, one per row of ``statics``) that rests on a stop or sags outside
    :data:`SAG_RANGE` at rest: every figure of such a design is about its stops or an implausible spring."""
    notes = []
    for label, preload, deflection in zip(labels, statics.stop_preload, statics.static_sag):
        for kind, on in (("bump", preload > 0), ("rebound", preload < 0)):
            if on.any():
                where = ", ".join(f"{c} (preload {abs(p):.4g} N)" for c, p, o in zip(corners, preload, on) if o)
                notes.append(f"{label} rests on its {kind} stop at {where}: at rest the stop carries load, so "
                             "every figure of it is about the stop, not the spring (a payload, or a gap too small)")
        lo, hi = SAG_RANGE
        out = [(c, d) for c, d in zip(corners, deflection) if not lo <= d <= hi]
        if sag and out:
            where = ", ".join(f"{c} {1e3 * d:.0f} mm" for c, d in out)
            notes.append(f"{label}'s static sag is {where}, outside {1e3 * lo:.0f} to {1e3 * hi:.0f} mm (a corner "
                         f"ride frequency from {_frequency(lo):.2g} down to {_frequency(hi):.2g} Hz): check the "
                         "springs and the payload")
    return notes


def _frequency(sag: float, g: float = 9.807) -> float:
    return math.sqrt(g / sag) / (2 * math.pi)


def corner_element_parameters(q: np.ndarray, static_stroke: np.ndarray) -> np.ndarray:
    """Each corner's element parameters about the laden position, shape (D, 4, CORNER_WIDTH) from q
    (D, ELEMENT_WIDTH), :meth:`Vehicle.element_array`: the formula's eight, then its axle's curves (the front
    corners FR, FL the front's, RL, RR the rear's).

    The stroke about the laden position is f = f_total − f_s: the bump gap becomes g_b + f_s and the
    rebound gap g_r − f_s (an absent stop's infinite gap stays infinite); a gap below zero is a stop
    in contact at rest.
    """
    q = np.asarray(q, dtype=float)
    front, rear = AXLE_STARTS
    out = np.empty((q.shape[0], 4, CORNER_WIDTH))
    out[:, :, :8] = q[:, None, :8]
    out[:, :2, DAMPER_SCALE:] = q[:, None, front:front + AXLE_WIDTH]
    out[:, 2:, DAMPER_SCALE:] = q[:, None, rear:rear + AXLE_WIDTH]
    out[:, :, 3] = out[:, :, 3] + static_stroke
    out[:, :, 6] = out[:, :, 6] - static_stroke
    return out
