"""Payloads and the laden static equilibrium (workbench/statics.py), against hand formulas and second methods."""

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.evaluation import evaluate
from workbench.modal import modal_analysis
from workbench.road import Road
from workbench.statics import Payload
from workbench.model import laden_statics, system_matrices
from workbench.vehicle import Design, Vehicle
from workbench.settings import TimeFidelity

G = 9.807
#: The nonlinear car of studies/nonlinear.toml (and studies/mission.toml).
NONLINEAR = Vehicle(damper_ratio=3.0, bump_gap=0.06, bump_stiffness=1e5, bump_stiffness_cubic=5e7, rebound_gap=0.04,
                    rebound_stiffness=2e5, tyre_contact="unilateral")
PAYLOADS = (Payload(300.0, -0.6, 0.0), Payload(75.0, 0.3, -0.25), Payload(40.0, -2.0, 0.1))


def _corner_positions(v: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Corner x (ahead) and y (left) from the unladen centre of gravity, FR, FL, RL, RR."""
    return np.array([v.l_f, v.l_f, -v.l_r, -v.l_r]), np.array([-v.b_r, v.b_l, v.b_l, -v.b_r])


@pytest.mark.parametrize("payloads", [PAYLOADS[:1], PAYLOADS], ids=["one", "three"])
def test_corner_loads_balance_the_laden_weight_and_its_moments(payloads):
    v = Vehicle().with_payload(*payloads)
    designs = [Design(), Design(k_front=9000.0, k_rear=21000.0)]
    st = laden_statics(designs, v)
    unladen = system_matrices(designs, Vehicle()).static_load
    mass = sum(p.mass for p in payloads)
    # Sums of four loads of ~4 kN: 1e-9 relative is a few ulps of the solve (condition number ~1e3).
    np.testing.assert_allclose(st.corner_loads.sum(axis=1), (1100.0 + mass) * G, rtol=1e-9)
    x, y = _corner_positions(v)
    pitch = sum(p.mass * G * p.x for p in payloads)
    roll = sum(p.mass * G * p.y for p in payloads)
    # Moments of the unladen loads vanish (Eqs. 30-33 balance the body); the laden ones are the payloads'.
    np.testing.assert_allclose(st.corner_loads @ x, pitch, atol=1e-9 * 1400 * G)
    np.testing.assert_allclose(st.corner_loads @ y, roll, atol=1e-9 * 1400 * G)
    # The linear springs: each corner's load change is its stiffness times its extra compression.
    k = np.array([[d.k_front, d.k_front, d.k_rear, d.k_rear] for d in designs])
    np.testing.assert_allclose(st.corner_loads - unladen, k * st.deflection_change, rtol=1e-12)
    assert np.all(st.stop_preload == 0.0)
    np.testing.assert_allclose(st.cg, (sum(p.mass * p.x for p in payloads) / (1100 + mass),
                                       sum(p.mass * p.y for p in payloads) / (1100 + mass)), rtol=1e-15)


def test_the_split_is_statically_indeterminate_and_follows_the_springs():
    """The same payload on a car with stiffer rear springs puts more of its weight on the rear: a
    lever rule would give the same split for both."""
    v = Vehicle().with_payload(Payload(300.0, -0.6, 0.0))
    soft, stiff = laden_statics([Design(k_rear=9000.0), Design(k_rear=22000.0)], v).corner_loads
    assert stiff[2:].sum() == pytest.approx(soft[2:].sum(), rel=1e-9)  # the axle split is a lever rule
    assert stiff[3] - stiff[2] != pytest.approx(soft[3] - soft[2], rel=1e-3)  # the diagonal (warp) split is not


def test_laden_inertias_follow_the_parallel_axis_theorem():
    """One payload m at x: I_p' = I_p + m m_b x² / (m_b + m) (the reduced-mass form of the parallel-axis terms)."""
    m, x, y = 300.0, -0.6, 0.2
    v = Vehicle().with_payload(Payload(m, x, y))
    laden = dict(zip(("seat_mass", "body_mass", "pitch_inertia", "roll_inertia"), v.to_array()[:4]))
    reduced = m * 1100.0 / (1100.0 + m)
    assert laden["body_mass"] == 1400.0
    assert laden["pitch_inertia"] == pytest.approx(1848.0 + reduced * x**2, rel=1e-14)
    assert laden["roll_inertia"] == pytest.approx(550.0 + reduced * y**2, rel=1e-14)


def test_a_laden_corner_rests_on_its_bump_stop():
    """The issue's case: 300 kg at x = -0.6 m on the nonlinear car. A rigid-body estimate (springs in
    series with the tyres) compresses the rear right spring by about 75 mm against a 60 mm gap."""
    v = NONLINEAR.with_payload(Payload(300.0, -0.6, 0.0))
    linear = laden_statics(Design(), Vehicle().with_payload(Payload(300.0, -0.6, 0.0)))
    assert 0.070 < linear.deflection_change[0, 3] < 0.080  # about 75 mm without the stop
    st = laden_statics(Design(), v)
    assert st.stop_preload[0, 3] > 0.0 and np.all(st.stop_preload[0, :3] == 0.0)
    # The stop's force at its compression beyond the gap, by the law of docs/method.md (k_b e + k_b3 e³):
    e = st.deflection_change[0, 3] - 0.06
    assert st.stop_preload[0, 3] == pytest.approx(1e5 * e + 5e7 * e**3, rel=1e-12)
    # Its load = unladen load + spring + stop, and the loads still balance the weight (Newton to 1e-12).
    assert st.corner_loads.sum() == pytest.approx(1400.0 * G, rel=1e-9)
    assert st.iterations[0] > 1
    # The nonlinear car started at its laden rest position on a flat road stays there.
    from workbench.nonlinear import step_records
    system = system_matrices(Design(), v)
    rec = step_records(system, v, np.zeros((1, 4, 200)), np.zeros((1, 4, 200)), 0.01)
    assert np.abs(rec.z).max() < 1e-12  # rounding of the Newton residual (1e-9 of the largest load)


def test_the_laden_stop_is_in_contact_more_often_on_class_d():
    road = Road(road_class="D", speed=12.0, duration=10.0, f_min=0.2, df=0.1)
    unladen = evaluate(Design(), road=road, vehicle=NONLINEAR, fidelity=TimeFidelity(realizations=2, seed=1))
    laden = evaluate(Design(), road=road, vehicle=NONLINEAR.with_payload(Payload(300.0, -0.6, 0.0)),
                     fidelity=TimeFidelity(realizations=2, seed=1))
    assert laden.contacts.bump_fraction[0, :, 3].mean() > unladen.contacts.bump_fraction[0, :, 3].mean() + 0.1


def test_modes_about_the_laden_position():
    """A payload at the centre of gravity is a heavier body: the same modes as the hand-built car."""
    laden = modal_analysis(Design(), Vehicle().with_payload(Payload(300.0)))
    heavy = modal_analysis(Design(), Vehicle(body_mass=1400.0))
    np.testing.assert_allclose(laden.natural_frequencies, heavy.natural_frequencies, rtol=1e-12)
    # The heave-dominated body mode (the largest share of its kinetic energy in z2) scales about as
    # sqrt(unladen / laden sprung mass), the seat and driver counted as sprung: within 3 % (the
    # mode is coupled with pitch, roll and the seat, which a point mass at the CG does not load).
    unladen = modal_analysis(Design(), Vehicle())

    def heave(result, body):
        M = np.array([90.0, body, 1848.0, 550.0, 25.0, 25.0, 45.0, 45.0])
        return result.natural_frequencies[np.argmax((result.mode_shapes**2 * M)[:, 1])]
    expected = heave(unladen, 1100.0) * np.sqrt((1100.0 + 90.0) / (1400.0 + 90.0))
    assert heave(laden, 1400.0) == pytest.approx(expected, rel=0.03)


def test_a_payload_on_a_stop_stiffens_the_laden_modes():
    v = NONLINEAR.with_payload(Payload(300.0, -0.6, 0.0))
    on_stop = modal_analysis(Design(), v)
    assert on_stop.static.stop_stiffness[0, 3] > 1e5  # the stop's tangent at rest, k_b + 3 k_b3 e²
    free = modal_analysis(Design(), v.linear_part().replace(damper_ratio=1.0))
    assert on_stop.natural_frequencies[0] > free.natural_frequencies[0]


def test_without_payload_nothing_changes():
    assert Vehicle().with_payload() == Vehicle()
    assert "payload" not in Vehicle().to_dict()
    a, b = system_matrices(Design(), Vehicle()), system_matrices(Design(), Vehicle(payload=()))
    assert np.array_equal(a.factor_z, b.factor_z) and np.all(a.static_stroke == 0.0)


@pytest.mark.parametrize("text, parameter", [("300@-0.6", "--payload"), ("abc", "--payload"),
                                             ("5000", "payload.mass"), ("-10", "payload.mass"),
                                             ("300@0,9", "payload.y"), ("300@nan,0", "payload.x")])
def test_bad_payloads_are_refused_naming_the_value(text, parameter):
    with pytest.raises(InputError) as err:
        Payload.parse(text)
    assert err.value.parameter == parameter


def test_payloads_that_tip_the_car_are_refused():
    with pytest.raises(InputError, match="centre of gravity"):
        Vehicle().with_payload(Payload(3000.0, 4.5, 0.0))  # CG ahead of the front axle
    with pytest.raises(InputError, match="lift off"):
        laden_statics(Design(), Vehicle().with_payload(Payload(2000.0, 1.1, 0.9)))  # unloads the rear right wheel
    assert Payload.parse("300@-0.6,0.25") == Payload(300.0, -0.6, 0.25)
