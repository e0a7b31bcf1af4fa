"""Shared fixtures: the paper's reference values and one 50-realization evaluation of x_R."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from workbench.objectives import evaluate
from workbench.reference import paper_data
from workbench.vehicle import Design

SPEC_REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "spec" / "reference.json"


@pytest.fixture(scope="session")
def paper() -> dict:
    """Fossati et al. (2019) reference values, as packaged in workbench/data."""
    return paper_data()


@pytest.fixture(scope="session")
def spec_reference() -> dict:
    if not SPEC_REFERENCE.exists():
        pytest.skip("shared/spec/reference.json is not beside this checkout")
    return json.loads(SPEC_REFERENCE.read_text())


@pytest.fixture(scope="session")
def xr_evaluation():
    """x_R, 50 realizations, seed 1, periodic start: the acceptance settings of the foundation issue."""
    return evaluate(Design.reference(), realizations=50, seed=1)


@pytest.fixture(scope="session")
def xr_evaluation_rest():
    return evaluate(Design.reference(), realizations=50, seed=1, initial="rest")



@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """The paper study run once from the CLI, as the README's main job runs it: (out_dir, summary)."""
    root = Path(__file__).resolve().parents[1]
    out = tmp_path_factory.mktemp("paper") / "out"
    proc = subprocess.run([sys.executable, "-m", "workbench", "optimize", str(root / "studies" / "paper.toml"),
                           "--out", str(out), "--json", "--no-progress"], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout)
