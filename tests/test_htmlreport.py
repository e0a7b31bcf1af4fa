"""report.html: one self-contained page (the interactive front, report.md's tables, the figures) that
works offline, written by optimize and by workbench report DIR --html."""

import base64
import json
import re
import subprocess
import sys

import numpy as np

from workbench.interactive import front_data
from workbench.output import write_study


def values(axis) -> np.ndarray:
    """A plotted coordinate array: a JSON list, or plotly's base64 typed array ({'dtype', 'bdata'})."""
    if isinstance(axis, dict):
        return np.frombuffer(base64.b64decode(axis["bdata"]), dtype=axis["dtype"])
    return np.asarray(axis, dtype=float)


def test_the_page_is_self_contained_and_shows_the_study(small_result):
    written = write_study(small_result)
    folder = small_result.out
    page = (folder / "report.html").read_text(encoding="utf-8")
    assert folder / "report.html" in written
    # Offline: nothing is fetched, the plotly library itself is inlined.
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)=["']https?:""", page)
    assert re.search(r"plotly\.js v\d", page)
    # The front drawn is the summary's, point by point, with the search objectives.
    summary = json.loads((folder / "summary.json").read_text())
    plotted = json.loads(re.search(r'Plotly\.newPlot\(\s*"front",\s*(\[.*?\]),\s*\{', page, flags=re.S).group(1))
    front = np.array([[p["objectives"][k] for k in ("F1", "F2", "F3")] for p in summary["front"]])
    np.testing.assert_array_equal(np.array([values(plotted[0][a]) for a in "xyz"]).T, front)  # bit for bit
    assert plotted[1]["name"].startswith("verified") and len(values(plotted[1]["x"])) == len(front)
    markers = [t for t in plotted[2:] if t.get("mode") == "markers" and not t["name"].startswith("selected")]
    assert {t["name"].split(" ")[0] for t in markers} == {"x_R", *summary["designs_of_interest"]}
    joins = [t["name"].split(":")[0] for t in plotted if t.get("mode") == "lines"]  # each on the front, joined
    assert set(joins) <= set(summary["designs_of_interest"]) and joins
    # Every table of report.md, and every figure of the folder as its own bytes.
    markdown = (folder / "report.md").read_text()
    assert page.count("<table>") == len(re.findall(r"^\|[-| ]+\|$", markdown, flags=re.M))
    pngs = sorted(folder.glob("*.png"))
    embedded = re.findall(r'<figure><img alt="[^"]*" src="data:image/png;base64,([^"]+)"', page)
    assert len(embedded) == len(pngs) == 5
    assert {base64.b64decode(e) for e in embedded} == {p.read_bytes() for p in pngs}
    data = front_data(folder)
    plain = next(i for i in range(len(data.F)) if i not in {v[0] for v in data.interest.values()})
    assert f"<b>front point {plain}</b>" in data.hover(plain) and "verified: F1 = " in data.hover(plain)


def test_the_report_command(small_result, tmp_path):
    write_study(small_result, figures=False)
    folder = small_result.out
    (folder / "report.html").unlink(missing_ok=True)
    out = subprocess.run([sys.executable, "-m", "workbench", "report", str(folder), "--html"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and (folder / "report.html").is_file(), out.stderr
    md = subprocess.run([sys.executable, "-m", "workbench", "report", str(folder)], capture_output=True, text=True)
    assert md.stdout == (folder / "report.md").read_text()
    missing = subprocess.run([sys.executable, "-m", "workbench", "report", str(tmp_path), "--html"],
                             capture_output=True, text=True)
    assert missing.returncode == 2 and "report.md" in missing.stderr, missing.stderr


def test_no_plotly_figure_can_send_the_designs_away(small_result):
    # plotly.py turns plotly.js's "Share chart..." (an upload to Plotly Cloud) on; every figure the workbench
    # makes carries PLOTLY_CONFIG, which turns it and the logo off: the FrontExplorer's widget and report.html
    import json
    import re

    from workbench.interactive import PLOTLY_CONFIG, front_figure, result_front_data
    from workbench.output import write_study
    assert PLOTLY_CONFIG["showSendToCloud"] is False and PLOTLY_CONFIG["displaylogo"] is False
    assert "sendChartToCloud" in PLOTLY_CONFIG["modeBarButtonsToRemove"]
    widget = front_figure(result_front_data(small_result), widget=True)
    assert widget._config == PLOTLY_CONFIG
    write_study(small_result)
    page = (small_result.out / "report.html").read_text()
    config = json.loads(re.search(r'Plotly\.newPlot\(\s*"front",.*?,\s*(\{"displaylogo".*?\})\s*\)', page, re.S).group(1))
    assert config == PLOTLY_CONFIG
