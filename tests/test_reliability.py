"""Reliability campaign (issue 9): bad input everywhere, numerical health, interrupted studies,
concurrent writers and safe files. docs/reliability.md tabulates what these tests try."""

import ast
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from studyfiles import small_study_text
from workbench import Design, InputError, NumericalError, Vehicle
from workbench.cli import main
from workbench.road import Road
from workbench.model import NearSingularError, system_matrices
from workbench.vehicle import DESIGN_NAMES

ROOT = Path(__file__).resolve().parents[1]

SMALL = small_study_text("rel", generations=10, stall_generations=30)


def cli_exit(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, float("nan")]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(DESIGN_NAMES), value=numbers)
def test_cli_design_values_over_the_whole_line(name, value, capsys):
    # Any number for any design variable: a result (exit 0) or one error line (exit 2), never a
    # traceback, never an internal error. (capsys is read at every example, so sharing it is safe.)
    code = cli_exit(["modal", "--design", f"{name}={value!r}", "--json"])
    captured = capsys.readouterr()
    assert code in (0, 2), captured.err
    assert "Traceback" not in captured.err
    if code == 0:
        data = json.loads(captured.out)
        assert all(math.isfinite(f) and f > 0 for f in data["natural_frequencies_hz"])
    else:
        errors = [ln for ln in captured.err.splitlines() if ln.startswith("workbench: error:")]
        assert len(errors) == 1 and captured.out == ""


@settings(max_examples=80, deadline=None)
@given(speed=numbers, dt=numbers, duration=numbers, f_min=numbers, f_max=numbers,
       road_class=st.sampled_from(["A", "C", "H", "Z", "", "c", "AA"]))
def test_road_parameters_are_valid_or_refused(speed, dt, duration, f_min, f_max, road_class):
    # Every combination either builds a consistent Road or raises InputError (a ValueError).
    try:
        road = Road(road_class=road_class, speed=speed, dt=dt, duration=duration, f_min=f_min, f_max=f_max)
    except InputError as exc:
        assert isinstance(exc, ValueError) and exc.parameter
        return
    assert road.speed > 0 and road.dt > 0 and road.duration >= road.dt
    assert 0 < road.f_min <= road.f_max and road.f_min < road.nyquist


def test_band_beyond_nyquist_warns_and_meaningless_band_is_refused(monkeypatch):
    import workbench.road
    from workbench.errors import NyquistWarning
    from workbench.profiles import road_profile
    monkeypatch.setattr(workbench.road, "_WARNED_GRIDS", set())  # as in a fresh process
    with pytest.warns(NyquistWarning):
        road_profile(Road(duration=1.0), wheelbase=2.6, seed=0)
    with pytest.raises(InputError, match="road.f_min"):
        Road(f_min=60.0, f_max=80.0)  # every harmonic above the 50 Hz Nyquist frequency
    with pytest.raises(InputError, match="road.f_max"):
        Road(f_min=5.0, f_max=2.0)  # empty band


@pytest.mark.parametrize("kwargs", [{"seat_mass": 1e-9}, {"tyre_stiffness": 1e-6}, {"body_mass": 1e12},
                                    {"roll_inertia": 1e-10}])
def test_near_singular_vehicles_are_refused(kwargs):
    with pytest.raises(NearSingularError, match="natural frequen"):
        system_matrices(Design(), Vehicle(**kwargs))


def test_near_singular_design_is_refused():
    with pytest.raises(NearSingularError):
        system_matrices(Design(k_seat=1e-9))


def test_frequency_nan_is_reported_with_the_design(monkeypatch):
    import workbench.frequency as fr
    real = fr.responses

    def poisoned(system, lines, outputs, road_factor=None):
        Y, rows = real(system, lines, outputs, road_factor)
        Y[:, :, 7] = np.nan
        return Y, rows
    monkeypatch.setattr(fr, "responses", poisoned)
    with pytest.raises(NumericalError, match="15000"):
        fr.frequency_evaluate(Design())


STUDY_BAD = [
    ["optimize", "missing.toml"],
    ["optimize", str(ROOT / "studies")],  # a folder
    ["refine", str(ROOT / "studies")],
    ["refine", "/nonexistent/folder"],
    ["refine", str(ROOT), "--points", "0"],
]


@pytest.mark.parametrize("argv", STUDY_BAD, ids=[" ".join(a) for a in STUDY_BAD])
def test_study_entry_points_bad_input(argv, capsys):
    assert cli_exit(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len([ln for ln in err.splitlines() if ln.strip()]) == 1


def _cmd(study: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "workbench", "optimize", str(study), "--out", str(out), "--no-progress",
            "--no-figures", *extra]


def _cmd_through(script: str, study: Path, out: Path, *extra: str) -> list[str]:
    """:func:`_cmd` with ``script`` run first in the same process (it sets a trap, then the CLI runs)."""
    return [sys.executable, "-c", script + "from workbench.cli import main\nsys.exit(main(sys.argv[1:]))\n",
            *_cmd(study, out, *extra)[3:]]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reliability")
    study = folder / "small.toml"
    study.write_text(SMALL)
    t0 = time.time()
    ref = subprocess.run(_cmd(study, folder / "reference", "--json"), capture_output=True, text=True, timeout=600)
    assert ref.returncode == 0, ref.stderr
    return folder, study, json.loads(ref.stdout)["front"], time.time() - t0


def _archive_is_sound(path: Path) -> int:
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:  # killed while the archive was being created: an empty archive (all tables or none)
            return 0
        assert {"meta", "fidelities", "evaluations", "generations"} <= tables
        n, unique = db.execute("SELECT COUNT(*), COUNT(DISTINCT fidelity_id || ':' || design_key) "
                               "FROM evaluations").fetchone()
        assert n == unique  # no duplicate evaluation
        for design, rms, f1, f2, f3 in db.execute("SELECT design, rms, F1, F2, F3 FROM evaluations"):
            assert len(json.loads(design)) == 6 and "z" in json.loads(rms)  # no partial record
            assert all(math.isfinite(v) for v in (f1, f2, f3))
        return n


# SIGKILLs this process at a named point of the study's archive: before or after the n-th call of one
# of its methods (the archive claimed; a batch evaluated but not stored, or stored; a generation recorded).
KILL_AT = """
import os, signal, sys
import workbench.archive as archive
method, when, nth = {method!r}, {when!r}, {nth}
original, calls = getattr(archive.Archive, method), []
def killing(self, *args, **kwargs):
    calls.append(1)
    if when == "before" and len(calls) == nth:
        os.kill(os.getpid(), signal.SIGKILL)
    out = original(self, *args, **kwargs)
    if when == "after" and len(calls) == nth:
        os.kill(os.getpid(), signal.SIGKILL)
    return out
setattr(archive.Archive, method, killing)
"""
#: Where a kill can leave the archive: claimed and empty; the first evaluations done, none stored; a
#: batch stored mid-generation; a generation just recorded; the next one's record about to be written.
KILL_POINTS = [("_claim", "after", 1), ("store", "before", 1), ("store", "after", 2), ("record_generation", "after", 1),
               ("record_generation", "before", 3)]


@pytest.mark.slow
@pytest.mark.parametrize("method, when, nth", KILL_POINTS)
def test_sigkill_at_a_named_point_then_resume(small, method, when, nth):
    # Killed at a named point (deterministic, whatever the machine's speed), the archive is sound and the
    # same command resumes to the uninterrupted front.
    folder, study, reference_front, _ = small
    out = folder / f"killed-{method}-{when}-{nth}"
    proc = subprocess.run(_cmd_through(KILL_AT.format(method=method, when=when, nth=nth), study, out),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL, proc.stderr  # it was killed there, not finished
    stored = _archive_is_sound(out / "archive.sqlite")
    if (method, when) == ("store", "before") or method == "_claim":
        assert stored == 0  # nothing evaluated was stored yet (x_R's record comes through store too)
    again = subprocess.run(_cmd(study, out, "--json"), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["front"] == reference_front
    _archive_is_sound(out / "archive.sqlite")


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_with_a_resume_message(small):
    folder, study, reference_front, wall = small
    # The study runs about 1.4 s after its archive appears. Should a loaded machine finish it
    # before the Ctrl-C (its outputs then are complete, said so), interrupt the next run sooner.
    for delay in (0.3, 0.1, 0.0):
        out = folder / f"interrupted-{delay}"
        proc = subprocess.Popen(_cmd(study, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        archive = out / "archive.sqlite"
        deadline = time.time() + 60
        while time.time() < deadline and not archive.exists():
            time.sleep(0.02)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        finished = proc.returncode == 0 or (proc.returncode == 130 and "are complete" in err)
        if not finished:
            break
        assert "Traceback" not in err, err
    assert proc.returncode == 130, err
    assert "Run the same command again to resume" in err and "Traceback" not in err
    _archive_is_sound(archive)
    again = subprocess.run(_cmd(study, out, "--json"), capture_output=True, text=True, timeout=600)
    assert json.loads(again.stdout)["front"] == reference_front


def test_an_error_a_library_makes_of_a_ctrl_c_is_reported_as_the_interruption(monkeypatch, capsys):
    import workbench.cli as cli

    def swallowing(args):  # what CasADi's typemaps do: the KeyboardInterrupt becomes a TypeError, unchained
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)  # the handler raises in here
        except KeyboardInterrupt:
            pass
        raise TypeError("Implicit conversion of symbolic CasADi type to numeric matrix not supported.")

    monkeypatch.setitem(cli.COMMANDS, "modal", swallowing)
    assert cli_exit(["modal"]) == 130
    assert capsys.readouterr().err == "workbench: interrupted\n"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # main restored Python's own
    monkeypatch.setitem(cli.COMMANDS, "modal", lambda args: 1 / 0)
    assert cli_exit(["modal"]) == 1  # without a Ctrl-C, the same kind of failure is an internal error
    assert "internal error: ZeroDivisionError" in capsys.readouterr().err


def test_a_ctrl_c_a_finalizer_dropped_still_interrupts_the_command(monkeypatch, capsys):
    import gc
    import workbench.cli as cli

    class Finalized:  # like llvmlite's ObjectRef, whose __del__ runs while numba compiles
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)  # the handler raises in here; Python drops it as "Exception ignored in"

    steps = []

    def command(args):
        Finalized()
        gc.collect()
        for k in range(500):  # 5 s of ordinary work, where the Ctrl-C must arrive after all
            steps.append(k)
            time.sleep(0.01)
        return 0

    monkeypatch.setitem(cli.COMMANDS, "modal", command)
    assert cli_exit(["modal"]) == 130
    assert len(steps) < 500  # stopped during the work, not after it
    assert capsys.readouterr().err == "workbench: interrupted\n"  # no "Exception ignored" traceback
    assert sys.unraisablehook is not cli._on_unraisable  # main put the previous hook back


# A command that prints, then is interrupted while an object with a finalizer is alive (as
# llvmlite's, left half-closed by the interrupt, which freed its LLVM object a second time at exit);
# while it cleans up after the interrupt, the garbage collector finalizes another such object, whose
# finalizer raises (as llvmlite's detach did). With "calm" as argument, the same without a Ctrl-C.
FINALIZERS_AROUND_AN_INTERRUPT = """
import atexit, gc, os, signal, sys, time
import workbench.cli as cli
class Fragile:
    def __del__(self):
        sys.stderr.write("finalized at exit\\n")
class Broken:
    def __del__(self):
        raise AttributeError("'PassBuilder' object has no attribute '_as_parameter_'")
def command(args):
    cli.KEEP = Fragile()
    print("printed before the interrupt")  # stdout is a pipe: block-buffered, flushed only at exit
    atexit.register(lambda: sys.stderr.write("atexit ran\\n"))
    try:
        if mode != "calm":
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
    finally:
        broken = Broken()
        broken.cycle = broken  # freed by the garbage collector, not by reference counting
        del broken
        gc.collect()
    return 0
cli.COMMANDS["modal"] = command
mode = sys.argv[-1]
sys.argv = ["workbench", "modal"]
cli.run()
"""


def test_after_a_ctrl_c_no_finalizer_runs_or_complains():
    proc = subprocess.run([sys.executable, "-c", FINALIZERS_AROUND_AN_INTERRUPT], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 130
    assert proc.stdout == "printed before the interrupt\n"  # flushed before leaving
    assert proc.stderr == "workbench: interrupted\natexit ran\n"  # atexit callbacks run, no finalizer output
    calm = subprocess.run([sys.executable, "-c", FINALIZERS_AROUND_AN_INTERRUPT, "calm"], capture_output=True,
                          text=True, timeout=60)
    assert calm.returncode == 0  # without a Ctrl-C: a normal exit, and a failing finalizer is reported
    assert "Exception ignored" in calm.stderr and "AttributeError" in calm.stderr and "atexit ran" in calm.stderr


# Sends this process a SIGINT from inside numba's import, at the moment numba's C extension loads
# its sibling module: the window where numba turns a KeyboardInterrupt into an ImportError.
INTERRUPT_NUMBA_IMPORT = """
import os, signal, sys
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "numba._devicearray":
            os.kill(os.getpid(), signal.SIGINT)
sys.meta_path.insert(0, Interrupt())
"""


# Sends this process a SIGINT from inside a garbage-collector callback, at the first collection
# after the study's archive appears: Python drops a KeyboardInterrupt raised there, as it did
# one raised in llvmlite's ObjectRef.__del__ while numba compiled (the CI failure of stop 23).
INTERRUPT_IN_A_FINALIZER = """
import gc, os, signal, sys
from pathlib import Path
archive = Path(sys.argv[sys.argv.index("--out") + 1]) / "archive.sqlite"
def interrupt(phase, info):
    if phase == "start" and archive.exists():
        gc.callbacks.remove(interrupt)
        os.kill(os.getpid(), signal.SIGINT)
gc.callbacks.append(interrupt)
"""


@pytest.mark.parametrize("where, script", [("in-numba-import", INTERRUPT_NUMBA_IMPORT),
                                           ("in-a-finalizer", INTERRUPT_IN_A_FINALIZER)])
@pytest.mark.slow
def test_a_ctrl_c_where_a_library_or_python_mishandles_it_stops_the_study_with_a_resume_message(small, where, script):
    folder, study, reference_front, _ = small
    out = folder / f"interrupted-{where}"
    proc = subprocess.run(_cmd_through(script, study, out), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 130, proc.stderr
    assert "Run the same command again to resume" in proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr
    again = subprocess.run(_cmd(study, out, "--json"), capture_output=True, text=True, timeout=600)
    assert json.loads(again.stdout)["front"] == reference_front


# The first process of a study (run by _cmd_through), held at its first evaluation (its archive open and locked) until
# the file named by WORKBENCH_TEST_GO exists: the second process then certainly meets it running.
HELD_AT_THE_FIRST_EVALUATION = """
import os, sys, time
from pathlib import Path
import workbench.studyeval as studyeval
go, evaluate = Path(os.environ["WORKBENCH_TEST_GO"]), studyeval.evaluate
def held(*args, **kwargs):
    deadline = time.time() + 120
    while not go.exists() and time.time() < deadline:
        time.sleep(0.01)
    return evaluate(*args, **kwargs)
studyeval.evaluate = held
"""


def _held_run(study: Path, out: Path, go: Path) -> subprocess.Popen:
    """``workbench optimize --json`` held at its first evaluation until ``go`` exists, returned once it holds
    its archive's lock."""
    first = subprocess.Popen(_cmd_through(HELD_AT_THE_FIRST_EVALUATION, study, out, "--json"), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env={**os.environ, "WORKBENCH_TEST_GO": str(go)})
    lock = out / "archive.sqlite.lock"
    deadline = time.time() + 60
    while time.time() < deadline and not (lock.exists() and lock.read_text().strip()):
        time.sleep(0.02)
    return first


def test_a_second_process_on_the_same_study_is_refused(small):
    folder, study, reference_front, _ = small
    out, go = folder / "concurrent", folder / "concurrent-go"
    first = _held_run(study, out, go)
    second = subprocess.run(_cmd(study, out), capture_output=True, text=True, timeout=600)
    go.touch()
    out_first, err_first = first.communicate(timeout=600)
    assert second.returncode == 2, second.stderr
    assert f"no other workbench process is using (held by pid {first.pid})" in second.stderr
    assert "Traceback" not in second.stderr
    assert first.returncode == 0, err_first
    assert json.loads(out_first)["front"] == reference_front  # the refusal changed nothing for the first
    _archive_is_sound(out / "archive.sqlite")


def test_force_never_takes_a_running_studys_folder_and_resumes_the_same_study(small):
    """Issue 40, item 1: while a study runs, --force with another configuration on its folder is refused, naming
    the holder's pid, and moves nothing; the first run finishes with the reference front. Afterwards --force
    with the same study resumes its folder (nothing moved aside, nothing computed again)."""
    folder, study, reference_front, _ = small
    other = folder / "other.toml"
    other.write_text(SMALL.replace("seed = 5", "seed = 6"))  # another configuration: the optimizer's seed
    out, go = folder / "forced", folder / "forced-go"
    first = _held_run(study, out, go)
    second = subprocess.run(_cmd(other, out, "--force"), capture_output=True, text=True, timeout=600)
    go.touch()
    out_first, err_first = first.communicate(timeout=600)
    assert second.returncode == 2 and f"held by pid {first.pid}" in second.stderr, second.stderr
    assert not [p for p in folder.iterdir() if p.name.startswith("forced.old-")]
    assert first.returncode == 0, err_first
    assert json.loads(out_first)["front"] == reference_front
    again = subprocess.run(_cmd(study, out, "--force", "--json"), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    summary = json.loads(again.stdout)
    assert summary["front"] == reference_front and "moved the previous study folder" not in again.stderr
    assert summary["evaluations"]["computed_this_run"]["time_realizations"] == 0
    assert not [p for p in folder.iterdir() if p.name.startswith("forced.old-")]


def test_a_folder_with_other_files_is_never_overwritten(tmp_path, small):
    _, study, _, _ = small
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my work")
    proc = subprocess.run(_cmd(study, out), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2 and "--force" in proc.stderr
    assert (out / "notes.txt").read_text() == "my work"
    forced = subprocess.run(_cmd(study, out, "--force"), capture_output=True, text=True, timeout=600)
    assert forced.returncode == 0
    moved = [p for p in tmp_path.iterdir() if p.name.startswith("mine.old-")]
    assert len(moved) == 1 and (moved[0] / "notes.txt").read_text() == "my work"


def test_no_module_unpickles_or_evaluates():
    # Safe files: nothing in the package loads pickles or evaluates text.
    for path in list((ROOT / "workbench").rglob("*.py")) + list((ROOT / "surrogates").rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert not any(n.split(".")[0] in ("pickle", "dill", "joblib", "shelve", "marshal") for n in names), path
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in ("eval", "exec"), f"{path}:{node.lineno}"


# -- outputs read back ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def written_study(tmp_path_factory, small_result):
    import dataclasses

    from workbench.output import write_study
    out = tmp_path_factory.mktemp("written")
    write_study(dataclasses.replace(small_result, out=out), figures=False)
    return out


def _paths(node, prefix=()):
    """Every path into a JSON document (containers and leaves)."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _replaced(doc, path, value):
    if not path:
        return value
    doc = json.loads(json.dumps(doc))
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return doc


JSON_VALUES = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True, allow_infinity=True),
                        st.text(max_size=4), st.lists(st.integers(), max_size=2),
                        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_hand_edited_output_is_named_never_an_internal_error(written_study, tmp_path_factory, data):
    # A value anywhere in summary.json or study.json replaced by any JSON value: either the folder
    # still reads as a valid study (finite front) or InputError names the file and the key.
    import shutil

    from workbench.output import load_study_output
    name = data.draw(st.sampled_from(["summary.json", "study.json"]))
    doc = json.loads((written_study / name).read_text())
    paths = list(_paths(doc))
    path = paths[data.draw(st.integers(0, len(paths) - 1))]
    folder = tmp_path_factory.mktemp("edited")
    for f in ("summary.json", "study.json"):
        shutil.copy(written_study / f, folder / f)
    (folder / name).write_text(json.dumps(_replaced(doc, path, data.draw(JSON_VALUES))))
    try:
        saved = load_study_output(folder)
    except InputError as exc:
        assert name in str(exc) or "STUDY_OUT_DIR" in str(exc), str(exc)
        return
    assert np.all(np.isfinite(saved.front_X)) and np.all(saved.front_X > 0) and np.all(np.isfinite(saved.front_F))


def test_refine_on_a_broken_summary_exits_2_naming_the_file_and_key(written_study, tmp_path, capsys):
    import shutil
    shutil.copy(written_study / "study.json", tmp_path / "study.json")
    (tmp_path / "summary.json").write_text('{"front": "x"}')
    assert main(["refine", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "summary.json: front" in err[0] and "internal error" not in err[0]
    (tmp_path / "summary.json").write_text('{"front": [{"design": {"k_seat": "soft"}}]}')
    assert main(["refine", str(tmp_path)]) == 2
    assert "front[0].design" in capsys.readouterr().err


# -- inputs too big for the machine -----------------------------------------------------------------

def test_work_that_cannot_fit_in_memory_is_refused_with_the_estimate(tmp_path, capsys):
    assert main(["evaluate", "--realizations", "100000000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "realizations = 100000000" in err[0] and "GiB" in err[0]
    study = tmp_path / "big.toml"
    study.write_text('[study]\nname = "big"\n[fidelity]\nmethod = "frequency"\n'
                     '[optimizer]\npopulation = 100000000\ngenerations = 3\n')
    assert main(["optimize", str(study), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "optimizer.population" in err[0] and "GiB" in err[0]
    assert not (tmp_path / "out").exists()  # refused before anything was written


@pytest.mark.slow
def test_a_long_evaluate_shows_progress_and_stops_cleanly_on_ctrl_c():
    cmd = [sys.executable, "-m", "workbench", "evaluate", "--realizations", "20000"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(6)  # started, the bar running (estimated at about 24 s)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err
    assert "realization" in err and "%" in err and out == ""  # tqdm's bar on stderr, nothing on stdout
    quiet = subprocess.run(cmd[:-1] + ["1500", "--no-progress"], capture_output=True, text=True, timeout=120)
    assert quiet.returncode == 0 and "%|" not in quiet.stderr


# -- damaged archives and full disks ----------------------------------------------------------------

TINY = ('[study]\nname = "tiny"\n[fidelity]\nmethod = "frequency"\n[optimizer]\npopulation = 8\n'
        'generations = 4\nseed = 5\n[designs_of_interest]\nrealizations = 2\n')


def _same_front(a: list, b: list) -> bool:
    """The same front to rounding: a design recomputed after a salvage runs in another batch
    composition, whose BLAS products can round the last bit differently (1e-12 is far above that
    and far below any value a damaged byte would leave)."""
    flat = lambda front: np.array([[*p["design"].values(), *p["objectives"].values()] for p in front])  # noqa: E731
    return len(a) == len(b) and np.allclose(flat(a), flat(b), rtol=1e-12, atol=0)


def _optimize(study: Path, out: Path, capsys) -> tuple[int, dict | None, str]:
    code = main(["optimize", str(study), "--out", str(out), "--no-progress", "--no-figures", "--json"])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 else None), captured.err


@pytest.fixture(scope="module")
def tiny_reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tiny")
    study = folder / "tiny.toml"
    study.write_text(TINY)
    code = main(["optimize", str(study), "--out", str(folder / "reference"), "--no-progress", "--no-figures"])
    assert code == 0
    return study, folder / "reference", json.loads((folder / "reference" / "summary.json").read_text())["front"]


@pytest.mark.slow
def test_seeded_damage_is_detected_or_salvaged_never_used(tiny_reference, tmp_path, capsys):
    # 24 trials: 8 KiB zeroed at a random page, or one random bit flipped, anywhere in the file.
    # Each ends with the uncorrupted front (damage in free space, or salvaged and resumed) or a
    # one-line refusal (exit 2); never an internal error, never a front from a corrupted value.
    import random
    import shutil
    capsys.readouterr()  # what the fixture printed
    study, reference, front = tiny_reference
    rng = random.Random(18)
    size = (reference / "archive.sqlite").stat().st_size
    outcomes = {"unharmed": 0, "salvaged": 0, "refused": 0}
    for trial in range(24):
        out = tmp_path / f"trial{trial}"
        shutil.copytree(reference, out)
        data = bytearray((out / "archive.sqlite").read_bytes())
        if trial % 2 == 0:
            start = rng.randrange(0, size // 4096) * 4096
            data[start:start + 8192] = bytes(min(8192, size - start))
        else:
            byte = rng.randrange(size)
            data[byte] ^= 1 << rng.randrange(8)
        (out / "archive.sqlite").write_bytes(bytes(data))
        code, summary, err = _optimize(study, out, capsys)
        if code == 0:
            assert _same_front(summary["front"], front), f"trial {trial}: a front from a damaged archive"
            outcomes["unharmed"] += 1
            continue
        last = err.strip().splitlines()[-1]  # after at most the "resuming from ..." log line
        assert code == 2 and last.startswith("workbench: error: archive") and "Traceback" not in err, (trial, err)
        assert main(["archive", "check", str(out)]) == 2
        salvaged = main(["archive", "salvage", str(out)])
        capsys.readouterr()
        if salvaged != 0:
            outcomes["refused"] += 1  # the study's own record is unreadable: nothing to salvage
            continue
        code, summary, err = _optimize(study, out, capsys)
        assert code == 0 and _same_front(summary["front"], front), (trial, err)
        assert main(["archive", "check", str(out)]) == 0
        capsys.readouterr()
        outcomes["salvaged"] += 1
    capsys.readouterr()
    assert outcomes["salvaged"] >= 5, outcomes  # the salvage path is exercised, not only refusals


def test_salvaging_a_sound_archive_changes_nothing(tiny_reference, tmp_path, capsys):
    """Issue 40, item 11: `archive salvage` on a healthy archive renamed it .damaged-... and called it the damaged
    file. Now it says the archive is sound and leaves the folder byte for byte as it was."""
    import shutil
    capsys.readouterr()
    out = tmp_path / "sound"
    shutil.copytree(tiny_reference[1], out)
    def files():  # SQLite's own lock and journal index files (-shm, -wal: made by any reader) aside
        return {p.name: p.read_bytes() for p in out.iterdir()
                if p.is_file() and not p.name.endswith((".lock", "-shm", "-wal"))}
    before = files()
    assert main(["archive", "salvage", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "is sound" in printed and "nothing changed" in printed, printed
    assert files() == before and "archive.sqlite" in before


def test_a_full_disk_ends_cleanly_and_the_study_resumes(tiny_reference, tmp_path, monkeypatch, capsys):
    import sqlite3

    import workbench.archive
    capsys.readouterr()
    study, reference, front = tiny_reference
    pages = (reference / "archive.sqlite").stat().st_size // 4096
    real = sqlite3.connect

    def small_disk(*args, **kwargs):  # SQLite's max_page_count stands for a full filesystem
        db = real(*args, **kwargs)
        db.execute(f"PRAGMA max_page_count = {max(3, pages // 2)}")
        return db
    monkeypatch.setattr(workbench.archive.sqlite3, "connect", small_disk)
    out = tmp_path / "full"
    code, _, err = _optimize(study, out, capsys)
    assert code == 4, err
    last = err.strip().splitlines()[-1]  # after the study's estimate line
    assert "disk is full" in last and "kept" in last and "free some space" in last and "Traceback" not in err
    monkeypatch.setattr(workbench.archive.sqlite3, "connect", real)
    with sqlite3.connect(out / "archive.sqlite") as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    code, summary, err = _optimize(study, out, capsys)
    assert code == 0 and _same_front(summary["front"], front), err


@pytest.fixture(scope="module")
def surrogate_text():
    from surrogates.gp import SurrogateModel
    from workbench.vehicle import PAPER_BOUNDS
    rng = np.random.default_rng(3)
    lo, hi = np.array(PAPER_BOUNDS.lower), np.array(PAPER_BOUNDS.upper)
    X = lo + rng.random((12, 6)) * (hi - lo)
    Y = np.column_stack([X[:, 0] / 3e4, X[:, 1] / 2e3, X[:, 2] / 5e2]) + rng.normal(0, 1e-3, (12, 3))
    return SurrogateModel(lo, hi, n_restarts=0, random_state=0).fit(X, Y).to_json()


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_a_hand_edited_surrogate_file_is_refused_or_predicts_finitely(surrogate_text, data):
    # surrogate.json is read back by later processes (no pickle): any value anywhere replaced by any
    # JSON value is either refused by SurrogateFileError (an InputError: exit 2) or still predicts
    # finite values.
    from surrogates.gp import SurrogateFileError, SurrogateModel
    doc = json.loads(surrogate_text)
    paths = list(_paths(doc))
    path = paths[data.draw(st.integers(0, len(paths) - 1))]
    text = json.dumps(_replaced(doc, path, data.draw(JSON_VALUES)))
    try:
        model = SurrogateModel.from_json(text, source="surrogate.json")
    except SurrogateFileError:
        return
    mean, std = model.predict(np.array(model.X_[:2]) if hasattr(model, "X_") else json.loads(text)["X"][:2])
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(std))


@pytest.fixture(scope="module")
def refined_folder(small_result, tmp_path_factory):
    import dataclasses

    from workbench.output import write_refinement, write_study
    from workbench.refine import refine_front
    out = tmp_path_factory.mktemp("refined")
    result = dataclasses.replace(small_result, out=out)
    write_study(result, figures=False)
    refinement = refine_front(result.study, result.front_X, result.front_F, points=2, realizations=3)
    write_refinement(out, refinement, figure=False)
    return out


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_hand_edited_refinement_is_named_never_a_crash(refined_folder, tmp_path_factory, data):
    # refined.json, which the design-session notebook reads back: any value anywhere replaced by any
    # JSON value is read as a valid refinement or refused with the file and the key.
    import shutil

    from workbench.output import load_refinement
    doc = json.loads((refined_folder / "refined.json").read_text())
    assert load_refinement(refined_folder) == doc  # the file as written reads back whole
    paths = list(_paths(doc))
    path = paths[data.draw(st.integers(0, len(paths) - 1))]
    folder = tmp_path_factory.mktemp("edited-refined")
    shutil.copy(refined_folder / "refined.json", folder / "refined.json")
    (folder / "refined.json").write_text(json.dumps(_replaced(doc, path, data.draw(JSON_VALUES))))
    try:
        loaded = load_refinement(folder)
    except InputError as exc:
        assert "refined.json" in str(exc), str(exc)
        return
    for p in loaded["points"]:  # what the notebook formats is there and numeric
        for side in ("start", "refined"):
            assert all(math.isfinite(v) for v in p["time_objectives"][side].values())
