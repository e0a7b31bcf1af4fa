"""A study folder's report as one self-contained HTML page that works offline.

The page holds the interactive 3-D front (plotly, its JavaScript inlined), all of ``report.md``
(its designs of interest and every table, rendered by mistune) and the folder's figures, embedded
as PNG data.
It is read from the folder's files (``summary.json``, ``report.md``, the PNGs) and computes nothing;
:mod:`workbench.output` writes it.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

from workbench.errors import InputError
from workbench.interactive import PLOTLY_CONFIG, front_data, front_figure
from workbench.report import STUDY_FIGURES

STYLE = """body{font-family:system-ui,sans-serif;max-width:1150px;margin:1em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}th,td{border:1px solid #bbb;padding:.25em .5em}
th{background:#eee}td{text-align:right}td:first-child{text-align:left}img{max-width:100%}
figure{margin:1.2em 0}figcaption{color:#555;font-size:.9em}"""


def require_report(folder: Path) -> Path:
    """The ``report.md`` of a finished study's folder, or an InputError naming the folder."""
    path = folder / "report.md"
    if not path.is_file():
        raise InputError("study folder", str(folder), "a finished study's folder, with its report.md and "
                         "summary.json (written by workbench optimize)")
    return path


def report_html(folder: str | Path) -> str:
    """The HTML page of the finished study in ``folder``."""
    import mistune
    import plotly.io as pio
    folder = Path(folder)
    markdown_path = require_report(folder)
    data = front_data(folder)
    front = pio.to_html(front_figure(data), include_plotlyjs=True, full_html=False, config=PLOTLY_CONFIG,
                        div_id="front")
    body = mistune.html(markdown_path.read_text(encoding="utf-8"))
    body = re.sub(r"<h1>.*?</h1>", "", body, count=1, flags=re.S)  # the page's own title replaces it
    figures = "".join(
        f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,'
        f'{base64.b64encode((folder / name).read_bytes()).decode()}"><figcaption>{html.escape(name)}: '
        f"{html.escape(text)}</figcaption></figure>"
        for name, text in STUDY_FIGURES.items() if (folder / name).is_file())
    title = html.escape(f"Study {data.study}")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{title}</title>"
            f"<style>{STYLE}</style></head><body><h1>{title}</h1>"
            f"<h2>The front</h2><p>Drag to rotate; hover a point for its design and objectives. Search objectives: "
            f"{html.escape(data.fidelity)}.</p>{front}{body}<h2>Figures</h2>{figures}</body></html>\n")
