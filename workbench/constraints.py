"""A study's constraints: a quantity (an objective, an ISO 2631-1 value, a contact or lift-off share)
with a limit such as ``"<= 0.01"``, checked on every evaluated design; the infeasible ones are
dominated by pymoo's constrained domination.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any




#: The comfort objective of a study (``[objectives] comfort``): the paper's F1 (the band-method Wk RMS,
#: m/s²), the ISO 2631-1 total value a_v (m/s²) or the vibration dose value (m/s^1.75).
COMFORT_OBJECTIVES = ("a_w", "a_v", "vdv")


#: What a ``[constraints]`` key may limit: the quantity, with its unit and how it is taken over
#: realizations and wheels. Each is the value the study reports for a design.
CONSTRAINT_QUANTITIES: dict[str, str] = {
    "F1": "F1, m/s² (the comfort objective)", "F2": "F2 (in the study's F2 convention)",
    "F3": "F3, mm (the stroke objective)",
    "a_w": "ISO 2631-1 Wk filter-method RMS, m/s²", "a_v": "ISO 2631-1 total value, m/s²",
    "vdv": "vibration dose value, m/s^1.75", "mtvv": "maximum transient vibration value, m/s²",
    "crest_factor": "crest factor of the weighted seat acceleration", "peak": "peak |a_w|, m/s²",
    "absorbed_power": "absorbed power at the seat (vertical), W: the US Army's 6 W criterion (docs/method.md)",
    "airborne_fraction": "fraction of the time a wheel is airborne (the worst wheel)",
    "bump_fraction": "fraction of the time a bump stop is in contact (the worst wheel)",
    "rebound_fraction": "fraction of the time a rebound stop is in contact (the worst wheel)",
    "peak_load_factor": "largest |F_di|/G_i over wheels and realizations",
    "contact_probability": "P(contact force <= 0.2 × static load), the worst wheel (time: the measured fraction; "
                           "frequency: the Gaussian estimate)",
}


#: Constraint quantities that only the time domain gives (they need the records).
TIME_ONLY_QUANTITIES = frozenset({"vdv", "mtvv", "airborne_fraction", "bump_fraction", "rebound_fraction",
                                  "peak_load_factor"})


_LIMIT = re.compile(r"^\s*(<=|>=)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")


_LIMIT_WORDS = "a limit such as \"<= 0.315\" or \">= 0.1\" (a bare number means <=)"


@dataclass(frozen=True)
class Constraint:
    """``quantity op limit`` from a study's ``[constraints]`` (op '<=' or '>=')."""

    quantity: str
    op: str
    limit: float

    def violation(self, value: float) -> float:
        """pymoo's inequality g (feasible when g <= 0), scaled by the limit so that constraints of
        different units weigh alike in constrained domination."""
        g = value - self.limit if self.op == "<=" else self.limit - value
        return g / (abs(self.limit) if self.limit != 0 else 1.0)

    def text(self) -> str:
        return f"{self.quantity} {self.op} {self.limit:g}"


def violations(constraints: "tuple[Constraint, ...]", values: dict) -> list[float]:
    """pymoo's g of each constraint for a design's constrained ``values`` (quantity -> value)."""
    return [c.violation(values[c.quantity]) for c in constraints]


def is_feasible(constraints: "tuple[Constraint, ...]", values: dict) -> bool:
    """Whether a design's constrained ``values`` meet every constraint (g <= 0)."""
    return all(g <= 0.0 for g in violations(constraints, values))


def _limit_ok(value: Any) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return math.isfinite(value)
    match = _LIMIT.match(value)
    return match is not None and math.isfinite(float(match.group(2)))


def parse_constraint(quantity: str, value: Any) -> Constraint:
    """A constraint from a ``[constraints]`` entry (already checked by :data:`workbench.schema.SCHEMA`)."""
    if isinstance(value, (int, float)):
        return Constraint(quantity, "<=", float(value))
    match = _LIMIT.match(value)
    return Constraint(quantity, match.group(1), float(match.group(2)))
