"""Shared fixtures: the paper's reference values and one 50-realization evaluation of x_R."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from workbench.evaluation import evaluate
from workbench.paper import paper_data
from workbench.vehicle import Design
from workbench.settings import TimeFidelity


@pytest.fixture(scope="session", autouse=True)
def children_take_ctrl_c():
    """The suite's children get SIGINT's default disposition, as a terminal gives it, even when the suite
    itself was started with SIGINT ignored (in the background with '&', under nohup): an ignored SIGINT is
    inherited through exec, and the tests that send Ctrl-C to a child would see it ignored. A test that wants
    an ignored SIGINT in its child sets it there (tests/test_reliability_inputs.py)."""
    import signal
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield


@pytest.fixture(scope="session")
def independent() -> dict:
    """An independent implementation's figures for x_R (tests/data/independent_reference.json, with its source)."""
    return json.loads((Path(__file__).with_name("data") / "independent_reference.json").read_text())


@pytest.fixture(scope="session")
def paper() -> dict:
    """Fossati et al. (2019) reference values, as packaged in workbench/data."""
    return paper_data()


@pytest.fixture(scope="session")
def xr_evaluation():
    """x_R, 50 realizations, seed 1, periodic start: the acceptance settings of the foundation issue."""
    return evaluate(Design.reference(), fidelity=TimeFidelity(realizations=50, seed=1))


@pytest.fixture(scope="session")
def xr_evaluation_rest():
    return evaluate(Design.reference(), fidelity=TimeFidelity(realizations=50, seed=1, initial="rest"))



@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """The paper study run once from the CLI, as the README's main job runs it: (out_dir, summary)."""
    root = Path(__file__).resolve().parents[1]
    out = tmp_path_factory.mktemp("paper") / "out"
    proc = subprocess.run([sys.executable, "-m", "workbench", "optimize", str(root / "studies" / "paper.toml"),
                           "--out", str(out), "--json", "--no-progress"], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout)


@pytest.fixture(scope="session")
def small_result(tmp_path_factory):
    """A small time-domain study run once through the API: its StudyResult (x_TP exists)."""
    from workbench.optimize import run_study
    from workbench.study import load_study
    path = tmp_path_factory.mktemp("small") / "study.toml"
    path.write_text('[study]\nname = "small"\n[road]\nduration = 10.0\n[fidelity]\nmethod = "time"\n'
                    'realizations = 1\nseed = 3\n[optimizer]\npopulation = 8\ngenerations = 4\nseed = 5\n'
                    '[designs_of_interest]\nrealizations = 4\ncomfort_limit = 0.6\n')
    return run_study(load_study(path), out=path.parent / "out", progress=False, log=lambda m: None)


@pytest.fixture
def no_engines(monkeypatch):
    """Every analysis raises: a face (report, plotting, output) that computes would fail."""
    import workbench.evaluation
    import workbench.frequency
    import workbench.modal
    import workbench.timedomain
    import workbench.transfer

    def refuse(*args, **kwargs):
        raise AssertionError("a face ran an analysis")
    for module, name in ((workbench.evaluation, "evaluate"), (workbench.frequency, "frequency_evaluate"),
                         (workbench.timedomain, "simulate"), (workbench.modal, "modal_analysis"),
                         (workbench.transfer, "transfer_functions")):
        monkeypatch.setattr(module, name, refuse)


@pytest.fixture
def kill_after_generations():
    """``kill(proc, archive, n, signal_number=SIGKILL)``: signal a running ``workbench optimize`` once its
    archive holds n generations (or iterations), and wait for it."""
    import signal
    import sqlite3
    import time

    def kill(proc, archive: Path, generations: int, timeout: float = 300.0, signal_number=signal.SIGKILL) -> None:
        deadline = time.time() + timeout
        while time.time() < deadline:
            if archive.exists():
                try:
                    with sqlite3.connect(archive) as db:
                        if db.execute("SELECT COUNT(*) FROM generations").fetchone()[0] >= generations:
                            break
                except sqlite3.Error:
                    pass
            time.sleep(0.02)
        proc.send_signal(signal_number)
        proc.wait()
    return kill
