"""Vehicle parameters, the six-variable suspension design and the CasADi symbolic model.

The 8-DOF full-car model (Fossati et al. 2019, Eqs. 10-15; docs/method.md) is built **once**
as CasADi expressions of the design vector and the vehicle-parameter vector. Every numeric
matrix used anywhere in the workbench is obtained by evaluating these functions, so that the
time-domain, frequency-domain and optimisation code cannot disagree about the model.

Degrees of freedom, in order: ``z1`` seat, ``z2`` body heave, ``z3`` pitch, ``z4`` roll,
``z5..z8`` front-right, front-left, rear-left, rear-right wheels. Road inputs, in order:
front-right ``z_d``, front-left ``z_dc``, rear-left ``z_dct``, rear-right ``z_dt``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import threading
import warnings
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

from workbench.elements import ElementLaws, element_laws  # noqa: F401  (re-exported: the laws' home is elements)
from workbench.errors import (
    InputError, OutOfBoundsWarning, keyword_checked, one_of, require_nonnegative, require_positive,
)
from workbench.statics import (
    LADEN_FIELDS, Payload, Statics, as_payloads, centre_of_gravity, corner_element_parameters, laden_fields,
    payload_force, static_equilibrium,
)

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
        # Every accepted parameter acts: a stop needs both its gap and a stiffness, a knee slope its knee.
        if (self.bump_gap is None) != (self.bump_stiffness == 0 and self.bump_stiffness_cubic == 0):
            raise InputError("vehicle.bump_gap", self.bump_gap, "a gap together with bump_stiffness or "
                             "bump_stiffness_cubic > 0 (a bump stop needs both), or neither")
        if (self.rebound_gap is None) != (self.rebound_stiffness == 0):
            raise InputError("vehicle.rebound_gap", self.rebound_gap, "a gap together with rebound_stiffness > 0 "
                             "(a rebound stop needs both), or neither")
        if self.damper_knee_velocity is None and self.damper_knee_slope != 1.0:
            raise InputError("vehicle.damper_knee_slope", self.damper_knee_slope,
                             "1 unless damper_knee_velocity is given (the slope applies above the knee)")
        if self.payload:
            laden_fields({n: getattr(self, n) for n in LADEN_FIELDS}, self.payload)  # refuses a CG off the car

    @property
    def is_linear(self) -> bool:
        """True for the paper's linear car: no nonlinear element active."""
        return (self.damper_ratio == 1.0 and self.damper_knee_velocity is None and self.bump_gap is None
                and self.rebound_gap is None and self.tyre_contact == "bilateral")

    def element_array(self) -> np.ndarray:
        """Parameters of the nonlinear element laws in :data:`ELEMENT_PARAMETERS` order, shape (9,).

        An absent knee or stop is an infinite knee velocity or gap; ``unilateral`` is 1 or 0.
        """
        inf = np.inf
        return np.array([self.damper_ratio, inf if self.damper_knee_velocity is None else self.damper_knee_velocity,
                         self.damper_knee_slope, inf if self.bump_gap is None else self.bump_gap,
                         self.bump_stiffness, self.bump_stiffness_cubic,
                         inf if self.rebound_gap is None else self.rebound_gap, self.rebound_stiffness,
                         1.0 if self.tyre_contact == "unilateral" else 0.0])

    def linear_part(self) -> "Vehicle":
        """The same vehicle with every nonlinear element removed (the paper's linear car)."""
        return dataclasses.replace(self, **{f: ELEMENT_DEFAULTS[f] for f in ELEMENT_FIELDS})

    @property
    def wheelbase(self) -> float:
        """``l_f + l_r``, m."""
        return self.l_f + self.l_r

    def to_array(self) -> np.ndarray:
        """The linear model's parameter vector in :data:`VEHICLE_FIELDS` order, shape (15): the laden
        body's mass, inertias and distances when there is a payload (:func:`workbench.statics.laden_fields`)."""
        values = {n: getattr(self, n) for n in VEHICLE_FIELDS}
        if self.payload:
            values.update(laden_fields(values, self.payload))
        return np.array([values[n] for n in VEHICLE_FIELDS], dtype=float)

    def to_dict(self) -> dict:
        """Every field, the nonlinear elements included; ``payload`` (a list of tables) only when there is one."""
        out = {n: getattr(self, n) for n in ALL_VEHICLE_FIELDS}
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
        digest = hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()
        return {"changed": changed, "payload": [p.to_dict() for p in self.payload], "sha256": digest}

    def describe(self) -> str:
        """One line for a text header: the paper's car, or what differs from it."""
        rec = self.record()
        parts = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in rec["changed"].items()]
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


#: The overall figures :meth:`Vehicle.from_overall` maps onto the fields (``--vehicle wheelbase=2.7``).
OVERALL_FIELDS: tuple[str, ...] = ("wheelbase", "weight_distribution", "total_mass")
#: The scalar fields (``payload`` is given apart: ``--payload``, ``[vehicle] payload``).
ALL_VEHICLE_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Vehicle) if f.name != "payload")
#: The nonlinear element fields (defaults: the linear car) and the linear model's parameters.
ELEMENT_FIELDS: tuple[str, ...] = ALL_VEHICLE_FIELDS[ALL_VEHICLE_FIELDS.index("damper_ratio"):]
ELEMENT_DEFAULTS: dict = {f.name: f.default for f in dataclasses.fields(Vehicle) if f.name in ELEMENT_FIELDS}
VEHICLE_FIELDS: tuple[str, ...] = ALL_VEHICLE_FIELDS[:ALL_VEHICLE_FIELDS.index("damper_ratio")]
#: Order of :meth:`Vehicle.element_array`.
ELEMENT_PARAMETERS: tuple[str, ...] = ("damper_ratio", "damper_knee_velocity", "damper_knee_slope", "bump_gap",
                                       "bump_stiffness", "bump_stiffness_cubic", "rebound_gap", "rebound_stiffness",
                                       "unilateral")


def vehicle_batch(vehicle: "Vehicle | Sequence[Vehicle] | None", n_designs: int) -> tuple["Vehicle", np.ndarray | None]:
    """One vehicle for a batch of designs, or one per design: ``(base, elements)``.

    Per-design vehicles (a study whose design variables include vehicle fields) must share the
    linear model (:data:`VEHICLE_FIELDS`) and the tyre contact: the engines batch them with one
    linear part and per-design element parameters ``elements`` (n, 9), :meth:`Vehicle.element_array`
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


# --------------------------------------------------------------------------------------------
# The CasADi symbolic model
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SymbolicModel:
    """The CasADi functions of the 8-DOF model; build it with :func:`symbolic_model`.

    Each function takes ``(x, p)``: the design vector (6, :data:`DESIGN_NAMES` order) and the
    vehicle vector (15, :data:`VEHICLE_FIELDS` order).

    Attributes
    ----------
    matrices : casadi.Function
        ``(x, p) -> (M, C, K, B_disp, B_vel)``: mass, damping and stiffness matrices (8×8) and
        the road-input matrices (8×4), so that ``P = B_disp r + B_vel ṙ`` (Eq. 14) for road
        displacements ``r`` (m) in the order FR, FL, RL, RR.
    outputs : casadi.Function
        ``(x, p) -> (stroke, load_z, load_v, load_a, static_load)``: ``stroke`` (4×8) maps z to
        the relative displacements f_d1..f_d4 (Eqs. 35-38, m); ``load_z``, ``load_v``, ``load_a``
        (4×8) map z, ż, z̈ to the dynamic wheel loads F_d1..F_d4 (Eqs. 26-29, N);
        ``static_load`` (4×1) the static wheel loads G_1..G_4 (Eqs. 30-33, N); ``factor_z``,
        ``factor_v``, ``factor_a`` (4×8) map z, ż, z̈ to the dynamic load factors F_di/G_i, and
        ``mean_factor_z``, ``mean_factor_v``, ``mean_factor_a`` (1×8) to their mean over the four
        wheels, the signal whose RMS is F2 (Eq. 25). The one definition of that mean.
    x, p : casadi.SX
        The symbols, for building further expressions (frequency response, NLPs).
    M, C, K, B_disp, B_vel, stroke, load_z, load_v, load_a, static_load, factor_*, mean_factor_* : casadi.SX
        The expressions themselves.
    """

    x: ca.SX
    p: ca.SX
    M: ca.SX
    C: ca.SX
    K: ca.SX
    B_disp: ca.SX
    B_vel: ca.SX
    stroke: ca.SX
    load_z: ca.SX
    load_v: ca.SX
    load_a: ca.SX
    static_load: ca.SX
    factor_z: ca.SX
    factor_v: ca.SX
    factor_a: ca.SX
    mean_factor_z: ca.SX
    mean_factor_v: ca.SX
    mean_factor_a: ca.SX
    matrices: ca.Function = field(repr=False)
    outputs: ca.Function = field(repr=False)


@functools.cache
def symbolic_model() -> SymbolicModel:
    """Build (once per process) the CasADi expressions of the 8-DOF model."""
    x = ca.SX.sym("x", 6)
    p = ca.SX.sym("p", len(VEHICLE_FIELDS))
    v = dict(zip(VEHICLE_FIELDS, ca.vertsplit(p)))
    k_seat, c_seat, k_front, c_front, k_rear, c_rear = ca.vertsplit(x)
    l_s, l_f, l_r, b_s, b_l, b_r = (v[n] for n in ("l_s", "l_f", "l_r", "b_s", "b_l", "b_r"))

    # Attachment vectors on (z2, z3, z4): a body point at x (rear +) and y (right +) moves by
    # z2 + x z3 + y z4 (Eqs. 35-38 fix the signs).
    seat_mount = (1, -l_s, -b_s)
    corner = {
        "FR": (1, -l_f, b_r),
        "FL": (1, -l_f, -b_l),
        "RL": (1, l_r, -b_l),
        "RR": (1, l_r, b_r),
    }
    wheel_dof = {"FR": 4, "FL": 5, "RL": 6, "RR": 7}
    spring = {"FR": (k_front, c_front), "FL": (k_front, c_front), "RL": (k_rear, c_rear), "RR": (k_rear, c_rear)}
    wheel_mass = {"FR": v["wheel_mass_front"], "FL": v["wheel_mass_front"],
                  "RL": v["wheel_mass_rear"], "RR": v["wheel_mass_rear"]}

    def relative(dof: int, attach: tuple) -> ca.SX:
        # d = u_dof - [0, e, 0 ...]: the element's elongation is d·z.
        d = ca.SX.zeros(8, 1)
        d[dof] = 1
        for j in range(3):
            d[1 + j] = d[1 + j] - attach[j]
        return d

    M = ca.diag(ca.vertcat(v["seat_mass"], v["body_mass"], v["pitch_inertia"], v["roll_inertia"],
                           wheel_mass["FR"], wheel_mass["FL"], wheel_mass["RL"], wheel_mass["RR"]))  # Eq. 11
    K = ca.SX.zeros(8, 8)
    C = ca.SX.zeros(8, 8)
    d_seat = relative(0, seat_mount)
    K += k_seat * (d_seat @ d_seat.T)
    C += c_seat * (d_seat @ d_seat.T)
    stroke_rows = []
    load_z_rows, load_v_rows, load_a_rows = [], [], []
    B_disp = ca.SX.zeros(8, 4)
    B_vel = ca.SX.zeros(8, 4)
    for j, name in enumerate(CORNERS):
        i = wheel_dof[name]
        d = relative(i, corner[name])
        k, c = spring[name]
        K += k * (d @ d.T)
        C += c * (d @ d.T)
        K[i, i] += v["tyre_stiffness"]
        C[i, i] += v["tyre_damping"]
        B_disp[i, j] = v["tyre_stiffness"]  # Eq. 14
        B_vel[i, j] = v["tyre_damping"]
        stroke_rows.append(-d.T)  # f_di = body corner − wheel (Eqs. 35-38)
        load_z_rows.append(k * d.T)  # Eqs. 26-29: F_di = c (ż_w − ż_corner) + k (z_w − z_corner) + m z̈_w
        load_v_rows.append(c * d.T)
        a = ca.SX.zeros(1, 8)
        a[i] = wheel_mass[name]
        load_a_rows.append(a)

    stroke = ca.vertcat(*stroke_rows)
    load_z = ca.vertcat(*load_z_rows)
    load_v = ca.vertcat(*load_v_rows)
    load_a = ca.vertcat(*load_a_rows)

    # Static wheel loads (Eqs. 30-33): wheel, seat and driver masses neglected.
    W = v["body_mass"] * v["g"]
    front, rear = l_r / (l_f + l_r), l_f / (l_f + l_r)
    right, left = b_l / (b_l + b_r), b_r / (b_l + b_r)
    static_load = ca.vertcat(W * front * right, W * front * left, W * rear * left, W * rear * right)
    # Dynamic load factors F_di / G_i, and their mean over the four wheels (the signal of F2, Eq. 25).
    inv_g = 1.0 / static_load
    factor = [load * ca.repmat(inv_g, 1, 8) for load in (load_z, load_v, load_a)]
    mean_factor = [ca.sum1(rows) / 4 for rows in factor]

    matrices = ca.Function("matrices", [x, p], [M, C, K, B_disp, B_vel],
                           ["x", "p"], ["M", "C", "K", "B_disp", "B_vel"])
    outputs = ca.Function("outputs", [x, p], [stroke, load_z, load_v, load_a, static_load, *factor, *mean_factor],
                          ["x", "p"], ["stroke", "load_z", "load_v", "load_a", "static_load", "factor_z", "factor_v",
                                       "factor_a", "mean_factor_z", "mean_factor_v", "mean_factor_a"])
    return SymbolicModel(x, p, M, C, K, B_disp, B_vel, stroke, load_z, load_v, load_a, static_load, *factor,
                         *mean_factor, matrices, outputs)


def check_linear(vehicle: "Vehicle", analysis: str) -> "Vehicle":
    """Refuse a nonlinear vehicle in an analysis that holds only for the linear car."""
    if not vehicle.is_linear:
        active = [n for n in ELEMENT_FIELDS if getattr(vehicle, n) != ELEMENT_DEFAULTS[n]]
        raise InputError("vehicle", ", ".join(f"{n}={getattr(vehicle, n)}" for n in active),
                         f"the linear car for {analysis} (a nonlinear vehicle runs in the time domain, "
                         "engine 'nonlinear')")
    return vehicle


@dataclass(frozen=True)
class SystemMatrices:
    """Numeric model matrices for a batch of designs, evaluated from :func:`symbolic_model`.

    Attributes
    ----------
    designs : ndarray, shape (n, 6)
    M, C, K : ndarray, shape (n, 8, 8), kg / N s/m / N/m (rotational rows in kg m², ...)
    B_disp, B_vel : ndarray, shape (n, 8, 4), N/m and N s/m
    stroke : ndarray, shape (n, 4, 8), maps z to relative displacements f_d (m)
    load_z, load_v, load_a : ndarray, shape (n, 4, 8), map z, ż, z̈ to dynamic wheel loads (N)
    static_load : ndarray, shape (n, 4), N
    factor_z, factor_v, factor_a : ndarray, shape (n, 4, 8), map z, ż, z̈ to F_di / G_i
    mean_factor_z, mean_factor_v, mean_factor_a : ndarray, shape (n, 1, 8), map z, ż, z̈ to the
        four-wheel mean load factor (the signal of F2)
    static_stroke : ndarray, shape (n, 4), m; the stroke of the laden rest position from the unladen
        one (0 without a payload): the DOFs z are measured from the laden rest position
    static_stop_force : ndarray, shape (n, 4), N; the stops' force at rest, in the element law's sign
        (0 unless a payload puts a corner on its stop)

    With a payload, ``static_load`` holds the laden static loads of :func:`laden_statics` and the
    load-factor rows divide by them.
    """

    designs: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B_disp: np.ndarray
    B_vel: np.ndarray
    stroke: np.ndarray
    load_z: np.ndarray
    load_v: np.ndarray
    load_a: np.ndarray
    static_load: np.ndarray
    factor_z: np.ndarray
    factor_v: np.ndarray
    factor_a: np.ndarray
    mean_factor_z: np.ndarray
    mean_factor_v: np.ndarray
    mean_factor_a: np.ndarray
    static_stroke: np.ndarray
    static_stop_force: np.ndarray

    @property
    def n_designs(self) -> int:
        return self.designs.shape[0]

    def __getitem__(self, index: "slice | np.ndarray") -> "SystemMatrices":
        """The matrices of a slice of the designs (views, no copies) or of an index array (copies)."""
        if not isinstance(index, (slice, np.ndarray)):
            raise TypeError("SystemMatrices takes a slice or an index array of designs")
        return SystemMatrices(*(getattr(self, f.name)[index] for f in dataclasses.fields(self)))


def corner_rates(designs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each corner's spring (N/m) and damping (N s/m) from design vectors (D, 6), shapes (D, 4): FR, FL
    share the front axle's, RL, RR the rear's."""
    x = np.asarray(designs, dtype=float)
    return (np.stack([x[:, 2], x[:, 2], x[:, 4], x[:, 4]], axis=1),
            np.stack([x[:, 3], x[:, 3], x[:, 5], x[:, 5]], axis=1))


def corner_elements(system: SystemMatrices, vehicle: "Vehicle") -> tuple[np.ndarray, ...]:
    """The model split at its corners: what the suspension elements and tyres leave, and theirs.

    Returns C₀, K₀ (D, 8, 8): the model without the four suspension elements and tyres (the seat
    element); the s_iᵀ s_i of each corner's stroke row (D, 4, 8, 8); and each corner's spring and
    damping k, c (D, 4) from the design (FR, FL front; RL, RR rear).
    """
    k, c = corner_rates(system.designs)
    outer = np.einsum("dij,dik->dijk", system.stroke, system.stroke)
    wheels = np.zeros((8, 8))
    wheels[np.arange(4, 8), np.arange(4, 8)] = 1.0
    C0 = system.C - np.einsum("di,dijk->djk", c, outer) - vehicle.tyre_damping * wheels
    K0 = system.K - np.einsum("di,dijk->djk", k, outer) - vehicle.tyre_stiffness * wheels
    return C0, K0, outer, k, c


@functools.lru_cache(maxsize=32)
def _mapped(name: str, n: int):
    """``symbolic_model().<name>`` mapped over n designs with dense outputs, and a CasADi
    FunctionBuffer over the map, which writes into numpy arrays directly: converting the outputs
    of a call (CasADi DMs) went through Python lists and took 6 times as long as the evaluation
    (20 designs: 0.86 ms against 0.14 ms). Building a map costs more than calling it, so it is
    kept; the lock serializes threads over the one buffer."""
    fun = getattr(symbolic_model(), name)
    inputs = [ca.MX.sym(fun.name_in(i), fun.sparsity_in(i)) for i in range(fun.n_in())]
    dense = ca.Function(name, inputs, [ca.densify(o) for o in fun.call(inputs)])
    buffer, trigger = dense.map(n).buffer()
    return fun, buffer, trigger, threading.Lock()


def _evaluate_mapped(name: str, designs: np.ndarray, vehicle: Vehicle) -> list[np.ndarray]:
    """The outputs of ``symbolic_model().<name>`` for each design, as arrays (n, rows, cols)."""
    n = designs.shape[0]
    fun, buffer, trigger, lock = _mapped(name, n)
    x = np.ascontiguousarray(designs, dtype=float)  # (n, 6) in C order is the map's (6, n) in CasADi's
    p = np.ascontiguousarray(np.broadcast_to(vehicle.to_array(), (n, len(VEHICLE_FIELDS))))
    result = [np.empty((n, fun.size2_out(i), fun.size1_out(i))) for i in range(fun.n_out())]  # column-major
    with lock:
        buffer.set_arg(0, memoryview(x))
        buffer.set_arg(1, memoryview(p))
        for i, out in enumerate(result):
            buffer.set_res(i, memoryview(out))
        trigger()
    return [out.transpose(0, 2, 1) for out in result]


def system_matrices(designs: Design | Sequence[Design] | np.ndarray,
                    vehicle: Vehicle | None = None, elements: np.ndarray | None = None) -> SystemMatrices:
    """Evaluate the symbolic model for one design or a batch.

    Parameters
    ----------
    designs : Design, sequence of Design, or array_like, shape (n, 6) or (6,)
        Design vectors in :data:`DESIGN_NAMES` order, SI units.
    vehicle : Vehicle, optional
        Fixed parameters; default :class:`Vehicle` (). With a payload, the model of the laden car
        about its laden rest position (:func:`laden_statics`).
    elements : ndarray, shape (n, 9), optional
        Per-design element parameters (:func:`vehicle_batch`), for the laden rest position on stops.
    """
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    M, C, K, Bd, Bv = _evaluate_mapped("matrices", x, vehicle)
    stroke, lz, lv, la, g, *factors = _evaluate_mapped("outputs", x, vehicle)
    check_dynamics(x, M, K)
    zero = np.zeros((x.shape[0], 4))
    if not vehicle.payload:
        return SystemMatrices(x, M, C, K, Bd, Bv, stroke, lz, lv, la, g[:, :, 0], *factors, zero, zero.copy())
    statics = _equilibrium(x, vehicle, K, stroke, elements)
    G = statics.corner_loads
    inv_g = (1.0 / G)[:, :, None]
    fz, fv, fa = lz * inv_g, lv * inv_g, la * inv_g
    return SystemMatrices(x, M, C, K, Bd, Bv, stroke, lz, lv, la, G, fz, fv, fa,
                          *(f.sum(axis=1, keepdims=True) / 4 for f in (fz, fv, fa)),  # the mean of Eq. 25
                          statics.static_stroke, statics.stop_force)


def _equilibrium(x: np.ndarray, vehicle: Vehicle, K: np.ndarray, stroke: np.ndarray,
                 elements: np.ndarray | None) -> Statics:
    """The laden rest position of designs x on ``vehicle`` (with a payload), from its matrices."""
    unladen = vehicle.unladen()
    G0 = _evaluate_mapped("outputs", x[:1], unladen)[4][0, :, 0]  # Eqs. 30-33 of the unladen car
    springs = corner_rates(x)[0]
    q = np.tile(vehicle.element_array()[:8], (x.shape[0], 1)) if elements is None else elements[:, :8]
    return static_equilibrium(K, stroke, springs, G0, payload_force(vehicle.payload, vehicle.body_mass, vehicle.g),
                              np.ascontiguousarray(q, dtype=float), mass=vehicle.laden_mass,
                              cg=centre_of_gravity(vehicle.body_mass, vehicle.payload), corners=CORNERS)


def laden_statics(designs: Design | Sequence[Design] | np.ndarray, vehicle: Vehicle | None = None,
                  elements: np.ndarray | None = None) -> Statics:
    """The static equilibrium of designs on ``vehicle``: corner loads, deflections and stop preloads
    (:class:`workbench.statics.Statics`; the unladen car's loads are Eqs. 30-33 and its changes zero)."""
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    M, C, K, *_ = _evaluate_mapped("matrices", x, vehicle)
    stroke = _evaluate_mapped("outputs", x, vehicle)[0]
    check_dynamics(x, M, K)
    return _equilibrium(x, vehicle, K, stroke, elements)


#: Natural frequencies outside this band (Hz) mean a vanishing or absurd mass or spring: refused.
VALID_FREQUENCY_BAND = (1e-3, 1e4)


class NearSingularError(InputError):
    """A design or vehicle whose dynamics are numerically degenerate (refused, with the reason)."""


def _undamped_modes(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ω² (NaN where K is not finite) and the natural frequencies (Hz) of each design, shape (n, 8)."""
    with np.errstate(all="ignore"):
        d = 1.0 / np.sqrt(np.einsum("nii->ni", M))  # M is diagonal: M^-1/2 K M^-1/2 has the same modes
        A = K * d[:, :, None] * d[:, None, :]
        finite = np.all(np.isfinite(A), axis=(1, 2))  # a huge parameter can overflow K to inf
        omega2 = np.full(K.shape[:2], np.nan)
        if finite.any():
            omega2[finite] = np.linalg.eigvalsh(A[finite])
        return omega2, np.sqrt(np.abs(omega2)) / (2 * np.pi)


def highest_natural_frequency(system: SystemMatrices) -> float:
    """The highest undamped natural frequency over a batch, Hz (the wheel hop on the paper's car)."""
    return float(np.nanmax(_undamped_modes(system.M, system.K)[1]))


def check_dynamics(designs: np.ndarray, M: np.ndarray, K: np.ndarray) -> None:
    """Refuse near-singular dynamics: every natural frequency must lie in :data:`VALID_FREQUENCY_BAND`.

    A mass or spring that is positive but vanishing (or enormous) passes field validation yet
    makes K or M nearly singular: its mode goes to 0 or to infinity, and time integration or the
    periodic steady state would return numbers without meaning.
    """
    omega2, f = _undamped_modes(M, K)
    lo, hi = VALID_FREQUENCY_BAND
    bad = ~np.all(np.isfinite(f) & (omega2 > 0) & (f >= lo) & (f <= hi), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        fi = f[i][np.isfinite(f[i])]
        found = f"natural frequencies {fi.min():.3g} to {fi.max():.3g} Hz" if fi.size else "non-finite matrices"
        raise NearSingularError(
            "model dynamics", f"{found} for design {dict(zip(DESIGN_NAMES, designs[i].tolist()))}",
            f"every natural frequency in [{lo:g}, {hi:g}] Hz (a vanishing or absurd mass or spring of the "
            "design or the vehicle)")

