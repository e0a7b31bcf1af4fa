"""Frequency domain: transfer functions, the input cross-spectrum, Newmark consistency with the
time domain, agreement of the statistics, gradients and bad input."""

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import Design, InputError
from workbench.evaluation import evaluate
from workbench.frequency import frequency_evaluate
from workbench.nlp import casadi_objectives
from workbench.transfer import alias_frequency, road_lines, transfer_functions, warped_omega
from workbench.profiles import draw_phases, harmonic_sum_fft
from workbench.road import Road
from workbench.timedomain import simulate
from workbench.vehicle import Vehicle
from workbench.settings import Conventions, TimeFidelity

DESIGNS = {
    "x_R": Design(),
    "soft seat, hard front": Design(7600, 80, 22000, 1300, 8600, 1300),
    "stiff seat, soft front": Design(22000, 220, 8000, 3700, 22000, 3700),
}


def test_static_gain_is_a_rigid_lift():
    # H(0) = K⁻¹ B_disp: a unit displacement under all four wheels lifts the whole car by 1 m.
    tf = transfer_functions(Design(), np.array([0.0]), discretisation="exact")
    assert_allclose(tf.z[0, 0].sum(axis=-1).real, [1, 1, 0, 0, 1, 1, 1, 1], atol=1e-12)
    assert_allclose(tf.stroke[0, 0].sum(axis=-1), 0, atol=1e-12)


def test_casadi_block_form_equals_a_complex_solve():
    # The real block form [[K − ω²M, −ωC], [ωC, K − ω²M]] is the complex system written in reals.
    from workbench.model import system_matrices
    f = np.array([0.5, 3.0, 12.3, 40.0])
    tf = transfer_functions(Design(k_seat=9000), f, discretisation="exact")
    s = system_matrices(Design(k_seat=9000))
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        Z = np.linalg.solve(s.K[0] - w**2 * s.M[0] + 1j * w * s.C[0], s.B_disp[0] + 1j * w * s.B_vel[0])
        assert_allclose(tf.z[0, i], Z, rtol=1e-11, atol=1e-16)


def test_input_cross_spectral_matrix():
    road = Road()
    lines = road_lines(road, Vehicle(), "exact")
    S = lines.cross_spectral_matrix()
    assert_allclose(S, np.conj(np.swapaxes(S, 1, 2)), rtol=0, atol=1e-18)  # Hermitian (diagonal: rounding of |e^{iωT}|²)
    diag = np.real(np.einsum("fii->fi", S))
    assert_allclose(diag, np.stack([lines.G_right, lines.G_left, lines.G_left, lines.G_right], -1), rtol=1e-15)
    # FR/RR: the same track delayed by T, so S_FR,RR = G e^{+iωT} (S_ij = E[r_i r̄_j]); left and right
    # tracks are independent.
    T = road.delay(Vehicle().wheelbase)
    assert_allclose(S[:, 0, 3], lines.G_right * np.exp(1j * lines.omega * T), rtol=1e-12)
    assert np.all(S[:, 0, 1] == 0) and np.all(S[:, 0, 2] == 0)
    assert np.linalg.eigvalsh(S).min() > -1e-18  # positive semi-definite (rank 2)


def test_newmark_transfer_function_reproduces_the_recurrence_exactly():
    # The periodic Newmark response to one road realization, synthesized from the Newmark transfer
    # function line by line (aliasing included), equals the time-stepped recurrence. Both are exact:
    # agreement to rounding (1e-9 of the signal).
    road = Road(duration=50.0)
    vehicle = Vehicle()
    design = Design(k_seat=12000, c_front=3000)
    r = simulate(design, road=road, vehicle=vehicle, seed=6, realizations=[2])
    tf = transfer_functions(design, road.frequencies, discretisation="newmark", dt=road.dt)
    amp_r, amp_l = road.amplitudes()
    psi = draw_phases(road, 6, [2])[0]
    lag = 2 * np.pi * road.frequencies * road.delay(vehicle.wheelbase)
    # Complex amplitude of each wheel input (FR, FL, RL, RR) on each line.
    c = np.stack([amp_r * np.exp(1j * psi[0]), amp_l * np.exp(1j * psi[1]),
                  amp_l * np.exp(1j * (psi[1] - lag)), amp_r * np.exp(1j * (psi[0] - lag))])  # (4, F)
    for name, signal in (("z", r.z[0, 0]), ("zddot", r.zddot[0, 0])):
        H = getattr(tf, name)[0]  # (F, 8, 4)
        Y = np.einsum("fdj,jf->df", H, c)  # (8, F)
        synth = harmonic_sum_fft(road, np.abs(Y), np.angle(Y))
        assert_allclose(synth, signal, rtol=0, atol=1e-9 * np.abs(signal).max(), err_msg=name)


def test_warped_frequency_and_aliasing():
    dt = 0.01
    assert_allclose(warped_omega(2 * np.pi * 1.0, dt), 2 * np.pi * 1.0 * (1 + (np.pi * 0.01) ** 2 / 3), rtol=1e-5)
    assert_allclose(alias_frequency(np.array([10.0, 56.6, 50.0, 100.0]), dt), [10.0, 43.4, 50.0, 0.0], atol=1e-12)


@pytest.fixture(scope="module")
def time_runs():
    return {name: evaluate(d, fidelity=TimeFidelity(realizations=50, seed=1)) for name, d in DESIGNS.items()}


@pytest.mark.parametrize("name", list(DESIGNS))
def test_newmark_frequency_matches_50_time_realizations(name, time_runs):
    # Acceptance: within 3 % on every RMS value, F1 and F2, and 10 % on F3. The tolerance that the
    # statistics justify is tighter: 4 standard errors of the 50-realization mean (two-sided false-
    # alarm probability 6e-5 per quantity), plus 0.5 % for the deterministic differences (the record
    # has 5 001 samples, one more than the period; the mean of an RMS lies below the RMS of the mean
    # square by var/(8 ms²), ~1e-4 here). It must also lie inside 3 %.
    ev = time_runs[name]
    fe = frequency_evaluate(DESIGNS[name])
    for field in ("rms_z", "rms_zdot", "rms_zddot", "rms_stroke", "F1", "F2"):
        per = getattr(ev.metrics, field)[0]
        mean = per.mean(axis=0)
        se = per.std(axis=0, ddof=1) / np.sqrt(per.shape[0])
        freq = getattr(fe, field)[0]
        diff = np.abs(mean - freq)
        assert np.all(diff <= 4 * se + 0.005 * np.abs(freq)), (field, diff, se)
        assert np.all(diff <= 0.03 * np.abs(freq)), field
    # F3: an extreme-value estimate against the mean sampled maximum; the issue allows 10 %.
    assert_allclose(ev.mean("F3")[0], fe.F3[0], rtol=0.10)
    assert_allclose(ev.mean("F3")[0], fe.F3_smooth[0], rtol=0.10)


def test_absolute_stroke_estimate_matches_time_domain():
    ev = evaluate(Design(), fidelity=TimeFidelity(realizations=50, seed=1), conventions=Conventions(stroke="absolute"))
    fe = frequency_evaluate(Design(), conventions=Conventions(stroke="absolute"))
    assert fe.F3[0] > frequency_evaluate(Design()).F3[0]  # two-sided crossings: a larger peak
    assert_allclose(ev.mean("F3")[0], fe.F3[0], rtol=0.10)  # the 10 % for F3


def test_exact_and_newmark_agree_at_low_frequency_and_differ_at_wheel_hop():
    # The Newmark recurrence responds at ω' = (2/Δt) tan(ωΔt/2): 0.3 % above ω at 2 Hz but 9 % above
    # at the 16.4 Hz wheel hop, so body heave displacement (≈1 Hz) agrees to 0.1 % while wheel
    # accelerations differ by percents (the aliased lines above 50 Hz add to it).
    nm = frequency_evaluate(Design(), discretisation="newmark")
    ex = frequency_evaluate(Design(), discretisation="exact")
    assert_allclose(nm.rms_z[0, :2], ex.rms_z[0, :2], rtol=1e-3)
    wheel = np.abs(nm.rms_zddot[0, 4:] / ex.rms_zddot[0, 4:] - 1)
    assert wheel.max() > 0.02


def test_numpy_and_casadi_objectives_agree():
    # Same lines, weights and formulas by two evaluation paths (modal numpy vs CasADi block-form
    # solves): agreement to solver rounding, 1e-9 relative.
    for design in DESIGNS.values():
        fe = frequency_evaluate(design)
        F = np.asarray(casadi_objectives()(design.to_array())).ravel()
        assert_allclose(F, [fe.F1[0], fe.F2[0], fe.F3_smooth[0], fe.F3[0]], rtol=1e-9)


@pytest.mark.slow
def test_casadi_gradients_match_central_differences():
    # Acceptance: 1e-5 relative. Central differences with step h = 1e-4·x have truncation error
    # ~h²·f'''/6 ≈ 1e-9 relative and rounding error ~1e-16/1e-4 = 1e-12: far below 1e-5.
    fun = casadi_objectives()
    x = ca.MX.sym("x", 6)
    jac = ca.Function("gradient", [x], [ca.jacobian(fun(x)[:3], x)])
    x0 = Design(12000, 140, 16000, 2300, 18000, 2700).to_array()
    J = np.asarray(jac(x0))  # (3, 6)
    fd = np.empty_like(J)
    for j in range(6):
        h = 1e-4 * x0[j]
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        fd[:, j] = (np.asarray(fun(xp)).ravel()[:3] - np.asarray(fun(xm)).ravel()[:3]) / (2 * h)
    # Relative to each objective's gradient scale in the unit box (∂F/∂x_j · x_j): entries near zero
    # would make an entry-wise relative test meaningless.
    Js, fds = J * x0, fd * x0
    scale = np.abs(Js).max(axis=1, keepdims=True)
    assert np.all(np.abs(Js - fds) <= 1e-5 * scale), (Js, fds)


def test_batched_designs_equal_single_designs():
    X = np.stack([d.to_array() for d in DESIGNS.values()])
    batch = frequency_evaluate(X, chunk=2)
    for i, d in enumerate(DESIGNS.values()):
        one = frequency_evaluate(d)
        assert_allclose(batch.objectives()[i], one.objectives()[0], rtol=1e-12)


@pytest.mark.parametrize("f", [np.array([]), np.array([1.0, 1.0]), np.array([2.0, 1.0]), np.array([np.nan]),
                               np.array([-1.0, 2.0])])
def test_bad_frequency_grid(f):
    with pytest.raises(InputError):
        transfer_functions(Design(), f)


def test_bad_design_and_options():
    with pytest.raises(InputError, match="design.k_front"):
        frequency_evaluate(np.array([15000, 150, np.inf, 2500, 17000, 2500]))
    with pytest.raises(InputError, match="discretisation"):
        frequency_evaluate(Design(), discretisation="euler")
    with pytest.raises(InputError, match="stroke"):
        frequency_evaluate(Design(), conventions=Conventions(stroke="rms"))


def test_frequency_analyses_refuse_a_finite_difference_road_velocity():
    # The transfer functions use the exact road velocity; a finite-difference road would be silently
    # analysed as analytic, so every frequency-domain entry point refuses it.
    road = Road(velocity="difference")
    with pytest.raises(InputError, match="road.velocity"):
        frequency_evaluate(Design(), road=road)
    with pytest.raises(InputError, match="road.velocity"):
        casadi_objectives(road)


def test_cached_tables_cannot_be_changed_by_a_caller():
    from workbench.paper import paper_data
    from workbench.periodic import periodic_plan
    lines = road_lines(Road(), Vehicle(), "newmark")
    for a in (lines.f, lines.G_right, lines.band_weight, lines.force_basis, lines.track_bases[0][1]):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0.0
    plan = periodic_plan(Road())
    with pytest.raises(ValueError, match="read-only"):
        plan.band_weight2[0] = 0.0
    data = paper_data()
    data["table_10_natural_frequencies_hz"][0] = 0.0
    assert paper_data()["table_10_natural_frequencies_hz"][0] == pytest.approx(0.9759, abs=1e-4)  # Table 10
