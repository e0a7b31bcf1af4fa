"""Controlled suspensions in study files (issue 36): the ``[controller]`` section, controller parameters
as design variables, and the refusals. Each evaluation of a study design is checked against the same
controller handed to :func:`workbench.evaluate` directly (a second path through the API), and each refusal
names its key."""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import workbench as wb
from workbench.schema import StudyError
from workbench.study import linear_counterpart, load_study
from workbench.studyeval import make_evaluator, study_frequency_objectives
from studyfiles import ROOT, shrunk_study

SMALL = (('duration = 50.0             # s', 'duration = 8.0'), ("population = 40", "population = 6"),
         ("generations = 40", "generations = 2"), ("realizations = 50", "realizations = 3"),
         ("realizations = 4            # per design", "realizations = 2            # per design"))


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wb.NyquistWarning)
        yield


def test_the_shipped_semi_active_study_maps_each_vector_to_its_controller():
    """c_front and c_rear are each axle's largest damping; the searched gains replace the [controller]'s."""
    study = load_study(ROOT / "studies" / "semi-active.toml")
    assert study.space.names[6:] == ("c_min", "c_sky", "c_ground", "alpha")
    x = study.reference_vector.copy()
    x[[3, 5, 6, 7, 8, 9]] = (4200.0, 3900.0, 800.0, 6000.0, 1500.0, 0.7)
    c = study.space.controller_of(x)
    assert isinstance(c, wb.Hybrid)
    assert (c.damping_range("front"), c.damping_range("rear")) == ((800.0, 4200.0), (800.0, 3900.0))
    assert (c.c_sky, c.c_ground, c.alpha, c.tau) == (6000.0, 1500.0, 0.7, 0.01)
    assert study.fidelity_key()["controller"]["law"] == "hybrid"
    assert "controller" not in load_study(ROOT / "studies" / "nonlinear.toml").fidelity_key()


@pytest.mark.parametrize("name", ["semi-active.toml", "active.toml"])
def test_a_study_evaluation_is_the_api_evaluation_with_its_controller(tmp_path, name):
    """The study's evaluator on two design vectors equals wb.evaluate with each design's controller, built
    here from the vector by hand (1e-12: the same engine on the same roads, in one batch or in two)."""
    study = load_study(shrunk_study(name, tmp_path, SMALL))
    X = np.stack([study.reference_vector, 0.5 * (study.space.lower + study.space.upper)])
    F = make_evaluator(study)(X)[0]
    for x, f in zip(X, F):
        params = dict(zip(study.space.names[6:], x[6:]))
        if study.space.controller.semi_active:
            params |= {"c_max_front": x[3], "c_max_rear": x[5]}
        controller = study.space.controller.replace(**params)
        ev = wb.evaluate(wb.Design.from_array(x[:6]), road=study.road, vehicle=study.vehicle,
                         fidelity=wb.TimeFidelity(realizations=2, seed=1), controller=controller)
        np.testing.assert_allclose(f, ev.objectives()[0], rtol=1e-12)


def test_an_lqr_study_has_its_closed_loop_in_the_frequency_domain(tmp_path):
    """An LQR study on the linear car in the frequency domain: its evaluations, and its frequency-domain
    objectives (a surrogate's trend), are the closed loop's, as wb.evaluate(method='frequency') gives
    them for the same LQR (1e-12: the same transfer functions)."""
    path = tmp_path / "lqr.toml"
    path.write_text(BASE.format(method="frequency").replace("bump_gap = 0.06\nbump_stiffness = 1e5\n", "")
                    + '[controller]\nlaw = "lqr"\n[design.bounds]\ntyre = [0.1, 100.0]\nforce = [0.01, 10.0]\n')
    study = load_study(path)
    x = study.reference_vector.copy()
    x[6:8] = (3.0, 0.2)
    design = wb.Design.from_array(x[:6])
    fe = wb.evaluate(design, road=study.road, method="frequency", controller=wb.LQR(tyre=3.0, force=0.2))
    np.testing.assert_allclose(study_frequency_objectives(study, x[None])[0], fe.objectives()[0], rtol=1e-12)
    np.testing.assert_allclose(make_evaluator(study)(x[None])[0][0], fe.objectives()[0], rtol=1e-12)
    passive = wb.evaluate(design, road=study.road, method="frequency").objectives()[0]
    assert fe.objectives()[0, 0] < 0.8 * passive[0]  # the loop is closed: comfort is not the passive car's


def test_a_semi_active_studys_linear_counterpart_is_the_passive_car_at_its_largest_damping():
    study = linear_counterpart(load_study(ROOT / "studies" / "semi-active.toml"))
    assert study.space.controller is None and study.space.names == wb.DESIGN_NAMES


BASE = """[study]
name = "c"
[vehicle]
bump_gap = 0.06
bump_stiffness = 1e5
[road]
duration = 8.0
[fidelity]
method = "{method}"
[optimizer]
population = 4
generations = 1
"""


@pytest.mark.parametrize("extra, key, words", [
    ('[controller]\nlaw = "skyhook"\nc_max = 6000.0\n', "controller.c_max", "c_front or c_rear"),
    ('[controller]\nlaw = "skyhook"\nc_sky = "big"\n', "controller.c_sky", "a number"),
    ('[controller]\nlaw = "sky"\n', "controller", "skyhook"),
    ('[controller]\nlaw = "skyhook"\nc_gain = 3.0\n', "controller", "c_sky"),
    ('[controller]\nlaw = "skyhook"\n[design.bounds]\nc_ground = [100, 200]\n', "design.bounds.c_ground",
     "c_sky"),
    ('[design.bounds]\nc_sky = [100, 200]\n', "design.bounds.c_sky", "with a [controller]"),
    ('[controller]\nlaw = "skyhook"\n[design.bounds]\nc_min = [100, 1500]\n', "design.bounds.c_min",
     "at most c_front's lower bound, 1250"),
    ('[controller]\nlaw = "skyhook"\nc_min = 1300.0\n', "controller.c_min", "at most c_front's lower bound"),
    ('[controller]\nlaw = "skyhook"\n[vehicle]\ndamper_ratio = 2.0\n[design.bounds]\ndamper_ratio = [1, 3]\n',
     "design.bounds.damper_ratio", "replaces the passive damper"),
    ('[controller]\nlaw = "skyhook"\n[design.bounds]\nc_sky = [5000, 8000]\n', "controller.c_sky",
     "inside design.bounds.c_sky"),
    ('[controller]\nlaw = "hybrid"\n[design.bounds]\nalpha = [0.2, 1.5]\n', "design.bounds.alpha", "[0, 1]"),
    ('[controller]\nlaw = "lqr"\n[surrogate]\nenabled = true\ntrend = "frequency"\nbudget = 20\n',
     "surrogate.trend", "the linear car"),
])
def test_controller_settings_are_refused_by_name(tmp_path, extra, key, words):
    text = BASE.format(method="time")
    if "[surrogate]" in extra:  # a screened study has a budget, not generations
        text = text.replace("generations = 1\n", "")
    for section in ("[vehicle]", "[design.bounds]"):  # merge a repeated table into the base's
        if section in extra and section in text:
            head, _, rest = extra.partition(section)
            body, _, tail = rest.partition("\n[")
            text = text.replace(section + "\n", section + body + "\n")
            extra = head + ("[" + tail if tail else "")
    path = tmp_path / "c.toml"
    path.write_text(text + extra)
    with pytest.raises(StudyError) as err:
        load_study(path)
    assert key in str(err.value) and words in str(err.value), str(err.value)


def test_a_semi_active_law_needs_the_time_domain_and_a_time_trend(tmp_path):
    path = tmp_path / "f.toml"
    path.write_text(BASE.format(method="frequency") + '[controller]\nlaw = "skyhook"\n')
    with pytest.raises(StudyError, match="fidelity.method.*semi-active damper has no transfer function"):
        load_study(path)
    path.write_text(BASE.format(method="time").replace("generations = 1\n", "") + '[controller]\nlaw = "skyhook"\n'
                    '[surrogate]\nenabled = true\ntrend = "frequency"\nbudget = 20\n')
    with pytest.raises(StudyError, match="surrogate.trend"):
        load_study(path)


def test_ipopt_refinement_refuses_a_controlled_study(tmp_path):
    from workbench.refine import EpsilonConstraint
    study = load_study(shrunk_study("active.toml", tmp_path, SMALL))
    with pytest.raises(wb.InputError, match="controller.*workbench bound"):
        EpsilonConstraint(study)


def test_a_semi_active_study_runs_from_the_command_line_and_reports_its_gains(tmp_path):
    """The README-style command on the shipped study made small: the summary and the report name the
    controller, and the front's designs carry the gains, each inside its bounds."""
    path = shrunk_study("semi-active.toml", tmp_path, SMALL)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "workbench", "optimize", str(path), "--out", str(out),
                           "--no-progress", "--no-figures", "--json"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    study = load_study(path)
    assert summary["controller"] == {"law": "hybrid", "c_min": 500.0, "tau": 0.01, "c_sky": 4000.0,
                                     "c_ground": 2000.0, "alpha": 0.5}
    report = (out / "report.md").read_text()
    assert ("Controller: hybrid (tau = 0.01); searched: c_min, c_sky, c_ground, alpha; each axle's largest "
            "damping is its design's c_front or c_rear") in report
    front = np.array([[d["design"][n] for n in study.space.names] for d in summary["front"]])
    assert front.shape[1] == 10
    assert np.all((front >= study.space.lower) & (front <= study.space.upper))


def test_a_screened_semi_active_study_runs_with_the_passive_trend(tmp_path):
    """GP screening with trend = 'linear' (the passive car at each axle's largest damping): every simulated
    design's archived objectives are the study evaluator's for that design (1e-12: the same engine, seeds and
    controller), so the screening changed which designs were simulated, not what they gave."""
    from workbench.archive import Archive
    from workbench.optimize import run_study
    path = shrunk_study("semi-active.toml", tmp_path, SMALL)
    text = path.read_text()
    for line in ("generations = 2\n", "stall_generations = 10\n", "tolerance = 1e-3\n"):  # plain NSGA-II's keys
        text = text.replace(line, "")
    path.write_text(text + "\n[surrogate]\nenabled = true\nbudget = 14\ninfill = 4\ncandidates = 12\n"
                    "screening_generations = 2\ntrend = \"linear\"\ntrend_line_step = 10\n")
    study = load_study(path)
    result = run_study(study, out=tmp_path / "run", log=lambda message: None)
    assert result.counter.surrogate_predictions > 0
    records = Archive(tmp_path / "run" / "archive.sqlite", signature=study.signature(),
                      study_name=study.name).records("optimisation")
    X = np.array([r.design for r in records[:4]])
    np.testing.assert_allclose(np.array([r.objectives for r in records[:4]]), make_evaluator(study)(X)[0],
                               rtol=1e-12)


def test_a_controlled_mission_aggregates_each_conditions_controlled_car(tmp_path):
    """An LQR over two conditions (two speeds: two gains): the study's objectives are the mission's rules over
    wb.evaluate with that LQR at each condition (1e-12: the same roads and gains)."""
    path = shrunk_study("active.toml", tmp_path, SMALL)
    path.write_text(path.read_text() + '\n[[condition]]\nname = "town"\nweight = 0.5\nclass = "D"\nspeed = 12.0\n'
                    '\n[[condition]]\nname = "country"\nweight = 0.5\nclass = "C"\nspeed = 20.0\n')
    study = load_study(path)
    x = study.reference_vector
    F = make_evaluator(study)(x[None])[0][0]
    ev = wb.evaluate(wb.Design.from_array(x[:6]), vehicle=study.vehicle, conditions=study.mission,
                     fidelity=wb.TimeFidelity(realizations=2, seed=1), controller=wb.LQR())
    np.testing.assert_allclose(F, ev.objectives()[0], rtol=1e-12)
