"""The periodic engine against the Newmark recurrence it replaces, on several grids.

The second method is the recurrence itself (workbench.timedomain.simulate, periodic initial
state) followed by the time-domain metrics: the periodic engine must give the same numbers
to rounding, whatever the aliasing pattern of the grid.
"""

import dataclasses
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import Design, InputError
from workbench.comfort import WK_TABLE, third_octave_bands
from workbench.evaluation import evaluate
from workbench.objectives import comfort_objective
from workbench.road import NyquistWarning, Road
from workbench.periodic import periodic_metrics, periodic_plan, periodic_supported
from workbench.timedomain import record_metrics, simulate
from workbench.vehicle import Vehicle
from workbench.settings import TimeFidelity

DESIGNS = Design().to_array() * np.array([[1.0] * 6, [0.6, 1.4, 0.8, 1.3, 0.7, 1.2], [1.4, 0.6, 1.3, 0.7, 1.2, 0.8]])
REALIZATIONS = (0, 3, 7)
# Two exact algorithms in floating point: FFT and modal sums against 5 000 recurrence steps.
# Observed differences are below 1e-13 relative; 1e-10 leaves room for other BLAS builds while
# any modelling slip (a missing line, a wrong fold, a lost closing sample) shows at 1e-4 or more.
RTOL = 1e-10

GRIDS = {
    # the paper's: lines above 50 Hz fold onto 43.4-50 Hz, one line at Nyquist
    "paper": Road(),
    # no aliasing (f_max below Nyquist)
    "below-nyquist": Road(f_max=40.0),
    # dt = 0.02 s: Nyquist 25 Hz, lines alias twice (folded, then wrapped onto 0-6.6 Hz) and one
    # line lands on the DC bin (50 Hz = 1/dt)
    "double-alias": Road(dt=0.02),
    # two periods plus the closing sample (q = 2)
    "two-periods": Road(duration=100.0),
}


def recurrence_metrics(x, road):
    response = simulate(x, road=road, seed=5, realizations=REALIZATIONS)
    return record_metrics(response, road.dt)


@pytest.mark.parametrize("grid", list(GRIDS))
def test_periodic_metrics_equal_the_recurrence(grid):
    road = GRIDS[grid]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        ref = recurrence_metrics(DESIGNS, road)
        got = periodic_metrics(DESIGNS, road, Vehicle(), 5, REALIZATIONS)
    for name in ref.__dataclass_fields__:
        assert_allclose(getattr(got, name), getattr(ref, name), rtol=RTOL, atol=0, err_msg=name)


def test_periodic_absolute_stroke_equals_the_recurrence():
    road = GRIDS["double-alias"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        ref = recurrence_metrics(DESIGNS[:2], road)
        got = periodic_metrics(DESIGNS[:2], road, Vehicle(), 5, REALIZATIONS)
    assert_allclose(got.F3_absolute, ref.F3_absolute, rtol=RTOL)
    assert np.all(got.F3_absolute >= got.F3 - 1e-9)  # |max| >= signed max


def test_plan_pairs_cover_every_aliased_bin():
    # dt = 0.02: 2 820 lines on 1 251 bins. Each pair term joins two lines of one bin; every bin
    # holding k lines must have k(k-1)/2 line pairs (times 4 track combinations).
    road = GRIDS["double-alias"]
    plan = periodic_plan(road)
    counts = np.bincount(plan.bins, minlength=plan.N // 2 + 1)
    distinct = plan.pairs_i != plan.pairs_j
    expected = int((counts * (counts - 1) // 2).sum()) * 4
    assert distinct.sum() == expected
    # lines on the DC bin and the Nyquist bin pair with themselves (T_i T_i terms)
    assert np.any(plan.bins == 0) and np.any(2 * plan.bins == plan.N)


def test_evaluate_engines_agree_and_auto_chooses():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        per = evaluate(DESIGNS[:2], fidelity=TimeFidelity(realizations=5, seed=2, engine="periodic"))
        rec = evaluate(DESIGNS[:2], fidelity=TimeFidelity(realizations=5, seed=2, engine="recurrence"))
        auto = evaluate(DESIGNS[:1], fidelity=TimeFidelity(realizations=40, seed=2))
        many = evaluate(DESIGNS[:1], fidelity=TimeFidelity(realizations=40, seed=2, engine="periodic"))
        rest = evaluate(DESIGNS[:1], fidelity=TimeFidelity(realizations=5, seed=2, initial="rest"))
    assert (per.engine, rec.engine, rest.engine, auto.engine) == ("periodic", "recurrence", "compiled", "compiled")
    # the same realizations on both engines: the same numbers, to the rounding of the two methods
    for name in ("F1", "F2", "F3", "rms_zddot"):
        assert_allclose(getattr(auto.metrics, name), getattr(many.metrics, name), rtol=RTOL)
    assert_allclose(per.objectives(), rec.objectives(), rtol=RTOL)
    assert_allclose(per.var("F2"), rec.var("F2"), rtol=1e-8)  # a variance of nearly equal numbers
    assert per.to_dict()["engine"] == "periodic"


@pytest.mark.parametrize("road, initial, needle", [
    (Road(), "rest", "rest"),
    (Road(velocity="difference"), "periodic", "finite difference"),
    (Road(duration=60.0), "periodic", "whole number of periods"),
    (Road(df=0.03), "periodic", "not commensurate"),
])
def test_periodic_engine_refuses_records_it_cannot_reproduce(road, initial, needle):
    assert needle in periodic_supported(road, initial)
    with pytest.raises(InputError, match="engine") as err:
        evaluate(Design(), road=road, fidelity=TimeFidelity(realizations=4, initial=initial, engine="periodic"))
    assert needle in str(err.value)


def test_bad_engine_is_named():
    with pytest.raises(InputError, match="engine = 'fast'.*'auto', 'periodic', 'recurrence', 'compiled', 'nonlinear'"):
        evaluate(Design(), fidelity=TimeFidelity(realizations=2, engine="fast"))


def test_band_method_over_whole_periods_is_the_line_spectrum():
    # A sinusoid of amplitude A on a line of a 5 000-sample period, next to a band edge: over
    # whole periods its band RMS is exactly A/√2 in its own band, so F1 = W_i A/√2 (ISO 2631-1
    # band method). The closing sample of a t = 0..T record leaks power into the next band.
    dt, N, A = 0.01, 5000, 0.3
    _, lower, upper = third_octave_bands()
    band = 20  # 10 Hz band, 8.91-11.2 Hz
    f = np.floor(upper[band] / 0.02) * 0.02  # last line of the band
    t = dt * np.arange(N + 1)
    x = A * np.cos(2 * np.pi * f * t + 0.3)
    exact = WK_TABLE[band] * A / np.sqrt(2)
    assert_allclose(comfort_objective(x, dt, period=N), exact, rtol=1e-12)  # Parseval, rounding only
    assert abs(comfort_objective(x, dt) / exact - 1) > 1e-4  # the whole 5 001 samples leak


def test_periodic_engine_at_the_corners_of_the_bounds():
    # Stiff, lightly damped and soft, heavily damped corners: the modal sums stay exact there, and
    # at the Nyquist line (infinite warped frequency) z̈ stays finite.
    road = Road()
    x = np.array([[22500.0, 75.0, 22500.0, 1250.0, 22500.0, 1250.0],
                  [7500.0, 225.0, 7500.0, 3750.0, 8500.0, 3750.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        got = periodic_metrics(x, road, Vehicle(), 5, REALIZATIONS)
        ref = recurrence_metrics(x, road)
    for name in ref.__dataclass_fields__:
        assert_allclose(getattr(got, name), getattr(ref, name), rtol=RTOL, atol=0, err_msg=name)


def test_two_period_road_has_the_same_metrics_as_one():
    # q = 2 repeats the period: every RMS and maximum is that of one period (up to the weight of
    # the closing sample, 1/(qN + 1)), so the two records agree to about 1e-4, not exactly.
    one = GRIDS["paper"]
    two = dataclasses.replace(one, duration=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NyquistWarning)
        a = periodic_metrics(DESIGNS[:1], one, Vehicle(), 1, (0,))
        b = periodic_metrics(DESIGNS[:1], two, Vehicle(), 1, (0,))
    assert_allclose(b.F3, a.F3, rtol=1e-14)
    assert_allclose(b.F1, a.F1, rtol=1e-14)
    assert_allclose(b.rms_z, a.rms_z, rtol=2e-4)
