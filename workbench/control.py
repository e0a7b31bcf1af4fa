"""Controlled suspensions: the semi-active damper laws and the active LQR law, each a frozen settings
object (:class:`Skyhook`, :class:`OnOff`, :class:`Groundhook`, :class:`Hybrid`, :class:`ADD`, :class:`LQR`);
docs/method.md "Controlled suspensions".

Conventions (those of the nonlinear car): the stroke f = z_corner − z_wheel (> 0 in extension), its rate
v = v_b − v_w, v_b the body corner's absolute vertical velocity and v_w the wheel's; a corner's tension S
acts −S on the body corner and +S on the wheel. A controller replaces the corner damper only: S = spring(f)
+ stops(f) + F.

**Semi-active.** The damper tension is F = c·v with c within [c_min, c_max], so F·v ≥ 0 on every sample.
The command is c_cmd = clip(F*/v, c_min, c_max) (equivalently F = clip(F*, c_min v, c_max v) in either
order), with the desired tension F* of the law (:func:`semi_active_command`, the one source the kernels
compile). The controller samples the car once a step: the command is computed from the last step's state
(the ADD law's body acceleration is the last step's, which breaks the algebraic loop), follows the
actuator's first-order lag c ← c_cmd + (c − c_cmd)·exp(−dt/τ) and is held over the step, in which the
stroke rate of the step itself gives the tension F = c·v (a zero-order hold, as a controller running at
the step rate).

**Active.** :class:`LQR` is full-state feedback on the car's states and the road heights at the wheels
(:mod:`workbench.lqr`), the actuator in parallel with the spring and the passive damper, saturated at
|u| ≤ f_max in the time domain.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar, Mapping

import numpy as np

from workbench.errors import InputError, one_of, require_nonnegative, require_positive

__all__ = ["Controller", "SemiActive", "Skyhook", "OnOff", "Groundhook", "Hybrid", "ADD", "LQR", "LAWS",
           "CONTROLLER_UNITS", "semi_active_command", "controller_from_mapping", "parse_controller",
           "controller_batch", "PASSIVE_CODE", "LQR_CODE", "CORNER_PARAMETERS"]

#: The kernels' law codes: 0 the passive damper, 1 to 4 the semi-active laws read by
#: :func:`semi_active_command`, 5 the LQR.
PASSIVE_CODE, HYBRID_CODE, ON_OFF_CODE, ADD_CODE, LQR_CODE = 0, 1, 2, 3, 5
#: Entries of a corner's parameter row in the kernels (:meth:`Controller.corner_rows`).
CORNER_PARAMETERS = ("c_min", "c_max", "c_sky", "c_ground", "alpha", "decay", "f_max", "law")


def semi_active_command(law, v, v_b, v_w, a_b, c_min, c_max, c_sky, c_ground, alpha):
    """The commanded damping coefficient c_cmd (N s/m) of a semi-active law at stroke rate v, body corner
    velocity v_b, wheel velocity v_w and body corner acceleration a_b (SI units, z upwards).

    ``law`` 1 (hybrid): F* = α c_sky v_b − (1 − α) c_ground v_w, so α = 1 is the continuous skyhook and
    α = 0 the groundhook; 2 (on-off skyhook): c_max where v_b·v > 0, else c_min; 3 (ADD, Savaresi):
    c_max where a_b·v > 0, else c_min. The continuous laws give c = clip(F*/v, c_min, c_max), and c_min
    at v = 0, where every c gives F = 0."""
    if law == 2:
        return c_max if v_b * v > 0.0 else c_min
    if law == 3:
        return c_max if a_b * v > 0.0 else c_min
    if v == 0.0:
        return c_min
    c = (alpha * c_sky * v_b - (1.0 - alpha) * c_ground * v_w) / v
    return c_min if c < c_min else (c_max if c > c_max else c)


#: Units of every controller parameter, for tables, axes and the design space.
CONTROLLER_UNITS: dict[str, str] = {
    "c_min": "N s/m", "c_max": "N s/m", "c_min_front": "N s/m", "c_min_rear": "N s/m", "c_max_front": "N s/m",
    "c_max_rear": "N s/m", "c_sky": "N s/m", "c_ground": "N s/m", "alpha": "-", "tau": "s",
    "tyre": "-", "stroke": "-", "force": "-", "f_max": "N", "road_wavenumber": "cycles/m"}


@dataclass(frozen=True)
class Controller:
    """What every controller has: its law's name (``law``) and its parameters by name (``to_dict``)."""

    law: ClassVar[str] = ""
    code: ClassVar[int] = PASSIVE_CODE

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(self))

    def to_dict(self) -> dict:
        return {"law": self.law, **{n: getattr(self, n) for n in self.parameters}}

    def replace(self, **changes) -> "Controller":
        unknown = [n for n in changes if n not in self.parameters]
        if unknown:
            raise InputError(f"controller {self.law}", unknown[0], one_of(self.parameters, unknown[0]))
        return dataclasses.replace(self, **changes)

    @property
    def semi_active(self) -> bool:
        return isinstance(self, SemiActive)

    @classmethod
    def searchable(cls) -> tuple[str, ...]:
        """The parameters a study may search (``[design.bounds]``, :mod:`workbench.space`)."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def describe(self) -> str:
        return f"{self.law}(" + ", ".join(f"{n}={_short(getattr(self, n))}" for n in self.parameters
                                         if getattr(self, n) is not None) + ")"


def _short(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


@dataclass(frozen=True)
class SemiActive(Controller):
    """A continuously variable damper: c(t) within [c_min, c_max] (N s/m; per axle with ``c_min_front``,
    ``c_min_rear``, ``c_max_front``, ``c_max_rear``, which take precedence) following its command with the
    time constant ``tau`` (s; 0: ideal)."""

    c_min: float = 500.0
    c_max: float = 5000.0
    c_min_front: float | None = None
    c_min_rear: float | None = None
    c_max_front: float | None = None
    c_max_rear: float | None = None
    tau: float = 0.0

    def __post_init__(self):
        for name in ("c_min", "c_max", "c_min_front", "c_min_rear", "c_max_front", "c_max_rear"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, require_nonnegative(f"{self.law}.{name}", getattr(self, name)))
        object.__setattr__(self, "tau", require_nonnegative(f"{self.law}.tau", self.tau))
        for axle in ("front", "rear"):
            lo, hi = self.damping_range(axle)
            if lo > hi:
                raise InputError(f"{self.law}.c_max_{axle}", hi, f"at least c_min_{axle} = {lo:g} N s/m")
        for name in self._gains:
            object.__setattr__(self, name, require_nonnegative(f"{self.law}.{name}", getattr(self, name)))

    _gains: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def searchable(cls) -> tuple[str, ...]:
        """The smallest damping, the lag and the law's gains: in a study each axle's largest damping is the
        design's c_front or c_rear (:mod:`workbench.space`)."""
        return ("c_min", "c_min_front", "c_min_rear", "tau") + cls._gains

    def damping_range(self, axle: str) -> tuple[float, float]:
        """(c_min, c_max) of an axle ('front' or 'rear'), N s/m."""
        lo, hi = getattr(self, f"c_min_{axle}"), getattr(self, f"c_max_{axle}")
        return (self.c_min if lo is None else lo), (self.c_max if hi is None else hi)

    def _law_row(self) -> tuple[float, float, float, int]:
        """(c_sky, c_ground, alpha, code) of :func:`semi_active_command`."""
        return 0.0, 0.0, 1.0, self.code

    def corner_rows(self, dt: float) -> np.ndarray:
        """The kernels' parameter rows of the four corners FR, FL, RL, RR, (4, 8), in
        :data:`CORNER_PARAMETERS` order."""
        c_sky, c_ground, alpha, code = self._law_row()
        decay = float(np.exp(-dt / self.tau)) if self.tau > 0 else 0.0
        rows = np.empty((4, len(CORNER_PARAMETERS)))
        for i, axle in enumerate(("front", "front", "rear", "rear")):
            lo, hi = self.damping_range(axle)
            rows[i] = (lo, hi, c_sky, c_ground, alpha, decay, np.inf, code)
        return rows


@dataclass(frozen=True)
class Hybrid(SemiActive):
    """Hybrid skyhook-groundhook: F* = α c_sky v_b − (1 − α) c_ground v_w, clipped into the damper's range."""

    law: ClassVar[str] = "hybrid"
    code: ClassVar[int] = HYBRID_CODE
    _gains: ClassVar[tuple[str, ...]] = ("c_sky", "c_ground", "alpha")
    c_sky: float = 4000.0
    c_ground: float = 2000.0
    alpha: float = 0.5

    def __post_init__(self):
        super().__post_init__()
        if not 0.0 <= self.alpha <= 1.0:
            raise InputError(f"{self.law}.alpha", self.alpha, "a number in [0, 1]")

    def _law_row(self):
        return self.c_sky, self.c_ground, self.alpha, self.code


@dataclass(frozen=True)
class Skyhook(SemiActive):
    """Continuous clipped skyhook (Karnopp): F* = c_sky v_b, the force of a damper c_sky from the body
    corner to the inertial frame, clipped into the damper's range."""

    law: ClassVar[str] = "skyhook"
    code: ClassVar[int] = HYBRID_CODE
    _gains: ClassVar[tuple[str, ...]] = ("c_sky",)
    c_sky: float = 4000.0

    def _law_row(self):
        return self.c_sky, 0.0, 1.0, self.code


@dataclass(frozen=True)
class OnOff(SemiActive):
    """On-off skyhook: c_max where v_b·v > 0 (the damper pushes the body towards rest), else c_min."""

    law: ClassVar[str] = "on-off"
    code: ClassVar[int] = ON_OFF_CODE


@dataclass(frozen=True)
class Groundhook(SemiActive):
    """Groundhook: F* = −c_ground v_w, the force of a damper c_ground from the wheel to the inertial frame,
    clipped into the damper's range."""

    law: ClassVar[str] = "groundhook"
    code: ClassVar[int] = HYBRID_CODE
    _gains: ClassVar[tuple[str, ...]] = ("c_ground",)
    c_ground: float = 2000.0

    def _law_row(self):
        return 0.0, self.c_ground, 0.0, self.code


@dataclass(frozen=True)
class ADD(SemiActive):
    """Acceleration-driven damping (Savaresi et al. 2005): c_max where the body corner's acceleration and
    the stroke rate have the same sign, else c_min (the last step's acceleration)."""

    law: ClassVar[str] = "add"
    code: ClassVar[int] = ADD_CODE


@dataclass(frozen=True)
class LQR(Controller):
    """Active suspension by the linear-quadratic regulator (:mod:`workbench.lqr`): u = −K [z; ż; r], the
    actuator tension u_i at each corner in parallel with the spring and the design's damper.

    The gain minimises the mean of z̈_seat² + ``tyre`` Σ(ΔF_t,i/G_i)² + ``stroke`` Σ(f_i / 0.1 m)²
    + ``force`` Σ(u_i / 1 kN)², with each wheel's road height a first-order filter of corner wavenumber
    ``road_wavenumber`` (cycles/m; ω₀ = 2π n₀ V, ISO 8608's waviness 2 has a white road velocity). The
    time domain saturates the force at |u| ≤ ``f_max`` (N); the frequency domain is the unsaturated loop."""

    law: ClassVar[str] = "lqr"
    code: ClassVar[int] = LQR_CODE
    tyre: float = 10.0
    stroke: float = 1.0
    force: float = 0.1
    f_max: float = 3000.0
    road_wavenumber: float = 0.01

    def __post_init__(self):
        for name in ("tyre", "stroke"):
            object.__setattr__(self, name, require_nonnegative(f"lqr.{name}", getattr(self, name)))
        for name in ("force", "f_max", "road_wavenumber"):
            object.__setattr__(self, name, require_positive(f"lqr.{name}", getattr(self, name)))

    def corner_rows(self, dt: float) -> np.ndarray:
        rows = np.zeros((4, len(CORNER_PARAMETERS)))
        rows[:, 6], rows[:, 7] = self.f_max, self.code
        return rows


#: Every law by the name the CLI and the study files use.
LAWS: dict[str, type[Controller]] = {c.law: c for c in (Skyhook, OnOff, Groundhook, Hybrid, ADD, LQR)}


def controller_from_mapping(values: Mapping, where: str = "controller") -> Controller:
    """A controller from ``{'law': name, parameter: value, ...}`` (a study file's [controller], the JSON)."""
    values = dict(values)
    law = values.pop("law", None)
    if law not in LAWS:
        raise InputError(f"{where}.law", law, one_of(tuple(LAWS), law))
    kind = LAWS[law]
    names = tuple(f.name for f in dataclasses.fields(kind))
    for name in values:
        if name not in names:
            raise InputError(f"{where}.{name}", values[name], f"a parameter of {law}: " + one_of(names, name))
    return kind(**values)


def parse_controller(text: str) -> Controller:
    """A controller from the CLI's ``LAW[:key=value,...]``, for example ``skyhook:c_sky=3000,c_max=4000``."""
    law, _, rest = str(text).partition(":")
    values: dict = {"law": law.strip()}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, sep, value = item.partition("=")
        if not sep:
            raise InputError("--controller", item, "key=value pairs after the law, e.g. skyhook:c_sky=3000")
        try:
            values[key.strip()] = float(value)
        except ValueError:
            raise InputError(f"--controller {key.strip()}", value, "a number") from None
    return controller_from_mapping(values, "--controller")


def controller_batch(controller: "Controller | list[Controller] | tuple | None", n_designs: int
                     ) -> "tuple[Controller, ...] | None":
    """One controller per design (the same law), from one or a sequence of them; None for the passive car."""
    if controller is None:
        return None
    batch = (controller,) * n_designs if isinstance(controller, Controller) else tuple(controller)
    if len(batch) != n_designs or not all(isinstance(c, Controller) for c in batch):
        raise InputError("controller", controller, f"a workbench controller, or one per design ({n_designs})")
    if len({type(c) for c in batch}) > 1:
        raise InputError("controller", ", ".join(sorted({c.law for c in batch})), "one law for every design")
    return batch
