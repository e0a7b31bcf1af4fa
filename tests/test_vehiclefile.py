"""Vehicle files (issue 37, item 5): a car kept as data, on the command line and in study files."""

import json
from pathlib import Path

import pytest

from workbench.cli import main
from workbench.errors import InputError
from workbench.study import load_study
from workbench.vehicle import Vehicle
from workbench.vehiclefile import load_vehicle_file

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "studies" / "vehicles" / "reference.toml"


def cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_the_reference_file_is_the_papers_car_and_evaluates_bit_for_bit(capsys):
    assert load_vehicle_file(REFERENCE) == Vehicle()
    code, plain, _ = cli(capsys, "evaluate", "--realizations", "2", "--json")
    code_file, from_file, _ = cli(capsys, "evaluate", "--realizations", "2", "--json", "--vehicle-file", str(REFERENCE))
    assert code == code_file == 0 and plain == from_file  # the same JSON, the vehicle's sha256 included


def test_vehicle_overrides_apply_on_top_of_the_file(capsys):
    code, out, _ = cli(capsys, "modal", "--vehicle-file", str(REFERENCE), "--vehicle", "b_r=0.25", "--json")
    assert code == 0 and json.loads(out)["vehicle"]["changed"] == {"b_r": 0.25}


def test_a_study_reads_its_vehicle_file_relative_to_itself_with_its_own_keys_on_top(tmp_path):
    (tmp_path / "cars").mkdir()
    (tmp_path / "cars" / "car.toml").write_text(REFERENCE.read_text().replace("body_mass = 1100.0", "body_mass = 1250.0"))
    base = '[study]\nname = "s"\n[fidelity]\nmethod = "frequency"\n[optimizer]\npopulation = 4\ngenerations = 1\n'
    (tmp_path / "a.toml").write_text(base + '[vehicle]\nfile = "cars/car.toml"\ntyre_stiffness = 2.6e5\n')
    (tmp_path / "b.toml").write_text(base + '[vehicle]\nbody_mass = 1250.0\ntyre_stiffness = 2.6e5\n')
    a, b = load_study(tmp_path / "a.toml"), load_study(tmp_path / "b.toml")
    assert a.vehicle == b.vehicle == Vehicle(body_mass=1250.0, tyre_stiffness=2.6e5)
    assert a.signature() == b.signature()  # the study records the resolved car, not where it came from


@pytest.mark.parametrize("text, key, words", [
    ("[vehicle]\nbody_mas = 1200\n", "vehicle.body_mas", "did you mean body_mass?"),
    ("[vehicle]\nbody_mass = -5\n", "vehicle.body_mass", "a finite number > 0"),
    ("[vehicle]\nbump_gap = 0.02\n", "vehicle.bump_gap", "a bump stop needs both"),
    ("[vehicle]\nfile = 'other.toml'\n", "vehicle.file", "no file key inside a vehicle file"),
    ("[car]\nbody_mass = 1200\n", "car", "one [vehicle] table"),
    ("body_mass = 1200\n", "body_mass", "one [vehicle] table"),
    ("[vehicle\n", "TOML syntax", "valid TOML"),
])
def test_a_bad_vehicle_file_is_refused_naming_the_file_and_the_key(tmp_path, capsys, text, key, words):
    path = tmp_path / "car.toml"
    path.write_text(text)
    code, _, err = cli(capsys, "evaluate", "--vehicle-file", str(path))
    assert code == 2 and f"{path}: {key}" in err and words in err and "internal error" not in err, err


def test_a_vehicle_file_with_conditions_is_refused(capsys):
    code, _, err = cli(capsys, "evaluate", "--conditions", str(ROOT / "studies" / "mission.toml"),
                       "--vehicle-file", str(REFERENCE))
    assert code == 2 and "--vehicle-file" in err and "file = ..." in err
    with pytest.raises(InputError, match="an existing vehicle file"):
        load_vehicle_file(ROOT / "no-such-car.toml")
