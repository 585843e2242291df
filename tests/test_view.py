"""The browser 3D view (continuum-nav view): live loop, replay, CLI, and the page in Chromium.

The browser tests use a system Chromium (``chromium``, ``chromium-browser`` or ``google-chrome`` on
PATH) with software WebGL; where none exists they are skipped with the reason and how to install
one. .ci/run installs Chromium and sets CONTINUUM_NAV_REQUIRE_BROWSER=1, which makes a missing
browser a failure there.
"""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav.view import geometry
from continuum_nav.view.live import LiveLoop
from continuum_nav.view.replay import ReplayError, bench_cases, load_bench_case, load_run_dir

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------------ geometry


def test_tube_mesh_surrounds_the_backbone_at_the_body_radius():
    robot = cn.Robot([{"length": 0.1, "tendon_offset": 0.01, "radius": 0.012}, {"length": 0.1, "tendon_offset": 0.008, "radius": 0.008}])
    q = np.array([0.004, -0.002, -0.002, -0.003, 0.001, 0.002])
    sig = robot.backbone_sigmas(10)
    poses = robot.pose(q, sig)
    radii = robot.radii[geometry.segment_of(sig, robot.n_segments)]
    tube = geometry.TubeMesh(radii, ring=12)
    v = tube.vertices(poses).astype(np.float64)
    m = sig.size
    assert v.shape == (m * 12 + 2, 3)
    rings = v[: m * 12].reshape(m, 12, 3)
    p = poses[:, :3, 3]
    dist = np.linalg.norm(rings - p[:, None, :], axis=-1)
    np.testing.assert_allclose(dist, np.repeat(radii[:, None], 12, 1), rtol=1e-5)
    # ring points lie in the cross-section (perpendicular to the tangent)
    along = np.einsum("mkc,mc->mk", rings - p[:, None, :], poses[:, :3, 2])
    assert np.abs(along).max() < 1e-6
    assert tube.faces.max() == v.shape[0] - 1 and tube.faces.min() == 0
    # outward winding: each side face's normal points away from the backbone
    f = tube.faces[: (m - 1) * 12 * 2]
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    centre_idx = f[:, 0] // 12
    assert np.all(np.einsum("fc,fc->f", n, (a + b + c) / 3 - p[centre_idx]) > 0)


def test_segment_of_assigns_tips_to_their_own_segment():
    assert geometry.segment_of(np.array([0.0, 0.5, 1.0, 1.01, 2.0, 3.0]), 3).tolist() == [0, 0, 0, 1, 1, 2]


# ------------------------------------------------------------------------------ live loop


def _noiseless(name: str, **sensor) -> cn.Scenario:
    d = cn.scenarios.get(name).to_dict()
    d["sensor"] = {**d["sensor"], "noise": 0.0, **sensor}
    d["estimator"] = {**d["estimator"], "measurement_noise": 1e-6}
    return cn.Scenario.from_dict(d)


@pytest.mark.parametrize("name", ["paper-fig11-10", "cluttered-points"])
def test_live_loop_is_the_core_closed_loop(name):
    """Without sensor noise the chunked live loop reproduces cn.simulate tick for tick: same
    plant, sensing (moving sphere / point sensor), estimator and navigator."""
    sc = _noiseless(name)
    ticks = 250
    res = cn.simulate(sc)
    loop = LiveLoop(sc)
    for chunk in (1, 7, 50, 92, 100):  # chunks of any size give the same loop
        loop.advance(chunk)
    assert loop.tick == ticks
    np.testing.assert_allclose(loop.q, res.q_true[ticks], atol=1e-9)
    t, clearance, tip_error, u = loop.history.arrays()
    np.testing.assert_allclose(t, res.t[:ticks], atol=1e-12)
    np.testing.assert_allclose(u, res.commands[:ticks], atol=1e-9)
    np.testing.assert_allclose(tip_error, res.tip_error[:ticks], atol=1e-9)
    np.testing.assert_allclose(clearance, res.clearance[:ticks], atol=2e-5)
    assert res.ready[:ticks].any() and np.abs(u).max() > 1e-4  # the navigator did act


def test_live_goal_drag_is_followed():
    loop = LiveLoop(cn.scenarios.get("paper-fig11-10"))
    loop.advance(200)
    new_goal = np.array([-0.05, -0.06, 0.25])
    start = float(np.linalg.norm(loop.robot.tips(loop.q)[-1] - new_goal))
    loop.set_goal(new_goal)
    loop.advance(400)
    end = float(np.linalg.norm(loop.robot.tips(loop.q)[-1] - new_goal))
    assert start > 0.05 and end < 0.005
    assert loop.frame().goal.tolist() == new_goal.tolist()


def test_live_goal_follows_the_scenarios_circle_until_dragged():
    sc = cn.scenarios.get("paper-fig11-7")
    res = cn.simulate(sc)
    loop = LiveLoop(sc)
    assert loop.goal_scripted
    loop.advance(800)
    np.testing.assert_array_equal(loop.goal, res.goals[799])
    _, _, tip_error, _ = loop.history.arrays()
    assert np.median(tip_error[-200:]) < 2.0 * np.median(res.tip_error[600:800]) + 1e-3
    loop.set_goal([0.0, 0.05, 0.25])
    loop.advance(10)
    assert not loop.goal_scripted and loop.goal.tolist() == [0.0, 0.05, 0.25]
    loop.follow_scenario_goal()
    loop.advance(1)
    np.testing.assert_array_equal(loop.goal, res.goals[810])


def test_live_obstacle_drag_and_restore():
    loop = LiveLoop(cn.scenarios.get("paper-fig11-10"))
    tip = loop.robot.tips(loop.q)[-1]
    r = loop.obstacle_radii[0]
    loop.place_obstacle(0, tip + np.array([r + 0.03, 0.0, 0.0]))
    loop.advance(1)
    assert loop.frame().spheres[0, :3].tolist() == (tip + np.array([r + 0.03, 0.0, 0.0])).tolist()
    assert 0.0 < loop.clearance < 0.03  # near the tip now (body radius 12 mm)
    loop.restore_obstacles()
    assert np.linalg.norm(loop.spheres_at(loop.tick)[0, :3] - tip) > r + 0.05
    with pytest.raises(ValueError, match="obstacle"):
        loop.place_obstacle(5, [0, 0, 0])


def test_live_sensor_settings_apply_from_the_next_tick():
    loop = LiveLoop(cn.scenarios.get("paper-fig11-7"))
    loop.set_sensor("noise", 0.0)
    q = loop.q.copy()
    loop.advance(1)
    np.testing.assert_allclose(loop.readings, loop.robot.tips(q), atol=1e-15)
    loop.set_sensor("dropout", 1.0)
    loop.advance(3)
    assert np.isnan(loop.readings).all()
    with pytest.raises(ValueError, match="dropout"):
        loop.set_sensor("dropout", 1.5)
    with pytest.raises(ValueError, match="sensor"):
        loop.set_sensor("bogus", 1.0)


def test_live_method_gains_and_estimator_settings():
    loop = LiveLoop(cn.scenarios.get("paper-fig11-10"))
    assert loop.method == "magnetic"
    loop.set_method("electric")
    assert loop.session.navigator["method"] == "electric"
    with pytest.raises(ValueError):
        loop.set_method("gravity")
    assert loop.method == "electric"
    loop.set_gain("gain", 1.5)
    assert loop.session.navigator["gain"] == 1.5 and loop.session.navigator["method"] == "electric"
    with pytest.raises(ValueError):
        loop.set_gain("no_such_gain", 1.0)
    assert "no_such_gain" not in loop.gains
    loop.set_estimator("threshold", 5e-3)
    loop.reset()
    assert loop.tick == 0 and len(loop.history) == 0
    with pytest.raises(ValueError, match="threshold"):
        loop.set_estimator("threshold", -1.0)
    assert loop.estimator["threshold"] == 5e-3


# ------------------------------------------------------------------------------ replay


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from continuum_nav.outputs import write_run

    d = cn.scenarios.get("paper-fig11-10").to_dict()
    d["duration"] = 2.0
    res = cn.simulate(cn.Scenario.from_dict(d))
    out = tmp_path_factory.mktemp("run") / "fig10"
    write_run(res, out, mcap=False)
    return out, res


def test_replay_reads_what_run_wrote(run_dir):
    out, res = run_dir
    rep = load_run_dir(out)
    assert rep.n_ticks == res.n_ticks and rep.method == "magnetic"
    for name in ("t", "q_true", "q_est", "commands", "goals", "spheres", "clearance", "tip_error"):
        np.testing.assert_array_equal(getattr(rep, name), np.asarray(getattr(res, name)), err_msg=name)
    np.testing.assert_array_equal(np.isnan(rep.measurements), np.isnan(res.measurements))
    early, late = rep.frame(0), rep.frame(rep.n_ticks - 1)
    assert early.info is None and not early.ready
    assert late.ready and late.info is not None and late.info["contact"] is not None
    assert rep.frame(10**6).tick == rep.n_ticks - 1


def test_replay_rejects_other_folders(tmp_path):
    with pytest.raises(ReplayError, match="trajectory.parquet"):
        load_run_dir(tmp_path)
    with pytest.raises(ReplayError, match="cases"):
        bench_cases(tmp_path)


def test_bench_case_is_rebuilt_and_resimulated(tmp_path):
    from continuum_nav import bench

    cases = bench.generate("static-clutter", 2, seed=3)
    rows = bench.run_cases(cases, ["magnetic", "electric"], workers=1)
    bench.write_outputs(rows, tmp_path, meta={"families": "static-clutter", "n": 2, "seed": 3}, plots=False)
    found = bench_cases(tmp_path)
    assert [(c.case, c.method) for c in found] == [(r["case"], r["method"]) for r in rows]
    pick = found[-1]
    rep, warning = load_bench_case(tmp_path, pick)
    assert warning is None
    assert rep.n_ticks == pick.ticks and rep.method == pick.method
    assert np.min(rep.clearance) == pytest.approx(pick.min_clearance, abs=1e-12)


def test_bench_viewer_switches_case(tmp_path):
    """The bench picker (server-side controls): choosing another case rebuilds the scene and
    replays that case; the timeline follows."""
    from continuum_nav import bench
    from continuum_nav.view.app import open_bench

    cases = bench.generate("moving", 2, seed=1)
    bench.write_outputs(bench.run_cases(cases, ["magnetic"], workers=1), tmp_path, plots=False)
    v = open_bench(tmp_path, port=0, playing=True)
    try:
        first, first_drawer = v.panel.replay, v.drawer
        for _ in range(5):
            v.render(0.1)
        assert v.panel.tick == 50  # 5 frames of 0.1 s at 1x, dt 0.01 s
        v.panel.case.value = v.panel.case.options[1]
        v.panel.load_button.value = True  # a click
        assert v.panel.replay is not first and v.panel.replay.label == v.panel.case.options[1]
        assert v.panel.tick == 0 and v.panel.message == ""
        v.render(0.1)
        assert v.panel.tick == 10
        assert v.drawer is not first_drawer
    finally:
        v.stop()


def test_live_viewer_controls_reach_the_loop():
    from continuum_nav.view.app import open_live

    v = open_live(cn.scenarios.get("paper-fig11-10"), port=0, playing=False)
    try:
        loop = v.loop
        v.render(0.5)
        assert loop.tick == 0  # paused
        v.panel.method.value = "electric"
        assert loop.method == "electric" and loop.session.navigator["method"] == "electric"
        v.panel._step(25)
        v.render(0.0)
        assert loop.tick == 25
        v.panel._toggle()
        v.render(0.1)  # playing at 1x: 0.1 s of wall-clock time is 10 ticks
        assert loop.tick == 35
        assert "**t** = 0.35 s (tick 35), method **electric**" in v.panel.status.content
    finally:
        v.stop()


# ------------------------------------------------------------------------------ CLI


def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "continuum_nav.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["view", "no-such-scenario"], "unknown scenario 'no-such-scenario'"),
    (["view"], "expected exactly one of"),
    (["view", "paper-fig11-10", "--bench", "."], "expected exactly one of"),
    (["view", "paper-fig11-10", "--method", "gravity"], "--method"),
    (["view", "--bench", "/no/such/dir"], "--bench"),
])
def test_view_bad_input_is_one_line_exit_2(args, needle):
    out = _cli(*args)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("continuum-nav: error:") and needle in lines[0], out.stderr


def test_view_bad_folder_and_bad_file(tmp_path):
    out = _cli("view", str(tmp_path))
    assert out.returncode == 2 and "not a run folder" in out.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("dt = -1\n")
    out = _cli("view", str(bad))
    assert out.returncode == 2 and out.stderr.startswith(f"continuum-nav: error: {bad}") and len(out.stderr.strip().splitlines()) == 1


# ------------------------------------------------------------------------------ in the browser


#: Why a browser test is skipped where no system browser exists, and how to get one.
NO_BROWSER = ("needs a system Chromium for the page tests (none of chromium, chromium-browser, google-chrome "
              "is on PATH): install one, e.g. `apt-get install chromium` (Debian/Ubuntu) or `dnf install chromium` (Fedora)")


def _need_browser():
    from continuum_nav.view.browser import find_chromium

    if find_chromium() is None:
        if os.environ.get("CONTINUUM_NAV_REQUIRE_BROWSER") == "1":
            pytest.fail(f"{NO_BROWSER} (CONTINUUM_NAV_REQUIRE_BROWSER=1: a missing browser is a failure)")
        pytest.skip(NO_BROWSER)


def _hue_mask(png: bytes, rgb, region, tol_deg=12.0, min_sat=0.35):
    """Pixels of the region (x0, y0, x1, y1) whose hue is within tol of rgb's (shading changes
    brightness, not hue), saturated enough not to be grey."""
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.float64) / 255.0
    x0, y0, x1, y1 = region
    img = img[y0:y1, x0:x1]
    mx, mn = img.max(-1), img.min(-1)
    sat = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1e-9), 0)

    def hue(a):
        r, g, b = a[..., 0], a[..., 1], a[..., 2]
        return (np.degrees(np.arctan2(np.sqrt(3) * (g - b), 2 * r - g - b)) + 360) % 360

    want = hue(np.asarray(rgb, dtype=np.float64) / 255.0)
    d = np.abs((hue(img) - want + 180) % 360 - 180)
    return (d < tol_deg) & (sat > min_sat) & (mx > 0.2)


class _Served:
    """``continuum-nav view ...`` in a subprocess on a free port; .url once it serves."""

    def __init__(self, *args):
        self.proc = subprocess.Popen([sys.executable, "-m", "continuum_nav.cli", "view", *args, "--port", "0"],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()
        deadline = time.time() + 60
        self.url = None
        while self.url is None:
            for ln in list(self.lines):
                m = re.search(r"serving (http://127\.0\.0\.1:\d+)", ln)
                if m:
                    self.url = m.group(1)
            if self.proc.poll() is not None or time.time() > deadline:
                raise AssertionError(f"viewer did not start: {self.lines} {self.proc.stderr.read() if self.proc.stderr else ''}")
            time.sleep(0.1)

    def _read(self):
        for ln in self.proc.stdout:
            self.lines.append(ln)

    def interrupt(self, timeout=20):
        self.proc.send_signal(signal.SIGINT)
        rc = self.proc.wait(timeout)
        self._t.join(5)
        return rc

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


def _canvas(png: bytes):
    """The 3D area: left of the control panel, below the notification toasts."""
    from PIL import Image

    w, h = Image.open(io.BytesIO(png)).size
    return (0, 170, w - 360, h)


def test_page_draws_robot_and_obstacle_and_stops_on_ctrl_c(tmp_path):
    _need_browser()
    from continuum_nav.view.browser import screenshot
    from continuum_nav.view.scene import BODY, OBSTACLE

    served = _Served("paper-fig11-10", "--paused")
    try:
        # On a loaded machine the scene can still be arriving over the websocket when the
        # screenshot's virtual-time budget ends: take it again (at most 3 times) before judging.
        for _attempt in range(3):
            shot = screenshot(served.url, tmp_path / "live.png", size=(1000, 700))
            png = shot.read_bytes()
            region = _canvas(png)
            body = _hue_mask(png, BODY, region)
            obstacle = _hue_mask(png, OBSTACLE, region)
            if body.sum() > 500 and obstacle.sum() > 500:
                break
        assert body.sum() > 500, f"robot pixels: {body.sum()}"
        assert obstacle.sum() > 500, f"obstacle pixels: {obstacle.sum()}"
        # two objects, side by side in the picture (not one blob of both colours)
        bx, ox = np.nonzero(body)[1].mean(), np.nonzero(obstacle)[1].mean()
        assert ox < bx  # the sphere starts on the -x side of the body
        assert served.interrupt() == 0
        assert any("stopped" in ln for ln in served.lines), served.lines
    finally:
        served.kill()


def test_clicking_step_moves_the_robot_in_the_page(tmp_path):
    _need_browser()
    from continuum_nav.view.browser import Page
    from continuum_nav.view.scene import BODY

    served = _Served("paper-fig11-10", "--paused")
    try:
        with Page(size=(1000, 700)) as page:
            page.open(served.url)
            page.wait_for_text("Step 1 s", timeout=60)
            page.wait_for_text("t = 0.00 s", timeout=30)
            time.sleep(2.0)
            before = page.screenshot(tmp_path / "before.png")
            for k in (1, 2, 3):  # one click at a time, as a person would (each steps 1 s)
                page.click_button("Step 1 s")
                page.wait_for_text(f"t = {k}.00 s", timeout=30)
            page.wait_for_text("estimator: ready", timeout=10)
            time.sleep(2.0)
            after = page.screenshot(tmp_path / "after.png")
        region = _canvas(before)
        a, b = _hue_mask(before, BODY, region), _hue_mask(after, BODY, region)
        assert a.sum() > 500 and b.sum() > 500
        moved = (a ^ b).sum()
        assert moved > 0.3 * a.sum(), f"body pixels changed: {moved} of {a.sum()}"
    finally:
        served.kill()


def test_page_replays_a_run_folder(run_dir, tmp_path):
    _need_browser()
    from continuum_nav.view.browser import screenshot
    from continuum_nav.view.scene import BODY, OBSTACLE

    out, _ = run_dir
    served = _Served(str(out), "--paused")
    try:
        png = screenshot(served.url, tmp_path / "replay.png", size=(1000, 700)).read_bytes()
        region = _canvas(png)
        assert _hue_mask(png, BODY, region).sum() > 500
        assert _hue_mask(png, OBSTACLE, region).sum() > 500
    finally:
        served.kill()


def test_browser_tests_skip_with_how_to_install_where_no_browser(monkeypatch):
    """No system browser: the page tests are skipped, and the reason says how to install one; with
    CONTINUUM_NAV_REQUIRE_BROWSER=1 (.ci/run) a missing browser is a failure instead."""
    import continuum_nav.view.browser as browser

    monkeypatch.setattr(browser, "find_chromium", lambda: None)
    monkeypatch.delenv("CONTINUUM_NAV_REQUIRE_BROWSER", raising=False)
    with pytest.raises(pytest.skip.Exception) as skipped:
        _need_browser()
    assert str(skipped.value) == NO_BROWSER and "apt-get install chromium" in NO_BROWSER
    monkeypatch.setenv("CONTINUUM_NAV_REQUIRE_BROWSER", "1")
    with pytest.raises(pytest.fail.Exception) as failed:
        _need_browser()
    assert NO_BROWSER in str(failed.value)
