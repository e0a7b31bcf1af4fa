"""Newmark integration: energy conservation, second-order accuracy against the exact harmonic
response, the periodic steady state, equilibrium identities and batching."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import Design, InputError, NumericalError
from workbench.profiles import RoadProfile
from workbench.road import Road
from workbench.timedomain import newmark_recurrence, run_recurrence, simulate, simulate_profile
from workbench.model import system_matrices

XR = Design.reference()


def test_undamped_average_acceleration_conserves_energy():
    # The trapezoidal rule conserves ½vᵀMv + ½zᵀKz exactly for a linear undamped system: only
    # rounding accumulates (≈ 1e-16 per step over 2000 steps).
    s = system_matrices(XR)
    M, K = s.M, s.K
    C = np.zeros_like(M)
    B = np.zeros((1, 8, 1))
    Phi, G0, G1 = newmark_recurrence(M, C, K, B, dt=0.01)
    rng = np.random.default_rng(1)
    s0 = rng.standard_normal((1, 1, 16)) * 1e-2
    states = run_recurrence(Phi, G0, G1, np.zeros((1, 1, 2001)), s0)[0, 0]
    z, v = states[:, :8], states[:, 8:]
    energy = 0.5 * np.einsum("ni,ij,nj->n", v, M[0], v) + 0.5 * np.einsum("ni,ij,nj->n", z, K[0], z)
    assert_allclose(energy, energy[0], rtol=1e-11)


def harmonic_profile(f: float, dt: float, n: int, amplitude: float = 0.01) -> RoadProfile:
    """A single harmonic at the front-right wheel only: r = A cos ωt."""
    t = dt * np.arange(n)
    w = 2 * np.pi * f
    disp = np.zeros((1, 4, n))
    vel = np.zeros((1, 4, n))
    disp[0, 0] = amplitude * np.cos(w * t)
    vel[0, 0] = -amplitude * w * np.sin(w * t)
    return RoadProfile(t, disp, vel, (0,))


def exact_harmonic_response(f: float, t: np.ndarray, amplitude: float = 0.01) -> np.ndarray:
    s = system_matrices(XR)
    w = 2 * np.pi * f
    H = np.linalg.solve(s.K[0] - w**2 * s.M[0] + 1j * w * s.C[0], s.B_disp[0][:, 0] + 1j * w * s.B_vel[0][:, 0])
    return np.real(np.outer(H, amplitude * np.exp(1j * w * t)))


@pytest.mark.parametrize("f", [1.0, 2.0])
def test_periodic_newmark_matches_the_exact_steady_state(f):
    # Newmark (average acceleration) has no amplitude error and a relative period error of
    # (ω dt)²/12: 3.3e-4 at 1 Hz and 1.3e-3 at 2 Hz for dt = 0.01 s. The steady-state response
    # of the damped system inherits errors of that order, so 2·(ω dt)² bounds it.
    dt, n = 0.01, 1001
    period = int(round(1 / (f * dt)))
    system = system_matrices(XR)
    r = simulate_profile(system, harmonic_profile(f, dt, n), dt, initial="periodic", period=period)
    exact = exact_harmonic_response(f, r.time)
    scale = np.abs(exact).max(axis=1, keepdims=True)
    err = np.abs(r.z[0, 0] - exact).max(axis=1, keepdims=True) / scale
    assert err.max() < 2 * (2 * np.pi * f * dt) ** 2


def test_newmark_is_second_order():
    # Halving dt divides the error by 4 for a second-order method; 3.6-4.4 allows the O(dt⁴) term.
    f, errors = 2.0, []
    for dt in (0.01, 0.005):
        n = int(round(1.0 / dt)) + 1
        period = int(round(1 / (f * dt)))
        r = simulate_profile(system_matrices(XR), harmonic_profile(f, dt, n), dt, initial="periodic", period=period)
        exact = exact_harmonic_response(f, r.time)
        errors.append(np.abs(r.z[0, 0, 1] - exact[1]).max())
    assert 3.6 < errors[0] / errors[1] < 4.4


def test_periodic_start_closes_the_period():
    r = simulate(XR, road=Road(), seed=2, realizations=2)
    # Sample 5000 (t = 50 s) is one road period after sample 0: the steady state repeats to rounding.
    for name in ("z", "zdot", "zddot"):
        a = getattr(r, name)
        assert_allclose(a[..., -1], a[..., 0], rtol=0, atol=1e-10 * np.abs(a).max())


def test_rest_start_is_at_rest():
    r = simulate(XR, road=Road(duration=2.0), seed=2, initial="rest")
    assert np.all(r.z[..., 0] == 0) and np.all(r.zdot[..., 0] == 0)


def test_constant_road_lifts_the_car_rigidly():
    # A constant road displacement δ under every wheel: the static solution is the whole car lifted
    # by δ with no rotation (K⁻¹ B δ = δ·[1,1,0,0,1,1,1,1]); exact up to the solve's rounding.
    dt, n, delta = 0.01, 201, 0.02
    prof = RoadProfile(dt * np.arange(n), np.full((1, 4, n), delta), np.zeros((1, 4, n)), (0,))
    r = simulate_profile(system_matrices(XR), prof, dt, initial="periodic", period=100)
    assert_allclose(r.z[0, 0], np.outer([delta, delta, 0, 0, delta, delta, delta, delta], np.ones(n)), atol=1e-12)
    assert_allclose(r.wheel_load[0, 0], 0, atol=1e-7)


def test_dynamic_wheel_load_equals_the_tyre_force():
    # Eq. 26 (suspension force plus wheel inertia) equals the tyre force k_t(r − z_w) + c_t(ṙ − ż_w)
    # because the method satisfies the wheel's equation of motion at every step; rounding only.
    road = Road(duration=5.0)
    r = simulate(XR, road=road, seed=3, realizations=1)
    from workbench.profiles import road_profile
    from workbench.timedomain import simulation_road
    from workbench.vehicle import Vehicle
    v = Vehicle()
    prof = road_profile(simulation_road(road, "periodic"), wheelbase=v.wheelbase, seed=3, realizations=1)
    n = road.n_samples
    tyre = v.tyre_stiffness * (prof.displacement[0, :, :n] - r.z[0, 0, 4:]) + \
        v.tyre_damping * (prof.velocity[0, :, :n] - r.zdot[0, 0, 4:])
    assert_allclose(r.wheel_load[0, 0], tyre, rtol=0, atol=1e-8 * np.abs(tyre).max())


def test_batches_equal_single_runs():
    designs = np.array([XR.to_array(), [9000, 80, 20000, 1500, 21000, 3500.0]])
    road = Road(duration=3.0)
    both = simulate(designs, road=road, seed=5, realizations=[0, 1])
    for i in range(2):
        for j in range(2):
            one = simulate(designs[i], road=road, seed=5, realizations=[j])
            # Same arithmetic in a different batch layout: BLAS may reorder sums; 1e-12 relative.
            assert_allclose(both.z[i, j], one.z[0, 0], rtol=0, atol=1e-12 * np.abs(one.z).max())


def test_periodic_needs_a_periodic_grid():
    with pytest.raises(InputError, match="periodic"):
        simulate(XR, road=Road(f_min=0.215, duration=2.0), seed=0)
    r = simulate(XR, road=Road(f_min=0.215, duration=2.0), seed=0, initial="rest")
    assert r.z.shape == (1, 1, 8, 201)


def test_short_record_uses_the_steady_state_of_the_full_period():
    # A 5 s record with the periodic start is the first 5 s of the 50 s steady state.
    long = simulate(XR, road=Road(), seed=8, realizations=[1])
    short = simulate(XR, road=Road(duration=5.0), seed=8, realizations=[1])
    assert_allclose(short.z, long.z[..., :501], rtol=0, atol=1e-14)


def test_non_finite_results_are_reported_with_the_design():
    s = system_matrices(XR)
    s = type(s)(**{**s.__dict__, "M": s.M * np.nan})
    prof = RoadProfile(np.arange(11) * 0.01, np.zeros((1, 4, 11)), np.zeros((1, 4, 11)), (0,))
    with pytest.raises(NumericalError, match="15000"):
        simulate_profile(s, prof, 0.01, initial="rest")
