"""Measured damper and stop curves (workbench.curves): a table sampled from the formula laws reproduces them
in every engine, the rules refuse bad curves with the file and the line, and the shipped dyno example runs."""

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench import Design, InputError, Vehicle
from workbench.curves import ORIGIN_TOLERANCE, Curve, as_curve
from workbench.elements import element_laws, suspension_law
from workbench.equivalent import element_expectations, equivalent_linearization
from workbench.evaluation import evaluate
from workbench.frequency import frequency_evaluate
from workbench.kernels.laws import suspension_force
from workbench.model import laden_statics, system_matrices
from workbench.road import Road
from workbench.settings import TimeFidelity
from workbench.statics import Payload
from workbench.study import load_study
from workbench.vehiclefile import load_vehicle_file

ROOT = Path(__file__).resolve().parents[1]
DYNO = ROOT / "studies" / "vehicles" / "dyno-example.toml"
R, V_K, P = 3.0, 0.25, 0.4  # the formula damper sampled: rebound 3 x compression, digressive beyond 0.25 m/s
K_B, K_R = 1e5, 8e4
X = Design()
PAYLOAD = (Payload(450.0, -1.0, 0.2),)  # the laden car rests on its bump stops (gap 5 mm): the statics' Newton acts
FORMULA = Vehicle(damper_ratio=R, damper_knee_velocity=V_K, damper_knee_slope=P, bump_gap=0.005, bump_stiffness=K_B,
                  rebound_gap=0.03, rebound_stiffness=K_R, tyre_contact="unilateral", payload=PAYLOAD)


def formula_damper(c: float, v) -> np.ndarray:
    """The formula damper of FORMULA at mean damping c, written here from docs/method.md (a second source)."""
    v = np.asarray(v, dtype=float)
    c_v = np.where(v > 0, 2 * R * c / (1 + R), 2 * c / (1 + R))
    return np.where(np.abs(v) > V_K, c_v * np.sign(v) * (V_K + P * (np.abs(v) - V_K)), c_v * v)


def damper_table(c: float) -> Curve:
    """The formula damper sampled at its knees and at zero (and two outer points: linear beyond the knees)."""
    v = [-1.5, -V_K, 0.0, V_K, 1.5]
    return Curve("damper", v, formula_damper(c, v))


def linear_stop(k: float) -> Curve:
    return Curve("stop", [0.0, 0.01, 0.1], [0.0, k * 0.01, k * 0.1])


TABLES = Vehicle(bump_gap=0.005, rebound_gap=0.03, tyre_contact="unilateral", payload=PAYLOAD,
                 damper_curve_front=damper_table(X.c_front), damper_curve_rear=damper_table(X.c_rear),
                 bump_curve_front=linear_stop(K_B), bump_curve_rear=linear_stop(K_B),
                 rebound_curve_front=linear_stop(K_R), rebound_curve_rear=linear_stop(K_R))


def test_the_laws_read_a_sampled_table_as_the_formula():
    # Element level, in the three evaluations of the one source (Python floats, numba, CasADi), on a grid
    # across every branch: the table is the formula where the formula is piecewise linear. 1e-12 relative:
    # the table sums its hinges where the formula multiplies once (rounding of a few terms).
    laws = element_laws()
    for axle, corner in (("front", 0), ("rear", 2)):
        c = getattr(X, f"c_{axle}")
        qf, qt = FORMULA.corner_parameters()[corner], TABLES.corner_parameters()[corner]
        for f in np.linspace(-0.06, 0.06, 25) + 1e-4:
            for v in np.linspace(-2.0, 2.0, 41) + 1e-3:
                want = suspension_law(f, v, 15000.0, c, qf)
                for got in (suspension_law(f, v, 15000.0, c, qt), suspension_force(f, v, 15000.0, c, qt),
                            [float(a) for a in laws.suspension(f, v, 15000.0, c, qt)]):
                    assert_allclose(got, want, rtol=1e-12, atol=1e-9, err_msg=f"{axle}, f={f}, v={v}")


def test_a_table_sampled_from_the_formula_gives_its_objectives_in_every_engine():
    # The acceptance of issue 37: F1-F3 to 1e-12 relative in the compiled nonlinear engine, the CasADi
    # statics (the laden car rests on its stops) and the equivalent linearization of the frequency domain.
    # 1e-12: the laws agree to rounding (above); a few thousand Newmark steps do not amplify it further.
    road = Road(road_class="D", duration=8.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a coarse dt, a car on its stops: warned, and the point here
        rows = [(evaluate([X], road=road, vehicle=v, fidelity=TimeFidelity(realizations=3)).objectives(),
                 frequency_evaluate([X], road=road, vehicle=v).objectives(), laden_statics(X, v))
                for v in (FORMULA, TABLES)]
    (time_f, freq_f, stat_f), (time_t, freq_t, stat_t) = rows
    assert_allclose(time_t, time_f, rtol=1e-12)
    assert_allclose(freq_t, freq_f, rtol=1e-12)
    assert np.all(stat_f.stop_preload[0] > 0)  # on the bump stops at rest
    for name in ("corner_loads", "static_stroke", "stop_force", "stop_stiffness"):
        assert_allclose(getattr(stat_t, name), getattr(stat_f, name), rtol=1e-12, err_msg=name)
    eq = [equivalent_linearization(system_matrices(X, v), road, v) for v in (FORMULA, TABLES)]
    for name in ("k_eq", "c_eq", "mean_state"):
        assert_allclose(getattr(eq[1], name), getattr(eq[0], name), rtol=1e-12, atol=1e-15, err_msg=name)


def test_the_ipopt_objectives_read_the_tables_as_the_formula():
    # The refinement's CasADi objectives and fixed-point residuals (workbench.nlp) at the same state: the
    # Gaussian closed forms of a table equal the formula's where they describe the same law. 1e-12.
    from workbench.nlp import casadi_equivalent_objectives
    road = Road(road_class="D")
    cars = [v.unladen() for v in (FORMULA, TABLES)]
    state = [X.to_array(), np.full(4, 1.3), np.full(4, 0.9), np.full(8, 0.2)]
    values = [[np.asarray(o) for o in casadi_equivalent_objectives(road, v, jit=False)(*state)] for v in cars]
    for got, want in zip(values[1], values[0]):
        assert_allclose(got, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("mu_f, sigma_f, sigma_v", [(0.0, 0.01, 0.15), (0.01, 0.02, 0.6)])
def test_the_gaussian_expectations_of_a_curve_equal_quadrature(mu_f, sigma_f, sigma_v):
    # A second method for the closed forms of workbench.equivalent: numerical integration of the law over the
    # normal densities, split at the curves' points. Curves not of the formula's shape (a progressive stop, a
    # damper with five slopes). 1e-7 relative: the quadrature's accuracy.
    import scipy.integrate
    import scipy.stats
    damper = Curve("damper", [-1.0, -0.3, -0.05, 0.0, 0.1, 0.4, 1.2], [-700, -330, -90, 0, 330, 800, 1300])
    bump = Curve("stop", [0.0, 0.005, 0.01, 0.02, 0.03], [0, 150, 450, 1700, 4500])
    pull = Curve("stop", [0.0, 0.004, 0.012], [0, 900, 4000])
    car = Vehicle(bump_gap=0.01, rebound_gap=0.015, damper_curve_front=damper, damper_curve_rear=damper,
                  bump_curve_front=bump, bump_curve_rear=bump, rebound_curve_front=pull, rebound_curve_rear=pull)
    q, k, c = car.corner_parameters()[0], 15000.0, 2500.0
    got = element_expectations(np.array([mu_f]), np.array([sigma_f]), np.array([sigma_v]), np.array([k]),
                               np.array([c]), q)
    laws = element_laws()
    law = lambda f, v, i: float(laws.suspension(f, v, k, c, q)[i])  # noqa: E731
    pf, pv = scipy.stats.norm(mu_f, sigma_f).pdf, scipy.stats.norm(0.0, sigma_v).pdf
    kinks_f = sorted([-0.01 - e for e in bump.x] + [0.015 + e for e in pull.x])
    e_f = lambda fun: scipy.integrate.quad(lambda f: fun(f) * pf(f), mu_f - 12 * sigma_f, mu_f + 12 * sigma_f,  # noqa: E731
                                           points=kinks_f, limit=400, epsabs=1e-12)[0]
    e_v = lambda fun: scipy.integrate.quad(lambda v: fun(v) * pv(v), -12 * sigma_v, 12 * sigma_v,  # noqa: E731
                                           points=damper.x, limit=400, epsabs=1e-12)[0]
    want = [e_f(lambda f: law(f, 0.0, 0)) + e_v(lambda v: law(0.0, v, 0)), e_f(lambda f: law(f, 0.0, 1)),
            e_v(lambda v: law(0.0, v, 2))]
    assert_allclose([got[0][0], got[1][0], got[2][0]], want, rtol=1e-7)


def test_a_stop_table_sampled_from_the_cubic_stop_is_within_its_interpolation_error():
    # A linear + cubic bump stop sampled at n points: the table's force differs from the law's by the
    # interpolation error, at most (h²/8) max|F''| = (h²/8) 6 k_b3 e_max between points h apart; computed
    # here, it bounds the objectives' change relative to the stop's force. Halving h quarters the error.
    k_b, k_b3, e_max = 5e4, 4e7, 0.06
    cubic = Vehicle(bump_gap=0.01, bump_stiffness=k_b, bump_stiffness_cubic=k_b3)
    road = Road(road_class="E", duration=8.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = evaluate([X], road=road, vehicle=cubic, fidelity=TimeFidelity(realizations=2))
        errors = []
        for n in (13, 25):
            e = np.linspace(0.0, e_max, n)
            table = Curve("stop", e, k_b * e + k_b3 * e ** 3)
            car = Vehicle(bump_gap=0.01, bump_curve_front=table, bump_curve_rear=table)
            got = evaluate([X], road=road, vehicle=car, fidelity=TimeFidelity(realizations=2))
            h = e[1] - e[0]
            relative_interpolation = (h * h / 8 * 6 * k_b3 * e_max) / (k_b * e_max + k_b3 * e_max ** 3)
            change = np.abs(got.objectives() / want.objectives() - 1).max()
            assert change <= relative_interpolation, (n, change, relative_interpolation)
            errors.append(change)
    assert want.contacts.bump_fraction.max() > 0.01  # the stop acts
    assert 2.0 < errors[0] / errors[1] < 8.0  # second order: about 4 (the objectives are not all smooth in F)


def _csv(tmp_path, text, name="curve.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("velocity,force\n-0.5,-400\n0.5,800\n", "{path} = '2 points' is invalid: expected from 3 to 32 points"),
    ("velocity,force\n-0.5,-400\n0,0\n0,10\n0.5,800\n", "{path}: line 4 = 'velocity 0 m/s' is invalid: expected a "
     "velocity above the previous point's 0 m/s (velocities strictly increasing)"),
    ("velocity,force\n-0.5,-400\n0,0\n0.2,300\n0.5,250\n", "{path}: line 5 = 'force 250 N at 0.5 m/s' is invalid: "
     "expected a force above the previous point's 300 N (force increasing with velocity)"),
    ("velocity,force\n-0.5,-400\n# dyno offset\n0.1,105\n0.5,800\n", "{path}: line 2 to line 4 = 'force 20.83 N "
     "at zero velocity' is invalid: expected a curve through (0, 0) within 1 N"),
    ("velocity,force\n-0.5,-400\n0,nan\n0.5,800\n", "{path}: line 3 = '0, nan' is invalid: expected finite numbers"),
])
def test_each_rule_refuses_a_curve_by_its_file_and_line(tmp_path, text, message):
    path = _csv(tmp_path, text)
    with pytest.raises(InputError) as caught:
        as_curve(str(path), "damper_curve_front")
    assert f"vehicle.damper_curve_front: {message.format(path=path)}" in str(caught.value)
    run = subprocess.run([sys.executable, "-m", "workbench", "evaluate", "--vehicle",
                          f"damper_curve_front={path}"], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 2 and message.format(path=path) in run.stderr  # an input error's exit code


def test_the_rules_name_the_point_of_an_inline_table_and_the_vehicle_file(tmp_path):
    car = tmp_path / "car.toml"
    car.write_text("[vehicle]\nbump_gap = 0.02\nbump_curve_front = { deflection = [0, 0.01, 0.005], force = [0, 1, 2] }\n"
                   "bump_curve_rear = \"stop.csv\"\n")
    _csv(tmp_path, "0,0\n0.01,500\n0.02,2000\n", "stop.csv")
    with pytest.raises(InputError, match=r"car.toml: vehicle.bump_curve_front: point 3 = 'deflection 0.005 m'"):
        load_vehicle_file(car)
    with pytest.raises(InputError, match="deflection beyond the gap >= 0"):
        Curve("stop", [-0.01, 0.0, 0.01], [0.0, 0.0, 10.0])
    offset = Curve("damper", [-1, 0, 1], [-999.5, 0.5, 1000.5])  # 0.5 N at zero: within the tolerance, taken off
    assert abs(offset.offset) <= ORIGIN_TOLERANCE and offset(0.0) == 0.0 and offset(1.0) == 1000.0


def test_curves_given_by_path_in_a_vehicle_file_are_the_curves_given_inline(tmp_path):
    table = damper_table(X.c_front)
    rows = "\n".join(f"{v!r},{F!r}" for v, F in zip(table.x, table.force))
    _csv(tmp_path, f"# front damper\nvelocity (m/s),force (N)\n{rows}\n", "front.csv")
    car = tmp_path / "car.toml"
    car.write_text(f"[vehicle]\ndamper_curve_front = \"front.csv\"\ndamper_curve_rear = {{ velocity = {list(table.x)}, "
                   f"force = {list(table.force)} }}\n")
    loaded = load_vehicle_file(car)
    assert loaded.damper_curve_front == loaded.damper_curve_rear == table
    assert loaded.record()["sha256"] == Vehicle(damper_curve_front=table, damper_curve_rear=table).record()["sha256"]
    assert loaded.record()["changed"]["damper_curve_front"]["source"] == str(tmp_path / "front.csv")


def test_a_curve_and_its_formula_do_not_both_act():
    stop = linear_stop(K_B)
    with pytest.raises(InputError, match="vehicle.bump_stiffness"):
        Vehicle(bump_gap=0.02, bump_stiffness=1e5, bump_curve_front=stop, bump_curve_rear=stop)
    with pytest.raises(InputError, match="vehicle.bump_gap"):  # a stop curve needs its gap
        Vehicle(bump_curve_front=stop, bump_curve_rear=stop)
    with pytest.raises(InputError, match="vehicle.bump_gap"):  # the rear would have a gap and no force
        Vehicle(bump_gap=0.02, bump_curve_front=stop)
    with pytest.raises(InputError, match="vehicle.damper_ratio"):
        Vehicle(damper_ratio=2.0, damper_curve_front=damper_table(2500), damper_curve_rear=damper_table(2500))
    mixed = Vehicle(bump_gap=0.02, bump_stiffness=1e5, bump_curve_front=stop)  # the rear keeps the formula
    assert not mixed.is_linear


def test_the_damping_variables_scale_the_curve_as_they_scale_the_formula():
    # c_front, c_rear scale their axle's curve by c over its slope at zero: a study searches the damping
    # level with the measured shape. The formula is linear in c, so the sampled table at any c is the
    # formula at that c. 1e-12 relative, as above.
    road = Road(road_class="C", duration=6.0)
    designs = [Design(c_front=1500, c_rear=4000), Design(c_front=4200, c_rear=1200)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = [evaluate(designs, road=road, vehicle=v.unladen(), fidelity=TimeFidelity(realizations=2)).objectives()
               for v in (FORMULA, TABLES)]
    assert_allclose(got[1], got[0], rtol=1e-12)


def test_the_dyno_example_is_the_sheet_it_cites():
    vehicle = load_vehicle_file(DYNO)
    assert vehicle.damper_curve_front.slope_at_zero == pytest.approx(X.c_front)  # x_R runs the sheet as written
    front = vehicle.damper_curve_front
    assert front(1.0) > 2 * -front(-1.0) * 0.9  # asymmetric: rebound about twice compression
    slopes = front.slopes
    assert np.all(np.diff(slopes[np.asarray(front.x[1:]) > 0]) < 0)  # digressive in rebound


@pytest.mark.slow  # four subprocess commands; refine pays the CasADi JIT (about 30 s here)
def test_the_dyno_example_runs_in_evaluate_modal_optimize_and_refine(tmp_path):
    workbench = [sys.executable, "-m", "workbench"]
    for args in (["evaluate", "--vehicle-file", str(DYNO), "--realizations", "2", "--json"],
                 ["modal", "--vehicle-file", str(DYNO), "--json"]):
        run = subprocess.run(workbench + args, capture_output=True, text=True, cwd=tmp_path)
        assert run.returncode == 0, run.stderr
    study = tmp_path / "dyno.toml"
    study.write_text(f"[study]\nname = \"dyno\"\n[vehicle]\nfile = \"{DYNO}\"\n[fidelity]\nmethod = \"frequency\"\n"
                     "[optimizer]\npopulation = 8\ngenerations = 2\n[designs_of_interest]\nrealizations = 2\n")
    for args in (["optimize", str(study), "--out", str(tmp_path / "out")],
                 ["refine", str(tmp_path / "out"), "--points", "1"]):
        run = subprocess.run(workbench + args, capture_output=True, text=True, cwd=tmp_path)
        assert run.returncode == 0, run.stderr


def test_a_study_records_its_curves_points_so_an_edited_sheet_is_another_study(tmp_path):
    # The archive refuses to resume a study whose signature changed: the signature must see the CSV's points,
    # not only its path.
    sheet = _csv(tmp_path, "velocity,force\n-0.5,-600\n0,0\n0.5,1200\n", "front.csv")
    study = tmp_path / "s.toml"
    study.write_text("[study]\nname = \"s\"\n[vehicle]\ndamper_curve_front = \"front.csv\"\n"
                     "damper_curve_rear = \"front.csv\"\n[fidelity]\nmethod = \"frequency\"\n[optimizer]\npopulation = 8\ngenerations = 2\n")
    before = load_study(study)
    sheet.write_text("velocity,force\n-0.5,-600\n0,0\n0.5,1250\n")
    after = load_study(study)
    assert before.signature() != after.signature()
    assert after.vehicle.damper_curve_front.force[-1] == 1250.0
    assert after.vehicle.damper_curve_front.source == str(sheet)  # relative to the study file, not the cwd
