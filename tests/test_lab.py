"""workbench.lab: the panel that widgets update in place, and the FrontExplorer's views of a front."""

import numpy as np
import pytest

pytest.importorskip("IPython", reason="install the lab extra: pip install '.[lab]'")

from workbench.errors import InputError  # noqa: E402
from workbench.lab import FrontExplorer, Panel  # noqa: E402
from workbench.output import write_study  # noqa: E402


def test_a_panel_fills_its_slots_in_order_and_names_a_wrong_call(capsys):
    panel = Panel(2)
    shown = []
    for handle in panel.handles:
        handle.update = shown.append  # what the front end would receive, slot by slot
    panel.show("a")
    assert shown[0] == "a" and getattr(shown[1], "data", None) == ""  # the second slot emptied
    with pytest.raises(InputError, match="objects = 3 .* at most 2"):
        panel.show(1, 2, 3)
    with pytest.raises(InputError, match="slot = 2"):
        panel.update(2, "x")
    with pytest.raises(InputError, match="slots = 0"):
        Panel(0)


def test_the_explorer_shows_the_picked_point_beside_x_r(small_result):
    write_study(small_result, figures=False)
    from_folder, in_memory = FrontExplorer(small_result.out), FrontExplorer(small_result)
    # The same front whichever way it comes: the folder's summary.json keeps the floats as written (repr).
    np.testing.assert_array_equal(from_folder.data.F, in_memory.data.F)
    np.testing.assert_array_equal(from_folder.data.X, in_memory.data.X)
    assert from_folder.data.interest.keys() == in_memory.data.interest.keys()
    k = 1
    spectrum, table, history, conditions = in_memory.views(k)  # the spectrum first: in view after a click
    frame = table.data
    assert list(frame.index) == ["x_R", f"point {k}"]
    np.testing.assert_array_equal(frame.loc[f"point {k}", list(in_memory.data.names)].to_numpy(float),
                                  small_result.front_X[k])
    # each objective column names its fidelity: the search's (1 realization) and the designs of interest's (4)
    search, verified = [f"{n} (1-realization means)" for n in "F1 F2 F3".split()], \
        [f"{n} (4-realization means)" for n in "F1 F2 F3".split()]
    np.testing.assert_array_equal(frame.loc[f"point {k}", search].to_numpy(float), small_result.front_F[k])
    np.testing.assert_array_equal(frame.loc[f"point {k}", verified].to_numpy(float), small_result.verified_F[k])
    np.testing.assert_array_equal(frame.loc["x_R", verified].to_numpy(float), small_result.interest["x_R"]["objectives"])
    assert frame.loc["x_R", search].isna().all()  # x_R was never searched: no search value is made up for it
    assert spectrum.data[:4] == history.data[:4] == b"\x89PNG" and "no per-condition" in conditions.data
    in_memory.select(k)
    marker = in_memory.figure.data[0].marker
    assert marker.color[k] == "orange" and marker.size[k] > marker.size[0 if k else 1]
    with pytest.raises(InputError, match=f"index = {len(small_result.front_F)} .* an integer in"):
        in_memory.select(len(small_result.front_F))


def test_the_copy_text_is_the_command_lines_design_of_the_point(small_result, capsys):
    """Issue 41, item 2: the picked design, taken away in the form `workbench evaluate` reads back, is the
    point's exact values (repr round-trips a float); a controlled study's text carries its controller."""
    import shlex
    from pathlib import Path
    from types import SimpleNamespace

    from workbench.cli.analyses import _controller
    from workbench.cli.main import build_parser
    from workbench.cli.options import _design
    from workbench.study import load_study
    explorer = FrontExplorer(small_result)
    for k in range(len(explorer.data.X)):
        args = build_parser().parse_args(["evaluate", *shlex.split(explorer.copy_text(k))])
        np.testing.assert_array_equal(_design(args).to_array(), explorer.data.X[k])
    explorer.select(2)
    np.testing.assert_array_equal(explorer.selected_design.to_array(), explorer.data.X[2])
    assert "workbench evaluate --design k_seat=" in explorer.views(2)[1].caption
    study = load_study(Path(__file__).resolve().parents[1] / "studies" / "semi-active.toml")
    x = (study.space.lower + study.space.upper) / 2
    controlled = FrontExplorer.__new__(FrontExplorer)
    controlled.study, controlled.data, controlled.selected = study, SimpleNamespace(X=x[None]), 0
    args = build_parser().parse_args(["evaluate", *shlex.split(controlled.copy_text())])
    np.testing.assert_array_equal(_design(args).to_array(), x[:6])
    assert _controller(args) == study.space.controller_of(x)


def test_every_marker_answers_a_click_and_each_design_of_interest_is_joined_and_named(small_result):
    """Issue 41, items 2 and 3: a click on a verified point or a diamond selects its front design; each design
    of interest on the front has a dotted line through its search, verified and re-evaluated objectives; the
    hover names it, with units; the selection's colour has a legend entry."""
    from types import SimpleNamespace
    explorer = FrontExplorer(small_result)
    data, figure = explorer.data, explorer.figure
    tp = data.interest["x_TP"][0]
    diamond = next(t for t in figure.data if t.name.startswith("x_TP ("))
    explorer._clicked(diamond, SimpleNamespace(point_inds=[0]), None)
    assert explorer.selected == tp
    verified = next(t for t in figure.data if t.name.startswith("verified"))
    explorer._clicked(verified, SimpleNamespace(point_inds=[1]), None)
    assert explorer.selected == 1
    reference = next(t for t in figure.data if t.name == "x_R")
    explorer._clicked(reference, SimpleNamespace(point_inds=[0]), None)
    assert explorer.selected == 1  # x_R is not on the front: nothing to select
    line = next(t for t in figure.data if t.name == "x_TP: search, verified, re-evaluated")
    np.testing.assert_array_equal(np.column_stack([line.x, line.y, line.z]),
                                  np.stack([data.F[tp], data.verified[tp], data.interest["x_TP"][2]]))
    assert figure.data[0].text[tp].startswith("<b>x_TP (front point") and " N/m" in figure.data[0].text[tp]
    assert "F3 = " in figure.data[0].text[tp] and " mm" in figure.data[0].text[tp]
    assert any(t.name.startswith("selected point") for t in figure.data)


def test_the_front_downloads_as_its_csv_from_the_page(small_result):
    """Issue 41, item 2: the link carries front.csv itself (a data URI: nothing leaves the machine)."""
    import base64
    import re

    from workbench.report import front_csv
    link = FrontExplorer(small_result).download_link()
    data = re.search(r'href="data:text/csv;base64,([^"]+)"', link).group(1)
    assert base64.b64decode(data).decode("utf-8") == front_csv(small_result) and 'download="small-front.csv"' in link


def test_the_live_readout_gives_each_objective_beside_x_r_and_its_change():
    # Issue 41, item 9: notebook 04's readout beside the sliders. Its numbers are the what-if's own objectives,
    # printed to the tables' digits, and the change is (F - F_xR) / F_xR in % to 0.1 %.
    import re

    from workbench import Design
    from workbench.lab import readout
    from workbench.whatif import what_if
    reference, current = what_if(Design()), what_if(Design(k_seat=10000, c_front=3500))
    text = readout(current, reference)
    for name, digits in (("F1", 4), ("F2", 4), ("F3", 2)):
        value, base = current.objectives[name], reference.objectives[name]
        cells = re.search(rf"<td[^>]*>{name}</td><td>([^<]+)</td><td>([^<]+)</td><td[^>]*>([^<]+)</td>", text)
        assert cells.groups() == (f"{value:.{digits}f}", f"{base:.{digits}f}", f"{100 * (value / base - 1):+.1f} %")
    assert "class C at 20 m/s" in text and current.comfort in text
    with pytest.raises(InputError, match="reference.road = 'class D at 20 m/s'"):
        readout(current, what_if(Design(), road_class="D"))


def test_the_3d_front_says_which_designs_of_interest_lie_on_a_bound(small_result):
    # Issue 41, item 6: the legend counts the variables on a bound of the search box, the hover names them.
    from workbench.interactive import front_figure, result_front_data
    data = result_front_data(small_result)
    traces = {t.name.split(" ")[0]: t for t in front_figure(data).data
              if t.mode == "markers" and t.name and t.name.startswith("x_")}
    assert any(small_result.interest[n]["at_bounds"] for n in traces)  # the fixture has one: the test bites
    for name, trace in traces.items():
        bounds = small_result.interest[name]["at_bounds"]
        assert trace.name.endswith(f", {len(bounds)} on a bound") == bool(bounds), trace.name
        for variable, side in bounds.items():
            assert f"{variable} ({side})" in trace.text[0]


def test_a_debounced_callback_runs_once_with_the_last_change():
    # Issue 41, item 10: a burst of changes (calls with no await between, as a held key's events queue) leaves
    # one pending redraw, of the last change; outside an event loop the callback runs at once.
    import asyncio

    from workbench.lab import debounce
    calls = []
    later = debounce(calls.append, wait=0.05)

    async def burst():
        for value in range(5):
            later(value)
        assert calls == []  # nothing yet: the kernel is free
        await asyncio.sleep(0.5)  # ten times the wait: the one pending call has run
    asyncio.run(burst())
    assert calls == [4]
    later(7)
    assert calls == [4, 7]
