"""What-if functions behind the notebook widgets."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import Design, InputError
from workbench.frequency import frequency_evaluate
from workbench.road import Road
from workbench.whatif import sweep_parameter, sweep_road, time_check, what_if


def test_road_at_speed_keeps_the_spatial_band():
    r = Road.at_speed("C", 20.0)
    assert (r.f_min, r.f_max) == pytest.approx((0.22, 56.6))  # the paper's band at 20 m/s
    r30 = Road.at_speed("D", 30.0)
    assert r30.road_class == "D" and r30.period_samples is not None  # still an exact FFT grid
    assert r30.f_min == pytest.approx(0.32) and r30.f_max == pytest.approx(84.9)  # 0.011·30, 2.83·30 on 0.02 Hz lines


def test_what_if_is_the_frequency_evaluation():
    d = Design(k_seat=9000, c_rear=3000)
    w = what_if(d, road_class="D", speed=25.0)
    fe = frequency_evaluate(d, road=Road.at_speed("D", 25.0))
    assert_allclose([w.objectives[k] for k in ("F1", "F2", "F3")], fe.objectives()[0], rtol=1e-12)
    # The band RMS values weighted by Wk add up to F1 (Eqs. 23-24).
    assert_allclose(np.sqrt((w.weighted_band_rms ** 2).sum()), w.objectives["F1"], rtol=1e-12)
    assert w.comfort in ("uncomfortable", "fairly uncomfortable / uncomfortable", "uncomfortable / very uncomfortable")


def test_each_road_class_doubles_every_objective():
    # ISO 8608 classes step G_d(n0) by 4: amplitudes double, and F1, F2 (RMS) and F3 (σ times a peak
    # factor that depends on the crossing rate only) double exactly.
    values = sweep_road(Design(), classes=("A", "B", "C"), speeds=(20.0,)).objectives
    assert_allclose(values[1, 0] / values[0, 0], 2.0, rtol=1e-10)
    assert_allclose(values[2, 0] / values[1, 0], 2.0, rtol=1e-10)


def test_parameter_sweep_equals_single_evaluations():
    values = np.array([8000.0, 15000.0, 22000.0])
    sweep = sweep_parameter(Design(), "k_front", values).objectives
    for v, row in zip(values, sweep):
        assert_allclose(row, frequency_evaluate(Design(k_front=v)).objectives()[0], rtol=1e-12)
    with pytest.raises(InputError):
        sweep_parameter(Design(), "k_spring", values)


def test_time_check_reports_progress():
    seen = []
    ev = time_check(Design(), road=Road(duration=5.0), realizations=3, progress=False, callback=seen.append)
    assert sum(seen) == 3 and ev.n_realizations == 3
