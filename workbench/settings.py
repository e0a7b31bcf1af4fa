"""The settings of an evaluation, each set once and passed whole (:func:`workbench.evaluation.evaluate`).

* :class:`TimeFidelity`: how many road realizations, from which seed, which Newmark start and engine
  (the time-domain method's accuracy and its cost);
* :class:`FrequencyFidelity`: the frequency method's transfer functions;
* :class:`Conventions`: how the records are read into the reported numbers (F2's and F3's conventions,
  the daily exposure of the ISO 2631-1 health guidance, the box whose violations are flagged). The
  engines never see them: they compute every variant, the results pick;
* :class:`Execution`: where and in what pieces the work runs (a pool, the block size, a progress
  callback). It never changes a number.

Each object checks its own values on construction (an :class:`~workbench.errors.InputError` naming the
field, the value and the accepted range); the study schema and the CLI build them and report the error
under their own names.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Literal

from workbench.defaults import ENGINE, ENGINES, INITIAL, LOAD_FACTOR_MODES, REALIZATIONS, SEED, STROKE_MODES
from workbench.errors import InputError, one_of, require_int, require_positive
from workbench.newmark import DISCRETISATIONS, INITIAL_STATES
from workbench.vehicle import PAPER_BOUNDS, DesignBounds

StrokeMode = Literal["signed", "absolute"]
LoadFactorMode = Literal["signed", "absolute"]
#: The most hours a day of the health guidance's exposure.
EXPOSURE_LIMIT_HOURS = 24.0


#: The choices of the conventions a study file's [objectives] and the CLI's options set: field -> (default, choices).
CONVENTION_CHOICES: dict[str, tuple[str, tuple[str, ...]]] = {"stroke": ("signed", STROKE_MODES),
                                                              "load_factor": ("signed", LOAD_FACTOR_MODES)}


def _choice(name: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise InputError(name, value, one_of(tuple(f"'{c}'" for c in choices)))
    return value


@dataclass(frozen=True)
class TimeFidelity:
    """The time-domain method's accuracy: ``realizations`` roads, realization r drawn from (``seed``, r)
    (common random numbers across designs), the Newmark start ``initial`` and the ``engine`` that steps it
    (each engine in docs/method.md; 'auto' takes the fastest that applies)."""

    realizations: int = REALIZATIONS
    seed: int = SEED
    initial: str = INITIAL
    engine: str = ENGINE

    def __post_init__(self):
        object.__setattr__(self, "realizations", require_int("realizations", self.realizations, 1))
        object.__setattr__(self, "seed", require_int("seed", self.seed, 0))
        _choice("initial", self.initial, INITIAL_STATES)
        _choice("engine", self.engine, ENGINES)


@dataclass(frozen=True)
class FrequencyFidelity:
    """The frequency method's transfer functions: of the Newmark recurrence ('newmark', the time
    domain's own, so that the two methods agree to their noise) or of the continuous model ('exact')."""

    discretisation: str = "newmark"

    def __post_init__(self):
        _choice("discretisation", self.discretisation, DISCRETISATIONS)


@dataclass(frozen=True)
class Conventions:
    """How the records are read into the reported numbers.

    stroke : {'signed', 'absolute'}
        F3: the largest signed stroke f_di over time, as the paper (Eq. 34), or the largest |f_di|.
    load_factor : {'signed', 'absolute'}
        F2: the RMS of the four-wheel mean of F_di/G_i (Eq. 25 as printed) or of |F_di/G_i|.
    exposure_hours : float, (0, 24]
        The daily exposure of the ISO 2631-1 health guidance reported with the comfort quantities.
    bounds : DesignBounds
        The box whose violations a result flags (``out_of_bounds``); the paper's by default.
    """

    stroke: StrokeMode = "signed"
    load_factor: LoadFactorMode = "signed"
    exposure_hours: float = 8.0
    bounds: DesignBounds = field(default=PAPER_BOUNDS)

    def __post_init__(self):
        for name, (_, choices) in CONVENTION_CHOICES.items():
            _choice(name, getattr(self, name), choices)
        hours = require_positive("exposure_hours", self.exposure_hours)
        if hours > EXPOSURE_LIMIT_HOURS:
            raise InputError("exposure_hours", self.exposure_hours, f"at most {EXPOSURE_LIMIT_HOURS:g} hours a day")
        object.__setattr__(self, "exposure_hours", hours)
        if not isinstance(self.bounds, DesignBounds):
            raise InputError("bounds", self.bounds, "a workbench.vehicle.DesignBounds")

    def field(self, objective: str) -> str:
        """The field of a result behind objective 'F1', 'F2' or 'F3' in these conventions
        ('F2_absolute' and 'F3_absolute' for the absolute variants)."""
        if objective == "F2" and self.load_factor == "absolute":
            return "F2_absolute"
        if objective == "F3" and self.absolute_f3:
            return "F3_absolute"
        return objective

    def convention(self, objective: str) -> str:
        """'signed' or 'absolute': the convention of objective 'F2' or 'F3' (F1 has one)."""
        return {"F2": self.load_factor, "F3": self.stroke}.get(objective, "")

    @property
    def absolute_f2(self) -> bool:
        """Whether F2 is read in the absolute convention."""
        return self.load_factor == "absolute"

    @property
    def absolute_f3(self) -> bool:
        """Whether F3 is read in the absolute convention (the largest |f_di|)."""
        return self.stroke == "absolute"

    def require_zero_mean_f2(self, where: str) -> None:
        """Refuse F2's absolute convention ``where`` the load factors have a mean (a nonlinear car): its
        Gaussian form E|x||y| needs zero-mean load factors; the time domain has it from the records."""
        if self.absolute_f2:
            raise InputError("load_factor", self.load_factor, f"'signed' for {where} (the Gaussian |x||y| formula "
                             "needs zero-mean load factors; use the time domain)")

    def to_dict(self) -> dict:
        """The conventions as the results' JSON names them."""
        return {"stroke_mode": self.stroke, "load_factor": self.load_factor}


@dataclass(frozen=True)
class Execution:
    """Where and in what pieces :func:`~workbench.evaluation.evaluate` runs; the same numbers whatever
    they are. ``pool``: a :mod:`workbench.parallel` executor (e.g. a Dask cluster), or serial;
    ``chunk``: designs per block (about 3 MB per design-realization on the paper's grid);
    ``progress``: called with the number of design-realizations finished after each block."""

    pool: object = None
    chunk: int = 64
    progress: "Callable[[int], None] | None" = None

    def __post_init__(self):
        object.__setattr__(self, "chunk", require_int("chunk", self.chunk, 1))
