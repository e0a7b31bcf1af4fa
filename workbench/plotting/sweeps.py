"""What-if figures: the seat spectrum and its bands (with :class:`WhatIfView` for a slider), road and
parameter sweeps, the equivalent-linear error map and Sobol indices.
"""

from __future__ import annotations


import numpy as np
from matplotlib.figure import Figure

from workbench.comfort import wk_response
from workbench.road import Road
from workbench.plotting.common import _OBJ_LABELS, _axes, _canvas_png, _distinct, _figure


#: Lines above this fraction of the Nyquist frequency are left out of the what-if spectrum's y-range:
#: the Newmark response vanishes at the Nyquist frequency (the recurrence responds at (2/dt) tan(ω dt/2)).
NYQUIST_MARGIN = 0.95


def what_if_figure(current, reference=None, *, labels: tuple[str, str] = ("design", "x_R"),
                   merge_identical: bool = True, fig: Figure | None = None) -> Figure:
    """Seat-acceleration PSD with Wk, and Wk-weighted band RMS, of a :class:`~workbench.whatif.WhatIf`
    (beside a reference one; equal spectra are drawn once, labelled "identical", unless
    ``merge_identical`` is False: a slider's view keeps both lines to move one)."""
    # the reference first, so that it keeps the first colour as in the time-history figures
    items = ([(labels[1], reference)] if reference is not None else []) + [(labels[0], current)]
    if merge_identical:
        items = [(label, items[i][1]) for i, label in _distinct([n for n, _ in items], [w.seat_psd for _, w in items])]
    fig = _figure(fig, (11, 4.6))
    ax1, ax2 = fig.subplots(1, 2)
    for label, w in items:
        o = w.objectives
        ax1.loglog(w.f, w.seat_psd, lw=1, label=f"{label}: F1 {o['F1']:.3f} m/s², F2 {o['F2']:.4f}, "
                   f"F3 {o['F3']:.1f} mm")
    peak = max(w.seat_psd.max() for _, w in items)
    # Every line in view but the Newmark response's zero at the Nyquist frequency (1e-60 of the peak, which
    # would squash the spectrum into the top of the panel): marked and named instead.
    nyquist = 0.5 / current.road.dt
    low = min(w.seat_psd[(w.seat_psd > 0) & (w.f < NYQUIST_MARGIN * nyquist)].min() for _, w in items)
    ax1.set_ylim(low / 2, peak * 3)
    if current.f.max() >= NYQUIST_MARGIN * nyquist:
        ax1.vlines(nyquist, 0, 1, transform=ax1.get_xaxis_transform(), color="0.4", lw=0.8, ls=":")  # not a line
        # along the line from the top, where no spectrum reaches (they fall by decades towards the Nyquist line)
        ax1.text(nyquist, peak * 2, f" Nyquist {nyquist:g} Hz: Newmark's zero ", rotation=90, ha="right", va="top",
                 fontsize="x-small", color="0.3")
    ax1.set(xlabel="frequency (Hz)", ylabel="seat acceleration PSD ((m/s²)²/Hz)",
            title=_verdict(labels[0], current))
    ax1.grid(True, which="both", alpha=0.3)
    wk = ax1.twinx()
    wk.semilogx(current.f, np.abs(wk_response(current.f)), "k--", lw=0.8)
    wk.set(ylim=(0, 1.2), ylabel="Wk (-), dashed")
    ax1.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.16), ncols=1,  # below: covers no line
               title="frequency-domain estimates (noise-free)", title_fontsize="small")
    x = np.arange(current.band_centre.size)
    width = 0.8 / len(items)  # bars in the same order and colours as the spectra
    for k, (label, w) in enumerate(items):
        ax2.bar(x + k * width, w.weighted_band_rms, width=width, label=label)
    ax2.set_xticks(x[::3], [f"{c:g}" for c in current.band_centre[::3]])
    ax2.set(xlabel="one-third-octave band (Hz)", ylabel="W_i a_i (m/s²)", title="F1 by bands")
    ax2.legend()
    return fig


def _verdict(label: str, w) -> str:
    """The spectrum's title: which design, on which road, and its comfort reaction."""
    return f"{label}, class {w.road.road_class} at {w.road.speed:g} m/s: {w.comfort}"


class WhatIfView:
    """:func:`what_if_figure` for a slider: drawn in full once, then only what a design change moves
    (its spectrum, its bars, the legend and the title) is redrawn over the cached rest of the figure
    (blitting), and :meth:`png` encodes it. A change of road or reference, or bars outside the
    drawn range, redraws in full. The image is the same as :func:`what_if_figure` draws."""

    def __init__(self, current, reference, *, dpi: int = 80, label: str = "design") -> None:
        self.dpi = dpi
        self.label = label  # the design's name in the legend and the title
        self.full_draws = 0  # how often the whole figure was drawn (the first time included)
        self._full(current, reference)

    def _full(self, current, reference) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        self.figure = what_if_figure(current, reference, labels=(self.label, "x_R"), merge_identical=False)
        self.figure.set_dpi(self.dpi)
        self._canvas = FigureCanvasAgg(self.figure)
        ax1, ax2 = self.figure.axes[0], self.figure.axes[1]
        self._line = ax1.get_lines()[1]
        self._bars = ax2.patches[current.band_centre.size:]
        self._legend, self._title, self._bar_legend = ax1.get_legend(), ax1.title, ax2.get_legend()
        self._animated = [self._line, *self._bars, self._legend, self._title, self._bar_legend]
        for artist in self._animated:
            artist.set_animated(True)
        self._canvas.draw()  # everything but the animated artists
        self.figure.set_layout_engine("none")  # keep the laid-out positions for the redraws
        self._background = self._canvas.copy_from_bbox(self.figure.bbox)
        self._reference, self._road = reference, current.road
        self.full_draws += 1
        self._blit(current)

    def _blit(self, current) -> None:
        o = current.objectives
        self._line.set_ydata(current.seat_psd)
        self._legend.get_texts()[1].set_text(f"{self.label}: F1 {o['F1']:.3f} m/s², F2 {o['F2']:.4f}, "
                                             f"F3 {o['F3']:.1f} mm")
        self._title.set_text(_verdict(self.label, current))
        self._bar_legend.get_texts()[1].set_text(self.label)
        for bar, height in zip(self._bars, current.weighted_band_rms):
            bar.set_height(height)
        self._canvas.restore_region(self._background)
        for artist in self._animated:
            self.figure.draw_artist(artist)

    def update(self, current, reference, *, label: str | None = None) -> None:
        """Show ``current`` (named ``label``, default the last name) beside ``reference`` (what-if results on
        one road)."""
        self.label = self.label if label is None else label
        same = reference is self._reference and current.road == self._road
        if not same or current.weighted_band_rms.max() > self.figure.axes[1].get_ylim()[1]:
            self._full(current, reference)
        else:
            self._blit(current)

    def png(self) -> bytes:
        """The figure as it stands, PNG."""
        return _canvas_png(self._canvas)


def road_sweep_figure(values: np.ndarray, classes, speeds, *, current: tuple[str, float] | None = None,
                      fig: Figure | None = None) -> Figure:
    """Objectives over road class × speed (from :func:`workbench.whatif.sweep_road`). Points outside the linear
    car's range (:func:`workbench.objectives.outside_linear_range`) are crossed out, and the ``current`` road
    (class, speed) is starred; both are lines, present even when empty, so that a slider redraws only data."""
    from workbench.objectives import LIFT_OFF_F2, STROKE_LIMIT, outside_linear_range
    fig = _figure(fig, (13, 4))
    axes = fig.subplots(1, 3)
    speeds = np.asarray(speeds, dtype=float)
    out = outside_linear_range(values)  # (classes, speeds)
    row = None if current is None or current[0] not in classes else list(classes).index(current[0])
    for k, ax in enumerate(axes):
        for i, c in enumerate(classes):
            ax.semilogy(speeds, values[i, :, k], marker="o", ms=3, label=f"class {c}")
        i, j = np.nonzero(out)
        ax.semilogy(speeds[j], values[i, j, k], ls="none", marker="x", ms=9, color="red",
                    label=f"outside the linear car: F2 >= {LIFT_OFF_F2:g} (lift-off) or F3 > {STROKE_LIMIT:g} mm")
        at = [] if row is None else [int(np.argmin(np.abs(speeds - current[1])))]
        x, y = ([current[1]], [np.interp(current[1], speeds, values[row, :, k])]) if at else ([], [])
        ax.semilogy(x, y, ls="none", marker="*", ms=14, color="black", label="this road")
        ax.set(xlabel="speed (m/s)", ylabel=_OBJ_LABELS[k], title=_OBJ_LABELS[k].split(" (")[0])
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize="x-small", ncol=2)
    fig.suptitle("Road class × speed (frequency domain)")
    return fig


#: The smallest y-range of a sweep panel, relative to its mean value: a curve that varies less is
#: drawn on this range, so that its axis does not blow a fraction of a percent up to the full height.
SWEEP_MIN_SPAN = 0.05


def parameter_sweep_figure(name: str, values, objectives: np.ndarray, unit: str, current: float | None = None,
                           road: Road | None = None, *, fig: Figure | None = None) -> Figure:
    """Objectives against one design variable (from :func:`workbench.whatif.sweep_parameter`), on ``road``
    (named in the title)."""
    fig = _figure(fig, (13, 3.6))
    axes = fig.subplots(1, 3)
    for k, ax in enumerate(axes):
        y = objectives[:, k]
        ax.plot(values, y)
        if current is not None:
            ax.axvline(current, color="k", ls=":", lw=1)
        ax.set(xlabel=f"{name} ({unit})", ylabel=_OBJ_LABELS[k])
        mid, span = 0.5 * (y.max() + y.min()), y.max() - y.min()
        if span < SWEEP_MIN_SPAN * abs(mid):  # a tiny effect is drawn tiny, not stretched over the panel
            half = 0.5 * SWEEP_MIN_SPAN * abs(mid)
            ax.set_ylim(mid - half, mid + half)
            ax.set_title(f"varies by {100 * span / abs(mid):.2g} % over the range", fontsize="small")
        ax.grid(True, alpha=0.3)
    where = f", class {road.road_class} at {road.speed:g} m/s (frequency domain)" if road is not None else ""
    fig.suptitle(f"One parameter at a time: {name}{where}")
    return fig


def _text_colour(im, value: float) -> str:
    """Black or white, whichever reads on the cell colour of ``value`` in the image ``im`` (its relative
    luminance, ITU-R BT.709 weights, against 0.5)."""
    r, g, b, _ = im.cmap(im.norm(value))
    return "black" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.5 else "white"


def equivalent_sweep_figure(sweep, *, fig: Figure | None = None) -> Figure:
    """The equivalent-linear estimate's error against the nonlinear time domain over road class × speed
    (a :class:`~workbench.compare.EquivalentSweep`), beside the share of time the elements are engaged."""
    err, frac = 100.0 * sweep.relative_error, 100.0 * sweep.contact_fraction
    fig = _figure(fig, (14, 3.8))
    axes = fig.subplots(1, 4)
    panels = [(err[..., j], f"{n}: estimate − time (%)", "RdBu_r") for j, n in enumerate(("F1", "F2", "F3"))]
    panels.append((frac, "elements engaged (% of time, worst)", "Oranges"))
    for ax, (values, title, cmap) in zip(axes, panels):
        lim = max(5.0, float(np.nanmax(np.abs(values))))
        im = ax.imshow(values, cmap=cmap, vmin=-lim if cmap == "RdBu_r" else 0.0, vmax=lim, aspect="auto")
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                ax.text(j, i, f"{values[i, j]:+.1f}" if cmap == "RdBu_r" else f"{values[i, j]:.1f}", ha="center",
                        va="center", fontsize="small", color=_text_colour(im, values[i, j]))
        ax.set(xticks=range(len(sweep.speeds)), xticklabels=[f"{s:g}" for s in sweep.speeds], xlabel="speed (m/s)",
               yticks=range(len(sweep.classes)), yticklabels=sweep.classes, ylabel="road class", title=title)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle("Equivalent linearization against the nonlinear time domain: the error of each objective "
                 "beside the share of time the elements act")
    return fig


def sensitivity_bars(result, output: str, ax=None):
    """One output's Sobol indices (a :class:`workbench.sobol.SensitivityResult`) as paired bars,
    first-order and total, with their 95 % intervals, drawn in ``ax`` (a new figure's if None); returns ``ax``."""
    j = result.outputs.index(output)
    ax = _axes(ax, (4.5, 3.8))
    x = np.arange(len(result.inputs))
    ax.bar(x - 0.2, result.S1[j], 0.4, yerr=result.S1_conf[j], capsize=2, label="first order S1")
    ax.bar(x + 0.2, result.ST[j], 0.4, yerr=result.ST_conf[j], capsize=2, label="total ST")
    ax.set_xticks(x, result.inputs, rotation=45, ha="right", fontsize="small")
    ax.set(ylim=(min(0.0, float(np.min(result.S1[j] - result.S1_conf[j]))) - 0.02, 1.05), title=output,
           ylabel="Sobol index")
    ax.grid(True, axis="y", alpha=0.3)
    return ax


def sensitivity_figure(result, *, fig: Figure | None = None) -> Figure:
    """Every output's Sobol indices, one panel each (:func:`sensitivity_bars`)."""
    n = len(result.outputs)
    fig = _figure(fig, (3.6 * n + 1.5, 3.8))
    axes = np.atleast_1d(fig.subplots(1, n))
    for ax, output in zip(axes, result.outputs):
        sensitivity_bars(result, output, ax)
    axes[-1].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle(f"Sobol indices ({result.method}, N = {result.samples}, {result.evaluations} evaluations)"
                 + (f": {result.study}" if result.study else ""))
    return fig
