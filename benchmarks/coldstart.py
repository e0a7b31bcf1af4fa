"""What a newcomer waits for on a fresh machine: each command in a fresh home with an empty kernel cache.

Each figure is one subprocess started with ``HOME`` set to a new empty folder (so numba's kernel cache,
matplotlib's font cache and every other per-user file start empty) and no ``NUMBA_CACHE_DIR``:

* ``warmup_s``: ``workbench warmup`` (every compiled kernel, compiled);
* ``warmup_warm_s``: the same command again in the same home (every kernel loaded from the cache);
* ``main_job_s``: the README's main job, ``workbench optimize studies/paper.toml``, into a fresh folder;
* ``first_nonlinear_evaluate_s``: the README's nonlinear ``workbench evaluate`` (stops, unilateral tyres,
  class D, 8 realizations).

The baseline, run the same way: ``python -c "import numba, casadi, scipy"``, the imports no command can skip
(``..._over_imports``). Targets (issue 38, this 2-core machine): 20 s, 2 s, 30 s and 20 s.

    python -m benchmarks --only coldstart --json
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The README's nonlinear evaluate (its command list), the first use of the Newton kernel.
NONLINEAR = ["evaluate", "--vehicle", "damper_ratio=3,bump_gap=0.03,bump_stiffness=1e5,tyre_contact=unilateral",
             "--road-class", "D", "--realizations", "8", "--json"]

TARGETS = {"warmup_s": 20.0, "warmup_warm_s": 2.0, "main_job_s": 30.0, "first_nonlinear_evaluate_s": 20.0}


def command() -> list[str]:
    """The installed ``workbench`` command beside this interpreter, as the README runs it; else ``-m``."""
    installed = Path(sys.executable).with_name("workbench")
    return [str(installed)] if installed.exists() else [sys.executable, "-m", "workbench"]


def _environment(home: Path) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "MPLCONFIGDIR") and not k.startswith("WORKBENCH_")}
    env["HOME"] = str(home)
    return env


def _wall(argv: list[str], home: Path, cwd: Path) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, env=_environment(home), capture_output=True, text=True, timeout=1800)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {proc.returncode}: {proc.stderr[-2000:]}")
    return elapsed


def run() -> dict:
    cli = command()
    out: dict = {"command": " ".join(cli)}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)

        def fresh(name: str) -> Path:
            home = tmp / name
            home.mkdir()
            return home
        imports = _wall([sys.executable, "-c", "import numba, casadi, scipy"], fresh("imports"), tmp)
        home = fresh("warmup")
        out["warmup_s"] = _wall(cli + ["warmup"], home, tmp)
        out["warmup_warm_s"] = _wall(cli + ["warmup"], home, tmp)
        out["main_job_s"] = _wall(cli + ["optimize", str(ROOT / "studies" / "paper.toml"), "--out", str(tmp / "paper"),
                                         "--no-progress"], fresh("main"), tmp)
        out["first_nonlinear_evaluate_s"] = _wall(cli + NONLINEAR, fresh("nonlinear"), tmp)
        shutil.rmtree(tmp / "paper", ignore_errors=True)
    out["imports_s"] = imports
    for name in TARGETS:
        out[name.removesuffix("_s") + "_over_imports"] = out[name] / imports
    out["targets_s"] = TARGETS
    out["met"] = {name: out[name] <= target for name, target in TARGETS.items()}
    return out
