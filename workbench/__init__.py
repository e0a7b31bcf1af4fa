"""suspension-workbench: multi-objective design of a passenger car's suspension, passive and controlled."""

from workbench.errors import InputError, NumericalError, NyquistWarning, OutOfBoundsWarning
from workbench.model import symbolic_model, system_matrices
from workbench.vehicle import DESIGN_NAMES, PAPER_BOUNDS, Design, DesignBounds, Vehicle

__version__ = "0.1.0"

#: The API's front door, ``import workbench as wb``: each name is imported on first use, so that
#: importing the package stays light (no numba, no pymoo) until an analysis runs.
_LAZY = {"evaluate": "workbench.evaluation", "frequency_evaluate": "workbench.frequency",
         "simulate": "workbench.evaluation", "modal_analysis": "workbench.modal", "flat_ride": "workbench.modal",
         "load_study": "workbench.study", "run_study": "workbench.optimize", "Road": "workbench.road",
         "Payload": "workbench.statics", "Condition": "workbench.conditions", "Mission": "workbench.conditions",
         "laden_statics": "workbench.model", "Problem": "workbench.problem",
         "sensitivity": "workbench.sobol", "TimeFidelity": "workbench.settings",
         "FrequencyFidelity": "workbench.settings", "Conventions": "workbench.settings",
         "Execution": "workbench.settings", "Skyhook": "workbench.control", "OnOff": "workbench.control",
         "Groundhook": "workbench.control", "Hybrid": "workbench.control", "ADD": "workbench.control",
         "LQR": "workbench.control", "parse_controller": "workbench.control", "optimal_bound": "workbench.bound"}


def __getattr__(name: str):
    import importlib
    if name in ("plotting", "lab", "parallel"):
        return importlib.import_module(f"workbench.{name}")
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The front door's names and the module's own: what tab completion offers (the lazy names included)."""
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "DESIGN_NAMES", "PAPER_BOUNDS", "Design", "DesignBounds", "InputError", "NumericalError",
    "NyquistWarning", "OutOfBoundsWarning", "Vehicle", "symbolic_model", "system_matrices", "plotting", "lab",
    "parallel", *_LAZY,
]
