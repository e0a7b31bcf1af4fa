"""The notebooks as a user meets them: JupyterLab in a real headless Chromium (selenium).

Marker ``browser``: left out of a plain ``python -m pytest`` (pyproject's ``-m "not browser"``) and
run by CI with ``python -m pytest -m browser`` after ``apt-get install chromium chromium-driver``
(``.ci/run``). The driver is ``benchmarks/browser.py``, which also measures slider to screen.
"""

import shutil

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # slow too: -m "not slow" leaves it out

NOTEBOOKS = ("01_reference_vehicle.ipynb", "02_time_vs_frequency.ipynb", "03_design_session.ipynb",
             "04_what_if.ipynb", "05_nonlinear.ipynb", "06_mission.ipynb", "07_control.ipynb")


@pytest.fixture(scope="module")
def lab():
    if not (shutil.which("chromium") and shutil.which("chromedriver")):
        pytest.fail("the browser tests need Debian's chromium and chromium-driver (apt-get install chromium "
                    "chromium-driver); deselect them with -m 'not browser'")
    from benchmarks.browser import Lab
    with Lab() as running:
        yield running


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_every_cell_runs_without_error_and_widgets_render(lab, name, tmp_path):
    state = lab.run_notebook(name)
    assert state["pending"] == 0 and state["errors"] == 0, state
    assert not state["broken"], state  # no "Error displaying widget"
    # every image widget that holds a picture shows it: 04's what-if figure, its value set after display, was
    # laid out at 0 × 0 in about two runs of three
    assert state["unshown"] == 0, state
    # what a user sees after run-all, screen by screen: real pictures, not blank pages
    from PIL import Image
    shots = lab.screenshots(tmp_path, name.split("_")[0])
    assert shots and all(len(Image.open(p).convert("RGB").getcolors(1 << 20) or range(1 << 20)) > 50 for p in shots)
    if name == "03_design_session.ipynb":
        # the FrontExplorer's 3-D front renders (click_to_panel waits for it), and a click on a front point
        # redraws the linked panel (its display handles) in place, on screen
        assert len(lab.click_to_panel(points=(1, 2))) == 2
        # and the user sees it change: with the front at the top of the screen, the panel's first figure (the
        # spectrum) starts on screen with at least 150 px of it shown (its title, axes and the two curves'
        # peaks; it started at 786 px of 857 before, issue 41)
        place = lab.panel_place()
        assert place is not None and 0 <= place["top"] <= place["viewport"] - 150, place
        _assert_nothing_leaves_the_machine(lab.modebar())
    if name == "04_what_if.ipynb":
        assert state["widgets"] >= 2, state  # rendered as controls, not as text
    if name == "04_what_if.ipynb":
        # moving a slider changes the what-if figure on screen
        times = lab.slider_to_image(presses=2)
        assert len(times["image"]) == len(times["idle"]) == 2


def test_the_html_report_opens_offline_with_its_front(lab, small_result):
    from workbench.output import write_study
    write_study(small_result)
    lab.driver.get((small_result.out / "report.html").resolve().as_uri())
    time_out = 60
    lab._wait(lambda: lab.driver.execute_script("return !!document.querySelector('#front .gl-container')"),
              "the plotly front of report.html", timeout=time_out)
    state = lab.driver.execute_script("""return {plotly: !!window.Plotly,
        points: document.getElementById('front')._fullData[0].x.length,
        images: Array.from(document.images).filter(i => i.closest('figure')).map(i => i.complete && i.naturalWidth > 0),
        tables: document.querySelectorAll('table').length}""")
    assert state["plotly"] and state["points"] == len(small_result.front_F), state
    assert state["images"] == [True] * 5 and state["tables"] >= 4, state
    _assert_nothing_leaves_the_machine(lab.modebar())


def _assert_nothing_leaves_the_machine(toolbar: list[str]) -> None:
    # plotly's toolbar offered "Share chart...", an upload of the figure's data (the user's designs) to
    # Plotly Cloud, and its logo linked to plotly's site: a figure's toolbar has its own buttons only
    assert "Zoom" in " ".join(toolbar), toolbar  # the toolbar was drawn (its rotation and zoom buttons)
    assert not [b for b in toolbar if "share" in b.lower() or "cloud" in b.lower() or b.startswith("link ")], toolbar
