"""The Newmark method's accuracy at a time step: the period error of the average-acceleration method
(β = 1/4, γ = 1/2) at the model's fastest mode, and the check every time-domain analysis makes."""

from __future__ import annotations

import warnings

import numpy as np

from workbench.errors import InputError, TimeStepWarning
from workbench.model import SystemMatrices, highest_natural_frequency

#: The average-acceleration (trapezoidal) Newmark method's parameters: unconditionally stable, no numerical
#: damping, second-order accurate.
BETA, GAMMA = 0.25, 0.5
#: The Newmark start of a record: the periodic steady state of the road's period, or rest.
INITIAL_STATES: tuple[str, ...] = ("periodic", "rest")
#: The frequency domain's model: the Newmark recurrence's response at dt, or the continuous model.
DISCRETISATIONS: tuple[str, ...] = ("newmark", "exact")

#: The period error of the average-acceleration method at the model's highest natural frequency
#: above which an evaluation warns (JSON ``warnings``) and above which it is refused. The paper's
#: dt = 0.01 s gives 8.3 % at x_R's wheel hop (16.4 Hz), which moves F1 and F2 by under 1 % against
#: the exact frequency domain (docs/method.md): below the warning; dt = 0.02 s gives 29 %, and
#: dt = 0.5 s, which doubles F2, 1 500 %.
PERIOD_ERROR_WARN, PERIOD_ERROR_REFUSE = 0.10, 0.50


def newmark_period_error(f: "float | np.ndarray", dt: float) -> "float | np.ndarray":
    """The relative period elongation T̄/T − 1 of average-acceleration Newmark (β = 1/4, γ = 1/2) for a
    mode of f Hz at step dt: the method's free vibration has tan(Ω dt/2) = ω dt/2, so
    T̄/T = (ω dt/2) / arctan(ω dt/2) ≈ 1 + (ω dt)²/12 (T. J. R. Hughes, The Finite Element Method,
    2000, §9.3; K.-J. Bathe, Finite Element Procedures, 1996, §9.4)."""
    x = np.pi * np.asarray(f, dtype=float) * dt  # ω dt / 2
    return np.where(x > 0, x / np.arctan(np.where(x > 0, x, 1.0)) - 1.0, 0.0)


def check_time_step(system: SystemMatrices, dt: float) -> str | None:
    """Refuse a time step whose period error at the model's highest natural frequency exceeds
    :data:`PERIOD_ERROR_REFUSE`; above :data:`PERIOD_ERROR_WARN` warn (:class:`TimeStepWarning`) and
    return the note. Returns None when dt resolves every mode well."""
    f = highest_natural_frequency(system)
    error = float(newmark_period_error(f, dt))
    if error <= PERIOD_ERROR_WARN:
        return None
    # the largest dt at each limit: x / arctan(x) = 1 + e, solved by bisection on x = π f dt
    def limit(e: float) -> float:
        lo, hi = 0.0, 10.0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if mid / np.arctan(mid) - 1.0 < e else (lo, mid)
        return lo / (np.pi * f)
    if error > PERIOD_ERROR_REFUSE:
        raise InputError("dt", dt, f"a time step at which Newmark's period error at the model's highest natural "
                         f"frequency ({f:.3g} Hz) is at most {PERIOD_ERROR_REFUSE:.0%}: dt <= {limit(PERIOD_ERROR_REFUSE):.3g} s "
                         f"(this one: {error:.0%}; dt <= {limit(PERIOD_ERROR_WARN):.3g} s keeps it under "
                         f"{PERIOD_ERROR_WARN:.0%})")
    note = (f"dt = {dt:g} s resolves the highest natural frequency ({f:.3g} Hz) with a Newmark period error of "
            f"{error:.0%} (above {PERIOD_ERROR_WARN:.0%}): the wheel-hop response, F2 and F3 carry it; "
            f"dt <= {limit(PERIOD_ERROR_WARN):.3g} s keeps it under {PERIOD_ERROR_WARN:.0%}")
    warnings.warn(note, TimeStepWarning, stacklevel=3)
    return note
