"""Figures drawn from given results: axes, labels with units, the data drawn, and no analysis run."""

import numpy as np
import pytest

from workbench import Design, plotting
from workbench.compare import compare, convergence
from workbench.modal import modal_analysis
from workbench.profiles import profile_spatial_psd, road_profile
from workbench.road import Road
from workbench.timedomain import simulate
from workbench.transfer import transfer_functions
from workbench.whatif import what_if
from workbench.settings import TimeFidelity

F = np.geomspace(0.5, 40.0, 60)


@pytest.fixture(scope="module")
def inputs():
    road = Road(duration=10.0)
    return {
        "tf": transfer_functions([Design(), Design(k_seat=9000)], F),
        "exact": transfer_functions(Design(), F, discretisation="exact"),
        "newmark": transfer_functions(Design(), F, discretisation="newmark", dt=0.01),
        "response": simulate([Design(), Design(k_seat=9000)], road=road, seed=1, realizations=[0]).window(5.0),
        "what_if": (what_if(Design(k_seat=9000)), what_if(Design())),
        "modal": modal_analysis(Design()),
        "comparison": compare(Design(), road=road, fidelity=TimeFidelity(realizations=4, seed=1)),
        "road": (road, road_profile(road, wheelbase=2.6, seed=1)),
    }


def labels(fig):
    return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]


def test_transmissibility_draws_the_given_transfer_functions(inputs, no_engines):
    tf = inputs["tf"]
    fig = plotting.transmissibility_figure(tf, ["x_R", "soft seat"])
    ax = fig.axes[0]
    assert [ln.get_label() for ln in ax.get_lines()] == ["x_R", "soft seat"]
    np.testing.assert_array_equal(ax.get_lines()[1].get_ydata(), np.abs(tf.seat_acceleration[1, :, 0]))
    assert labels(fig)[0] == ("frequency (Hz)", "|seat acceleration / road displacement| (m/s² per m)")
    assert "(kN/m)" in labels(fig)[1][1]


def test_time_histories_use_the_response_and_its_units(inputs, no_engines):
    resp = inputs["response"]
    figs = plotting.time_history_figures(resp, ["x_R", "soft seat"], seed=1)
    assert figs._fields == ("seat", "load_factors", "strokes")
    line = figs.strokes.axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), 1000 * resp.stroke[0, 0, 0])  # mm
    assert figs.strokes.axes[0].get_ylabel() == "relative displacement f_d (mm)"
    assert figs.seat.axes[0].get_ylabel() == "seat acceleration z̈1 (m/s²)"
    assert resp.time[-1] == pytest.approx(5.0)


def test_what_if_and_discretisation_figures(inputs, no_engines):
    current, ref = inputs["what_if"]
    fig = plotting.what_if_figure(current, ref)
    assert labels(fig)[0] == ("frequency (Hz)", "seat acceleration PSD ((m/s²)²/Hz)")
    # the reference first (it keeps the first colour, as x_R does in the time histories), then the design
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(), ref.seat_psd)
    np.testing.assert_array_equal(fig.axes[0].get_lines()[1].get_ydata(), current.seat_psd)
    bars = [p.get_height() for p in fig.axes[1].patches]
    np.testing.assert_array_equal(bars[30:60], current.weighted_band_rms)
    # every line in view but the Newmark response's zero at the Nyquist line (50 Hz), which is marked instead
    low, high = fig.axes[0].get_ylim()
    below = [w.seat_psd[w.f < plotting.NYQUIST_MARGIN * 50.0] for w in (current, ref)]
    assert low <= min(b.min() for b in below) and high >= max(current.seat_psd.max(), ref.seat_psd.max())
    assert min(current.seat_psd.min(), ref.seat_psd.min()) < 1e-40 * high  # the zero, out of view
    assert any(t.get_text().startswith(" Nyquist 50 Hz") for t in fig.axes[0].texts)
    fig = plotting.discretisation_figure(inputs["exact"], inputs["newmark"], 0.01)
    np.testing.assert_array_equal(fig.axes[0].get_lines()[1].get_ydata(), np.abs(inputs["newmark"].zddot[0, :, 4, 0]))
    low, high = fig.axes[0].get_ylim()  # four decades below the peak, not down to rounding (1e-32)
    assert high / low == pytest.approx(3e4)


def test_convergence_road_and_mode_figures(inputs, no_engines):
    comp = inputs["comparison"]
    conv = convergence(comp.time.metrics.F1[0])
    fig = plotting.convergence_figure(conv, comp.frequency.F1[0], "F1", "m/s²")
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(), conv.mean)
    assert fig.axes[0].get_ylabel() == "F1 (m/s²)"
    road, profile = inputs["road"]
    n, psd = profile_spatial_psd(road, profile)
    fig = plotting.road_psd_figure(road, profile, n, psd)
    assert labels(fig)[0] == ("spatial frequency n (cycles/m)", "displacement PSD G_d(n) (m³)")
    fig = plotting.mode_shape_figure(inputs["modal"])
    assert len(fig.axes) == 8 and "Hz" in fig.axes[0].get_title()


def test_study_figures_from_a_result(small_result, no_engines):
    from workbench.output import study_pictures
    figs = study_pictures(small_result)
    assert set(figs) == {"front_3d.png", "front_projections.png", "time_seat_acceleration.png",
                         "time_load_factors.png", "time_strokes.png"}
    proj = figs["front_projections.png"].axes[0]
    np.testing.assert_array_equal(proj.collections[0].get_offsets()[:, 0], small_result.front_F[:, 0])
    assert proj.get_xlabel() == "F1 comfort (m/s²)" and proj.get_ylabel() == "F2 road holding (-)"
    # every marker set names the fidelity it was computed at (search: 1 realization; designs of interest: 4)
    labels = [c.get_label() for c in proj.collections]
    assert labels[0] == "Pareto front (1-realization means)"
    # and a design with variables on a bound of the box says how many (issue 41, item 6)
    for name in ("x_TP", "x_T3"):
        n = len(small_result.interest[name]["at_bounds"])
        want = f"{name} (4-realization means" + (f"; {n} on a bound)" if n else ")")
        assert any(label == want or label.endswith(f"= {want}") for label in labels), (want, labels)
    # two close designs: one y-range for the four wheels, one legend, and their difference drawn
    loads = figs["time_load_factors.png"]
    assert len({ax.get_ylim() for ax in loads.axes}) == 1 and len(loads.legends) == 1
    assert [ln.get_label() for ln in loads.axes[0].get_lines()] == ["x_R", "x_TP", "x_TP − x_R"]


def test_what_if_view_updates_its_artists_and_redraws_in_full_on_a_new_road():
    from workbench.whatif import what_if
    ref, a, b = what_if(Design()), what_if(Design(k_seat=9000)), what_if(Design(k_seat=12000))
    view = plotting.WhatIfView(a, ref)
    first = view.png()
    view.update(b, ref)
    assert view.full_draws == 1  # the same road and reference: blitted
    np.testing.assert_array_equal(view.figure.axes[0].get_lines()[1].get_ydata(), b.seat_psd)
    assert [p.get_height() for p in view.figure.axes[1].patches[30:]] == list(b.weighted_band_rms)
    assert "F1 %.3f" % b.objectives["F1"] in view.figure.axes[0].get_legend().get_texts()[1].get_text()
    assert view.png() != first and view.png()[:8] == b"\x89PNG\r\n\x1a\n"
    rough_ref, rough = what_if(Design(), road_class="D"), what_if(Design(k_seat=9000), road_class="D")
    view.update(rough, rough_ref)
    assert view.full_draws == 2 and "class D" in view.figure.axes[0].get_title()
    view.update(rough, rough_ref, label="point 3")  # a pick's name: in the title and both legends, blitted
    assert view.full_draws == 2 and view.figure.axes[0].get_title().startswith("point 3, class D")
    assert view.figure.axes[1].get_legend().get_texts()[1].get_text() == "point 3"
    assert view.figure.axes[0].get_legend().get_texts()[1].get_text().startswith("point 3: F1 ")


def test_results_plot_themselves_onto_given_axes(inputs, small_result):
    from matplotlib.figure import Figure

    import workbench as wb
    resp = inputs["response"]
    fig = Figure()
    ax = fig.subplots()
    assert resp.plot(ax=ax, signal="stroke", design=1, wheel=2) is ax  # drawn where the user asked
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), 1000 * resp.stroke[1, 0, 2])
    assert ax.get_ylabel() == "relative displacement f_d RL (mm)"
    with pytest.raises(wb.InputError, match="signal = 'heave'"):
        resp.plot(signal="heave")
    ev = wb.evaluate([Design(), Design(k_seat=9000)], road=Road(duration=10.0),
                     fidelity=wb.TimeFidelity(realizations=4, seed=1))
    panels = ev.plot().axes
    assert [a.get_ylabel() for a in panels] == ["F1 comfort (m/s²)", "F2 road holding (-)", "F3 stroke (mm)"]
    np.testing.assert_array_equal([p.get_height() for p in panels[2].patches], ev.objectives()[:, 2])
    # the error bars are ± one standard error of the 4-realization mean: sqrt(var / 4)
    low, high = (np.asarray(cap.get_ydata(), dtype=float) for cap in panels[0].containers[0].lines[1])  # the error bars' caps
    np.testing.assert_allclose((high - low) / 2, np.sqrt(ev.objective_variances()[:, 0] / 4), rtol=1e-12)
    fe = wb.evaluate(Design(), method="frequency")
    assert np.all(fe.objective_standard_errors() == 0.0) and len(fe.plot().axes) == 3
    front = small_result.plot(ax=Figure().add_subplot(projection="3d"))
    np.testing.assert_array_equal(front.collections[0]._offsets3d[0], small_result.front_F[:, 0])


def test_a_tiny_sweep_effect_is_drawn_tiny(no_engines):
    # F3 varying 32.84-32.98 mm (0.4 %) is drawn on a 5 % range about its middle and says by how much;
    # F1 varying by a factor of two keeps matplotlib's own range.
    values = np.linspace(7500, 22500, 5)
    F = np.column_stack([np.linspace(0.4, 0.8, 5), np.full(5, 0.107), np.linspace(32.84, 32.98, 5)])
    axes = plotting.parameter_sweep_figure("k_seat", values, F, "N/m").axes
    low, high = axes[2].get_ylim()
    assert high - low == pytest.approx(plotting.SWEEP_MIN_SPAN * 32.91, rel=1e-12)
    assert axes[2].get_title() == "varies by 0.43 % over the range"
    assert axes[0].get_title() == "" and axes[0].get_ylim()[1] - axes[0].get_ylim()[0] > 0.4


def test_the_discretisation_figure_says_where_the_newmark_curve_leaves():
    f = np.linspace(1.0, 60.0, 120)
    exact = transfer_functions(Design(), f, discretisation="exact")
    newmark = transfer_functions(Design(), f, discretisation="newmark", dt=0.01)
    fig = plotting.discretisation_figure(exact, newmark, 0.01)
    for ax in fig.axes:  # a dotted line at 1/(2 dt) = 50 Hz, named in the legend
        assert [t.get_text() for t in ax.get_legend().get_texts()][-1].startswith("Nyquist 50 Hz")
        assert ax.get_lines()[-1].get_xdata()[0] == 50.0


#: The bundles that build several new figures for the file writer (each of their panels is drawn by a
#: function that takes ax= or fig=) and the PNG encoder, which draws nothing.
BUNDLES = {"front_figures", "study_front_figures", "time_history_figures", "png"}


def test_every_plotting_function_takes_the_axes_or_figure_it_draws_on():
    import inspect
    names = [n for n, f in inspect.getmembers(plotting, inspect.isfunction)
             if f.__module__.startswith(plotting.__name__ + ".") and not n.startswith("_") and n not in BUNDLES]
    missing = [n for n in names if not {"ax", "fig"} & set(inspect.signature(getattr(plotting, n)).parameters)]
    assert len(names) >= 24 and missing == []  # the 24 of today: the filter must not empty the list


def test_figures_draw_on_the_figure_or_axes_given(inputs, no_engines):
    from matplotlib.figure import Figure
    fig = Figure()
    assert plotting.transmissibility_figure(inputs["tf"], fig=fig) is fig and len(fig.axes) == 2
    fig = Figure()
    assert plotting.mode_shape_figure(inputs["modal"], fig=fig) is fig and len(fig.axes) == 8
    current, ref = inputs["what_if"]
    fig = Figure()
    assert plotting.what_if_figure(current, ref, fig=fig) is fig
    resp = inputs["response"]
    fig = Figure()
    assert plotting.wheel_histories_figure(resp, ["x_R", "soft seat"], "stroke", fig=fig) is fig
    np.testing.assert_array_equal(fig.axes[3].get_lines()[1].get_ydata(), 1000 * resp.stroke[1, 0, 3])  # mm, RR
    # one-panel figures draw on a given axes of a larger figure and leave its other panels alone
    outer = Figure()
    left, right = outer.subplots(1, 2)
    comp = inputs["comparison"]
    conv = convergence(comp.time.metrics.F1[0])
    assert plotting.convergence_figure(conv, comp.frequency.F1[0], "F1", "m/s²", ax=right) is outer
    assert not left.has_data() and right.get_ylabel() == "F1 (m/s²)"
    assert plotting.seat_history_figure(resp, ["x_R", "soft seat"], ax=left) is outer
    np.testing.assert_array_equal(left.get_lines()[1].get_ydata(), resp.seat_acceleration[1, 0])


def test_heat_map_numbers_read_on_dark_and_light_cells(no_engines):
    from workbench.compare import EquivalentSweep
    time = np.ones((2, 2, 3))
    estimate = time * np.array([[1.0, 1.5], [1.01, 0.5]])[..., None]  # errors 0, +50, +1, -50 %
    zeros = np.zeros((2, 2))
    sweep = EquivalentSweep(("B", "D"), (10.0, 30.0), time, 0.01 * time, estimate, zeros, zeros,
                            np.array([[0.0, 0.02], [0.0, 0.9]]), zeros)
    fig = plotting.equivalent_sweep_figure(sweep)
    colours = {t.get_text(): t.get_color() for t in fig.axes[0].texts}  # F1 panel, cells in row order
    # RdBu_r: the ends (±50 % on a ±50 % scale) are dark red and dark blue, 0 % is near white
    assert colours == {"+0.0": "black", "+50.0": "white", "+1.0": "black", "-50.0": "white"}
    engaged = {t.get_text(): t.get_color() for t in fig.axes[3].texts}  # the fourth panel (colour bars after)
    assert engaged["90.0"] == "white" and engaged["0.0"] == "black"  # Oranges: dark at its top


def test_a_figure_view_shows_what_its_builder_draws_and_lays_out_once(no_engines):
    values = np.linspace(7500.0, 22500.0, 5)
    objectives = np.column_stack([np.linspace(0.4, 0.5, 5), np.full(5, 0.1), np.linspace(30.0, 31.0, 5)])
    view = plotting.FigureView(plotting.parameter_sweep_figure)
    first = view.update("k_seat", values, objectives, "N/m", current=9000.0)
    assert first[:4] == b"\x89PNG" and view.full_draws == 1
    moved = objectives * np.array([1.2, 1.0, 0.5])
    view.update("k_seat", values, moved, "N/m", current=12000.0)
    fresh = plotting.parameter_sweep_figure("k_seat", values, moved, "N/m", current=12000.0)
    assert view.full_draws == 1  # the same structure: the data copied, the layout kept
    for shown, built in zip(view.figure.axes, fresh.axes):
        for a, b in zip(shown.get_lines(), built.get_lines()):
            np.testing.assert_array_equal(a.get_xydata(), b.get_xydata())
        assert shown.get_ylim() == built.get_ylim() and shown.get_title() == built.get_title()
    assert view.figure.axes[1].get_title().startswith("varies by")  # F2 is flat: the 5 % rule's title
    # another structure (a road sweep with one class more) is drawn in full
    road = plotting.FigureView(plotting.road_sweep_figure)
    road.update(np.ones((2, 3, 3)), ["A", "B"], [10.0, 20.0, 30.0])
    road.update(np.ones((3, 3, 3)), ["A", "B", "C"], [10.0, 20.0, 30.0])
    assert road.full_draws == 2 and len(road.figure.axes[0].get_lines()) == 3 + 2  # and the crosses and the star


def test_the_road_map_crosses_out_roads_beyond_the_linear_car_and_stars_the_current_one():
    """Issue 41, item 6: F2 >= 0.5 means a Gaussian wheel load below zero more than 2.3 % of the time
    (Φ(−2) = 0.0228), F3 > 250 mm more travel than any suspension has; x_R on class C at 20 m/s is inside."""
    import math

    from workbench.objectives import LIFT_OFF_F2, outside_linear_range
    from workbench.road import ROAD_CLASSES
    from workbench.whatif import sweep_road
    assert 0.5 * math.erfc(1 / LIFT_OFF_F2 / math.sqrt(2)) == pytest.approx(0.0228, abs=1e-4)
    classes, speeds = list(ROAD_CLASSES), [10.0, 20.0, 30.0]
    F = sweep_road(Design(), classes=classes, speeds=speeds).objectives
    out = outside_linear_range(F)
    assert not out[:4].any() and out[-3:].all()  # A-D inside at every speed, F-H outside
    fig = plotting.road_sweep_figure(F, classes, speeds, current=("C", 20.0))
    crosses = next(line for line in fig.axes[1].get_lines() if line.get_label().startswith("outside"))
    assert len(crosses.get_xdata()) == out.sum()
    star = next(line for line in fig.axes[0].get_lines() if line.get_label() == "this road")
    assert list(star.get_xdata()) == [20.0] and star.get_ydata()[0] == pytest.approx(F[2, 1, 0], rel=1e-12)


def test_the_conditions_heat_map_runs_by_the_missions_f1_and_frames_the_designs_of_interest():
    # Issue 41, item 9 (notebook 06): the rows by the aggregate F1, best first, the conditions named along the
    # top, and each design of interest's row named at the left and framed.
    from workbench.plotting import conditions_heatmap_figure
    rng = np.random.default_rng(3)
    per = rng.uniform(0.2, 0.6, (5, 2, 3))
    front_conditions = [[{"objectives": per[i, c].tolist()} for c in range(2)] for i in range(5)]
    front_F = np.array([[0.5, 0, 0], [0.3, 0, 0], [0.4, 0, 0], [0.2, 0, 0], [0.6, 0, 0]])
    fig = conditions_heatmap_figure(front_conditions, ["town", "motorway"], front_F=front_F, marked={"x_TP": 2})
    ax = fig.axes[0]
    np.testing.assert_array_equal(ax.images[0].get_array(), per[[3, 1, 2, 0, 4], :, 0])  # exact: a reordering
    assert [t.get_text() for t in ax.get_yticklabels()] == ["x_TP"] and list(ax.get_yticks()) == [2]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["town", "motorway"] and ax.xaxis.get_ticks_position() == "top"
    assert len(ax.patches) == 1  # the frame of x_TP's row
