"""The README's code runs as written: its Python block as a script, its CLI commands' options."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


@pytest.mark.slow
def test_the_python_block_runs_as_a_script(tmp_path):
    pytest.importorskip("distributed", reason="install the dask extra: pip install '.[dask]'")
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert len(blocks) == 1
    script = tmp_path / "quick_start.py"
    script.write_text(blocks[0])
    before = sorted(p.name for p in ROOT.iterdir())
    # From the repository's top, as a user runs it (it names studies/paper-frequency.toml); the study runs
    # in memory, so the folder must be as it was.
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    assert sorted(p.name for p in ROOT.iterdir()) == before
    # the shapes the comment promises: (D, R, 8, n) (D, R, n) (D, R, 4, n)
    assert "(1, 3, 8, 5001) (1, 3, 5001) (1, 3, 4, 5001)" in out.stdout
    assert "Traceback" not in out.stderr
    # the two evaluations' frames (6 variables, 3 objectives, 3 variances) and the study's front (6, 3, 3 verified,
    # the designs of interest); the limit: the new entry point in at most 15 lines
    assert out.stdout.count("[2 rows x 12 columns]") == 2 and re.search(r"\[\d+ rows x 13 columns\]", out.stdout)
    assert len(blocks[0].strip().splitlines()) <= 15


def test_every_cli_command_of_the_readme_parses():
    # Each `.venv/bin/workbench ...` line of the README, parsed by the real parser (running them all
    # would take minutes; the quick-start commands are run by test_cli.py).
    from workbench.cli import build_parser
    text = README.replace("\\\n", " ")
    commands = re.findall(r"^\.venv/bin/workbench (.+?)(?:\s+#.*)?$", text, flags=re.M)
    assert len(commands) >= 8
    parser = build_parser()
    for line in commands:
        parser.parse_args(shlex.split(line))  # as the shell splits it (quotes kept together)
