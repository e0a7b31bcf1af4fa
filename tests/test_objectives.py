"""Objectives and statistics for x_R against the paper (Tables 8-9) and an independent implementation's values (tests/data)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import Design, InputError
from workbench.evaluation import evaluate
from workbench.objectives import road_holding_objective, stroke_objective, wheel_peaks
from workbench.road import Road
from workbench.timedomain import simulate
from workbench.settings import Conventions, Execution, TimeFidelity


def test_table_8_mean_rms_within_8_percent(xr_evaluation, paper):
    # The acceptance figure: the paper rounds to 3-4 digits and its own realization scatter is a few
    # per cent; 8 % is what the issue allows. (Measured: at most 4.4 %, seat acceleration.)
    t8 = paper["table_8_reference_rms"]["mean"]
    for key, field in (("z", "rms_z"), ("zdot", "rms_zdot"), ("zddot", "rms_zddot")):
        assert_allclose(xr_evaluation.mean(field)[0], t8[key], rtol=0.08, err_msg=key)


def test_table_9_stroke_within_10_percent(xr_evaluation, paper):
    # F3 is a maximum over one record; its realization standard deviation (√12.5 ≈ 3.5 mm in Table 9)
    # over √50 gives a 0.5 mm standard error, and the issue allows 10 %.
    assert_allclose(xr_evaluation.mean("F3")[0], paper["table_9_reference_objectives"]["F3_mm"]["mean"], rtol=0.10)


def test_F1_and_F2_agree_with_the_independent_implementation(xr_evaluation, independent):
    # An independent implementation gives F1 ≈ 0.51 m/s² (±5 % from seed to seed) and F2 ≈ 0.107
    # (three digits; the realization std 0.0017 is 0.2 % for 50 realizations).
    for name, key in (("F1", "F1_m_per_s2"), ("F2", "F2")):
        ref = independent[key]
        assert_allclose(xr_evaluation.mean(name)[0], ref["value"], rtol=ref["relative_precision"])


def test_F2_variance_agrees_with_table_9_within_its_sampling_error(xr_evaluation, paper):
    # Both are sample variances over 50 realizations. For near-Gaussian scatter ln s² has a standard
    # deviation of about √(2/49), so the log ratio of two independent ones has √(4/49) ≈ 0.29; four of
    # those (a factor of 3.1) bound a real disagreement from sampling noise.
    ref = paper["table_9_reference_objectives"]["F2"]["var"]
    bound = 4 * np.sqrt(2 / 49 + 2 / 49)
    assert abs(np.log(xr_evaluation.var("F2")[0] / ref)) < bound


def test_rest_start_adds_a_transient(xr_evaluation, xr_evaluation_rest):
    # Starting from rest inflates the left-wheel accelerations by several per cent and the
    # realization variance of F2 by an order of magnitude. Same seed, so the difference is the start.
    periodic, rest = xr_evaluation.mean("rms_zddot")[0], xr_evaluation_rest.mean("rms_zddot")[0]
    assert np.all(rest[[5, 6]] > 1.03 * periodic[[5, 6]])
    assert xr_evaluation_rest.var("F2")[0] > 3 * xr_evaluation.var("F2")[0]
    # The seat and body barely notice (< 1 %): the transient lives in the wheels.
    assert_allclose(rest[:4], periodic[:4], rtol=0.02)


def test_variance_is_the_sample_variance(xr_evaluation):
    f1 = xr_evaluation.metrics.F1[0]
    assert_allclose(xr_evaluation.var("F1")[0], np.sum((f1 - f1.mean()) ** 2) / (f1.size - 1), rtol=1e-12)


def test_single_realization_has_no_variance():
    ev = evaluate(Design(), road=Road(duration=5.0), fidelity=TimeFidelity(realizations=1))
    assert ev.var("F1") is None
    assert ev.to_dict()["objectives"]["F1"]["var"] is None


def test_common_random_numbers_across_designs():
    # Realization r is the same road whatever the batch: evaluating two designs together gives the
    # same per-realization metrics as evaluating each alone (1e-12: BLAS summation order only).
    road = Road(duration=10.0)
    other = Design(k_seat=10000, c_front=3000)
    both = evaluate([Design(), other], road=road, fidelity=TimeFidelity(seed=4, realizations=3))
    alone = evaluate(other, road=road, fidelity=TimeFidelity(seed=4, realizations=3))
    assert_allclose(both.metrics.F1[1], alone.metrics.F1[0], rtol=1e-12)
    assert_allclose(both.metrics.F3[1], alone.metrics.F3[0], rtol=1e-12)


def test_chunking_does_not_change_results():
    road = Road(duration=5.0)
    designs = np.array([Design().to_array(), Design(k_rear=20000).to_array(), Design(c_seat=90).to_array()])
    a = evaluate(designs, road=road, fidelity=TimeFidelity(seed=3, realizations=4), execution=Execution(chunk=64))
    b = evaluate(designs, road=road, fidelity=TimeFidelity(seed=3, realizations=4), execution=Execution(chunk=2))
    assert_allclose(a.metrics.F2, b.metrics.F2, rtol=1e-12)
    assert_allclose(a.metrics.rms_zddot, b.metrics.rms_zddot, rtol=1e-12)


def test_stroke_variants():
    s = np.zeros((4, 5))
    s[2, 3] = -0.05
    s[1, 1] = 0.02
    signed, absolute = wheel_peaks(s)
    assert stroke_objective(signed) == pytest.approx(20.0)
    assert stroke_objective(absolute) == pytest.approx(50.0)
    with pytest.raises(InputError, match="stroke = 'peak'.*'signed', 'absolute'"):
        Conventions(stroke="peak")


def test_road_holding_is_rms_of_the_four_wheel_mean():
    t = np.linspace(0, 1, 1001)[:-1]
    # RMS of ½ sin is ½/√2 (exact on whole periods).
    assert_allclose(road_holding_objective(0.5 * np.sin(2 * np.pi * 3 * t)), 0.5 / np.sqrt(2), rtol=1e-12)
    # The model's mean-load-factor rows are the mean of its four wheels' rows: the records agree to
    # rounding (1e-13 of the signal; two sums of the same terms in another order).
    resp = simulate(Design(), road=Road(duration=2.0), seed=1, initial="rest")
    assert_allclose(resp.mean_load_factor, resp.wheel_load_factor.mean(axis=-2), rtol=0,
                    atol=1e-13 * np.abs(resp.mean_load_factor).max())


def test_wheel_lift_flag():
    # Class H at 30 m/s throws the light front wheels off the road; class A at 10 m/s does not.
    rough = evaluate(Design(), road=Road(road_class="H", speed=30.0, duration=10.0),
                     fidelity=TimeFidelity(realizations=1))
    smooth = evaluate(Design(), road=Road(road_class="A", speed=10.0, duration=10.0),
                      fidelity=TimeFidelity(realizations=1))
    assert rough.wheel_lift().any() and not smooth.wheel_lift().any()
    assert rough.metrics.peak_load_factor.max() > 1 > smooth.metrics.peak_load_factor.max()


def test_bad_evaluation_input():
    with pytest.raises(InputError, match="realizations"):
        evaluate(Design(), fidelity=TimeFidelity(realizations=0))
    with pytest.raises(InputError, match="seed"):
        evaluate(Design(), fidelity=TimeFidelity(seed=-1))
    with pytest.raises(InputError, match="stroke"):
        evaluate(Design(), conventions=Conventions(stroke="max"))


# The F2 convention of Eq. 25 read with magnitudes (issue 17, part 5): the mean of |F_di/G_i|.

def test_gaussian_absolute_f2_is_the_expectation_of_correlated_samples():
    from workbench.objectives import road_holding_absolute_gaussian
    rng = np.random.default_rng(11)
    A = rng.normal(size=(4, 4)) * [1.0, 0.5, 2.0, 0.8]
    cov = A @ A.T
    x = rng.multivariate_normal(np.zeros(4), cov, size=2_000_000)
    sample = np.sqrt(np.mean(np.abs(x).mean(axis=1) ** 2))
    # 2e-3: about six standard errors of a root mean square over 2e6 samples (std error ~3e-4)
    assert_allclose(road_holding_absolute_gaussian(cov), sample, rtol=2e-3)
    # Perfectly correlated equal wheels: the mean of |x| is |x|, so F2 = σ exactly (ρ = 1: arcsin = π/2)
    assert_allclose(road_holding_absolute_gaussian(np.full((4, 4), 4.0)), 2.0, rtol=1e-12)


def test_absolute_f2_time_domain_equals_frequency_domain_and_casadi():
    import casadi as ca

    from workbench.frequency import frequency_evaluate
    from workbench.nlp import casadi_objectives
    ev = {e: evaluate(Design(), fidelity=TimeFidelity(realizations=30, seed=1, engine=e),
                      conventions=Conventions(load_factor="absolute"))
          for e in ("periodic", "recurrence")}
    # the two engines compute the same records: rounding
    assert_allclose(ev["periodic"].metrics.F2_absolute, ev["recurrence"].metrics.F2_absolute, rtol=1e-11)
    fe = frequency_evaluate(Design(), conventions=Conventions(load_factor="absolute"))
    time_mean = ev["periodic"].objectives()[0, 1]
    # 1 %: the 30-realization mean's 95 % interval is about ±0.2 % (var 3.9e-7 around 0.178)
    assert_allclose(time_mean, fe.objectives()[0, 1], rtol=1e-2)
    assert ev["periodic"].objectives()[0, 1] == pytest.approx(ev["periodic"].mean("F2_absolute")[0], rel=1e-15)
    assert ev["periodic"].to_dict()["load_factor"] == "absolute"
    f = casadi_objectives(conventions=Conventions(load_factor="absolute"), jit=False)
    assert_allclose(float(f(Design().to_array())[1]), fe.F2_absolute[0], rtol=1e-10)  # the same lines and formula
    x = ca.MX.sym("x", 6)
    grad = np.array(ca.Function("g", [x], [ca.jacobian(f(x)[1], x)])(Design().to_array())).ravel()
    x0, h = Design().to_array(), 1e-4 * Design().to_array()
    fd = [(float(f(x0 + h[i] * np.eye(6)[i])[1]) - float(f(x0 - h[i] * np.eye(6)[i])[1])) / (2 * h[i])
          for i in range(6)]
    assert_allclose(grad, fd, rtol=1e-5)  # central differences: O(h²) ≈ 1e-8 relative, plus rounding / h


def test_absolute_f2_refuses_what_it_cannot_compute():
    from workbench.frequency import frequency_evaluate
    from workbench.vehicle import Vehicle
    with pytest.raises(InputError, match="load_factor"):
        evaluate(Design(), fidelity=TimeFidelity(realizations=2), conventions=Conventions(load_factor="magnitude"))
    with pytest.raises(InputError, match="zero-mean load factors"):
        frequency_evaluate(Design(), vehicle=Vehicle(damper_ratio=2.0), conventions=Conventions(load_factor="absolute"))
