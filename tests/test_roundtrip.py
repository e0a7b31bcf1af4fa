"""Every design the workbench prints is accepted back as printed (``workbench evaluate --point``) and gives
the objectives printed beside it: the front of a study that searches a vehicle field (damper_ratio), its
designs of interest and x_R, and a refined point (time and frequency domains)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from workbench.cli import main

ROOT = Path(__file__).resolve().parents[1]
#: studies/nonlinear.toml made small (10 s road, 8 designs over 2 generations, 1 realization a design;
#: its designs of interest keep their 50 realizations): the six variables and the damper ratio.
SHRINK = (("duration = 50.0             # s", "duration = 10.0"), ("population = 40", "population = 8"),
          ("generations = 40", "generations = 2"), ("realizations = 4            # per design, common random numbers", "realizations = 1"))
#: The study's [vehicle] and [road] as evaluate's options (the front's objectives are on them).
VEHICLE = ("b_r=0.5,damper_ratio=3.0,bump_gap=0.06,bump_stiffness=1e5,bump_stiffness_cubic=5e7,rebound_gap=0.04,"
           "rebound_stiffness=2e5,tyre_contact=unilateral")
ROAD = ["--road-class", "D", "--speed", "12", "--duration", "10", "--stroke", "signed", "--load-factor", "signed"]
# 1e-12: the same engine on the same inputs (the CLI and the study reach one evaluate); only the JSON's
# decimal round trip of the design, exact for doubles, lies between them
RTOL = 1e-12


@pytest.fixture(scope="module")
def summary(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("roundtrip")
    text = (ROOT / "studies" / "nonlinear.toml").read_text()
    for old, new in SHRINK:
        assert old in text, old
        text = text.replace(old, new)
    study = folder / "nonlinear.toml"
    study.write_text(text.replace('output = "out/nonlinear"', f'output = "{folder / "out"}"'))
    proc = subprocess.run([sys.executable, "-m", "workbench", "optimize", str(study), "--json", "--no-progress",
                           "--no-figures"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def evaluate_point(design: dict, capsys, *options: str) -> dict:
    assert main(["evaluate", "--point", json.dumps(design), "--vehicle", VEHICLE, *ROAD, *options, "--json",
                 "--no-progress"]) == 0
    return json.loads(capsys.readouterr().out)["objectives"]


def means(objectives: dict) -> list[float]:
    return [objectives[k]["mean"] for k in ("F1", "F2", "F3")]


@pytest.mark.slow
def test_every_printed_design_evaluates_to_its_printed_objectives(summary, capsys):
    search = ["--realizations", "1", "--seed", str(summary["fidelity"]["seed"])]
    doi = ["--realizations", str(summary["designs_of_interest_settings"]["realizations"]),
           "--seed", str(summary["designs_of_interest_settings"]["seed"])]
    assert "damper_ratio" in summary["front"][0]["design"]  # a vehicle field among the printed design's values
    for point in summary["front"]:  # at the search's fidelity
        assert_allclose(means(evaluate_point(point["design"], capsys, *search)), list(point["objectives"].values()),
                        rtol=RTOL)
    for name, entry in [("x_R", summary["reference"]), *summary["designs_of_interest"].items()]:
        assert_allclose(means(evaluate_point(entry["design"], capsys, *doi)), list(entry["objectives"].values()),
                        rtol=RTOL, err_msg=name)


def test_a_point_is_refused_by_name(capsys):
    for text, named in (('{"k_seat": 12000, "k_sat": 1}', "k_sat"), ('{"k_seat": true}', "k_seat"),
                        ("[1, 2]", "--point"), ("{not json", "--point")):
        assert main(["evaluate", "--point", text, "--method", "frequency"]) == 2
        assert named in capsys.readouterr().err
    # applied last: over --design and --vehicle (the study's car with its searched field as printed)
    assert main(["evaluate", "--point", "k_seat=12000,damper_ratio=2", "--design", "k_seat=10000,c_seat=100",
                 "--vehicle", "damper_ratio=3,b_r=0.45", "--method", "frequency", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["design"]["k_seat"] == 12000 and out["design"]["c_seat"] == 100
    assert out["vehicle"]["changed"] == {"b_r": 0.45, "damper_ratio": 2.0}


@pytest.mark.slow
def test_a_refined_design_evaluates_to_its_printed_objectives(paper_run, tmp_path, capsys):
    # workbench refine prints each refined design and its objectives: in the time domain at the study's
    # designs-of-interest realizations and seed, and in the frequency domain; --point takes it back as printed.
    import shutil
    folder = tmp_path / "paper"
    shutil.copytree(paper_run[0], folder)
    assert main(["refine", str(folder), "--points", "1", "--json"]) == 0
    point = json.loads(capsys.readouterr().out)["points"][0]
    doi = paper_run[1]["designs_of_interest_settings"]
    assert main(["evaluate", "--point", json.dumps(point["refined_design"]), "--realizations", str(doi["realizations"]),
                 "--seed", str(doi["seed"]), "--json"]) == 0
    time = json.loads(capsys.readouterr().out)["objectives"]
    assert_allclose(means(time), list(point["time_objectives"]["refined"].values()), rtol=RTOL)
    assert main(["evaluate", "--point", json.dumps(point["refined_design"]), "--method", "frequency", "--json"]) == 0
    freq = json.loads(capsys.readouterr().out)["objectives"]
    # 1e-10: refine's frequency objectives are CasADi's evaluation of the symbolic model, evaluate's numpy's
    # line sums: two evaluations of one estimate, which agree to rounding (4e-14 here)
    assert_allclose(means(freq), [point["frequency_objectives"]["refined"][k] for k in ("F1", "F2", "F3")], rtol=1e-10)
