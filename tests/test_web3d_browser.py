"""The Web3D replay pages in a real browser: headless Chromium (Debian's chromium and
chromium-driver, which .ci/run installs) through selenium, pages from file:// with the network
blocked. Each page must load without console errors, draw its WebGL scene, advance its time
when play is pressed, and show at frame k the positions recorded at frame k."""

from __future__ import annotations

import io
import signal
import time

import numpy as np
import pytest

from antmarch.agents.evaluation.compare import make_env, make_team
from antmarch.agents.replay.browser import chromium, console_errors, open_replay
from antmarch.agents.replay.recorder import ReplayRecorder

# Where Chromium, chromedriver or selenium is missing these tests skip, naming what to install
# (tests/conftest.py); under CI, which installs them, that is an error instead.
pytestmark = pytest.mark.browser

pytestmark = [pytest.mark.browser, pytest.mark.slow]

TIMEOUT_S = 150  # per test, generous: software WebGL on a shared machine is slow


@pytest.fixture(autouse=True)
def per_test_timeout():
    def expire(signum, frame):
        raise TimeoutError(f"browser test took more than {TIMEOUT_S} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.alarm(TIMEOUT_S)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def record(env_name: str, kwargs: dict, seed: int = 0):
    env = ReplayRecorder(make_env(env_name, kwargs))
    team = make_team("aco")
    obs, _ = env.reset(seed=seed)
    team.reset(env, seed=seed)
    while env.agents:
        obs, *_ = env.step(team.actions(obs, env.agents))
    return env


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    folder = tmp_path_factory.mktemp("web3d")
    march = record(
        "mountain-march",
        {
            "terrain": "generated:5:61",
            "n_groups": 2,
            "n_followers": 4,
            "max_cycles": 120,
            "snipers": [{"position": [3000.0, 3500.0], "range": 1500.0, "damage": 0.6}],
        },
    )
    station = record("evacuation", {"n_groups": 2, "n_followers": 4, "max_cycles": 500})
    out = {}
    for name, rec in (("march", march), ("station", station)):
        out[name] = (rec.write_html(folder / f"{name}.html"), rec.replay)
    return out


@pytest.fixture(scope="module")
def browser():
    with chromium(1024, 700) as driver:
        yield driver


def shown_at(driver, k: int):
    return driver.execute_script(f"antmarchReplay.seek({k}); return antmarchReplay.shown();")


def check_positions(driver, replay, k: int) -> None:
    quant = driver.execute_script("return antmarchReplay.quant")
    captures = driver.execute_script("return antmarchReplay.captures")
    shown = shown_at(driver, k)
    cap = captures[k]
    status = replay.status[cap]
    tol = np.array([quant["dx"], quant["dy"]]) / 2 + 1e-6
    n_shown = 0
    for a, name in enumerate(replay.agents):
        if status[a] == replay.outcome_codes[0]:  # evacuated or arrived: no longer drawn
            assert shown[a] is None, name
            continue
        assert shown[a] is not None, f"{name} is not drawn at frame {k}"
        n_shown += 1
        err = np.abs(np.array(shown[a][:2]) - replay.positions[cap][a])
        assert np.all(err <= tol), (name, k, shown[a], replay.positions[cap][a])
        if replay.kind == "terrain":
            z = replay.heights[cap][a]
            assert abs(shown[a][2] - z) < 0.05 * (np.ptp(replay.env.terrain.heights) + 1), (name, z, shown[a])
    assert n_shown > 0 or k == len(captures) - 1


@pytest.mark.parametrize("name", ["march", "station"])
def test_page_plays_in_the_browser(browser, pages, name):
    import imageio.v2 as imageio

    path, replay = pages[name]
    started = time.monotonic()
    open_replay(browser, path, timeout_s=90)
    assert console_errors(browser) == []
    n = browser.execute_script("return antmarchReplay.nFrames")
    assert n == replay.n_captures  # short episodes keep every step

    # the WebGL canvas is drawn: the scene's pixels vary (a blank canvas is one colour)
    time.sleep(0.5)
    canvas = browser.find_element("css selector", "#antmarch-plot canvas")
    img = imageio.imread(io.BytesIO(canvas.screenshot_as_png)).astype(np.float64)[..., :3]
    assert img.shape[0] > 200 and img.shape[1] > 200
    assert img.std() > 12.0, f"canvas looks blank (pixel std {img.std():.1f})"
    assert len(np.unique(img.reshape(-1, 3)[::7], axis=0)) > 50

    # every mesh is lit per vertex (plotly's per-pixel shader swapped for the page's own)
    lit, meshes = browser.execute_script("return antmarchReplay.lit()")
    assert meshes >= 1 and lit == meshes
    assert browser.execute_script("return antmarchReplay.picking") is True  # hover works when paused

    # pressing play advances the time shown in the header
    browser.execute_script("antmarchReplay.seek(0)")
    before = browser.find_element("id", "status").text
    assert before.startswith("t = 0.0")
    browser.find_element("id", "play").click()
    assert browser.execute_script("return antmarchReplay.picking") is False  # no pick pass while playing
    deadline = time.monotonic() + 30
    while browser.execute_script("return antmarchReplay.frame") < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    browser.execute_script("antmarchReplay.pause()")  # (a click could race the end of a short replay)
    assert browser.execute_script("return antmarchReplay.playing") is False
    assert browser.execute_script("return antmarchReplay.picking") is True
    frame = browser.execute_script("return antmarchReplay.frame")
    assert frame >= 2
    after = browser.find_element("id", "status").text
    assert after != before and not after.startswith("t = 0.0 ")

    check_static_scene_kept(browser)

    # the positions drawn at frame k are the recorded ones, within the quantisation
    for k in (0, n // 3, n - 1):
        check_positions(browser, replay, k)
    if name == "march":
        check_toggles_and_follow(browser, replay)
    assert console_errors(browser) == []
    print(f"{name}: loaded and checked in {time.monotonic() - started:.1f} s")


def check_toggles_and_follow(browser, replay) -> None:
    """The routes toggle hides and shows the route trace; following a group moves the camera to it."""
    from selenium.webdriver.support.ui import Select

    trace = browser.execute_script(
        "var d = document.getElementById('antmarch-plot').data;"
        "for (var i = 0; i < d.length; i++) if (d[i].name === 'planned route') return i; return -1;"
    )
    assert trace >= 0
    visible = f"return document.getElementById('antmarch-plot').data[{trace}].visible"
    box = browser.find_element("css selector", "input[data-toggle=routes]")
    box.click()
    assert browser.execute_script(visible) is False
    box.click()
    assert browser.execute_script(visible) is True
    time.sleep(0.3)  # the restyle's promise re-lights a mesh plotly made anew
    lit, meshes = browser.execute_script("return antmarchReplay.lit()")
    assert lit == meshes
    colours = "return document.getElementById('antmarch-plot').data[0].vertexcolor.join(' ')"
    tinted = browser.execute_script(colours)
    views = browser.find_element("css selector", "input[data-toggle=viewsheds]")
    views.click()  # the ground the sniper sees loses its red tint
    plain = browser.execute_script(colours)
    assert plain != tinted and len(plain.split(" ")) == len(tinted.split(" "))
    views.click()
    assert browser.execute_script(colours) == tinted
    cam = "return document.getElementById('antmarch-plot')._fullLayout.scene._scene.getCamera().center"
    before = browser.execute_script(cam)
    Select(browser.find_element("id", "follow")).select_by_value("1")
    browser.execute_script(f"antmarchReplay.seek({replay.n_captures // 2})")
    after = browser.execute_script(cam)
    assert abs(after["x"] - before["x"]) + abs(after["y"] - before["y"]) > 1e-3
    # the agents' scene above moved with it: one camera for both
    top = browser.execute_script(cam.replace("scene._scene", "scene2._scene"))
    assert all(abs(top[k] - after[k]) < 1e-9 for k in "xyz"), (top, after)
    # a relayout of the static scene's camera (as plotly's API allows) moves the agents' scene too
    Select(browser.find_element("id", "follow")).select_by_value("-1")
    browser.execute_async_script(
        "var done = arguments[arguments.length - 1], gd = document.getElementById('antmarch-plot');"
        "Plotly.relayout(gd, {'scene.camera.eye': {x: 0.9, y: -1.1, z: 0.7}})"
        ".then(function () { requestAnimationFrame(function () { requestAnimationFrame(done); }); });"
    )
    eye = cam.replace("center", "eye")
    top = browser.execute_script(eye.replace("scene._scene", "scene2._scene"))
    assert abs(top["x"] - 0.9) + abs(top["y"] + 1.1) + abs(top["z"] - 0.7) < 1e-6, top


def check_static_scene_kept(browser) -> None:
    """While frames play, only the agents' scene is drawn: the static one below is left as it is,
    at the same scale, under one camera."""
    draws = browser.execute_async_script(
        "var done = arguments[arguments.length - 1], L = document.getElementById('antmarch-plot')._fullLayout;"
        "var n = [0, 0];"
        "[L.scene._scene, L.scene2._scene].forEach(function (s, i) {"
        "  var g = s.glplot, f = g.onrender; g.onrender = function () { n[i]++; if (f) return f.apply(this, arguments); };"
        "});"
        "antmarchReplay.seek(0);"
        "antmarchReplay.measureFps(800).then(function (m) { done([m.frames, n[0], n[1],"
        "  JSON.stringify(L.scene._scene.dataScale) === JSON.stringify(L.scene2._scene.dataScale)]); });"
    )
    frames, below, above, same_scale = draws
    assert frames >= 2 and above >= frames, draws
    assert 2 * below < above, draws  # redrawn when the routes or the dead change, not every frame
    assert same_scale
