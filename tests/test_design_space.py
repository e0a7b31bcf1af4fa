"""Vehicle fields as design variables: parsing, per-design vehicles in the engines, studies on them."""

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from studyfiles import run_killed_and_resumed, shrunk_study
from workbench.equivalent import element_expectations
from workbench.errors import InputError
from workbench.evaluation import evaluate
from workbench.frequency import frequency_evaluate
from workbench.road import Road
from workbench.schema import StudyError
from workbench.study import load_study
from workbench.vehicle import Design, Vehicle, vehicle_batch
from workbench.settings import TimeFidelity

ROOT = Path(__file__).resolve().parents[1]
NONLINEAR = Vehicle(bump_gap=0.06, bump_stiffness=1e5, bump_stiffness_cubic=5e7, rebound_gap=0.04,
                    rebound_stiffness=2e5, tyre_contact="unilateral")
ROAD = Road(road_class="D", speed=12.0, duration=5.0)
X = np.array([[15000, 150, 15000, 2500, 17000, 2500], [9000, 200, 20000, 1500, 12000, 3500],
              [21000, 90, 8000, 3600, 9000, 1300]], dtype=float)

STUDY = """
[study]
name = "space"
[vehicle]
damper_ratio = 3.0
bump_gap = 0.06
bump_stiffness = 1e5
rebound_gap = 0.04
rebound_stiffness = 2e5
tyre_contact = "unilateral"
[design.bounds]
damper_ratio = [1.0, 4.0]
[road]
class = "D"
speed = 12.0
duration = 5.0
[fidelity]
method = "time"
realizations = 2
[optimizer]
population = 8
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_vehicle_fields_extend_the_design_vector(tmp_path):
    s = load_study(write(tmp_path, STUDY + "generations = 2\n"))
    assert s.space.names[-1] == "damper_ratio" and s.space.n_var == 7
    assert s.reference_vector[-1] == 3.0  # x_R's value is the [vehicle] one
    assert_allclose(s.space.lower[-1], 1.0)
    assert_allclose(s.space.upper[-1], 4.0)
    X6, vehicles = s.space.split(np.array([[*Design().to_array(), 2.5]]), s.vehicle)
    assert vehicles[0].damper_ratio == 2.5 and vehicles[0].bump_gap == 0.06
    assert not s.is_paper_problem  # the paper's changes of x_TP do not compare on another car


@pytest.mark.parametrize("extra, key, words", [
    ("[design.bounds]\ntyre_contact = [0, 1]\n", "design.bounds.tyre_contact", "numeric vehicle field"),
    ("[design.bounds]\nwheelbase = [2, 3]\n", "design.bounds.wheelbase", "numeric vehicle field"),
    ("[design.bounds]\ndamper_knee_velocity = [0.1, 0.5]\n", "design.bounds.damper_knee_velocity",
     "vehicle.damper_knee_velocity too"),  # no knee in [vehicle]: nothing to vary
    ("[design.bounds]\nrebound_gap = [0, 0.1]\n", "design.bounds.rebound_gap", "0 < lower"),
    # reversed: refused by the space's own rule, before the reference value is looked for inside them
    ("[design.bounds]\ndamper_ratio = [4.0, 1.0]\n", "design.bounds.damper_ratio", "0 < lower < upper"),
    ("[design.reference]\ndamper_ratio = 2\n", "design.reference.damper_ratio", "vehicle.damper_ratio"),
])
def test_bad_vehicle_variables_are_refused_naming_the_key(tmp_path, extra, key, words):
    text = STUDY + "generations = 2\n" + extra
    if "[design.bounds]" in extra:  # replace the study's own table
        text = text.replace("[design.bounds]\ndamper_ratio = [1.0, 4.0]\n", "")
    with pytest.raises(StudyError, match=re.escape(key)) as err:
        load_study(write(tmp_path, text))
    assert words in str(err.value) and "s.toml" in str(err.value)


def test_a_reference_value_outside_its_bounds_is_refused(tmp_path):
    with pytest.raises(StudyError, match=re.escape("vehicle.damper_ratio")):
        load_study(write(tmp_path, STUDY.replace("damper_ratio = [1.0, 4.0]", "damper_ratio = [1.0, 2.0]")
                         + "generations = 2\n"))


def test_per_design_vehicles_give_each_design_its_own_numbers():
    vehicles = [dataclasses.replace(NONLINEAR, damper_ratio=r) for r in (1.0, 2.5, 4.0)]
    together = evaluate(X, road=ROAD, vehicle=vehicles, fidelity=TimeFidelity(realizations=2, seed=4))
    alone = np.vstack([evaluate(X[i], road=ROAD, vehicle=v, fidelity=TimeFidelity(realizations=2, seed=4)).objectives()
                       for i, v in enumerate(vehicles)])
    # The same kernel steps each design-realization pair independently: identical bits.
    assert np.array_equal(together.objectives(), alone)
    assert together.engine == "nonlinear" and together.vehicles == tuple(vehicles)
    fe = frequency_evaluate(X, road=ROAD, vehicle=vehicles)
    fe_alone = np.vstack([frequency_evaluate(X[i], road=ROAD, vehicle=v).objectives() for i, v in enumerate(vehicles)])
    # Each design iterates to its own fixed point in the batch; only the batched BLAS rounding differs.
    assert_allclose(fe.objectives(), fe_alone, rtol=1e-12)
    # and the damper ratio acts: rebound-stiff dampers settle the body (jacking), lowering F3 (signed)
    assert fe.F3[2] < fe.F3[0] - 1.0 or together.objectives()[2, 2] < together.objectives()[0, 2]


def test_element_expectations_per_design_equal_one_design_at_a_time():
    rng = np.random.default_rng(2)
    mu, sf, sv = rng.normal(0, 0.01, (3, 4)), rng.uniform(0.01, 0.03, (3, 4)), rng.uniform(0.1, 0.3, (3, 4))
    k, c = np.full((3, 4), 2e4), np.full((3, 4), 2e3)
    q = np.stack([dataclasses.replace(NONLINEAR, damper_ratio=r, damper_knee_velocity=v).element_array()[:8]
                  for r, v in ((1.0, None), (2.0, 0.2), (3.5, 0.1))])
    rows = element_expectations(mu, sf, sv, k, c, q)
    for d in range(3):
        one = element_expectations(mu[d], sf[d], sv[d], k[d], c[d], q[d])
        for got, want in zip(rows, one):
            assert_allclose(got[d], want, rtol=1e-14)  # the same formulas, elementwise


def test_vehicles_with_different_linear_models_are_refused_together():
    with pytest.raises(InputError, match="tyre_stiffness"):
        vehicle_batch([NONLINEAR, dataclasses.replace(NONLINEAR, tyre_stiffness=2e5)], 2)
    base, elements = vehicle_batch([NONLINEAR, NONLINEAR], 2)
    assert base == NONLINEAR and elements is None  # the same vehicle twice is one vehicle


def test_a_linear_model_variable_groups_designs_by_model(tmp_path):
    from workbench.studyeval import make_evaluator
    text = STUDY.replace("damper_ratio = [1.0, 4.0]", "tyre_stiffness = [150000, 350000]").replace(
        'method = "time"\nrealizations = 2', 'method = "frequency"') + "generations = 2\n"
    s = load_study(write(tmp_path, text))
    assert not s.space.elements_only
    V = np.column_stack([X, [2e5, 3e5, 2e5]])
    assert [list(i) for i, _, _ in s.space.groups(V, s.vehicle)] == [[0, 2], [1]]
    F = make_evaluator(s)(V)[0]
    want = np.vstack([frequency_evaluate(X[i], road=s.road, vehicle=s.vehicle.replace(tyre_stiffness=t)).objectives()
                      for i, t in enumerate(V[:, 6])])
    assert_allclose(F, want, rtol=1e-12)  # grouping changes nothing but the batching


def test_a_study_on_vehicle_variables_reports_them(tmp_path):
    from workbench.optimize import run_study
    from workbench.output import load_study_output, write_study
    s = load_study(write(tmp_path, STUDY + "generations = 2\n[designs_of_interest]\nrealizations = 2\n"))
    result = run_study(s, out=tmp_path / "out", progress=False, log=lambda m: None)
    assert result.front_X.shape[1] == 7
    lo, hi = s.space.lower, s.space.upper
    assert np.all((result.front_X >= lo) & (result.front_X <= hi))
    write_study(result, figures=False)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["front"][0]["design"]["damper_ratio"] == result.front_X[0, 6]
    assert summary["units"]["design"]["damper_ratio"] == "-"
    report = (tmp_path / "out" / "report.md").read_text()
    assert "damper_ratio (-)" in report and "## Contacts and lift-off" in report
    assert "paper's change" not in report  # not the paper's problem
    assert (tmp_path / "out" / "front.csv").read_text().splitlines()[0].split(",")[6] == "damper_ratio"
    saved = load_study_output(tmp_path / "out")
    assert_allclose(saved.front_X, result.front_X, rtol=0)
    # x_R's archived record is x_R on the study's own vehicle (damper ratio 3)
    x_r = result.interest["x_R"]
    assert x_r["design"]["damper_ratio"] == 3.0
    direct = evaluate(s.reference, road=s.road, vehicle=s.vehicle,
                      fidelity=TimeFidelity(realizations=2, seed=1)).objectives()[0]
    assert_allclose(x_r["objectives"], direct, rtol=1e-12)  # the DOI seed and realizations: the same roads


def test_refinement_refuses_vehicle_variables_of_the_linear_model(tmp_path):
    from workbench.refine import EpsilonConstraint
    s = load_study(write(tmp_path, STUDY.replace("damper_ratio = [1.0, 4.0]", "tyre_stiffness = [150000, 350000]")
                         + "generations = 2\n"))
    with pytest.raises(InputError, match="design.bounds") as err:
        EpsilonConstraint(s)
    assert "tyre_stiffness" in str(err.value)


def test_a_constrained_surrogate_study_returns_a_feasible_front(tmp_path):
    from workbench.optimize import run_study
    text = STUDY + ("[constraints]\nairborne_fraction = '<= 0.008'\n[designs_of_interest]\nrealizations = 2\n"
                    "[surrogate]\nenabled = true\nbudget = 20\ninfill = 6\ncandidates = 12\nscreening_generations = 2\n"
                    "trend_line_step = 20\nrestarts = 0\n")
    s = load_study(write(tmp_path, text))
    result = run_study(s, out=tmp_path / "out", progress=False, log=lambda m: None)
    records = [r for r in result.archive_records if r.purpose == "optimisation"]
    values = np.array([r.rms["constraints"]["airborne_fraction"] for r in records])
    assert len(records) == 20 and values.min() <= 0.008 < values.max()  # the limit cuts the simulated designs
    assert result.front_feasible.all()  # constrained domination on the simulated values
    assert np.all(result.front_constraints[:, 0] <= 0.008)
    assert set(result.counter.timing) == {"simulation", "trend", "gp_fit", "screening"}
    assert "airborne_fraction" in result.counter.diagnostics  # the constraint's GP, cross-validated


def _shrunk(name: str, tmp_path: Path) -> Path:
    """A study file of studies/ made small enough for a test: the same keys, fewer designs and seconds."""
    path = shrunk_study(name, tmp_path, (
        ("population = 40", "population = 8"), ("generations = 40", "generations = 6"),
        ("duration = 50.0", "duration = 5.0"), ("realizations = 50", "realizations = 2"),
        ("realizations = 4 ", "realizations = 2 "), ("budget = 220", "budget = 20"), ("infill = 20 ", "infill = 4 "),
        ("candidates = 40", "candidates = 12"), ("screening_generations = 10", "screening_generations = 2")))
    text = path.read_text()
    assert "population = 8" in text and "duration = 5.0" in text and "realizations = 2 " in text
    return path


@pytest.mark.slow
@pytest.mark.parametrize("name", ["nonlinear.toml", "nonlinear-surrogate.toml"])
def test_the_nonlinear_studies_resume_after_sigkill_to_the_same_front(tmp_path, name, kill_after_generations):
    # two generations (iterations) in
    a, b = run_killed_and_resumed(_shrunk(name, tmp_path), tmp_path, kill_after_generations)
    assert a["front"] == b["front"] and len(a["front"][0]["design"]) == 7
    assert b["evaluations"]["computed_this_run"]["from_archive"] > 0
