"""The active suspension's linear-quadratic regulator: its state-space model, its gain and its closed loop.

The model is the CasADi model's matrices (:func:`workbench.model.system_matrices`) in state-space form,
with the actuator tensions u (4, one per corner, the sign of the suspension tension: −u on the body
corner, +u on the wheel, so B_u = −Sᵀ with S the stroke rows) and the road heights r at the four wheels
as states of a shaping filter:

    M z̈ + C ż + K z = B_disp r + B_vel ṙ + B_u u,     ṙ = −ω₀ r + w   (w white, per wheel)

ISO 8608's waviness 2 has a white road velocity; the filter's corner ω₀ = 2π n₀ V keeps the road height
stationary (n₀ = :attr:`LQR.road_wavenumber`). Each wheel's road is its own filter: the gain ignores the
two tracks' coherence and the wheelbase delay, which only the frequency and time domains see.

The cost is the mean of z̈_seat² + q_t Σ(ΔF_t,i/G_i)² + q_s Σ(f_i / 0.1 m)² + q_u Σ(u_i / 1 kN)², with the
dynamic tyre load ΔF_t,i = k_t (r_i − z_w,i) + c_t (ṙ_i − ż_w,i) taken at its drift part (ṙ = −ω₀ r): the
white part of ṙ adds a constant the gain cannot change. The seat's acceleration does not depend on u
(the seat hangs on the body), so there is no state-control cross weight, and the gain's car-state block
solves the Riccati equation of the car alone, (A, B, Q_xx, R), whatever the road model
(``tests/test_control.py``). The gain u = −K [z; ż; r] comes from scipy's continuous algebraic
Riccati solver on the car's 16 states; its road block, the road's dynamics being −ω₀ I, from one linear
solve (the same gain as the 20-state Riccati equation's, to 1e-8 in the test).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from workbench.control import LQR
from workbench.errors import NumericalError
from workbench.model import SystemMatrices
from workbench.vehicle import Vehicle

__all__ = ["actuator_matrix", "state_space", "cost_weights", "lqr_gains", "closed_loop", "STROKE_SCALE",
           "FORCE_SCALE"]

#: The cost's scales: strokes per 0.1 m, forces per 1 kN.
STROKE_SCALE, FORCE_SCALE = 0.1, 1000.0


def actuator_matrix(system: SystemMatrices) -> np.ndarray:
    """B_u = −Sᵀ (D, 8, 4): the generalized forces of unit corner tensions."""
    return -np.swapaxes(system.stroke, 1, 2)


def road_pole(controller: LQR, speed: float) -> float:
    """ω₀ = 2π n₀ V (rad/s), the road filter's corner."""
    return 2.0 * np.pi * controller.road_wavenumber * speed


def state_space(system: SystemMatrices, omega0: float) -> tuple[np.ndarray, np.ndarray]:
    """The augmented model X = [z; ż; r] (20 states): A (D, 20, 20) and B (D, 20, 4)."""
    D = system.n_designs
    Minv = np.linalg.inv(system.M)
    A = np.zeros((D, 20, 20))
    A[:, :8, 8:16] = np.eye(8)
    A[:, 8:16, :8] = -Minv @ system.K
    A[:, 8:16, 8:16] = -Minv @ system.C
    A[:, 8:16, 16:] = Minv @ (system.B_disp - omega0 * system.B_vel)
    A[:, 16:, 16:] = -omega0 * np.eye(4)
    B = np.zeros((D, 20, 4))
    B[:, 8:16] = Minv @ actuator_matrix(system)
    return A, B


def cost_weights(system: SystemMatrices, vehicle: Vehicle, controller: LQR, omega0: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Q (D, 20, 20) and R (4, 4) of the cost (module docstring): Q = Hᵀ W H over the outputs
    z̈_seat, ΔF_t,i/G_i and f_i / 0.1 m."""
    D = system.n_designs
    Minv = np.linalg.inv(system.M)
    H = np.zeros((D, 9, 20))
    H[:, 0, :8] = -(Minv @ system.K)[:, 0]
    H[:, 0, 8:16] = -(Minv @ system.C)[:, 0]
    for i in range(4):
        G = system.static_load[:, i]
        H[:, 1 + i, 4 + i] = -vehicle.tyre_stiffness / G
        H[:, 1 + i, 12 + i] = -vehicle.tyre_damping / G
        H[:, 1 + i, 16 + i] = (vehicle.tyre_stiffness - omega0 * vehicle.tyre_damping) / G
    H[:, 5:9, :8] = system.stroke / STROKE_SCALE
    W = np.diag([1.0] + [controller.tyre] * 4 + [controller.stroke] * 4)
    Q = np.swapaxes(H, 1, 2) @ W @ H
    return 0.5 * (Q + np.swapaxes(Q, 1, 2)), controller.force / FORCE_SCALE**2 * np.eye(4)


def lqr_gains(system: SystemMatrices, vehicle: Vehicle, controllers, speed: float) -> np.ndarray:
    """The gain K (D, 4, 20) of each design's :class:`LQR` (one per design): u = −K [z; ż; r]. Raises
    :class:`NumericalError` naming the design if the Riccati equation has no stabilizing solution."""
    from scipy.linalg import solve_continuous_are
    D = system.n_designs
    gains = np.empty((D, 4, 20))
    for d, controller in enumerate(controllers):
        omega0 = road_pole(controller, speed)
        A, B = (m[0] for m in state_space(system[d:d + 1], omega0))
        Q, R = cost_weights(system[d:d + 1], vehicle, controller, omega0)
        Q = Q[0]
        try:  # the car's own Riccati equation (16 states): the road's states cannot be controlled
            P11 = solve_continuous_are(A[:16, :16], B[:16], Q[:16, :16], R)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise NumericalError(f"the LQR's Riccati equation has no stabilizing solution for design "
                                 f"{np.array2string(system.designs[d], separator=', ')}: {exc}") from None
        K_car = np.linalg.solve(R, B[:16].T @ P11)
        # the road block of the Riccati equation, (A_cl − ω₀ I)ᵀ P₁₂ = −(P₁₁ A_xr + Q_xr): linear, the road's
        # dynamics being −ω₀ I (one Riccati solve of 16 states and this, for half the time of the 20-state one)
        A_cl = A[:16, :16] - B[:16] @ K_car
        P12 = np.linalg.solve(A_cl.T - omega0 * np.eye(16), -(P11 @ A[:16, 16:] + Q[:16, 16:]))
        gains[d] = np.linalg.solve(R, B[:16].T @ np.hstack([P11, P12]))
    return gains


def closed_loop(system: SystemMatrices, gains: np.ndarray) -> tuple[SystemMatrices, np.ndarray]:
    """The unsaturated closed loop u = −K [z; ż; r] as a model of the same form, and the road's direct
    share of the load factors (D, 4, 4), F_di/G_i per road height at each wheel.

    M z̈ + (C + B_u K_v) ż + (K + B_u K_z) z = (B_disp − B_u K_r) r + B_vel ṙ, and the dynamic tyre load,
    by the wheel's equilibrium, is Eqs. 26-29's minus the tension u: F_d + K_z z + K_v ż + K_r r."""
    Bu = actuator_matrix(system)
    Kz, Kv, Kr = gains[:, :, :8], gains[:, :, 8:16], gains[:, :, 16:]
    G = system.static_load[:, :, None]
    load_z, load_v = system.load_z + Kz, system.load_v + Kv
    factor_z, factor_v = load_z / G, load_v / G
    closed = dataclasses.replace(
        system, C=system.C + Bu @ Kv, K=system.K + Bu @ Kz, B_disp=system.B_disp - Bu @ Kr,
        load_z=load_z, load_v=load_v, factor_z=factor_z, factor_v=factor_v,
        mean_factor_z=factor_z.mean(axis=1, keepdims=True), mean_factor_v=factor_v.mean(axis=1, keepdims=True))
    Minv = np.linalg.inv(closed.M)
    A = np.concatenate([np.concatenate([np.zeros_like(Minv), np.broadcast_to(np.eye(8), Minv.shape)], -1),
                        np.concatenate([-Minv @ closed.K, -Minv @ closed.C], -1)], -2)
    growth = np.linalg.eigvals(A).real.max(axis=-1)
    if np.any(growth >= 0):
        d = int(np.argmax(growth))
        raise NumericalError(f"the LQR's closed loop is unstable (eigenvalue real part {growth[d]:.3g} 1/s) for "
                             f"design {np.array2string(system.designs[d], separator=', ')}")
    return closed, Kr / G
