"""suspension-workbench: multi-objective design of a passenger car's passive suspension."""

from workbench.errors import InputError, NumericalError, NyquistWarning, OutOfBoundsWarning
from workbench.vehicle import (
    DESIGN_NAMES, PAPER_BOUNDS, Design, DesignBounds, Vehicle, symbolic_model, system_matrices,
)

__version__ = "0.1.0"
__all__ = [
    "DESIGN_NAMES", "PAPER_BOUNDS", "Design", "DesignBounds", "InputError", "NumericalError",
    "NyquistWarning", "OutOfBoundsWarning", "Vehicle", "symbolic_model", "system_matrices",
]
