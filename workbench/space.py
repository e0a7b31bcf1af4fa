"""The design space of a study: the six suspension variables and, optionally, vehicle fields.

A study may search vehicle parameters beside the paper's six (``[design.bounds]`` with a
:class:`~workbench.vehicle.Vehicle` field name, for example ``damper_ratio = [1, 4]``). A design
vector then has ``6 + m`` entries, in :attr:`DesignSpace.names` order: the six of
:data:`~workbench.vehicle.DESIGN_NAMES`, then the vehicle variables in file order. Each vector
stands for a suspension :class:`~workbench.vehicle.Design` on the study's vehicle with those
fields replaced. The reference value of a vehicle variable is the study's ``[vehicle]`` value.

With a controller (a study's ``[controller]``, :mod:`workbench.control`), its parameters may be design
variables too (``c_sky = [1000, 8000]``): they follow the vehicle variables in the vector, and
:meth:`DesignSpace.controllers` gives each design its controller. A semi-active damper replaces the
corner damper, so the six's ``c_front`` and ``c_rear`` keep a meaning: each axle's largest damping, the
damper's size (``c_max_front``, ``c_max_rear``); its smallest is the controller's ``c_min``. With an
active suspension they stay the passive dampers beside the actuators.

Vehicle variables among the nonlinear elements (damper ratio, knee, stops) keep designs in one
batch: they share the linear model and the engines take per-design element parameters
(:func:`workbench.vehicle.vehicle_batch`). A variable of the linear model (a mass, the tyre
stiffness, the geometry) gives each design its own model: :meth:`DesignSpace.groups` splits a
batch into designs that share one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from workbench.control import CONTROLLER_UNITS, Controller
from workbench.curves import CURVE_FIELDS
from workbench.errors import InputError, one_of
from workbench.vehicle import (
    ALL_VEHICLE_FIELDS, DESIGN_NAMES, DESIGN_UNITS, ELEMENT_FIELDS, VEHICLE_FIELDS, Design, DesignBounds, Vehicle,
)

#: Vehicle fields that may be design variables: every numeric field (not ``tyre_contact`` nor a curve).
VARIABLE_FIELDS: tuple[str, ...] = tuple(f for f in ALL_VEHICLE_FIELDS if f != "tyre_contact" and f not in CURVE_FIELDS)
#: Units of the vehicle fields, for tables and axes.
VEHICLE_UNITS: dict[str, str] = {
    "seat_mass": "kg", "body_mass": "kg", "pitch_inertia": "kg m²", "roll_inertia": "kg m²",
    "wheel_mass_front": "kg", "wheel_mass_rear": "kg", "tyre_stiffness": "N/m", "tyre_damping": "N s/m",
    "l_s": "m", "l_f": "m", "l_r": "m", "b_s": "m", "b_l": "m", "b_r": "m", "g": "m/s²",
    "damper_ratio": "-", "damper_knee_velocity": "m/s", "damper_knee_slope": "-", "bump_gap": "m",
    "bump_stiffness": "N/m", "bump_stiffness_cubic": "N/m³", "rebound_gap": "m", "rebound_stiffness": "N/m",
}


def check_variable_bounds(name: str, lo: float, hi: float) -> None:
    """Refuse the bounds of a searched vehicle field unless 0 < lower < upper, finite (the search scales
    the variables logarithmically)."""
    if not 0 < lo < hi or not np.isfinite(hi):
        raise InputError(f"bounds.{name}", [lo, hi], "0 < lower < upper, finite (the search scales the variables "
                         "logarithmically)")


@dataclass(frozen=True)
class DesignSpace:
    """The variables a study searches, with their box bounds.

    Attributes
    ----------
    bounds : DesignBounds; of the six suspension variables
    vehicle_variables : tuple of (name, lower, upper); the vehicle fields searched, in file order
    controller : Controller or None; the study's controller at its reference parameters
    controller_variables : tuple of (name, lower, upper); the controller's parameters searched, in file order
    """

    bounds: DesignBounds = DesignBounds()
    vehicle_variables: tuple[tuple[str, float, float], ...] = ()
    controller: Controller | None = None
    controller_variables: tuple[tuple[str, float, float], ...] = ()

    def __post_init__(self) -> None:
        seen = set()
        for name, lo, hi in self.vehicle_variables:
            if name not in VARIABLE_FIELDS:
                raise InputError("design variable", name, one_of(DESIGN_NAMES + VARIABLE_FIELDS, name))
            if name in seen:
                raise InputError("design variable", name, "each vehicle field once")
            seen.add(name)
            check_variable_bounds(name, lo, hi)
        for name, lo, hi in self.controller_variables:
            if self.controller is None:
                raise InputError("design variable", name, "a controller's parameter, with a [controller]")
            if name not in self.controller.searchable():
                raise InputError("design variable", name, f"a searchable parameter of {self.controller.law}: "
                                 + one_of(self.controller.searchable(), name))
            if name in seen:
                raise InputError("design variable", name, "each controller parameter once")
            seen.add(name)
            check_variable_bounds(name, lo, hi)

    @property
    def names(self) -> tuple[str, ...]:
        return DESIGN_NAMES + tuple(v[0] for v in self.vehicle_variables + self.controller_variables)

    @property
    def units(self) -> tuple[str, ...]:
        return (DESIGN_UNITS + tuple(VEHICLE_UNITS[v[0]] for v in self.vehicle_variables)
                + tuple(CONTROLLER_UNITS[v[0]] for v in self.controller_variables))

    @property
    def n_var(self) -> int:
        return 6 + len(self.vehicle_variables) + len(self.controller_variables)

    @property
    def lower(self) -> np.ndarray:
        return np.array(self.bounds.lower + tuple(v[1] for v in self.vehicle_variables + self.controller_variables))

    @property
    def upper(self) -> np.ndarray:
        return np.array(self.bounds.upper + tuple(v[2] for v in self.vehicle_variables + self.controller_variables))

    @property
    def has_vehicle_variables(self) -> bool:
        return bool(self.vehicle_variables)

    @property
    def elements_only(self) -> bool:
        """Whether every vehicle variable is a nonlinear-element field (one linear model for all designs)."""
        return all(v[0] in ELEMENT_FIELDS for v in self.vehicle_variables)

    def vector(self, design: Design, vehicle: Vehicle) -> np.ndarray:
        """The design vector of a suspension design on a vehicle (and the controller's reference
        parameters), shape (n_var,)."""
        return np.concatenate([design.to_array(), [float(getattr(vehicle, v[0])) for v in self.vehicle_variables],
                               [float(getattr(self.controller, v[0])) for v in self.controller_variables]])

    def check(self, X: np.ndarray) -> np.ndarray:
        """``X`` as an (n, n_var) array, or an error naming the shape expected."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.ndim != 2 or X.shape[1] != self.n_var:
            raise InputError("designs", f"array of shape {X.shape}", f"shape (n, {self.n_var}): " + ", ".join(self.names))
        return X

    def vehicle_of(self, x: np.ndarray, vehicle: Vehicle) -> Vehicle:
        """The vehicle of one design vector: ``vehicle`` with the searched fields replaced."""
        if not self.vehicle_variables:
            return vehicle
        return vehicle.replace(**{v[0]: float(value) for v, value in zip(self.vehicle_variables, x[6:])})

    def controller_of(self, x: np.ndarray) -> Controller | None:
        """The controller of one design vector: the study's with the searched parameters replaced and, for a
        semi-active damper, each axle's largest damping the design's c_front and c_rear (module docstring)."""
        if self.controller is None:
            return None
        x = np.asarray(x, dtype=float).ravel()
        first = 6 + len(self.vehicle_variables)
        changes = {v[0]: float(value) for v, value in zip(self.controller_variables, x[first:])}
        if self.controller.semi_active:
            changes.update(c_max_front=float(x[DESIGN_NAMES.index("c_front")]),
                           c_max_rear=float(x[DESIGN_NAMES.index("c_rear")]))
        return self.controller.replace(**changes)

    def controllers(self, X: np.ndarray) -> "tuple[Controller, ...] | None":
        """One controller per design vector of X (n, n_var); None for a passive study."""
        if self.controller is None:
            return None
        return tuple(self.controller_of(x) for x in self.check(X))

    def split(self, X: np.ndarray, vehicle: Vehicle) -> tuple[np.ndarray, "Vehicle | list[Vehicle]"]:
        """Suspension designs (n, 6) and the vehicle: one, or one per design (vehicle variables)."""
        X = self.check(X)
        if not self.vehicle_variables:
            return X[:, :6], vehicle
        return X[:, :6], [self.vehicle_of(x, vehicle) for x in X]

    def groups(self, X: np.ndarray, vehicle: Vehicle) -> Iterator[tuple[np.ndarray, np.ndarray, "Vehicle | list[Vehicle]"]]:
        """``(indices, designs, vehicle)`` of the batches the engines take together: one batch unless a
        variable of the linear model is searched, then one per distinct linear model (in first-seen order)."""
        X6, vehicles = self.split(X, vehicle)
        if isinstance(vehicles, Vehicle) or self.elements_only:
            yield np.arange(len(X6)), X6, vehicles
            return
        keys: dict[tuple, list[int]] = {}
        for i, v in enumerate(vehicles):
            keys.setdefault(tuple(getattr(v, n) for n in VEHICLE_FIELDS), []).append(i)
        for rows in keys.values():
            idx = np.array(rows)
            yield idx, X6[idx], [vehicles[i] for i in rows]

    def to_dict(self, x: np.ndarray) -> dict[str, float]:
        """A design vector by name."""
        return dict(zip(self.names, map(float, np.asarray(x, dtype=float).ravel())))

    def bounds_dict(self) -> dict[str, list[float]]:
        return {n: [float(lo), float(hi)] for n, lo, hi in zip(self.names, self.lower, self.upper)}

    def out_of_bounds(self, x: np.ndarray) -> tuple[str, ...]:
        x = np.asarray(x, dtype=float).ravel()
        return tuple(n for n, v, lo, hi in zip(self.names, x, self.lower, self.upper) if not lo <= v <= hi)

    def cli_options(self, x: np.ndarray) -> str:
        """Design vector ``x`` as the options ``workbench evaluate`` reads back: ``--design NAME=VALUE,...``, the
        searched vehicle fields as ``--vehicle NAME=VALUE,...`` and a controlled study's controller as
        ``--controller LAW:NAME=VALUE,...``; every value printed to round-trip exactly (the study's fixed car is
        its file's, not repeated here)."""
        x = np.asarray(x, dtype=float).ravel()
        text = "--design " + ",".join(f"{n}={float(v)!r}" for n, v in zip(DESIGN_NAMES, x[:6]))
        if self.vehicle_variables:
            text += " --vehicle " + ",".join(f"{v[0]}={float(value)!r}"
                                             for v, value in zip(self.vehicle_variables, x[6:]))
        controller = self.controller_of(x)
        if controller is not None:
            values = {k: v for k, v in controller.to_dict().items() if k != "law" and v is not None}
            text += f" --controller {controller.law}:" + ",".join(f"{k}={float(v)!r}" for k, v in values.items())
        return text

    def at_bounds(self, x: np.ndarray) -> dict[str, str]:
        """The variables of design vector ``x`` on a bound of the box ('lower' or 'upper'; within 1e-9 of the
        range, the search's clipping puts a design exactly there): where the search wanted to go further."""
        x = np.asarray(x, dtype=float).ravel()
        tol = 1e-9 * (self.upper - self.lower)
        return {n: "lower" if v <= lo + t else "upper" for n, v, lo, hi, t in
                zip(self.names, x, self.lower, self.upper, tol) if v <= lo + t or v >= hi - t}
