"""Figures. The only module that imports matplotlib; it draws results and computes nothing.

Every function takes results of the workbench's analyses (transfer functions, time responses,
what-if spectra, study and refinement results) and returns matplotlib objects built without
pyplot, so it works headless and in notebooks alike:

- a ``*_plot`` (and :func:`sensitivity_bars`) draws one panel on ``ax=`` (a new figure's if None) and
  returns the axes;
- a ``*_figure`` of one panel draws on ``ax=``, one of several panels lays them out on ``fig=``; each
  returns the figure;
- a ``*_figures`` bundles several new figures of those (a study's front and projections, a
  response's Figs. 4-7) for the file writer.

The results' ``plot`` methods call them. :mod:`workbench.output` saves them and names the files.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np
from matplotlib.figure import Figure

from workbench.comfort import wk_response
from workbench.errors import InputError
from workbench.report import search_fidelity
from workbench.road import ROAD_CLASSES, Road, spatial_psd
from workbench.vehicle import CORNERS, DOF_NAMES

_OBJ_LABELS = ("F1 comfort (m/s²)", "F2 road holding (-)", "F3 stroke (mm)")


def _figure(fig: Figure | None, size: tuple[float, float], **kw) -> Figure:
    """``fig``, or a new constrained-layout figure of ``size`` (inches)."""
    return fig if fig is not None else Figure(figsize=size, layout="constrained", **kw)


def _axes(ax, size: tuple[float, float]):
    """``ax``, or the one axes of a new figure of ``size`` (inches)."""
    return ax if ax is not None else _figure(None, size).subplots()


def transmissibility_figure(tf, labels: Sequence[str] | None = None, *, fig: Figure | None = None) -> Figure:
    """|H| from a unit road displacement under the front-right wheel to the seat acceleration
    and to the front-right dynamic wheel load, for the designs of a
    :class:`~workbench.transfer.TransferFunctions`."""
    f = tf.f
    labels = list(labels) if labels is not None else [f"design {i + 1}" for i in range(tf.z.shape[0])]
    discretisation = tf.discretisation
    fig = _figure(fig, (10, 4.2))
    ax1, ax2 = fig.subplots(1, 2)
    for i, label in _distinct(labels, [np.concatenate([tf.seat_acceleration[i, :, 0], tf.wheel_load[i, :, 0, 0]])
                                       for i in range(len(labels))]):
        ax1.loglog(f, np.abs(tf.seat_acceleration[i, :, 0]), label=label)
        ax2.loglog(f, np.abs(tf.wheel_load[i, :, 0, 0]) / 1e3, label=label)
    ax1.set(xlabel="frequency (Hz)", ylabel="|seat acceleration / road displacement| (m/s² per m)",
            title="Road (FR wheel) to seat acceleration")
    ax2.set(xlabel="frequency (Hz)", ylabel="|FR wheel load / road displacement| (kN/m)",
            title="Road (FR wheel) to FR dynamic wheel load")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle(f"Transmissibility ({discretisation} model)")
    return fig


def _distinct(labels: Sequence[str], curves: Sequence[np.ndarray]) -> list[tuple[int, str]]:
    """The curves to draw: one of each set of equal curves, its label joining theirs with "identical"
    (two equal curves drawn would hide one another)."""
    out: list[tuple[int, list[str]]] = []
    for i, (label, curve) in enumerate(zip(labels, curves)):
        same = next((entry for entry in out if np.array_equal(curves[entry[0]], curve)), None)
        if same is None:
            out.append((i, [label]))
        else:
            same[1].append(label)
    return [(i, " = ".join(names) + (" (identical)" if len(names) > 1 else "")) for i, names in out]


_INTEREST_STYLE = {"x_R": ("k", "*"), "x_T1": ("tab:blue", "s"), "x_T2": ("tab:green", "^"),
                   "x_T3": ("tab:purple", "v"), "x_TP": ("tab:red", "D")}


def _merged_interest(interest: dict) -> list[tuple[str, str, str, np.ndarray]]:
    """(label, colour, marker, objectives) of the designs of interest, one marker for designs at the same
    objectives (x_T1 = x_TP), so that none hides another unnamed."""
    groups: list[list] = []
    for name, item in interest.items():
        f = np.asarray(item["objectives"], dtype=float)
        same = next((g for g in groups if np.array_equal(g[1], f)), None)
        if same is None:
            groups.append([[name], f])
        else:
            same[0].append(name)
    return [(" = ".join(names), *_INTEREST_STYLE.get(names[-1], ("tab:orange", "o")), f) for names, f in groups]


def front_plot(front_F: np.ndarray, interest: dict | None = None, *, ax=None, front_label: str = "Pareto front",
               interest_label: str = "", feasible: np.ndarray | None = None):
    """The 3-D front (F1, F2, F3) with the designs of interest on ``ax``, a 3-D axes (a new figure's
    if None); ``feasible`` (n,) marks the designs that violate the constraints. Returns the axes."""
    bad = np.zeros(len(front_F), bool) if feasible is None else ~np.asarray(feasible, dtype=bool)
    ax = ax if ax is not None else Figure(figsize=(7, 6), layout="constrained").add_subplot(projection="3d")
    ax.scatter(front_F[~bad, 0], front_F[~bad, 1], front_F[~bad, 2], c="0.55", s=18, label=front_label)
    if bad.any():
        ax.scatter(front_F[bad, 0], front_F[bad, 1], front_F[bad, 2], c="tab:red", marker="x", s=30,
                   label="infeasible (violates the constraints)")
    for label, colour, marker, f in _merged_interest(interest or {}):
        ax.scatter([f[0]], [f[1]], [f[2]], c=colour, marker=marker, s=80, label=f"{label}{interest_label}",
                   depthshade=False)
    ax.set_xlabel(_OBJ_LABELS[0])
    ax.set_ylabel(_OBJ_LABELS[1])
    ax.set_zlabel(_OBJ_LABELS[2])
    ax.set_title("Pareto front and designs of interest")
    ax.legend(loc="upper left", fontsize="small")
    return ax


def front_projections_figure(front_F: np.ndarray, interest: dict | None = None, *, front_label: str = "Pareto front",
                             interest_label: str = "", feasible: np.ndarray | None = None,
                             verified_F: np.ndarray | None = None, verified_label: str = "verified",
                             fig: Figure | None = None) -> Figure:
    """The front's three pairwise projections (F1-F2, F1-F3, F2-F3) with the designs of interest, on
    ``fig`` (a new figure if None). ``feasible`` (n,) marks the designs that violate the constraints
    (red crosses); ``verified_F`` (n, 3): the same designs re-evaluated at another fidelity, drawn
    hollow and joined to their search values."""
    bad = np.zeros(len(front_F), bool) if feasible is None else ~np.asarray(feasible, dtype=bool)
    fig = _figure(fig, (13, 4.2))
    axes = fig.subplots(1, 3)
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
        ax.scatter(front_F[~bad, i], front_F[~bad, j], c="0.55", s=18, label=front_label)
        if bad.any():
            ax.scatter(front_F[bad, i], front_F[bad, j], c="tab:red", marker="x", s=30,
                       label="infeasible (violates the constraints)")
        if verified_F is not None:
            ax.scatter(verified_F[:, i], verified_F[:, j], facecolors="none", edgecolors="tab:blue", s=24,
                       label=verified_label)
            for a, b in zip(front_F, verified_F):
                ax.plot([a[i], b[i]], [a[j], b[j]], color="tab:blue", lw=0.4, alpha=0.5)
        for label, colour, marker, f in _merged_interest(interest or {}):
            ax.scatter(f[i], f[j], c=colour, marker=marker, s=70, label=f"{label}{interest_label}")
        ax.set(xlabel=_OBJ_LABELS[i], ylabel=_OBJ_LABELS[j], title=f"{_OBJ_LABELS[i].split()[0]} against "
               f"{_OBJ_LABELS[j].split()[0]}")
        ax.grid(True, alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=4,
               fontsize="small")  # below the panels: it covers no point
    return fig


def front_figures(front_F: np.ndarray, interest: dict, *, front_label: str = "Pareto front",
                  interest_label: str = "", feasible: np.ndarray | None = None,
                  verified_F: np.ndarray | None = None, verified_label: str = "verified") -> tuple[Figure, Figure]:
    """The 3-D Pareto front (:func:`front_plot`) and its projections (:func:`front_projections_figure`),
    two new figures. Designs of interest are drawn at their re-evaluated objectives; ``front_label``
    and ``interest_label`` say at which fidelity each marker set was computed."""
    fig3 = _figure(None, (7, 6))
    front_plot(front_F, interest, ax=fig3.add_subplot(projection="3d"), front_label=front_label,
               interest_label=interest_label, feasible=feasible)
    return fig3, front_projections_figure(front_F, interest, front_label=front_label, interest_label=interest_label,
                                          feasible=feasible, verified_F=verified_F, verified_label=verified_label)


class TimeHistoryFigures(NamedTuple):
    """The paper's Figs. 4-7 of a response: the seat acceleration, the load factors and the strokes."""

    seat: Figure
    load_factors: Figure
    strokes: Figure


def response_plot(response, *, ax=None, signal: str = "seat", design: int = 0, realization: int = 0,
                  wheel: int = 0, label: str | None = None, **style):
    """One signal of a :class:`~workbench.timedomain.TimeResponse` against time on ``ax`` (a new
    figure's if None): ``signal`` 'seat' (z̈1, m/s²), 'stroke' (f_d of ``wheel``, mm) or 'load_factor'
    (F_d/G of ``wheel``); returns the axes."""
    series = {"seat": (response.seat_acceleration[design, realization], "seat acceleration z̈1 (m/s²)"),
              "stroke": (1000.0 * response.stroke[design, realization, wheel],
                         f"relative displacement f_d {CORNERS[wheel]} (mm)"),
              "load_factor": (response.load_factor[design, realization, wheel], f"F_d / G {CORNERS[wheel]} (-)")}
    if signal not in series:
        raise InputError("signal", signal, "one of " + ", ".join(series))
    y, ylabel = series[signal]
    ax = ax if ax is not None else Figure(figsize=(10, 3.6), layout="constrained").subplots()
    ax.plot(response.time, y, lw=style.pop("lw", 0.9), label=label, **style)
    ax.set(xlabel="time (s)", ylabel=ylabel)
    ax.grid(True, alpha=0.3)
    return ax


def seat_history_figure(response, names: Sequence[str], *, realization: int = 0, seed: int | None = None,
                        dpi: float = 100.0, ax=None) -> Figure:
    """The seat acceleration of the named designs of a response on one realization (paper Fig. 4), on
    ``ax`` (a new figure's if None); returns the figure."""
    road_text = f"road realization {response.realizations[realization]}" + (f" (seed {seed})" if seed is not None
                                                                             else "")
    ax = ax if ax is not None else _figure(None, (10, 3.6), dpi=dpi).subplots()
    for i, name in enumerate(names):
        response_plot(response, ax=ax, design=i, realization=realization, label=name)
    ax.set_title(f"Seat acceleration, {road_text}")
    ax.legend(loc="upper right", fontsize="small")
    return ax.figure


def png(fig: Figure, *, dpi: float | None = None) -> bytes:
    """A figure as PNG bytes, as drawn (no tight bounding box: one draw, for an interactive panel)."""
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def wheel_histories_figure(response, names: Sequence[str], signal: str, *, realization: int = 0,
                           seed: int | None = None, fig: Figure | None = None) -> Figure:
    """One signal ('load_factor' or 'stroke') of the named designs at the four wheels (paper Figs. 5-7), one
    panel per wheel on ``fig`` (a new figure if None), on realization ``realization`` of the response."""
    k = realization
    road_text = f"road realization {response.realizations[k]}" + (f" (seed {seed})" if seed is not None else "")
    fig = _figure(fig, (11, 6))
    axes = fig.subplots(2, 2, sharex=True, sharey=True).ravel()  # one y-range for the four wheels
    for w, ax in enumerate(axes):
        for i, name in enumerate(names):  # the first wide and solid, the others dashed over it: none hides
            response_plot(response, ax=ax, signal=signal, design=i, realization=k, wheel=w, label=name,
                          lw=1.6 if i == 0 else 0.8, ls="-" if i == 0 else "--", alpha=0.7 if i == 0 else 1.0)
        if len(names) == 2:  # close designs hide each other: draw their difference too
            series = response.load_factor if signal == "load_factor" else 1000.0 * response.stroke
            ax.plot(response.time, series[1, k, w] - series[0, k, w], lw=0.8, color="0.35",
                    label=f"{names[1]} − {names[0]}")
        ax.set(title=f"wheel {CORNERS[w]}", xlabel="time (s)" if w >= 2 else "",
               ylabel=("F_d / G (-)" if signal == "load_factor" else "relative displacement f_d (mm)")
               if w % 2 == 0 else "")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=3)
    fig.suptitle(("Dynamic load factors" if signal == "load_factor" else "Suspension strokes") + f", {road_text}")
    return fig


def time_history_figures(response, names: Sequence[str], *, realization: int = 0,
                         seed: int | None = None) -> TimeHistoryFigures:
    """Time histories (paper Figs. 4-7) of a :class:`~workbench.timedomain.TimeResponse`, three new figures:
    the seat acceleration (:func:`seat_history_figure`), the wheel load factors F_di/G_i and the relative
    displacements f_di (:func:`wheel_histories_figure`) of the named designs on realization ``realization``."""
    return TimeHistoryFigures(*(seat_history_figure(response, names, realization=realization, seed=seed),
                                *(wheel_histories_figure(response, names, signal, realization=realization, seed=seed)
                                  for signal in ("load_factor", "stroke"))))


def study_front_figures(result) -> tuple[Figure, Figure]:
    """The 3-D front and its projections of a :class:`~workbench.optimize.StudyResult`, each marker
    set labelled with the fidelity it was computed at, the verified front beside the search's."""
    doi = result.study.designs_of_interest
    search = search_fidelity(result.study.fidelity)
    return front_figures(result.front_F, result.interest, front_label=f"Pareto front ({search})",
                         interest_label=f" ({doi['realizations']}-realization means)",
                         feasible=result.front_feasible, verified_F=result.verified_F,
                         verified_label=f"the front verified ({doi['realizations']}-realization means, unseen seeds)")


def study_front_plot(result, *, ax=None):
    """The 3-D front of a study with its designs of interest on ``ax`` (a 3-D axes; a new figure's if None)."""
    return front_plot(result.front_F, result.interest, ax=ax,
                      front_label=f"Pareto front ({search_fidelity(result.study.fidelity)})",
                      feasible=result.front_feasible)


def objectives_figure(result, *, fig: Figure | None = None) -> Figure:
    """F1, F2 and F3 of each design of an evaluation (either method, or a mission's aggregate), one
    panel each on ``fig`` (a new figure if None), with ± one standard error of the mean where the
    result is sampled (:meth:`~workbench.results.ResultTable.objective_standard_errors`)."""
    F, se = result.objectives(), result.objective_standard_errors()
    fig = fig if fig is not None else Figure(figsize=(11, 3.4), layout="constrained")
    axes = fig.subplots(1, 3)
    x = np.arange(len(F))
    for j, ax in enumerate(axes):
        ax.bar(x, F[:, j], yerr=None if se is None else se[:, j], color="tab:blue", alpha=0.8, capsize=3,
               label="± 1 standard error" if se is not None and j == 0 else None)
        ax.set(xticks=x, xlabel="design", ylabel=_OBJ_LABELS[j], title=_OBJ_LABELS[j].split(" (")[0])
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(result.caption(), fontsize="small")
    return fig


def refinement_figure(front_F: np.ndarray, points, *, fig: Figure | None = None) -> Figure:
    """NSGA-II front and the Ipopt-refined points: arrows from each start to its refined design,
    both at their paired time-domain means."""
    fig = _figure(fig, (13, 4.2))
    axes = fig.subplots(1, 3)
    names = ("F1", "F2", "F3")
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
        ax.scatter(front_F[:, i], front_F[:, j], c="0.6", s=16, label="NSGA-II front (search fidelity)")
        for k, p in enumerate(points):
            if not p.time_start:
                continue
            a = (p.time_start[names[i]], p.time_start[names[j]])
            b = (p.time_refined[names[i]], p.time_refined[names[j]])
            ax.annotate("", xy=b, xytext=a, arrowprops={"arrowstyle": "->", "color": "tab:red"})
            ax.scatter(*a, c="tab:blue", s=30, label="start (time-domain mean)" if k == 0 else None)
            ax.scatter(*b, c="tab:red", marker="D", s=30, label="refined (time-domain mean)" if k == 0 else None)
        ax.set(xlabel=_OBJ_LABELS[i], ylabel=_OBJ_LABELS[j], title=f"{names[i]} against {names[j]}")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small")
    fig.suptitle("Ipopt refinement of the Pareto front")
    return fig


def mode_shape_figure(modal, *, fig: Figure | None = None) -> Figure:
    """Bars of each mass-normalised mode shape over the 8 DOFs, one panel per mode."""
    fig = _figure(fig, (13, 5.5))
    axes = fig.subplots(2, 4, sharey=False).ravel()
    for j, ax in enumerate(axes):
        shape = modal.mode_shapes[j]
        ax.bar(range(8), shape / np.abs(shape).max(), color=["tab:orange"] + ["tab:blue"] * 3 + ["tab:green"] * 4)
        ax.set_xticks(range(8), DOF_NAMES)
        ax.set_ylim(-1.1, 1.1)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(f"mode {j + 1}: {modal.natural_frequencies[j]:.3f} Hz, ζ = {modal.damping_ratios[j]:.2f}",
                     fontsize="medium")
        if j % 4 == 0:
            ax.set_ylabel("shape / max |shape| (-)")
    fig.suptitle("Mode shapes (seat orange, body blue, wheels green)")
    return fig


def road_psd_figure(road: Road, profile, n: np.ndarray, psd: np.ndarray, *, fig: Figure | None = None) -> Figure:
    """One realization's right track: its spatial PSD (``n``, ``psd`` from
    :func:`workbench.road.profile_spatial_psd`) against the ISO 8608 class levels, and the
    first 10 s of the four wheel inputs of ``profile``."""
    fig = _figure(fig, (10, 4.2))
    ax1, ax2 = fig.subplots(1, 2)
    # The periodogram of one period equals the target line by line (deterministic amplitudes);
    # it departs only where harmonics above the Nyquist frequency fold onto the same lines.
    ax1.loglog(n, psd, lw=3, alpha=0.6, color="tab:blue",
               label="one realization (right track): on its class line;\nabove 43 Hz the aliased lines fold in")
    grid = np.geomspace(0.011, 2.83, 50)
    for name in ROAD_CLASSES:
        ax1.loglog(grid, spatial_psd(grid, name), lw=0.8, color="0.4")
        ax1.text(2.9, spatial_psd(2.83, name), name, fontsize="small", va="center")
    ax1.set(xlabel="spatial frequency n (cycles/m)", ylabel="displacement PSD G_d(n) (m³)",
            title=f"ISO 8608 classes A-H; road class {road.road_class}")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize="small")
    t = profile.time
    m = int(np.searchsorted(t, 10.0, side="right"))
    for j, name in enumerate(CORNERS):
        ax2.plot(t[:m], 1000 * profile.displacement[0, j, :m], lw=0.8, label=name)
    ax2.set(xlabel="time (s)", ylabel="road displacement (mm)",
            title=f"Wheel inputs at {road.speed:g} m/s (rear delayed by the wheelbase)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize="small")
    return fig


def convergence_figure(conv, frequency_value: float, label: str, unit: str, *, ax=None) -> Figure:
    """Running mean of a time-domain quantity with its 95 % CI (a :class:`~workbench.compare.Convergence`),
    against the frequency-domain value, on ``ax`` (a new figure's if None); returns the figure."""
    r, mean, half = conv.realizations, conv.mean, conv.half_width
    ax = _axes(ax, (7, 4))
    ax.plot(r, mean, label="time-domain running mean")
    ax.fill_between(r, mean - half, mean + half, alpha=0.25, label="95 % confidence interval")
    ax.axhline(frequency_value, color="k", ls="--", label="frequency domain (Newmark)")
    ax.set(xlabel="realizations", ylabel=f"{label} ({unit})", title=f"Convergence of {label} with realizations")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax.figure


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
        ax1.text(nyquist, low, f" Nyquist {nyquist:g} Hz:\n Newmark's zero ", rotation=90, ha="right", va="bottom",
                 fontsize="x-small", color="0.3")
    ax1.set(xlabel="frequency (Hz)", ylabel="seat acceleration PSD ((m/s²)²/Hz)",
            title=f"Class {current.road.road_class} at {current.road.speed:g} m/s: {current.comfort}")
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


class WhatIfView:
    """:func:`what_if_figure` for a slider: drawn in full once, then only what a design change moves
    (its spectrum, its bars, the legend and the title) is redrawn over the cached rest of the figure
    (blitting), and :meth:`png` encodes it. A change of road or reference, or bars outside the
    drawn range, redraws in full. The image is the same as :func:`what_if_figure` draws."""

    def __init__(self, current, reference, *, dpi: int = 80) -> None:
        self.dpi = dpi
        self.full_draws = 0  # how often the whole figure was drawn (the first time included)
        self._full(current, reference)

    def _full(self, current, reference) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        self.figure = what_if_figure(current, reference, merge_identical=False)
        self.figure.set_dpi(self.dpi)
        self._canvas = FigureCanvasAgg(self.figure)
        ax1, ax2 = self.figure.axes[0], self.figure.axes[1]
        self._line = ax1.get_lines()[1]
        self._bars = ax2.patches[current.band_centre.size:]
        self._legend, self._title = ax1.get_legend(), ax1.title
        self._animated = [self._line, *self._bars, self._legend, self._title]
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
        self._legend.get_texts()[1].set_text(f"design: F1 {o['F1']:.3f} m/s², F2 {o['F2']:.4f}, F3 {o['F3']:.1f} mm")
        self._title.set_text(f"Class {current.road.road_class} at {current.road.speed:g} m/s: {current.comfort}")
        for bar, height in zip(self._bars, current.weighted_band_rms):
            bar.set_height(height)
        self._canvas.restore_region(self._background)
        for artist in self._animated:
            self.figure.draw_artist(artist)

    def update(self, current, reference) -> None:
        """Show ``current`` beside ``reference`` (what-if results on one road)."""
        same = reference is self._reference and current.road == self._road
        if not same or current.weighted_band_rms.max() > self.figure.axes[1].get_ylim()[1]:
            self._full(current, reference)
        else:
            self._blit(current)

    def png(self) -> bytes:
        """The figure as it stands, PNG."""
        return _canvas_png(self._canvas)


class FigureView:
    """A figure for a control that moves its data, drawn once in full and then only as much as moved.

    Each :meth:`update` builds the figure afresh with ``build(*args, **kwargs)`` (a ``*_figure`` of this
    module; building costs about a tenth of drawing) and, if it has the drawn figure's structure (the
    same axes, scales and number of lines, and nothing but lines, titles, labels and legends in them),
    copies its lines' data, its axes' limits and its texts onto the drawn figure and draws that with the
    layout kept from the first draw, a third of a full draw. Otherwise it draws the new figure in full.
    Either way the image shows what ``build`` draws; :meth:`png` encodes it.
    """

    def __init__(self, build, *, dpi: int = 80) -> None:
        self._build, self.dpi = build, dpi
        self.figure: Figure | None = None
        self.full_draws = 0  # how often a whole figure was laid out and drawn (the first time included)

    @staticmethod
    def _structure(fig: Figure) -> tuple | None:
        """What must match for a copy of the data to give the fresh figure's image (None: never copied)."""
        if any(ax.collections or ax.patches or ax.texts or ax.images for ax in fig.axes):
            return None
        return tuple((ax.get_xscale(), ax.get_yscale(), len(ax.get_lines()),
                      None if ax.get_legend() is None else len(ax.get_legend().get_texts())) for ax in fig.axes)

    def update(self, *args, **kwargs) -> bytes:
        """Show ``build(*args, **kwargs)``; returns the PNG."""
        fresh = self._build(*args, **kwargs)
        shape = self._structure(fresh)
        if self.figure is None or shape is None or shape != self._structure(self.figure):
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            self.figure = fresh
            self.figure.set_dpi(self.dpi)
            self._canvas = FigureCanvasAgg(self.figure)
            self._canvas.draw()
            self.figure.set_layout_engine("none")  # keep the laid-out positions for the copies
            self.full_draws += 1
            return self.png()
        for old, new in zip(self.figure.axes, fresh.axes):
            for a, b in zip(old.get_lines(), new.get_lines()):
                a.set_data(b.get_xdata(), b.get_ydata())
            old.set(xlim=new.get_xlim(), ylim=new.get_ylim(), xlabel=new.get_xlabel(), ylabel=new.get_ylabel())
            old.title.set_text(new.title.get_text())
            old.title.set_fontsize(new.title.get_fontsize())
            if old.get_legend() is not None:
                for a, b in zip(old.get_legend().get_texts(), new.get_legend().get_texts()):
                    a.set_text(b.get_text())
        if fresh.get_suptitle() != self.figure.get_suptitle():
            self.figure.suptitle(fresh.get_suptitle())
        self._canvas.draw()
        return self.png()

    def png(self) -> bytes:
        """The figure as drawn, PNG."""
        return _canvas_png(self._canvas)


def _canvas_png(canvas) -> bytes:
    """An Agg canvas's pixels as PNG, without drawing again (fast zlib level: the image is shown, not kept)."""
    import io

    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.asarray(canvas.buffer_rgba())).save(buf, format="png", compress_level=1)
    return buf.getvalue()


def road_sweep_figure(values: np.ndarray, classes, speeds, *, fig: Figure | None = None) -> Figure:
    """Objectives over road class × speed (from :func:`workbench.whatif.sweep_road`)."""
    fig = _figure(fig, (13, 4))
    axes = fig.subplots(1, 3)
    for k, ax in enumerate(axes):
        for i, c in enumerate(classes):
            ax.semilogy(speeds, values[i, :, k], marker="o", ms=3, label=f"class {c}")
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


def discretisation_figure(exact, newmark, dt: float, *, fig: Figure | None = None) -> Figure:
    """What the Newmark step costs: |H| from the FR road to the FR wheel acceleration and to the
    seat acceleration, continuous model (``exact``) against the Newmark recurrence at ``dt``
    (``newmark``), both :class:`~workbench.transfer.TransferFunctions` of one design on one grid."""
    f = exact.f
    fig = _figure(fig, (11, 4))
    ax1, ax2 = fig.subplots(1, 2)
    for ax, key, title in ((ax1, 4, "FR wheel acceleration"), (ax2, 0, "seat acceleration")):
        ax.semilogy(f, np.abs(exact.zddot[0, :, key, 0]), label="continuous model")
        ax.semilogy(f, np.abs(newmark.zddot[0, :, key, 0]), "--", label=f"Newmark, dt = {dt:g} s")
        peak = np.abs(exact.zddot[0, :, key, 0]).max()
        ax.set_ylim(peak * 1e-4, peak * 3)  # four decades: the Newmark response vanishes at the Nyquist line
        if f.max() >= 0.5 / dt:  # where the dashed curve leaves the axes: said, not left to look like a bug
            ax.axvline(0.5 / dt, color="0.4", lw=0.8, ls=":",
                       label=f"Nyquist {0.5 / dt:g} Hz: the Newmark response falls to 0")
        ax.set(xlabel="frequency (Hz)", ylabel="|acceleration / road displacement| (m/s² per m)", title=title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("The Newmark recurrence responds at (2/dt) tan(ω dt/2): wheel hop moves down")
    return fig


def nonlinear_history_figure(linear, nonlinear, states: dict, *, corner: int = 0, realization: int = 0,
                             gaps: tuple[float | None, float | None] = (None, None),
                             labels: tuple[str, str] = ("linear car", "nonlinear car"),
                             fig: Figure | None = None) -> Figure:
    """The same road through the linear and the nonlinear car (design 0 of each
    :class:`~workbench.timedomain.TimeResponse`): seat acceleration, the stroke of one corner with the
    stop gaps (``gaps``: bump, rebound, m) and stop contacts shaded and marked along the top edge (a
    contact of a few samples is narrower than a pixel of shading), and its tyre load factor with the
    lift-offs of the nonlinear car marked so (``states``: :func:`workbench.nonlinear.contact_states`)."""
    t, k, w = nonlinear.time, realization, corner
    fig = _figure(fig, (11, 7.5))
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    for resp, label, lw in ((linear, labels[0], 0.8), (nonlinear, labels[1], 0.9)):
        ax1.plot(t, resp.seat_acceleration[0, k], lw=lw, label=label)
        ax2.plot(t, 1000.0 * resp.stroke[0, k, w], lw=lw, label=label)
        ax3.plot(t, resp.load_factor[0, k, w], lw=lw, label=label)

    def shade(ax, mask, colour, label):
        if mask.any():
            ax.fill_between(t, 0, 1, where=mask, transform=ax.get_xaxis_transform(), color=colour, alpha=0.35,
                            lw=0, label=f"{label} (shaded, ▼)")
            ax.plot(t[mask], np.full(int(mask.sum()), 1.0), "v", ms=6, color=colour, clip_on=False,
                    transform=ax.get_xaxis_transform())

    shade(ax2, states["bump"][0, k, w], "tab:red", "bump stop in contact")
    shade(ax2, states["rebound"][0, k, w], "tab:purple", "rebound stop in contact")
    shade(ax3, states["airborne"][0, k, w], "tab:green", "wheel airborne")
    bump, rebound = gaps
    if bump is not None:
        ax2.axhline(-1000.0 * bump, color="tab:red", lw=0.8, ls="--")
    if rebound is not None:
        ax2.axhline(1000.0 * rebound, color="tab:purple", lw=0.8, ls="--")
    ax3.axhline(-1.0, color="tab:green", lw=0.8, ls="--")
    ax1.set(ylabel="seat z̈1 (m/s²)", title="Seat acceleration")
    ax2.set(ylabel=f"stroke f_d {CORNERS[w]} (mm)", title=f"Suspension stroke, wheel {CORNERS[w]} (dashed: stop gaps)")
    ax3.set(xlabel="time (s)", ylabel=f"F_d / G {CORNERS[w]} (-)",
            title=f"Tyre load factor, wheel {CORNERS[w]} (−1: the tyre force is zero)")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")  # beside: covers no sample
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


def two_fronts_figure(front_a: np.ndarray, front_b: np.ndarray, labels: tuple[str, str],
                      marked: Sequence[tuple[int, int]] = (), *, fig: Figure | None = None) -> Figure:
    """Two fronts in the F1-F2 and F1-F3 planes; ``marked`` pairs (index in a, index in b) are joined."""
    fig = _figure(fig, (11, 4.2))
    axes = fig.subplots(1, 2)
    for ax, j in zip(axes, (1, 2)):
        ax.scatter(front_a[:, 0], front_a[:, j], s=14, label=labels[0])
        ax.scatter(front_b[:, 0], front_b[:, j], s=14, marker="^", label=labels[1])
        for n, (ia, ib) in enumerate(marked):
            ax.plot([front_a[ia, 0], front_b[ib, 0]], [front_a[ia, j], front_b[ib, j]], color="k", lw=0.8)
            ax.annotate(str(n + 1), (front_b[ib, 0], front_b[ib, j]), fontsize="small")
        ax.set(xlabel=_OBJ_LABELS[0], ylabel=_OBJ_LABELS[j])
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("Pareto fronts (numbered: pairs with close objectives and the most different designs)")
    return fig


def sensitivity_bars(result, output: str, ax=None):
    """One output's Sobol indices (a :class:`workbench.sensitivity.SensitivityResult`) as paired bars,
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


def _condition_objectives(front_conditions) -> np.ndarray:
    """(n, C, 3) objectives of each front design at each condition, from the archive's records."""
    return np.array([[c["objectives"] for c in per] for per in front_conditions], dtype=float)


def worst_condition_front_figure(front_F: np.ndarray, front_conditions, names: Sequence[str], *,
                                 fig: Figure | None = None) -> Figure:
    """A mission's front, F1 against F2 and against F3 (the aggregates), each design coloured by the
    condition where its F1 is largest."""
    per = _condition_objectives(front_conditions)
    worst = per[:, :, 0].argmax(axis=1)
    fig = _figure(fig, (11, 4.2))
    axes = fig.subplots(1, 2)
    colours = [f"C{i}" for i in range(len(names))]
    for ax, j in zip(axes, (1, 2)):
        for c, name in enumerate(names):
            sel = worst == c
            if sel.any():
                ax.scatter(front_F[sel, 0], front_F[sel, j], color=colours[c], s=22, label=name)
        ax.set(xlabel=_OBJ_LABELS[0], ylabel=_OBJ_LABELS[j])
        ax.grid(True, alpha=0.3)
    axes[-1].legend(title="worst F1 at", fontsize="x-small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle("The mission's front (aggregate objectives), coloured by each design's worst condition")
    return fig


def conditions_heatmap_figure(front_conditions, names: Sequence[str], *, fig: Figure | None = None) -> Figure:
    """Front designs (rows, in front order) × conditions (columns) of F1, F2 and F3, one panel each,
    with a colour bar per panel (no numbers drawn over the cells)."""
    per = _condition_objectives(front_conditions)
    fig = _figure(fig, (4.2 * 3 + 1, 0.9 + 0.16 * per.shape[0] + 1.4))
    axes = fig.subplots(1, 3)
    for j, ax in enumerate(axes):
        im = ax.imshow(per[:, :, j], aspect="auto", cmap="viridis", interpolation="nearest")
        ax.set_xticks(range(len(names)), names, rotation=40, ha="right", fontsize="x-small")
        ax.set(ylabel="front design", title=_OBJ_LABELS[j])
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle("Each front design at each condition")
    return fig


def static_positions_figure(labels: Sequence[str], statics, *, fig: Figure | None = None) -> Figure:
    """Each corner's laden spring compression from the unladen static position (mm) and the stops'
    preload (N), one bar group per corner and one bar per condition (:class:`workbench.statics.Statics`
    of one design each)."""
    fig = _figure(fig, (11, 3.8))
    axes = fig.subplots(1, 2)
    x = np.arange(len(CORNERS))
    width = 0.8 / max(1, len(labels))
    for i, (label, s) in enumerate(zip(labels, statics)):
        axes[0].bar(x + (i - (len(labels) - 1) / 2) * width, 1000.0 * s.deflection_change[0], width, label=label)
        axes[1].bar(x + (i - (len(labels) - 1) / 2) * width, s.stop_preload[0], width, label=label)
    for ax, ylabel in zip(axes, ("laden compression from unladen (mm)", "stop preload at rest (N)")):
        ax.set_xticks(x, CORNERS)
        ax.set(ylabel=ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    axes[1].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle("Static position of the design at each condition's payload")
    return fig
