"""Outputs of a run: trajectory table, figures, GIF, MCAP and the crash-safe output folder."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

import continuum_nav as cn
from continuum_nav import animation, mcaplog, outputs, plots, trajectory

#: A short run (100 ticks) with a static and a moving sphere and tip readings that go missing.
TINY = """
name = "tiny"
description = "a short test run"
dt = 0.01
duration = 1.0
seed = 7

[sensor]
dropout = 0.2

[[goals]]
position = [0.05, 0.0, 0.25]

[[obstacles]]
center = [0.07, 0.0, 0.15]
radius = 0.015

[[obstacles]]
center = [-0.06, 0.03, 0.2]
radius = 0.01
sinusoid = { amplitude = [0.0, 0.01, 0.0], period = 0.5 }
"""

SEED = 3
#: Metrics that measure the machine, not the run.
TIMING_METRICS = {"us_per_tick", "estimator_us_per_tick", "navigator_us_per_tick"}


@pytest.fixture(scope="module")
def scenario():
    return cn.Scenario.from_toml(TINY)


@pytest.fixture(scope="module")
def result(scenario):
    return cn.simulate(scenario, seed=SEED)


def _expected_columns(n: int, k: int) -> list[str]:
    cols = ["t"]
    for p in ("q_true", "q_est", "u"):
        cols += [f"{p}_{j}" for j in range(3 * n)]
    for p in ("tip_true", "tip_est", "meas"):
        cols += [f"{p}_{i}_{a}" for i in range(n) for a in "xyz"]
    cols += [f"goal_{a}" for a in "xyz"]
    cols += [f"sphere_{s}_{a}" for s in range(k) for a in "xyzr"]
    return cols + ["clearance", "tip_error", "ready", "active_segments"]


def _normalised(metrics: dict) -> dict:
    return json.loads(json.dumps(outputs.json_safe(metrics), allow_nan=False))


def test_fixture_run_has_what_the_tests_need(result):
    assert 90 <= result.n_ticks <= 101
    assert result.spheres.shape[1] == 2
    assert np.isnan(result.measurements).any(), "the tests want some missing tip readings"


# ------------------------------------------------------------------------------- trajectory


@pytest.mark.parametrize("suffix", ["parquet", "csv"])
def test_trajectory_columns_and_rows_round_trip(result, tmp_path, suffix):
    path = trajectory.write_trajectory(result, tmp_path / f"trajectory.{suffix}")
    cols = trajectory.read_trajectory(path)
    n, k, T = result.robot.n_segments, result.spheres.shape[1], result.n_ticks
    assert list(cols) == _expected_columns(n, k)
    assert all(len(v) == T for v in cols.values())
    exact = suffix == "parquet"
    check = np.testing.assert_array_equal if exact else (lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-12, atol=0))
    check(cols["t"], result.t)
    check(np.stack([cols[f"q_true_{j}"] for j in range(3 * n)], axis=1), result.q_true)
    check(np.stack([cols[f"q_est_{j}"] for j in range(3 * n)], axis=1), result.q_est)
    check(np.stack([cols[f"u_{j}"] for j in range(3 * n)], axis=1), result.commands)
    for i in range(n):
        for c, a in enumerate("xyz"):
            check(cols[f"tip_true_{i}_{a}"], result.tips_true[:, i, c])
            check(cols[f"tip_est_{i}_{a}"], result.tips_est[:, i, c])
            check(cols[f"meas_{i}_{a}"], result.measurements[:, i, c])  # NaN where missing
    for s in range(k):
        for c, a in enumerate("xyzr"):
            check(cols[f"sphere_{s}_{a}"], result.spheres[:, s, c])
    check(np.stack([cols[f"goal_{a}"] for a in "xyz"], axis=1), result.goals)
    check(cols["clearance"], result.clearance)
    check(cols["tip_error"], result.tip_error)
    assert cols["ready"].dtype == bool
    np.testing.assert_array_equal(cols["ready"], result.ready)
    np.testing.assert_array_equal(cols["active_segments"], result.active_segments)
    # the moving sphere really moves in the table
    assert np.ptp(cols["sphere_1_y"]) > 1e-3


def test_trajectory_metadata(result, tmp_path):
    path = trajectory.write_trajectory(result, tmp_path / "t.parquet")
    meta = trajectory.read_trajectory_metadata(path)
    assert meta["scenario"] == "tiny" and meta["seed"] == SEED and meta["method"] == result.method
    assert meta["n_segments"] == result.robot.n_segments and meta["n_spheres"] == 2
    assert cn.Scenario.from_toml(meta["scenario_toml"]).to_dict() == result.scenario.to_dict()


# -------------------------------------------------------------------------------------- MCAP


@pytest.mark.parametrize("every", [1, 3])
def test_mcap_round_trips_with_topics_and_counts(result, tmp_path, every):
    path = tmp_path / "run.mcap"
    counts = mcaplog.write_mcap(result, path, every=every)
    n, T = result.robot.n_segments, result.n_ticks
    sel = np.arange(0, T, every)
    per_tick = math.ceil(T / every)
    main_topics = ["/backbone/true", "/backbone/estimated", "/obstacles", "/goal",
                   "/tendons/true", "/tendons/estimated", "/tendons/command"]
    present = np.all(np.isfinite(result.measurements[sel]), axis=2)  # (len(sel), N)
    expected = {topic: per_tick for topic in main_topics}
    expected.update({f"/tip_sensor/seg{i}": int(present[:, i].sum()) for i in range(n)})
    expected["/clearance"] = int(np.isfinite(result.clearance[sel]).sum())
    expected["/tip_error"] = per_tick
    expected.update({f"/tendon_rate/seg{i}_tendon{j}": per_tick for i in range(n) for j in range(3)})
    expected["/tf"] = per_tick
    expected["/tf_static"] = 1
    assert set(expected) == set(mcaplog.topics_for(n))
    assert counts == expected
    assert any(v < per_tick for k, v in expected.items() if k.startswith("/tip_sensor"))

    summary = mcaplog.read_mcap_summary(path)
    assert summary["profile"] == "ros2"
    assert {k: v for k, v in summary["counts"].items() if v} == {k: v for k, v in expected.items() if v}
    assert summary["schemas"]["/backbone/true"] == "visualization_msgs/msg/MarkerArray"
    assert summary["schemas"]["/tendons/command"] == "sensor_msgs/msg/JointState"
    assert summary["schemas"]["/tip_sensor/seg0"] == "geometry_msgs/msg/PointStamped"
    assert summary["schemas"]["/clearance"] == "std_msgs/msg/Float64"
    assert summary["schemas"]["/tendon_rate/seg1_tendon2"] == "std_msgs/msg/Float64"
    assert summary["schemas"]["/tf"] == "tf2_msgs/msg/TFMessage"
    assert summary["tf"] == {"base": "world", "seg0": "base"} | {f"seg{i}": f"seg{i - 1}" for i in range(1, n)}
    assert summary["start_time"] == 0
    assert summary["end_time"] == round(result.t[sel[-1]] * 1e9)

    first = summary["first"]
    true_bb = first["/backbone/true"].markers
    assert len(true_bb) == n
    assert all(m.type == 4 and m.header.frame_id == "world" for m in true_bb)  # LINE_STRIP
    pts = np.array([[p.x, p.y, p.z] for m in true_bb for p in m.points])
    pps = plots.POINTS_PER_SEGMENT
    bb = np.asarray(result.robot.backbone(result.q_true[0], points_per_segment=pps))
    expected_pts = np.concatenate([bb[i * pps:(i + 1) * pps + 1] for i in range(n)])
    np.testing.assert_allclose(pts, expected_pts, atol=1e-12)
    obstacles = first["/obstacles"].markers
    assert len(obstacles) == 2 and all(m.type == 2 for m in obstacles)  # SPHERE
    np.testing.assert_allclose([obstacles[0].pose.position.x, obstacles[0].scale.x],
                               [result.spheres[0, 0, 0], 2 * result.spheres[0, 0, 3]])
    goal = first["/goal"].markers[0]
    np.testing.assert_allclose([goal.pose.position.x, goal.pose.position.y, goal.pose.position.z], result.goals[0])
    js = first["/tendons/true"]
    assert js.name == [f"seg{i}_tendon{j}" for i in range(n) for j in range(3)]
    np.testing.assert_allclose(js.position, result.q_true[0])
    np.testing.assert_allclose(first["/tendons/estimated"].position, result.q_est[0])
    np.testing.assert_allclose(first["/tendons/command"].velocity, result.commands[0])
    k0 = int(sel[np.argmax(present[:, 0])])
    p0 = first["/tip_sensor/seg0"]
    np.testing.assert_allclose([p0.point.x, p0.point.y, p0.point.z], result.measurements[k0, 0])
    assert p0.header.stamp.sec * 10**9 + p0.header.stamp.nanosec == round(result.t[k0] * 1e9)
    assert first["/clearance"].data == result.clearance[0] and first["/tip_error"].data == result.tip_error[0]
    assert first["/tendon_rate/seg1_tendon2"].data == result.commands[0, 5]


def test_mcap_scalar_topics_and_tf_over_time(result, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from scipy.spatial.transform import Rotation

    path = tmp_path / "run.mcap"
    mcaplog.write_mcap(result, path, every=7)
    sel = np.arange(0, result.n_ticks, 7)
    got: dict[str, list] = {}
    with open(path, "rb") as f:
        for _, ch, msg, dec in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/clearance", "/tip_error", "/tendon_rate/seg0_tendon1", "/tf"]):
            got.setdefault(ch.topic, []).append((msg.log_time, dec))
    stamps = [round(t * 1e9) for t in result.t[sel]]
    assert [ns for ns, _ in got["/tip_error"]] == stamps
    np.testing.assert_array_equal([m.data for _, m in got["/tip_error"]], result.tip_error[sel])
    np.testing.assert_array_equal([m.data for _, m in got["/clearance"]], result.clearance[sel])
    np.testing.assert_array_equal([m.data for _, m in got["/tendon_rate/seg0_tendon1"]], result.commands[sel, 1])

    # chaining base -> seg0 -> ... gives the segment tips (robot.tips) with z along the backbone
    # tangent (robot.tangent), independent kinematics calls; the quaternions match scipy's
    robot, n = result.robot, result.robot.n_segments
    for (ns, msg), k in zip(got["/tf"], sel):
        T = np.eye(4)
        for i, tr in enumerate(msg.transforms):
            assert (tr.header.frame_id, tr.child_frame_id) == mcaplog.frame_names(n)[i]
            q = [tr.transform.rotation.x, tr.transform.rotation.y, tr.transform.rotation.z, tr.transform.rotation.w]
            step = np.eye(4)
            step[:3, :3] = Rotation.from_quat(q).as_matrix()
            step[:3, 3] = [tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z]
            T = T @ step
            np.testing.assert_allclose(T[:3, 3], robot.tips(result.q_true[k])[i], atol=1e-12)
            np.testing.assert_allclose(T[:3, 2], robot.tangent(result.q_true[k], float(i + 1)), atol=1e-9)


def test_quaternions_match_scipy():
    from scipy.spatial.transform import Rotation

    rots = Rotation.random(500, random_state=1)
    extra = Rotation.from_rotvec([[np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [0, 0, 0], [1e-9, 0, 0]])
    mats = np.concatenate([rots.as_matrix(), extra.as_matrix()])
    want = Rotation.from_matrix(mats).as_quat()
    want = np.where(want[:, 3:4] < 0, -want, want)
    got = mcaplog.quaternions(mats)
    # q and -q are the same rotation (w = 0 cases): compare up to sign
    assert np.all(np.minimum(np.abs(got - want).max(axis=1), np.abs(got + want).max(axis=1)) < 1e-12)


def test_mcap_schema_text_is_the_concatenated_ros2_format():
    text = mcaplog.SCHEMAS["visualization_msgs/msg/MarkerArray"]
    assert text.startswith("Marker[] markers\n")
    for dep in ("visualization_msgs/Marker", "std_msgs/Header", "geometry_msgs/Pose", "std_msgs/ColorRGBA",
                "builtin_interfaces/Duration", "sensor_msgs/CompressedImage", "visualization_msgs/MeshFile"):
        assert f"{'=' * 80}\nMSG: {dep}\n" in text
    assert "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec" in mcaplog.SCHEMAS["sensor_msgs/msg/JointState"]


# ------------------------------------------------------------------------ figures and GIF


def test_figures_draw_and_save(result, tmp_path):
    fig = plots.snapshot_figure(result, path=tmp_path / "s.png")
    assert sum(ax.name == "3d" for ax in fig.axes) == 4
    fig = plots.snapshot_figure(result, times=[0.0, 0.5])
    assert sum(ax.name == "3d" for ax in fig.axes) == 2
    plots.clearance_figure(result, path=tmp_path / "c.png")
    plots.estimation_figure(result, path=tmp_path / "e.png")
    for name in ("s", "c", "e"):
        with Image.open(tmp_path / f"{name}.png") as im:
            assert im.format == "PNG" and im.size[0] > 200


def _fake_run(T: int = 101, dt: float = 0.01, kmin: int = 37, jump: int = 60, ttg: float | None = 0.8):
    """A result-shaped stand-in with known events: the clearance minimum at tick ``kmin``, the goal
    jumping 5 cm at tick ``jump``, the goal reached at ``ttg`` [s]."""
    from types import SimpleNamespace

    t = np.arange(T) * dt
    clearance = 0.02 + np.abs(np.arange(T) - kmin) * 1e-4
    goals = np.tile([0.05, 0.0, 0.25], (T, 1))
    if jump is not None:
        goals[jump:] = [0.0, 0.05, 0.25]
    return SimpleNamespace(t=t, clearance=clearance, goals=goals, scenario=None,
                           metrics={"time_to_goal": ttg})


def test_snapshot_instants_come_from_the_events():
    events = plots.snapshot_events(_fake_run())
    assert [k for k, _ in events] == [0, 37, 60, 80, 100]
    labels = dict(events)
    assert labels[0] == "start" and labels[100] == "end" and labels[60] == "goal switch"
    assert labels[37] == "closest approach (20.0 mm)" and labels[80] == "goal reached"
    # events closer than 1.5 % of the run merge into one panel, labels joined
    merged = plots.snapshot_events(_fake_run(kmin=60))
    assert merged == [(0, "start"), (60, "closest approach (20.0 mm), goal switch"), (80, "goal reached"), (100, "end")]
    near = plots.snapshot_events(_fake_run(kmin=61))  # 1 tick = 1 % of the run apart: merged too
    assert [k for k, _ in near] == [0, 61, 80, 100]
    # no obstacles, no switch, never reached: start and end topped up to 4 with the middles of gaps
    bare = _fake_run(jump=None, ttg=None)
    bare.clearance = np.full(101, np.inf)
    ticks = [k for k, _ in plots.snapshot_events(bare)]
    assert ticks == [0, 25, 50, 100]
    assert plots.snapshot_events(_fake_run(), max_instants=3) == [(0, "start"), (37, "closest approach (20.0 mm)"),
                                                                 (100, "end")]


def test_snapshot_figure_titles_name_the_events(result):
    fig = plots.snapshot_figure(result)
    titles = [ax.get_title() for ax in fig.axes if ax.name == "3d"]
    kmin = int(np.argmin(result.clearance))
    assert any(f"t = {result.t[kmin]:.2f} s\nclosest approach" in s for s in titles), titles
    assert titles[0].endswith("start") and titles[-1].endswith("end")


def test_scene_legend_styles_are_distinct():
    handles = plots.scene_legend_handles(plots.segment_colors(3))
    styles = [(h.get_color(), h.get_linestyle(), h.get_marker(), h.get_markerfacecolor()) for h in handles]
    assert len(set(styles)) == len(styles)
    goal = next(h for h in handles if h.get_label() == "goal")
    assert goal.get_color() not in plots.segment_colors(3)


def test_benchmark_bars_write_counts_on_zero_and_tiny_bars():
    from continuum_nav.bench.summary import rates_figure

    base = {"n": 200, "errors": 0}
    summary = [
        base | {"family": "wall", "method": "guarded", "successes": 200, "success_pct": 100.0, "collisions": 0, "collision_pct": 0.0},
        base | {"family": "wall", "method": "none", "successes": 1, "success_pct": 0.5, "collisions": 120, "collision_pct": 60.0},
    ]
    fig = rates_figure(summary)
    texts = sorted(t.get_text() for ax in fig.axes for t in ax.texts)
    assert texts == ["0/200", "1/200"]
    legend = fig.legends[0]
    assert [t.get_text() for t in legend.get_texts()] == ["guarded", "none"]
    # the legend is outside both panels: its box does not meet either axes box
    fig.canvas.draw()
    box = legend.get_window_extent()
    assert all(not box.overlaps(ax.get_window_extent()) for ax in fig.axes)


def test_animation_is_real_time_with_fps_and_speed(result, tmp_path):
    duration = float(result.t[-1] - result.t[0])  # 0.99 s of run time
    n = animation.animate(result, tmp_path / "a.gif", fps=10)
    assert n == math.floor(duration / 0.1 + 1e-9) + 1
    with Image.open(tmp_path / "a.gif") as im:
        assert im.format == "GIF" and im.n_frames == n
        assert im.info["duration"] == 100
        # the frames span the run at playback speed 1: (n - 1) delays = the run's duration
        assert abs((n - 1) * im.info["duration"] / 1000 - duration) < 0.1
    n2 = animation.animate(result, tmp_path / "b.gif", fps=10, speed=2.0)
    assert n2 == math.floor(duration / 0.2 + 1e-9) + 1
    with Image.open(tmp_path / "b.gif") as im:
        assert im.n_frames == n2 and im.info["duration"] == 100


def test_frame_plan_real_time_rounding_and_cap():
    t = np.arange(2501) * 0.01  # 25 s
    idx, fps = animation.frame_plan(t, 10, 1.0, gif=True)
    assert fps == 10 and len(idx) == 251 and np.array_equal(idx, np.arange(0, 2501, 10))
    idx, fps = animation.frame_plan(t, 15, 1.0, gif=True)  # 6.67 cs -> 7 cs, frames follow the delay
    assert fps == pytest.approx(100 / 7) and np.allclose(t[idx][1:] - t[idx][:-1], 0.07, atol=0.006)
    idx, fps = animation.frame_plan(t, 25, 2.0)  # MP4: exact rate, 0.08 s of run per frame
    assert fps == 25 and len(idx) == 313 and t[idx[-1]] == pytest.approx(24.96)
    idx, fps = animation.frame_plan(t, 25, 1.0, max_frames=101, gif=True)  # capped: lower rate, same speed
    assert len(idx) <= 101 and fps == 4 and (len(idx) - 1) / fps == pytest.approx(25.0)
    assert np.all(np.diff(idx) > 0) and idx[0] == 0
    for kw in ({"fps": 0}, {"fps": float("nan")}, {"speed": -1}, {"max_frames": 0}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            animation.frame_plan(t, **({"fps": 10} | kw))


def test_animation_frames_are_cropped_to_the_content(result, tmp_path):
    animation.animate(result, tmp_path / "a.gif", fps=10, height=5.0, dpi=80)
    with Image.open(tmp_path / "a.gif") as im:
        w, h = im.size
        rgb = np.asarray(im.convert("RGB"))
    assert h < 5.0 * 80 and w < (5.0 * 1.2 + 1.9) * 80
    ink = np.any(rgb < 235, axis=2)
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    # at most the 6 px pad (+1 for anti-aliasing) of white on every side
    assert rows[0] <= 7 and h - 1 - rows[-1] <= 7 and cols[0] <= 7 and w - 1 - cols[-1] <= 7


def test_animation_format_selection(monkeypatch, result, tmp_path):
    assert animation.choose_format("auto", ffmpeg=None) == "gif"
    assert animation.choose_format("auto", ffmpeg="/usr/bin/ffmpeg") == "mp4"
    assert animation.choose_format("GIF", ffmpeg="/usr/bin/ffmpeg") == "gif"
    assert animation.choose_format("mp4", ffmpeg="/usr/bin/ffmpeg") == "mp4"
    with pytest.raises(ValueError, match="mp4 needs ffmpeg"):
        animation.choose_format("mp4", ffmpeg=None)
    with pytest.raises(ValueError, match="format: expected one of auto, gif, mp4"):
        animation.choose_format("avi")
    monkeypatch.setattr(animation.shutil, "which", lambda name: None)
    monkeypatch.setitem(__import__("sys").modules, "imageio_ffmpeg", None)  # import fails
    assert animation.ffmpeg_exe() is None and animation.choose_format() == "gif"
    with pytest.raises(ValueError, match="mp4 needs ffmpeg"):
        animation.animate(result, tmp_path / "a.mp4")
    with pytest.raises(ValueError, match="path: expected a .gif or .mp4"):
        animation.animate(result, tmp_path / "a.avi")
    monkeypatch.setattr(animation.shutil, "which", lambda name: "/somewhere/ffmpeg")
    assert animation.ffmpeg_exe() == "/somewhere/ffmpeg" and animation.choose_format() == "mp4"
    assert outputs.planned_outputs(animate=True, animation_format="auto")[-2:] == ["video", "mcap"]
    assert "video" not in outputs.planned_outputs(animate=True) and "animation" in outputs.planned_outputs(animate=True)


def test_a_failing_ffmpeg_is_one_clear_error(result, tmp_path, monkeypatch):
    fake = tmp_path / "ffmpeg"
    fake.write_text("#!/bin/sh\necho 'Unknown encoder libx264' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(animation, "ffmpeg_exe", lambda: str(fake))
    with pytest.raises(RuntimeError, match=r"ffmpeg failed writing .*a\.mp4 \(Unknown encoder libx264\)"):
        animation.animate(result, tmp_path / "a.mp4", fps=5)


@pytest.mark.skipif(animation.ffmpeg_exe() is None, reason="no ffmpeg (install the [video] extra: imageio-ffmpeg)")
def test_mp4_encodes_real_time_frames(result, tmp_path):
    n = animation.animate(result, tmp_path / "a.mp4", fps=20)
    duration = float(result.t[-1] - result.t[0])
    assert n == math.floor(duration * 20 + 1e-9) + 1
    import imageio_ffmpeg

    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "a.mp4"))
    assert frames == n and secs == pytest.approx(n / 20, abs=0.06)
    assert (tmp_path / "a.mp4").read_bytes()[4:8] == b"ftyp"


def test_frame_indices_spread_evenly():
    idx = animation.frame_indices(100, 12)
    assert idx[0] == 0 and idx[-1] == 99 and len(idx) == 12 and np.all(np.diff(idx) > 0)
    np.testing.assert_array_equal(animation.frame_indices(5, 100), np.arange(5))


# ------------------------------------------------------------------------------ write_run


def test_write_run_writes_everything_and_metrics_match_a_fresh_run(scenario, result, tmp_path):
    out = tmp_path / "runs" / "tiny"
    steps = []
    files = outputs.write_run(result, out, animate=True, progress=lambda d, i, n: steps.append((i, n)),
                              animation_options={"fps": 20})
    expected = {k: v for k, v in outputs.OUTPUT_FILES.items() if k != "video"}  # GIF by default
    assert set(files) == set(expected)
    assert sorted(p.name for p in out.iterdir()) == sorted(expected.values())
    assert all(files[k] == out.absolute() / v for k, v in expected.items())
    assert steps[-1] == (len(files), len(files))
    assert sorted(p.name for p in out.parent.iterdir()) == ["tiny"]  # no partial folders left

    written = json.loads((out / "metrics.json").read_text())
    fresh = _normalised(cn.simulate(scenario, seed=SEED).metrics)
    assert set(written) == set(fresh)
    assert {k: v for k, v in written.items() if k not in TIMING_METRICS} == {
        k: v for k, v in fresh.items() if k not in TIMING_METRICS}
    assert written == _normalised(result.metrics)

    back = cn.Scenario.from_toml((out / "scenario.toml").read_text())
    assert back.to_dict() == result.scenario.to_dict()
    assert len(trajectory.read_trajectory(out / "trajectory.parquet")["t"]) == result.n_ticks
    with Image.open(out / "animation.gif") as im:
        assert im.n_frames == math.floor((result.t[-1] - result.t[0]) * 20 + 1e-9) + 1 and im.info["duration"] == 50
    assert mcaplog.read_mcap_summary(out / "run.mcap")["counts"]["/goal"] == result.n_ticks


def test_write_run_options_and_replacing_an_old_folder(result, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "stale.txt").write_text("from an older run")
    files = outputs.write_run(result, out, animate=False, mcap=False)
    assert "animation" not in files and "mcap" not in files
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(v for k, v in outputs.OUTPUT_FILES.items() if k not in ("animation", "video", "mcap"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_a_failing_writer_leaves_no_output_folder(result, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(plots, "estimation_figure", boom)
    out = tmp_path / "fails"
    with pytest.raises(RuntimeError, match="disk on fire"):
        outputs.write_run(result, out)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []

    # an existing complete output survives a failed rewrite untouched
    monkeypatch.undo()
    outputs.write_run(result, out, mcap=False)
    before = sorted(p.name for p in out.iterdir())
    monkeypatch.setattr(mcaplog, "write_mcap", boom)
    with pytest.raises(RuntimeError):
        outputs.write_run(result, out)
    assert sorted(p.name for p in out.iterdir()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fails"]


def test_json_safe():
    data = {"a": np.float64(1.5), "b": np.int64(3), "c": np.bool_(True), "d": math.inf, "e": [np.nan, 2.0],
            "f": np.array([1, 2]), 3: None}
    assert outputs.json_safe(data) == {"a": 1.5, "b": 3, "c": True, "d": None, "e": [None, 2.0], "f": [1, 2], "3": None}
    json.dumps(outputs.json_safe(data), allow_nan=False)
