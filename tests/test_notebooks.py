"""The notebooks run headless as users run them, with ``jupyter nbconvert --execute`` (every one)
and with papermill (03, whose widget cell stalled), with no environment variable: their small
settings are the papermill parameter ``FAST`` (marker: notebooks)."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="install the lab extra: pip install '.[test,lab]'")
papermill = pytest.importorskip("papermill", reason="install the lab extra: pip install '.[test,lab]'")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
#: The widget notebooks: the headless stall was in a widget panel's cell (issue 27), 4 runs in 10.
WIDGETS = ["03_design_session", "04_what_if"]
#: Headless runs of notebook 03 in the stress test (marker ``stress``, run on demand: CONTRIBUTING.md), beside
#: the suite's one by nbconvert and one by papermill. Were the stall still as frequent as it was (0.4 a
#: run), six clean runs would happen with probability 0.6^6 = 4.7 %: the stress run would see it 95 times
#: in 100; the suite's two runs, 64 times in 100.
REPEATS = 5
#: Seconds per cell: the slowest takes about 10 s here; a stall fails fast, never waits out a timeout.
CELL_TIMEOUT = 120


def clean_env() -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("WORKBENCH_")}
    env["MPLBACKEND"] = "Agg"
    return env


def test_all_seven_notebooks_are_there_with_a_parameters_cell():
    assert [p.stem[:2] for p in NOTEBOOKS] == ["01", "02", "03", "04", "05", "06", "07"]
    for path in NOTEBOOKS:
        book = nbformat.read(path, as_version=4)
        params = [c for c in book.cells if "parameters" in c.metadata.get("tags", [])]
        assert len(params) == 1 and "FAST = False" in params[0].source, path.name
        text = path.read_text()
        assert "os.environ" not in text and "widgets.Output" not in text and "clear_output" not in text, path.name


def outputs(book) -> tuple[list, int]:
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    images = sum(1 for c in book.cells if c.cell_type == "code" for o in c.get("outputs", [])
                 if "image/png" in o.get("data", {}))
    return errors, images


@pytest.mark.slow
@pytest.mark.notebooks
def test_notebook_03_runs_with_papermill(tmp_path, monkeypatch):
    path = ROOT / "notebooks" / f"{WIDGETS[0]}.ipynb"
    for key in [k for k in os.environ if k.startswith("WORKBENCH_")]:
        monkeypatch.delenv(key)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    t0 = time.time()
    out = tmp_path / path.name
    papermill.execute_notebook(str(path), str(out), parameters={"FAST": True}, cwd=str(path.parent),
                               kernel_name="python3", progress_bar=False, execution_timeout=CELL_TIMEOUT)
    errors, images = outputs(nbformat.read(out, as_version=4))
    assert not errors
    assert images >= 1, "the notebook shows no figure"
    print(f"{path.name}: {time.time() - t0:.1f} s, {images} figures")


def fast_copy(path: Path, folder: Path, name: str) -> Path:
    """The notebook with its parameters cell set to FAST = True, as ``name``, where its relative paths resolve."""
    (folder / "notebooks").mkdir(exist_ok=True)
    if not (folder / "studies").exists():
        (folder / "studies").symlink_to(ROOT / "studies")
    book = json.loads(path.read_text())
    for cell in book["cells"]:
        if "parameters" in cell["metadata"].get("tags", []):
            cell["source"] = "FAST = True\n"
    copy = folder / "notebooks" / name
    copy.write_text(json.dumps(book))
    return copy


def _nbconvert(copies: list[Path], folder: Path) -> None:
    """Run the copies in one nbconvert process, as a user converts a folder of notebooks (the stall was
    seen with five notebooks in one nbclient process too): no error and a figure in each."""
    out = folder / "executed"
    proc = subprocess.run(
        [sys.executable, "-m", "jupyter", "nbconvert", "--to", "notebook", "--execute", *map(str, copies),
         "--output-dir", str(out), f"--ExecutePreprocessor.timeout={CELL_TIMEOUT}"],
        capture_output=True, text=True, cwd=copies[0].parent, env=clean_env(), timeout=CELL_TIMEOUT * 20)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for copy in copies:
        book = nbformat.read(out / copy.name, as_version=4)
        errors, images = outputs(book)
        assert not errors and images >= 1, copy.name
        # progress is a widget (tqdm.auto) or stdout, never a red stderr box; the Nyquist warning is said once, in
        # prose, where a notebook uses the paper's grid (issue 41, item 8)
        stderr = [o["text"] for cell in book.cells if cell.cell_type == "code" for o in cell.get("outputs", [])
                  if o.get("output_type") == "stream" and o.get("name") == "stderr"]
        assert not [t for t in stderr if "%|" in t or "NyquistWarning" in t], (copy.name, stderr)


@pytest.mark.slow
@pytest.mark.notebooks
def test_every_notebook_runs_with_nbconvert(tmp_path):
    _nbconvert([fast_copy(path, tmp_path, f"run0_{path.name}") for path in NOTEBOOKS], tmp_path)


@pytest.mark.slow
@pytest.mark.stress
@pytest.mark.notebooks
def test_notebook_03_never_stalls(tmp_path):
    # The widget notebook's headless stall (issue 27): REPEATS runs in one nbconvert process.
    _nbconvert([fast_copy(ROOT / "notebooks" / f"{WIDGETS[0]}.ipynb", tmp_path, f"run{k}_{WIDGETS[0]}.ipynb")
                for k in range(REPEATS)], tmp_path)


def test_notebooks_are_stored_without_outputs():
    for path in NOTEBOOKS:
        book = nbformat.read(path, as_version=4)
        for cell in book.cells:
            if cell.cell_type == "code":
                assert not cell.get("outputs") and cell.get("execution_count") is None, path.name
