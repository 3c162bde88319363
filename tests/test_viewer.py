"""`rendezvous view`: the self-contained page, driven in a real browser.

The browser is the system's headless Chromium (Debian's package, installed by .ci/run),
driven through Playwright with ``executable_path``: nothing is downloaded at test time.
Outside CI the browser tests skip when Chromium is missing; in CI (``CI`` set) they fail.
The screenshots are saved under ``tests/artifacts/`` (path printed).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import rendezvous as rv
from rendezvous.cli import app
from rendezvous.replay import frame_steps, parents_at_steps
from rendezvous.results import RunResult
from rendezvous.viewer import ViewerError, write_view

ARTIFACTS = Path(__file__).parent / "artifacts"
CHROMIUM_NAMES = ("chromium", "chromium-browser", "chromium-headless-shell", "google-chrome")


def _chromium() -> str | None:
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def browser():
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("CI needs the system Chromium for the viewer test (.ci/run installs it "
                        "with apt-get install chromium)")
        pytest.skip("no system Chromium (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api") if not os.environ.get("CI") else \
        __import__("playwright.sync_api", fromlist=["sync_playwright"])
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True,
                              args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("view") / "scenario3"
    rv.run("scenario3", seed=2).save(d, figures=False)  # faults, regenerations, an orphan
    return d


def _open(browser, path: Path):
    page = browser.new_page(viewport={"width": 1200, "height": 800})
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(path.resolve().as_uri())
    page.wait_for_function("window.viewer !== undefined")
    return page, errors, requests


def test_page_is_self_contained(run_dir):
    html = write_view(run_dir).read_text()
    assert "<script src" not in html and "<link" not in html
    assert not re.search(r"https?://", html)


def test_slider_time_and_positions_match_the_result(browser, run_dir):
    path = write_view(run_dir, run_dir / "page.html")
    r = RunResult.load(run_dir)
    steps = frame_steps(r.steps, 1000)
    page, errors, requests = _open(browser, path)
    assert page.evaluate("window.viewer.frames") == steps.size
    f = 137
    slider = page.locator("#slider")
    slider.focus()
    slider.evaluate(f"(el) => {{ el.value = '{f}'; el.dispatchEvent(new Event('input')); }}")
    st = page.evaluate("window.viewer.state()")
    k = int(steps[f])
    assert st["frame"] == f and st["step"] == k
    assert st["timeLabel"].startswith(f"k = {k}, t = {k * r.dt:.2f} s")
    assert page.locator("#time").inner_text() == st["timeLabel"]
    np.testing.assert_allclose(np.array(st["positions"]), r.trajectory[k], atol=1e-6)
    np.testing.assert_array_equal(st["parents"], parents_at_steps(r, [k])[0])
    # the keyboard moves the slider too
    page.keyboard.press("ArrowRight")
    assert page.evaluate("window.viewer.state()")["frame"] == f + 1
    # a robot is drawn where the page says: its pixel is not the background
    x, y = page.evaluate("window.viewer.canvasXY(0)")
    px = page.evaluate(f"Array.from(document.getElementById('arena').getContext('2d')"
                       f".getImageData({int(x)}, {int(y)}, 1, 1).data)")
    assert px[:3] != [255, 255, 255] and px[3] == 255
    # hover shows id, group, parent and distance to the leader
    box = page.locator("#arena").bounding_box()
    page.mouse.move(box["x"] + x, box["y"] + y)
    tip = page.locator("#tip").inner_text()
    assert tip.startswith("robot 0") and "group:" in tip and "parent:" in tip
    assert "distance to leader" in tip
    # play advances, pause stops
    page.locator("#play").click()
    page.wait_for_function(f"window.viewer.state().frame > {f + 3}", timeout=5000)
    page.locator("#play").click()
    stopped = page.evaluate("window.viewer.state()")
    assert not stopped["playing"]
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / "viewer_scenario3.png"
    page.evaluate("window.viewer.seek(60)")
    page.screenshot(path=str(shot), full_page=True)
    print(f"screenshot: {shot}")
    assert shot.stat().st_size > 10_000
    assert errors == []
    assert all(u.startswith(("file:", "data:", "about:")) for u in requests), requests
    page.close()


def test_sweep_page_lists_and_opens_trials(browser, tmp_path):
    from rendezvous.sweep import run_sweep

    folder = tmp_path / "sweep"
    run_sweep("scenario1_n10", 2, folder, sets=["robots.max_speed=0.1,0.2"], jobs=1,
              figures=False)
    path = write_view(folder)
    assert path == folder / "view.html"
    page, errors, _ = _open(browser, path)
    rows = page.locator("#trials tbody tr")
    assert rows.count() == 4
    rows.nth(2).click()
    st = page.evaluate("window.viewer.state()")
    assert st["open"] == 2 and "max_speed=0.2" in st["name"]
    assert page.locator("#dtitle").inner_text() == st["name"]
    # a 64-bit trial seed is shown exactly (not rounded to a JavaScript number)
    import json

    rec = json.loads((folder / "trials" / f"{st['name']}.json").read_text())
    assert str(rec["seed"]) in page.locator("#facts").inner_text()
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "viewer_sweep.png"), full_page=True)
    assert errors == []
    page.close()


def test_cli_view_and_refusals(tmp_path, run_dir):
    r = CliRunner().invoke(app, ["view", str(run_dir), "--out", str(tmp_path / "v.html")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "v.html").read_text().startswith("<!DOCTYPE html>")
    r = CliRunner().invoke(app, ["view", str(tmp_path / "nothing")])
    assert r.exit_code == 2 and "error:" in r.output
    (tmp_path / "sw").mkdir()
    (tmp_path / "sw" / "sweep.json").write_text("{}")
    with pytest.raises(ViewerError, match="without trial files"):
        write_view(tmp_path / "sw")
