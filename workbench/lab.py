"""JupyterLab helpers: panels that widgets update in place, and the interactive front.

A :class:`Panel` is a fixed set of output slots (IPython display handles). A widget callback
calls :meth:`Panel.show` with new objects (figures, DataFrames, results, Markdown), which replaces
what each slot shows. Unlike an ``ipywidgets.Output`` area it captures nothing: the update is one
``update_display_data`` message, so a notebook run headless (``jupyter nbconvert --execute``,
papermill) never waits on widget output, and in JupyterLab the slots change where they stand.

:class:`FrontExplorer` draws a study's front as a plotly ``FigureWidget`` whose clicks fill such a
panel. Needs the ``lab`` extra (IPython, anywidget). Computes nothing: it calls the drivers.
"""

from __future__ import annotations

import numpy as np
from IPython.display import DisplayHandle, Image, Markdown, display

from workbench.errors import InputError
from workbench.interactive import FRONT_MARKER, SELECTED_MARKER
from workbench.objectives import OBJECTIVES


class Panel:
    """``slots`` output slots shown where the panel is created; :meth:`show` fills them in order.

    >>> panel = Panel(2)                       # doctest: +SKIP
    >>> panel.show(Markdown("**x_R**"), fig)   # doctest: +SKIP
    """

    def __init__(self, slots: int = 1) -> None:
        if not isinstance(slots, int) or isinstance(slots, bool) or slots < 1:
            raise InputError("slots", slots, "an integer >= 1 (the objects a panel shows at once)")
        self.handles = [DisplayHandle() for _ in range(slots)]
        for handle in self.handles:
            handle.display(Markdown(""))

    def show(self, *objects) -> None:
        """Show ``objects`` in the slots, in order; slots beyond them are emptied."""
        if len(objects) > len(self.handles):
            raise InputError("objects", len(objects), f"at most {len(self.handles)} (this panel's slots)")
        self.fill(objects)

    def fill(self, objects) -> None:
        """Show the items of ``objects`` in the slots, in order, each as soon as it is made (an iterator's items
        appear one by one); slots beyond them are emptied."""
        shown = 0
        for shown, obj in enumerate(objects, start=1):
            if shown > len(self.handles):
                raise InputError("objects", shown, f"at most {len(self.handles)} (this panel's slots)")
            self.handles[shown - 1].update(obj)
        for handle in self.handles[shown:]:
            handle.update(Markdown(""))

    def update(self, slot: int, obj) -> None:
        """Show ``obj`` in one slot (0-based), leaving the others as they are."""
        if not isinstance(slot, int) or not 0 <= slot < len(self.handles):
            raise InputError("slot", slot, f"an integer in [0, {len(self.handles) - 1}]")
        self.handles[slot].update(obj)


#: How long a control must rest before a debounced callback runs, s: longer than the gap between the key
#: presses or drag events of one move, short enough to read as an answer to it.
DEBOUNCE_S = 0.3


def debounce(callback, wait: float = DEBOUNCE_S):
    """``callback`` run once, ``wait`` s after the last of a burst of calls (a slider dragged, a key held), on the
    kernel's event loop: the kernel is idle in between, so the control's own answer (the what-if) comes at once
    and the slower figures follow when the control rests. Called outside an event loop, it runs at once."""
    import asyncio
    pending = []

    def call(*args, **kwargs):
        for handle in pending:
            handle.cancel()
        pending.clear()
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:  # a script, or a test: no loop to wait on
            return callback(*args, **kwargs)
        pending.append(loop.call_later(wait, lambda: callback(*args, **kwargs)))
    return call


#: The live readout's objectives: name, unit and digits (the frequency-domain estimates are noise-free; F1 and
#: F2 to four decimals, F3 to 0.01 mm, as the tables print them).
READOUT = (("F1", "m/s²", 4), ("F2", "", 4), ("F3", "mm", 2))


def readout(current, reference) -> str:
    """The what-if's live readout, HTML: F1, F2 and F3 of the design on the sliders beside x_R's on the same
    road, and each change against x_R in % (green when lower, the better; red when higher). ``current`` and
    ``reference``: :class:`~workbench.whatif.WhatIf` answers on one road."""
    import html
    if current.road != reference.road:
        raise InputError("reference.road", _road_text(reference.road), f"the current design's road, "
                         f"{_road_text(current.road)} (a change against x_R on another road means nothing)")
    rows = []
    for name, units, digits in READOUT:
        value, base = current.objectives[name], reference.objectives[name]
        change = 100.0 * (value / base - 1.0)
        colour = "#1a7f37" if change < -0.05 else ("#cf222e" if change > 0.05 else "inherit")
        rows.append(f"<tr><td style='text-align:left'>{name}</td><td>{value:.{digits}f}</td><td>{base:.{digits}f}</td>"
                    f"<td style='color:{colour}'>{change:+.1f} %</td><td style='text-align:left'>{units}</td></tr>")
    return ("<table style='font-variant-numeric: tabular-nums'><tr><th></th><th>sliders</th><th>x_R</th>"
            "<th>change</th><th></th></tr>" + "".join(rows) + "</table>"
            f"<div>{html.escape(_road_text(current.road))}, frequency domain: "
            f"<i>{html.escape(current.comfort)}</i></div>")


def _road_text(road) -> str:
    return f"{road.label} at {road.speed:g} m/s"


class FrontExplorer:
    """A finished study's three-objective front that rotates and tells each point, with linked panels.

    ``source``: a :class:`~workbench.optimize.StudyResult` (also one run in memory) or a study
    folder written by ``workbench optimize``. Shown in a notebook (the last expression of a cell),
    it draws the front as a plotly ``FigureWidget``: drag to rotate, hover a point for its design
    and objectives. A click on a front point (or :meth:`select`) highlights it and fills the panels:
    its seat-acceleration spectrum beside x_R's, the design beside x_R as a table, its time history,
    and with conditions its objectives at each one. The study's first condition's road and vehicle
    are used for the spectrum and the history.
    """

    def __init__(self, source, *, history_seconds: float = 5.0) -> None:
        import json
        from pathlib import Path

        from workbench.interactive import front_data, front_figure, result_front_data  # plotly: at first use
        from workbench.study import study_from_mapping
        if hasattr(source, "front_F"):
            from workbench.report import front_csv
            self.data, self.study = result_front_data(source), source.study
            self._csv = front_csv(source)
        else:
            folder = Path(source)
            self._csv = (folder / "front.csv").read_text(encoding="utf-8") if (folder / "front.csv").is_file() else None
            self.data = front_data(folder)
            self.study = study_from_mapping(json.loads((folder / "study.json").read_text(encoding="utf-8")),
                                            folder / "study.json")
        self.history_seconds = float(history_seconds)
        self.figure = front_figure(self.data, widget=True)
        for trace in self.figure.data:  # every marker answers a click: the front, the verified points, the diamonds
            if trace.customdata is not None:
                trace.on_click(self._clicked)
        tp = self.data.interest.get("x_TP", (None,))[0]
        self.selected = 0 if tp is None else tp
        self.panel: Panel | None = None
        # x_R's spectrum, the spectrum's and the time history's views: made at the first pick
        self._reference = self._spectrum = self._history = None

    @property
    def selected_design(self):
        """The selected front point as a :class:`~workbench.vehicle.Design` (its six suspension variables)."""
        from workbench.vehicle import Design
        return Design.from_array(self.study.space.split(self.data.X[self.selected][None], self.study.vehicle)[0][0])

    @property
    def selected_vehicle(self):
        """The study's car with the selected point's searched vehicle fields (the study's car if it searches none)."""
        return self.study.space.vehicle_of(self.data.X[self.selected], self.study.vehicle)

    def copy_text(self, index: int | None = None) -> str:
        """Front point ``index`` (default the selected one) as the options ``workbench evaluate`` accepts back
        (:meth:`workbench.space.DesignSpace.cli_options`): the six, the searched vehicle fields, the controller."""
        return self.study.space.cli_options(self.data.X[self.selected if index is None else index])

    def download_link(self) -> str:
        """An HTML link that saves the study's ``front.csv`` from the page itself (a data URI: nothing is sent
        anywhere); empty when the folder has no front.csv."""
        import base64
        import html
        if self._csv is None:
            return ""
        data = base64.b64encode(self._csv.encode("utf-8")).decode("ascii")
        return (f'<a download="{html.escape(self.data.study)}-front.csv" href="data:text/csv;base64,{data}">'
                f"Download the front ({len(self.data.F)} designs, front.csv)</a>")

    def _ipython_display_(self) -> None:
        from IPython.display import HTML
        display(self.figure)
        self.panel = Panel(4)  # right below the figure: a click's spectrum in view (the link after it)
        if self._csv is not None:
            display(HTML(self.download_link()))
        self.select(self.selected)

    def _clicked(self, trace, points, state) -> None:
        if points.point_inds:
            index = int(trace.customdata[points.point_inds[0]])  # the front index (−1: x_R, not on the front)
            if index >= 0:
                self.select(index)

    def select(self, index: int) -> None:
        """Highlight front point ``index`` and show its panels."""
        n = len(self.data.F)
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < n:
            raise InputError("index", index, f"a front point, an integer in [0, {n - 1}]")
        self.selected = int(index)
        colour, size = [FRONT_MARKER[0]] * n, [FRONT_MARKER[1]] * n
        colour[self.selected], size[self.selected] = SELECTED_MARKER
        with self.figure.batch_update():
            self.figure.data[0].marker.color = colour
            self.figure.data[0].marker.size = size
        if self.panel is not None:  # each panel shown as soon as it is made: the spectrum first, on screen
            self.panel.fill(self._parts(self.selected))

    def views(self, index: int) -> list:
        """The panels of front point ``index``, as :meth:`_parts` makes them, in a list."""
        return list(self._parts(index))

    def _parts(self, index: int):
        """The panels of front point ``index``, made one by one: its seat-acceleration spectrum beside x_R's
        (first: in view under the front after a click; stationary roads), its table beside x_R with the copy
        text, its time history, and its per-condition objectives (or a line saying there are none)."""
        import pandas as pd

        from workbench import plotting
        from workbench.evaluation import simulate
        from workbench.vehicle import Design
        from workbench.whatif import seat_spectrum
        study, data = self.study, self.data
        ref_design = data.interest["x_R"][1]
        # Each objective column names the fidelity it was computed at: the search's, and the designs of
        # interest's (x_R's own means, the point's verified ones); x_R was never searched.
        doi = f"{study.designs_of_interest['realizations']}-realization means"
        search = [f"{k} ({data.fidelity})" for k in OBJECTIVES]
        verified = [f"{k} ({doi})" for k in OBJECTIVES]
        rows = {"x_R": {**ref_design, **dict(zip(verified, data.interest["x_R"][2]))},
                f"point {index}": {**dict(zip(data.names, data.X[index])), **dict(zip(search, data.F[index]))}}
        if data.verified is not None:
            rows[f"point {index}"] |= dict(zip(verified, data.verified[index]))
        table = (pd.DataFrame(rows).T[[*data.names, *search, *verified]]
                 .style.format("{:.5g}", na_rep="—")  # five significant digits: the objectives' noise is larger
                 .set_caption("F1 in m/s², F3 in mm; the spectrum above is the frequency-domain estimate. "
                              f"Point {index} for the command line: workbench evaluate {self.copy_text(index)}"))
        X = np.array([[ref_design[k] for k in data.names], data.X[index]])
        first = None if study.mission is None else study.mission.conditions[0]
        road = study.road if first is None else first.road
        X6, vehicles = study.space.split(X, study.vehicle if first is None else first.vehicle(study.vehicle))
        per = [vehicles] * 2 if not isinstance(vehicles, list) else vehicles
        labels = ["x_R", f"point {index}"]
        if road.stationary:  # the spectrum redrawn in place over x_R's (cached): only the design's part moves
            if self._reference is None:
                self._reference = seat_spectrum(Design.from_array(X6[0]), road=road, vehicle=per[0])
            current = seat_spectrum(Design.from_array(X6[1]), road=road, vehicle=per[1])
            if self._spectrum is None:
                self._spectrum = plotting.WhatIfView(current, self._reference, label=labels[1])
            else:
                self._spectrum.update(current, self._reference, label=labels[1])
            yield Image(data=self._spectrum.png())
        yield table
        seed = study.designs_of_interest["seed"]
        response = simulate(X6, road=road, vehicle=per if isinstance(vehicles, list) else vehicles, seed=seed,
                            realizations=[0], controller=study.space.controllers(X)).window(self.history_seconds)
        if self._history is None:  # drawn in full once; later picks copy their lines onto it
            self._history = plotting.FigureView(plotting.seat_history_figure)
        yield Image(data=self._history.update(response, labels, seed=seed))
        if data.conditions is not None:
            yield pd.DataFrame({c["name"]: c["objectives"] for c in data.conditions[index]}).T
        else:
            yield Markdown("*One operating point: no per-condition objectives.*")
