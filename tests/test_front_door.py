"""``import workbench as wb``: every documented name answers, whatever was imported before it, and tab
completion offers it (``dir(wb)``)."""

from __future__ import annotations

import importlib
import pkgutil
import re
import types
from pathlib import Path

import warnings

import numpy as np

import workbench as wb
from workbench.errors import SensitivityWarning

ROOT = Path(__file__).resolve().parents[1]
#: The names of ``wb`` that are subpackages or modules on purpose.
MODULES = {"plotting", "lab", "parallel"}


def _import_every_submodule() -> None:
    for package in (wb, importlib.import_module("surrogates")):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            if not info.name.endswith("__main__"):
                importlib.import_module(info.name)


def test_every_documented_name_is_in_the_front_door_and_in_its_dir():
    documented = set()
    for doc in ("README.md", "docs/python.md"):
        documented |= set(re.findall(r"\bwb\.([A-Za-z_]\w*)", (ROOT / doc).read_text()))
    assert documented <= set(wb.__all__), documented - set(wb.__all__)
    assert set(wb.__all__) <= set(dir(wb))  # tab completion in JupyterLab lists dir()


def test_no_name_is_shadowed_by_a_submodule_imported_before_it():
    # Importing a submodule binds it on the package; a function of the same name behind __getattr__
    # was then hidden (wb.sensitivity was the module workbench.sensitivity, "not callable").
    _import_every_submodule()
    for name in wb.__all__:
        obj = getattr(wb, name)
        assert isinstance(obj, types.ModuleType) == (name in MODULES), name
        if name in wb._LAZY:
            assert obj is getattr(importlib.import_module(wb._LAZY[name]), name), name


def test_the_front_door_calls_answer_after_every_import():
    _import_every_submodule()
    study = wb.load_study(ROOT / "studies" / "paper.toml")
    with warnings.catch_warnings():  # 16 samples (16 × 8 designs) is a call, not an estimate: wide intervals
        warnings.simplefilter("ignore", SensitivityWarning)
        indices = wb.sensitivity(study, samples=16)
    assert indices.to_frame().shape[0] > 0
    time = wb.evaluate(wb.Design(), fidelity=wb.TimeFidelity(realizations=2, seed=1))
    freq = wb.evaluate(wb.Design(), fidelity=wb.FrequencyFidelity())
    assert np.all(np.isfinite(time.objectives())) and np.all(np.isfinite(freq.objectives()))
    assert wb.modal_analysis(wb.Design()).natural_frequencies.shape[-1] == 8
