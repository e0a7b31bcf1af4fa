"""The cost-aware switch (surrogate.enabled = 'auto', --surrogate): its prediction model, its choices,
the override of a study file, and a resume that keeps the archived choice."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from workbench.archive import Archive, ArchiveError
from workbench.errors import InputError
from workbench.schema import StudyError
from workbench.study import load_study
from workbench.switch import FirstRound, decision, predict

ROOT = Path(__file__).resolve().parents[1]


def _round(s: float) -> FirstRound:
    return FirstRound(seconds_per_design=s, initial=40, gp_fit=0.3, conditioning=0.005, screening=0.06,
                      trend_per_design=4e-4, trended=440)


def test_the_prediction_is_the_stated_model():
    """T_screened and T_plain by hand from the docstring's formula, for the nonlinear-surrogate settings
    (budget 220, infill 20, refit_growth 0.5: re-estimates at 40, 60, 100, 160 designs)."""
    study = load_study(ROOT / "studies" / "nonlinear.toml", surrogate="auto")
    study = dataclasses.replace(study, surrogate={**study.surrogate, "budget": 220, "infill": 20, "refit_growth": 0.5})
    m = _round(5e-3)
    sizes = [40 + 20 * r for r in range(9)]  # ceil((220 - 40) / 20) = 9 rounds
    refit = {40, 60, 100, 160}
    overhead = sum((0.3 * math.sqrt(n / 40) if n in refit else 0.005 * n / 40) + 0.06 * math.sqrt(n / 40)
                   + 4e-4 * (440 - 40 + 20) for n in sizes)
    common = 1.5e-3 * (5 + 40) * 50  # the nonlinear engine's 1.5 ms per design-realization, 50 realizations, 1 road
    t = predict(study, m, "nonlinear")
    # 1e-12: the same sums in another order
    assert t["screened"] == pytest.approx(5e-3 * 220 + overhead + common, rel=1e-12)
    first = 0.3 + 0.005 + 0.06 + 4e-4 * 440  # the round the measurement spent, paid before plain starts
    assert t["plain"] == pytest.approx(5e-3 * 40 * 40 + first + common, rel=1e-12)


def test_cheap_evaluations_choose_plain_and_expensive_ones_screening():
    """The paper study's measured 1.3 ms per design chooses plain; a mission's 62 ms (6 conditions × 8
    realizations, measured) chooses screening, with the same first-round overhead."""
    paper = load_study(ROOT / "studies" / "paper.toml", surrogate="auto")
    assert decision(paper, _round(1.3e-3), "compiled")["choice"] == "plain"
    mission = load_study(ROOT / "studies" / "mission.toml", surrogate="auto")
    d = decision(mission, _round(62e-3), "nonlinear")
    assert d["choice"] == "screened" and d["predicted_wall_s"]["screened"] < d["predicted_wall_s"]["plain"]
    assert set(d) >= {"measured", "predicted_wall_s", "model", "budget", "plain_designs"}


def test_the_override_drops_the_keys_of_the_other_algorithm(tmp_path):
    on = load_study(ROOT / "studies" / "paper.toml", surrogate="on")
    assert on.surrogate_mode == "on" and "generations" not in on.optimizer and on.surrogate["budget"] == 180
    auto_file = tmp_path / "auto.toml"  # a file for either algorithm: enabled = 'auto' takes both keys
    auto_file.write_text((ROOT / "studies" / "paper.toml").read_text() + '\n[surrogate]\nenabled = "auto"\nbudget = 40\n')
    off = load_study(auto_file, surrogate="off")
    assert off.surrogate_mode == "off" and set(off.surrogate) == {"enabled"} and off.optimizer["generations"] == 30
    with pytest.raises(StudyError, match="optimizer.generations"):  # plain NSGA-II needs its generations
        load_study(ROOT / "studies" / "nonlinear-surrogate.toml", surrogate="off")
    auto = load_study(ROOT / "studies" / "paper.toml", surrogate="auto")
    assert auto.surrogate_mode == "auto" and auto.optimizer["generations"] == 30 and auto.surrogate["budget"] == 180
    with pytest.raises(InputError, match="--surrogate"):
        load_study(ROOT / "studies" / "paper.toml", surrogate="maybe")
    with pytest.raises(StudyError, match="generations"):  # auto compares with plain: it needs its generations
        load_study(ROOT / "studies" / "paper-surrogate.toml", surrogate="auto")


def test_a_bad_enabled_value_is_refused(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[study]\nname = "s"\n[fidelity]\nmethod = "time"\n[optimizer]\npopulation = 8\n'
                    'generations = 2\n[surrogate]\nenabled = "sometimes"\n')
    with pytest.raises(StudyError, match="surrogate.enabled.*'auto'"):
        load_study(path)


def test_the_archive_keeps_one_decision(tmp_path):
    with Archive(tmp_path / "a.sqlite", signature="x", study_name="s") as archive:
        archive.set_meta("surrogate_decision", '{"choice": "plain"}')
        archive.set_meta("surrogate_decision", '{"choice": "plain"}')  # the same value again: fine
        with pytest.raises(ArchiveError):
            archive.set_meta("surrogate_decision", '{"choice": "screened"}')
        assert json.loads(archive.meta("surrogate_decision")) == {"choice": "plain"}


def _optimize(*args: str) -> dict:
    proc = subprocess.run([sys.executable, "-m", "workbench", "optimize", *args, "--json", "--no-progress",
                           "--no-figures"], capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return {"summary": json.loads(proc.stdout), "stderr": proc.stderr}


@pytest.mark.slow
def test_auto_on_the_paper_study_runs_plain_and_a_resume_keeps_the_choice(tmp_path, paper_run):
    """On the paper's linear car a design costs about a millisecond: auto chooses plain NSGA-II, prints
    both predictions and gives exactly the plain study's front; run again, it reads its choice back."""
    first = _optimize(str(ROOT / "studies" / "paper.toml"), "--surrogate", "auto", "--out", str(tmp_path / "a"))
    d = first["summary"]["surrogate"]["decision"]
    assert d["choice"] == "plain" and d["predicted_wall_s"]["plain"] < d["predicted_wall_s"]["screened"]
    assert "predicted" in first["stderr"] and "plain" in first["stderr"]
    _, plain = paper_run
    assert first["summary"]["front"] == plain["front"]  # the same seed: the same front, design by design
    assert first["summary"]["hypervolume"]["verified"] == plain["hypervolume"]["verified"]
    again = _optimize(str(ROOT / "studies" / "paper.toml"), "--surrogate", "auto", "--out", str(tmp_path / "a"))
    d2 = again["summary"]["surrogate"]["decision"]
    assert d2["from_archive"] is True and d2["choice"] == "plain" and d2["measured"] == d["measured"]
    assert again["summary"]["front"] == plain["front"]
