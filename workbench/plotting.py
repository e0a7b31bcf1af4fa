"""Figures. The only module that imports matplotlib; it computes nothing of its own.

Functions return a :class:`matplotlib.figure.Figure` built without pyplot, so they work
headless and in notebooks alike; :func:`write_frequency_figures` saves PNG files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from workbench.comfort import WK_BAND_CENTRES, WK_TABLE, band_rms_from_psd, wk_response
from workbench.frequency import frequency_evaluate, transfer_functions
from workbench.road import Road
from workbench.vehicle import CORNERS, Design, Vehicle


def transmissibility_figure(designs: Sequence[Design], labels: Sequence[str] | None = None, *,
                            vehicle: Vehicle | None = None, f: np.ndarray | None = None,
                            discretisation: str = "exact", dt: float = 0.01) -> Figure:
    """|H| from a unit road displacement under the front-right wheel to the seat acceleration
    and to the front-right dynamic wheel load, for one or more designs."""
    f = np.geomspace(0.1, 50.0, 600) if f is None else f
    labels = list(labels) if labels is not None else [f"design {i + 1}" for i in range(len(designs))]
    tf = transfer_functions(list(designs), f, vehicle=vehicle, discretisation=discretisation, dt=dt)
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for i, label in enumerate(labels):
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


def seat_psd_figure(designs: Sequence[Design], labels: Sequence[str] | None = None, *,
                    road: Road | None = None, vehicle: Vehicle | None = None) -> Figure:
    """Seat-acceleration PSD with the Wk curve, and the one-third-octave band RMS bars weighted
    by Wk (the terms of F1, Eqs. 23-24)."""
    road = road or Road()
    labels = list(labels) if labels is not None else [f"design {i + 1}" for i in range(len(designs))]
    fe = frequency_evaluate(list(designs), road=road, vehicle=vehicle)
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for i, label in enumerate(labels):
        ax1.loglog(fe.f, fe.seat_acceleration_psd[i], label=f"{label}: F1 = {fe.F1[i]:.3f} m/s²")
    peak = fe.seat_acceleration_psd.max()
    ax1.set_ylim(peak * 1e-8, peak * 3)  # the Newmark response vanishes at the Nyquist line; keep 8 decades
    ax1.set(xlabel="frequency (Hz)", ylabel="seat acceleration PSD ((m/s²)²/Hz)",
            title=f"Seat acceleration, class {road.road_class} at {road.speed:g} m/s")
    ax1.grid(True, which="both", alpha=0.3)
    wk = ax1.twinx()
    wk.semilogx(fe.f, np.abs(wk_response(fe.f)), "k--", lw=1, label="Wk (ISO 2631-1)")
    wk.set_ylabel("Wk weighting (-)")
    wk.set_ylim(0, 1.2)
    h1, l1 = ax1.get_legend_handles_labels()
    h2, l2 = wk.get_legend_handles_labels()
    ax1.legend(h1 + h2, l1 + l2, fontsize="small", loc="lower left")
    width = 0.8 / len(labels)
    x = np.arange(WK_BAND_CENTRES.size)
    for i, label in enumerate(labels):
        bands = band_rms_from_psd(fe.f, fe.seat_acceleration_psd[i], road.df)
        ax2.bar(x + i * width, WK_TABLE * bands, width=width, label=label)
    ax2.set_xticks(x[::3] + 0.4 - width / 2, [f"{c:g}" for c in WK_BAND_CENTRES[::3]])
    ax2.set(xlabel="one-third-octave band centre (Hz)", ylabel="Wk-weighted band RMS (m/s²)",
            title="F1 by bands: W_i a_i")
    ax2.legend()
    return fig


def stroke_psd_figure(design: Design, *, road: Road | None = None, vehicle: Vehicle | None = None) -> Figure:
    """RMS and expected peak of each relative displacement (frequency domain)."""
    fe = frequency_evaluate(design, road=road, vehicle=vehicle)
    fig = Figure(figsize=(5, 4), layout="constrained")
    ax = fig.subplots()
    x = np.arange(4)
    ax.bar(x - 0.2, 1000 * fe.rms_stroke[0], 0.4, label="RMS")
    ax.bar(x + 0.2, fe.peak_stroke[0], 0.4, label="expected peak (Davenport)")
    ax.set_xticks(x, CORNERS)
    ax.set(ylabel="relative displacement (mm)", title="Suspension stroke per corner")
    ax.legend()
    return fig


def write_frequency_figures(design: Design, directory: str | Path, *, road: Road | None = None,
                            vehicle: Vehicle | None = None) -> list[Path]:
    """Transmissibility and seat-PSD figures of ``design`` beside x_R, as PNG files in ``directory``."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    designs, labels = [Design.reference(), design], ["x_R", "design"]
    paths = []
    for name, fig in (("transmissibility.png", transmissibility_figure(designs, labels, vehicle=vehicle)),
                      ("seat_psd.png", seat_psd_figure(designs, labels, road=road, vehicle=vehicle))):
        path = out / name
        fig.savefig(path, dpi=110)
        paths.append(path)
    return paths
