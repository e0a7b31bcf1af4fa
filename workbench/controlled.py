"""The controlled car in the time domain: a controller's arrays for the Newton kernel
(:func:`control_arrays`) and the periodic start of a controlled car (:func:`controlled_start`).

A controller runs inside the nonlinear car's compiled stepper (:mod:`workbench.kernels.newton`,
:mod:`workbench.kernels.control`): the semi-active laws set each corner's damping coefficient once a step,
the LQR adds its saturated tension to the residual and takes the dense Newton update.
"""

from __future__ import annotations

import numpy as np

from workbench.control import Controller, controller_batch
from workbench.model import SystemMatrices
from workbench.vehicle import Vehicle

#: Seconds of road the controlled car steps before t = 0 on a periodic start, from the passive car's
#: periodic state: the transient of switching the controller on decays over it (the controlled car's
#: slowest mode, the body's, decays by e^(-2π ζ f t) ≈ 2e-4 at 1 Hz and ζ = 0.25).
CONTROL_PREROLL = 5.0


def control_arrays(controller: "Controller | tuple[Controller, ...] | None", system: SystemMatrices,
                   vehicle: Vehicle, dt: float, speed: float) -> "tuple[np.ndarray, np.ndarray] | None":
    """The kernel's (cp (D, 4, 8), gain (D, 4, 20)) of one controller, or one per design; None: passive."""
    batch = controller_batch(controller, system.n_designs)
    if batch is None:
        return None
    cp = np.stack([c.corner_rows(dt) for c in batch])
    gain = np.zeros((system.n_designs, 4, 20))
    if not batch[0].semi_active:
        from workbench.lqr import closed_loop, lqr_gains
        gain = lqr_gains(system, vehicle.linear_part(), batch, speed)
        closed_loop(system, gain)  # refuses an unstable loop by name
    return cp, gain


def controlled_start(step, system: SystemMatrices, vehicle: Vehicle, elements, random, period: int, dt: float,
                     controls) -> np.ndarray:
    """The controlled car's state at t = 0 (D, R, 16) on a periodic road: ``step`` (the kernel's driver,
    :func:`workbench.nonlinear.step_newton`) over the last :data:`CONTROL_PREROLL` seconds of the period
    and its first sample, from the passive linear part's periodic state there."""
    from workbench.compiled import periodic_start
    m = int(min(period - 1, round(CONTROL_PREROLL / dt)))
    s_pre = periodic_start(system, vehicle, random, period, dt, at=period - m)
    r = np.concatenate([random.displacement[..., period - m:period], random.displacement[..., :1]], axis=-1)
    rd = np.concatenate([random.velocity[..., period - m:period], random.velocity[..., :1]], axis=-1)
    out = step(system, vehicle, r, rd, dt, s_pre[..., :8], s_pre[..., 8:], elements, records=False, accelerations=False,
               controls=controls)
    return out.final
