"""Study files: the paper study's settings, and errors that name the key path and the file."""

import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench.schema import StudyError
from workbench.study import load_study
from workbench.settings import Conventions

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "studies" / "paper.toml"


def test_paper_study_has_table_7_settings(paper):
    s = load_study(PAPER)
    t7 = paper["nsga2_table_7"]
    o = s.optimizer
    assert (o["population"], o["generations"]) == (t7["population"], t7["generations"])
    # One probability decides each child: crossover with p, else Gaussian mutation (MATLAB's
    # crossover fraction), so Table 7's mutation probability is 1 - p.
    assert o["crossover_probability"] == t7["crossover_probability"]
    assert 1 - o["crossover_probability"] == pytest.approx(t7["mutation_probability"], abs=1e-12)
    assert o["stall_generations"] == t7["max_stall_generations"] and o["tolerance"] == t7["function_tolerance"]
    assert s.road.road_class == "C" and s.road.speed == 20.0 and s.road.n_harmonics == 2820
    assert s.bounds.lower == tuple(paper["design_variables"]["lower"])
    assert s.vehicle.b_r == 0.5
    assert s.designs_of_interest["comfort_limit"] == 0.315 and s.designs_of_interest["stroke_limit_mm"] == 127


def write(tmp_path, text: str) -> Path:
    p = tmp_path / "study.toml"
    p.write_text(text)
    return p


BASE = """
[study]
name = "t"
[fidelity]
method = "frequency"
[optimizer]
population = 8
generations = 3
"""


@pytest.mark.parametrize("text, key", [
    (BASE + "[road]\nclas = 'C'\n", "road.clas"),
    (BASE + "[roads]\nclass = 'C'\n", "roads"),
    (BASE + "[road]\nspeed = 'fast'\n", "road.speed"),
    (BASE + "[road]\nspeed = -20\n", "road.speed"),
    (BASE + "[road]\nclass = 'Z'\n", "road.class"),
    (BASE + "[road]\ndt = 0\n", "road.dt"),
    (BASE + "[road]\nduration = 0.001\n", "road"),
    (BASE + "[design.bounds]\nk_seat = [22500, 7500]\n", "design.bounds.k_seat"),
    (BASE + "[design.bounds]\nk_seat = [7500]\n", "design.bounds.k_seat"),
    (BASE + "[design.bounds]\nk_sea = [1, 2]\n", "design.bounds.k_sea"),
    (BASE + "[design.reference]\nk_seat = 30000\n", "design.reference.k_seat"),
    (BASE + "[design.reference]\nc_seat = -1\n", "design.reference"),
    (BASE + "[vehicle]\nbody_mass = 0\n", "vehicle.body_mass"),
    (BASE + "[vehicle]\nwheelbase = 2.6\n", "vehicle.wheelbase"),
    (BASE.replace("population = 8", "population = 3"), "optimizer.population"),
    (BASE.replace("generations = 3", "generations = 0"), "optimizer.generations"),
    (BASE.replace("population = 8", "population = 8.5"), "optimizer.population"),
    (BASE.replace("population = 8", "population = true"), "optimizer.population"),
    (BASE.replace("method = \"frequency\"", "method = \"spectral\""), "fidelity.method"),
    (BASE + "[fidelity]\n", "TOML syntax"),
    (BASE.replace("generations = 3\n", ""), "optimizer.generations"),
    (BASE.replace('[study]\nname = "t"\n', ""), "study"),
    (BASE.replace('method = "frequency"', 'method = "time"\nrealizations = 0'), "fidelity.realizations"),
    (BASE + "[optimizer.extra]\n", "optimizer.extra"),
    ("this is = = not toml", "TOML syntax"),
])
def test_bad_study_files_name_the_key_and_the_file(tmp_path, text, key):
    path = write(tmp_path, text)
    with pytest.raises(StudyError) as err:
        load_study(path)
    message = str(err.value)
    assert key in message and str(path) in message, message
    assert isinstance(err.value, ValueError)


def test_missing_file(tmp_path):
    with pytest.raises(StudyError, match="an existing study file"):
        load_study(tmp_path / "nope.toml")


def test_loading_executes_nothing(tmp_path, monkeypatch):
    # A study file is data: strings that look like code stay strings, and loading never reaches
    # the interpreter's code paths (they raise here) nor the shell (it would write into the cwd).
    import builtins
    code = "__import__('os').system('touch pwned')"

    def refuse(*args, **kwargs):
        raise AssertionError("study loading executed code")
    for name in ("eval", "exec", "compile"):
        monkeypatch.setattr(builtins, name, refuse)
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, BASE.replace('name = "t"', f'name = "{code}"\ndescription = "{code}"'))
    s = load_study(path)
    assert s.name == code and s.description == code
    assert not (tmp_path / "pwned").exists()


def test_signature_ignores_names_but_not_settings(tmp_path):
    a = load_study(write(tmp_path, BASE))
    b = load_study(write(tmp_path, BASE.replace('name = "t"', 'name = "other"')))
    c = load_study(write(tmp_path, BASE + "[road]\nspeed = 25.0\n"))
    assert a.signature() == b.signature() != c.signature()


def test_every_shipped_study_loads():
    for path in sorted((ROOT / "studies").glob("*.toml")):
        assert load_study(path).name


# -- every accepted key is read, and changes the result ------------------------------------------

TINY = """
[study]
name = "tiny"
[fidelity]
method = "frequency"
[optimizer]
population = 8
generations = 6
seed = 5
stall_generations = 2
tolerance = 0.012
# (the hypervolume stalls by this tolerance at generation 5 of 6, and no front point has F1 < 0.315:
# so the stopping keys and the designs-of-interest limits each change the outcome)
[designs_of_interest]
realizations = 2
"""
TINY_TIME = TINY.replace('method = "frequency"', 'method = "time"\nrealizations = 2\nseed = 3\ninitial = "periodic"') \
    + "[road]\nduration = 10.0\n"
TINY_SURROGATE = re.sub(r"\n(generations|stall_generations|tolerance) = .*", "", TINY) \
    + "[surrogate]\nenabled = true\nbudget = 12\ninfill = 2\ncandidates = 8\nscreening_generations = 2\n" \
      "kappa = 1.0\ntrend = 'frequency'\nrestarts = 0\n"
TRACKED = ("fidelity", "optimizer", "designs_of_interest", "hypervolume", "surrogate")  # read by the driver


class Tracking(dict):
    """A settings table that records which keys are read."""

    def __init__(self, values, section, log):
        super().__init__(values)
        self.section, self.log = section, log

    def __getitem__(self, key):
        self.log.add(f"{self.section}.{key}")
        return super().__getitem__(key)

    def get(self, key, default=None):
        self.log.add(f"{self.section}.{key}")
        return super().get(key, default)


def run_tiny(tmp_path, text, name, log=None):
    import dataclasses

    from workbench.optimize import run_study
    study = load_study(write(tmp_path, text))
    if log is not None:
        study = dataclasses.replace(study, **{s: Tracking(getattr(study, s), s, log) for s in TRACKED})
    return study, run_study(study, out=tmp_path / name, progress=False, log=lambda m: None)


@pytest.mark.filterwarnings("ignore::surrogates.gp.SurrogateWarning", "ignore::RuntimeWarning")  # 12 designs: a toy GP
def test_every_key_the_driver_holds_is_read(tmp_path):
    from workbench.schema import SCHEMA
    read: set[str] = set()
    for i, text in enumerate((TINY, TINY_TIME, TINY_SURROGATE)):
        run_tiny(tmp_path, text, f"run{i}", read)
    unread = {f"{s}.{k}" for s in TRACKED for k in SCHEMA[s]} - read
    assert not unread, unread


@pytest.mark.parametrize("key, value", [
    ("study.name", "other"), ("study.description", "d"), ("study.output", "elsewhere"),
    ("design.reference", {"k_seat": 16000.0}), ("design.bounds", {"k_seat": [7000.0, 23000.0]}),
    ("road.class", "D"), ("road.speed", 25.0), ("road.duration", 40.0), ("road.dt", 0.005), ("road.f_min", 0.24),
    ("road.f_max", 40.0), ("road.df", 0.01), ("road.velocity", "difference"), ("objectives.stroke", "absolute"),
])
def test_every_key_read_at_loading_changes_the_study(tmp_path, key, value):
    import tomllib
    raw = tomllib.loads(TINY_TIME)
    base = load_study(write(tmp_path, TINY_TIME))
    section, name = key.split(".")
    raw.setdefault(section, {})[name] = value
    from workbench.study import study_from_mapping
    changed = study_from_mapping(raw, tmp_path / "changed.toml")
    fields = ("name", "description", "output", "reference", "bounds", "road", "conventions", "vehicle")
    assert any(getattr(changed, f) != getattr(base, f) for f in fields), key


def test_every_vehicle_key_changes_the_vehicle(tmp_path):
    from workbench.study import study_from_mapping
    from workbench.vehicle import VEHICLE_FIELDS, Vehicle
    import tomllib
    for name in VEHICLE_FIELDS:
        raw = tomllib.loads(TINY)
        raw["vehicle"] = {name: 1.1 * getattr(Vehicle(), name)}
        assert getattr(study_from_mapping(raw, tmp_path / "v.toml").vehicle, name) != getattr(Vehicle(), name)


NUMERIC_CHANGES = [
    ("optimizer", "population", 10), ("optimizer", "generations", 5), ("optimizer", "seed", 6),
    ("optimizer", "crossover_probability", 0.5), ("optimizer", "crossover_ratio", 0.5),
    ("optimizer", "mutation_scale", 0.3), ("optimizer", "mutation_shrink", 0.2),
    ("optimizer", "stall_generations", 4), ("optimizer", "tolerance", 0.0),
    ("designs_of_interest", "realizations", 3), ("designs_of_interest", "seed", 2),
    ("designs_of_interest", "comfort_limit", 0.6), ("designs_of_interest", "stroke_limit_mm", 32.0),
    ("hypervolume", "nadir_factor", 3.0),
]


def _outcome(result) -> tuple:
    return (result.front_F.tobytes(), tuple(result.history), result.hypervolume["value"], result.interest_note,
            tuple((n, tuple(v["objectives"])) for n, v in sorted(result.interest.items())))


@pytest.fixture(scope="module")
def tiny_base(tmp_path_factory):
    return run_tiny(tmp_path_factory.mktemp("base"), TINY, "out")


@pytest.mark.parametrize("section, key, value", NUMERIC_CHANGES)
def test_each_numeric_key_changes_signature_and_result_together(tmp_path, tiny_base, section, key, value):
    import tomllib
    base_study, base = tiny_base
    raw = tomllib.loads(TINY)
    raw.setdefault(section, {})[key] = value
    text = "\n".join(f"[{s}]\n" + "\n".join(f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"'
                                            for k, v in t.items()) for s, t in raw.items())
    study, result = run_tiny(tmp_path, text, "out")
    assert study.signature() != base_study.signature()
    assert _outcome(result) != _outcome(base), f"{section}.{key} = {value} changed nothing"


def test_keys_that_do_not_apply_are_refused(tmp_path):
    for text, key in ((TINY.replace('method = "frequency"', 'method = "frequency"\nrealizations = 3'),
                       "fidelity.realizations"),
                      (TINY_TIME.replace('initial = "periodic"', 'initial = "periodic"\ndiscretisation = "exact"'),
                       "fidelity.discretisation"),
                      (TINY + "[surrogate]\nbudget = 20\n", "surrogate.budget"),
                      (TINY_SURROGATE.replace("seed = 5", "seed = 5\ngenerations = 4"), "optimizer.generations")):
        with pytest.raises(StudyError, match=key.replace(".", r"\.") + ".*applies only"):
            load_study(write(tmp_path, text))


def test_the_f2_convention_is_part_of_a_study_and_its_keys(tmp_path):
    signed = load_study(write(tmp_path, BASE))
    explicit = load_study(write(tmp_path, BASE + "[objectives]\nload_factor = 'signed'\n"))
    absolute = load_study(write(tmp_path, BASE + "[objectives]\nload_factor = 'absolute'\n"))
    # the default keeps the signature and archive keys of studies written before the convention existed
    assert signed.signature() == explicit.signature() != absolute.signature()
    assert "load_factor" not in signed.fidelity_key() and absolute.fidelity_key()["load_factor"] == "absolute"
    with pytest.raises(StudyError, match="objectives.load_factor"):
        load_study(write(tmp_path, BASE + "[objectives]\nload_factor = 'mean'\n"))


def test_a_study_in_the_absolute_convention_optimises_that_f2(tmp_path):
    from workbench.frequency import frequency_evaluate
    from workbench.optimize import run_study
    study = load_study(write(tmp_path, BASE + "[objectives]\nload_factor = 'absolute'\n"))
    result = run_study(study, out=tmp_path / "out", progress=False, log=lambda line: None)
    fe = frequency_evaluate(result.front_X, conventions=Conventions(load_factor="absolute"))
    # the front's F2 is the absolute-convention value (0.14-0.2), not Eq. 25's (about 0.1)
    assert_allclose(result.front_F[:, 1], fe.F2_absolute, rtol=1e-12)
    assert np.all(fe.F2_absolute > 1.3 * fe.F2)


@pytest.mark.parametrize("text, key, words", [
    ("[constraints]\nF1 = '< 0.3'\n", "constraints.F1", "<= 0.315"),
    ("[constraints]\nvdv = '<= 9'\n", "constraints.vdv", "needs the time records"),  # frequency fidelity
    ("[constraints]\nlift = 0.01\n", "constraints.lift", "airborne_fraction"),
    ("[fidelity]\nmethod='time'\n[constraints]\nairborne_fraction = 0.01\n", "constraints.airborne_fraction",
     "unilateral"),
])
def test_constraints_are_refused_where_they_cannot_be_computed(tmp_path, text, key, words):
    base = BASE if "[fidelity]" not in text else BASE.replace('[fidelity]\nmethod = "frequency"\n', "")
    with pytest.raises(StudyError, match=re.escape(key)) as err:
        load_study(write(tmp_path, base + text))
    assert words in str(err.value)


def test_constraints_parse_both_directions_and_bare_numbers(tmp_path):
    s = load_study(write(tmp_path, BASE + "[constraints]\nF1 = '<= 0.315'\nF3 = 127\na_w = '>= 1e-3'\n"))
    assert [c.text() for c in s.constraints] == ["F1 <= 0.315", "F3 <= 127", "a_w >= 0.001"]
    assert s.constraints[0].violation(0.63) == pytest.approx(1.0)  # scaled by the limit: 100 % over
    assert s.constraints[2].violation(2e-3) == pytest.approx(-1.0)
    assert load_study(write(tmp_path, BASE)).signature() != s.signature()


def test_the_vdv_objective_needs_the_time_domain(tmp_path):
    with pytest.raises(StudyError, match="objectives.comfort") as err:
        load_study(write(tmp_path, BASE + "[objectives]\ncomfort = 'vdv'\n"))
    assert "needs the time records" in str(err.value)
    a = load_study(write(tmp_path, BASE))
    b = load_study(write(tmp_path, BASE + "[objectives]\ncomfort = 'a_w'\n"))
    c = load_study(write(tmp_path, BASE + "[objectives]\ncomfort = 'a_v'\n"))
    assert a.signature() == b.signature() != c.signature() and c.fidelity_key()["comfort"] == "a_v"


def test_a_study_road_may_be_given_by_its_iri(tmp_path):
    from workbench.road import iri_from_psd
    s = load_study(write(tmp_path, BASE + "[road]\niri = 3.0\nspeed = 25.0\n"))
    assert iri_from_psd(s.road.level) == pytest.approx(3.0, rel=1e-12) and s.road.road_class == "A"
    with pytest.raises(StudyError, match="road.iri"):
        load_study(write(tmp_path, BASE + "[road]\niri = 3.0\nclass = 'B'\n"))
