"""Benchmark with a real browser: the notebooks in JupyterLab, driven by headless Chromium.

``python -m benchmarks.browser [--json]`` starts JupyterLab on loopback (a temporary copy of the
notebooks and studies, a random token), opens each notebook in headless Chromium through
selenium, runs all its cells, and reports what a user sees: whether any cell shows an error,
how many widgets rendered as controls, for ``03_design_session`` the time from a click on a
front point of its FrontExplorer to the linked panel changing on screen, and for ``04_what_if``
the time from a slider key press to the what-if image changing, to the kernel being idle again and to
the sweeps redrawn (the notebook settled before each); with ``--screenshots DIR`` each notebook's screens after run-all.

Needs Debian's ``chromium`` and ``chromium-driver`` (``apt-get install chromium chromium-driver``)
and ``pip install selenium``; run on demand, never as a timed test.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ("01_reference_vehicle.ipynb", "02_time_vs_frequency.ipynb", "03_design_session.ipynb",
             "04_what_if.ipynb", "05_nonlinear.ipynb", "06_mission.ipynb")
_READY = """const app = window.jupyterapp; if (!app) return 'loading'; const w = app.shell.currentWidget;
  if (!w || !w.sessionContext || !w.sessionContext.session || !w.sessionContext.session.kernel) return 'loading';
  return w.sessionContext.session.kernel.status;"""
_STATE = """const w = window.jupyterapp && window.jupyterapp.shell.currentWidget;
  if (!w || !w.content || !w.sessionContext || !w.sessionContext.session || !w.sessionContext.session.kernel)
    return {idle: false, pending: -1, errors: 0, widgets: 0, unshown: 0, broken: false};
  const cells = w.content.widgets;
  const pending = cells.filter(c => c.model.type === 'code'
    && (c.model.executionCount === null || c.promptNode.textContent.includes('*'))).length;
  const errors = cells.filter(c => c.model.type === 'code'
    && c.model.outputs.toJSON().some(o => o.output_type === 'error')).length;
  return {idle: w.sessionContext.session.kernel.status === 'idle', pending: pending, errors: errors,
          widgets: document.querySelectorAll('.jupyter-widgets').length,
          unshown: Array.from(document.querySelectorAll('.widget-image'))
                   .filter(i => i.naturalWidth > 0 && i.getBoundingClientRect().width === 0).length,
          broken: document.body.innerText.includes('Error displaying widget')
                  || document.body.innerText.includes('could not be displayed')};"""
#: Every image widget's picture, in page order (04_what_if: the what-if, the road sweep, the parameter sweep).
_IMAGES = "return Array.from(document.querySelectorAll('.widget-image')).map(i => i.src);"
_FRONT_READY = "const gd = document.querySelector('.js-plotly-plot'); return !!(gd && gd._fullData && gd._fullData.length);"
_CLICK = """const gd = document.querySelector('.js-plotly-plot'); if (!gd || !gd._fullData) return false;
  const k = arguments[0], t = gd._fullData[0];
  gd.emit('plotly_click', {points: [{curveNumber: 0, pointNumber: k, pointIndex: k, x: t.x[k], y: t.y[k], z: t.z[k],
                                     data: gd.data[0], fullData: t}], event: {}});
  return true;"""
#: Scroll the notebook by ``arguments[0]`` screens (0: to the top); false once at the bottom.
_SCROLL = """const w = window.jupyterapp.shell.currentWidget; window.jupyterapp.shell.collapseLeft();
  const n = w.content.node.querySelector('.jp-WindowedPanel-outer') || w.content.node;
  if (arguments[0] === 0) { n.scrollTop = 0; return true; }
  const before = n.scrollTop; n.scrollTop = before + 0.9 * n.clientHeight; return n.scrollTop > before;"""
#: The figures shown in output areas, outside widgets (a lab.Panel's display handles), by their sources.
_PANEL = """return Array.from(document.querySelectorAll('.jp-OutputArea-output img'))
  .filter(i => !i.closest('.jupyter-widgets')).map(i => i.src.length + ':' + i.src.slice(-64)).join('|');"""

#: Where the first linked figure of the explorer's panel (its spectrum) stands on screen: its top and height, the
#: viewport's height and the 3-D front's top, px.
_PANEL_PLACE = """const gd = document.querySelector('.js-plotly-plot'); const cell = gd && gd.closest('.jp-Cell');
  const img = cell && Array.from(cell.querySelectorAll('.jp-OutputArea-output img')).find(i => !i.closest('.jupyter-widgets'));
  if (!img) return null; const r = img.getBoundingClientRect();
  return {top: r.top, height: r.height, viewport: window.innerHeight, front_top: gd.getBoundingClientRect().top};"""


class Lab:
    """JupyterLab on loopback with a headless Chromium attached (a context manager)."""

    def __init__(self, *, timeout: float = 300.0) -> None:
        self.timeout = timeout
        self.folder = Path(tempfile.mkdtemp(prefix="workbench-lab-"))
        shutil.copytree(ROOT / "notebooks", self.folder / "notebooks")
        shutil.copytree(ROOT / "studies", self.folder / "studies")
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        self.token = os.urandom(12).hex()

    def __enter__(self) -> "Lab":
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
        env = {k: v for k, v in os.environ.items() if not k.startswith("WORKBENCH_")}  # as a user runs them
        # a settings folder of its own: JupyterLab's defaults, but no news toast over the notebook
        settings = self.folder / "settings" / "@jupyterlab" / "apputils-extension"
        settings.mkdir(parents=True)
        (settings / "notification.jupyterlab-settings").write_text('{"fetchNews": "false"}')
        env["JUPYTERLAB_SETTINGS_DIR"] = str(self.folder / "settings")
        self.server = subprocess.Popen(
            [sys.executable, "-m", "jupyterlab", "--no-browser", "--allow-root", "--expose-app-in-browser",
             f"--ServerApp.port={self.port}", "--ServerApp.port_retries=0", "--ServerApp.ip=127.0.0.1",
             f"--IdentityProvider.token={self.token}", f"--ServerApp.root_dir={self.folder / 'notebooks'}"],
            stdout=subprocess.DEVNULL, stderr=open(self.folder / "server.log", "w"), env=env)
        self._wait(lambda: self._status_ok(), "the JupyterLab server to answer")
        options = webdriver.ChromeOptions()
        options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
        for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1000"):
            options.add_argument(arg)
        self.driver = webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"),
                                       options=options)
        return self

    def __exit__(self, *exc) -> None:
        self.driver.quit()
        self.server.terminate()
        self.server.wait(timeout=30)
        shutil.rmtree(self.folder, ignore_errors=True)

    def _status_ok(self) -> bool:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{self.port}/api/status?token={self.token}", timeout=1)
            return True
        except OSError:
            return False

    def _wait(self, condition, what: str, timeout: float | None = None) -> None:
        deadline = time.time() + (timeout or self.timeout)
        while not condition():
            if time.time() > deadline:
                raise TimeoutError(f"waited {timeout or self.timeout:g} s for {what}")
            time.sleep(0.1)

    def run_notebook(self, name: str) -> dict:
        """Open a notebook, run all its cells, return what the page shows (errors, widgets)."""
        # a workspace of its own (no tab restored from the previous notebook)
        self.driver.get(f"http://127.0.0.1:{self.port}/lab/workspaces/{name.split('_')[0]}/tree/{name}"
                        f"?reset&token={self.token}")
        self._wait(lambda: self.driver.execute_script(_READY) == "idle", f"the kernel of {name}")
        t0 = time.perf_counter()
        self.driver.execute_script("window.jupyterapp.commands.execute('notebook:run-all-cells')")
        time.sleep(0.5)
        self._wait(lambda: (lambda s: s["idle"] and s["pending"] == 0)(self.driver.execute_script(_STATE)),
                   f"every cell of {name}")
        state = self.driver.execute_script(_STATE)
        state["run_all_s"] = time.perf_counter() - t0
        return state

    def click_to_panel(self, points=(1, 2, 3)) -> list[float]:
        """Seconds from a click on a front point of 03_design_session's FrontExplorer (plotly's own
        ``plotly_click`` event on the 3-D front, for point k of the front trace) to the linked panel's
        figures changing on screen."""
        self._wait(lambda: self.driver.execute_script(_FRONT_READY), "the explorer's 3-D front", timeout=60)
        self.driver.execute_script("document.querySelector('.js-plotly-plot').scrollIntoView({block: 'start'});")
        times = []
        for k in points:
            self._wait(lambda: self.driver.execute_script(_STATE)["idle"], "the kernel to be idle")
            before = self.driver.execute_script(_PANEL)
            t0 = time.perf_counter()
            assert self.driver.execute_script(_CLICK, k), "no front to click"
            self._wait(lambda: self.driver.execute_script(_PANEL) != before, "the front point's panel", timeout=30)
            times.append(time.perf_counter() - t0)
        return times

    def panel_place(self) -> dict | None:
        """Where the explorer's first linked figure stands after :meth:`click_to_panel` (the front scrolled to
        the top of the screen): ``top``, ``height``, ``viewport`` and ``front_top``, px."""
        return self.driver.execute_script(_PANEL_PLACE)

    def modebar(self) -> list[str]:
        """What the toolbars of the page's plotly figures offer, after a hover over each (plotly.js draws a
        figure's toolbar then): each button's title, and ``link <address>`` for each link in them (the
        logo's)."""
        from selenium.webdriver.common.action_chains import ActionChains
        from selenium.webdriver.common.by import By
        for plot in self.driver.find_elements(By.CSS_SELECTOR, ".js-plotly-plot"):
            self.driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", plot)
            ActionChains(self.driver).move_to_element(plot).perform()
            time.sleep(0.3)
        return self.driver.execute_script(
            "return Array.from(document.querySelectorAll('.modebar-btn')).map(b => b.getAttribute('data-title') || '')"
            ".concat(Array.from(document.querySelectorAll('.modebar a[href]')).map(a => 'link ' + a.href))")

    def slider_to_image(self, presses: int = 10) -> dict[str, list[float]]:
        """Seconds from a key press on the first slider of 04_what_if, the notebook settled before it, to the
        what-if image changing (``image``), to the kernel being idle again (``idle``: free for the next change),
        and to every image that follows the sliders redrawn and the kernel idle (``settled``: the sweeps, which
        redraw when the controls rest, ``workbench.lab.debounce``)."""
        from selenium.webdriver.common.by import By
        from selenium.webdriver.common.keys import Keys

        from workbench.lab import DEBOUNCE_S
        handle = self.driver.find_elements(By.CSS_SELECTOR, ".widget-slider .noUi-handle")[0]
        self.driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", handle)
        idle = lambda: self.driver.execute_script(_READY) == "idle"  # noqa: E731
        times = {"image": [], "idle": [], "settled": []}
        for _ in range(presses):
            self._wait(lambda: self.driver.execute_script(_STATE)["idle"], "the kernel to be idle")
            time.sleep(DEBOUNCE_S + 0.3)  # the last press's pending redraws have started ...
            self._wait(idle, "the kernel to be idle")  # ... and finished: the notebook is settled
            time.sleep(0.3)
            before = self.driver.execute_script(_IMAGES)
            t0 = time.perf_counter()
            handle.send_keys(Keys.ARROW_RIGHT)
            self._wait(lambda: self.driver.execute_script(_IMAGES)[0] != before[0], "the what-if image", timeout=30)
            times["image"].append(time.perf_counter() - t0)
            self._wait(idle, "the kernel to be idle", timeout=30)
            times["idle"].append(time.perf_counter() - t0)
            self._wait(lambda: all(a != b for a, b in zip(self.driver.execute_script(_IMAGES), before)),
                       "every image that follows the sliders", timeout=30)
            self._wait(idle, "the kernel to be idle", timeout=30)
            times["settled"].append(time.perf_counter() - t0)
        return times

    def screenshots(self, folder: Path, stem: str, *, pages: int = 12) -> list[Path]:
        """The open notebook as a user scrolls through it: a viewport screenshot per screen height, from
        the top, at most ``pages`` (PNG files ``stem-01.png``, ...)."""
        folder.mkdir(parents=True, exist_ok=True)
        self.driver.execute_script(_SCROLL, 0)
        time.sleep(0.5)
        paths = []
        for k in range(pages):
            path = folder / f"{stem}-{k + 1:02d}.png"
            self.driver.save_screenshot(str(path))
            paths.append(path)
            if not self.driver.execute_script(_SCROLL, 1):
                break
            time.sleep(0.5)  # the cells scrolled into view render
        return paths


def run(presses: int = 10, screenshots: Path | None = None) -> dict:
    import numpy as np
    out = {}
    with Lab() as lab:
        for name in NOTEBOOKS:
            out[name] = lab.run_notebook(name)
            if screenshots is not None:
                out[name]["screenshots"] = [str(p) for p in lab.screenshots(screenshots, name.split("_")[0])]
            if name == "03_design_session.ipynb":
                t = lab.click_to_panel(points=tuple(range(1, 11)))
                out["click_to_panel_s"] = {"median": float(np.median(t)), "min": min(t), "max": max(t),
                                           "clicks": t, "target": 0.4}
            if name == "04_what_if.ipynb":
                t = lab.slider_to_image(presses)
                out["slider_to_image_s"] = {"median": float(np.median(t["image"])), "min": min(t["image"]),
                                            "max": max(t["image"]), "presses": t["image"], "target": 0.2}
                out["slider_to_idle_s"] = {"median": float(np.median(t["idle"])), "min": min(t["idle"]),
                                           "max": max(t["idle"]), "presses": t["idle"], "target": 0.5}
                out["slider_to_settled_s"] = {"median": float(np.median(t["settled"])), "min": min(t["settled"]),
                                              "max": max(t["settled"]), "presses": t["settled"]}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.browser", description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--screenshots", type=Path, default=None, metavar="DIR",
                        help="save each notebook's screens after run-all in DIR (01-01.png, ...)")
    args = parser.parse_args(argv)
    result = run(screenshots=args.screenshots)
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
