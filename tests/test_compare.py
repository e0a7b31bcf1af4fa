"""Time domain beside frequency domain: the statistics of compare() against a second computation."""

import numpy as np
import pytest
import scipy.stats
from numpy.testing import assert_allclose

from workbench import Design
from workbench.compare import compare, convergence
from workbench.evaluation import evaluate, mean_confidence
from workbench.frequency import frequency_evaluate
from workbench.road import Road
from workbench.settings import TimeFidelity

ROAD = Road(duration=10.0)


def test_mean_confidence_is_students_interval():
    x = np.random.default_rng(4).normal(3.0, 0.5, 12)
    mean, half = mean_confidence(x)
    lo, hi = scipy.stats.t.interval(0.95, 11, loc=x.mean(), scale=scipy.stats.sem(x))
    assert_allclose([mean - half, mean + half], [lo, hi], rtol=1e-13)  # the same formula by scipy
    assert np.isnan(mean_confidence(x[:1])[1])


def test_convergence_ends_at_the_full_mean():
    x = np.random.default_rng(5).normal(size=9)
    conv = convergence(x)
    assert_allclose(conv.mean, np.cumsum(x) / np.arange(1, 10), rtol=1e-13)
    assert_allclose(conv.half_width[-1], mean_confidence(x)[1], rtol=1e-13)


@pytest.fixture(scope="module")
def comparison():
    return compare(Design(k_front=12000), road=ROAD, fidelity=TimeFidelity(realizations=6, seed=2))


def test_rows_are_the_evaluations_numbers(comparison):
    ev = evaluate(Design(k_front=12000), road=ROAD, fidelity=TimeFidelity(realizations=6, seed=2))
    fe = frequency_evaluate(Design(k_front=12000), road=ROAD)
    exact = frequency_evaluate(Design(k_front=12000), road=ROAD, discretisation="exact")
    rows = {(r.group, r.name): r for r in comparison.rows}
    assert len(rows) == 3 + 3 * 8 + 4 + 9  # objectives, DOFs, strokes and the ISO 2631-1 quantities (absorbed power)
    r = rows[("rms zddot", "z5")]
    mean, half = mean_confidence(ev.metrics.rms_zddot[0, :, 4])
    assert (r.time_mean, r.ci_low, r.ci_high) == pytest.approx((mean, mean - half, mean + half), rel=1e-12)
    assert r.frequency == pytest.approx(fe.rms_zddot[0, 4], rel=1e-12)
    assert r.discretisation_error == pytest.approx(fe.rms_zddot[0, 4] / exact.rms_zddot[0, 4] - 1, rel=1e-10)
    f1 = rows[("objective", "F1")]
    assert f1.relative_difference == pytest.approx((ev.mean("F1")[0] - fe.F1[0]) / fe.F1[0], rel=1e-10)
    iso = evaluate(Design(k_front=12000), road=ROAD, fidelity=TimeFidelity(realizations=6, seed=2),
                   comfort=True).comfort
    for key in ("a_w", "a_v", "vdv", "absorbed_power"):
        mean, half = mean_confidence(getattr(iso, key)[0])
        r = rows[("iso 2631", key)]
        assert (r.time_mean, r.ci_low, r.ci_high) == pytest.approx((mean, mean - half, mean + half), rel=1e-12)
    assert rows[("iso 2631", "a_w")].frequency == pytest.approx(fe.comfort.a_w[0, 0], rel=1e-12)
    assert rows[("iso 2631", "absorbed_power")].frequency == pytest.approx(fe.comfort.absorbed_power[0, 0], rel=1e-12)
    assert np.isnan(rows[("iso 2631", "vdv")].frequency)  # no frequency-domain estimate


def test_markdown_and_json_carry_every_row(comparison):
    text = comparison.to_markdown()
    assert text.count("\n") == len(comparison.rows) + 1
    assert text.count("no frequency-domain estimate") == 2  # VDV and MTVV
    data = comparison.to_dict()
    assert data["realizations"] == 6 and data["engine"] in ("periodic", "compiled")
    assert [r["name"] for r in data["rows"]] == [r.name for r in comparison.rows]
