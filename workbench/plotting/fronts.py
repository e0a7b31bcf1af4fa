"""Pareto fronts: the 3-D front and its projections, a study's front, two fronts side by side, the
refinement's moves, a mission's front by worst condition, its designs × conditions, static positions
and an evaluation's objectives.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from workbench.report import search_fidelity
from workbench.vehicle import CORNERS
from workbench.plotting.common import _OBJ_LABELS, _figure, _interest_label, _merged_interest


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
    for label, colour, marker, f, on_bounds in _merged_interest(interest or {}):
        ax.scatter([f[0]], [f[1]], [f[2]], c=colour, marker=marker, s=80,
                   label=_interest_label(label, interest_label, on_bounds),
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
        for label, colour, marker, f, on_bounds in _merged_interest(interest or {}):
            ax.scatter(f[i], f[j], c=colour, marker=marker, s=70,
                       label=_interest_label(label, interest_label, on_bounds))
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


#: Where a pair's number sits from its point, points: above right, below right, above left, below left.
_PAIR_OFFSETS = ((14, 12), (14, -14), (-14, 12), (-14, -14))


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
            # a boxed number beside the pair's nonlinear end, offset in turn to four sides so that close pairs
            # do not print over each other
            ax.annotate(str(n + 1), (front_b[ib, 0], front_b[ib, j]), xytext=_PAIR_OFFSETS[n % 4],
                        textcoords="offset points", fontsize="medium", fontweight="bold", ha="center", va="center",
                        bbox=dict(boxstyle="circle,pad=0.2", facecolor="white", edgecolor="k", linewidth=0.6),
                        arrowprops=dict(arrowstyle="-", color="k", linewidth=0.5))
        ax.set(xlabel=_OBJ_LABELS[0], ylabel=_OBJ_LABELS[j])
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("Pareto fronts" + (" (numbered: pairs with close objectives and the most different designs)"
                                     if len(marked) else ""))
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


def conditions_heatmap_figure(front_conditions, names: Sequence[str], *, front_F: np.ndarray | None = None,
                              marked: Mapping[str, int] | None = None, fig: Figure | None = None) -> Figure:
    """Front designs (rows) × conditions (columns, named along the top) of F1, F2 and F3, one panel each, with
    a colour bar per panel (no numbers drawn over the cells). With ``front_F`` (the aggregates) the rows run by
    the mission's F1, best first; ``marked`` names front indices (the designs of interest), labelled at the
    left and framed."""
    per = _condition_objectives(front_conditions)
    order = np.arange(per.shape[0]) if front_F is None else np.argsort(np.asarray(front_F)[:, 0], kind="stable")
    row = {int(k): r for r, k in enumerate(order)}
    marks = {name: row[int(k)] for name, k in (marked or {}).items() if k is not None and int(k) in row}
    fig = _figure(fig, (4.2 * 3 + 1.4, 1.6 + 0.16 * per.shape[0] + 0.6))
    axes = fig.subplots(1, 3)
    for j, ax in enumerate(axes):
        im = ax.imshow(per[order, :, j], aspect="auto", cmap="viridis", interpolation="nearest")
        ax.set_xticks(range(len(names)), names, rotation=40, ha="left", fontsize="x-small")
        ax.xaxis.tick_top()
        ax.set_xlabel(_OBJ_LABELS[j])  # the panel's name under it: the conditions' names are along the top
        ax.set_yticks(sorted(marks.values()), [n for n, _ in sorted(marks.items(), key=lambda m: m[1])],
                      fontsize="x-small")
        for r in marks.values():
            ax.add_patch(Rectangle((-0.5, r - 0.5), len(names), 1.0, fill=False, edgecolor="red", linewidth=1.4))
        fig.colorbar(im, ax=ax, shrink=0.8)
    axes[0].set_ylabel("front designs, " + ("by the mission's F1, best first" if front_F is not None else
                                            "in front order"))
    fig.suptitle("Each front design at each condition")
    return fig


def static_positions_figure(labels: Sequence[str], statics, *, bump_gap: float | None = None,
                            fig: Figure | None = None) -> Figure:
    """Each corner's laden spring compression from the unladen static position (mm) and the stops'
    preload (N), one bar group per corner and one bar per condition (:class:`workbench.statics.Statics`
    of one design each); ``bump_gap`` (m, from the unladen static position) draws where the bump stop begins."""
    fig = _figure(fig, (11, 3.8))
    axes = fig.subplots(1, 2)
    x = np.arange(len(CORNERS))
    width = 0.8 / max(1, len(labels))
    for i, (label, s) in enumerate(zip(labels, statics)):
        axes[0].bar(x + (i - (len(labels) - 1) / 2) * width, 1000.0 * s.deflection_change[0], width, label=label)
        axes[1].bar(x + (i - (len(labels) - 1) / 2) * width, s.stop_preload[0], width, label=label)
    if bump_gap is not None:
        axes[0].axhline(1000.0 * bump_gap, color="red", linestyle="--", linewidth=1.0,
                        label=f"bump stop ({1000.0 * bump_gap:g} mm)")
        axes[0].legend(fontsize="x-small", loc="upper left")
    for ax, ylabel in zip(axes, ("laden compression from unladen (mm)", "stop preload at rest (N)")):
        ax.set_xticks(x, CORNERS)
        ax.set(ylabel=ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    axes[1].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle("Static position of the design at each condition's payload")
    return fig


def ladder_figure(result, *, fig: Figure | None = None) -> Figure:
    """The bound's ladder (:class:`workbench.bound.BoundResult`): F1, F2 and F3 of each entry, one panel
    each, the entries that meet the bound's limits solid and the others hatched, the limits dashed."""
    fig = fig if fig is not None else Figure(figsize=(12, 3.6), layout="constrained")
    axes = fig.subplots(1, 3)
    F, names = result.objectives(), [e["name"] for e in result.ladder]
    within = [e["within_limits"] for e in result.ladder]
    x = np.arange(len(names))
    limits = (None, result.limits["road_holding"], result.limits["stroke_mm"])
    labels = ("F1 window (m/s²)", "F2 window, quadratic mean (-)", "F3 window, largest |f| (mm)")
    for j, ax in enumerate(axes):
        for k in x:
            ax.bar(k, F[k, j], color="tab:blue" if within[k] else "white", edgecolor="tab:blue",
                   hatch=None if within[k] else "//")
        if limits[j] is not None:
            ax.axhline(limits[j], color="k", ls="--", lw=1, label="the bound's limit")
            ax.legend(fontsize="small")
        ax.set_xticks(x, names, rotation=60, ha="right", fontsize="small")
        ax.set(ylabel=labels[j], title=labels[j].split(" (")[0])
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(result.caption() + " (hatched: beyond the limits)", fontsize="small")
    return fig
