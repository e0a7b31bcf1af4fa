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
    table, spectrum, history, conditions = in_memory.views(k)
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
