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

Modules: :mod:`~workbench.plotting.fronts`, :mod:`~workbench.plotting.responses`,
:mod:`~workbench.plotting.sweeps` and :mod:`~workbench.plotting.common`; every name is here.
"""

from workbench.plotting.common import (
    FigureView, png,
)
from workbench.plotting.fronts import (
    conditions_heatmap_figure, front_figures, front_plot, front_projections_figure, ladder_figure, objectives_figure,
    refinement_figure, static_positions_figure, study_front_figures, study_front_plot, two_fronts_figure,
    worst_condition_front_figure,
)
from workbench.plotting.responses import (
    TimeHistoryFigures, control_histories_figure, convergence_figure, discretisation_figure, mode_shape_figure,
    nonlinear_history_figure, response_plot, road_psd_figure, seat_history_figure, time_history_figures, transmissibility_figure,
    wheel_histories_figure,
)
from workbench.plotting.sweeps import (
    NYQUIST_MARGIN, SWEEP_MIN_SPAN, WhatIfView, equivalent_sweep_figure, parameter_sweep_figure,
    road_sweep_figure, sensitivity_bars, sensitivity_figure, what_if_figure,
)

__all__ = [
    "FigureView", "NYQUIST_MARGIN", "SWEEP_MIN_SPAN", "TimeHistoryFigures", "WhatIfView",
    "conditions_heatmap_figure", "control_histories_figure", "convergence_figure", "discretisation_figure",
    "equivalent_sweep_figure", "front_figures", "front_plot", "front_projections_figure", "ladder_figure",
    "mode_shape_figure", "nonlinear_history_figure",
    "objectives_figure", "parameter_sweep_figure", "png", "refinement_figure", "response_plot",
    "road_psd_figure", "road_sweep_figure", "seat_history_figure", "sensitivity_bars", "sensitivity_figure",
    "static_positions_figure", "study_front_figures", "study_front_plot", "time_history_figures",
    "transmissibility_figure", "two_fronts_figure", "what_if_figure", "wheel_histories_figure",
    "worst_condition_front_figure",
]
