"""One result protocol (workbench.results): the time and frequency results of the same designs have
the same accessors and DataFrame columns, and their objectives agree within the methods' tolerances."""

from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.conditions import Condition, Mission
from workbench.errors import InputError
from workbench.results import STATISTICS
from workbench.road import Road
from workbench.statics import Payload
from workbench.vehicle import DESIGN_NAMES
from workbench.settings import FrequencyFidelity, TimeFidelity
from workbench.evaluation import evaluate
from workbench.vehicle import Design

DESIGNS = [wb.Design(), wb.Design(k_seat=9000.0, c_front=1500.0)]
R = 16


@pytest.fixture(scope="module")
def pair():
    time = wb.evaluate(DESIGNS, fidelity=wb.TimeFidelity(realizations=R, seed=2))
    return time, wb.evaluate(DESIGNS, method="frequency")


def test_both_methods_share_accessors_and_columns(pair):
    time, freq = pair
    assert time.objectives().shape == freq.objectives().shape == (2, 3)
    for name in STATISTICS:
        assert time.mean(name).shape == freq.mean(name).shape, name
        assert time.var(name).shape == freq.var(name).shape, name
        assert np.all(freq.var(name) == 0.0)  # a noise-free estimate has no sampling variance
    ft, ff = time.to_frame(), freq.to_frame()
    assert list(ft.columns) == list(ff.columns) == [*DESIGN_NAMES, "F1", "F2", "F3", "F1_var", "F2_var", "F3_var"]
    assert list(ft.index) == list(ff.index) == [0, 1] and ft.index.name == "design"
    assert ft.attrs["units"] == ff.attrs["units"] and ft.attrs["units"]["F3"] == "mm"
    np.testing.assert_array_equal(ft[list(DESIGN_NAMES)].to_numpy(), np.array([d.to_array() for d in DESIGNS]))
    np.testing.assert_array_equal(ft[["F1", "F2", "F3"]].to_numpy(), time.objectives())
    np.testing.assert_array_equal(ft[["F1_var", "F2_var", "F3_var"]].to_numpy(), time.objective_variances())
    for result in pair:
        html = result._repr_html_()
        assert html.startswith(f"<p>{result.caption()}</p>") and "<table" in html and "F3 [mm]" in html


def test_the_two_methods_agree_within_their_tolerances(pair):
    # F1, F2: 4 standard errors of the R-realization mean (two-sided false-alarm 6e-5 each) plus 0.5 %
    # for the deterministic differences (test_frequency's argument). F3 is an extreme value: an expected
    # peak against the mean sampled maximum, within the 10 % documented in docs/method.md.
    time, freq = pair
    se = np.sqrt(time.objective_variances() / R)
    diff = np.abs(time.objectives() - freq.objectives())
    assert np.all(diff[:, :2] <= 4 * se[:, :2] + 0.005 * freq.objectives()[:, :2])
    np.testing.assert_allclose(time.objectives()[:, 2], freq.objectives()[:, 2], rtol=0.10)


def test_one_realization_has_no_variance():
    one = wb.evaluate(DESIGNS[0], fidelity=wb.TimeFidelity(realizations=1))
    assert one.var("F1") is None and one.objective_variances() is None
    assert one.to_frame()[["F1_var", "F2_var", "F3_var"]].isna().all(axis=None)


def test_conditions_add_a_condition_level():
    road = Road(duration=10.0)
    mission = Mission((Condition("solo", 1.0, road), Condition("laden", 3.0, road, (Payload(300, -0.6, 0),))))
    result = wb.evaluate(DESIGNS, method="frequency", conditions=mission)
    frame = result.to_frame()
    assert frame.index.names == ["design", "condition"] and len(frame) == 2 * 3
    assert list(frame.loc[0].index) == ["solo", "laden", "mission"]
    F = frame[["F1", "F2", "F3"]]
    for k, name in enumerate(("solo", "laden")):  # each condition's rows are that condition's own result
        np.testing.assert_array_equal(F.xs(name, level="condition").to_numpy(), result.results[k].objectives())
    np.testing.assert_array_equal(F.xs("mission", level="condition").to_numpy(), result.objectives())
    assert "Mission of 2 conditions" in result._repr_html_()


def test_a_wrong_name_or_setting_is_named():
    ev = wb.evaluate(DESIGNS[0], method="frequency")
    with pytest.raises(InputError, match="'rms_q'.*one of F1, F2, F3"):
        ev.mean("rms_q")
    with pytest.raises(InputError, match="fidelity = .*TimeFidelity.* a FrequencyFidelity with method='frequency'"):
        wb.evaluate(DESIGNS[0], method="frequency", fidelity=wb.TimeFidelity(realizations=3))
    with pytest.raises(InputError, match="did you mean frequency"):
        wb.evaluate(DESIGNS[0], method="freq")
    with pytest.raises(InputError, match="fidelity = .*FrequencyFidelity.* a TimeFidelity with method='time'"):
        wb.evaluate(DESIGNS[0], method="time", fidelity=wb.FrequencyFidelity(discretisation="exact"))
    with pytest.raises(InputError, match="discretisation = 'fine'.*'newmark'"):
        wb.FrequencyFidelity(discretisation="fine")
    with pytest.raises(InputError, match="execution = .* the default with method='frequency'"):
        wb.evaluate(DESIGNS[0], method="frequency", execution=wb.Execution(chunk=3))
    objectives_only = wb.frequency_evaluate(DESIGNS[0], outputs="objectives")
    with pytest.raises(InputError, match="outputs='all'"):
        objectives_only.mean("rms_z")


def test_simulate_picks_the_engine_from_the_vehicle():
    from workbench.nonlinear import simulate_nonlinear
    from workbench.timedomain import simulate as simulate_linear
    road = Road(duration=4.0)
    linear = wb.simulate(DESIGNS[0], road=road, seed=3, realizations=2)
    assert linear.contacts is None
    np.testing.assert_array_equal(linear.z, simulate_linear(DESIGNS[0], road=road, seed=3, realizations=2).z)
    car = wb.Vehicle(damper_ratio=3.0, bump_gap=0.02, bump_stiffness=2e5, tyre_contact="unilateral")
    stepped = wb.simulate(DESIGNS[0], road=road, vehicle=car, seed=3, realizations=2)
    response, contacts = simulate_nonlinear(DESIGNS[0], road=road, vehicle=car, seed=3, realizations=2)
    # The same stepper on the same inputs: equal bit for bit, now with its contacts in the one result type.
    np.testing.assert_array_equal(stepped.z, response.z)
    np.testing.assert_array_equal(stepped.contacts.airborne_fraction, contacts.airborne_fraction)
    assert type(stepped) is type(linear)


def test_the_reproduction_and_comparison_tables_are_frames():
    from workbench.compare import compare
    from workbench.reproduce import reproduce
    rep = reproduce(fidelity=TimeFidelity(realizations=4, seed=1), road=Road(duration=10.0))
    frame = rep.to_frame()
    assert len(frame) == len(rep.rows)
    np.testing.assert_array_equal(frame["workbench"].to_numpy(), [r.workbench for r in rep.rows])
    # a quantity with '|' in its name stays one cell (the Markdown table split it into columns)
    assert frame["quantity"].str.contains(r"\|F_di/G_i\|", regex=True).sum() == 2
    # the same verdicts as the Markdown table's flags (which adds one row: Table 11's mode shapes, within)
    assert (frame["verdict"] == "within").sum() == rep.to_markdown().count("| ✔") - 1
    cmp = compare(DESIGNS[0], road=Road(duration=10.0), fidelity=TimeFidelity(realizations=4, seed=1))
    table = cmp.to_frame()
    assert table.loc[("objective", "F3"), "unit"] == "mm" and table.loc[("rms z", "z3"), "unit"] == "rad"
    assert table.loc[("iso 2631", "a_w"), "unit"] == "m/s^2" and table.loc[("rms z", "z1"), "unit"] == "m"
    estimated = [r for r in cmp.rows if np.isfinite(r.frequency)]
    assert list(table["in CI"].dropna()) == [r.within_ci for r in estimated]
    assert f"for {sum(r.within_ci for r in estimated)} of {len(estimated)} quantities" in cmp._repr_html_()


def test_comfort_is_one_type_in_both_methods():
    from workbench.comfort import COMFORT_KEYS, ComfortMetrics
    time = wb.evaluate(DESIGNS, road=Road(duration=10.0), fidelity=wb.TimeFidelity(realizations=3, seed=1),
                       comfort=True).comfort
    freq = wb.evaluate(DESIGNS, road=Road(duration=10.0), method="frequency").comfort
    assert type(time) is type(freq) is ComfortMetrics
    for key in COMFORT_KEYS:  # (D, R) and (D, 1): the estimate in the place of the realizations
        assert getattr(time, key).shape == (2, 3) and getattr(freq, key).shape == (2, 1), key
    assert np.isnan(freq.vdv).all() and np.isnan(freq.mtvv).all()  # they need the record
    assert freq.duration == time.duration == 10.0


def test_contacts_and_equivalent_sweep_tables_carry_their_values_in_per_cent():
    from workbench.compare import EquivalentSweep
    from workbench.compiled import Contacts
    rng = np.random.default_rng(3)
    fields = {n: rng.random((2, 3, 4)) for n in ("airborne_fraction", "lift_offs", "bump_fraction",
                                                  "rebound_fraction", "peak_stop_force")}
    contacts = Contacts(**fields, newton_iterations=np.ones((2, 3)))
    frame = contacts.to_frame(1)
    assert list(frame.index) == ["FR", "FL", "RL", "RR"]
    np.testing.assert_allclose(frame["airborne (%)"], 100 * fields["airborne_fraction"][1].mean(axis=0), rtol=1e-15)
    np.testing.assert_allclose(frame["peak stop force (N)"], fields["peak_stop_force"][1].mean(axis=0), rtol=1e-15)
    time = np.ones((2, 2, 3))
    estimate = time * np.array([[1.0, 1.5], [1.01, 0.5]])[..., None]
    zeros = np.zeros((2, 2))
    sweep = EquivalentSweep(("B", "D"), (10.0, 30.0), time, 0.01 * time, estimate, zeros, zeros,
                            np.array([[0.0, 0.02], [0.0, 0.9]]), np.array([[0.1, 0.2], [0.3, 0.4]]))
    table = sweep.to_frame()
    np.testing.assert_allclose(table["F2 error (%)"], [0.0, 50.0, 1.0, -50.0], atol=1e-12)  # rounding of 1.01
    assert table.loc[("D", 30.0), "engaged (% of time)"] == pytest.approx(90.0)
    assert table.loc[("B", 30.0), "Gaussian P(lift) (%)"] == pytest.approx(20.0)


def test_mean_var_has_one_answer_for_one_realization():
    from workbench.realizations import mean_var
    assert mean_var([[1.0, 3.0], [2.0, 5.0]]) == {"mean": [1.5, 4.0], "var": [0.5, 2.0]}  # ddof = 1
    assert mean_var([2.0]) == {"mean": 2.0, "var": None}  # one realization: no sample variance
    assert mean_var(2.0) == {"mean": 2.0, "var": None}
    assert mean_var([1.0, 2.0, 3.0], exact=True) == {"mean": [1.0, 2.0, 3.0], "var": [0.0, 0.0, 0.0]}
    assert mean_var([np.inf, 1.0]) == {"mean": None, "var": None}


def test_every_statistic_of_one_realization_has_no_variance_and_of_the_frequency_domain_zero():
    # The objectives, the RMS table, the ISO 2631-1 quantities and the ride bands of one JSON record say
    # the same for one realization (their helpers disagreed: None, None, None and 0.0).
    from workbench.ride import RideBands

    def variances(record: dict):
        for key in ("objectives", "rms", "comfort"):
            for name, value in record[key].items():
                if isinstance(value, dict) and "var" in value:
                    yield f"{key}.{name}", value["var"]
        for band in ("primary", "secondary", "total"):
            for signal, value in record["ride"][band].items():
                if isinstance(value, dict):
                    yield f"ride.{band}.{signal}", value["var"]
    one = evaluate(Design(), fidelity=TimeFidelity(realizations=1, seed=1), comfort=RideBands()).to_dict()
    found = dict(variances(one))
    assert len(found) > 20 and all(v is None for v in found.values()), found
    exact = evaluate(Design(), fidelity=FrequencyFidelity(), comfort=RideBands()).to_dict()
    found = {k: v for k, v in variances(exact) if not k.startswith("comfort.")}  # VDV, MTVV: no record
    assert len(found) > 10 and all(np.all(np.asarray(v) == 0.0) for v in found.values()), found


def test_a_mission_answers_mean_and_var_by_the_same_names():
    road = Road(road_class="D", speed=12.0, duration=10.0, f_min=0.2, df=0.1)
    mission = Mission((Condition("a", 1.0, road), Condition("b", 3.0, road, (Payload(300, -0.6, 0),))))
    result = evaluate([Design(), Design(k_seat=10000)], conditions=mission, fidelity=TimeFidelity(realizations=3, seed=1))
    F = result.objectives()
    for j, name in enumerate(("F1", "F2", "F3")):  # the objectives' columns, by the mission's rules
        np.testing.assert_allclose(result.mean(name), F[:, j], rtol=1e-15)
        np.testing.assert_allclose(result.var(name), result.objective_variances()[:, j], rtol=1e-15)
    w = mission.weights  # an RMS value: energy-equivalent over the conditions
    per = np.stack([r.mean("rms_z") for r in result.results], axis=-1)
    np.testing.assert_allclose(result.mean("rms_z"), np.sqrt((per**2) @ w), rtol=1e-14)
    assert result.var("rms_z").shape == (2, 8)
    one = evaluate([Design()], conditions=mission, fidelity=TimeFidelity(realizations=1, seed=1))
    assert one.var("F1") is None


def test_a_time_response_has_its_frame_and_notebook_table():
    response = wb.simulate(Design(), road=Road(duration=2.0, f_min=0.5, df=0.5), realizations=2, seed=1)
    frame = response.to_frame(design=0, realization=1)
    assert frame.shape == (response.time.size, 3 * 8 + 3 * 4) and frame.index.name == "time_s"
    np.testing.assert_array_equal(frame["zddot z1"], response.seat_acceleration[0, 1])
    np.testing.assert_array_equal(frame["stroke RL"], response.stroke[0, 1, 2])
    assert frame.attrs["units"]["z z3"] == "rad" and frame.attrs["units"]["zddot z1"] == "m/s²"
    html = response._repr_html_()
    assert "seat z̈1 [m/s²]" in html and html.count("<tr>") == 1 + 2  # the header and one row per realization


def _few_sobol_samples():
    """Sobol indices of the paper study on 16 samples: a result to inspect, not an estimate (their intervals
    are wide, and SALib says so; not here)."""
    import warnings

    from workbench.errors import SensitivityWarning
    from workbench.study import load_study
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SensitivityWarning)
        return wb.sensitivity(load_study(Path(__file__).resolve().parents[1] / "studies" / "paper.toml"), samples=16)


def test_every_result_speaks_the_protocol(small_result):
    # Every result a user meets is frozen and has to_dict() (JSON), to_frame() (a DataFrame) and a notebook
    # table; plot(...) returns a matplotlib object where there is a figure to draw; mean/var where there are
    # statistics.
    import dataclasses
    import json

    import pandas as pd
    from matplotlib.figure import Figure

    from workbench.compare import compare
    from workbench.ridesummary import modal_report, ride_figures
    from workbench.study import load_study
    from workbench.whatif import sweep_parameter, sweep_road
    road = Road(duration=10.0, f_min=0.2, df=0.1)
    mission = Mission((Condition("a", 1.0, road), Condition("b", 2.0, road, (Payload(200, -0.5, 0),))))
    fidelity = TimeFidelity(realizations=2, seed=1)
    results = {
        "Evaluation": evaluate(Design(), road=road, fidelity=fidelity),
        "FrequencyEvaluation": evaluate(Design(), method="frequency"),
        "MissionResult": evaluate(Design(), conditions=mission, fidelity=fidelity),
        "TimeResponse": wb.simulate(Design(), road=road, realizations=1),
        "ModalResult": wb.modal_analysis(Design()),
        "SensitivityResult": _few_sobol_samples(),
        "RoadSweep": sweep_road(Design(), classes=("A", "B"), speeds=(15.0, 20.0)),
        "ParameterSweep": sweep_parameter(Design(), "k_seat", [1e4, 2e4]),
        "Comparison": compare(Design(), road=road, fidelity=fidelity),
        "RideFigures": ride_figures(Design(), wb.Vehicle(), road),
        "ModalReport": modal_report(Design(), wb.Vehicle(), speed=20.0),
        "StudyResult": small_result,
    }
    plots = {"StudyResult", "Evaluation", "FrequencyEvaluation", "MissionResult", "TimeResponse", "ModalResult",
             "SensitivityResult", "RoadSweep", "ParameterSweep", "ModalReport"}
    statistics = {"Evaluation", "FrequencyEvaluation", "MissionResult"}
    for name, result in results.items():
        assert type(result).__name__ == name
        assert dataclasses.is_dataclass(result) and type(result).__dataclass_params__.frozen, name
        json.dumps(result.to_dict())  # JSON as the CLI prints it
        assert isinstance(result.to_frame(), pd.DataFrame) and len(result.to_frame()) > 0, name
        assert result._repr_html_().startswith("<p>"), name
        if name in plots:
            import matplotlib.pyplot as plt
            drawn = result.plot()
            assert isinstance(drawn if isinstance(drawn, Figure) else drawn.figure, Figure), name
            plt.close("all")
        if name in statistics:
            assert np.asarray(result.mean("F1")).shape == (1,) and result.var("F1") is not None, name


def test_the_95_percent_intervals_are_student_t_on_the_realizations():
    # objective_intervals against mean_confidence on the per-realization objectives themselves (t with R - 1
    # degrees of freedom, ddof 1): two paths to one number, 1e-12 relative (rounding of a sum of squares).
    from workbench import Design, evaluate
    from workbench.evaluation import mean_confidence
    from workbench.settings import TimeFidelity
    ev = evaluate([Design(), Design(k_seat=9000)], fidelity=TimeFidelity(realizations=5))
    want = np.stack([mean_confidence(getattr(ev.metrics, n).T)[1] for n in ("F1", "F2", "F3")], axis=-1)
    np.testing.assert_allclose(ev.objective_intervals(), want, rtol=1e-12)
    assert evaluate(Design(), fidelity=TimeFidelity(realizations=1)).objective_intervals() is None
    assert not evaluate(Design(), method="frequency").objective_intervals().any()  # noise-free: zero
