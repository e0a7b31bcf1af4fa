"""Equivalent linearization: Gaussian expectations against quadrature, the linear car unchanged,
and the estimate's error against the nonlinear time domain, element by element."""

import numpy as np
import pytest
import scipy.integrate
import scipy.stats
from numpy.testing import assert_allclose

from workbench import Design, Vehicle
from workbench.equivalent import element_expectations
from workbench.evaluation import evaluate
from workbench.frequency import frequency_evaluate
from workbench.road import Road
from workbench.elements import element_laws
from workbench.settings import TimeFidelity

ELEMENTS = Vehicle(damper_ratio=3.0, damper_knee_velocity=0.2, damper_knee_slope=0.4, bump_gap=0.02,
                   bump_stiffness=1e5, bump_stiffness_cubic=3e7, rebound_gap=0.025, rebound_stiffness=8e4)


@pytest.mark.parametrize("mu_f, sigma_f, sigma_v", [(0.0, 0.01, 0.15), (-0.008, 0.015, 0.3), (0.01, 0.02, 0.05)])
def test_gaussian_expectations_equal_quadrature_of_the_casadi_laws(mu_f, sigma_f, sigma_v):
    # Closed forms against numerical integration of the CasADi laws over the normal densities (f and
    # ḟ independent): 1e-7 relative is the quadrature's accuracy across the kinks (split points).
    q = ELEMENTS.corner_parameters()[0]  # a corner's parameters: the formula's, no curves
    k, c = 15000.0, 2500.0
    laws = element_laws()
    got = element_expectations(np.array([mu_f]), np.array([sigma_f]), np.array([sigma_v]), np.array([k]),
                               np.array([c]), q)
    pf = scipy.stats.norm(mu_f, sigma_f).pdf
    pv = scipy.stats.norm(0.0, sigma_v).pdf
    kinks_f = sorted([-q[3], q[6]])
    kinks_v = [-q[1], 0.0, q[1]]

    def e_f(fun):  # E over f at v = 0 of the spring and stops (the damper adds nothing there)
        return scipy.integrate.quad(lambda f: fun(f) * pf(f), mu_f - 12 * sigma_f, mu_f + 12 * sigma_f,
                                    points=kinks_f, limit=400, epsabs=1e-12)[0]

    def e_v(fun):
        return scipy.integrate.quad(lambda v: fun(v) * pv(v), -12 * sigma_v, 12 * sigma_v, points=kinks_v,
                                    limit=400, epsabs=1e-12)[0]

    law = lambda f, v, i: float(laws.suspension(f, v, k, c, q)[i])  # noqa: E731
    mean_force = e_f(lambda f: law(f, 0.0, 0)) + e_v(lambda v: law(0.0, v, 0))  # F(f, v) = spring/stops(f) + damper(v)
    k_eq = e_f(lambda f: law(f, 0.0, 1))
    c_eq = e_v(lambda v: law(0.0, v, 2))
    assert_allclose([got[0][0], got[1][0], got[2][0]], [mean_force, k_eq, c_eq], rtol=1e-7)


def test_the_linear_car_is_its_own_equivalent():
    # Through the equivalent-linear path (a nonlinear vehicle whose elements never act) the numbers
    # equal the linear estimate: gaps beyond any stroke, exactly symmetric dampers.
    far = Vehicle(bump_gap=5.0, bump_stiffness=1e5, rebound_gap=5.0, rebound_stiffness=1e5)
    eq = frequency_evaluate(Design(), vehicle=far)
    lin = frequency_evaluate(Design())
    assert eq.equivalent[0].iterations <= 2
    for name in ("F1", "F2", "F3", "F3_smooth", "rms_z", "rms_zddot", "rms_stroke"):
        assert_allclose(getattr(eq, name), getattr(lin, name), rtol=1e-12, err_msg=name)


@pytest.fixture(scope="module")
def cases():
    """Equivalent-linear estimate and 30-realization nonlinear time domain, element by element."""
    road = Road(road_class="C")
    vehicles = {
        "damper ratio 2": Vehicle(damper_ratio=2.0),
        "damper ratio 3": Vehicle(damper_ratio=3.0),
        "digressive damper": Vehicle(damper_knee_velocity=0.12, damper_knee_slope=0.4),
        "stops": Vehicle(bump_gap=0.045, bump_stiffness=1e5, rebound_gap=0.05, rebound_stiffness=8e4),
    }
    out = {}
    for name, v in vehicles.items():
        out[name] = (frequency_evaluate(Design(), road=road, vehicle=v),
                     evaluate(Design(), road=road, vehicle=v, fidelity=TimeFidelity(realizations=30, seed=1)))
    return out


def _errors(fe, ev):
    fields = ("F1", "F2", "rms_z", "rms_zdot", "rms_zddot", "rms_stroke")
    return {f: np.max(np.abs(np.atleast_1d(getattr(fe, f)[0]) / np.atleast_1d(ev.mean(f)[0]) - 1)) for f in fields}


@pytest.mark.parametrize("name, bound", [("damper ratio 2", 0.05), ("digressive damper", 0.05), ("stops", 0.05),
                                         ("damper ratio 3", 0.10)])
def test_equivalent_linear_error_against_the_nonlinear_time_domain(cases, name, bound):
    # The measured error of the estimate (docs/method.md lists it per quantity). With stop contact
    # and lift-off below 1 % of the time the estimate holds within 5 % on every RMS value, F1 and
    # F2, except for the strongly asymmetric damper (r = 3), whose rebound/compression switching
    # distorts the wheel accelerations by up to 8 %: a nonlinearity no linear element reproduces.
    # 30 realizations put the time-domain means within about 0.5 % (their standard error).
    fe, ev = cases[name]
    assert ev.contacts.bump_fraction.max() < 0.01 and ev.contacts.airborne_fraction.max() == 0
    errors = _errors(fe, ev)
    assert max(errors.values()) < bound, errors


def test_asymmetric_dampers_jack_the_body_down_as_the_time_domain_does(cases):
    fe, ev = cases["damper ratio 3"]
    eq = fe.equivalent[0]
    # Rebound-stiff dampers hold the corners compressed (f_d < 0, several mm), in both methods.
    assert np.all(eq.mean_stroke < -0.005)
    from workbench.nonlinear import simulate_nonlinear
    resp, _ = simulate_nonlinear(Design(), vehicle=Vehicle(damper_ratio=3.0), seed=1, realizations=4)
    time_mean = resp.stroke.mean(axis=(0, 1, 3))
    # Within 5 % (observed 2 %): the jacking force of the Gaussian velocity against the record's,
    # whose velocity distribution is not quite Gaussian; 4 realizations of 50 s fix the mean to 0.5 %.
    assert_allclose(eq.mean_stroke[0], time_mean, rtol=0.05)
