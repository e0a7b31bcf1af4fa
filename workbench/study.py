"""Declarative study files (TOML): what to optimise and how. Data only, never code.

Loading parses the file with :mod:`tomllib` (which executes nothing) and validates every key
against :data:`workbench.schema.SCHEMA`. An unknown key, a wrong type, a value out of range, inverted bounds or
a missing required value raises :class:`StudyError`, naming the key path and the file.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from workbench.conditions import Condition, Mission
from workbench.control import Controller, controller_from_mapping
from workbench.errors import InputError, PlausibilityWarning, one_of, require_fits
from workbench.road import Road, RoadEvent
import numpy as np

from workbench.settings import Conventions
from workbench.space import VARIABLE_FIELDS, DesignSpace, check_variable_bounds
from workbench.newmark import check_time_step
from workbench.statics import as_payloads
from workbench.model import laden_statics, system_matrices
from workbench.vehicle import DESIGN_NAMES, VEHICLE_FIELDS, Design, DesignBounds, Vehicle
from workbench.vehiclefile import with_vehicle_file
from workbench.constraints import Constraint, TIME_ONLY_QUANTITIES, parse_constraint
from workbench.schema import (
    APPLIES, CONDITION_SCHEMA, REQUIRED, REQUIRED_SECTIONS, SCHEMA, StudyError, _CONDITIONS, _check, read_toml,
)


@dataclass(frozen=True)
class Study:
    """A validated study. ``settings`` holds every section with defaults filled in."""

    path: str
    name: str
    description: str
    output: str | None
    vehicle: Vehicle
    reference: Design
    bounds: DesignBounds
    road: Road
    conventions: Conventions  # F2's and F3's conventions ([objectives] stroke, load_factor), the bounds flagged
    comfort: str  # the comfort objective behind F1 (COMFORT_OBJECTIVES)
    constraints: tuple[Constraint, ...]  # from [constraints], in file order
    fidelity: dict
    optimizer: dict
    designs_of_interest: dict
    hypervolume: dict
    surrogate: dict
    settings: dict
    space: DesignSpace = DesignSpace()  # the variables searched: the six, and any vehicle fields
    mission: Mission | None = None  # the [[condition]] tables and [objectives] over_conditions, if any

    @property
    def surrogate_mode(self) -> str:
        """'on' (screened), 'off' (plain NSGA-II) or 'auto' (chosen by measurement: :mod:`workbench.switch`)."""
        return {True: "on", False: "off", "auto": "auto"}[self.surrogate["enabled"]]

    @property
    def reference_vector(self) -> np.ndarray:
        """x_R as a design vector of :attr:`space` (the six and the vehicle's values of any vehicle variables)."""
        return self.space.vector(self.reference, self.vehicle)

    def signature(self) -> str:
        """Hash of everything that determines the results (not the name, description or output)."""
        keep = {k: v for k, v in self.settings.items() if k != "study"}
        if keep["objectives"].get("load_factor") == "signed":  # the default, absent from archives before it existed
            keep["objectives"] = {k: v for k, v in keep["objectives"].items() if k != "load_factor"}
        if not keep.get("constraints"):  # likewise no constraints
            keep.pop("constraints", None)
        defaults = {"warm_start": False, "refit_growth": 0.0}  # and cold GP fits at every iteration
        if keep.get("surrogate"):
            keep["surrogate"] = {k: v for k, v in keep["surrogate"].items() if defaults.get(k, ()) != v}
        if keep["objectives"].get("comfort") == "a_w":  # and the paper's comfort objective
            keep["objectives"] = {k: v for k, v in keep["objectives"].items() if k != "comfort"}
        return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()

    @property
    def is_paper_problem(self) -> bool:
        """The paper's objectives on a random road with the paper's (linear) car and design variables
        (its F1, Eq. 25's F2, no events): only then do the paper's changes of x_TP compare."""
        return (self.comfort == "a_w" and not self.conventions.absolute_f2 and self.road.stationary
                and self.vehicle.is_linear and not self.space.has_vehicle_variables and self.space.controller is None)

    def fidelity_key(self) -> dict:
        """What an optimisation evaluation depends on, besides the design."""
        f = self.fidelity
        key = {"method": f["method"], "stroke": self.conventions.stroke, "road": self.settings["road"],
               "vehicle": self.vehicle.to_dict()}
        if self.conventions.absolute_f2:  # keys of the default convention stay those of older archives
            key["load_factor"] = self.conventions.load_factor
        if self.comfort != "a_w":
            key["comfort"] = self.comfort
        if self.constraints:  # their quantities are part of each record
            key["constraint_quantities"] = sorted({c.quantity for c in self.constraints})
        if "controller" in self.settings:  # absent for a passive car: the keys of older archives stay
            key["controller"] = self.settings["controller"]
        if self.mission is not None:  # absent without conditions: the keys of older archives stay
            key["conditions"] = self.settings["condition"]
            key["over_conditions"] = dict(self.mission.over)
        if f["method"] == "time":
            key.update(realizations=f["realizations"], seed=f["seed"], initial=f["initial"])
        else:
            key.update(discretisation=f["discretisation"])
        return key

    @property
    def roads(self) -> tuple[Road, ...]:
        """The roads the study evaluates on: each condition's, or the study's one."""
        return (self.road,) if self.mission is None else tuple(c.road for c in self.mission.conditions)


#: ``--surrogate`` modes and the ``surrogate.enabled`` value each sets.
SURROGATE_MODES = {"on": True, "off": False, "auto": "auto"}


def load_study(path: str | Path, *, surrogate: str | None = None) -> Study:
    """Read and validate a study file; raise :class:`StudyError` naming the key on any problem.

    ``surrogate`` ('on', 'off' or 'auto') overrides ``surrogate.enabled``; the keys that do not apply
    under the new mode are dropped (a plain study's ``optimizer.generations`` with 'on', a screened
    study's ``surrogate.*`` with 'off'), the missing ones take their defaults."""
    path = Path(path)
    raw = read_toml(path, "study")
    if surrogate is not None:
        raw = _with_surrogate_mode(raw, surrogate)
    return study_from_mapping(raw, path)


def _with_surrogate_mode(raw: dict, mode: str) -> dict:
    if mode not in SURROGATE_MODES:
        raise InputError("--surrogate", mode, "'on', 'off' or 'auto'")
    enabled = SURROGATE_MODES[mode]
    raw = {**raw, "optimizer": dict(raw.get("optimizer", {})), "surrogate": dict(raw.get("surrogate", {}))}
    sections = {"plain": "optimizer", "surrogate": "surrogate"}
    for key, condition in APPLIES.items():
        section, name = key.split(".")
        if condition in sections and not _CONDITIONS[condition][0]({"surrogate": {"enabled": enabled}}):
            raw.get(section, {}).pop(name, None)
    raw["surrogate"]["enabled"] = enabled
    return raw


def study_from_mapping(raw: dict, path: str | Path = "<study>") -> Study:
    """Validate a parsed study (the dict of a TOML file); a ``[vehicle] file`` is read in first
    (:func:`workbench.vehiclefile.with_vehicle_file`, relative to ``path``)."""
    path = Path(path)
    if "vehicle" in raw:
        raw = {**raw, "vehicle": with_vehicle_file(raw["vehicle"], path)}
    given_all, settings = _settings(path, raw)

    def build(key: str, fn: Callable[[], Any]) -> Any:
        try:
            return fn()
        except StudyError:
            raise
        except InputError as exc:
            raise StudyError(path, _key_path(key, exc.parameter), exc.value, exc.accepted) from None

    vehicle = build("vehicle", lambda: Vehicle(**settings["vehicle"]))
    controller = _controller(path, raw.get("controller"), settings, vehicle, build)
    reference, bounds, given_bounds, corners = _design_box(path, settings["design"], vehicle, build, controller)
    space = _design_space(path, bounds, given_bounds, vehicle, controller)
    road = _road(path, "road", settings["road"], set(given_all["road"]), build)
    mission = _mission(path, raw.get("condition"), settings, set(given_all["road"]), build, vehicle, reference)
    _check_roads(path, settings, road, mission, corners, build)
    _check_sizes(path, settings)
    settings["design"] = {"reference": reference.to_dict(), "bounds": space.bounds_dict()}
    settings["vehicle"] = {k: v for k, v in vehicle.to_dict().items() if v is not None}
    cars = [("vehicle", vehicle)] + ([] if mission is None else
                                     [(f"condition '{c.name}'", c.vehicle(vehicle)) for c in mission.conditions])
    for where, car in cars:
        for note in car.plausibility():
            warnings.warn(f"{path}: {where}: {note}", PlausibilityWarning, stacklevel=2)
    study = settings["study"]
    return Study(str(path), study["name"], study.get("description", ""), study.get("output"), vehicle, reference,
                 bounds, road, _conventions(settings["objectives"], bounds), _comfort(path, settings),
                 _constraints(path, settings, vehicle),
                 settings["fidelity"], settings["optimizer"],
                 settings["designs_of_interest"], settings["hypervolume"], settings["surrogate"], settings, space,
                 mission)


def _conventions(objectives: dict, bounds: DesignBounds) -> Conventions:
    """The study's reading of the records: [objectives] stroke and load_factor (checked by the schema)."""
    return Conventions(stroke=objectives["stroke"], load_factor=objectives["load_factor"], bounds=bounds)


def _key_path(key: str, parameter: str) -> str:
    """Where an owner's refusal of ``parameter`` lies in the file, while building ``key``: 'design.bounds'
    and 'bounds.k_seat' give 'design.bounds.k_seat'; else 'key (parameter)'."""
    head, _, last = key.rpartition(".")
    if parameter == last or parameter.startswith(last + "."):
        return f"{head}.{parameter}" if head else parameter
    return f"{key} ({parameter})"


def _settings(path: Path, raw: dict) -> tuple[dict[str, dict], dict[str, dict]]:
    """The keys given, checked against :data:`SCHEMA`, and every section's settings with the defaults
    of the keys that apply (fidelity.method and surrogate.enabled decide which do)."""
    for section in raw:
        if section not in SCHEMA and section not in ("condition", "controller"):
            raise StudyError(path, section, "(unknown section)", "one of " + ", ".join(SCHEMA)
                             + ", [controller] or [[condition]]")
    for section in REQUIRED_SECTIONS:
        if section not in raw:
            raise StudyError(path, section, "(missing)", f"a [{section}] table")
    given_all: dict[str, dict] = {}
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        if not isinstance(given, dict):
            raise StudyError(path, section, given, "a table")
        for name in given:
            if name not in keys:
                raise StudyError(path, f"{section}.{name}", "(unknown key)", one_of(keys, name))
        given_all[section] = {name: _check(path, section, name, keys[name], value) for name, value in given.items()}
    if "method" not in given_all["fidelity"]:
        raise StudyError(path, "fidelity.method", "(missing)", "a value: " + SCHEMA["fidelity"]["method"].accepted)
    deciding = {"fidelity": given_all["fidelity"], "surrogate": {"enabled": given_all["surrogate"].get("enabled", False)}}
    settings: dict[str, dict] = {}
    for section, keys in SCHEMA.items():
        out = {}
        for name, spec in keys.items():
            condition = APPLIES.get(f"{section}.{name}")
            applies = condition is None or _CONDITIONS[condition][0](deciding)
            if name in given_all[section]:
                if not applies:
                    raise StudyError(path, f"{section}.{name}", given_all[section][name],
                                     f"no value here: it applies only {_CONDITIONS[condition][1]}")
                out[name] = given_all[section][name]
            elif not applies:
                continue
            elif spec.default is REQUIRED:
                raise StudyError(path, f"{section}.{name}", "(missing)", "a value: " + (spec.accepted or "required"))
            elif spec.default is not None:
                out[name] = spec.default
        settings[section] = out
    return given_all, settings


def _design_box(path: Path, design: dict, vehicle: Vehicle, build, controller: Controller | None = None):
    """``[design]``'s reference design and bounds, checked: ``(reference, bounds, the bounds given, the
    box's softest and stiffest corners' system)``. Every design of the box must have usable dynamics."""
    for name in design.get("reference", {}) or {}:
        if name in VARIABLE_FIELDS:
            raise StudyError(path, f"design.reference.{name}", design["reference"][name],
                             f"no value here: the reference value of a vehicle variable is vehicle.{name}")
        if name not in DESIGN_NAMES:
            raise StudyError(path, f"design.reference.{name}", "(unknown key)", one_of(DESIGN_NAMES, name))
    searchable = () if controller is None else controller.searchable()
    for name in design.get("bounds", {}) or {}:
        if name not in DESIGN_NAMES + VARIABLE_FIELDS + searchable:
            accepted = (one_of(DESIGN_NAMES + VARIABLE_FIELDS + searchable, name) + " (a design variable, a numeric "
                        "vehicle field" + (f" or a parameter of [controller] {controller.law})" if controller else
                                           "; a controller's parameter with a [controller])"))
            raise StudyError(path, f"design.bounds.{name}", "(unknown key)", accepted)
    for name, value in (design.get("reference") or {}).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise StudyError(path, f"design.reference.{name}", value, "a finite number > 0")
    reference = build("design.reference", lambda: Design.from_mapping(design.get("reference") or {}))
    for name, pair in (design.get("bounds") or {}).items():
        if (not isinstance(pair, list) or len(pair) != 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in pair)):
            raise StudyError(path, f"design.bounds.{name}", pair, "[lower, upper], two numbers")
    given_bounds = design.get("bounds") or {}
    bounds = build("design.bounds", lambda: DesignBounds.from_mapping(
        {n: b for n, b in given_bounds.items() if n in DESIGN_NAMES}))
    try:
        corners = build("design.bounds", lambda: system_matrices(
            [Design.from_array(bounds.lower), Design.from_array(bounds.upper)], vehicle))
    except StudyError as exc:
        if not exc.parameter.endswith("(payload)"):
            raise
        raise StudyError(path, "vehicle.payload", exc.value, exc.accepted + " (at the box's corners)") from None
    outside = reference.out_of_bounds(bounds)
    if outside:
        raise StudyError(path, f"design.reference.{outside[0]}", getattr(reference, outside[0]),
                         "a reference design inside design.bounds")
    return reference, bounds, given_bounds, corners


def _check_roads(path: Path, settings: dict, road: Road, mission, corners, build) -> None:
    """The study's road and each condition's against its fidelity: the time step at the box's stiffest
    corner, a periodic grid for the periodic start, no events or differenced velocity in the frequency domain."""
    fidelity = settings["fidelity"]
    if fidelity["method"] == "time" or fidelity.get("discretisation") == "newmark":
        for r in {road.dt} | ({c.road.dt for c in mission.conditions} if mission else set()):
            build("road.dt", lambda dt=r: check_time_step(corners, dt))  # before any work: the box's stiffest corner
    for where, r in [("road", road)] + ([] if mission is None else
                                        [(f"condition[{i}]", c.road) for i, c in enumerate(mission.conditions)]):
        if fidelity["method"] == "time" and fidelity["initial"] == "periodic":
            build(f"fidelity.initial, on {where}", lambda r=r: r.require_period("initial", "periodic", "'rest'"))
        if fidelity["method"] == "frequency":
            build(f"{where}.event", lambda r=r: r.require_stationary("with fidelity.method = 'frequency'"))
        if fidelity["method"] == "frequency" or settings["surrogate"]["enabled"] is not False:
            build(f"{where}.velocity", lambda r=r: r.require_analytic_velocity(
                "with fidelity.method = 'frequency' or a surrogate"))


def _check_sizes(path: Path, settings: dict) -> None:
    """The population fits in memory, and a screened study's budget covers its initial population."""
    population = settings["optimizer"]["population"]
    try:  # a pymoo individual and its archive record take about 4 KiB
        require_fits("optimizer.population", population, 4096.0 * population, f"a population of {population}")
    except InputError as exc:
        raise StudyError(path, "optimizer.population", population, exc.accepted) from None
    sur = settings["surrogate"]
    if sur["enabled"] is not False and sur["budget"] < population:
        raise StudyError(path, "surrogate.budget", sur["budget"], "at least optimizer.population (the initial designs)")


def _road(path: Path, key: str, r: dict, given: set, build: Callable) -> Road:
    """The Road of a ``[road]`` table (or a condition's merged one); ``given``: the keys given in the file."""
    events = []
    for i, table in enumerate(r.get("event") or []):
        events.append(build(f"{key}.event[{i}]", lambda t=table, i=i: RoadEvent.from_mapping(t, where=f"event[{i}]")))
    fields = dict(speed=r["speed"], f_min=r["f_min"], f_max=r["f_max"], df=r["df"], duration=r["duration"],
                  dt=r["dt"], velocity=r["velocity"], events=tuple(events), random=r.get("random", True))
    if "iri" in r:  # Road.from_iri owns the conversion and its rules (no class beside it, the IRI's range)
        return build(key, lambda: Road.from_iri(r["iri"], road_class=r["class"] if "class" in given else None,
                                                **fields))
    return build(key, lambda: Road(road_class=r["class"], **fields))


def _mission(path: Path, tables: Any, settings: dict, road_given: set, build: Callable, vehicle: Vehicle,
             reference: Design) -> Mission | None:
    """The study's operating conditions: each ``[[condition]]`` overrides keys of ``[road]`` and may carry a
    payload, which must leave ``vehicle`` standing on its wheels at ``reference``. Without conditions,
    ``[objectives] over_conditions`` is refused (it would change nothing)."""
    over = settings["objectives"].pop("over_conditions", None)
    if tables is None:
        if over is not None:
            raise StudyError(path, "objectives.over_conditions", over, "no value without [[condition]] tables")
        return None
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise StudyError(path, "condition", tables, "one or more [[condition]] tables")
    conditions, normalised = [], []
    for i, table in enumerate(tables):
        where = f"condition[{i}]"
        for name in table:
            if name not in CONDITION_SCHEMA:
                raise StudyError(path, f"{where}.{name}", "(unknown key)", one_of(CONDITION_SCHEMA, name))
        given = {n: _check(path, where, n, CONDITION_SCHEMA[n], v) for n, v in table.items()}
        for name in ("name", "weight"):
            if name not in given:
                raise StudyError(path, f"{where}.{name}", "(missing)", "a value: " + CONDITION_SCHEMA[name].accepted)
        road_keys = {k: v for k, v in given.items() if k in SCHEMA["road"]}
        merged = {**settings["road"], **road_keys}
        if "class" in road_keys:  # a condition's class replaces the study's IRI, and its IRI the class
            merged.pop("iri", None)
        given_road = set(road_keys) | (set() if {"class", "iri"} & set(road_keys) else road_given)
        road = _road(path, where, merged, given_road, build)
        payload = build(f"{where}.payload", lambda g=given: as_payloads(g.get("payload") or ()))
        conditions.append(build(where, lambda g=given, r=road, p=payload: Condition(g["name"], g["weight"], r, p)))
        normalised.append(given)
    mission = build("condition", lambda: Mission(tuple(conditions), over or {}))
    try:
        for c in mission.conditions:  # every laden car must stand on its wheels, at x_R
            laden_statics(reference, c.vehicle(vehicle))
    except InputError as exc:
        where = f"condition '{c.name}'.payload" + ("" if exc.parameter == "payload" else f" ({exc.parameter})")
        raise StudyError(path, where, exc.value, exc.accepted) from None
    settings["condition"] = normalised
    settings["objectives"]["over_conditions"] = dict(mission.over)
    return mission


def _design_space(path: Path, bounds: DesignBounds, given: dict, vehicle: Vehicle,
                  controller: Controller | None = None) -> DesignSpace:
    """The study's design space: the six suspension variables, and the vehicle fields and the controller's
    parameters in ``[design.bounds]``."""
    extra = []
    for name, (lo, hi) in ((n, b) for n, b in given.items() if n in VARIABLE_FIELDS):
        key = f"design.bounds.{name}"
        if controller is not None and controller.semi_active and name.startswith("damper_"):
            raise StudyError(path, key, [lo, hi], f"no bounds here: the semi-active damper ({controller.law}) "
                             "replaces the passive damper, its ratio and its knee")
        if getattr(vehicle, name) is None:
            raise StudyError(path, key, [lo, hi], f"a value of vehicle.{name} too (the reference design's; "
                             "the element it belongs to must be present)")
        _check_ends(path, key, name, lo, hi, getattr(vehicle, name), f"vehicle.{name}", vehicle.replace)
        extra.append((name, float(lo), float(hi)))
    searched = []
    for name, (lo, hi) in ((n, b) for n, b in given.items() if controller and n in controller.searchable()):
        value = getattr(controller, name)
        if value is None:
            raise StudyError(path, f"design.bounds.{name}", [lo, hi], f"a value of controller.{name} too (the "
                             "reference design's)")
        _check_ends(path, f"design.bounds.{name}", name, lo, hi, value, f"controller.{name}", controller.replace)
        searched.append((name, float(lo), float(hi)))
    if controller is not None and controller.semi_active:  # each axle's smallest damping below its largest
        upper = {n: hi for n, _, hi in searched}
        for axle, column in (("front", DESIGN_NAMES.index("c_front")), ("rear", DESIGN_NAMES.index("c_rear"))):
            own = f"c_min_{axle}"
            name = own if own in upper or getattr(controller, own) is not None else "c_min"
            largest = upper.get(name, getattr(controller, name))
            if largest > bounds.lower[column]:
                raise StudyError(path, f"design.bounds.{name}" if name in upper else f"controller.{name}", largest,
                                 f"at most c_{axle}'s lower bound, {bounds.lower[column]:g} N s/m: in a study each "
                                 f"axle's largest damping is its c_{axle}")
    return DesignSpace(bounds, tuple(extra), controller, tuple(searched))


def _check_ends(path: Path, key: str, name: str, lo: float, hi: float, value: float, where: str, replace) -> None:
    """A searched vehicle field's or controller parameter's bounds: valid, about the reference value, and
    valid at both ends (each of the owner's checks is a range)."""
    try:
        check_variable_bounds(name, lo, hi)
    except InputError as exc:
        raise StudyError(path, key, [lo, hi], exc.accepted) from None
    if not lo <= value <= hi:
        raise StudyError(path, where, value, f"a reference value inside {key} = {[lo, hi]}")
    for end in (lo, hi):
        try:
            replace(**{name: float(end)})
        except InputError as exc:
            raise StudyError(path, key, [lo, hi], f"bounds whose values are valid ({exc})") from None


def _controller(path: Path, given, settings: dict, vehicle: Vehicle, build) -> Controller | None:
    """``[controller]``: the law and its parameters (SI units), refused where the study cannot use it."""
    if given is None:
        return None
    if not isinstance(given, dict):
        raise StudyError(path, "controller", given, "a table with law and the law's parameters")
    for name, value in given.items():
        if name != "law" and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise StudyError(path, f"controller.{name}", value, "a number (SI units)")
    controller = build("controller", lambda: controller_from_mapping(given))
    why = None  # why the study's frequency domain cannot hold the controller
    if controller.semi_active:
        for name in ("c_max", "c_max_front", "c_max_rear"):
            if name in given:
                raise StudyError(path, f"controller.{name}", given[name], "no value here: in a study each axle's "
                                 "largest damping is the design's c_front or c_rear (design.bounds)")
        why = f"with [controller] law = '{controller.law}' (a semi-active damper has no transfer function; 'lqr' has)"
    elif not vehicle.is_linear:
        why = "for an LQR on a car with nonlinear elements (the closed loop's transfer functions are the linear car's)"
    if why and settings["fidelity"]["method"] == "frequency":
        raise StudyError(path, "fidelity.method", "frequency", f"'time' {why}")
    if why and settings["surrogate"].get("enabled") and settings["surrogate"].get("trend") == "frequency":
        raise StudyError(path, "surrogate.trend", "frequency", f"'linear' (the passive linear car) or 'none' {why}")
    own = ("c_max", "c_max_front", "c_max_rear") if controller.semi_active else ()  # each design's c_front, c_rear
    settings["controller"] = {k: v for k, v in controller.to_dict().items() if v is not None and k not in own}
    return controller


def _comfort(path: Path, settings: dict) -> str:
    """The comfort objective, refused where the study cannot compute it."""
    comfort = settings["objectives"]["comfort"]
    if comfort == "vdv" and settings["fidelity"]["method"] == "frequency":
        raise StudyError(path, "objectives.comfort", comfort, "'a_w' or 'a_v' with fidelity.method = 'frequency' "
                         "(the VDV needs the time records)")
    if comfort == "vdv" and settings["surrogate"].get("enabled") and settings["surrogate"].get("trend") != "none":
        raise StudyError(path, "objectives.comfort", comfort, "'a_w' or 'a_v' with surrogate.trend = 'frequency' "
                         "(the VDV has no frequency-domain trend; set surrogate.trend = 'none')")
    return comfort


def _constraints(path: Path, settings: dict, vehicle: Vehicle) -> tuple[Constraint, ...]:
    """The study's constraints, refused where the study cannot compute their quantity."""
    out = tuple(parse_constraint(q, v) for q, v in settings["constraints"].items())
    needs = {"airborne_fraction": (vehicle.tyre_contact == "unilateral", "vehicle.tyre_contact = 'unilateral'"),
             "bump_fraction": (vehicle.bump_gap is not None, "a bump stop (vehicle.bump_gap)"),
             "rebound_fraction": (vehicle.rebound_gap is not None, "a rebound stop (vehicle.rebound_gap)")}
    for c in out:
        key, value = f"constraints.{c.quantity}", settings["constraints"][c.quantity]
        fraction = c.quantity.endswith("_fraction") or c.quantity == "contact_probability"
        if fraction and not 0.0 <= c.limit <= 1.0:
            raise StudyError(path, key, value, "a fraction of the time in [0, 1]")
        if c.op == "<=" and c.limit <= 0.0 and not fraction:
            raise StudyError(path, key, value, f"a limit > 0: {c.quantity} is positive for every design, so "
                             f"'<= {c.limit:g}' can never be met")
        if c.op == ">=" and c.limit <= 0.0:
            raise StudyError(path, key, value, f"a limit > 0: {c.quantity} is never negative, so '>= {c.limit:g}' "
                             "is always met (a constraint that changes nothing)")
        if fraction and c.op == ">=" and c.limit >= 1.0 or c.op == "<=" and fraction and c.limit >= 1.0:
            raise StudyError(path, key, value, "a fraction below 1 (every design meets '<= 1'; none exceeds 1)")
        if settings["fidelity"]["method"] == "frequency" and c.quantity in TIME_ONLY_QUANTITIES:
            raise StudyError(path, key, value, f"fidelity.method = 'time': {c.quantity} needs the time records")
        if c.quantity in needs and not needs[c.quantity][0]:
            raise StudyError(path, key, value, f"a vehicle with {needs[c.quantity][1]}")
    return out


#: The sections a conditions file may hold (a whole study file is read for these too).
CONDITIONS_FILE_SECTIONS = ("condition", "road", "vehicle", "objectives")


def load_conditions(path: str | Path) -> tuple[Mission, Vehicle]:
    """The operating conditions of a study or conditions file and its vehicle: ``(mission, vehicle)``.

    A conditions file holds ``[[condition]]`` tables, and optionally ``[road]`` (their base),
    ``[vehicle]`` and ``[objectives] over_conditions``; a study file is validated whole and its
    conditions taken. Every key is checked as in a study.
    """
    path = Path(path)
    raw = read_toml(path, "study")
    if "study" not in raw:
        for section in raw:
            if section not in CONDITIONS_FILE_SECTIONS:
                raise StudyError(path, section, "(unknown section)", "one of [[condition]], [road], [vehicle] or "
                                 "[objectives] in a conditions file")
        for key in raw.get("objectives", {}):
            if key != "over_conditions":
                raise StudyError(path, f"objectives.{key}", "(unknown key)", "over_conditions in a conditions file")
        raw = {**raw, "study": {"name": path.stem}, "fidelity": {"method": "time"},
               "optimizer": {"population": 4, "generations": 1}}
    study = study_from_mapping(raw, path)
    if study.mission is None:
        raise StudyError(path, "condition", "(missing)", "one or more [[condition]] tables")
    return study.mission, study.vehicle


def replace_settings(study: Study, **sections: dict) -> Study:
    """A copy of ``study`` with some keys of some sections changed (re-validated)."""
    raw = json.loads(json.dumps(study.settings))
    for section, values in sections.items():
        raw.setdefault(section, {}).update(values)
    return study_from_mapping(raw, study.path)


def linear_counterpart(study: Study, *, name: str | None = None) -> Study:
    """The same study on the linear part of its vehicle: the nonlinear elements removed, their
    design variables and the constraints only a nonlinear car has (lift-off, stop contact) dropped; a
    semi-active damper becomes the passive damper at each axle's largest damping (c_front, c_rear).
    Its front is the one linear theory would give on the same road."""
    raw = json.loads(json.dumps(study.settings))
    raw["vehicle"] = {k: v for k, v in raw["vehicle"].items() if k in VEHICLE_FIELDS}
    raw["design"]["bounds"] = {k: v for k, v in raw["design"]["bounds"].items() if k not in VARIABLE_FIELDS}
    if study.space.controller is not None and study.space.controller.semi_active:  # the passive car at c_max
        raw.pop("controller")
        raw["design"]["bounds"] = {k: v for k, v in raw["design"]["bounds"].items() if k in DESIGN_NAMES}
    nonlinear_only = {"airborne_fraction", "bump_fraction", "rebound_fraction"}
    raw["constraints"] = {k: v for k, v in raw.get("constraints", {}).items() if k not in nonlinear_only}
    raw["study"]["name"] = name or f"{study.name}-linear"
    raw["study"].pop("output", None)
    return study_from_mapping(raw, study.path)
