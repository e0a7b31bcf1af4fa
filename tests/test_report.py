"""Reports rendered from a study result: the numbers they print are the result's, and nothing is computed."""

import csv
import io
import json

import numpy as np
import pytest

from workbench import report
from workbench.output import write_study
from workbench.vehicle import DESIGN_NAMES


def test_summary_holds_the_results_numbers(small_result, no_engines):
    s = report.summary(small_result)
    json.dumps(s, allow_nan=False)  # strict JSON
    assert [[p["objectives"][n] for n in ("F1", "F2", "F3")] for p in s["front"]] == small_result.front_F.tolist()
    ref, tp = small_result.interest["x_R"]["objectives"], small_result.interest["x_TP"]["objectives"]
    for j, name in enumerate(("F1", "F2", "F3")):  # the change of x_TP, recomputed here from the result
        assert s["x_TP_change_percent"][name] == pytest.approx(100 * (tp[j] - ref[j]) / ref[j], rel=1e-12)
    assert s["paper_x_TP_change_percent"] == {"F1": -21.14, "F2": -0.28, "F3": 7.0}  # Table 9's headline
    assert s["evaluations"]["archive_records"] == len(small_result.archive_records)


def test_front_csv_round_trips_exactly(small_result, no_engines):
    rows = list(csv.reader(io.StringIO(report.front_csv(small_result))))
    assert rows[0] == [*DESIGN_NAMES, "F1_m_per_s2", "F2", "F3_mm"]
    values = np.array([[float(v) for v in r] for r in rows[1:]])
    assert np.array_equal(values[:, :6], small_result.front_X) and np.array_equal(values[:, 6:], small_result.front_F)


def test_markdown_prints_the_designs_of_interest_and_frequencies(small_result, no_engines):
    text = report.report_markdown(small_result)
    tp = small_result.interest["x_TP"]
    assert f"| {tp['objectives'][0]:.4f} | {tp['objectives'][1]:.5f} | {tp['objectives'][2]:.2f} |" in text
    f_ref, f_tp = small_result.natural_frequencies["x_R"], small_result.natural_frequencies["x_TP"]
    assert f"| 1 | {f_ref[0]:.4f} | {f_tp[0]:.4f} |" in text
    assert report.INTEREST_MEANING["x_TP"] in text
    assert "## Figures" not in text  # no figure was written
    listed = report.report_markdown(small_result, ["front_3d.png"])
    assert "`front_3d.png`" in listed and "time_strokes.png" not in listed


def test_markdown_names_the_nadir_by_objective_with_units(small_result, no_engines):
    """Issue 41: the report printed the hypervolume box's nadir as a raw numpy array."""
    text = report.report_markdown(small_result)
    F1, F2, F3 = small_result.hypervolume["nadir"]
    assert f"nadir F1 = {F1:.4g} m/s², F2 = {F2:.4g}, F3 = {F3:.4g} mm, reference point (1, 1, 1)" in text
    assert "nadir = [" not in text


def test_output_writes_what_the_report_lists(small_result, tmp_path, no_engines):
    import dataclasses
    result = dataclasses.replace(small_result, out=tmp_path)
    written = {p.name for p in write_study(result, figures=True)}
    assert {"summary.json", "front.csv", "evaluations.csv", "report.md", "study.json"} <= written
    pngs = {n for n in written if n.endswith(".png")}
    assert pngs == set(report.STUDY_FIGURES)
    text = (tmp_path / "report.md").read_text()
    assert all(f"`{n}`" in text for n in pngs)
    assert json.loads((tmp_path / "summary.json").read_text()) == report.summary(result)


def test_the_archive_front_is_reported_beside_the_final_population(small_result, no_engines):
    s = report.summary(small_result)
    A, P = small_result.archive_front_F, small_result.front_F
    # Every final-population point is in the archive; the archive's non-dominated set dominates or
    # equals each of them, so its hypervolume is at least the population's.
    assert all(np.any(np.all(A <= p, axis=1)) for p in P)
    assert s["hypervolume"]["archive_value"] >= s["hypervolume"]["value"]
    assert len(s["archive_front"]) == len(A) and "archive_front.csv" in report.report_markdown(small_result)


def test_a_resumed_study_keeps_its_refinement_section(small_result, tmp_path, no_engines):
    import dataclasses
    result = dataclasses.replace(small_result, out=tmp_path)
    write_study(result, figures=False)
    section = f"{report.REPORT_START}\n## Ipopt refinement\n\nrefined points\n{report.REPORT_END}\n"
    (tmp_path / "report.md").write_text((tmp_path / "report.md").read_text() + "\n" + section)
    (tmp_path / "refined.json").write_text("{}")
    write_study(result, figures=False)  # the resume rewrites the report
    text = (tmp_path / "report.md").read_text()
    assert text.count("## Ipopt refinement") == 1 and "refined points" in text


def test_each_design_of_interest_is_reported_as_a_command_line_that_reads_back_exactly(paper_run):
    """Issue 41, item 2: report.md (and so report.html) links front.csv and gives each design of interest
    in the `workbench evaluate` form; parsed by the real parser, each is the summary's design exactly."""
    import re
    import shlex

    from workbench.cli.main import build_parser
    from workbench.cli.options import _design
    folder, summary = paper_run
    report = (folder / "report.md").read_text()
    assert "[front.csv](front.csv)" in report
    lines = dict((m.group(2), m.group(1)) for m in re.finditer(r"^workbench evaluate (.+?)   # (\S+)$", report, re.M))
    designs = {"x_R": summary["reference"]["design"], **{n: v["design"] for n, v in summary["designs_of_interest"].items()}}
    assert set(lines) == set(designs)
    for name, options in lines.items():
        parsed = _design(build_parser().parse_args(["evaluate", *shlex.split(options)])).to_dict()
        assert parsed == designs[name], name  # the floats exactly: repr round-trips
