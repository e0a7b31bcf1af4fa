"""Vehicle parameters and the six-variable suspension design: :class:`Vehicle` (masses, inertias,
geometry, tyres, the nonlinear elements and the payload), :class:`Design` (the seat's and the axles'
springs and dampers), :class:`DesignBounds` (the search box) and batches of them.

Degrees of freedom, in order: ``z1`` seat, ``z2`` body heave, ``z3`` pitch, ``z4`` roll,
``z5..z8`` front-right, front-left, rear-left, rear-right wheels. Road inputs, in order:
front-right ``z_d``, front-left ``z_dc``, rear-left ``z_dct``, rear-right ``z_dt``. The model built
from them is :mod:`workbench.model`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import warnings
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from workbench.errors import (
    InputError, OutOfBoundsWarning, keyword_checked, one_of, require_nonnegative, require_positive,
)
from workbench.curves import CURVE_FIELDS, Curve, as_curve
from workbench.elements import (
    AXLE_STARTS, AXLE_WIDTH, BUMP_CURVE, BUMP_TABLE, DAMPER_SCALE, DAMPER_TABLE, ELEMENT_WIDTH, REBOUND_CURVE,
    REBOUND_TABLE, TABLE_WIDTH,
)
from workbench.statics import LADEN_FIELDS, Payload, as_payloads, laden_fields


DOF_NAMES: tuple[str, ...] = ("z1", "z2", "z3", "z4", "z5", "z6", "z7", "z8")


DOF_LABELS: tuple[str, ...] = (
    "seat", "body heave", "body pitch", "body roll",
    "wheel FR", "wheel FL", "wheel RL", "wheel RR",
)


CORNERS: tuple[str, ...] = ("FR", "FL", "RL", "RR")


#: The tyre's contact with the road: it pulls as it pushes, or it lifts off (the total force clipped at zero).
TYRE_CONTACTS: tuple[str, ...] = ("bilateral", "unilateral")


DESIGN_NAMES: tuple[str, ...] = ("k_seat", "c_seat", "k_front", "c_front", "k_rear", "c_rear")


DESIGN_UNITS: tuple[str, ...] = ("N/m", "N s/m", "N/m", "N s/m", "N/m", "N s/m")


#: The largest spring (N/m) or damper (N s/m) accepted: a thousand times a passenger car's.
MAX_DESIGN_VALUE = 1e8


@keyword_checked("vehicle parameter")
@dataclass(frozen=True, slots=True)
class Vehicle:
    """Fixed parameters of the full-car model (paper Table 5).

    All values SI. Geometry (docs/method.md): ``l_*`` longitudinal distances from the
    centre of gravity, ``b_*`` lateral distances.

    ``b_r`` defaults to 0.5 m, not the 0.25 m printed in Table 5: only 0.5 m reproduces the
    paper's own natural frequencies and mode shapes (Tables 10-11), so the paper's
    computations used it. Pass ``b_r=0.25`` to get the printed value.

    The nonlinear elements (the same laws at all four corners; defaults: the paper's linear car,
    docs/method.md "The nonlinear car"): ``damper_ratio`` r = c_rebound / c_compression, the
    design's damping being their mean; ``damper_knee_velocity`` v_k (m/s) above which the damper
    slope is ``damper_knee_slope`` times its own (digressive for < 1); a bump stop
    ``bump_gap`` (m of compression from static) with ``bump_stiffness`` (N/m) and
    ``bump_stiffness_cubic`` (N/m³); a rebound stop ``rebound_gap`` (m of extension) with
    ``rebound_stiffness`` (N/m); ``tyre_contact`` ``"bilateral"`` (the paper: the tyre can pull)
    or ``"unilateral"`` (the total tyre force is clipped at zero: the wheel lifts off).

    Measured curves (:class:`workbench.curves.Curve`, per axle; a CSV path or a table of arrays is read
    into one) replace the formulas: ``damper_curve_front``/``_rear`` the damper (scaled by the design's
    damping over the curve's slope at zero), ``bump_curve_*`` and ``rebound_curve_*`` the stops beyond
    their gaps.
    """

    seat_mass: float = 90.0            # m1, kg (seat and driver)
    body_mass: float = 1100.0          # m2, kg (sprung mass)
    pitch_inertia: float = 1848.0      # I_p, kg m²
    roll_inertia: float = 550.0        # I_r, kg m²
    wheel_mass_front: float = 25.0     # m3 = m4, kg
    wheel_mass_rear: float = 45.0      # m5 = m6, kg
    tyre_stiffness: float = 250e3      # k6..k9, N/m
    tyre_damping: float = 150.0        # c6..c9, N s/m
    l_s: float = 0.3                   # seat ahead of the CG, m
    l_f: float = 1.2                   # front axle ahead of the CG, m
    l_r: float = 1.4                   # rear axle behind the CG, m
    b_s: float = 0.25                  # seat left of the CG, m
    b_l: float = 1.0                   # left wheels from the CG, m
    b_r: float = 0.5                   # right wheels from the CG, m (see class docstring)
    g: float = 9.807                   # gravitational acceleration, m/s²
    damper_ratio: float = 1.0                   # r = c_rebound / c_compression, -
    damper_knee_velocity: float | None = None   # v_k, m/s (None: no knee)
    damper_knee_slope: float = 1.0              # p, slope above the knee / below, -
    bump_gap: float | None = None               # g_b, m of compression from static (None: no bump stop)
    bump_stiffness: float = 0.0                 # k_b, N/m
    bump_stiffness_cubic: float = 0.0           # k_b3, N/m³
    rebound_gap: float | None = None            # g_r, m of extension from static (None: no rebound stop)
    rebound_stiffness: float = 0.0              # k_r, N/m
    tyre_contact: str = "bilateral"             # 'bilateral' (the paper) or 'unilateral' (lift-off)
    damper_curve_front: Curve | None = None     # measured damper, velocity m/s (> 0 rebound) -> force N
    damper_curve_rear: Curve | None = None      # (workbench.curves; None: the formula damper above)
    bump_curve_front: Curve | None = None       # measured bump stop, deflection beyond bump_gap m -> force N
    bump_curve_rear: Curve | None = None        # (None: the linear + cubic stop above)
    rebound_curve_front: Curve | None = None    # measured rebound stop, deflection beyond rebound_gap m -> N
    rebound_curve_rear: Curve | None = None     # (None: the linear stop above)
    payload: tuple[Payload, ...] = ()           # point masses on the body (workbench.statics); the fields
                                                # above stay the unladen car's

    def __post_init__(self) -> None:
        object.__setattr__(self, "payload", as_payloads(self.payload))
        for name in VEHICLE_FIELDS:
            object.__setattr__(self, name, require_positive(f"vehicle.{name}", getattr(self, name)))
        set_ = object.__setattr__
        set_(self, "damper_ratio", require_positive("vehicle.damper_ratio", self.damper_ratio))
        set_(self, "damper_knee_slope", require_positive("vehicle.damper_knee_slope", self.damper_knee_slope))
        for name in ("damper_knee_velocity", "bump_gap", "rebound_gap"):
            value = getattr(self, name)
            if value is not None:
                set_(self, name, require_nonnegative(f"vehicle.{name}", value, strict=name == "damper_knee_velocity"))
        for name in ("bump_stiffness", "bump_stiffness_cubic", "rebound_stiffness"):
            set_(self, name, require_nonnegative(f"vehicle.{name}", getattr(self, name)))
        if self.tyre_contact not in TYRE_CONTACTS:
            raise InputError("vehicle.tyre_contact", self.tyre_contact, "'bilateral' or 'unilateral'")
        for name in CURVE_FIELDS:
            set_(self, name, as_curve(getattr(self, name), name))
        self._refuse_idle_parameters()
        if self.payload:
            laden_fields({n: getattr(self, n) for n in LADEN_FIELDS}, self.payload)  # refuses a CG off the car
        self._refuse_tipping()

    def _refuse_idle_parameters(self) -> None:
        """Every accepted parameter acts: a stop needs its gap and a stiffness or a curve at each axle, a knee
        slope its knee, and a formula no axle uses is refused (both axles' curves replace it)."""
        for stop, formula in (("bump", ("bump_stiffness", "bump_stiffness_cubic")), ("rebound", ("rebound_stiffness",))):
            curves = [getattr(self, f"{stop}_curve_{axle}") is not None for axle in ("front", "rear")]
            stiff = any(getattr(self, n) != 0 for n in formula)
            gap = getattr(self, f"{stop}_gap")
            if (gap is None) == (stiff or any(curves)) or (gap is not None and not stiff and not all(curves)):
                raise InputError(f"vehicle.{stop}_gap", gap, f"a gap together with {' or '.join(formula)} > 0 or a "
                                 f"{stop}_curve at each axle without one (a {stop} stop needs both), or neither")
            if all(curves) and stiff:
                raise InputError(f"vehicle.{formula[0]}", getattr(self, formula[0]), f"0 with {stop}_curve_front and "
                                 f"{stop}_curve_rear (the curves replace the formula at both axles)")
        if self.damper_knee_velocity is None and self.damper_knee_slope != 1.0:
            raise InputError("vehicle.damper_knee_slope", self.damper_knee_slope,
                             "1 unless damper_knee_velocity is given (the slope applies above the knee)")
        if self.damper_curve_front is not None and self.damper_curve_rear is not None:
            for name in ("damper_ratio", "damper_knee_velocity", "damper_knee_slope"):
                if getattr(self, name) != ELEMENT_DEFAULTS[name]:
                    raise InputError(f"vehicle.{name}", getattr(self, name), f"{ELEMENT_DEFAULTS[name]} with "
                                     "damper_curve_front and damper_curve_rear (the curves replace the formula)")

    def _refuse_tipping(self) -> None:
        """Refuse a seat placed so far out that one axle or one side would carry the body and seat's weight
        upwards (the car tips: no static equilibrium on four wheels)."""
        mb, ms = self.body_mass, self.seat_mass
        L, T = (mb + ms) * self.wheelbase, (mb + ms) * self.track  # the shares' moments, about the other axle or side
        shares = {"rear axle": (mb * self.l_f + ms * (self.l_f - self.l_s)) / L,
                  "front axle": (mb * self.l_r + ms * (self.l_r + self.l_s)) / L,
                  "right wheels": (mb * self.b_l + ms * (self.b_l - self.b_s)) / T,
                  "left wheels": (mb * self.b_r + ms * (self.b_r + self.b_s)) / T}
        for where, share in shares.items():
            if not share > 0:
                what = (f"seat l_s = {self.l_s:g} m with l_f = {self.l_f:.4g} m, l_r = {self.l_r:.4g} m"
                        if "axle" in where else
                        f"seat b_s = {self.b_s:g} m with b_l = {self.b_l:.4g} m, b_r = {self.b_r:.4g} m")
                raise InputError("vehicle geometry", what,
                                 f"a seat and axles that leave the {where} loaded ({100 * share:.3g} % of the body and "
                                 f"seat's weight here: the car would tip; wheelbase {self.wheelbase:g} m, track "
                                 f"{self.track:g} m)")

    def plausibility(self) -> list[str]:
        """One line for each figure outside a passenger car's range (:data:`PLAUSIBLE`; empty if none):
        the geometry, the masses and the pitch dynamic index. The workbench computes them all the same;
        a line more often means a typing slip (mm for m, a digit too many) than a car."""
        figures = {"wheelbase": (self.wheelbase, "m"), "track": (self.track, "m"),
                   "total_mass": (self.total_mass, "kg"), "seat_mass": (self.seat_mass, "kg"),
                   "wheel_mass_front": (self.wheel_mass_front, "kg"), "wheel_mass_rear": (self.wheel_mass_rear, "kg"),
                   "dynamic_index": (self.pitch_inertia / (self.body_mass * self.l_f * self.l_r), "")}
        notes = []
        for name, (value, unit) in figures.items():
            lo, hi, why = PLAUSIBLE[name]
            if not lo <= value <= hi:
                u = f" {unit}" if unit else ""
                notes.append(f"vehicle {name} = {value:.4g}{u} is outside {lo:g} to {hi:g}{u}, {why}")
        if not -self.l_r <= self.l_s <= self.l_f:
            notes.append(f"vehicle.l_s = {self.l_s:g} m puts the seat outside the wheelbase (front axle "
                         f"{self.l_f:g} m ahead of the CG, rear axle {self.l_r:g} m behind)")
        if not -self.b_r <= self.b_s <= self.b_l:
            notes.append(f"vehicle.b_s = {self.b_s:g} m puts the seat outside the track (left wheels {self.b_l:g} m "
                         f"left of the CG, right wheels {self.b_r:g} m right)")
        return notes

    @property
    def is_linear(self) -> bool:
        """True for the paper's linear car: no nonlinear element active."""
        return (self.damper_ratio == 1.0 and self.damper_knee_velocity is None and self.bump_gap is None
                and self.rebound_gap is None and self.tyre_contact == "bilateral"
                and all(getattr(self, n) is None for n in CURVE_FIELDS))

    def element_array(self) -> np.ndarray:
        """Parameters of the nonlinear element laws, shape (:data:`ELEMENT_WIDTH`,): the nine of
        :data:`ELEMENT_PARAMETERS`, then the front and the rear axle's curves (each a corner's entries from
        :data:`workbench.elements.DAMPER_SCALE` on; :func:`workbench.statics.corner_element_parameters`).

        An absent knee or stop is an infinite knee velocity or gap; ``unilateral`` is 1 or 0.
        """
        inf = np.inf
        formula = [self.damper_ratio, inf if self.damper_knee_velocity is None else self.damper_knee_velocity,
                   self.damper_knee_slope, inf if self.bump_gap is None else self.bump_gap,
                   self.bump_stiffness, self.bump_stiffness_cubic,
                   inf if self.rebound_gap is None else self.rebound_gap, self.rebound_stiffness,
                   1.0 if self.tyre_contact == "unilateral" else 0.0]
        out = np.zeros(ELEMENT_WIDTH)
        out[:9] = formula
        for start, axle in zip(AXLE_STARTS, ("front", "rear")):
            block = out[start:start + AXLE_WIDTH]  # a corner's q from DAMPER_SCALE on
            damper, bump, pull = (getattr(self, f"{kind}_curve_{axle}") for kind in ("damper", "bump", "rebound"))
            for flag, at, curve in ((DAMPER_SCALE, DAMPER_TABLE, damper), (BUMP_CURVE, BUMP_TABLE, bump),
                                    (REBOUND_CURVE, REBOUND_TABLE, pull)):
                if curve is not None:
                    block[flag - 8] = 1.0 / curve.slope_at_zero if flag == DAMPER_SCALE else 1.0
                    block[at - 8: at - 8 + TABLE_WIDTH] = curve.table()
        return out

    def corner_parameters(self) -> np.ndarray:
        """Each corner's element parameters at the unladen rest position, shape (4, CORNER_WIDTH): what the
        laws of :mod:`workbench.elements` read (:func:`workbench.statics.corner_element_parameters`)."""
        from workbench.statics import corner_element_parameters
        return corner_element_parameters(self.element_array()[None, :], np.zeros((1, 4)))[0]

    def linear_part(self) -> "Vehicle":
        """The same vehicle with every nonlinear element removed (the paper's linear car)."""
        return dataclasses.replace(self, **{f: ELEMENT_DEFAULTS[f] for f in ELEMENT_FIELDS})

    @property
    def wheelbase(self) -> float:
        """``l_f + l_r``, m."""
        return self.l_f + self.l_r

    @property
    def track(self) -> float:
        """``b_l + b_r``, m (the model's one track, front and rear alike)."""
        return self.b_l + self.b_r

    @property
    def total_mass(self) -> float:
        """The car with seat, driver, wheels and payloads, kg."""
        return self.seat_mass + self.laden_mass + 2 * (self.wheel_mass_front + self.wheel_mass_rear)

    def to_array(self) -> np.ndarray:
        """The linear model's parameter vector in :data:`VEHICLE_FIELDS` order, shape (15): the laden
        body's mass, inertias and distances when there is a payload (:func:`workbench.statics.laden_fields`)."""
        values = {n: getattr(self, n) for n in VEHICLE_FIELDS}
        if self.payload:
            values.update(laden_fields(values, self.payload))
        return np.array([values[n] for n in VEHICLE_FIELDS], dtype=float)

    def to_dict(self) -> dict:
        """Every field, the nonlinear elements included; ``payload`` (a list of tables) only when there is one."""
        out = {n: getattr(self, n) for n in ALL_VEHICLE_FIELDS if n not in CURVE_FIELDS}
        out.update({n: getattr(self, n).to_dict() for n in CURVE_FIELDS if getattr(self, n) is not None})
        if self.payload:
            out["payload"] = [p.to_dict() for p in self.payload]
        return out

    @classmethod
    def from_overall(cls, *, wheelbase: float | None = None, weight_distribution: float | None = None,
                     total_mass: float | None = None, base: "Vehicle | None" = None, **fields) -> "Vehicle":
        """A vehicle given by its overall figures, mapped onto the model's fields (docs/method.md):

        - ``total_mass`` (kg): the car with seat and driver and wheels; the body mass is what is left,
          ``total_mass − seat_mass − 2 wheel_mass_front − 2 wheel_mass_rear``;
        - ``wheelbase`` (m) and ``weight_distribution`` (the body weight's share on the front axle, in
          (0, 1)): l_f = (1 − share) L, l_r = share L; either kept from ``base`` if not given;
        - the pitch inertia keeps the body's dynamic index k²/(l_f l_r) (1.0 on the paper's car) and the
          roll inertia its radius of gyration, I_r ∝ the body mass.

        ``fields`` override any field, applied first; ``base`` defaults to the paper's car.
        """
        v = (base or cls()).replace(**fields) if fields else (base or cls())
        if wheelbase is None and weight_distribution is None and total_mass is None:
            return v
        L = v.l_f + v.l_r
        share = v.l_r / L
        if wheelbase is not None:
            L = require_positive("vehicle.wheelbase", wheelbase)
        if weight_distribution is not None:
            share = require_positive("vehicle.weight_distribution", weight_distribution)
            if not share < 1.0:
                raise InputError("vehicle.weight_distribution", weight_distribution,
                                 "the front axle's share of the body weight, in (0, 1)")
        body = v.body_mass
        if total_mass is not None:
            body = require_positive("vehicle.total_mass", total_mass) - v.seat_mass - 2 * (v.wheel_mass_front +
                                                                                           v.wheel_mass_rear)
            if not body > 0:
                raise InputError("vehicle.total_mass", total_mass, f"more than the seat and wheels' "
                                 f"{total_mass - body:g} kg")
        index = v.pitch_inertia / (v.body_mass * v.l_f * v.l_r)  # the dynamic index, kept
        l_f, l_r = ((1.0 - share) * L, share * L) if wheelbase is not None or weight_distribution is not None \
            else (v.l_f, v.l_r)
        return v.replace(body_mass=body, l_f=l_f, l_r=l_r, pitch_inertia=index * body * l_f * l_r,
                         roll_inertia=v.roll_inertia * body / v.body_mass)

    def record(self) -> dict:
        """What identifies this vehicle in a result: the fields that differ from the paper's car, the
        payloads, and a stable hash of every field (``sha256``, of the sorted JSON of :meth:`to_dict`)."""
        default = Vehicle()
        changed = {n: getattr(self, n) for n in ALL_VEHICLE_FIELDS if getattr(self, n) != getattr(default, n)}
        for name in CURVE_FIELDS:  # a curve's points, and where they came from (not part of the hash)
            if name in changed:
                changed[name] = {**changed[name].to_dict(), "source": changed[name].source}
        digest = hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()
        return {"changed": changed, "payload": [p.to_dict() for p in self.payload], "sha256": digest}

    def describe(self) -> str:
        """One line for a text header: the paper's car, or what differs from it."""
        rec = self.record()
        parts = [f"{k}={v:g}" if isinstance(v, float) else f"{k}: {getattr(self, k).describe()}" if k in CURVE_FIELDS
                 else f"{k}={v}" for k, v in rec["changed"].items()]
        parts += [f"payload {p.mass:g} kg at ({p.x:g}, {p.y:g}) m" for p in self.payload]
        return ("the paper's car" if not parts else "the paper's car with " + ", ".join(parts)) + \
            f" (vehicle sha256 {rec['sha256'][:12]})"

    def with_payload(self, *payloads: "Payload | Mapping") -> "Vehicle":
        """The same car with more payloads (:class:`workbench.statics.Payload`, or tables mass, x, y)."""
        return dataclasses.replace(self, payload=self.payload + as_payloads(payloads))

    def unladen(self) -> "Vehicle":
        """The same car without its payloads."""
        return dataclasses.replace(self, payload=())

    @property
    def laden_mass(self) -> float:
        """The body's mass with the payloads, kg."""
        return self.body_mass + sum(p.mass for p in self.payload)

    def replace(self, **changes) -> "Vehicle":
        unknown = set(changes) - set(ALL_VEHICLE_FIELDS) - {"payload"}
        if unknown:
            name = sorted(unknown)[0]
            raise InputError("vehicle parameter", name, one_of(ALL_VEHICLE_FIELDS, name))
        return dataclasses.replace(self, **changes)


#: A passenger car's range of each figure :meth:`Vehicle.plausibility` checks: (low, high, why).
PLAUSIBLE: dict[str, tuple[float, float, str]] = {
    "wheelbase": (1.8, 3.8, "a passenger car's (from a Smart Fortwo's 1.87 m to a long limousine's 3.8 m)"),
    "track": (1.1, 2.0, "a passenger car's (the paper's car: 1.5 m)"),
    "total_mass": (500.0, 3500.0, "a passenger car's (3500 kg is the EU's limit of a category B licence, "
                                  "Directive 2006/126/EC; the paper's car: 1330 kg)"),
    "seat_mass": (40.0, 250.0, "a seat with its occupant (the paper's: 90 kg)"),
    "wheel_mass_front": (8.0, 120.0, "one wheel's unsprung mass (the paper's: 25 kg)"),
    "wheel_mass_rear": (8.0, 120.0, "one wheel's unsprung mass (the paper's: 45 kg)"),
    "dynamic_index": (0.5, 1.5, "the pitch inertia over body mass x l_f x l_r, near 1 on passenger cars "
                                "(Gillespie, Fundamentals of Vehicle Dynamics, 1992, ch. 5; the paper's: 1.00)"),
}


#: The overall figures :meth:`Vehicle.from_overall` maps onto the fields (``--vehicle wheelbase=2.7``).
OVERALL_FIELDS: tuple[str, ...] = ("wheelbase", "weight_distribution", "total_mass")


#: The scalar fields (``payload`` is given apart: ``--payload``, ``[vehicle] payload``).
ALL_VEHICLE_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Vehicle) if f.name != "payload")


#: The nonlinear element fields (defaults: the linear car) and the linear model's parameters.
ELEMENT_FIELDS: tuple[str, ...] = ALL_VEHICLE_FIELDS[ALL_VEHICLE_FIELDS.index("damper_ratio"):]


ELEMENT_DEFAULTS: dict = {f.name: f.default for f in dataclasses.fields(Vehicle) if f.name in ELEMENT_FIELDS}


VEHICLE_FIELDS: tuple[str, ...] = ALL_VEHICLE_FIELDS[:ALL_VEHICLE_FIELDS.index("damper_ratio")]


#: Order of the first nine entries of :meth:`Vehicle.element_array`.
ELEMENT_PARAMETERS: tuple[str, ...] = ("damper_ratio", "damper_knee_velocity", "damper_knee_slope", "bump_gap",
                                       "bump_stiffness", "bump_stiffness_cubic", "rebound_gap", "rebound_stiffness",
                                       "unilateral")


def vehicle_batch(vehicle: "Vehicle | Sequence[Vehicle] | None", n_designs: int) -> tuple["Vehicle", np.ndarray | None]:
    """One vehicle for a batch of designs, or one per design: ``(base, elements)``.

    Per-design vehicles (a study whose design variables include vehicle fields) must share the
    linear model (:data:`VEHICLE_FIELDS`) and the tyre contact: the engines batch them with one
    linear part and per-design element parameters ``elements`` (n, ELEMENT_WIDTH), :meth:`Vehicle.element_array`
    order. ``base`` is a nonlinear member when there is one, so that the batch runs on the
    nonlinear engines; ``elements`` is None when every design has the same vehicle.
    """
    if vehicle is None or isinstance(vehicle, Vehicle):
        return vehicle or Vehicle(), None
    vehicles = list(vehicle)
    if len(vehicles) != n_designs or not all(isinstance(v, Vehicle) for v in vehicles):
        raise InputError("vehicle", f"{len(vehicles)} entries", f"one Vehicle, or one per design ({n_designs})")
    first = vehicles[0]
    if all(v == first for v in vehicles):
        return first, None
    shared = first.linear_part(), first.tyre_contact
    for i, v in enumerate(vehicles):
        if (v.linear_part(), v.tyre_contact) != shared:
            differ = [n for n in VEHICLE_FIELDS + ("tyre_contact",) if getattr(v, n) != getattr(first, n)]
            raise InputError(f"vehicle[{i}]", ", ".join(f"{n}={getattr(v, n)}" for n in differ),
                             "vehicles that differ in their nonlinear elements only (evaluate vehicles with "
                             "different masses, geometry or tyres separately)")
    base = next((v for v in vehicles if not v.is_linear), first)
    return base, np.stack([v.element_array() for v in vehicles])


@keyword_checked("design variable")
@dataclass(frozen=True, slots=True)
class Design:
    """The six suspension design variables (paper Eq. 18), SI units.

    Longitudinal symmetry is built in: both front corners share ``k_front, c_front`` and both
    rear corners ``k_rear, c_rear``. Any finite positive value may be analysed; use
    :meth:`out_of_bounds` to see whether the design lies inside the optimisation bounds.
    """

    k_seat: float = 15000.0    # k1, N/m
    c_seat: float = 150.0      # c1, N s/m
    k_front: float = 15000.0   # k2 = k3, N/m
    c_front: float = 2500.0    # c2 = c3, N s/m
    k_rear: float = 17000.0    # k4 = k5, N/m
    c_rear: float = 2500.0     # c4 = c5, N s/m

    def __post_init__(self) -> None:
        for name in DESIGN_NAMES:
            value = require_positive(f"design.{name}", getattr(self, name))
            if value > MAX_DESIGN_VALUE:
                raise InputError(f"design.{name}", value, f"a value > 0 and at most {MAX_DESIGN_VALUE:g} (SI units)")
            object.__setattr__(self, name, value)

    @classmethod
    def reference(cls) -> "Design":
        """The paper's reference design x_R (Table 6)."""
        return cls()

    @classmethod
    def from_array(cls, values: Sequence[float]) -> "Design":
        arr = np.asarray(values, dtype=float).ravel()
        if arr.shape != (6,):
            raise InputError("design", list(np.asarray(values).ravel()), "6 values in the order " + ", ".join(DESIGN_NAMES))
        return cls(*arr.tolist())

    @classmethod
    def from_mapping(cls, values: Mapping[str, float], base: "Design | None" = None) -> "Design":
        """Override entries of ``base`` (default x_R) by name."""
        base = base or cls()
        for name in values:
            if name not in DESIGN_NAMES:
                raise InputError("design variable", name, one_of(DESIGN_NAMES, name))
        return dataclasses.replace(base, **{k: values[k] for k in values})

    def to_array(self) -> np.ndarray:
        """Design vector in :data:`DESIGN_NAMES` order, shape (6,)."""
        return np.array([getattr(self, n) for n in DESIGN_NAMES], dtype=float)

    def to_dict(self) -> dict[str, float]:
        return {n: getattr(self, n) for n in DESIGN_NAMES}

    def replace(self, **changes: float) -> "Design":
        return Design.from_mapping(changes, self)

    def out_of_bounds(self, bounds: "DesignBounds | None" = None) -> tuple[str, ...]:
        """Names of the variables outside ``bounds`` (default: the paper's, Eqs. 39-44)."""
        bounds = bounds or PAPER_BOUNDS
        x = self.to_array()
        return tuple(n for n, v, lo, hi in zip(DESIGN_NAMES, x, bounds.lower, bounds.upper) if not lo <= v <= hi)

    def warn_if_out_of_bounds(self, bounds: "DesignBounds | None" = None) -> tuple[str, ...]:
        names = self.out_of_bounds(bounds)
        if names:
            warnings.warn(
                f"design outside the optimisation bounds in {', '.join(names)}; analysed all the same",
                OutOfBoundsWarning, stacklevel=2,
            )
        return names


@dataclass(frozen=True, slots=True)
class DesignBounds:
    """Box bounds on the six design variables, each a tuple in :data:`DESIGN_NAMES` order."""

    lower: tuple[float, ...] = (7500.0, 75.0, 7500.0, 1250.0, 8500.0, 1250.0)
    upper: tuple[float, ...] = (22500.0, 225.0, 22500.0, 3750.0, 22500.0, 3750.0)

    def __post_init__(self) -> None:
        for side in ("lower", "upper"):
            values = tuple(getattr(self, side))
            if len(values) != 6:
                raise InputError(f"bounds.{side}", list(values), "6 values in the order " + ", ".join(DESIGN_NAMES))
            values = tuple(require_positive(f"bounds.{side}.{n}", v) for n, v in zip(DESIGN_NAMES, values))
            for n, v in zip(DESIGN_NAMES, values):
                if v > MAX_DESIGN_VALUE:
                    raise InputError(f"bounds.{side}.{n}", v, f"a value > 0 and at most {MAX_DESIGN_VALUE:g} (SI units)")
            object.__setattr__(self, side, values)
        for n, lo, hi in zip(DESIGN_NAMES, self.lower, self.upper):
            if not lo < hi:
                raise InputError(f"bounds.{n}", [lo, hi], "lower < upper")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Sequence[float]], base: "DesignBounds | None" = None) -> "DesignBounds":
        base = base or cls()
        lower, upper = list(base.lower), list(base.upper)
        for name, pair in values.items():
            if name not in DESIGN_NAMES:
                raise InputError("bounds", name, one_of(DESIGN_NAMES, name))
            if len(pair) != 2:
                raise InputError(f"bounds.{name}", pair, "[lower, upper]")
            i = DESIGN_NAMES.index(name)
            lower[i], upper[i] = pair
        return cls(tuple(lower), tuple(upper))

    def to_dict(self) -> dict[str, list[float]]:
        return {n: [lo, hi] for n, lo, hi in zip(DESIGN_NAMES, self.lower, self.upper)}

    def contains(self, design: Design) -> bool:
        return not design.out_of_bounds(self)


PAPER_BOUNDS = DesignBounds()


def as_design_array(designs: Design | Sequence[Design] | np.ndarray) -> np.ndarray:
    """Stack designs into an array of shape (n_designs, 6), validating raw arrays.

    Accepts one :class:`Design`, a sequence of them, or an array whose last axis has length 6.
    """
    if isinstance(designs, Design):
        return designs.to_array()[None, :]
    if isinstance(designs, (list, tuple)) and designs and all(isinstance(d, Design) for d in designs):
        return np.stack([d.to_array() for d in designs])
    arr = np.array(designs, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 6 or arr.shape[0] == 0:
        raise InputError("designs", f"array of shape {arr.shape}", "shape (n_designs, 6) with n_designs >= 1")
    bad = ~(np.isfinite(arr) & (arr > 0) & (arr <= MAX_DESIGN_VALUE))
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise InputError(f"design.{DESIGN_NAMES[col]}", float(arr[row, col]),
                         f"a finite number > 0 and at most {MAX_DESIGN_VALUE:g} (SI units)")
    return arr
