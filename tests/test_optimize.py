"""Design studies: determinism, resume after interruption, the paper study's acceptance, outputs."""

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import workbench.optimize as optimize
from studyfiles import small_study_text
from workbench.archive import ArchiveError
from workbench.optimize import run_study
from workbench.study import load_study
from workbench.settings import TimeFidelity

ROOT = Path(__file__).resolve().parents[1]

def small_text(method="frequency", generations=6) -> str:
    return small_study_text("small", method=method, generations=generations, stall_generations=30)


def small_study(tmp_path, method="frequency", generations=6, name="study.toml"):
    p = tmp_path / name
    p.write_text(small_text(method, generations))
    return load_study(p)


def test_same_seed_same_front(tmp_path):
    s = small_study(tmp_path)
    a = run_study(s, out=tmp_path / "a", progress=False)
    b = run_study(s, out=tmp_path / "b", progress=False)
    # Same seed, same platform, same process: the same arithmetic, so the same front bit for bit.
    assert np.array_equal(a.front_X, b.front_X) and np.array_equal(a.front_F, b.front_F)
    other = run_study(load_study_with_seed(tmp_path, 6), out=tmp_path / "c", progress=False)
    assert not np.array_equal(other.front_X, a.front_X)


def load_study_with_seed(tmp_path, seed):
    p = tmp_path / f"seed{seed}.toml"
    p.write_text(small_text("frequency", 6).replace("seed = 5", f"seed = {seed}"))
    return load_study(p)


def test_interrupted_study_resumes_to_the_same_front(tmp_path, monkeypatch):
    s = small_study(tmp_path, method="time", generations=6)
    full = run_study(s, out=tmp_path / "full", progress=False)

    real = optimize.make_evaluator
    calls = {"n": 0}

    def interrupting(study, **kw):
        inner = real(study, **kw)

        def run(X):
            calls["n"] += 1
            if calls["n"] == 4:  # reference, then generations 1-2, then Ctrl-C in generation 3
                raise KeyboardInterrupt
            return inner(X)
        return run

    monkeypatch.setattr(optimize, "make_evaluator", interrupting)
    with pytest.raises(KeyboardInterrupt):
        run_study(s, out=tmp_path / "resumed", progress=False)
    monkeypatch.setattr(optimize, "make_evaluator", real)
    db = sqlite3.connect(tmp_path / "resumed" / "archive.sqlite")
    partial = db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
    db.close()
    assert 0 < partial < 6 * 8
    resumed = run_study(s, out=tmp_path / "resumed", progress=False)
    assert resumed.counter.from_archive >= partial
    assert np.array_equal(resumed.front_X, full.front_X) and np.array_equal(resumed.front_F, full.front_F)
    db = sqlite3.connect(tmp_path / "resumed" / "archive.sqlite")
    n, unique = db.execute("SELECT COUNT(*), COUNT(DISTINCT fidelity_id || design_key) FROM evaluations").fetchone()
    assert n == unique  # nothing evaluated or stored twice
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


@pytest.mark.slow
def test_sigkill_mid_study_and_resume(tmp_path, kill_after_generations):
    study = tmp_path / "kill.toml"
    study.write_text(small_text("time", 10))
    cmd = [sys.executable, "-m", "workbench", "optimize", str(study), "--no-progress", "--no-figures"]
    ref = subprocess.run(cmd + ["--out", str(tmp_path / "ref"), "--json"], capture_output=True, text=True, timeout=600)
    assert ref.returncode == 0, ref.stderr
    proc = subprocess.Popen(cmd + ["--out", str(tmp_path / "killed")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    archive = tmp_path / "killed" / "archive.sqlite"
    kill_after_generations(proc, archive, 3, timeout=120)  # once a few generations are archived
    with sqlite3.connect(archive) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    again = subprocess.run(cmd + ["--out", str(tmp_path / "killed"), "--json"], capture_output=True, text=True,
                           timeout=600)
    assert again.returncode == 0, again.stderr
    a, b = json.loads(ref.stdout), json.loads(again.stdout)
    assert a["front"] == b["front"]
    assert b["evaluations"]["computed_this_run"]["from_archive"] > 0


def test_changed_study_refuses_the_old_archive_unless_forced(tmp_path):
    s = small_study(tmp_path, generations=2)
    run_study(s, out=tmp_path / "o", progress=False)
    changed = small_study(tmp_path, generations=3, name="changed.toml")
    with pytest.raises(ArchiveError, match="--force"):
        run_study(changed, out=tmp_path / "o", progress=False)
    run_study(changed, out=tmp_path / "o", force=True, progress=False)
    moved = [p for p in tmp_path.iterdir() if p.name.startswith("o.old-")]
    assert len(moved) == 1 and (moved[0] / "archive.sqlite").exists()  # the old results are kept


def test_paper_study_outputs_hold_the_front_it_reports(paper_run):
    import csv

    from pymoo.indicators.hv import HV
    out, summary = paper_run
    assert json.loads((out / "summary.json").read_text()) == summary  # the file is what --json printed
    # front.csv: the summary's front, number for number (both written from the same floats, repr)
    with open(out / "front.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(summary["front"]) >= 10
    names = list(summary["front"][0]["design"])
    for row, point in zip(rows, summary["front"]):
        assert [float(row[n]) for n in names] == [point["design"][n] for n in names]
        assert [float(row[k]) for k in ("F1_m_per_s2", "F2", "F3_mm")] == \
            [point["objectives"][k] for k in ("F1", "F2", "F3")]
    # the hypervolume it reports is the front's, recomputed here with pymoo in the box it states
    F = np.array([[p["objectives"][k] for k in ("F1", "F2", "F3")] for p in summary["front"]])
    hv = summary["hypervolume"]
    ideal, nadir = np.array(hv["ideal"]), np.array(hv["nadir"])
    Fn = (F - ideal) / (nadir - ideal)
    assert hv["value"] == pytest.approx(HV(ref_point=np.ones(3))(Fn[(Fn < 1).all(axis=1)]), rel=1e-12)
    # evaluations.csv: a row per archived design evaluation; the counts add up
    with open(out / "evaluations.csv", newline="") as fh:
        evaluated = list(csv.DictReader(fh))
    counts = summary["evaluations"]
    assert counts["surrogate"] == 0 and counts["time_realizations"] > 600
    assert len(evaluated) >= counts["optimisation_designs"] >= 20 * 2  # paper.toml: a population of 20, twice at least
    # the designs of interest, each one of the front's designs (their numbers: test_paper_study_acceptance)
    front_designs = [p["design"] for p in summary["front"]]
    assert set(summary["designs_of_interest"]) == {"x_T1", "x_T2", "x_T3", "x_TP"}
    assert all(d["design"] in front_designs for d in summary["designs_of_interest"].values())
    report = (out / "report.md").read_text()
    assert f"{hv['value']:.5f}" in report  # the report states the same hypervolume
    for text in ("Designs of interest", "Natural frequencies before and after", "Mean RMS values", "paper's change"):
        assert text in report


def test_paper_study_acceptance(paper_run):
    # Acceptance: x_TP, re-evaluated with 50 realizations, lowers F1 against x_R by at least the
    # paper's 21.14 % in the workbench's own metric, with F2 <= F2(x_R) and F3 < 127 mm.
    _, summary = paper_run
    ref = summary["reference"]["objectives"]
    tp = summary["designs_of_interest"]["x_TP"]["objectives"]
    assert (tp["F1"] - ref["F1"]) / ref["F1"] <= -0.2114
    assert tp["F2"] <= ref["F2"]
    assert tp["F3"] < 127.0
    # x_T1..x_T3 minimise their objective over the front (at the search fidelity).
    front = np.array([[p["objectives"][k] for k in ("F1", "F2", "F3")] for p in summary["front"]])
    for j, name in enumerate(("x_T1", "x_T2", "x_T3")):
        f = summary["designs_of_interest"][name]["front_objectives"]
        assert f[("F1", "F2", "F3")[j]] == front[:, j].min()


def test_bad_study_file_exits_2_naming_the_key(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(small_text("frequency", 2).replace("population = 8", "population = 2"))
    proc = subprocess.run([sys.executable, "-m", "workbench", "optimize", str(p)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert "optimizer.population" in proc.stderr and str(p) in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_constrained_study_keeps_the_feasible_front(tmp_path):
    from workbench.report import front_csv, report_markdown, summary
    free = run_study(small_study(tmp_path), out=tmp_path / "free", progress=False, log=lambda m: None)
    limit = float(np.median(free.front_F[:, 0]))  # half the unconstrained front is too uncomfortable
    p = tmp_path / "constrained.toml"
    p.write_text(small_text() + f'[constraints]\nF1 = "<= {limit!r}"\na_v = "<= 0.8"\n')
    study = load_study(p)
    result = run_study(study, out=tmp_path / "c", progress=False, log=lambda m: None)
    assert result.front_feasible is not None and result.front_feasible.all()
    assert np.all(result.front_F[:, 0] <= limit) and np.all(result.front_constraints[:, 0] == result.front_F[:, 0])
    from workbench.frequency import frequency_evaluate
    fe = frequency_evaluate(result.front_X)  # the archived a_v is the frequency-domain total value
    np.testing.assert_allclose(result.front_constraints[:, 1], fe.comfort.a_v[:, 0], rtol=1e-12)
    text = front_csv(result)
    assert text.splitlines()[0].endswith("F1,a_v,feasible") and text.count(",true") == len(result.front_F)
    assert summary(result)["front"][0]["feasible"] is True
    from workbench.report import evaluations_csv
    table = evaluations_csv(result.archive_records, study.constraints).splitlines()
    assert table[0].endswith("F1,a_v,feasible") and any(line.endswith(",false") for line in table[1:])
    assert "## Constraints" in report_markdown(result) and "front designs meet them all" in report_markdown(result)


def test_infeasible_constraints_give_the_least_violation(tmp_path):
    p = tmp_path / "impossible.toml"
    p.write_text(small_text() + '[constraints]\nF1 = "<= 0.01"\n')  # no car is that comfortable
    result = run_study(load_study(p), out=tmp_path / "x", progress=False, log=lambda m: None)
    assert not result.front_feasible.any() and len(result.front_F) >= 1
    # pymoo's constrained domination: the least infeasible, i.e. the lowest F1 ever evaluated
    searched = [r for r in result.archive_records if r.purpose == "optimisation"]
    assert result.front_F[:, 0].min() == pytest.approx(min(r.objectives[0] for r in searched), rel=1e-12)


def test_time_domain_constraints_read_the_records(tmp_path):
    from workbench.evaluation import evaluate
    p = tmp_path / "time.toml"
    p.write_text(small_text("time", 2) + '[constraints]\nvdv = "<= 3.0"\npeak_load_factor = "<= 1.5"\n')
    study = load_study(p)
    result = run_study(study, out=tmp_path / "t", progress=False, log=lambda m: None)
    X = result.front_X[:2]
    ev = evaluate(X, road=study.road, fidelity=TimeFidelity(seed=3, realizations=1),
                  comfort=True)  # the search fidelity, again
    np.testing.assert_allclose(result.front_constraints[:2, 0], ev.comfort.vdv[:, 0], rtol=1e-12)
    np.testing.assert_allclose(result.front_constraints[:2, 1], ev.metrics.peak_load_factor[:, 0].max(axis=-1),
                               rtol=1e-12)
    assert result.front_feasible.tolist() == [bool(v <= 3.0 and pk <= 1.5) for v, pk in result.front_constraints]


def test_the_comfort_objective_of_a_study(tmp_path):
    from workbench.evaluation import evaluate
    from workbench.frequency import frequency_evaluate
    from workbench.refine import refine_front
    from workbench.report import report_markdown
    p = tmp_path / "vdv.toml"
    p.write_text(small_text("time", 2).replace("[fidelity]", '[objectives]\ncomfort = "vdv"\n[fidelity]'))
    study = load_study(p)
    result = run_study(study, out=tmp_path / "v", progress=False, log=lambda m: None)
    ev = evaluate(result.front_X, road=study.road, fidelity=TimeFidelity(seed=3, realizations=1), comfort=True)
    np.testing.assert_allclose(result.front_F[:, 0], ev.comfort.vdv[:, 0], rtol=1e-12)  # F1's column is the VDV
    assert "vibration dose value" in report_markdown(result)
    from workbench.errors import InputError
    with pytest.raises(InputError, match="objectives.comfort"):
        refine_front(study, result.front_X, points=1)
    q = tmp_path / "av.toml"
    q.write_text(small_text().replace("[fidelity]", '[objectives]\ncomfort = "a_v"\n[fidelity]'))
    av = run_study(load_study(q), out=tmp_path / "a", progress=False, log=lambda m: None)
    np.testing.assert_allclose(av.front_F[:, 0], frequency_evaluate(av.front_X, road=study.road).comfort.a_v[:, 0],
                               rtol=1e-12)


def test_the_speed_hump_study_optimises_the_vdv_over_the_hump(tmp_path):
    from workbench.evaluation import evaluate
    from workbench.study import replace_settings
    study = load_study(ROOT / "studies" / "speed-hump.toml")
    assert study.comfort == "vdv" and study.road.events[0].kind == "hump" and study.constraints[0].text() == "F3 <= 127"
    small = replace_settings(study, optimizer={"population": 8, "generations": 2}, designs_of_interest={"realizations": 2},
                             fidelity={"realizations": 1}, road={"duration": 20.0})
    result = run_study(small, out=tmp_path / "hump", progress=False, log=lambda m: None)
    ev = evaluate(result.front_X[:2], road=small.road, fidelity=TimeFidelity(seed=1, realizations=1), comfort=True)
    np.testing.assert_allclose(result.front_F[:2, 0], ev.comfort.vdv[:, 0], rtol=1e-12)  # F1's column: the VDV
    assert result.front_feasible.all() and np.all(result.front_F[:, 2] <= 127)


def test_the_front_is_verified_on_seeds_the_search_never_used(small_result):
    """Each front design again at the designs-of-interest fidelity on seed search + 1000: equal to a plain
    evaluate of it there (1e-12: the same engine on the same inputs), and the hypervolume of those."""
    from workbench.evaluation import evaluate
    from workbench.indicators import hypervolume
    from workbench.studyeval import normalisation
    r = small_result
    assert r.study.fidelity["seed"] == 3
    again = evaluate(r.front_X, road=r.study.road, fidelity=TimeFidelity(realizations=4, seed=1003)).objectives()
    np.testing.assert_allclose(r.verified_F, again, rtol=1e-12)
    ideal, nadir = normalisation(r.study)
    assert r.hypervolume["verified"] == pytest.approx(hypervolume(again, ideal, nadir), rel=1e-12)
    assert sum(rec.purpose == "verification" for rec in r.archive_records) == len(r.front_X)


def test_a_study_in_memory_writes_nothing_and_equals_the_archived_study(tmp_path, monkeypatch):
    from workbench.errors import InputError
    from workbench.output import write_study
    s = small_study(tmp_path, method="time", generations=3)
    on_disk = run_study(s, out=tmp_path / "disk", progress=False)
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)  # the default folder would be out/small here
    in_memory = run_study(s, archive=None, progress=False)
    assert list(work.iterdir()) == [] and in_memory.out is None
    # The same seeded search on the same arithmetic: the archive's medium cannot change a bit.
    assert np.array_equal(in_memory.front_X, on_disk.front_X) and np.array_equal(in_memory.front_F, on_disk.front_F)
    assert in_memory.hypervolume["verified"] == on_disk.hypervolume["verified"]
    assert len(in_memory.archive_records) == len(on_disk.archive_records)
    with pytest.raises(InputError, match="ran in memory"):
        write_study(in_memory)
    with pytest.raises(InputError, match="a study in memory has no folder"):
        run_study(s, archive=None, out=tmp_path / "x", progress=False)


def test_a_stalled_study_s_bar_ends_complete_and_says_why(tmp_path, capsys):
    # The paper study stalls after 26 of its 30 generations: its bar ended at 26/30 (red in a notebook)
    from workbench.optimize import run_study
    from workbench.study import load_study
    result = run_study(load_study(ROOT / "studies" / "paper.toml"), out=tmp_path / "paper", progress=True,
                       log=lambda m: None)
    assert result.stop_reason.startswith("stalled") and result.generations_run < 30
    last = capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]
    assert f"{result.generations_run}/{result.generations_run}" in last and "stalled at generation" in last, last


def test_a_notebooks_kept_results_are_replayed_only_for_the_same_study(tmp_path):
    """Issue 41, item 7: notebooks 03, 05 and 06 reused out/summary.json whenever it existed, so an edited
    study file showed the old study's results. kept_study replays a folder only when its archive was made by
    this very study (its signature), recomputing nothing; after an edit it moves the folder aside and runs."""
    from workbench.output import kept_study
    path = tmp_path / "study.toml"
    path.write_text(small_text("time", 3))
    said = []
    first = kept_study(load_study(path), tmp_path / "out", progress=False, say=said.append)
    assert said[0].startswith("small: no results kept yet") and (tmp_path / "out" / "summary.json").exists()
    again = kept_study(load_study(path), tmp_path / "out", progress=False, say=said.append)
    assert "replayed from its archive, nothing recomputed" in said[-1]
    assert again.counter.computed_time_realizations == 0 and np.array_equal(again.front_F, first.front_F)
    path.write_text(small_text("time", 3).replace("population = 8", "population = 6"))  # the file edited
    assert small_text("time", 3) != path.read_text()
    before = len(said)
    edited = kept_study(load_study(path), tmp_path / "out", progress=False, say=said.append)
    assert "the study changed since the results" in said[before] and edited.counter.computed_time_realizations > 0
    moved = [p for p in tmp_path.iterdir() if p.name.startswith("out.old-")]
    assert len(moved) == 1 and (moved[0] / "summary.json").exists()  # the old results are kept, not lost
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["optimizer"]["population"] == 6


def test_a_kept_summary_is_read_only_when_it_and_the_archive_are_this_studys(tmp_path):
    """Issue 41, item 10: notebook 05 reads only the summaries, and a screened study's replay repeats its GP
    fits (24 s of notebook 05's 29 s second visit). kept_summary reads summary.json when it and the archive
    carry the study's signature; a summary from another study, or none, is made again from the archive."""
    from workbench.output import kept_summary
    path = tmp_path / "study.toml"
    path.write_text(small_text("time", 3))
    study, said = load_study(path), []
    first = kept_summary(study, tmp_path / "out", progress=False, say=said.append)
    assert first["signature"] == study.signature() and said[0].startswith("small: no results kept yet")
    again = kept_summary(study, tmp_path / "out", progress=False, say=said.append)
    assert again == first and said[-1].endswith("read, nothing recomputed")
    stale = dict(first, signature="0" * 64, front=[])  # a summary left by another study beside this archive
    (tmp_path / "out" / "summary.json").write_text(json.dumps(stale))
    remade = kept_summary(study, tmp_path / "out", progress=False, say=said.append)
    assert "replayed from its archive" in said[-1] and remade["front"] == first["front"]
