"""Controlled suspensions (issue 36): each check against an independent fact, an exact identity
(the degenerate damper range, the vertical force balance, F·v ≥ 0), a second method (scipy's Riccati
solver on a model assembled here; the frequency domain against the time domain) or the law as written
in Python against the compiled engine."""

import warnings

import numpy as np
import pytest

import workbench as wb
from workbench.control import LAWS, LQR, ADD, Groundhook, Hybrid, OnOff, Skyhook, parse_controller, semi_active_command
from workbench.errors import InputError
from workbench.evaluation import simulate
from workbench.model import system_matrices
from workbench.nonlinear import nonlinear_evaluation

SEMI_ACTIVE = (Skyhook, OnOff, Groundhook, Hybrid, ADD)
X_R = wb.Design()


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wb.NyquistWarning)
        yield


def road(cls="C", speed=20.0, duration=20.0):
    return wb.Road(road_class=cls, speed=speed, duration=duration)


@pytest.mark.parametrize("law", SEMI_ACTIVE)
@pytest.mark.parametrize("initial", ["rest", "periodic"])
def test_a_degenerate_range_is_the_passive_car(law, initial):
    """c_min = c_max = the design's damping on both axles: the passive car, in both time engines (the
    linear car's compiled recurrence and the Newton stepper). 1e-9 relative: the engines agree to rounding
    (1e-13), the controlled stepper adds its c·v in another order."""
    c = X_R.c_front
    assert X_R.c_rear == c
    controlled = nonlinear_evaluation(X_R, road=road(), realizations=2, initial=initial,
                                      controller=law(c_min=c, c_max=c))[0]
    for engine in ("compiled", "nonlinear"):
        passive = wb.evaluate(X_R, road=road(), fidelity=wb.TimeFidelity(realizations=2, initial=initial,
                                                                          engine=engine)).metrics
        for name in ("F1", "F2", "F3", "rms_z", "rms_zddot", "rms_stroke"):
            np.testing.assert_allclose(getattr(controlled, name), getattr(passive, name), rtol=1e-9, err_msg=name)


@pytest.mark.parametrize("controller", [Skyhook(), OnOff(tau=0.02), Groundhook(), Hybrid(), ADD(), LQR()],
                         ids=lambda c: c.law)
def test_the_vertical_forces_balance_on_every_sample(controller):
    """Σ m z̈ over the seat, the body and the wheels equals Σ ΔF_tyre: the suspension and seat forces are
    internal whatever the controller. 1e-9 of the largest tyre force: the stepper's residual tolerance is
    1e-9 of the largest static load."""
    vehicle = wb.Vehicle()
    response = simulate(X_R, road=road(duration=10.0), realizations=1, controller=controller)
    M = np.diag(system_matrices(X_R, vehicle).M[0])
    a = response.zddot[0, 0]
    inertia = M[0] * a[0] + M[1] * a[1] + (M[4:, None] * a[4:]).sum(axis=0)
    tyres = response.wheel_load[0, 0].sum(axis=0)
    scale = np.abs(response.wheel_load).max()
    assert np.abs(inertia - tyres).max() <= 1e-9 * scale


@pytest.mark.parametrize("cls", ["C", "D"])
@pytest.mark.parametrize("law", SEMI_ACTIVE)
def test_every_semi_active_law_is_dissipative_and_follows_its_law(law, cls):
    """On class C and D at 20 m/s: no sample with F·v < 0, and the engine's tension is the Python law's
    command from the previous sample, held over the step, times the stroke rate (1e-9 N s/m: the command's
    arithmetic, recomputed from the records)."""
    controller = law(c_min=400.0, c_max=4500.0)
    response = simulate(X_R, road=road(cls, duration=10.0), realizations=1, controller=controller)
    system = system_matrices(X_R, wb.Vehicle())
    S = system.stroke[0]
    v, z, a = response.zdot[0, 0], response.z[0, 0], response.zddot[0, 0]
    rate, F = S @ v, response.corner_force[0, 0]
    assert np.all(F * rate >= 0.0)
    c_sky, c_ground, alpha, code = controller._law_row()
    held = np.empty((4, rate.shape[1] - 1))
    for i in range(4):
        vb, ab = S[i, :4] @ v[:4], S[i, :4] @ a[:4]
        for k in range(rate.shape[1] - 1):
            held[i, k] = semi_active_command(code, rate[i, k], vb[k], v[4 + i, k], ab[k], 400.0, 4500.0, c_sky,
                                             c_ground, alpha)
    np.testing.assert_allclose(F[:, 1:], held * rate[:, 1:], rtol=0, atol=1e-9 * np.abs(rate).max())
    assert np.all((held >= 400.0) & (held <= 4500.0))


@pytest.mark.parametrize("cls", ["C", "D"])
def test_no_passivity_violation_is_reported_with_a_lag(cls):
    """The evaluation's passivity count is 0 for every semi-active law, here with a 20 ms actuator lag."""
    for law in SEMI_ACTIVE:
        ev = wb.evaluate(X_R, road=road(cls), fidelity=wb.TimeFidelity(realizations=2), controller=law(tau=0.02))
        assert ev.to_dict()["controller"]["passivity_violations"] == 0
        assert ev.to_dict()["controller"]["mean_power_W"]["mean"] == 0.0


def _independent_model(design: wb.Design, vehicle: wb.Vehicle):
    """The car's A, B and the LQR's Q_xx, R assembled here from the model's M, C, K and stroke rows."""
    sm = system_matrices(design, vehicle)
    M, C, K, S, G = sm.M[0], sm.C[0], sm.K[0], sm.stroke[0], sm.static_load[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((8, 8)), np.eye(8)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((8, 4)), -Minv @ S.T])
    q = LQR()
    rows = [np.concatenate([-(Minv @ K)[0], -(Minv @ C)[0]])]
    weights = [1.0]
    for i in range(4):  # the tyre's load per static load, through the car's states only
        row = np.zeros(16)
        row[4 + i], row[12 + i] = -vehicle.tyre_stiffness / G[i], -vehicle.tyre_damping / G[i]
        rows.append(row)
        weights.append(q.tyre)
    for i in range(4):
        rows.append(np.concatenate([S[i] / 0.1, np.zeros(8)]))
        weights.append(q.stroke)
    H = np.array(rows)
    return A, B, H.T @ np.diag(weights) @ H, q.force / 1e6 * np.eye(4)


def test_the_lqr_gain_solves_the_cars_own_riccati_equation():
    """The gain's car-state block equals scipy's solution of (A, B, Q_xx, R) assembled here (1e-8: two
    Riccati solves of a well-conditioned problem agree to about 1e-10), and the closed loop is stable."""
    from scipy.linalg import solve_continuous_are

    from workbench.lqr import lqr_gains
    vehicle = wb.Vehicle()
    A, B, Q, R = _independent_model(X_R, vehicle)
    P = solve_continuous_are(A, B, Q, R)
    K_ref = np.linalg.solve(R, B.T @ P)
    K = lqr_gains(system_matrices(X_R, vehicle), vehicle, [LQR()], 20.0)[0]
    np.testing.assert_allclose(K[:, :16], K_ref, rtol=1e-8, atol=1e-8 * np.abs(K_ref).max())
    assert np.linalg.eigvals(A - B @ K[:, :16]).real.max() < 0


def test_the_lqr_road_block_is_the_full_riccati_equations():
    """The whole gain, its road block included, equals scipy's solution of the 20-state Riccati equation of
    the augmented model (which the workbench splits into the car's equation and a linear solve). 1e-8 of
    the gain's largest entry: two solves of one well-conditioned problem (1e-10 and below seen)."""
    from scipy.linalg import solve_continuous_are

    from workbench.lqr import cost_weights, lqr_gains, road_pole, state_space
    vehicle, system = wb.Vehicle(), system_matrices(X_R, wb.Vehicle())
    for controller, speed in ((LQR(), 20.0), (LQR(tyre=100.0, stroke=0.1, road_wavenumber=0.05), 33.0)):
        omega0 = road_pole(controller, speed)
        A, B = state_space(system, omega0)
        Q, R = cost_weights(system, vehicle, controller, omega0)
        K_ref = np.linalg.solve(R, B[0].T @ solve_continuous_are(A[0], B[0], Q[0], R))
        K = lqr_gains(system, vehicle, [controller], speed)[0]
        np.testing.assert_allclose(K, K_ref, rtol=0, atol=1e-8 * np.abs(K_ref).max())


def test_the_lqr_frequency_domain_equals_its_time_domain():
    """The unsaturated closed loop: the frequency method's F1-F3 within 4 standard errors + 1 % of the
    time domain's mean over 50 realizations (the time domain's noise, and Davenport's peak formula for F3
    against sampled maxima)."""
    controller = LQR(f_max=1e9)
    fe = wb.evaluate(X_R, road=road(duration=50.0), method="frequency", controller=controller)
    ev = wb.evaluate(X_R, road=road(duration=50.0), fidelity=wb.TimeFidelity(realizations=50), controller=controller)
    F, se = ev.objectives()[0], ev.objective_standard_errors()[0]
    np.testing.assert_array_less(np.abs(fe.objectives()[0] - F), 4 * se + 0.01 * np.abs(F))


def _enumerated_lqr_steps(system, gain, f_max, r, rd, dt, n):
    """Average-acceleration Newmark of M z̈ + C ż + K z = B_disp r + B_vel ṙ + B_u clip(−K_lqr x) from
    rest, each step solved by trying the clip's 3⁴ saturation regimes (linear in each) until one is
    consistent: (n, 4) tensions. Written here, independently of the kernel's Newton step."""
    import itertools

    from workbench.newmark import BETA, GAMMA
    M, C, K, Bd, Bv = system.M[0], system.C[0], system.K[0], system.B_disp[0], system.B_vel[0]
    Bu = -system.stroke[0].T
    b0, z, v = 1.0 / (BETA * dt * dt), np.zeros(8), np.zeros(8)

    def tension(z, v, ri, pattern):
        raw = -gain @ np.concatenate([z, v, ri])
        return np.where(pattern == 0, raw, pattern * f_max), raw

    a = np.linalg.solve(M, Bd @ r[:, 0] + Bv @ rd[:, 0] + Bu @ np.clip(-gain[:, 16:] @ r[:, 0], -f_max, f_max))
    out = [np.clip(-gain[:, 16:] @ r[:, 0], -f_max, f_max)]
    for step in range(1, n):
        zp, vn, ap = z + dt * v + (0.5 - BETA) * dt * dt * a, v, a

        def residual(zi, pattern):
            ai = b0 * (zi - zp)
            vi = vn + dt * ((1 - GAMMA) * ap + GAMMA * ai)
            u, raw = tension(zi, vi, r[:, step], pattern)
            return M @ ai + C @ vi + K @ zi - Bd @ r[:, step] - Bv @ rd[:, step] - Bu @ u, raw, ai, vi, u
        for pattern in map(np.array, itertools.product([0, 1, -1], repeat=4)):
            r0 = residual(np.zeros(8), pattern)[0]
            A = np.stack([residual(e, pattern)[0] - r0 for e in np.eye(8)], axis=1)
            zi = np.linalg.solve(A, -r0)
            _, raw, ai, vi, u = residual(zi, pattern)
            if np.all(np.where(pattern == 0, np.abs(raw) <= f_max, pattern * raw >= f_max)):
                break
        else:
            raise AssertionError(f"no consistent saturation regime at step {step}")
        z, v, a = zi, vi, ai
        out.append(u)
    return np.array(out)


def test_a_saturating_lqr_is_the_enumerated_newmark_step():
    """From rest on class D at 20 m/s the default LQR at f_max = 1 kN saturates on many samples, where a Newton
    step that linearizes the clip cycles between regimes. The compiled stepper's tensions equal those of a
    Newmark step that tries every regime in numpy (written in this test). 1e-9 of f_max (1e-6 N): the two
    solve the same linear equations in another order, and the stiff gain (1e6 N/m) amplifies the
    displacements' rounding (1e-15 m) to the 1e-9 N seen."""
    from workbench.compiled import prepare_batch
    from workbench.controlled import control_arrays
    rd_road = wb.Road(road_class="D", speed=20.0, duration=3.0)
    controller = LQR(f_max=1000.0)
    response = simulate(X_R, road=rd_road, seed=3, realizations=1, initial="rest", controller=controller)
    _, vehicle, _, system, _, r, rd, _, _ = prepare_batch(X_R, rd_road, None, 3, 1, "rest")
    cp, gain = control_arrays(controller, system, vehicle, rd_road.dt, rd_road.speed)
    expected = _enumerated_lqr_steps(system, gain[0], cp[0, :, 6], r[0], rd[0], rd_road.dt, r.shape[-1])
    force = response.corner_force[0, 0].T
    assert np.mean(np.abs(expected) >= 1000.0 - 1e-9) > 0.1  # the clip is exercised
    np.testing.assert_allclose(force, expected, rtol=0, atol=1e-9 * 1000.0)


def test_controllers_are_checked_by_name():
    with pytest.raises(InputError, match="c_max_front"):
        Skyhook(c_min=3000, c_max_front=1000)
    with pytest.raises(InputError, match="alpha"):
        Hybrid(alpha=1.5)
    with pytest.raises(InputError, match="one of skyhook"):
        parse_controller("skyhok")
    with pytest.raises(InputError, match="a parameter of lqr"):
        parse_controller("lqr:c_sky=1")
    assert parse_controller("hybrid:alpha=0.25,c_max=4000") == Hybrid(alpha=0.25, c_max=4000.0)
    assert set(LAWS) == {"skyhook", "on-off", "groundhook", "hybrid", "add", "lqr"}
    with pytest.raises(InputError, match="'lqr' in the frequency domain"):
        wb.evaluate(X_R, method="frequency", controller=Skyhook())
    with pytest.raises(InputError, match="'nonlinear' or 'auto' for a controlled"):
        wb.evaluate(X_R, fidelity=wb.TimeFidelity(realizations=1, engine="compiled"), controller=Skyhook())
