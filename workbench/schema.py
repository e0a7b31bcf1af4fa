"""The study file's schema: every section and key, its type, default and accepted values, and
:class:`StudyError`, which names the key path and the file. The accepted values are the tuples the
settings' owners check against (:mod:`workbench.defaults`, :mod:`workbench.newmark`, ...).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from workbench.defaults import (
    INITIAL, METHODS, REALIZATIONS, ROAD_VELOCITIES, SEARCH_REALIZATIONS, SEED,
)
from workbench.errors import InputError
from workbench.road import ROAD_CLASSES, ROAD_DEFAULTS

from workbench.newmark import DISCRETISATIONS, INITIAL_STATES
from workbench.settings import CONVENTION_CHOICES
from workbench.curves import CURVE_FIELDS, KINDS, Curve
from workbench.vehicle import TYRE_CONTACTS, VEHICLE_FIELDS
from workbench.constraints import COMFORT_OBJECTIVES, CONSTRAINT_QUANTITIES, _LIMIT_WORDS, _limit_ok


class StudyError(InputError):
    """A study file that cannot be used: names the file and the key path."""

    def __init__(self, path: str | Path, key: str, value: Any, accepted: str) -> None:
        self.path = str(path)
        super().__init__(f"{path}: {key}", value, accepted)


REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One study-file key: its type(s), its default (or REQUIRED) and a check of the value."""

    types: tuple[type, ...]
    default: Any
    check: Callable[[Any], bool] = lambda v: True
    accepted: str = ""


def _choice(default, values: tuple[str, ...]) -> Key:
    """A key that takes one of ``values``, the tuple its owner checks against (one rule, one place)."""
    accepted = ", ".join(f"'{v}'" for v in values[:-1]) + f" or '{values[-1]}'"
    return Key((str,), default, lambda v: v in values, accepted)


#: The trends of a screened study's GPs: the study's frequency-domain objectives, those of its linear
#: counterpart, or none.
SURROGATE_TRENDS: tuple[str, ...] = ("frequency", "linear", "none")


def _num(lo: float | None = None, hi: float | None = None, *, strict_lo: bool = True) -> Callable[[Any], bool]:
    def check(v):
        if isinstance(v, bool) or not math.isfinite(v):
            return False
        if lo is not None and (v <= lo if strict_lo else v < lo):
            return False
        return hi is None or v <= hi
    return check


POSITIVE = Key((int, float), None, _num(0.0), "a finite number > 0")


PAYLOAD = Key((list,), None, lambda v: all(isinstance(e, dict) for e in v),
              "an array of tables [{mass = 300, x = -0.6, y = 0.0}] (kg; m ahead of, left of the unladen CG)")


SCHEMA: dict[str, dict[str, Key]] = {
    "study": {
        "name": Key((str,), REQUIRED, lambda v: bool(v.strip()) and "/" not in v and "\\" not in v and ".." not in v
                    and v.strip() not in (".",), "a non-empty name without '/', '\\' or '..' (it names the default "
                    "output folder out/NAME)"),
        "description": Key((str,), ""),
        "output": Key((str,), None, lambda v: bool(v.strip()), "a folder path"),
    },
    "vehicle": {**{name: POSITIVE for name in VEHICLE_FIELDS},
                "damper_ratio": POSITIVE, "damper_knee_velocity": POSITIVE, "damper_knee_slope": POSITIVE,
                **{name: Key((int, float), None, _num(0.0, strict_lo=False), "a finite number >= 0")
                   for name in ("bump_gap", "bump_stiffness", "bump_stiffness_cubic", "rebound_gap",
                                "rebound_stiffness")},
                "tyre_contact": _choice(None, TYRE_CONTACTS),
                **{name: Key((str, dict, Curve), None, lambda v: not isinstance(v, str) or bool(v.strip()),
                             f"the path of a CSV file ({KINDS[kind][0]}, force; relative to the file that names it) "
                             f"or a table {{{KINDS[kind][0]} = [...], force = [...]}}")
                   for name, kind in CURVE_FIELDS.items()},
                "payload": PAYLOAD},
    "design": {
        "reference": Key((dict,), None),
        "bounds": Key((dict,), None),
    },
    "road": {
        "class": Key((str,), ROAD_DEFAULTS["road_class"], lambda v: v.strip().upper() in ROAD_CLASSES,
                     "one of " + ", ".join(ROAD_CLASSES)),
        "iri": Key((int, float), None, accepted="an IRI in m/km, instead of class (its range is Road.from_iri's)"),
        "speed": Key((int, float), ROAD_DEFAULTS["speed"], _num(0.0), "a speed > 0 m/s"),
        "duration": Key((int, float), ROAD_DEFAULTS["duration"], _num(0.0), "a duration > 0 s"),
        "dt": Key((int, float), ROAD_DEFAULTS["dt"], _num(0.0), "a time step > 0 s"),
        "f_min": Key((int, float), ROAD_DEFAULTS["f_min"], _num(0.0), "a frequency > 0 Hz"),
        "f_max": Key((int, float), ROAD_DEFAULTS["f_max"], _num(0.0), "a frequency > 0 Hz"),
        "df": Key((int, float), ROAD_DEFAULTS["df"], _num(0.0), "a frequency step > 0 Hz"),
        "velocity": _choice("analytic", ROAD_VELOCITIES),
        "event": Key((list,), None, lambda v: all(isinstance(e, dict) for e in v),
                     "an array of tables [[road.event]] with kind, at and the kind's sizes"),
        "random": Key((bool,), None, accepted="true or false (false: the events alone on a flat road)"),
    },
    "objectives": {
        **{name: _choice(default, choices) for name, (default, choices) in CONVENTION_CHOICES.items()},
        "comfort": Key((str,), "a_w", lambda v: v in COMFORT_OBJECTIVES, "'a_w' (the paper's F1), 'a_v' or 'vdv'"),
        # Only with [[condition]] tables (no default otherwise: a study without conditions keeps its signature).
        "over_conditions": Key((dict,), None, accepted="a table such as {F1 = \"energy\", F2 = \"energy\", "
                               "F3 = \"worst\"} (energy, weighted or worst)"),
    },
    "fidelity": {
        "method": _choice(REQUIRED, METHODS),
        "realizations": Key((int,), SEARCH_REALIZATIONS, lambda v: v >= 1, "an integer >= 1"),
        "seed": Key((int,), SEED, lambda v: v >= 0, "an integer >= 0"),
        "initial": _choice(INITIAL, INITIAL_STATES),
        "discretisation": _choice("newmark", DISCRETISATIONS),
    },
    "optimizer": {
        "population": Key((int,), REQUIRED, lambda v: v >= 4, "an integer >= 4"),
        "generations": Key((int,), REQUIRED, lambda v: v >= 1, "an integer >= 1"),
        "seed": Key((int,), SEED, lambda v: v >= 0, "an integer >= 0"),
        # A child is made by crossover with this probability, else by Gaussian mutation of one parent
        # (MATLAB gamultiobj's crossover fraction: mutation has probability 1 - crossover_probability).
        "crossover_probability": Key((int, float), 0.8, _num(0.0, 1.0, strict_lo=False), "a probability in [0, 1]"),
        "crossover_ratio": Key((int, float), 1.0, _num(0.0, 2.0), "a ratio in (0, 2]"),
        "mutation_scale": Key((int, float), 1.0, _num(0.0, 10.0), "a scale in (0, 10] (fraction of each range)"),
        "mutation_shrink": Key((int, float), 1.0, _num(0.0, 1.0, strict_lo=False), "a shrink in [0, 1]"),
        "stall_generations": Key((int,), 10, lambda v: v >= 1, "an integer >= 1"),
        "tolerance": Key((int, float), 1e-3, _num(0.0, strict_lo=False), "a tolerance >= 0"),
    },
    "designs_of_interest": {
        "realizations": Key((int,), REALIZATIONS, lambda v: v >= 2, "an integer >= 2"),
        "seed": Key((int,), SEED, lambda v: v >= 0, "an integer >= 0"),
        "comfort_limit": Key((int, float), 0.315, _num(0.0), "an acceleration > 0 m/s²"),
        "stroke_limit_mm": Key((int, float), 127.0, _num(0.0), "a stroke > 0 mm"),
    },
    "hypervolume": {
        "nadir_factor": Key((int, float), 2.0, _num(1.0), "a factor > 1"),
    },
    "surrogate": {
        # true: screened; false: plain NSGA-II; 'auto': measured on the first population and the first
        # screening round, then the faster predicted (workbench.switch).
        "enabled": Key((bool, str), False, lambda v: isinstance(v, bool) or v == "auto", "true, false or 'auto'"),
        "budget": Key((int,), 180, lambda v: v >= 4, "an integer >= 4 (time-domain designs in all)"),
        # The defaults are the settings measured on the nonlinear car and the mission (docs/studies.md).
        "infill": Key((int,), 20, lambda v: v >= 1, "an integer >= 1 (designs simulated per iteration)"),
        "candidates": Key((int,), 40, lambda v: v >= 8, "an integer >= 8 (population of the screening NSGA-II)"),
        "screening_generations": Key((int,), 10, lambda v: v >= 1, "an integer >= 1"),
        "kappa": Key((int, float), 1.0, _num(0.0, 10.0, strict_lo=False), "a number in [0, 10]"),
        # 'frequency': the frequency-domain estimate of the study's car (the equivalent-linear one for a
        # nonlinear car); 'linear': that of the car's linear part (about 10x cheaper there, the same on
        # a linear car); 'none'.
        "trend": _choice("linear", SURROGATE_TRENDS),
        # The frequency trend on every trend_line_step-th line of the road's grid (df × step): the
        # GP models truth − trend with the same trend at training and prediction, so a coarser,
        # cheaper trend is consistent; 10 cuts the screening's trend cost about tenfold.
        "trend_line_step": Key((int,), 10, lambda v: 1 <= v <= 50, "an integer in [1, 50]"),
        "restarts": Key((int,), 0, lambda v: 0 <= v <= 20, "an integer in [0, 20]"),
        # Each GP's hyper-parameters start from the previous iteration's fit (restarts only at the first):
        # a few added designs move the optimum little, so the fits cost less (docs/studies.md).
        "warm_start": Key((bool,), True, accepted="true or false"),
        # The hyper-parameters are re-estimated once the simulated designs have grown by this fraction
        # since their last estimate; in between the GPs condition on every design with them (0: always).
        "refit_growth": Key((int, float), 0.5, _num(0.0, 10.0, strict_lo=False), "a fraction in [0, 10]"),
    },
}


SCHEMA["constraints"] = {q: Key((str, int, float), None, _limit_ok, _LIMIT_WORDS) for q in CONSTRAINT_QUANTITIES}


REQUIRED_SECTIONS = ("study", "fidelity", "optimizer")


#: The keys of a ``[[condition]]`` table: its name and weight, a payload, and any ``[road]`` key it overrides.
CONDITION_SCHEMA: dict[str, Key] = {
    "name": Key((str,), REQUIRED, lambda v: bool(v.strip()), "a non-empty string"),
    "weight": Key((int, float), REQUIRED, _num(0.0), "a finite number > 0 (its share of the usage)"),
    "payload": PAYLOAD,
    **{k: dataclasses.replace(v, default=None) for k, v in SCHEMA["road"].items()},
}


# Keys that apply only in some studies, with the condition in words. Given where they do not
# apply, they are refused (a key that is accepted changes the result); not given, they are left out.
_CONDITIONS: dict[str, tuple[Callable[[dict], bool], str]] = {
    "time": (lambda s: s["fidelity"]["method"] == "time", "with fidelity.method = 'time'"),
    "frequency": (lambda s: s["fidelity"]["method"] == "frequency", "with fidelity.method = 'frequency'"),
    "plain": (lambda s: s["surrogate"]["enabled"] is not True,
              "to plain NSGA-II or surrogate.enabled = 'auto' (a surrogate study runs until surrogate.budget is spent)"),
    "surrogate": (lambda s: s["surrogate"]["enabled"] is not False, "with surrogate.enabled = true or 'auto'"),
}


APPLIES: dict[str, str] = {
    "fidelity.realizations": "time", "fidelity.seed": "time", "fidelity.initial": "time",
    "fidelity.discretisation": "frequency",
    "optimizer.generations": "plain", "optimizer.stall_generations": "plain", "optimizer.tolerance": "plain",
    **{f"surrogate.{k}": "surrogate" for k in SCHEMA["surrogate"] if k != "enabled"},
}


def _check(path: Path, section: str, name: str, spec: Key, value: Any) -> Any:
    key = f"{section}.{name}"
    if isinstance(value, bool) and bool not in spec.types:
        raise StudyError(path, key, value, _type_words(spec))
    if not isinstance(value, spec.types):
        raise StudyError(path, key, value, _type_words(spec))
    if isinstance(value, int) and float in spec.types and int not in spec.types:
        value = float(value)
    if not spec.check(value):
        raise StudyError(path, key, value, spec.accepted)
    return value


def _type_words(spec: Key) -> str:
    names = {int: "an integer", float: "a number", str: "a string", dict: "a table", bool: "true or false",
             list: "an array", Curve: "a curve"}
    words = " or ".join(dict.fromkeys(names[t] for t in spec.types))
    return f"{words}" + (f" ({spec.accepted})" if spec.accepted else "")


#: How deep a study file's arrays and tables may nest (the deepest the schema uses is 4: a payload table
#: in the array of a condition table).
MAX_NESTING = 16


def read_toml(path: Path, kind: str) -> dict:
    """A data file of the workbench (a ``kind`` file: 'study', 'vehicle') parsed by ``tomllib`` and its nesting
    checked; every failure a :class:`StudyError` naming the file. A Windows editor's byte-order mark is read."""
    import tomllib
    try:
        raw = tomllib.loads(Path(path).read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise StudyError(path, "file", str(path), f"an existing {kind} file") from None
    except IsADirectoryError:
        raise StudyError(path, "file", str(path), f"a {kind} file, not a folder") from None
    except UnicodeDecodeError:
        raise StudyError(path, "file", "(not UTF-8 text)", "a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(path, "TOML syntax", str(exc), "valid TOML") from None
    except RecursionError:
        raise StudyError(path, f"invalid {kind} file: TOML nesting", "(deeper than the parser can read)",
                         f"arrays and tables nested at most {MAX_NESTING} deep") from None
    _check_nesting(path, raw)
    return raw


def _check_nesting(path: Path, raw: Any) -> None:
    """Refuse arrays and tables nested deeper than :data:`MAX_NESTING` (iteratively: no recursion)."""
    stack = [(raw, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_NESTING:
            raise StudyError(path, "invalid study file: TOML nesting", f"(deeper than {MAX_NESTING})",
                             f"arrays and tables nested at most {MAX_NESTING} deep")
        children = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
        stack.extend((v, depth + 1) for v in children if isinstance(v, (dict, list)))
