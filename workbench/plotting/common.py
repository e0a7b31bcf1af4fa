"""What every figure of :mod:`workbench.plotting` shares: axis labels, new figures and axes, the
styles of the designs of interest, PNG encoding, and :class:`FigureView` for a control that moves data.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from matplotlib.figure import Figure


_OBJ_LABELS = ("F1 comfort (m/s²)", "F2 road holding (-)", "F3 stroke (mm)")


def _figure(fig: Figure | None, size: tuple[float, float], **kw) -> Figure:
    """``fig``, or a new constrained-layout figure of ``size`` (inches)."""
    return fig if fig is not None else Figure(figsize=size, layout="constrained", **kw)


def _axes(ax, size: tuple[float, float]):
    """``ax``, or the one axes of a new figure of ``size`` (inches)."""
    return ax if ax is not None else _figure(None, size).subplots()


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
    """(label, colour, marker, objectives, variables on a bound) of the designs of interest, one marker for
    designs at the same objectives (x_T1 = x_TP), so that none hides another unnamed."""
    groups: list[list] = []
    for name, item in interest.items():
        f = np.asarray(item["objectives"], dtype=float)
        same = next((g for g in groups if np.array_equal(g[1], f)), None)
        if same is None:
            groups.append([[name], f, len(item.get("at_bounds") or {})])
        else:
            same[0].append(name)
    return [(" = ".join(names), *_INTEREST_STYLE.get(names[-1], ("tab:orange", "o")), f, n) for names, f, n in groups]


def _interest_label(label: str, fidelity: str, on_bounds: int) -> str:
    """A design of interest's legend entry: its name, the fidelity of its marker (' (4-realization means)'), and
    how many of its variables lie on a bound of the search box (the optimum may lie beyond the box)."""
    if not on_bounds:
        return label + fidelity
    if fidelity.endswith(")"):
        return f"{label}{fidelity[:-1]}; {on_bounds} on a bound)"
    return f"{label}{fidelity} ({on_bounds} on a bound)"


def png(fig: Figure, *, dpi: float | None = None) -> bytes:
    """A figure as PNG bytes, as drawn (no tight bounding box: one draw, for an interactive panel)."""
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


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
