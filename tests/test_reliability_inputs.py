"""Reliability, third campaign (docs/reliability.md): no silently wrong number, no unrecorded input,
no empty value taken for a default, no hostile file read as a study. One test (or more) per item."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main, refined_cells
from workbench.errors import InputError
from workbench.schema import StudyError
from workbench.study import load_study, study_from_mapping
from workbench.model import system_matrices
from workbench.road import Road
from workbench.vehicle import Design, Vehicle
from workbench.settings import TimeFidelity

ROOT = Path(__file__).resolve().parents[1]
BASE = {"study": {"name": "s"}, "fidelity": {"method": "time"}, "optimizer": {"population": 4, "generations": 1}}


def cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


# 1. A coarse time step ------------------------------------------------------------------------

def test_the_period_error_is_that_of_the_newmark_recurrence():
    """The formula against the recurrence itself: the angle per step of the undamped model's Newmark
    transition matrix is Ω dt, so T̄/T = ω/Ω (to 1e-12 in the ratio: the angles of the eigenvalues of a
    16 × 16 matrix carry about 1e-14 of rounding)."""
    from workbench.newmark import newmark_period_error
    from workbench.timedomain import newmark_recurrence
    s = system_matrices(Design(), Vehicle())
    for dt in (0.005, 0.01, 0.02):
        Phi = newmark_recurrence(s.M[0], 0 * s.C[0], s.K[0], s.B_disp[0], dt)[0]
        Omega = np.sort(np.abs(np.angle(np.linalg.eigvals(Phi))))[::2] / dt  # each mode's pair, once
        omega = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(s.M[0], s.K[0])).real))
        np.testing.assert_allclose(newmark_period_error(omega / (2 * np.pi), dt), omega / Omega - 1, rtol=0, atol=1e-12)


def test_a_coarse_time_step_is_refused_or_warned_in_the_json(capsys):
    code, _, err = cli(capsys, "evaluate", "--dt", "0.5", "--realizations", "2")
    assert code == 2 and "--dt = 0.5" in err and "period error" in err and "dt <= 0.0282 s" in err
    code, out, err = cli(capsys, "evaluate", "--dt", "0.02", "--realizations", "2", "--json")
    assert code == 0 and any("period error of 29%" in w for w in json.loads(out)["warnings"])
    code, out, _ = cli(capsys, "evaluate", "--method", "frequency", "--dt", "0.05", "--json")
    assert code == 2  # the frequency domain's Newmark estimate carries the same error


# 2. The vehicle is recorded ------------------------------------------------------------------

def test_the_vehicle_is_recorded_in_json_and_text(capsys):
    _, a, _ = cli(capsys, "evaluate", "--vehicle", "body_mass=1400,l_f=1.3,l_r=1.5", "--realizations", "1",
                  "--json")
    _, b, _ = cli(capsys, "evaluate", "--realizations", "1", "--json")
    va, vb = json.loads(a)["vehicle"], json.loads(b)["vehicle"]
    assert va["changed"] == {"body_mass": 1400.0, "l_f": 1.3, "l_r": 1.5} and vb["changed"] == {}
    assert va["sha256"] != vb["sha256"]
    _, out, _ = cli(capsys, "modal", "--vehicle", "body_mass=1400")
    assert "body_mass=1400" in out
    _, out, _ = cli(capsys, "modal", "--vehicle", "body_mass=1400", "--json")
    assert json.loads(out)["vehicle"]["changed"] == {"body_mass": 1400.0}


# 3. Repeated options -----------------------------------------------------------------------

def test_repeated_design_options_merge_and_a_repeated_name_is_refused(capsys):
    _, out, _ = cli(capsys, "evaluate", "--design", "k_seat=10000", "--design", "c_seat=200", "--method", "frequency",
                    "--json")
    assert json.loads(out)["design"]["k_seat"] == 10000.0 and json.loads(out)["design"]["c_seat"] == 200.0
    code, _, err = cli(capsys, "evaluate", "--design", "k_seat=10000", "--design", "k_seat=200")
    assert code == 2 and "k_seat repeated" in err


# 4. Empty values -------------------------------------------------------------------------

@pytest.mark.parametrize("args, option", [(["evaluate", "--road-class", ""], "--road-class"),
                                          (["road", "--class", " "], "--class"),
                                          (["optimize", "studies/paper.toml", "--out", ""], "--out"),
                                          (["compare", "--plot", ""], "--plot"), (["evaluate", "--dask", ""], "--dask"),
                                          (["evaluate", "--design", ""], "--design")])
def test_empty_values_are_refused(capsys, args, option):
    code, _, err = cli(capsys, *args)
    assert code == 2 and f"{option} = " in err and "non-empty" in err


# 5. Output folders -----------------------------------------------------------------------

def test_a_read_only_output_folder_is_refused_before_any_work(capsys, tmp_path, monkeypatch):
    target = tmp_path / "ro"
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == target else real(p, mode))
    code, _, err = cli(capsys, "optimize", "studies/paper.toml", "--out", str(target), "--no-progress")
    assert code == 2 and "--out" in err and "read-only" in err and not (target / "archive.sqlite").exists()
    code, _, err = cli(capsys, "compare", "--realizations", "2", "--plot", str(target))
    assert code == 2 and "--plot" in err
    (tmp_path / "file").write_text("x")
    code, _, err = cli(capsys, "compare", "--realizations", "2", "--plot", str(tmp_path / "file"))
    assert code == 2 and "this path is a file" in err


# 6. Events beyond the record -----------------------------------------------------------------

def test_an_event_beyond_the_record_is_refused_naming_its_length(capsys):
    code, _, err = cli(capsys, "evaluate", "--event", "hump:height=0.075,length=3.7,at=1e9")
    assert code == 2 and "1000 m" in err
    code, _, err = cli(capsys, "evaluate", "--event", "hump:height=0.075,length=3.7,at=998")  # overlaps the end
    assert code == 2


# 7. Constrained studies ------------------------------------------------------------------

def test_an_infeasible_constrained_study_searches_on_and_names_no_design_of_interest(tmp_path):
    from workbench.optimize import run_study
    study = study_from_mapping({"study": {"name": "c"}, "road": {"class": "D", "speed": 25.0, "duration": 10.0,
                                                                  "f_min": 0.2, "df": 0.1},
                                "fidelity": {"method": "time"},
                                "optimizer": {"population": 8, "generations": 6, "stall_generations": 2},
                                "designs_of_interest": {"realizations": 2},
                                "constraints": {"peak_load_factor": "<= 1.0"}})
    result = run_study(study, out=tmp_path / "out", progress=False, log=lambda m: None)
    assert not result.front_feasible.any()
    assert result.generations_run == 6  # the hypervolume of the least-infeasible point does not stall it
    assert set(result.interest) == {"x_R"} and "no design of interest" in result.interest_note


# 8. Deep TOML ------------------------------------------------------------------------------

@pytest.mark.parametrize("depth", [30, 5000])
def test_deeply_nested_toml_is_an_invalid_study_file(tmp_path, capsys, depth):
    path = tmp_path / "deep.toml"
    path.write_text('[study]\nname = "x"\n[fidelity]\nmethod = "time"\n[optimizer]\npopulation = 4\n'
                    'generations = 1\n[design]\nreference = ' + "[" * depth + "]" * depth + "\n")
    code, _, err = cli(capsys, "optimize", str(path), "--out", str(tmp_path / "o"))
    assert code == 2 and "invalid study file" in err and str(path) in err and "Traceback" not in err


# 9. Constraints that can never be met ----------------------------------------------------------

@pytest.mark.parametrize("quantity, limit", [("F1", 0), ("F3", -5), ("airborne_fraction", "<= 1.5"),
                                             ("F2", ">= -1"), ("peak", "<= -0.1")])
def test_impossible_or_empty_constraints_are_refused(quantity, limit):
    vehicle = {"tyre_contact": "unilateral"}
    with pytest.raises(StudyError, match=f"constraints.{quantity}"):
        study_from_mapping({**BASE, "vehicle": vehicle, "constraints": {quantity: limit}})


# 10. Overflow at the boundary -----------------------------------------------------------------

def test_huge_values_are_refused_at_the_boundary(capsys, tmp_path):
    code, _, err = cli(capsys, "evaluate", "--speed", "1e308")
    assert code == 2 and "at most 100 m/s" in err
    with pytest.raises(StudyError, match="design.bounds"):
        study_from_mapping({**BASE, "design": {"bounds": {"k_seat": [7500, 1e308]}}})
    with pytest.raises(StudyError, match="road.dt"):  # a box whose stiffest corner the time step cannot resolve
        study_from_mapping({**BASE, "design": {"bounds": {"k_seat": [7500, 9e7]}}})
    with pytest.raises(InputError, match="at most 1e\\+08"):
        Design(k_seat=1e300)


# 11. Study names -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["../../escaped", "a/b", "..", "x\\y"])
def test_a_study_name_that_is_a_path_is_refused(name):
    with pytest.raises(StudyError, match="study.name"):
        study_from_mapping({**BASE, "study": {"name": name}})


# 12. Compilation ---------------------------------------------------------------------------

def test_a_slow_first_compile_says_so(capsys, monkeypatch):
    import workbench._numba as nb

    class Kernel:
        signatures: list = []
        __name__ = "_newton_pairs"

        def __call__(self, lo, hi):
            time.sleep(0.3)
    monkeypatch.setattr(nb, "COMPILE_NOTICE_AFTER_S", 0.05)
    nb.in_chunks(Kernel(), 1)
    assert "compiling the nonlinear car's Newton kernel" in capsys.readouterr().err
    Kernel.signatures = ["float64"]  # compiled already: nothing said
    nb.in_chunks(Kernel(), 1)
    assert capsys.readouterr().err == ""


def test_warmup_runs_every_kernel(capsys):
    code, out, _ = cli(capsys, "warmup", "--json")
    assert code == 0 and len(json.loads(out)["seconds"]) == 2


# 13. SIGTERM and SIGHUP --------------------------------------------------------------------

def _default_stop_signals() -> None:
    """The child's SIGTERM and SIGHUP at their defaults, as a user's shell gives them, whatever the suite
    inherited (under nohup SIGHUP is ignored, and a child would inherit that)."""
    for number in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(number, signal.SIG_DFL)


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_stop_like_ctrl_c(tmp_path, kill_after_generations, sig, status):
    study = tmp_path / "s.toml"
    study.write_text('[study]\nname = "s"\n[road]\nduration = 10.0\nf_min = 0.2\ndf = 0.1\n[fidelity]\n'
                     'method = "time"\n[optimizer]\npopulation = 8\ngenerations = 200\nstall_generations = 200\n'
                     '[designs_of_interest]\nrealizations = 2\n')
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "workbench", "optimize", str(study), "--out", str(out),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_stop_signals)
    kill_after_generations(proc, out / "archive.sqlite", 2, signal_number=sig)
    assert proc.returncode == status
    err = proc.stderr.read()
    assert "Run the same command again to resume" in err and "Traceback" not in err


#: Runs the command after it with SIGINT ignored, as a job started in the background with '&' or under
#: nohup inherits it (exec keeps an ignored disposition).
WITH_SIGINT_IGNORED = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
                       "os.execv(sys.executable, [sys.executable] + sys.argv[1:])")


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 0)])
def test_a_background_study_stops_on_sigterm_and_keeps_sigint_ignored(tmp_path, kill_after_generations, sig,
                                                                       status):
    # SIGTERM and SIGHUP stop it with the resume message whatever SIGINT's disposition; the ignored SIGINT
    # stays ignored, as a background job expects (it runs to the end). Before, an ignored SIGINT turned the
    # handlers off, and SIGTERM ended the study without a word.
    study = tmp_path / "s.toml"
    generations = 200 if sig != signal.SIGINT else 6
    study.write_text('[study]\nname = "s"\n[road]\nduration = 10.0\nf_min = 0.2\ndf = 0.1\n[fidelity]\n'
                     f'method = "time"\n[optimizer]\npopulation = 8\ngenerations = {generations}\n'
                     f'stall_generations = {generations}\n[designs_of_interest]\nrealizations = 2\n')
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", WITH_SIGINT_IGNORED, "-m", "workbench", "optimize", str(study),
                             "--out", str(out), "--no-progress", "--no-figures"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_stop_signals)
    kill_after_generations(proc, out / "archive.sqlite", 2, signal_number=sig)
    err = proc.stderr.read()
    assert proc.returncode == status, err
    assert ("Run the same command again to resume" in err) == (status != 0) and "Traceback" not in err


# 14. Slips in messages and reports -----------------------------------------------------------

def test_messages_name_what_the_user_typed(capsys):
    code, _, err = cli(capsys, "evaluate", "--exposure", "30")
    assert code == 2 and "workbench: error: --exposure = 30.0" in err
    code, _, err = cli(capsys, "evaluate", "--vehicle", "mass=1200")
    assert code == 2 and "did you mean body_mass?" in err
    code, _, err = cli(capsys, "modal", "--vehicle", "wheelbase=2.8")  # an input now, not a near miss
    assert code == 0
    from workbench.iri import profile_iri
    with pytest.raises(InputError) as exc:
        profile_iri(np.array([0.0, 1.0, 2.0, 3.0]), np.zeros(4))
    assert "np.float64" not in str(exc.value)
    _, out, _ = cli(capsys, "evaluate", "--method", "frequency")
    assert "(signed  )" not in out and "F2 road holding (signed)" in out


def test_range_notes_know_the_cars_stops():
    from workbench.objectives import range_notes
    assert "linear car" not in range_notes(20.0, 400.0)[0] and "no bump stops" in range_notes(20.0, 400.0)[0]
    assert "did not hold" in range_notes(20.0, 400.0, bump_stops=True)[0]


def test_report_and_refine_tables_use_one_format_per_column():
    from workbench.report import _value
    assert (_value(75.0), _value(7500.0), _value(1.8307)) == ("75.0", "7500.0", "1.831")
    cells = refined_cells({"F1": 0.5, "F2": 0.1, "F3": 35.76}, {"F1": 0.45, "F2": 0.1, "F3": 35.0})
    assert "35.76→35.00" in cells


def test_the_readme_states_the_engine_and_the_dask_extra():
    readme = (ROOT / "README.md").read_text()
    assert "ev.engine)         # (2, 3) F1 (m/s²), F2, F3 (mm); 'compiled'" in readme
    assert "need the `dask` extra" in readme


def test_a_full_disk_says_what_was_kept(capsys, tmp_path, monkeypatch):
    import workbench.output
    study = tmp_path / "s.toml"
    study.write_text('[study]\nname = "s"\n[road]\nduration = 10.0\nf_min = 0.2\ndf = 0.1\n[fidelity]\n'
                     'method = "time"\n[optimizer]\npopulation = 4\ngenerations = 1\n[designs_of_interest]\n'
                     'realizations = 2\n')

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(workbench.output, "write_study", full)
    code, _, err = cli(capsys, "optimize", str(study), "--out", str(tmp_path / "out"), "--no-progress")
    assert code == 4 and "archive.sqlite" in err and "records" in err and "nothing is recomputed" in err


# 15. Figures that hide what they show -----------------------------------------------------------

def _legend_below_axes(ax) -> bool:
    fig = ax.figure
    fig.canvas.draw() if hasattr(fig.canvas, "draw") else None
    legend = ax.get_legend().get_window_extent()
    return legend.y1 <= ax.get_window_extent().y0 + 1e-6


def test_figures_draw_equal_curves_once_and_keep_the_data_in_view():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from workbench import plotting
    from workbench.transfer import transfer_functions
    from workbench.whatif import what_if
    f = np.geomspace(0.1, 50, 200)
    tf = transfer_functions([Design(), Design()], f)
    fig = plotting.transmissibility_figure(tf, ["x_R", "design"])
    for ax in fig.axes:
        assert len(ax.get_lines()) == 1 and "identical" in ax.get_legend().get_texts()[0].get_text()
    w = what_if(Design())
    fig = plotting.what_if_figure(w, w)
    FigureCanvasAgg(fig).draw()
    ax = fig.axes[0]
    assert len(ax.get_lines()) == 1 and "identical" in ax.get_legend().get_texts()[0].get_text()
    lo, hi = ax.get_ylim()
    # the whole spectrum in view, but the Newmark response's zero at the Nyquist line (marked in its place)
    assert lo <= w.seat_psd[w.f < plotting.NYQUIST_MARGIN * 0.5 / w.road.dt].min() and hi >= w.seat_psd.max()
    assert _legend_below_axes(ax)  # the legend covers neither the spectra nor Wk
    fig = plotting.what_if_figure(what_if(Design(k_seat=9000)), w)
    assert len(fig.axes[0].get_lines()) == 2


def test_front_figures_mark_infeasible_points_and_merged_designs():
    from workbench import plotting
    F = np.array([[0.4, 0.1, 30.0], [0.5, 0.09, 28.0]])
    interest = {"x_R": {"objectives": [0.6, 0.11, 32.0]}, "x_T1": {"objectives": F[0]},
                "x_TP": {"objectives": F[0]}}
    _, fig2 = plotting.front_figures(F, interest, feasible=np.array([True, False]))
    labels = [t.get_text() for t in fig2.legends[0].get_texts()]
    assert any("infeasible" in t for t in labels) and any("x_T1 = x_TP" in t for t in labels)


def test_the_reference_is_not_hidden_under_the_other_design():
    from workbench import plotting
    from workbench.timedomain import simulate
    r = simulate([Design(), Design()], seed=1, realizations=1).window(2.0)
    fig = plotting.time_history_figures(r, ["x_R", "x_TP"]).load_factors
    first, second = fig.axes[0].get_lines()[:2]
    assert first.get_linewidth() > second.get_linewidth() and second.get_linestyle() == "--"


# 16. The pieces the user reached for -----------------------------------------------------------

def test_compare_designs_side_by_side_on_common_random_numbers(capsys):
    from workbench.evaluation import evaluate
    code, out, _ = cli(capsys, "compare-designs", "x_R", "k_seat=10000", "k_front=12000,c_front=3000",
                       "--realizations", "3", "--json")
    rows = json.loads(out)["designs"]
    assert code == 0 and len(rows) == 3 and rows[1]["design"]["k_seat"] == 10000.0
    alone = evaluate(Design(k_seat=10000), fidelity=TimeFidelity(realizations=3, seed=1)).objectives()[0]
    np.testing.assert_allclose([rows[1]["objectives"][n]["mean"] for n in ("F1", "F2", "F3")], alone, rtol=1e-12)


def test_sweep_from_the_command_line(capsys):
    from workbench.whatif import sweep_parameter
    code, out, _ = cli(capsys, "sweep", "k_seat", "--from", "8000", "--to", "22000", "--n", "5", "--json")
    data = json.loads(out)
    F = sweep_parameter(Design(), "k_seat", np.linspace(8000, 22000, 5)).objectives
    np.testing.assert_allclose(data["objectives"]["F1"], F[:, 0], rtol=1e-12)
    code, _, err = cli(capsys, "sweep", "k_sat", "--from", "1", "--to", "2")
    assert code == 2 and "did you mean k_seat" in err


def test_a_finished_study_is_extended_from_its_archive(tmp_path):
    from workbench.optimize import run_study
    study = study_from_mapping({"study": {"name": "e"}, "road": {"duration": 10.0, "f_min": 0.2, "df": 0.1},
                                "fidelity": {"method": "time"}, "optimizer": {"population": 8, "generations": 3},
                                "designs_of_interest": {"realizations": 2}})
    first = run_study(study, out=tmp_path / "out", progress=False, log=lambda m: None)
    longer = run_study(study, out=tmp_path / "out", progress=False, log=lambda m: None, generations=5)
    assert longer.generations_run == 5
    searched = [r for r in longer.archive_records if r.purpose == "optimisation"]
    assert len(searched) - len([r for r in first.archive_records if r.purpose == "optimisation"]) == 2 * 8
    assert longer.history[:3] == first.history
    with pytest.raises(InputError, match="more than"):
        run_study(study, out=tmp_path / "out", progress=False, log=lambda m: None, generations=2)


def test_an_extended_study_is_never_reverted_by_a_shorter_run(tmp_path, capsys):
    """Issue 40, item 2: after --generations 5, a plain run (3 generations in its file) and --generations 4
    are refused by name, pointing at --generations 5, and leave summary.json and front.csv byte-identical;
    --generations 5 itself reports the same front again."""
    from studyfiles import small_study_text
    path = tmp_path / "s.toml"
    path.write_text(small_study_text("s", generations=3, stall_generations=99))
    out = tmp_path / "out"
    base = ["optimize", str(path), "--out", str(out), "--no-progress", "--no-figures"]
    assert cli(capsys, *base)[0] == 0
    assert cli(capsys, *base, "--generations", "5")[0] == 0
    kept = {name: (out / name).read_bytes() for name in ("summary.json", "front.csv")}
    for extra in ((), ("--generations", "4")):
        code, _, err = cli(capsys, *base, *extra)
        assert code == 2 and "--generations 5 or more" in err and "generation 5" in err, err
        assert {name: (out / name).read_bytes() for name in kept} == kept
    assert cli(capsys, *base, "--generations", "5")[0] == 0
    assert json.loads((out / "summary.json").read_text())["generations_run"] == 5


def test_a_speed_too_low_for_the_road_band_is_refused_by_name(capsys):
    """Issue 40, item 9: at 1e-6 m/s the paper's 0.22-56.6 Hz band is 5.7e7 cycles/m, wavelengths no tyre follows.
    evaluate (which gave F1 = 0.0001 and exit 0) and road (which named road.f_min and dt) refuse --speed with
    its lowest value, f_max / 100 cycles/m; 0.6 m/s, just above it, runs."""
    for command in ("evaluate", "road"):
        code, _, err = cli(capsys, command, "--speed", "1e-6")
        assert code == 2 and "--speed = 1e-06" in err and "at least 0.566 m/s" in err, err
        assert "f_min" not in err and "dt" not in err.split("expected")[0], err
    assert cli(capsys, "evaluate", "--speed", "0.6", "--realizations", "2", "--duration", "5")[0] == 0
    with pytest.raises(InputError, match="road.speed"):
        Road(speed=0.5)
    assert Road(speed=0.5, f_max=40.0).f_max / 0.5 <= 100.0  # the limit is the band's, not the speed's


def test_messages_name_the_option_and_the_file_as_typed(tmp_path, capsys):
    """Issue 40, item 10: --flat alone named road.random; --duration 1e9 blamed --dt; --duration 0.5 reported
    "51 samples" as the value; a study
    file with a UTF-8 byte-order mark (as Windows editors save) was "Invalid statement (at line 1, column 1)"."""
    code, _, err = cli(capsys, "evaluate", "--flat")
    assert code == 2 and "--flat" in err and "--event" in err and "road.random" not in err, err
    code, _, err = cli(capsys, "evaluate", "--duration", "1e9")  # it blamed --dt
    assert code == 2 and "--duration = 1000000000.0" in err and "at most 100000 s" in err, err
    code, _, err = cli(capsys, "evaluate", "--duration", "0.5")
    assert code == 2 and "--duration = '0.5 s (51 samples)'" in err and "at least 1 s" in err, err
    from studyfiles import ROOT
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + (ROOT / "studies" / "paper-frequency.toml").read_bytes())
    assert load_study(path).signature() == load_study(ROOT / "studies" / "paper-frequency.toml").signature()


def test_an_optimize_without_its_executor_leaves_no_empty_folder(tmp_path, capsys, monkeypatch):
    """Issue 40, item 11: `optimize --dask local` without the dask extra left an empty output folder. The
    executor's refusal (here the one parallel.executor gives without dask.distributed) now leaves none."""
    import workbench.parallel as parallel
    from studyfiles import small_study_text

    def missing(*args, **kwargs):
        raise InputError("--dask", "local", "an installed dask.distributed (pip install '.[dask]')")
    monkeypatch.setattr(parallel, "executor", missing)
    path = tmp_path / "s.toml"
    path.write_text(small_study_text("s", generations=2))
    out = tmp_path / "new"
    code, _, err = cli(capsys, "optimize", str(path), "--out", str(out), "--dask", "local", "--no-progress")
    assert code == 2 and "dask.distributed" in err and not out.exists(), err
    kept = tmp_path / "kept"
    kept.mkdir()
    code, _, _ = cli(capsys, "optimize", str(path), "--out", str(kept), "--dask", "local", "--no-progress")
    assert code == 2 and kept.is_dir()  # a folder the user made stays


def test_vehicle_by_its_overall_figures():
    v = Vehicle.from_overall(wheelbase=2.8, weight_distribution=0.55, total_mass=1500.0)
    assert v.l_f == pytest.approx(0.45 * 2.8, rel=1e-15) and v.l_r == pytest.approx(0.55 * 2.8, rel=1e-15)
    assert v.body_mass == 1500.0 - 90.0 - 2 * 25.0 - 2 * 45.0
    # the dynamic index k²/(l_f l_r) of the paper's car (1.0) is kept
    assert v.pitch_inertia / (v.body_mass * v.l_f * v.l_r) == pytest.approx(1848.0 / (1100 * 1.2 * 1.4), rel=1e-12)
    assert Vehicle.from_overall() == Vehicle()
    with pytest.raises(InputError, match="weight_distribution"):
        Vehicle.from_overall(weight_distribution=1.2)


def test_report_html_refuses_a_damaged_summary_by_name(paper_run, tmp_path, capsys):
    # A truncated summary.json, one without its front, one without its reference: exit 2 naming the file and
    # the key (they were internal errors: JSONDecodeError, KeyError)
    import shutil
    source, summary = paper_run
    for name, damage in (("truncated", lambda text: text[:300]),
                         ("no-front", lambda text: json.dumps({k: v for k, v in json.loads(text).items() if k != "front"})),
                         ("no-reference", lambda text: json.dumps({k: v for k, v in json.loads(text).items()
                                                                   if k != "reference"}))):
        folder = tmp_path / name
        shutil.copytree(source, folder)
        path = folder / "summary.json"
        path.write_text(damage(path.read_text()))
        code, _, err = cli(capsys, "report", str(folder), "--html")
        assert code == 2 and "summary.json" in err and "internal error" not in err, (name, err)
        assert {"truncated": "unreadable", "no-front": "front", "no-reference": "reference"}[name] in err, err
        assert not (folder / "report.html").exists() or (folder / "report.html").read_bytes() == \
            (source / "report.html").read_bytes()  # nothing half written


@pytest.mark.parametrize("key, tamper, words", [
    ("front[0].objectives.F1", lambda d: d["front"][0]["objectives"].update(F1=-5.0), "a finite number >= 0"),
    ("front[0].objectives.F1", lambda d: d["front"][0]["objectives"].update(F1=float("nan")), "a finite number"),
    ("front[0].design.k_seat", lambda d: d["front"][0]["design"].update(k_seat=99999.0),
     "design.bounds.k_seat = [7500.0, 22500.0]"),
    ("hypervolume.value", lambda d: d["hypervolume"].update(value="big"), "a finite number >= 0"),
    ("hypervolume.verified", lambda d: d["hypervolume"].update(verified=3.0), "in [0, 1]"),
])
def test_report_refuses_a_tampered_summary_by_name(paper_run, tmp_path, capsys, key, tamper, words):
    """Issue 40, item 5: a hand-edited summary.json with values no study can write (a negative or NaN objective,
    a design outside the study's box, a hypervolume that is not a number in the unit cube) is refused by
    `report`, exit 2 naming the key, and report.html is not rewritten."""
    import shutil
    folder = tmp_path / "tampered"
    shutil.copytree(paper_run[0], folder)
    path = folder / "summary.json"
    data = json.loads(path.read_text())
    tamper(data)
    path.write_text(json.dumps(data))  # NaN as JSON's NaN, as a hand edit of Python's output would give
    before = (folder / "report.html").read_bytes()
    code, _, err = cli(capsys, "report", str(folder), "--html")
    assert code == 2 and key in err and words in err and "internal error" not in err, err
    assert (folder / "report.html").read_bytes() == before


def test_a_read_only_study_folder_is_refused_before_the_work(paper_run, tmp_path, capsys, monkeypatch):
    # refine ran 14 s of Ipopt and time-domain work, then failed writing refined.csv.tmp; report --html
    # failed on report.html. Both now refuse the folder first (the test runs as root, who may write anywhere:
    # the folder is made read-only to the check itself)
    import shutil
    folder = tmp_path / "ro"
    shutil.copytree(paper_run[0], folder)
    import workbench.output as output
    real_access = output.os.access
    monkeypatch.setattr(output.os, "access", lambda p, mode: False if Path(p) == folder else real_access(p, mode))
    import workbench.refine as refine
    monkeypatch.setattr(refine, "refine_front", lambda *a, **k: pytest.fail("the work started"))
    for argv in (["refine", str(folder), "--points", "1"], ["report", str(folder), "--html"]):
        code, _, err = cli(capsys, *argv)
        assert code == 2 and "read-only" in err and "internal error" not in err, (argv, err)


def test_report_answers_json_and_a_sweep_needs_a_range(paper_run, capsys):
    # The README says every command takes --json; report refused it. A sweep from X to X gave n equal rows.
    folder, summary = paper_run
    code, out, _ = cli(capsys, "report", str(folder), "--json")
    assert code == 0 and json.loads(out) == json.loads((folder / "summary.json").read_text())
    code, _, err = cli(capsys, "sweep", "k_seat", "--from", "12000", "--to", "12000")
    assert code == 2 and "--to = 12000.0" in err and "a range" in err


# Issue 40, item 7: long work -----------------------------------------------------------------------

def test_work_over_an_hour_needs_yes_and_says_its_estimate(capsys, tmp_path):
    """The issue's sensitivity run: 65536 × (7 + 2) = 589824 time evaluations of the mission, each 6 conditions
    × 8 realizations at the nonlinear engine's measured 1.5 ms: 11.8 h. Refused at once without --yes, with
    the estimate, before any work or folder."""
    code, _, err = cli(capsys, "sensitivity", str(ROOT / "studies" / "mission.toml"), "--samples", "65536",
                       "--method", "time")
    assert code == 2 and "--samples = 65536" in err and "--yes" in err and "589824 time evaluations, about 11.8 h" in err
    code, _, err = cli(capsys, "evaluate", "--realizations", "4000000")  # 4e6 × 2 ms (simulation and ISO 2631-1)
    assert code == 2 and "--realizations = 4000000" in err and "about 2.22 h" in err, err
    out = tmp_path / "big"
    code, _, err = cli(capsys, "optimize", str(ROOT / "studies" / "paper.toml"), "--out", str(out),
                       "--generations", "400000")  # 8e6 designs × 1 ms
    assert code == 2 and "--generations = 400000" in err and "about 2.22 h" in err and not out.exists(), err


def test_work_over_ten_minutes_is_announced_and_yes_lets_an_hours_work_start(capsys):
    from workbench.cli.options import _long_work

    class Args:
        yes = False
    _long_work(Args, 599.0, "some work", "--n", 1)
    assert capsys.readouterr().err == ""
    _long_work(Args, 601.0, "some work", "--n", 1)
    assert "long work ahead: some work, about 10 min" in capsys.readouterr().err
    with pytest.raises(InputError, match="--n = 1 .* --yes to start it: some work, about 60 min"):
        _long_work(Args, 3601.0, "some work", "--n", 1)
    Args.yes = True
    _long_work(Args, 3601.0, "some work", "--n", 1)
    assert "long work ahead: some work, about 60 min" in capsys.readouterr().err


def test_the_sensitivitys_progress_counts_every_sample_and_changes_no_number():
    """Evaluated in blocks of SOBOL_BLOCK for the bar, the samples give the indices of one call over them all."""
    import math
    from workbench.sobol import SOBOL_BLOCK, sobol_indices

    def ishigami(X):
        return np.sin(X[:, 0]) + 7 * np.sin(X[:, 1]) ** 2 + 0.1 * X[:, 2] ** 4 * np.sin(X[:, 0])
    steps = []
    blocked = sobol_indices(ishigami, ("x1", "x2", "x3"), [-math.pi] * 3, [math.pi] * 3, outputs=("y",),
                            samples=256, progress=steps.append)
    assert steps == [SOBOL_BLOCK] * (256 * 5 // SOBOL_BLOCK) and sum(steps) == blocked.evaluations
    whole = sobol_indices(ishigami, ("x1", "x2", "x3"), [-math.pi] * 3, [math.pi] * 3, outputs=("y",), samples=256)
    np.testing.assert_array_equal(blocked.S1, whole.S1)  # the same samples and function: bit for bit


# Issue 40, item 11: smaller ones ------------------------------------------------------------------

def test_archive_check_reads_a_read_only_folders_archive(paper_run, tmp_path, monkeypatch, capsys):
    """As a user without write access sees it (this suite runs as root, so SQLite is made to fail as it does
    there): a reader of a WAL archive cannot make its -shm file in a read-only folder."""
    import shutil
    import sqlite3

    import workbench.archive as archive
    folder = tmp_path / "ro"
    shutil.copytree(paper_run[0], folder)
    real = sqlite3.connect

    def read_only_folder(database, *args, **kwargs):
        db = real(database, *args, **kwargs)
        if str(folder) in str(database) and "immutable=1" not in str(database):
            db.close()
            return real(f"file:{folder}/no-such-dir/x?mode=ro", uri=True)  # raises "unable to open database file"
        return db
    monkeypatch.setattr(archive.sqlite3, "connect", read_only_folder)
    code, out, err = cli(capsys, "archive", "check", str(folder), "--json")
    assert out, err
    report = json.loads(out)
    assert code == 0 and report["ok"] and report["read_only"] and report["intact"] == report["records"] > 0, err


def test_a_ten_million_row_profile_is_refused_while_it_is_read(tmp_path, capsys):
    """It was read whole first (8.5 s, 1 GB); now line by line, refused at point 1 000 001."""
    import tracemalloc
    from workbench.profiles import PROFILE_MAX_POINTS, read_profile_csv
    path = tmp_path / "long.csv"
    with path.open("w") as f:
        f.write("x,y\n" + "".join(f"{0.01 * i:.2f},0\n" for i in range(PROFILE_MAX_POINTS + 5)))
    tracemalloc.start()
    with pytest.raises(InputError, match="at most 1000000 points"):
        read_profile_csv(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 200e6  # two lists of 1e6 floats (~60 MB); the whole file's lines took over 1 GB


def test_conditions_json_records_the_vehicle_by_its_changes_and_hash(capsys):
    code, out, _ = cli(capsys, "evaluate", "--conditions", str(ROOT / "studies" / "mission.toml"),
                       "--method", "frequency", "--json")
    vehicle = json.loads(out)["vehicle"]
    assert code == 0 and set(vehicle) == {"changed", "payload", "sha256"} and vehicle["changed"]["bump_gap"] == 0.06
    code, out, _ = cli(capsys, "compare-designs", "x_R", "k_seat=9000", "--method", "frequency", "--json")
    assert json.loads(out)["units"]["F1"] == "m/s^2"
