"""Vehicle files: a car kept under version control, read as data (``--vehicle-file car.toml``, a study's
``[vehicle] file = "car.toml"``).

A vehicle file is TOML with one ``[vehicle]`` table: the keys of a study file's ``[vehicle]`` section (every
:class:`~workbench.vehicle.Vehicle` field, SI units, and ``payload``), each checked by the same schema, so
that an error names the file and the key. Loading executes nothing. A key absent from the file keeps the
paper's value; a study's own ``[vehicle]`` keys, and ``--vehicle`` on the command line, apply on top.
``studies/vehicles/reference.toml`` is the paper's car with every field and its unit. Measured curves
(``damper_curve_front = "dampers/front.csv"``, :mod:`workbench.curves`) are given by path, relative to the
file that names them, or inline as tables of arrays.
"""

from __future__ import annotations

from pathlib import Path

from workbench.schema import SCHEMA, StudyError, _check, read_toml
from workbench.errors import one_of

#: The one table of a vehicle file.
SECTION = "vehicle"


def read_vehicle_table(path: str | Path) -> dict:
    """The checked ``[vehicle]`` table of a vehicle file (the keys given, SI units); a :class:`StudyError`
    naming the file and the key on any problem."""
    path = Path(path)
    raw = read_toml(path, "vehicle")
    for section in raw:
        if section != SECTION:
            raise StudyError(path, section, "(unknown section)", "one [vehicle] table")
    table = raw.get(SECTION)
    if not isinstance(table, dict):
        raise StudyError(path, SECTION, "(missing)" if table is None else table, "a [vehicle] table")
    keys = SCHEMA["vehicle"]
    out = {}
    for name, value in table.items():
        if name == "file" or name not in keys:
            accepted = "no file key inside a vehicle file" if name == "file" else one_of(tuple(keys), name)
            raise StudyError(path, f"vehicle.{name}", "(unknown key)" if name != "file" else value, accepted)
        out[name] = _check(path, SECTION, name, keys[name], value)
    return read_curves(out, path)


def read_curves(table: dict, path: Path) -> dict:
    """``table`` with each curve key (:data:`workbench.curves.CURVE_FIELDS`) read into a
    :class:`~workbench.curves.Curve`: a CSV path relative to the file ``path`` that names it, or a table of
    arrays. A refused curve is a :class:`StudyError` naming ``path``, the key, and the curve's file and line."""
    from workbench.curves import CURVE_FIELDS, as_curve
    from workbench.errors import InputError
    out = dict(table)
    for name in CURVE_FIELDS:
        if name in out:
            try:
                out[name] = as_curve(out[name], name, Path(path).parent)
            except InputError as exc:
                raise StudyError(path, exc.parameter, exc.value, exc.accepted) from None
    return out


def with_vehicle_file(vehicle: dict, study: Path) -> dict:
    """A study's ``[vehicle]`` table with its ``file`` (resolved relative to the study file ``study``) read
    in: the file's keys, the table's own on top. Without ``file``, the table as it is."""
    if not isinstance(vehicle, dict):
        return vehicle
    own = read_curves({k: v for k, v in vehicle.items() if k != "file"}, Path(study))  # paths: the study file's
    if "file" not in vehicle:
        return own
    given = vehicle["file"]
    if not isinstance(given, str) or not given.strip():
        raise StudyError(study, "vehicle.file", given, "the path of a vehicle file, relative to the study file")
    path = Path(given) if Path(given).is_absolute() else Path(study).parent / given
    return {**read_vehicle_table(path), **own}


def load_vehicle_file(path: str | Path):
    """The :class:`~workbench.vehicle.Vehicle` of a vehicle file; every refusal names the file and the key."""
    from workbench.errors import InputError
    from workbench.vehicle import Vehicle
    table = read_vehicle_table(path)
    try:
        return Vehicle(**table)
    except StudyError:
        raise
    except InputError as exc:
        raise StudyError(path, exc.parameter, exc.value, exc.accepted) from None
