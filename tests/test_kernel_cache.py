"""The compiled kernels' cache follows their sources: an edit to any kernel source, or to the element laws
the kernels compile, gives a new cache folder, so that no kernel runs code compiled from an older source
(numba itself checks only the file of each cached function, not the functions it inlines)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _cache_dir(package_parent: Path, env_cache: Path) -> str:
    env = {**os.environ, "PYTHONPATH": str(package_parent), "NUMBA_CACHE_DIR": str(env_cache)}
    proc = subprocess.run([sys.executable, "-c", "import workbench._numba as n; print(n.KERNEL_CACHE)"],
                          capture_output=True, text=True, env=env, cwd=package_parent, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def test_an_edit_to_a_kernel_source_moves_the_cache(tmp_path):
    copy = tmp_path / "src"
    shutil.copytree(ROOT / "workbench", copy / "workbench", ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    first = _cache_dir(copy, cache)
    assert Path(first).parent == cache and Path(first).name.startswith("numba-")
    assert _cache_dir(copy, cache) == first  # the same sources: the same folder (kept across runs)
    for source in ("elements.py", "kernels/laws.py", "objectives.py"):  # a law, a kernel, a frozen constant
        path = copy / "workbench" / source
        original = path.read_text()
        path.write_text(original + "\n# an edit\n")
        assert _cache_dir(copy, cache) != first, source
        path.write_text(original)
    (copy / "workbench" / "cli" / "main.py").write_text((copy / "workbench" / "cli" / "main.py").read_text() + "\n#\n")
    assert _cache_dir(copy, cache) == first  # a module no kernel is built from leaves the cache as it is


#: Run in a child: every compiled kernel once (workbench.evaluation.warm_up, the linear and the nonlinear
#: car) and then a road that is too large for the synthesis cache (writable inputs, where warm_up's are
#: read-only cached ones); prints the package's path and numba's cache hits and misses over every kernel.
_COUNT_COMPILES = """
import json, sys, warnings
import workbench, workbench.evaluation as ev
from workbench.profiles import SYNTHESIS_CACHE_VALUES
from workbench.road import Road
from workbench.settings import TimeFidelity
from workbench.vehicle import Design, Vehicle
from numba.core.registry import CPUDispatcher
ev.warm_up()
road = Road(duration=10.0, f_min=0.2, df=0.1)
many = SYNTHESIS_CACHE_VALUES // (4 * road.n_samples) + 1
warnings.simplefilter("ignore")
for vehicle in (Vehicle(), Vehicle(damper_ratio=2.0, tyre_contact="unilateral")):
    ev.evaluate(Design(), road=road, vehicle=vehicle, fidelity=TimeFidelity(realizations=many, seed=0,
                                                                             initial="rest"))
kernels = {f"{m}.{n}": obj for m, mod in list(sys.modules.items()) if m.startswith("workbench")
           for n, obj in vars(mod).items() if isinstance(obj, CPUDispatcher)}
print(json.dumps({"package": workbench.__file__,
                  "hits": {name: sum(k.stats.cache_hits.values()) for name, k in kernels.items()},
                  "misses": {name: sum(k.stats.cache_misses.values()) for name, k in kernels.items()},
                  "signatures": {name: len(k.signatures) for name, k in kernels.items()}}))
"""


def _start(package_parent: Path, cache: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(package_parent), "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.Popen([sys.executable, "-c", _COUNT_COMPILES], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, cwd=package_parent)


def _counts(proc: subprocess.Popen) -> dict:
    import json
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return json.loads(out)


@pytest.mark.slow
def test_one_compile_serves_every_copy_of_the_package(tmp_path):
    # Two copies of the package, as a CI run has them (the checkout pytest imports, and the copy pip
    # installed for the notebooks, subprocesses and Dask workers), started together on one fresh cache:
    # one process compiles every kernel, the other waits for each and loads it, compiling nothing.
    for name in ("first", "second"):
        shutil.copytree(ROOT / "workbench", tmp_path / name / "workbench", ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    procs = [_start(tmp_path / name, cache) for name in ("first", "second")]
    first, second = (_counts(proc) for proc in procs)
    assert first["package"] != second["package"]
    compiled = {name for counts in (first, second) for name, n in counts["misses"].items() if n}
    assert {"workbench.kernels.newton._newton_pairs", "workbench.kernels.recurrence._linear_pairs"} <= compiled
    for name in compiled:  # each compiled by one process only (the two may share the kernels out)
        assert first["misses"][name] + second["misses"][name] == 1, name
    for name in ("kernels.newton._newton_pairs", "kernels.recurrence._linear_pairs", "_synthesis._fold",
                 "kernels.recurrence.decay_steps"):  # and loaded by the other (the helpers they call are in them)
        assert first["hits"]["workbench." + name] + second["hits"]["workbench." + name] == 1, name
    # One signature a kernel, whether the road comes from the synthesis cache (read-only) or not: a second
    # would be a second compile of the same kernel. (The inlined helpers are compiled only inside their
    # callers: no signature of their own.)
    signatures = first["signatures"]
    assert all(n <= 1 for n in signatures.values()), signatures
    for kernel in ("kernels.newton._newton_pairs", "kernels.recurrence._linear_pairs", "_synthesis._fold",
                   "kernels.recurrence.decay_steps"):
        assert signatures["workbench." + kernel] == 1, kernel
