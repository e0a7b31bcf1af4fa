"""Operating conditions and missions (workbench/conditions.py): equivalence with single-condition
runs, the aggregation rules against their definitions, study files and the mission study."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from studyfiles import run_killed_and_resumed, shrunk_study
from workbench.comfort import vibration_dose_value
from workbench.conditions import Condition, Mission, aggregate, aggregate_variance
from workbench.errors import InputError
from workbench.evaluation import evaluate
from workbench.frequency import frequency_evaluate
from workbench.road import Road
from workbench.statics import Payload
from workbench.schema import StudyError
from workbench.settings import TimeFidelity
from workbench.study import load_study, study_from_mapping
from workbench.vehicle import Design, Vehicle

ROOT = Path(__file__).resolve().parents[1]
GRID = {"f_min": 0.2, "df": 0.1, "duration": 10.0}  # a 10 s period: short records, still periodic
CONDITIONS = """
# the paper's road grid (f_min 0.22 Hz, df 0.02 Hz, 50 s), as the CLI's single evaluate uses
[[condition]]
name = "town, driver"
weight = 3
class = "D"
speed = 12.0

[[condition]]
name = "town, laden"
weight = 1
class = "D"
speed = 12.0
payload = [{mass = 300, x = -0.6, y = 0.0}]

[[condition]]
name = "motorway"
weight = 2
class = "B"
speed = 33.0
"""


def _cli(*args: str) -> dict:
    proc = subprocess.run([sys.executable, "-m", "workbench", *args, "--json"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def conditions_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("conditions") / "conditions.toml"
    path.write_text(CONDITIONS)
    return path


@pytest.mark.slow
def test_each_condition_equals_its_single_condition_evaluation(conditions_file):
    """The issue's equivalence, through the CLI: each condition as a plain evaluate with its speed,
    road, payload and seed (1e-12: the same engine on the same inputs, so the same bits)."""
    design = "k_seat=11000,c_front=3100"
    mission = _cli("evaluate", "--conditions", str(conditions_file), "--design", design, "--realizations", "2",
                   "--seed", "4")
    seeds = [c["seed"] for c in mission["conditions"]]
    assert seeds == [4, 4, 5]  # one road, one seed: common random numbers for the payloads
    singles = [
        _cli("evaluate", "--road-class", "D", "--speed", "12", "--design", design, "--realizations", "2", "--seed", "4"),
        _cli("evaluate", "--road-class", "D", "--speed", "12", "--design", design, "--realizations", "2", "--seed", "4",
             "--payload", "300@-0.6,0"),
        _cli("evaluate", "--road-class", "B", "--speed", "33", "--design", design, "--realizations", "2", "--seed", "5"),
    ]
    F = np.array([[c["objectives"][n]["mean"] for n in ("F1", "F2", "F3")] for c in mission["conditions"]])
    for k, single in enumerate(singles):
        assert mission["conditions"][k]["road"] == single["road"]
        np.testing.assert_allclose(F[k], [single["objectives"][n]["mean"] for n in ("F1", "F2", "F3")], rtol=1e-12)
    # The aggregates: F1, F2 energy, F3 worst, with the normalised weights (3, 1, 2) / 6.
    w = np.array([3.0, 1.0, 2.0]) / 6.0
    assert [c["normalised_weight"] for c in mission["conditions"]] == pytest.approx(w.tolist(), rel=1e-15)
    agg = mission["objectives"]
    assert agg["F1"]["mean"] == pytest.approx(np.sqrt(w @ F[:, 0] ** 2), rel=1e-12)
    assert agg["F2"]["mean"] == pytest.approx(np.sqrt(w @ F[:, 1] ** 2), rel=1e-12)
    assert agg["F3"]["mean"] == pytest.approx(F[:, 2].max(), rel=1e-12)


def test_the_frequency_domain_takes_conditions():
    road = Road(road_class="D", speed=12.0)
    laden = Vehicle().with_payload(Payload(300, -0.6, 0))
    mission = Mission((Condition("a", 1.0, road), Condition("b", 3.0, road, (Payload(300, -0.6, 0),))),
                      {"F3": "weighted"})
    fe = evaluate([Design(), Design(k_rear=12000)], conditions=mission, method="frequency")
    a, b = frequency_evaluate([Design(), Design(k_rear=12000)], road=road).objectives(), \
        frequency_evaluate([Design(), Design(k_rear=12000)], road=road, vehicle=laden).objectives()
    np.testing.assert_allclose(fe.per_condition(), np.stack([a, b], axis=1), rtol=1e-12)
    np.testing.assert_allclose(fe.objectives()[:, 2], 0.25 * a[:, 2] + 0.75 * b[:, 2], rtol=1e-12)


def test_the_energy_rule_is_the_rms_of_the_concatenated_records():
    """sqrt(Σ wᵢ rmsᵢ²) with wᵢ = Tᵢ / ΣT is exactly the RMS of the records one after the other."""
    rng = np.random.default_rng(3)
    records = [rng.normal(0, s, n) for s, n in ((0.3, 400), (0.7, 1000), (0.5, 600))]
    rms = np.array([np.sqrt(np.mean(r**2)) for r in records])
    w = np.array([r.size for r in records], dtype=float) / sum(r.size for r in records)
    assert aggregate(rms, w, "energy") == pytest.approx(np.sqrt(np.mean(np.concatenate(records) ** 2)), rel=1e-12)


def test_the_vdv_rule_is_the_dose_of_the_records_in_sequence():
    """VDV⁴ adds over consecutive records (ISO 2631-1 6.3.2): the rule gives the dose of the records
    in sequence, scaled to the usage-weighted duration T = Σ wᵢ Tᵢ by (T / ΣTᵢ)^¼."""
    rng = np.random.default_rng(5)
    dt = 0.01
    records = [rng.normal(0, s, n) * (1 + (rng.random(n) > 0.99) * 5) for s, n in ((0.3, 401), (0.7, 1001))]
    records[1][0] = records[0][-1]  # consecutive records share their boundary sample (the trapezoid rule's)
    vdv = np.array([vibration_dose_value(r[None, :], dt)[0] for r in records])
    T = np.array([(r.size - 1) * dt for r in records])
    joint = vibration_dose_value(np.concatenate([records[0], records[1][1:]])[None, :], dt)[0]
    w = T / T.sum()
    expected = joint * ((w @ T) / T.sum()) ** 0.25
    assert aggregate(vdv, w, "energy", fourth_power=True, durations=T) == pytest.approx(expected, rel=1e-12)
    # equal records: (Σ wᵢ VDVᵢ⁴)^¼, the formula
    assert aggregate(vdv, np.array([0.3, 0.7]), "energy", fourth_power=True, durations=np.array([5.0, 5.0])) == \
        pytest.approx((0.3 * vdv[0] ** 4 + 0.7 * vdv[1] ** 4) ** 0.25, rel=1e-14)


def test_the_aggregate_variance_propagates_to_first_order():
    """Against a Monte-Carlo of independent per-condition estimates (4 % : 20 000 samples of a
    variance estimate have a relative standard error of about 1 %, and the first-order error of the
    square root at these spreads is below 1 %)."""
    rng = np.random.default_rng(1)
    F, s2, w = np.array([0.5, 0.8, 0.6]), np.array([0.02, 0.05, 0.01]) ** 2, np.array([0.2, 0.3, 0.5])
    samples = F + rng.normal(size=(20000, 3)) * np.sqrt(s2)
    for rule in ("energy", "weighted"):
        predicted = aggregate_variance(F, s2, w, rule)
        assert aggregate(samples, w, rule).var() == pytest.approx(predicted, rel=0.04)
    assert aggregate_variance(F, s2, w, "worst") == s2[1]


@pytest.mark.parametrize("change, key", [
    ({"weight": 0}, "weight"), ({"weight": -1}, "weight"), ({"name": ""}, "name"), ({"speed": 0}, "speed"),
    ({"colour": "red"}, "colour"), ({"payload": [{"mass": 300, "z": 1}]}, "payload"),
    ({"payload": [{"mass": 9000}]}, "payload"), ({"class": "Z"}, "class")])
def test_bad_conditions_are_refused_naming_the_key(change, key):
    raw = {"study": {"name": "s"}, "fidelity": {"method": "time"}, "optimizer": {"population": 4, "generations": 1},
           "condition": [{"name": "a", "weight": 1.0, **change}]}
    with pytest.raises(StudyError) as err:
        study_from_mapping(raw)
    assert key in str(err.value)


def test_condition_rules_are_checked():
    base = {"study": {"name": "s"}, "fidelity": {"method": "time"}, "optimizer": {"population": 4, "generations": 1}}
    with pytest.raises(StudyError, match="over_conditions"):  # nothing to aggregate without conditions
        study_from_mapping({**base, "objectives": {"over_conditions": {"F1": "energy"}}})
    with pytest.raises(StudyError, match="energy"):
        study_from_mapping({**base, "condition": [{"name": "a", "weight": 1}],
                            "objectives": {"over_conditions": {"F1": "mean"}}})
    with pytest.raises(StudyError, match="one condition only"):
        study_from_mapping({**base, "condition": [{"name": "a", "weight": 1}, {"name": "a", "weight": 2}]})
    with pytest.raises(InputError):
        Mission((Condition("a", 1.0),), {"F4": "worst"})
    study = study_from_mapping({**base, "vehicle": {"payload": [{"mass": 80, "x": 0.3}]},
                                "condition": [{"name": "a", "weight": 2}, {"name": "b", "weight": 6, "class": "B"}]})
    assert study.mission.weights.tolist() == [0.25, 0.75]
    assert study.vehicle.payload == (Payload(80.0, 0.3, 0.0),)
    assert study.mission.conditions[1].road.road_class == "B" and study.mission.conditions[0].road.road_class == "C"


def test_a_study_without_conditions_keeps_its_archive_keys(golden_signatures):
    """The archive of a study without conditions is found by the same signature and fidelity key as
    before conditions existed (recorded in tests/data/golden.json)."""
    for name, expected in golden_signatures.items():
        study = load_study(ROOT / "studies" / f"{name}.toml")
        assert study.mission is None
        assert study.signature() == expected["signature"]
        assert json.dumps(study.fidelity_key(), sort_keys=True) == expected["fidelity_key"]


@pytest.fixture(scope="module")
def golden_signatures() -> dict:
    return json.loads((ROOT / "tests" / "data" / "golden.json").read_text())["signatures"]


@pytest.fixture(scope="module")
def small_mission(tmp_path_factory):
    """studies/mission.toml shrunk (8 × 3, 10 s records, 4 realizations for the designs of interest),
    run through the CLI: (folder, summary)."""
    folder = tmp_path_factory.mktemp("mission")
    text = (ROOT / "studies" / "mission.toml").read_text()
    for old, new in (("population = 40", "population = 8"), ("generations = 30", "generations = 3"),
                     ("df = 0.02", "df = 0.1"), ("f_min = 0.22", "f_min = 0.2"), ("duration = 50.0", "duration = 10.0"),
                     ("realizations = 10 ", "realizations = 4 "), ("realizations = 8 ", "realizations = 2 ")):
        assert old in text
        text = text.replace(old, new)
    study = folder / "mission.toml"
    study.write_text(text)
    out = folder / "out"
    return study, out, _cli("optimize", str(study), "--out", str(out), "--no-progress")


@pytest.mark.slow
def test_the_mission_study_keeps_every_condition(small_mission):
    study_path, out, summary = small_mission
    study = load_study(study_path)
    names = list(study.mission.names)
    assert len(names) == 6 and summary["conditions"]["over_conditions"] == {"F1": "energy", "F2": "energy",
                                                                             "F3": "worst"}
    w = study.mission.weights
    for point in summary["front"]:  # the front's aggregates are the rules applied to its conditions
        F = np.array([[c["objectives"][n] for n in ("F1", "F2", "F3")] for c in point["conditions"]])
        assert [c["name"] for c in point["conditions"]] == names
        np.testing.assert_allclose([point["objectives"][n] for n in ("F1", "F2", "F3")],
                                   [np.sqrt(w @ F[:, 0] ** 2), np.sqrt(w @ F[:, 1] ** 2), F[:, 2].max()], rtol=1e-12)
        worst = max(c["constraints"]["airborne_fraction"] for c in point["conditions"])
        assert point["constraints"]["airborne_fraction"] == worst
    header = (out / "front.csv").read_text().splitlines()[0]
    for n in names:
        assert f'"F3_mm@{n}"' in header and f'"airborne_fraction@{n}"' in header
    report = (out / "report.md").read_text()
    assert "## Operating conditions" in report and all(f"| {n} |" in report for n in names)
    # 8 × 3 designs, and x_R, at 2 realizations per condition; the designs of interest at 4
    assert summary["evaluations"]["optimisation_designs"] <= 24


@pytest.mark.slow
def test_the_mission_study_resumes_without_recomputing(small_mission):
    study_path, out, first = small_mission
    again = _cli("optimize", str(study_path), "--out", str(out), "--no-progress")
    assert again["evaluations"]["computed_this_run"]["time_realizations"] == 0
    assert again["front"] == first["front"]


def test_payloads_reach_modal_and_compare_from_the_cli():
    static = _cli("modal", "--payload", "300@-0.6,0", "--payload", "50@0.3,0.2")["static"]
    from workbench.model import laden_statics
    expected = laden_statics(Design(), Vehicle().with_payload(Payload(300, -0.6, 0), Payload(50, 0.3, 0.2)))
    assert static["corner_loads"] == expected.corner_loads[0].tolist() and static["mass"] == 1450.0
    rows = _cli("compare", "--payload", "300@-0.6,0", "--realizations", "2")["rows"]
    laden = frequency_evaluate(Design(), vehicle=Vehicle().with_payload(Payload(300, -0.6, 0))).objectives()[0]
    f1 = next(r for r in rows if r["name"] == "F1")
    assert f1["frequency"] == pytest.approx(laden[0], rel=1e-12)  # the same engine on the same inputs


@pytest.mark.parametrize("args, message", [
    (["--payload", "300@-0.6"], "MASS@X,Y"), (["--payload", "4000"], "at most 3000"),
    (["--conditions", "missing.toml"], "missing.toml"), (["--conditions", "studies/mission.toml", "--speed", "30"],
                                                          "no road options")])
def test_bad_payloads_and_conditions_on_the_cli_exit_2(args, message):
    proc = subprocess.run([sys.executable, "-m", "workbench", "evaluate", *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr


def test_refinement_refuses_a_mission_study(small_mission):
    proc = subprocess.run([sys.executable, "-m", "workbench", "refine", str(small_mission[1]), "--points", "1"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "operating conditions" in proc.stderr, proc.stderr


def test_a_mission_study_can_be_screened_by_gaussian_processes(tmp_path):
    """GP screening over conditions: the GPs model the aggregate objectives, the trend is the frequency
    domain aggregated by the same rules, and every simulated record keeps its conditions."""
    from workbench.optimize import run_study
    from workbench.studyeval import make_evaluator, study_frequency_objectives
    raw = {"study": {"name": "m"}, "road": {**GRID},
           "condition": [{"name": "a", "weight": 1.0, "class": "D", "speed": 12.0},
                         {"name": "b", "weight": 3.0, "class": "B", "speed": 30.0,
                          "payload": [{"mass": 200.0, "x": -0.5}]}],
           "fidelity": {"method": "time"}, "optimizer": {"population": 8},
           "designs_of_interest": {"realizations": 2},
           "surrogate": {"enabled": True, "budget": 12, "infill": 4, "candidates": 8, "screening_generations": 2,
                         "trend": "linear"}}
    study = study_from_mapping(raw)
    result = run_study(study, out=tmp_path / "out", progress=False, log=lambda m: None)
    searched = [r for r in result.archive_records if r.purpose == "optimisation"]
    assert len(searched) == 12 and all(len(r.rms["conditions"]) == 2 for r in searched)
    # the trend of one design is the rules applied to its two conditions' frequency-domain objectives
    x = searched[0].design[None, :]
    per = [frequency_evaluate(Design.from_array(x[0]), road=c.road, vehicle=c.vehicle(study.vehicle)).objectives()[0]
           for c in study.mission.conditions]
    w = study.mission.weights
    expected = [np.sqrt(w @ np.square([p[0] for p in per])), np.sqrt(w @ np.square([p[1] for p in per])),
                max(p[2] for p in per)]
    np.testing.assert_allclose(study_frequency_objectives(study, x)[0], expected, rtol=1e-12)


def shrunk_mission(name: str, folder: Path) -> Path:
    """studies/mission.toml or mission-surrogate.toml made small enough for a test: the same keys and
    conditions, 8 designs a generation, 5 s records, 2 realizations per condition."""
    path = shrunk_study(name, folder, (
        ("population = 40", "population = 8"), ("generations = 30", "generations = 4"), ("df = 0.02", "df = 0.2"),
        ("f_min = 0.22", "f_min = 0.2"), ("duration = 50.0", "duration = 5.0"), ("realizations = 8 ", "realizations = 2 "),
        ("realizations = 10 ", "realizations = 2 "), ("budget = 120", "budget = 16"), ("infill = 20 ", "infill = 4 "),
        ("candidates = 40", "candidates = 8"), ("screening_generations = 10", "screening_generations = 2")))
    text = path.read_text()
    assert "population = 8" in text and "duration = 5.0" in text and "realizations = 10" not in text
    return path


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mission.toml", "mission-surrogate.toml"])
def test_the_mission_studies_resume_after_sigkill_to_the_same_front(tmp_path, name, kill_after_generations):
    """SIGKILL two generations (iterations) in, then the same command: the same front and the same
    verified hypervolume as an uninterrupted run, through the CLI."""
    a, b = run_killed_and_resumed(shrunk_mission(name, tmp_path), tmp_path, kill_after_generations)
    assert a["front"] == b["front"] and len(a["front"][0]["conditions"]) == 6
    assert a["hypervolume"]["verified"] == b["hypervolume"]["verified"]
    assert b["evaluations"]["computed_this_run"]["from_archive"] > 0


def test_the_mission_aggregates_once_for_results_and_studies():
    # Mission.aggregate is the one reading of the rules: a MissionResult's objectives and variances are
    # its aggregate of the conditions' own, the VDV's fourth-power rule over the conditions' durations.
    road = Road(road_class="D", speed=12.0, duration=10.0)
    mission = Mission((Condition("a", 1.0, road), Condition("b", 3.0, dataclasses.replace(road, duration=20.0))),
                      {"F1": "energy", "F2": "worst", "F3": "weighted"})
    F = np.array([[[0.4, 0.1, 20.0], [0.6, 0.2, 30.0]]])  # (D = 1, C = 2, 3)
    V = np.full_like(F, 1e-4)
    A, var = mission.aggregate(F, V)
    w = np.array([0.25, 0.75])
    np.testing.assert_allclose(A[0], [np.sqrt(w @ F[0, :, 0] ** 2), F[0, :, 1].max(), w @ F[0, :, 2]], rtol=1e-15)
    assert var.shape == (1, 3) and mission.aggregate(F)[1] is None
    T = np.array([10.0, 20.0])
    vdv = mission.aggregate(F, vdv=True)[0][0, 0]
    np.testing.assert_allclose(vdv, ((F[0, :, 0] ** 4) @ (w * (w @ T) / T)) ** 0.25, rtol=1e-15)
    result = evaluate([Design()], conditions=mission, fidelity=TimeFidelity(realizations=2, seed=1))
    np.testing.assert_allclose(result.objectives(), mission.aggregate(result.per_condition())[0], rtol=0)
    np.testing.assert_allclose(result.objective_variances(),
                               mission.aggregate(result.per_condition(), result.per_condition_variances())[1], rtol=0)
