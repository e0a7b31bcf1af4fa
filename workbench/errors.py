"""Errors and warnings raised by the workbench.

Every complaint about user input is an :class:`InputError`, a ``ValueError`` that names the
parameter, the value given and the accepted range, so that the CLI can print it as one line and
exit with status 2.
"""

from __future__ import annotations

import math
from typing import Any


class InputError(ValueError):
    """A parameter value outside what the workbench accepts.

    Parameters
    ----------
    parameter : str
        Name of the parameter (a field name, a CLI option or a study-file key path).
    value : object
        The offending value, as given.
    accepted : str
        What would have been accepted, in words (``"a finite number > 0"``).
    """

    def __init__(self, parameter: str, value: Any, accepted: str) -> None:
        self.parameter = parameter
        self.value = value
        self.accepted = accepted
        super().__init__(f"{parameter} = {value!r} is invalid: expected {accepted}")


class NumericalError(ArithmeticError):
    """A computation produced NaN or Inf, or the model is numerically unusable."""


class NyquistWarning(UserWarning):
    """Road harmonics lie above the Nyquist frequency of the time step and alias when sampled."""


class OutOfBoundsWarning(UserWarning):
    """A design lies outside the optimisation bounds; it is analysed, but flagged."""


class PlausibilityWarning(UserWarning):
    """An input, or the car's state at rest, lies outside a passenger car's range: computed, but flagged."""


class StudyWarning(UserWarning):
    """A study's result needs care to read (x_R outside the hypervolume box): computed, but flagged."""


class TimeStepWarning(UserWarning):
    """The time step resolves the model's fastest mode coarsely: the numbers carry a period error."""


def available_memory() -> int:
    """Bytes of memory this process may plan to use: the machine's available physical memory
    (``/proc/meminfo``; the physical size where that is not readable)."""
    import os
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def require_fits(parameter: str, value, need_bytes: float, what: str) -> None:
    """Refuse work whose results cannot fit in half the available memory: one line with the estimate."""
    limit = available_memory() / 2
    if need_bytes > limit:
        raise InputError(parameter, value, f"a smaller value: {what} would need {need_bytes / 2**30:.3g} GiB of "
                         f"memory, and this machine has {limit / 2**30:.3g} GiB to spare (half of what is available)")


#: Words a user reaches for that name no parameter, and the parameter they mean.
HINTS = {"mass": "body_mass", "sprung_mass": "body_mass", "weight": "total_mass", "track": "b_l and b_r",
         "cg": "l_f and l_r (or weight_distribution)", "tyre_rate": "tyre_stiffness", "tire_stiffness": "tyre_stiffness"}


def one_of(names, given: str | None = None) -> str:
    """``"one of a, b, c"``, with ``" (did you mean b?)"`` when ``given`` is close to a name (or a
    word of :data:`HINTS` whose meaning is among the names)."""
    import difflib
    text = "one of " + ", ".join(names)
    hint = HINTS.get(str(given))
    if hint is not None and hint.split(" ")[0] in names:
        return text + f" (did you mean {hint}?)"
    close = difflib.get_close_matches(str(given), list(names), n=1) if given is not None else []
    return text + (f" (did you mean {close[0]}?)" if close else "")


def keyword_checked(kind: str):
    """Class decorator for a dataclass: an unknown keyword argument raises :class:`InputError`
    naming it, the accepted names and the closest one (instead of a bare ``TypeError``)."""
    def decorate(cls):
        import dataclasses
        init = cls.__init__
        names = tuple(f.name for f in dataclasses.fields(cls))

        def __init__(self, *args, **kwargs):
            for key in kwargs:
                if key not in names:
                    raise InputError(kind, key, one_of(names, key))
            init(self, *args, **kwargs)
        __init__.__doc__ = init.__doc__
        cls.__init__ = __init__
        return cls
    return decorate


def require_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`InputError` unless it is finite and > 0."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(name, value, "a finite number > 0") from None
    if isinstance(value, bool) or not math.isfinite(number) or number <= 0.0:
        raise InputError(name, value, "a finite number > 0")
    return number


def require_nonnegative(name: str, value: Any, *, strict: bool = False) -> float:
    """Return ``value`` as a float, or raise :class:`InputError` unless it is finite and >= 0 (> 0 if ``strict``)."""
    accepted = "a finite number > 0" if strict else "a finite number >= 0"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(name, value, accepted) from None
    if isinstance(value, bool) or not math.isfinite(number) or number < 0.0 or (strict and number == 0.0):
        raise InputError(name, value, accepted)
    return number


def require_int(name: str, value: Any, minimum: int) -> int:
    """Return ``value`` as an int, or raise :class:`InputError` unless it is an integer >= minimum."""
    if isinstance(value, bool):
        raise InputError(name, value, f"an integer >= {minimum}")
    try:
        number = int(value)
    except (TypeError, ValueError):
        raise InputError(name, value, f"an integer >= {minimum}") from None
    if number != value and not (isinstance(value, str) and str(number) == value.strip()):
        raise InputError(name, value, f"an integer >= {minimum}")
    if number < minimum:
        raise InputError(name, value, f"an integer >= {minimum}")
    return number


class SensitivityWarning(UserWarning):
    """A Sobol index whose confidence interval is wider than the index (the sample does not resolve it)."""
