"""Reliability, fourth campaign (issue 40, items 6, 8 and 10; docs/reliability.md): a car on its stops at
rest, implausible vehicles, and payload refusals that say where the payload was given."""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.conditions import Condition
from workbench.errors import InputError, PlausibilityWarning
from workbench.evaluation import evaluate
from workbench.model import laden_statics, warn_implausible
from workbench.road import Road
from workbench.statics import SAG_RANGE, Payload, rest_notes
from workbench.study import load_study
from workbench.vehicle import PLAUSIBLE, Design, Vehicle

ROOT = Path(__file__).resolve().parents[1]
PAPER = (ROOT / "studies" / "paper.toml").read_text()
#: Issue 40's item 6: the paper study's car with a 20 mm bump gap and a 900 kg payload behind the CG.
STOPS = {"bump_gap": 0.02, "bump_stiffness": 1e5}
LIFTING = "payload = [{mass = 2500, x = 1.5, y = 0.9}]"  # lifts the RR wheel of x_R (-141 N on the mission car)


def cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


# 8. Implausible vehicles --------------------------------------------------------------------------

def test_the_paper_car_and_its_study_box_are_plausible():
    assert Vehicle().plausibility() == []
    assert rest_notes(laden_statics(Design.reference(), Vehicle()), ["x_R"]) == []


@pytest.mark.parametrize("field, low, high", [("wheelbase", 1.8, 3.8), ("track", 1.1, 2.0),
                                              ("total_mass", 500.0, 3500.0)])
def test_each_figure_is_flagged_exactly_outside_its_stated_range(field, low, high):
    """The figure at its bound passes, 1 % beyond it is flagged, naming the figure and the range."""
    assert PLAUSIBLE[field][:2] == (low, high)
    make = {"wheelbase": lambda L: Vehicle.from_overall(wheelbase=L),
            "track": lambda T: Vehicle(b_l=T * 2 / 3, b_r=T / 3),
            "total_mass": lambda m: Vehicle.from_overall(total_mass=m)}[field]
    for value, flagged in ((low, False), (high, False), (0.99 * low, True), (1.01 * high, True)):
        notes = [n for n in make(value).plausibility() if n.startswith(f"vehicle {field} =")]
        assert bool(notes) == flagged, (field, value, notes)
        if flagged:
            assert f"outside {low:g} to {high:g}" in notes[0]


def test_the_issues_implausible_vehicles_are_each_flagged():
    cases = {"wheelbase": Vehicle.from_overall(wheelbase=0.1), "wheelbase = 100": Vehicle.from_overall(wheelbase=100),
             "l_s = 5": Vehicle(l_s=5.0), "track": Vehicle(b_r=10.0), "total_mass": Vehicle.from_overall(total_mass=1e5)}
    for what, vehicle in cases.items():
        assert any(what in n for n in vehicle.plausibility()), (what, vehicle.plausibility())


def test_a_seat_that_tips_the_car_is_refused_at_the_lever_rule_limit():
    """The rear axle carries m_b l_f + m_s (l_f − l_s) over the wheelbase (moments about the front axle):
    zero at l_s = l_f (1 + m_b / m_s) = 15.867 m for the paper's car. Just inside, the car stands (flagged);
    just beyond, it would tip (refused, naming the geometry)."""
    limit = 1.2 * (1 + 1100.0 / 90.0)
    assert any("outside the wheelbase" in n for n in Vehicle(l_s=0.999 * limit).plausibility())
    with pytest.raises(InputError, match="vehicle geometry.*rear axle loaded"):
        Vehicle(l_s=1.001 * limit)
    with pytest.raises(InputError, match="vehicle geometry.*car would tip"):
        Vehicle.from_overall(wheelbase=1e-3)  # the issue's: the seat 0.3 m ahead of a 1 mm wheelbase


def test_modal_refuses_the_tipping_car_and_lists_warnings_in_every_json(capsys):
    code, _, err = cli(capsys, "modal", "--vehicle", "wheelbase=1e-3")
    assert code == 2 and "vehicle geometry" in err and "invalid value encountered" not in err
    for args in (("modal",), ("road",), ("evaluate", "--method", "frequency")):
        code, out, _ = cli(capsys, *args, "--json")
        assert code == 0 and "warnings" in json.loads(out), args  # an empty list when there is none
    code, out, _ = cli(capsys, "modal", "--vehicle", "b_r=10", "--json")
    assert any(w.startswith("vehicle track = 11 m is outside 1.1 to 2 m") for w in json.loads(out)["warnings"])


def test_the_static_sag_is_the_lever_rule_load_over_the_spring_and_is_flagged_beyond_its_range(capsys):
    """Unladen, the sag is Eqs. 30-33's corner load over the corner spring: W l_r/L b_l/(b_l + b_r) / k_front at
    FR (to 1e-12: a division). The issue's 2900 kg payload sags the front right spring beyond 400 mm."""
    s = laden_statics(Design.reference(), Vehicle())
    W = 1100.0 * 9.807
    fr = W * 1.4 / 2.6 * 1.0 / 1.5 / 15000.0
    np.testing.assert_allclose(s.static_sag[0, 0], fr, rtol=1e-12, atol=0)
    code, out, _ = cli(capsys, "modal", "--payload", "2900@0,0", "--json")
    static = json.loads(out)["static"]
    np.testing.assert_allclose(static["static_sag"][0], fr + static["deflection_change"][0], rtol=1e-12, atol=0)
    assert static["static_sag"][0] > SAG_RANGE[1]
    assert any("static sag is FR 917 mm" in w for w in json.loads(out)["warnings"])
    assert any("total_mass = 4230 kg" in w for w in json.loads(out)["warnings"])


# 6. A car on its stops at rest --------------------------------------------------------------------

def test_a_design_resting_on_its_bump_stop_is_named_with_each_corners_preload():
    """The stop is linear here, so its preload is k_b × (laden compression − gap) at each corner in contact
    (to 1e-9 relative: the Newton residual is 1e-12 of the payload's weight)."""
    vehicle = Vehicle(**STOPS).with_payload(Payload(900.0, -1.0, 0.0))
    s = laden_statics(Design.reference(), vehicle)
    on = s.deflection_change[0] > 0.02
    assert on.tolist() == [True, False, True, True]
    np.testing.assert_allclose(s.stop_preload[0][on], 1e5 * (s.deflection_change[0][on] - 0.02), rtol=1e-9)
    with pytest.warns(PlausibilityWarning) as record:
        notes = warn_implausible(Design.reference(), vehicle, ["x_R"], sag=False)
    assert len(record) == len(notes) == 1
    assert notes[0].startswith(f"x_R rests on its bump stop at FR (preload {s.stop_preload[0, 0]:.4g} N), RL")


def test_the_stopped_car_study_warns_contains_x_R_in_its_box_and_reports_the_car(capsys, tmp_path):
    """The issue's study, shrunk: the box held x_R's linear part only (nadir F1 0.828 against x_R's 0.92);
    now it is built from the equivalent-linear car and holds x_R as the study evaluates it."""
    text = PAPER.replace('b_r = 0.5 ', 'b_r = 0.5\nbump_gap = 0.02\nbump_stiffness = 1e5\n'
                         'payload = [{mass = 900, x = -1.0, y = 0.0}]\n#', 1)
    text = text.replace("population = 20", "population = 8").replace("generations = 30", "generations = 2")
    text = text.replace("realizations = 50", "realizations = 4")
    path = tmp_path / "stops.toml"
    path.write_text(text)
    code, out, err = cli(capsys, "optimize", str(path), "--out", str(tmp_path / "o"), "--json", "--no-progress",
                         "--no-figures")
    assert code == 0, err
    summary = json.loads(out)
    nadir, reference = np.array(summary["hypervolume"]["nadir"]), summary["reference"]
    assert np.all(np.array(list(reference["front_fidelity_objectives"].values())) < nadir)
    assert np.all(np.array(list(reference["objectives"].values())) < nadir)
    assert any(w.startswith("x_R rests on its bump stop at FR") for w in summary["warnings"])
    assert any(w.startswith("x_TP rests on its bump stop") for w in summary["warnings"])
    report = (tmp_path / "o" / "report.md").read_text()
    assert "payload 900 kg at (-1, 0) m" in report and "bump_gap=0.02" in report and "## Warnings" in report


# 10. A payload's refusal says where it was given -----------------------------------------------------

def test_a_lifting_payload_names_its_file_and_condition(capsys, tmp_path):
    conditions = tmp_path / "cond.toml"
    conditions.write_text('[[condition]]\nname = "laden"\nweight = 1\nclass = "C"\nspeed = 20.0\n' + LIFTING + "\n")
    code, _, err = cli(capsys, "evaluate", "--conditions", str(conditions))
    assert code == 2 and f"{conditions}: condition 'laden'.payload" in err and "RR corner of design" in err
    study = tmp_path / "vp.toml"
    study.write_text(PAPER.replace('b_r = 0.5 ', 'b_r = 0.5\n' + LIFTING + '\n#', 1))
    code, _, err = cli(capsys, "optimize", str(study), "--out", str(tmp_path / "o"))
    assert code == 2 and f"{study}: vehicle.payload" in err and "--payload" not in err
    mission = (ROOT / "studies" / "mission.toml").read_text().replace(
        'name = "town, driver"', 'name = "town, driver"\n' + LIFTING, 1)
    (tmp_path / "m.toml").write_text(mission)
    with pytest.raises(InputError, match=r"m.toml: condition 'town, driver'.payload = .*-141.4 N at the RR"):
        load_study(tmp_path / "m.toml")


def test_evaluate_names_the_condition_whose_payload_lifts_a_wheel():
    laden = Condition("laden", 1.0, Road(duration=5.0), (Payload(2500.0, 1.5, 0.9),))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError, match=r"^condition 'laden'.payload = '2500 kg at \(1.5, 0.9\) m: a static"):
            evaluate(Design.reference(), conditions=[laden], method="frequency")


# Issue 41, item 6: the designs of interest's engineering flags ------------------------------------------

def test_the_report_shows_each_design_of_interests_sag_and_bounds(paper_run):
    """x_R's front-right sag is Eqs. 30-33's corner load over its spring (W l_r/L · b_l/(b_l + b_r) / k_front,
    to 1e-12: a division); a variable is on a bound exactly where it equals the study's bound (the search
    clips onto the box)."""
    folder, summary = paper_run
    ref = summary["reference"]
    fr = 1100.0 * 9.807 * 1.4 / 2.6 * 1.0 / 1.5 / ref["design"]["k_front"]
    np.testing.assert_allclose(ref["static_sag_mm"]["FR"], 1e3 * fr, rtol=1e-12, atol=0)
    bounds = load_study(ROOT / "studies" / "paper.toml").space.bounds_dict()
    for name, doi in summary["designs_of_interest"].items():
        expected = {k: "lower" if v == bounds[k][0] else "upper" for k, v in doi["design"].items()
                    if v in bounds[k]}
        assert doi["at_bounds"] == expected, name
    assert len(summary["designs_of_interest"]["x_T1"]["at_bounds"]) == 4  # the issue's "4 of 6 bounds"
    report = (folder / "report.md").read_text()
    assert "7500.0 (lower bound)" in report and "| x_R | 258 | 129 | 98 | 195 |" in report


def test_a_design_on_its_stop_at_several_conditions_is_one_warning_naming_them():
    """The mission's laden conditions put x_R's rear right corner on its bump stop alike (the same payload):
    one line naming the three, not three lines (notebook 06 showed three pink boxes)."""
    from workbench.interest import warn_at_rest
    study = load_study(ROOT / "studies" / "mission.toml")
    with pytest.warns(PlausibilityWarning) as record:
        notes = warn_at_rest(study, ["x_R"], study.reference_vector, sag=True)
    assert len(notes) == len(record) == 1
    assert notes[0].startswith("x_R at conditions 'town, full load', 'country road, full load', 'motorway, full load' "
                               "rests on its bump stop at RR (preload 160.2 N)")
