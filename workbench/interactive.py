"""Interactive figures (plotly): the three-objective front that rotates, and tells each point.

Drawn from a study folder's ``summary.json`` (:func:`front_data`), so that the HTML report and the
JupyterLab explorer show the same points with the same hover text. Computes nothing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.errors import InputError
from workbench.objectives import OBJECTIVES
from workbench.report import search_fidelity

OBJECTIVE_AXES = ("F1 comfort (m/s²)", "F2 road holding (-)", "F3 stroke (mm)")
INTEREST_COLOURS = {"x_R": "black", "x_T1": "royalblue", "x_T2": "green", "x_T3": "purple", "x_TP": "red"}
#: The front points' marker: colour and size, and those of a selected point (workbench.lab.FrontExplorer).
FRONT_MARKER, SELECTED_MARKER = ("dimgray", 5.0), ("orange", 10.0)


@dataclass(frozen=True)
class FrontData:
    """A finished study's front as its summary records it.

    Attributes
    ----------
    names : tuple of str; the design variables
    X : ndarray (n, k); the front designs
    F : ndarray (n, 3); their search objectives
    verified : ndarray (n, 3) or None; the same designs at the designs-of-interest fidelity, unseen seeds
    interest : dict; name -> (front index or None, design dict, objectives (3,)) at that fidelity
    conditions : list or None; each front design's per-condition figures (a mission study)
    study : str; the study's name
    fidelity : str; how the search objectives were computed, in words
    at_bounds : dict; design of interest -> {variable: 'lower' or 'upper'}, its variables on a bound of the box
    """

    names: tuple[str, ...]
    X: np.ndarray
    F: np.ndarray
    verified: np.ndarray | None
    interest: dict
    conditions: list | None
    study: str
    fidelity: str
    at_bounds: dict = field(default_factory=dict)

    def hover(self, i: int) -> str:
        """Point ``i``'s name (the designs of interest it is), design and objectives with units (HTML)."""
        names = [n for n, (index, _, _) in self.interest.items() if index == i]
        title = (" = ".join(names) + f" (front point {i})") if names else f"front point {i}"
        design = "<br>".join(f"{n} = {_number(v)} {unit(n)}".rstrip() for n, v in zip(self.names, self.X[i]))
        text = f"<b>{title}</b><br>{design}<br>search: {objectives_text(self.F[i])}"
        if self.verified is not None:
            text += f"<br>verified: {objectives_text(self.verified[i])}"
        return text


def _number(v: float) -> str:
    """A design value for a label: whole numbers from 100 on (7546 N/m), four significant digits below."""
    return f"{v:.0f}" if abs(v) >= 100 else f"{v:.4g}"


def unit(name: str) -> str:
    """The unit of a design variable or vehicle field, for labels ('' when it has none)."""
    from workbench.space import VEHICLE_UNITS
    from workbench.vehicle import DESIGN_NAMES, DESIGN_UNITS
    units = {**dict(zip(DESIGN_NAMES, DESIGN_UNITS)), **VEHICLE_UNITS}
    return "" if units.get(name, "-") in ("-", "1") else units[name]


def objectives_text(f) -> str:
    """F1, F2, F3 with their units, each to the digits its noise allows: 'F1 = 0.2813 m/s², F2 = 0.1047,
    F3 = 38.00 mm'."""
    return f"F1 = {f[0]:.4f} m/s², F2 = {f[1]:.4f}, F3 = {f[2]:.2f} mm"


def bounds_text(at_bounds: dict, *, short: bool = False) -> str:
    """A design's variables on a bound of the search box, for a label (``short``: ', 4 on a bound') or a
    hover line ('<br>on a bound: k_front (lower), c_rear (upper)'); '' when none is."""
    if not at_bounds:
        return ""
    if short:
        return f", {len(at_bounds)} on a bound"
    return "<br>on a bound: " + ", ".join(f"{n} ({side})" for n, side in at_bounds.items())


def result_front_data(result) -> FrontData:
    """The front of a :class:`~workbench.optimize.StudyResult` in memory, as :func:`front_data` reads it."""
    study = result.study
    at = {tuple(x): i for i, x in enumerate(result.front_X)}
    interest = {n: (None if n == "x_R" else at.get(tuple(v["design"][k] for k in study.space.names)), v["design"],
                    np.asarray(v["objectives"], dtype=float)) for n, v in result.interest.items()}
    conditions = None if result.front_conditions is None else [  # objectives by name, as summary.json has them
        [{**c, "objectives": dict(zip(OBJECTIVES, c["objectives"]))} for c in per] for per in result.front_conditions]
    return FrontData(tuple(study.space.names), np.asarray(result.front_X), np.asarray(result.front_F),
                     result.verified_F, interest, conditions, study.name, search_fidelity(study.fidelity),
                     {n: dict(v.get("at_bounds") or {}) for n, v in result.interest.items()})


def front_data(folder: str | Path) -> FrontData:
    """The front of the study folder ``folder`` (its ``summary.json``)."""
    path = Path(folder) / "summary.json"
    if not path.is_file():
        raise InputError("study folder", str(folder), "a finished study's folder, with its summary.json "
                         "(written by workbench optimize)")
    summary = json.loads(path.read_text(encoding="utf-8"))
    front = summary["front"]
    names = tuple(front[0]["design"])
    X = np.array([[p["design"][n] for n in names] for p in front])
    F = np.array([[p["objectives"][k] for k in OBJECTIVES] for p in front])
    verified = (np.array([[p["verified_objectives"][k] for k in OBJECTIVES] for p in front])
                if all("verified_objectives" in p for p in front) else None)
    at = {tuple(x): i for i, x in enumerate(X)}
    interest = {"x_R": (None, summary["reference"]["design"],
                        np.array([summary["reference"]["objectives"][k] for k in OBJECTIVES]))}
    for n, v in summary["designs_of_interest"].items():
        interest[n] = (at.get(tuple(v["design"][k] for k in names)), v["design"],
                       np.array([v["objectives"][k] for k in OBJECTIVES]))
    conditions = [p["conditions"] for p in front] if all("conditions" in p for p in front) else None
    return FrontData(names, X, F, verified, interest, conditions, summary["study"],
                     search_fidelity(summary["fidelity"]),
                     {n: dict(v.get("at_bounds") or {}) for n, v in summary["designs_of_interest"].items()})


#: plotly's configuration for every figure the workbench makes: nothing in it can send the user's designs off
#: this machine. plotly.js offers "Share chart..." (an upload to Plotly Cloud) when ``showSendToCloud`` is on, as
#: plotly.py turns it on; its logo links to plotly's site. Both are off, the buttons removed, no server named
#: (plotly.py 7 knows no other sharing option: showLink and showEditInChartStudio are refused as unknown).
PLOTLY_CONFIG = {"displaylogo": False, "showSendToCloud": False, "plotlyServerURL": "",
                 "modeBarButtonsToRemove": ["sendChartToCloud", "sendDataToCloud"]}

#: The height of the explorer's 3-D front, px: with its panel's first figure below it on one laptop screen.
EXPLORER_HEIGHT = 470


def front_figure(data: FrontData, *, widget: bool = False):
    """The 3-D front as a plotly figure (a ``FigureWidget`` with ``widget``): the search front, the
    verified front hollow, the designs of interest at their re-evaluated objectives, each joined by a dotted
    line to its search and verified points, and a legend entry for the selection's colour. Each marker's
    ``customdata`` is its front index (−1 for x_R, which is not on the front); trace 0 holds the front
    points in front order."""
    import plotly.graph_objects as go
    F = data.F
    every = list(range(len(F)))
    traces = [go.Scatter3d(x=F[:, 0], y=F[:, 1], z=F[:, 2], mode="markers", name=f"front ({data.fidelity})",
                           marker=dict(color=FRONT_MARKER[0], size=FRONT_MARKER[1]), customdata=every,
                           text=[data.hover(i) for i in every], hoverinfo="text")]
    if data.verified is not None:
        V = data.verified
        traces.append(go.Scatter3d(x=V[:, 0], y=V[:, 1], z=V[:, 2], mode="markers", name="verified (unseen seeds)",
                                   marker=dict(size=4, color="rgba(0,0,0,0)", line=dict(color="royalblue", width=1)),
                                   customdata=every, text=[data.hover(i) for i in every], hoverinfo="text"))
    for name, (index, design, f) in data.interest.items():
        bounds = data.at_bounds.get(name) or {}
        label = name + ("" if index is None else f" (front point {index})") + bounds_text(bounds, short=True)
        colour = INTEREST_COLOURS.get(name, "orange")
        traces.append(go.Scatter3d(x=[f[0]], y=[f[1]], z=[f[2]], mode="markers", name=label, legendgroup=name,
                                   marker=dict(size=7, color=colour, symbol="diamond"),
                                   customdata=[-1 if index is None else index],
                                   text=[f"<b>{label}</b><br>" + "<br>".join(f"{k} = {_number(v)} {unit(k)}".rstrip()
                                                                             for k, v in design.items())
                                         + f"<br>re-evaluated: {objectives_text(f)}" + bounds_text(bounds)],
                                   hoverinfo="text"))
        if index is not None:  # one design in three places: search, verified, re-evaluated, joined
            path = [F[index]] + ([] if data.verified is None else [data.verified[index]]) + [f]
            P = np.array(path)
            traces.append(go.Scatter3d(x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="lines", legendgroup=name,
                                       showlegend=False, line=dict(color=colour, width=3, dash="dot"),
                                       hoverinfo="skip", name=f"{name}: search, verified, re-evaluated"))
    traces.append(go.Scatter3d(x=[None], y=[None], z=[None], mode="markers", name="selected point (click one)",
                               marker=dict(color=SELECTED_MARKER[0], size=SELECTED_MARKER[1]), hoverinfo="skip"))
    # The explorer's figure leaves its linked panel room below it: a click's spectrum then starts within an
    # 857 px browser viewport scrolled to the figure (the report's page has no panel).
    layout = go.Layout(title=f"Pareto front of {data.study}", margin=dict(l=0, r=0, t=40, b=0),
                       height=EXPLORER_HEIGHT if widget else 560,
                       scene=dict(xaxis_title=OBJECTIVE_AXES[0], yaxis_title=OBJECTIVE_AXES[1],
                                  zaxis_title=OBJECTIVE_AXES[2]),
                       legend=dict(x=0, y=1, font=dict(size=11)))
    if not widget:
        return go.Figure(data=traces, layout=layout)  # its page takes PLOTLY_CONFIG (htmlreport.report_html)
    figure = go.FigureWidget(data=traces, layout=layout)
    figure._config = dict(PLOTLY_CONFIG)  # the widget's plotly.js configuration (synced to the browser)
    return figure
