"""The output folder of a study: every file ``workbench optimize`` and ``workbench refine`` write,
and the validated reading of what a later command reads back.

Files are written to a temporary name and renamed into place, so an interrupted write never
leaves a half-written output where a complete one stood. The content comes from
:mod:`workbench.report` (text) and :mod:`workbench.plotting` (figures).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench import plotting, report
from workbench.errors import InputError
from workbench.objectives import OBJECTIVES
from workbench.study import Study, study_from_mapping
from workbench.vehicle import DESIGN_NAMES


def writable_folder(path: str | Path, option: str) -> Path:
    """``path`` as a folder this process can write, created if missing; else an InputError naming the
    option (a file in its place, a read-only file system, no permission), before any work starts."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(option, str(path), "a folder (this path is a file)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(option, str(path), f"a folder that can be created ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(option, str(path), "a folder this process can write to (it is read-only here)")
    return path


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and an atomic rename."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def save_figure(fig, path: Path) -> Path:
    """Save a figure as PNG through a temporary file and an atomic rename."""
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    return path


def write_frequency_figures(beside, folder: str | Path) -> list[Path]:
    """The transmissibility and seat-PSD figures of a :class:`~workbench.whatif.BesideReference`, as
    ``transmissibility.png`` and ``seat_psd.png`` in ``folder`` (made if missing)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [save_figure(plotting.transmissibility_figure(beside.transfer, ["x_R", "design"]),
                        folder / "transmissibility.png"),
            save_figure(plotting.what_if_figure(beside.design, beside.reference), folder / "seat_psd.png")]


def study_pictures(result) -> dict:
    """Every figure of a :class:`~workbench.optimize.StudyResult`, by the file name it is saved under."""
    front, projections = plotting.study_front_figures(result)
    pictures = {"front_3d.png": front, "front_projections.png": projections}
    if result.time_histories is not None:
        seat, loads, strokes = plotting.time_history_figures(result.time_histories, result.time_history_names,
                                                             seed=result.study.designs_of_interest["seed"])
        pictures |= {"time_seat_acceleration.png": seat, "time_load_factors.png": loads, "time_strokes.png": strokes}
    return pictures


def write_study(result, *, figures: bool = True, warnings: "list[str] | tuple" = ()) -> list[Path]:
    """Write a :class:`~workbench.optimize.StudyResult` into its output folder; return the paths.

    ``study.json``, ``summary.json``, ``front.csv``, ``archive_front.csv``, ``evaluations.csv``, ``report.md``,
    ``surrogate.json`` (surrogate studies) and, with ``figures``, the PNG figures and ``report.html``. ``warnings``: the
    run's warnings, kept in ``summary.json``.
    """
    if result.out is None:
        raise InputError("out", None, "a study folder: this study ran in memory (run_study(archive=None)) and has "
                         "none; run it with its archive to write its outputs")
    out = Path(result.out)
    written = []
    summary = {**report.summary(result), **({"warnings": list(warnings)} if warnings else {})}
    texts = {"study.json": json.dumps(result.study.settings, indent=1) + "\n",
             "summary.json": json.dumps(summary, indent=1, allow_nan=False) + "\n",
             "front.csv": report.front_csv(result),
             "archive_front.csv": report.front_csv(result, archive=True),
             "evaluations.csv": report.evaluations_csv(result.archive_records, result.study.constraints,
                                                       result.study.space.names)}
    if result.surrogate_json is not None:
        texts["surrogate.json"] = result.surrogate_json
    pictures = study_pictures(result) if figures else {}
    texts["report.md"] = report.report_markdown(result, list(pictures) if figures else None, warnings)
    previous = out / "report.md"  # a resumed study keeps what `workbench refine` added
    if previous.exists():
        old = previous.read_text(encoding="utf-8")
        if report.REPORT_START in old and report.REPORT_END in old and (out / "refined.json").exists():
            section = old[old.index(report.REPORT_START):old.index(report.REPORT_END) + len(report.REPORT_END)]
            texts["report.md"] = texts["report.md"].rstrip("\n") + "\n\n" + section + "\n"
    for name, text in texts.items():
        atomic_write(out / name, text)
        written.append(out / name)
    for name, fig in pictures.items():
        written.append(save_figure(fig, out / name))
    if figures:
        written.append(write_html_report(out))
    return written


def write_html_report(folder: str | Path) -> Path:
    """Write ``report.html`` into a finished study's folder (:func:`workbench.htmlreport.report_html`). Its
    ``study.json`` and ``summary.json`` are validated and the folder checked writable first: a damaged file
    or a read-only folder is an :class:`InputError` naming it, never an internal error."""
    from workbench.htmlreport import report_html, require_report  # plotly and mistune: only for the page
    folder = Path(folder)
    require_report(folder)
    load_study_output(folder)  # the files, each key of the front named where it is wrong
    writable_folder(folder, "STUDY_OUT_DIR")
    try:
        page = report_html(folder)
    except (KeyError, TypeError, IndexError) as exc:  # a key beside the front, hand-edited away
        raise InputError(f"{folder / 'summary.json'}", f"(no {exc})" if isinstance(exc, KeyError) else "(damaged)",
                         "the summary.json that 'workbench optimize' wrote") from None
    path = folder / "report.html"
    atomic_write(path, page)
    return path


def write_refinement(out_dir: str | Path, refinement, *, figure: bool = True) -> list[Path]:
    """Write ``refined.csv``, ``refined.json``, ``refined.png`` and the report section of a refinement."""
    out = Path(out_dir)
    atomic_write(out / "refined.csv", report.refined_csv(refinement))
    atomic_write(out / "refined.json", json.dumps(refinement.to_dict(), indent=1) + "\n")
    path = out / "report.md"
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    if report.REPORT_START in text and report.REPORT_END in text:
        start, end = text.index(report.REPORT_START), text.index(report.REPORT_END) + len(report.REPORT_END)
        text = text[:start] + text[end:].lstrip("\n")
    atomic_write(path, text.rstrip("\n") + "\n\n" + report.refinement_section(refinement))
    written = [out / "refined.csv", out / "refined.json", path]
    if figure:
        written.append(save_figure(plotting.refinement_figure(refinement.front_F, refinement.points), out / "refined.png"))
    return written


@dataclass(frozen=True)
class StudyOutput:
    """What a later command reads back from a study folder, validated.

    Attributes
    ----------
    study : Study; from ``study.json`` (validated like a study file)
    front_X : ndarray, shape (n, n_var) (the study's space);  front_F : ndarray, shape (n, 3); the front of ``summary.json``
    summary : dict; the whole of ``summary.json``
    """

    study: Study
    front_X: np.ndarray
    front_F: np.ndarray
    summary: dict


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(str(path), f"(unreadable: {exc})", "the JSON that 'workbench optimize' wrote") from None


def _number(path: Path, key: str, value, *, positive: bool) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
        and (value > 0 if positive else value >= 0)
    if not ok:
        raise InputError(f"{path}: {key}", value, "a finite number > 0" if positive else "a finite number >= 0")
    return float(value)


def _front(path: Path, summary: dict, design_names: tuple[str, ...] = DESIGN_NAMES) -> tuple[np.ndarray, np.ndarray]:
    """The front of a ``summary.json``: every entry checked, the first bad one named by its key."""
    front = summary.get("front")
    if not isinstance(front, list) or not front:
        raise InputError(f"{path}: front", front, "a non-empty list of {design, objectives} (a finished study)")
    X, F = [], []
    for i, point in enumerate(front):
        for part, names in (("design", design_names), ("objectives", OBJECTIVES)):
            entry = point.get(part) if isinstance(point, dict) else None
            if not isinstance(entry, dict):
                raise InputError(f"{path}: front[{i}].{part}", entry, "a table of " + ", ".join(names))
            for name in names:
                if name not in entry:
                    raise InputError(f"{path}: front[{i}].{part}.{name}", "(missing)", "a number")
            values = [_number(path, f"front[{i}].{part}.{n}", entry[n], positive=part == "design") for n in names]
            (X if part == "design" else F).append(values)
    return np.array(X), np.array(F)


def load_study_output(out_dir: str | Path) -> StudyOutput:
    """The study settings and front that ``workbench optimize`` wrote into ``out_dir``, validated:
    a damaged or hand-edited file raises :class:`InputError` naming the file and the key."""
    out = Path(out_dir)
    settings_path, summary_path = out / "study.json", out / "summary.json"
    for path in (settings_path, summary_path):
        if not path.exists():
            raise InputError("STUDY_OUT_DIR", str(out), f"a folder written by 'workbench optimize' (no {path.name})")
    settings, summary = _read_json(settings_path), _read_json(summary_path)
    for path, data in ((settings_path, settings), (summary_path, summary)):
        if not isinstance(data, dict):
            raise InputError(str(path), type(data).__name__, "a JSON object, as 'workbench optimize' wrote it")
    study = study_from_mapping(settings, settings_path)
    front_X, front_F = _front(summary_path, summary, study.space.names)
    for i, x in enumerate(front_X):  # NSGA-II keeps every design in the study's box
        outside = study.space.out_of_bounds(x)
        if outside:
            name = outside[0]
            raise InputError(f"{summary_path}: front[{i}].design.{name}", float(x[study.space.names.index(name)]),
                             f"a value in the study's design.bounds.{name} = {study.space.bounds_dict()[name]}")
    _hypervolumes(summary_path, summary)
    return StudyOutput(study, front_X, front_F, summary)


def _hypervolumes(path: Path, summary: dict) -> None:
    """The summary's hypervolumes: each a number in [0, 1] (the box is normalised to the unit cube)."""
    hv = summary.get("hypervolume")
    if not isinstance(hv, dict) or "value" not in hv:
        raise InputError(f"{path}: hypervolume", hv, "a table with value (and verified, archive_value)")
    for key in ("value", "verified", "archive_value"):
        if key in hv and not (key != "value" and hv[key] is None):
            value = _number(path, f"hypervolume.{key}", hv[key], positive=False)
            if value > 1.0:
                raise InputError(f"{path}: hypervolume.{key}", value, "a number in [0, 1] (the normalised box)")


def load_refinement(out_dir: str | Path) -> dict:
    """``refined.json`` of a study folder (written by ``workbench refine``), validated: a damaged or
    hand-edited file raises :class:`InputError` naming the file and the key."""
    path = Path(out_dir) / "refined.json"
    if not path.exists():
        raise InputError("STUDY_OUT_DIR", str(out_dir), "a folder refined by 'workbench refine' (no refined.json)")
    data = _read_json(path)
    if not isinstance(data, dict):
        raise InputError(str(path), type(data).__name__, "a JSON object, as 'workbench refine' wrote it")
    if data.get("minimise") not in OBJECTIVES:
        raise InputError(f"{path}: minimise", data.get("minimise"), "one of F1, F2, F3")
    realizations = data.get("realizations")
    if isinstance(realizations, bool) or not isinstance(realizations, int) or realizations < 2:
        raise InputError(f"{path}: realizations", realizations, "an integer >= 2")
    points = data.get("points")
    if not isinstance(points, list):
        raise InputError(f"{path}: points", points, "a list of refined points")
    for i, p in enumerate(points):
        key = f"points[{i}]"
        if not isinstance(p, dict):
            raise InputError(f"{path}: {key}", p, "a table")
        if isinstance(p.get("index"), bool) or not isinstance(p.get("index"), int) or p["index"] < 0:
            raise InputError(f"{path}: {key}.index", p.get("index"), "an integer >= 0")
        if not isinstance(p.get("status"), str):
            raise InputError(f"{path}: {key}.status", p.get("status"), "Ipopt's status, a string")
        if p.get("dominates_start") not in (True, False, None):
            raise InputError(f"{path}: {key}.dominates_start", p.get("dominates_start"), "true, false or null")
        times = p.get("time_objectives")
        if not isinstance(times, dict):
            raise InputError(f"{path}: {key}.time_objectives", times, "a table with start and refined")
        for side in ("start", "refined"):
            values = times.get(side)
            if not isinstance(values, dict) or (values and set(values) != set(OBJECTIVES)):
                raise InputError(f"{path}: {key}.time_objectives.{side}", values, "a table of F1, F2, F3 (or empty)")
            for name, value in values.items():
                _number(path, f"{key}.time_objectives.{side}.{name}", value, positive=False)
        trade = p.get("trade_off")
        if not isinstance(trade, dict):
            raise InputError(f"{path}: {key}.trade_off", trade, "a table of trade-off rates")
        for name, value in trade.items():
            if name != "units" and not (isinstance(value, (int, float)) and not isinstance(value, bool)
                                        and math.isfinite(value)):
                raise InputError(f"{path}: {key}.trade_off.{name}", value, "a finite number")
    return data


def kept_summary(study: Study, out: str | Path, *, progress: bool = True, say=print) -> dict:
    """``study``'s ``summary.json`` kept in ``out``, for a notebook that reads only the summary: read as it is
    when both it and the archive carry this very study's signature (nothing runs, not even the replay, whose GP
    fits a screened study repeats); otherwise :func:`kept_study` (replayed or run, and written), then read."""
    from workbench.archive import stored_signature
    out = Path(out)
    path = out / "summary.json"
    signature = study.signature()
    if stored_signature(out / "archive.sqlite") == signature and path.is_file():
        try:
            summary = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):  # unreadable: made again from the archive below
            summary = None
        if isinstance(summary, dict) and summary.get("signature") == signature:
            say(f"{study.name}: the summary kept in {out} is this study's (signature {signature[:12]}): read, "
                "nothing recomputed")
            return summary
    kept_study(study, out, progress=progress, say=say)
    return json.loads(path.read_text(encoding="utf-8"))


def kept_study(study: Study, out: str | Path, *, progress: bool = True, say=print):
    """The :class:`~workbench.optimize.StudyResult` of ``study`` kept in ``out`` for the next visit (a notebook's
    results): replayed from its archive when the archive was made by this very study (its signature, a hash
    of every setting the numbers depend on), which recomputes nothing; otherwise run there, with a progress
    bar, a stale folder first moved aside (``out.old-...``: never lost). Its outputs are written (no figures),
    and ``say`` is told which of the three it was."""
    from workbench.archive import stored_signature
    from workbench.optimize import run_study
    out = Path(out)
    kept = stored_signature(out / "archive.sqlite")
    signature = study.signature()
    if kept == signature:
        say(f"{study.name}: the results kept in {out} are this study's (signature {signature[:12]}): replayed "
            "from its archive, nothing recomputed")
        result = run_study(study, out=out, progress=False, log=lambda message: None)
    else:
        say(f"{study.name}: " + ("no results kept yet" if kept is None else
                                 f"the study changed since the results in {out} were made (signature "
                                 f"{kept[:12]}, now {signature[:12]}): they are moved aside") +
            f"; running it, kept in {out} for the next visit ...")
        result = run_study(study, out=out, progress=progress, force=kept is not None, log=say)
    write_study(result, figures=False)
    return result
