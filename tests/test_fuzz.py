"""Fuzz tests (hypothesis): command lines built from the real parser's options, and study files built
from the real schema, with random, empty, huge and non-finite values.

Every command must end with status 0, 2, 3 or 4, never an internal error or a traceback, and write
nothing outside the output folder it was given. Every study file must load or be refused with a
StudyError. The budget is bounded for CI (``FUZZ_EXAMPLES``, default 40 command lines and 300 study
files, seed 20261218); docs/reliability.md records a longer run on this machine.
"""

from __future__ import annotations

import contextlib
import io
import os
import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from workbench.cli import build_parser, main
from workbench.errors import InputError
from workbench.schema import SCHEMA
from workbench.study import study_from_mapping

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "40"))
FUZZ_SEED = 20261218
#: Values an option may get: valid ones, empty ones, huge, tiny, negative, non-finite and text.
VALUES = ["", " ", "0", "-1", "1", "2", "3", "20", "3.5", "1e308", "-1e308", "1e-300", "nan", "inf", "-inf",
          "abc", "C", "D", "x_R", "k_seat=1e400", "k_seat=12000", "k_seat=", "=1", "b_r=0.25", "tyre_contact=maybe",
          "300@-0.6,0", "300@x", "hump:height=0.075,length=3.7,at=20", "pothole:depth=-1"]
#: Commands fuzzed, with options the fuzz leaves out (slow or outside the folder: optimize runs a whole study).
COMMANDS = {"modal": (), "evaluate": ("--dask", "--profile", "--conditions", "--dask-tls", "--no-progress"),
            "road": (), "sweep": ("--dask",), "compare-designs": (), "reference": ()}
_PARSER = build_parser()
_SUB = next(a for a in _PARSER._actions if a.dest == "command").choices


def _options(command: str) -> list:
    return [a for a in _SUB[command]._actions if a.option_strings and a.dest != "help"
            and a.option_strings[0] not in COMMANDS[command]]


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(sorted(COMMANDS)))
    argv = [command]
    positional = [a for a in _SUB[command]._actions if not a.option_strings and a.dest != "help"]
    for a in positional:
        n = draw(st.integers(1, 3)) if a.nargs == "+" else 1
        pool = (["x_R", "k_seat=9000", "k_front=12000,c_front=3000", "k_front=1e12", "", "zz"] if a.nargs == "+"
                else ["k_seat", "c_front", "k_rear", "", "zz"])
        argv += draw(st.lists(st.sampled_from(pool), min_size=n, max_size=n))
    if command == "sweep":  # its required range, drawn like any value
        argv += ["--from", draw(st.sampled_from(["8000", "0", "", "1e308"])),
                 "--to", draw(st.sampled_from(["20000", "-1", "nan", "9000"]))]
    options = [a for a in _options(command) if a.dest not in ("start", "stop")]
    for action in draw(st.lists(st.sampled_from(options), max_size=5, unique_by=lambda a: a.dest)):
        argv.append(action.option_strings[0])
        if action.nargs != 0:
            choices = list(action.choices) if action.choices else VALUES
            argv.append(draw(st.sampled_from(choices + ["", "1e308"])))
    if "--method" in argv and argv[argv.index("--method") + 1] == "time" and "--realizations" not in argv:
        argv += ["--realizations", "2"]  # the default 50 realizations is a second of work: kept short
    if command in ("evaluate", "compare-designs") and "--method" not in argv:
        argv += ["--realizations", draw(st.sampled_from(["1", "2", "", "-1", "1e308"]))]
    return argv


@pytest.mark.slow
@seed(FUZZ_SEED)
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                       HealthCheck.function_scoped_fixture])
@given(argv=command_lines())
def test_every_command_line_ends_cleanly(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in ROOT.iterdir())
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own refusals: one line and status 2
            code = exc.code
    text = err.getvalue()
    assert code in (0, 2, 3, 4), (argv, code, text[-2000:])
    assert "Traceback" not in text and "internal error" not in text, (argv, text[-2000:])
    assert sorted(p.name for p in ROOT.iterdir()) == before  # nothing written into the checkout


def _value(rng: random.Random, depth: int = 0):
    kind = rng.randrange(12 if depth < 3 else 9)
    return [lambda: rng.choice([0, -1, 1, 4, 20, 10**400 if False else 10**18]),
            lambda: rng.choice([0.0, -1.0, 1e308, 1e-300, float("inf"), float("nan"), 0.02, 50.0, 2.5]),
            lambda: rng.choice(["", " ", "C", "time", "frequency", "signed", "../x", "a/b", "<= 0.3", ">= -1",
                                "unilateral", "energy", "worst"]),
            lambda: rng.choice([True, False]),
            lambda: rng.choice([0.5, 7500, 22500, 3750]),
            lambda: [rng.choice([7500, 1e308, -1, 0]), rng.choice([22500, 1e308, 7500, "x"])],
            lambda: rng.choice(["D", "B", "periodic", "rest", "newmark", "exact"]),
            lambda: rng.randrange(-5, 50),
            lambda: rng.choice([0.06, 1e5, 0.04]),
            lambda: [_value(rng, depth + 1) for _ in range(rng.randrange(3))],
            lambda: {rng.choice(["mass", "x", "y", "name", "weight", "z"]): _value(rng, depth + 1)
                     for _ in range(rng.randrange(3))},
            lambda: [{"name": rng.choice(["a", "b", ""]), "weight": _value(rng, depth + 1)}]][kind]()


def _study(rng: random.Random) -> dict:
    raw = {"study": {"name": "fuzz"}, "fidelity": {"method": rng.choice(["time", "frequency"])},
           "optimizer": {"population": 4, "generations": 1}}
    for _ in range(rng.randrange(6)):
        section = rng.choice(list(SCHEMA) + ["condition", "nonsense"])
        if section == "condition":
            raw["condition"] = [{"name": rng.choice(["a", "b"]), "weight": _value(rng),
                                 rng.choice(["class", "speed", "payload", "dt", "x"]): _value(rng)}
                                for _ in range(rng.randrange(1, 3))]
            continue
        keys = list(SCHEMA.get(section, {"k": None})) + ["unknown"]
        raw.setdefault(section, {})
        if isinstance(raw[section], dict):
            raw[section][rng.choice(keys)] = _value(rng)
    return raw


@seed(FUZZ_SEED)
@settings(max_examples=int(os.environ.get("FUZZ_STUDIES", "300")), deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_every_study_file_loads_or_is_refused(n):
    raw = _study(random.Random(n))
    try:
        study_from_mapping(raw)
    except InputError:  # StudyError, naming the key path
        pass
