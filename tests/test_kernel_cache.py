"""The compiled kernels' cache follows their sources: an edit to any kernel source, or to the element laws
the kernels compile, gives a new cache folder, so that no kernel runs code compiled from an older source
(numba itself checks only the file of each cached function, not the functions it inlines)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cache_dir(package_parent: Path, env_cache: Path) -> str:
    env = {**os.environ, "PYTHONPATH": str(package_parent), "NUMBA_CACHE_DIR": str(env_cache)}
    proc = subprocess.run([sys.executable, "-c", "import workbench._numba as n; print(n.numba.config.CACHE_DIR)"],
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
