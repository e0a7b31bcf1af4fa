"""Responses: transmissibility, time histories (the paper's Figs. 4-7), the nonlinear car beside the
linear one, a controlled car's force against its stroke rate, mode shapes, a road realization, convergence
with realizations and what the Newmark step costs.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np
from matplotlib.figure import Figure

from workbench.errors import InputError
from workbench.road import ROAD_CLASSES, Road, spatial_psd
from workbench.vehicle import CORNERS, DOF_NAMES
from workbench.plotting.common import _axes, _distinct, _figure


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


class TimeHistoryFigures(NamedTuple):
    """The paper's Figs. 4-7 of a response: the seat acceleration, the load factors and the strokes."""

    seat: Figure
    load_factors: Figure
    strokes: Figure


def response_plot(response, *, ax=None, signal: str = "seat", design: int = 0, realization: int = 0,
                  wheel: int = 0, label: str | None = None, **style):
    """One signal of a :class:`~workbench.timedomain.TimeResponse` against time on ``ax`` (a new
    figure's if None): ``signal`` 'seat' (z̈1, m/s²), 'stroke' (f_d of ``wheel``, mm) or 'wheel_load_factor'
    (F_d/G of ``wheel``); returns the axes."""
    series = {"seat": (response.seat_acceleration[design, realization], "seat acceleration z̈1 (m/s²)"),
              "stroke": (1000.0 * response.stroke[design, realization, wheel],
                         f"relative displacement f_d {CORNERS[wheel]} (mm)"),
              "wheel_load_factor": (response.wheel_load_factor[design, realization, wheel],
                                    f"F_d / G {CORNERS[wheel]} (-)")}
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


def wheel_histories_figure(response, names: Sequence[str], signal: str, *, realization: int = 0,
                           seed: int | None = None, fig: Figure | None = None) -> Figure:
    """One signal ('wheel_load_factor' or 'stroke') of the named designs at the four wheels (paper Figs. 5-7), one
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
            series = response.wheel_load_factor if signal == "wheel_load_factor" else 1000.0 * response.stroke
            ax.plot(response.time, series[1, k, w] - series[0, k, w], lw=0.8, color="0.35",
                    label=f"{names[1]} − {names[0]}")
        ax.set(title=f"wheel {CORNERS[w]}", xlabel="time (s)" if w >= 2 else "",
               ylabel=("F_d / G (-)" if signal == "wheel_load_factor" else "relative displacement f_d (mm)")
               if w % 2 == 0 else "")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=3)
    fig.suptitle(("Dynamic load factors" if signal == "wheel_load_factor" else "Suspension strokes") + f", {road_text}")
    return fig


def time_history_figures(response, names: Sequence[str], *, realization: int = 0,
                         seed: int | None = None) -> TimeHistoryFigures:
    """Time histories (paper Figs. 4-7) of a :class:`~workbench.timedomain.TimeResponse`, three new figures:
    the seat acceleration (:func:`seat_history_figure`), the wheel load factors F_di/G_i and the relative
    displacements f_di (:func:`wheel_histories_figure`) of the named designs on realization ``realization``."""
    return TimeHistoryFigures(*(seat_history_figure(response, names, realization=realization, seed=seed),
                                *(wheel_histories_figure(response, names, signal, realization=realization, seed=seed)
                                  for signal in ("wheel_load_factor", "stroke"))))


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
    :func:`workbench.profiles.profile_spatial_psd`) against the ISO 8608 class levels, and the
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
        ax3.plot(t, resp.wheel_load_factor[0, k, w], lw=lw, label=label)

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


def control_histories_figure(result, names: Sequence[str], *, corner: int = 0, fig: Figure | None = None) -> Figure:
    """Ladder entries of a bound (:class:`workbench.bound.BoundResult`) on its window: the seat's acceleration
    against time, and a corner's force (the damper's, or the force replacing it) against its stroke rate, with
    the semi-active damper's realizable region c_min·v ≤ F/sign ≤ c_max·v shaded (a force outside it needs an
    actuator)."""
    from workbench.control import controller_from_mapping
    fig = _figure(fig, (12, 4.2))
    seat_ax, force_ax = fig.subplots(1, 2)
    dt = result.window["dt"]
    for name in names:
        h = result.histories[name]
        t = dt * np.arange(h["seat"].size)
        seat_ax.plot(t, h["seat"], lw=0.8, label=name)
        force_ax.scatter(h["stroke_rate"][corner], h["force"][corner] / 1000.0, s=3, label=name)
    lo, hi = controller_from_mapping(result.window["damper"]).damping_range("front" if corner < 2 else "rear")
    v = np.array(force_ax.get_xlim())
    force_ax.fill_between(v, lo * v / 1000.0, hi * v / 1000.0, color="0.85", zorder=0,
                          label=f"semi-active, {lo:g}-{hi:g} N s/m")
    force_ax.set_xlim(*v)
    seat_ax.set(xlabel="time (s)", ylabel="seat acceleration (m/s²)", title="Seat")
    force_ax.set(xlabel="stroke rate (m/s, > 0 in extension)", ylabel="force (kN, tension > 0)",
                 title=f"Corner {('FR', 'FL', 'RL', 'RR')[corner]}: force against stroke rate")
    for ax in (seat_ax, force_ax):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", markerscale=3)
    fig.suptitle(result.caption(), fontsize="small")
    return fig
