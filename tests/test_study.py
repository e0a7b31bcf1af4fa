"""Study files: the paper study's settings, and errors that name the key path and the file."""

from pathlib import Path

import pytest

from workbench.study import StudyError, load_study

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "studies" / "paper.toml"


def test_paper_study_has_table_7_settings(paper):
    s = load_study(PAPER)
    t7 = paper["nsga2_table_7"]
    o = s.optimizer
    assert (o["population"], o["generations"]) == (t7["population"], t7["generations"])
    assert o["crossover_probability"] == t7["crossover_probability"]
    assert o["mutation_probability"] == t7["mutation_probability"]
    assert (o["selection"], o["crossover"], o["mutation"]) == ("tournament", "intermediate", "gaussian")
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


def test_loading_executes_nothing(tmp_path):
    # A study file is data: strings that look like code stay strings.
    path = write(tmp_path, BASE.replace('name = "t"', 'name = "__import__(\'os\').system(\'touch pwned\')"'))
    s = load_study(path)
    assert s.name.startswith("__import__") and not (tmp_path / "pwned").exists()


def test_signature_ignores_names_but_not_settings(tmp_path):
    a = load_study(write(tmp_path, BASE))
    b = load_study(write(tmp_path, BASE.replace('name = "t"', 'name = "other"')))
    c = load_study(write(tmp_path, BASE + "[road]\nspeed = 25.0\n"))
    assert a.signature() == b.signature() != c.signature()


def test_every_shipped_study_loads():
    for path in sorted((ROOT / "studies").glob("*.toml")):
        assert load_study(path).name
