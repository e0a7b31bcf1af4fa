"""Golden values: every seeded engine and the paper study's front, at 1e-10, against tests/data/golden.json.

These are regression tests, not validation: the values are the workbench's own, recorded from a
run of this file as a script. They guard refactors and engine changes that must leave every
number as it was (the physics is validated by the other tests against the paper, the standard,
exact identities and second methods).

Regenerate a section, only when a change is meant to move its numbers (a corrected equation, a changed
default), and say why in the commit::

    python tests/test_golden.py --write engines          # or paper_study, signatures, or all

Each section records the environment it was computed in (the versions of Python, numpy, scipy, numba,
llvmlite and CasADi, the BLAS, the CPU); a failure prints the recorded and the current environments, so
that a difference of machine or library is told from a change of the method.

Tolerance: 1e-10 relative. The engines are deterministic on one machine (one BLAS thread in the
kernels, explicit seeds); 1e-10 admits reordered floating-point sums (the compiled kernels may
fuse a multiply and an add, about 1e-16 a step) and catches any change of the method, however
small: a change of F1 by 1e-8 relative fails (shown in test_a_changed_value_fails).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from workbench.settings import TimeFidelity

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).with_name("data") / "golden.json"
RTOL = 1e-10  # see the module docstring
DESIGNS = ({}, {"k_seat": 10000.0, "c_front": 3000.0, "k_rear": 12000.0})
NONLINEAR = {"b_r": 0.5, "damper_ratio": 3.0, "bump_gap": 0.06, "bump_stiffness": 1e5, "bump_stiffness_cubic": 5e7,
             "rebound_gap": 0.04, "rebound_stiffness": 2e5, "tyre_contact": "unilateral"}  # studies/nonlinear.toml


def _figures(ev) -> dict:
    """The numbers of an evaluation that the golden file keeps (means over realizations)."""
    out = {"objectives": ev.objectives().tolist(), "rms_z": ev.mean("rms_z").tolist(),
           "rms_stroke": ev.mean("rms_stroke").tolist()}
    var = ev.objective_variances()
    if var is not None:
        out["objective_variances"] = var.tolist()
    if ev.contacts is not None:
        out["airborne_fraction"] = ev.contacts.airborne_fraction.mean(axis=1).tolist()
        out["bump_fraction"] = ev.contacts.bump_fraction.mean(axis=1).tolist()
        out["peak_stop_force"] = ev.contacts.peak_stop_force.max(axis=1).tolist()
    return out


def compute_engines() -> dict:
    """Every seeded engine on two designs, and the frequency domain (deterministic)."""
    from workbench.evaluation import evaluate
    from workbench.frequency import frequency_evaluate
    from workbench.road import Road
    from workbench.vehicle import Design, Vehicle

    designs = [Design(**d) for d in DESIGNS]
    road = Road()  # the paper's grid: 50 s, one period of the road (the periodic engine needs whole periods)
    out = {}
    for engine in ("periodic", "recurrence", "compiled"):
        out[engine] = _figures(evaluate(designs, road=road,
                                        fidelity=TimeFidelity(realizations=3, seed=7, engine=engine)))
    out["compiled_rest"] = _figures(evaluate(designs, road=road,
                                             fidelity=TimeFidelity(realizations=2, seed=7, engine="compiled",
                                                                   initial="rest")))
    out["comfort"] = {"vdv": evaluate(designs, road=road, fidelity=TimeFidelity(realizations=2, seed=7), comfort=True)
                      .comfort.vdv.mean(axis=1).tolist()}
    nonlinear = Vehicle(**NONLINEAR)
    out["nonlinear"] = _figures(evaluate(designs, road=Road(road_class="D", speed=12.0, duration=10.0),
                                         vehicle=nonlinear, fidelity=TimeFidelity(realizations=2, seed=7)))
    out["frequency"] = {"objectives": frequency_evaluate(designs).objectives().tolist()}
    out["equivalent_linear"] = {"objectives": frequency_evaluate(
        designs, road=Road(road_class="D", speed=12.0), vehicle=nonlinear).objectives().tolist()}
    return out


def compute_paper_front(out: Path) -> dict:
    """The paper study (studies/paper.toml) as the README's main job runs it: its hypervolume and front."""
    proc = subprocess.run([sys.executable, "-m", "workbench", "optimize", str(ROOT / "studies" / "paper.toml"),
                           "--out", str(out), "--json", "--no-progress"], capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr)
    return figures_of_summary(json.loads(proc.stdout))


def compute_signatures() -> dict:
    """Each shipped study's archive signature and fidelity key: the keys its archive is found by."""
    from workbench.study import load_study
    out = {}
    for name in ("paper", "paper-frequency", "paper-surrogate", "speed-hump", "nonlinear", "nonlinear-surrogate"):
        study = load_study(ROOT / "studies" / f"{name}.toml")
        out[name] = {"signature": study.signature(), "fidelity_key": json.dumps(study.fidelity_key(), sort_keys=True)}
    return out


def figures_of_summary(summary: dict) -> dict:
    front = sorted(summary["front"], key=lambda p: tuple(p["objectives"].values()))
    return {"hypervolume": summary["hypervolume"]["value"],
            "front_objectives": [list(p["objectives"].values()) for p in front],
            "x_TP": list(summary["designs_of_interest"]["x_TP"]["objectives"].values())}


#: The sections of golden.json and what computes each (``--write SECTION``).
SECTIONS = ("engines", "paper_study", "signatures")


def environment() -> dict:
    """What the numbers may depend on besides the code: library versions, the BLAS and the CPU."""
    import platform
    from importlib.metadata import version

    import threadpoolctl
    blas = [{k: info.get(k) for k in ("internal_api", "version", "architecture")}
            for info in threadpoolctl.threadpool_info() if info.get("user_api") == "blas"]
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"python": platform.python_version(), "machine": platform.machine(), "cpu": cpu, "blas": blas,
            **{name: version(name) for name in ("numpy", "scipy", "numba", "llvmlite", "casadi")}}


def _compare_section(actual, golden: dict, section: str, *keys: str) -> None:
    """:func:`_compare` against ``golden[section][keys...]``; a failure says in which environments the
    numbers were recorded and computed."""
    expected = golden[section]
    for key in keys:
        expected = expected[key]
    try:
        _compare(actual, expected, ".".join((section, *keys)))
    except AssertionError as error:
        recorded = golden.get("environments", {}).get(section, "not recorded")
        raise AssertionError(f"{error}\nrecorded in: {json.dumps(recorded)}\ncomputed in: "
                             f"{json.dumps(environment())}") from None


def _compare(actual, expected, where: str) -> None:
    if isinstance(expected, dict):
        assert set(actual) == set(expected), f"{where}: keys {sorted(actual)} != {sorted(expected)}"
        for key in expected:
            _compare(actual[key], expected[key], f"{where}.{key}")
        return
    np.testing.assert_allclose(np.asarray(actual, dtype=float), np.asarray(expected, dtype=float), rtol=RTOL,
                               atol=0.0, err_msg=where)


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.fixture(scope="module")
def engines() -> dict:
    return compute_engines()


@pytest.mark.parametrize("engine", ["periodic", "recurrence", "compiled", "compiled_rest", "comfort", "nonlinear",
                                    "frequency", "equivalent_linear"])
def test_engine_golden_values(engines, golden, engine):
    _compare_section(engines[engine], golden, "engines", engine)


def test_paper_study_front_golden_values(paper_run, golden):
    _, summary = paper_run
    _compare_section(figures_of_summary(summary), golden, "paper_study")


def test_every_section_records_its_environment(golden):
    assert set(golden["environments"]) == set(SECTIONS)
    for section in SECTIONS:  # (a "note" may say how the entry was made)
        assert set(golden["environments"][section]) - {"note"} == set(environment()), section


def test_a_section_is_rewritten_alone(golden, tmp_path, monkeypatch, capsys):
    module = sys.modules[__name__]
    monkeypatch.setattr(module, "GOLDEN", tmp_path / "golden.json")
    module.GOLDEN.write_text(json.dumps(golden))
    monkeypatch.setattr(module, "compute_signatures", lambda: {"paper": {"signature": "new"}})
    write(["signatures"])
    data = json.loads(module.GOLDEN.read_text())
    assert data["signatures"] == {"paper": {"signature": "new"}}
    assert data["environments"]["signatures"] == environment()  # the writer's, without a note
    for section in ("engines", "paper_study"):
        assert data[section] == golden[section] and data["environments"][section] == golden["environments"][section]


def test_a_failure_names_both_environments(engines, golden):
    changed = json.loads(json.dumps(engines["compiled"]))
    changed["objectives"][0][0] *= 1.0 + 1e-8
    with pytest.raises(AssertionError, match="recorded in: .*numba.*\ncomputed in: .*numba"):
        _compare_section(changed, golden, "engines", "compiled")


def test_a_changed_value_fails(engines, golden):
    """The comparison catches a change of the paper problem's F1 by 1e-8 (relative)."""
    changed = json.loads(json.dumps(engines["compiled"]))
    changed["objectives"][0][0] *= 1.0 + 1e-8
    with pytest.raises(AssertionError):
        _compare(changed, golden["engines"]["compiled"], "compiled")


def write(sections: list[str]) -> None:
    """Recompute ``sections`` of golden.json and record their environment; the other sections stay."""
    import tempfile
    data = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
    data["source"] = "the workbench itself: python tests/test_golden.py --write SECTION (see that file's docstring)"
    environments = data.setdefault("environments", {})
    with tempfile.TemporaryDirectory() as tmp:
        compute = {"engines": compute_engines, "paper_study": lambda: compute_paper_front(Path(tmp) / "paper"),
                   "signatures": compute_signatures}
        for section in sections:
            data[section] = compute[section]()
            environments[section] = environment()
    data = {key: data[key] for key in ("source", "environments", *SECTIONS) if key in data}
    GOLDEN.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {', '.join(sections)} of {GOLDEN}")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--write" or sys.argv[2] not in (*SECTIONS, "all"):
        sys.exit(f"usage: python tests/test_golden.py --write {{{','.join(SECTIONS)},all}}   (rewrites that section "
                 "of tests/data/golden.json)")
    write(list(SECTIONS) if sys.argv[2] == "all" else [sys.argv[2]])
