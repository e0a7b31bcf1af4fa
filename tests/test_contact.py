"""Road holding as a probability (Dahlberg 1978): P(contact force <= c × static load) per wheel, by the
Gaussian formula in the frequency domain and as the measured fraction of the time in the time domain."""

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.stats import norm

from workbench.evaluation import evaluate
from workbench.frequency import frequency_evaluate
from workbench.objectives import CONTACT_THRESHOLDS
from workbench.road import Road
from workbench.study import study_from_mapping
from workbench.vehicle import Design
from workbench.settings import TimeFidelity

ROAD_D = Road(road_class="D", speed=20.0)


def test_the_frequency_domain_is_the_gaussian_formula_on_the_reported_rms():
    out = subprocess.run([sys.executable, "-m", "workbench", "evaluate", "--method", "frequency", "--road-class", "D",
                          "--contact-threshold", "0.5", "--json"], capture_output=True, text=True, timeout=120)
    data = json.loads(out.stdout)
    rms = data["rms"]["wheel_load_factor"]["mean"]
    expected = norm.cdf((0.5 - 1.0) / np.array(rms))  # zero-mean load factors on the linear car
    got = [data["contact_probability"]["mean"][c] for c in ("FR", "FL", "RL", "RR")]
    np.testing.assert_allclose(got, expected, rtol=1e-12)  # the same formula, scipy's ndtr against norm.cdf


def test_the_time_fraction_agrees_with_the_gaussian_estimate_within_its_interval():
    """50 realizations on class D at 20 m/s, c = 0.5 (about 6-17 % of the time per wheel): the measured
    fraction's 95 % interval (Student's t over realizations) holds the Gaussian value of the same
    Newmark records' spectrum."""
    ev = evaluate(Design(), road=ROAD_D, fidelity=TimeFidelity(realizations=50, seed=11))
    import dataclasses
    d = dataclasses.replace(ev, contact_threshold=0.5).to_dict()["contact_probability"]
    gauss = frequency_evaluate(Design(), road=ROAD_D).contact_probability(0.5)[0]
    for c, g in zip(("FR", "FL", "RL", "RR"), gauss):
        assert abs(d["mean"][c] - g) <= d["ci95"][c], (c, d["mean"][c], g, d["ci95"][c])


def test_every_engine_counts_the_same_samples():
    """The compiled kernel, the periodic engine and the numpy recurrence see the same records (to
    rounding): the same counts at every threshold."""
    x = [Design(), Design(k_front=9000.0, c_front=1500.0)]
    fractions = [evaluate(x, road=ROAD_D,
                          fidelity=TimeFidelity(realizations=2, seed=3, engine=e)).metrics.contact_fraction
                 for e in ("compiled", "periodic", "recurrence")]
    assert fractions[0].shape == (2, 2, len(CONTACT_THRESHOLDS), 4)
    n = ROAD_D.n_samples
    for other in fractions[1:]:  # the same counts; the periodic engine divides them in another order (1 ulp)
        np.testing.assert_array_equal(np.rint(fractions[0] * n), np.rint(other * n))
    assert np.all(np.diff(fractions[0], axis=2) >= 0)  # a higher threshold counts at least as many samples


def test_a_study_may_constrain_the_contact_probability():
    study = study_from_mapping({"study": {"name": "c"}, "fidelity": {"method": "frequency"},
                                "optimizer": {"population": 4, "generations": 1},
                                "constraints": {"contact_probability": "<= 0.01"}})
    from workbench.studyeval import make_evaluator
    F, _, rms, _ = make_evaluator(study)(study.reference_vector[None, :])
    expected = frequency_evaluate(Design(), road=study.road).contact_probability()[0].max()
    assert rms[0]["constraints"]["contact_probability"] == pytest.approx(expected, rel=1e-12)
    with pytest.raises(Exception, match="contact_probability"):
        study_from_mapping({"study": {"name": "c"}, "fidelity": {"method": "time"},
                            "optimizer": {"population": 4, "generations": 1},
                            "constraints": {"contact_probability": "<= 1.5"}})
