"""The operator console (`sc-teleop console`) in a real browser: headless chromium driven by
selenium, the page served over http and opened from file://.

Properties: the page loads without JavaScript errors; a held translation key moves the end
effector along the commanded line; the conventional pseudoinverse driven into the singularity
with the keys (the paper's S from phi1, rate limits on) ends in a visible stop of the operator
loop with zero joint rates, while the SC pseudoinverse on the same command passes the det(A)
where pinv stopped without one; a replay sets the paper's run; buttons, gamepad axes and the
single step reach the command; the gauges show finite numbers; the rendered page is not blank;
the page runs from file:// too.
"""

from __future__ import annotations

import io
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select
except ImportError:   # an optional dependency: the requires mark skips the module without it
    webdriver = None

pytestmark = pytest.mark.requires("chromium", "clang-wasm")

#: how long a page may take to instantiate the WebAssembly module and draw [s]
LOAD_TIMEOUT = 15.0
#: a held key's command: long enough for centimetres of travel at the console's default l
HOLD_S = 1.0
#: the end effector stays on the commanded line (RK4 keeps J phidot along S to ~1e-13 m over
#: the paper's 0.5 m runs, harness/reports/reproduce.md C2): relative to the travel, measured
#: from the end-effector positions
LINE_REL = 1e-8
#: the same for the page's distance gauge (SCT.Sim diag().offLine, |d - (d.u) u|)
GAUGE_LINE_REL = 1e-8
#: a rendered page has shading, text and plots: far more than a handful of colours
MIN_COLOURS = 50
#: the window: 960 x 600 (the page's WebGL view is drawn in software, SwiftShader, each frame:
#: a smaller window costs less CPU); with SC_TELEOP_SCREENSHOT=PATH, which writes the
#: screenshot of test_gauges_show_finite_numbers_and_page_is_not_blank to PATH, the 1280 x 800
#: of the manual's picture (harness/reports/console.png)
WINDOW = "1280,800" if os.environ.get("SC_TELEOP_SCREENSHOT") else "960,600"
#: simulated time of the replayed run 3 at the screenshot [s]: its early joint-speed peak and
#: most of its travel are behind it (harness/reports/reproduce.md, C3)
REPLAY_SHOT_T = 60.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def page_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("console")
    proc = subprocess.run([sys.executable, "-m", "sc_teleop.harness.cli", "console", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for name in ("index.html", "console.css", "console.js", "render.js", "sim.js", "model.js", "sct_module.js"):
        assert (out / name).is_file(), f"{name} missing from the console folder"
    return out


@pytest.fixture(scope="module")
def url(page_dir):
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "http.server", "--bind", "127.0.0.1", str(port),
                               "--directory", str(page_dir)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}/index.html"
    try:
        deadline = time.monotonic() + 10
        while True:
            try:
                urllib.request.urlopen(base, timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        yield base
    finally:
        server.terminate()
        server.wait(timeout=10)


@pytest.fixture(scope="module")
def driver():
    os.environ["SE_OFFLINE"] = "true"

    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", f"--window-size={WINDOW}"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    try:
        yield d
    finally:
        d.quit()


def _state(driver) -> dict:
    return driver.execute_script("return window.sctConsole.state()")


def _wait(driver, predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}; state: {_state(driver)}")
        time.sleep(0.05)


def _open(driver, address: str) -> None:
    driver.get(address)
    _wait(driver, lambda: driver.execute_script("return !!(window.sctConsole && window.sctConsole.ready)"),
          LOAD_TIMEOUT, "the console to be ready")


def _severe(driver) -> list[str]:
    """The browser log's errors, but for the browser's own request of /favicon.ico (the page
    has no icon; over http the server answers 404, which is no error of the page)."""
    return [e["message"] for e in driver.get_log("browser")
            if e["level"] == "SEVERE" and "/favicon.ico - Failed to load resource" not in e["message"]]


def _select(driver, element_id: str, value: str) -> None:
    Select(driver.find_element(By.ID, element_id)).select_by_value(value)


def _click(driver, element_id: str) -> None:
    driver.find_element(By.ID, element_id).click()


def _replay(driver, run: str) -> None:
    names = driver.execute_script("return SCT_MODEL.runs.map(function (r) { return r.name; })")
    assert run in names, f"{run} not among the model's runs {names}"
    _select(driver, "run", str(names.index(run)))
    _click(driver, "replay")


def _status(driver) -> str:
    return driver.find_element(By.ID, "status").text


def _hold(driver, keys):
    """Press and hold keys together: pressed while paused (Space), then run, so the
    simulation never steps with only some of them down."""
    chain = ActionChains(driver).send_keys(" ")
    for k in keys:
        chain.key_down(k)
    chain.send_keys(" ").perform()


def _release(driver, keys):
    chain = ActionChains(driver)
    for k in keys:
        chain.key_up(k)
    chain.perform()


def test_console_page_loads_without_errors(driver, url):
    _open(driver, url)
    _wait(driver, lambda: _state(driver)["t"] > 0.3, 10, "t to advance")
    assert _severe(driver) == []
    assert driver.execute_script("return window.sctConsole.errors") == []


def test_translation_key_moves_end_effector_along_commanded_line(driver, url):
    _open(driver, url)
    before = _state(driver)
    assert before["law"] in driver.execute_script("return SCT_MODEL.sc_laws")
    p0 = np.array(before["diag"]["p_e"])
    # the sim measures travel and distance along the line of the command being held
    ActionChains(driver).key_down("w").pause(HOLD_S).perform()
    after = _state(driver)
    ActionChains(driver).key_up("w").perform()
    time.sleep(0.2)
    released = _state(driver)
    d = after["diag"]
    moved = np.array(d["p_e"]) - p0
    print(f"\nW held {HOLD_S:g} s ({after['law']}, l = {after['ell']:g}): travel {d['travel']:.6g} m, "
          f"distance from the line {d['offLine']:.3g} m, displacement {np.round(moved, 6).tolist()}, "
          f"trail {after['trailLength']} points, states {after['counts']}")
    assert d["travel"] > 0.01
    assert d["offLine"] <= GAUGE_LINE_REL * d["travel"]
    # W is +x: the displacement is along +x to the same relative tolerance
    assert moved[0] > 0 and np.hypot(moved[1], moved[2]) <= LINE_REL * d["travel"]
    assert after["trailLength"] > 10
    assert after["S"] == [1, 0, 0, 0, 0, 0] and released["S"] == [0, 0, 0, 0, 0, 0], "W commands +x; release holds"
    assert _severe(driver) == []


def test_pinv_stops_at_the_singularity_and_sc_pinv_passes_it(driver, url):
    """The paper's command S = [-1/sqrt2, 0, -1/sqrt2, 0, 0, 0] (keys S and E) from phi1 with
    the rate limits on: pinv's rates grow without bound towards the singularity and the loop
    stops it (a stop state, zero joint rates, shown in the status and the banner); sc_pinv on
    the same command keeps stepping past the det(A) where pinv stopped."""
    keys = ("s", "e")
    _open(driver, url)
    _select(driver, "start", "phi1")
    _select(driver, "law", "pinv")
    _select(driver, "warp", "10")               # the same steps, ten of them per frame interval
    assert driver.find_element(By.ID, "limits").is_selected()
    _hold(driver, keys)
    try:
        stop = _wait(driver, lambda: (lambda s: s if s["stateName"] not in (None, "OK", "RATE_LIMITED") else None)(
            _state(driver)), 20, "pinv to stop at the singularity")
        status = _status(driver)
        assert stop["stateName"] in status
        assert driver.find_element(By.ID, "stop-banner").is_displayed()
        time.sleep(0.3)
        held = _state(driver)
    finally:
        _release(driver, keys)
    assert stop["S"] == [-1, 0, -1, 0, 0, 0] and stop["law"] == "pinv"
    assert stop["stateName"] == "STALLED", "pinv stops where it asks for more than 1000x the rate limits"
    assert stop["counts"].get("RATE_LIMITED", 0) > 0, "rate-limited on the way"
    assert stop["diag"]["detARel"] < 1e-3, "the stop is at the singularity"
    assert held["stateName"] == stop["stateName"]
    assert held["phi"] == stop["phi"] and held["t"] == stop["t"], "a stop holds the joints still"
    assert held["phidot"] == [0] * len(held["phi"]), "a stop has zero joint rates"
    det_stop = stop["diag"]["detARel"]
    print(f"\npinv (limits on, keys S+E from phi1): {stop['stateName']} at t = {stop['t']:.4g} s, "
          f"det(A)/det(A)0 = {det_stop:.4g}, travel {stop['diag']['travel']:.4g} m, status {status!r}, "
          f"states {stop['counts']}")

    driver.find_element(By.TAG_NAME, "body").send_keys("r")
    _select(driver, "law", "sc_pinv")
    _select(driver, "warp", "100")
    _hold(driver, keys)
    try:
        sc = _wait(driver, lambda: (lambda s: s if s["diag"]["detARel"] < det_stop or
                                    set(s["counts"]) - {"OK", "RATE_LIMITED"} else None)(_state(driver)),
                   40, "sc_pinv to pass the det(A) where pinv stopped")
        status = _status(driver)
    finally:
        _release(driver, keys)
        _select(driver, "warp", "1")
    print(f"sc_pinv (same command): t = {sc['t']:.4g} s, det(A)/det(A)0 = {sc['diag']['detARel']:.4g}, "
          f"travel {sc['diag']['travel']:.4g} m, status {status!r}, states {sc['counts']}")
    assert sc["law"] == "sc_pinv" and sc["S"] == [-1, 0, -1, 0, 0, 0] and sc["limits"]
    assert set(sc["counts"]) <= {"OK", "RATE_LIMITED"}, "sc_pinv never stops"
    assert sc["diag"]["detARel"] < det_stop
    assert _severe(driver) == []


def test_replay_sets_the_paper_run(driver, url):
    """Replay of run 2: the run's start, law, l and step, limits off, S held; the end
    effector follows the line."""
    _open(driver, url)
    run = driver.execute_script("return SCT_MODEL.runs.filter(function (r) { return r.name === 'run2'; })[0]")
    _replay(driver, "run2")
    s = _wait(driver, lambda: (lambda s: s if s["t"] >= 1.0 else None)(_state(driver)), 10, "the replay to run 1 s")
    print(f"\nreplay run2: t = {s['t']:.4g} s, travel {s['diag']['travel']:.4g} m, "
          f"distance from the line {s['diag']['offLine']:.3g} m, states {s['counts']}")
    assert s["replay"] == "run2" and s["law"] == run["law"] and s["ell"] == run["ell"] and s["dt"] == run["dt"]
    assert not s["limits"] and not driver.find_element(By.ID, "limits").is_selected()
    assert s["S"] == run["S"]
    assert set(s["counts"]) == {"OK"}
    assert s["diag"]["travel"] > 0.01 and s["diag"]["offLine"] <= GAUGE_LINE_REL * s["diag"]["travel"]


def _gauge_values(driver) -> dict[str, str]:
    """The gauges that always show a number (c^T c only for n = 7), each asserted finite."""
    n = driver.execute_script("return SCT_MODEL.n")
    ids = ("t", "detARel", "detA", "cTc", "phidot", "angle", "offLine", "travel")
    # one snapshot of all the gauges (they change every frame)
    texts = driver.execute_script("return arguments[0].map(function (g) { return document.getElementById('g-' + g).textContent; })",
                                  list(ids))
    values = dict(zip(ids, texts, strict=True))
    if n != 7:
        assert "no null space" in values.pop("cTc")
    for gid, text in values.items():
        assert np.isfinite(float(text.split()[0])), f"gauge {gid} shows {text!r}"
    return values


def test_gauges_show_finite_numbers_and_page_is_not_blank(driver, url, tmp_path):
    """Gauges while two keys are held, then during run 3 (sc_nullspace) replayed at 100x
    towards the singularity; the screenshot there is the page's picture."""
    _open(driver, url)
    _hold(driver, ("w", "q"))
    try:
        time.sleep(HOLD_S)
        held = _gauge_values(driver)
    finally:
        _release(driver, ("w", "q"))
    print("\ngauges, W+Q held: " + ", ".join(f"{k} {v}" for k, v in held.items()))

    _select(driver, "warp", "100")
    _replay(driver, "run3")
    try:
        _wait(driver, lambda: _state(driver)["t"] >= REPLAY_SHOT_T, 30, f"run 3 to reach t = {REPLAY_SHOT_T:g} s")
        values = _gauge_values(driver)
        png = driver.get_screenshot_as_png()
    finally:
        _select(driver, "warp", "1")
    print("gauges, run 3 replayed: " + ", ".join(f"{k} {v}" for k, v in values.items()))
    (tmp_path / "console.png").write_bytes(png)
    if os.environ.get("SC_TELEOP_SCREENSHOT"):
        Path(os.environ["SC_TELEOP_SCREENSHOT"]).write_bytes(png)
    pixels = image.imread(io.BytesIO(png), format="png")
    colours = len(np.unique(np.round(pixels[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    print(f"screenshot {pixels.shape[1]}x{pixels.shape[0]} ({tmp_path / 'console.png'}): {colours} distinct colours")
    assert colours > MIN_COLOURS
    assert _severe(driver) == []


def test_buttons_gamepad_and_single_step_set_the_command(driver, url):
    """On-screen +vx held -> S = +x; a 6-axis gamepad (3D mouse) -> S = its axes; N while
    paused steps once (t advances by dt)."""
    _open(driver, url)
    button = driver.find_element(By.ID, "axis-pvx")
    ActionChains(driver).click_and_hold(button).perform()
    try:
        held = _wait(driver, lambda: (lambda s: s if s["S"] == [1, 0, 0, 0, 0, 0] else None)(_state(driver)), 5,
                     "the +vx button to command +x")
        time.sleep(0.3)
        moving = _state(driver)
    finally:
        ActionChains(driver).release(button).perform()
    assert moving["diag"]["travel"] > held["diag"]["travel"]
    _wait(driver, lambda: _state(driver)["S"] == [0, 0, 0, 0, 0, 0], 5, "the released button to hold")

    driver.execute_script("navigator.getGamepads = function () { return [{connected: true, id: 'test 3D mouse', "
                          "mapping: '', axes: [0, 0.5, 0, 0, 0, -0.25], buttons: []}]; };")
    _wait(driver, lambda: _state(driver)["S"] == [0, 0.5, 0, 0, 0, -0.25], 5, "the gamepad axes to command S")
    driver.execute_script("navigator.getGamepads = function () { return []; };")
    _wait(driver, lambda: _state(driver)["S"] == [0, 0, 0, 0, 0, 0], 5, "no gamepad to hold")

    body = driver.find_element(By.TAG_NAME, "body")
    body.send_keys(" ")
    _wait(driver, lambda: _state(driver)["paused"], 5, "Space to pause")
    t0 = _state(driver)["t"]
    time.sleep(0.2)
    assert _state(driver)["t"] == t0, "paused: t holds"
    body.send_keys("n")
    s = _wait(driver, lambda: (lambda s: s if s["t"] != t0 else None)(_state(driver)), 5, "N to step once")
    assert s["t"] == pytest.approx(t0 + s["dt"], rel=1e-12) and s["paused"]
    body.send_keys(" ")
    assert _severe(driver) == []


def test_console_runs_from_file_url(driver, page_dir):
    _open(driver, (page_dir / "index.html").as_uri())
    t0 = _state(driver)["t"]
    _wait(driver, lambda: _state(driver)["t"] > t0 + 0.3, 10, "t to advance from file://")
    assert _severe(driver) == []
