"""Study files the tests write: a small study of the paper's car, and shipped studies made small."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def small_study_text(name: str, *, method: str = "time", generations: int | None = None,
                     stall_generations: int | None = None, surrogate: dict | None = None) -> str:
    """A study of the paper's car and space on a 10 s road: 8 designs a generation (seed 5), one
    realization per design (seed 3) in the time domain, 4 for the designs of interest; ``surrogate``
    the keys of a ``[surrogate]`` table (strings quoted, booleans lower case)."""
    lines = ["[study]", f'name = "{name}"', "[road]", "duration = 10.0", "[fidelity]", f'method = "{method}"']
    if method == "time":
        lines += ["realizations = 1", "seed = 3"]
    lines += ["[optimizer]", "population = 8", "seed = 5"]
    lines += [f"generations = {generations}"] if generations is not None else []
    lines += [f"stall_generations = {stall_generations}"] if stall_generations is not None else []
    lines += ["[designs_of_interest]", "realizations = 4"]
    if surrogate:
        lines.append("[surrogate]")
        for key, value in surrogate.items():
            text = f'"{value}"' if isinstance(value, str) else str(value).lower() if isinstance(value, bool) else value
            lines.append(f"{key} = {text}")
    return "\n".join(lines) + "\n"


def shrunk_study(name: str, folder: Path, replacements: tuple[tuple[str, str], ...]) -> Path:
    """``studies/NAME`` with each (old, new) text replaced where it occurs and its output moved into
    ``folder``, written there: the same keys and conditions, made small enough for a test."""
    text = (ROOT / "studies" / name).read_text()
    for old, new in replacements:
        text = text.replace(old, new)
    path = folder / name
    path.write_text(text.replace('output = "out/', f'output = "{folder}/out-'))
    return path


def run_killed_and_resumed(study: Path, folder: Path, kill_after_generations, generations: int = 2) -> tuple[dict, dict]:
    """``workbench optimize STUDY`` run through, and run again SIGKILLed once its archive holds
    ``generations`` generations then resumed by the same command: both summaries (``--json``)."""
    import json
    import subprocess
    import sys
    cmd = [sys.executable, "-m", "workbench", "optimize", str(study), "--no-progress", "--no-figures", "--json"]
    ref = subprocess.run(cmd + ["--out", str(folder / "ref")], capture_output=True, text=True, timeout=600)
    assert ref.returncode == 0, ref.stderr
    proc = subprocess.Popen(cmd + ["--out", str(folder / "killed")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    kill_after_generations(proc, folder / "killed" / "archive.sqlite", generations)
    again = subprocess.run(cmd + ["--out", str(folder / "killed")], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    return json.loads(ref.stdout), json.loads(again.stdout)
