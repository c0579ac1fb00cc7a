"""The viewer served for real: a viser server on a free port, opened in
headless Debian Chromium through Playwright (never a downloaded browser).

WebGL in headless Chromium here runs on SwiftShader (software WebGL2 via
ANGLE/Vulkan) with the flags in CHROMIUM_FLAGS below; no --use-gl/--use-angle
flags are needed (``--disable-gpu`` still leaves SwiftShader on). viser then
shows a "Software WebGL rendering detected" toast in the top-left corner.

Set XENOLOOP_ARTIFACTS=DIR to keep the screenshots.
"""

from __future__ import annotations

import os
import shutil
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from pipeline.design import CONTRACTILE, PASSIVE
from pipeline.viewer.app import ViewerApp
from pipeline.viewer.catalog import build_catalog
from pipeline.viewer.sample import write_sample_results
from pipeline.viewer.scene import TISSUE_COLOURS

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-default-apps", "--disable-extensions", "--metrics-recording-only",
    "--window-size=1280,800",
]


@pytest.fixture
def app(tmp_path):
    root = write_sample_results(tmp_path / "results")
    a = ViewerApp(build_catalog([root]), host="127.0.0.1", port=0, export_dir=tmp_path / "exports")
    a.start()
    yield a
    a.stop()


def _tissue_pixels(png: bytes, x_max: int = 900) -> tuple[int, int]:
    """(red, cyan) pixel counts in the 3-D area left of the GUI panel."""
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[:, :x_max, ::-1].astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    red = (r > 130) & (g < 80) & (b < 80)
    cyan = (r < 90) & (g > 120) & (b > 150)
    return int(red.sum()), int(cyan.sum())


def _keep(path: Path) -> None:
    out = os.environ.get("XENOLOOP_ARTIFACTS")
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(out) / path.name)


def test_server_serves_page_and_handles_every_candidate(app, tmp_path):
    """No browser: the page is served, every candidate (even the broken one)
    can be shown with every toggle, export writes files, and stop() ends."""
    with urllib.request.urlopen(app.url, timeout=10) as r:
        assert r.status == 200 and len(r.read()) > 100_000
    assert app.url.startswith("http://127.0.0.1:")
    for c in app.catalog.candidates:
        app.show(c.key)
        assert app.main.candidate is c
        if c.error:
            assert "cannot be shown" in app.g_info.content and "c1-r099" in app.g_info.content
            assert app.main.anim is None
    app.show("c1/c1-r007")
    assert "upright" in app.g_traj.options and "noisy02" in app.g_traj.options
    assert app.main.anim is not None and app.main.anim.n_frames == 61
    assert "structural error 312.5" in app.g_info.content
    assert "★ selected for build" in app.g_info.content
    assert "median displacement 0.19 m, mean 0.2 m" in app.g_info.content
    assert "net displacement 1850 µm" in app.g_info.content
    # the colour legend in the scene names every colour drawn, and the scale
    legend = dict((text, col) for col, text in app.legend)
    assert legend["passive tissue (epidermis)"] == TISSUE_COLOURS[PASSIVE]
    assert legend["contractile tissue (cardiac muscle)"] == TISSUE_COLOURS[CONTRACTILE]
    assert {"centre-of-mass path (replay)", "lab tracks (organisms)", "transfer check: upright runs",
            "transfer check: inverted runs"} <= set(legend)
    assert any(t.startswith("grid cell = 1 voxel = 50 mm simulated") and col is None for col, t in app.legend)
    names = {getattr(h, "name", "") for h in app._legend_handles}
    assert {f"/legend/{i:02d}_label" for i in range(len(app.legend))} <= names
    assert "transfer check: 2 upright + 2 inverted" in app.g_info.content
    assert any("/transfer/inverted_01" in h.name for h in app.main.handles)
    app.g_traj.value = "inverted"
    assert app.main.note == "inverted about x"
    for h in (app.g_phase, app.g_layers, app.g_cmp_on):
        h.value = True
    texts = [t for _, t in app.legend]
    assert "passive tissue (epidermis)" not in texts and "contractile, phase offset 0 rad" in texts
    assert "build layers (alternating bands)" in texts
    app.g_cmp.value = next(l for l in app.g_cmp.options if "c1-r003" in l)
    assert app.compare.candidate is not None and app.compare.candidate.id == "c1-r003"
    app.g_com.value = False  # a legend entry only for what is drawn, with two slots too
    assert "centre-of-mass path (replay)" not in [t for _, t in app.legend]
    app.g_com.value = True
    assert "centre-of-mass path (replay)" in [t for _, t in app.legend]
    assert app.compare.x_offset > 0
    assert "c1-r003" in app.g_cmp_info.content and "B3 fail" in app.g_cmp_info.content
    app.g_frame.value = 30
    assert "frame 31/61" in app.g_time.content
    app._export("glb")
    app._export("stl")
    assert (tmp_path / "exports" / "c1-r007.glb").stat().st_size > 1000
    assert (tmp_path / "exports" / "c1-r007.stl").stat().st_size > 1000
    app.g_filter.value = "r011"
    assert len(app.g_cand.options) == 1 and "c1-r011" in app.g_cand.options[0]
    assert app.main.candidate.id == "c1-r011"  # the list now shows only it, so it is picked


@pytest.mark.browser
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium not installed")
def test_browser_renders_design_and_drives_server(app, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    app.show("c1/c1-r003")  # half red, half cyan bar
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.get_by_text("Connected").first.wait_for(timeout=30_000)
            page.wait_for_selector("canvas", timeout=30_000)
            renderer = page.evaluate(
                "() => { const gl = document.createElement('canvas').getContext('webgl2');"
                " if (!gl) return 'none'; const e = gl.getExtension('WEBGL_debug_renderer_info');"
                " return e ? gl.getParameter(e.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER); }")
            assert renderer != "none", "no WebGL2 in headless chromium"
            red = cyan = 0
            shot = tmp_path / "viewer_c1-r003.png"
            for _ in range(20):  # wait for the mesh to arrive and draw
                time.sleep(0.5)
                png = page.screenshot(path=str(shot))
                red, cyan = _tissue_pixels(png)
                if red > 2000 and cyan > 2000:
                    break
            _keep(shot)
            assert red > 2000 and cyan > 2000, f"design not drawn: red={red} cyan={cyan} ({renderer})"

            # browser -> server: pick another candidate from the dropdown
            page.locator(f"input[value='{app.g_cand.value}']").first.click()
            page.get_by_role("option", name=next(l for l in app.g_cand.options if "c1-r007" in l)).click()
            for _ in range(40):
                if app.main.candidate is not None and app.main.candidate.id == "c1-r007":
                    break
                time.sleep(0.1)
            assert app.main.candidate.id == "c1-r007"
            # press Play in the page: the server advances the frame
            page.get_by_text("Play", exact=True).click()
            t0 = time.time()
            while int(app.g_frame.value) == 0 and time.time() - t0 < 5:
                time.sleep(0.1)
            assert app.g_play.value and int(app.g_frame.value) > 0
            time.sleep(1.0)
            shot2 = tmp_path / "viewer_c1-r007_playing.png"
            page.screenshot(path=str(shot2))
            _keep(shot2)
        finally:
            browser.close()


def test_on_demand_simulation_replays_upright_and_inverted(app):
    """The Simulate button's work (run synchronously): pipeline.sim.simulate
    with record=30 Hz, upright + inverted, bound to the right bodies."""
    pytest.importorskip("pipeline.sim.engine")
    app.sim_seconds = 0.3
    app.show("c1/c1-r003")
    app._simulate(app.main.candidate)
    assert "done" in app.g_sim_status.content, app.g_sim_status.content
    assert {"upright (simulated)", "inverted (simulated)"} <= set(app.g_traj.options)
    app.g_traj.value = "inverted (simulated)"
    assert app.main.note == "body stored in trajectory"
    a = app.main.anim
    assert a is not None and a.voxel_size == pytest.approx(0.05, rel=1e-3)
    assert a.n_frames == pytest.approx((1.0 + 0.3) * 30 + 1, abs=2)  # settle 1 s + 0.3 s at 30 Hz
    np.testing.assert_allclose(a.t[1] - a.t[0], 1 / 30, rtol=0.05)


def test_prepare_writes_replays_the_catalog_finds(tmp_path):
    pytest.importorskip("pipeline.sim.engine")
    from stages.cli import main

    root = write_sample_results(tmp_path / "results", lab=False)
    out = root / "cycle1" / "viewer" / "trajectories"
    shutil.rmtree(out)  # drop the sample's synthetic replays
    assert main(["view", str(root), "--prepare", str(out), "--which", "selected", "--sim-seconds", "0.2",
                 "--noisy", "2"]) == 0
    names = sorted(p.name for p in out.glob("c1-r007.*.npz"))
    assert names == ["c1-r007.inverted.trajectory.npz", "c1-r007.noisy00.trajectory.npz",
                     "c1-r007.noisy01.trajectory.npz", "c1-r007.trajectory.npz"]
    cat = build_catalog([root])
    c7 = cat.by_key("c1/c1-r007")
    from pipeline.viewer.scene import body_for_trajectory, load_trajectory

    tr = load_trajectory(c7.trajectories["inverted"])
    with np.load(c7.trajectories["inverted"]) as z:
        assert z["pos"].dtype == np.float32 and z["pos"].shape == (tr.n_frames, c7.design.n_voxels, 3)
    assert tr.body is not None
    body, _, how = body_for_trajectory(c7.design, tr)
    assert how == "body stored in trajectory" and np.array_equal(body, c7.design.body[:, ::-1, ::-1])


def test_cli_prints_url_serves_and_stops_on_ctrl_c(tmp_path):
    """Ctrl-C ends the server: the test waits for the process's own
    "stopped" line and its exit (events), not for a fixed time; the timeouts
    only turn a hang into a failure."""
    import signal
    import subprocess
    import sys

    root = write_sample_results(tmp_path / "results", lab=False)
    proc = subprocess.Popen([sys.executable, "-m", "stages", "view", str(root), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for line in proc.stdout:  # blocks until the CLI says where it serves (or exits)
            if "open http://" in line:
                url = line.split("open ", 1)[1].split()[0]
                break
        assert url and url.startswith("http://127.0.0.1:"), f"no URL printed: {proc.stderr.read()[-2000:]}"
        with urllib.request.urlopen(url, timeout=60) as r:
            assert r.status == 200
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=300)  # until the process exits
        assert "xenoloop view: stopped" in out, out + err[-2000:]
        assert proc.returncode == 0, err[-2000:]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
