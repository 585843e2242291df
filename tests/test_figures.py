"""Figures read as they are meant to: every title lies wholly inside its figure (a long scenario
name or a wide benchmark title is wrapped, not cut off), the tendon curves of the estimation figure
are labelled, and animation frames have the size asked for (``--size WxH``, ``--dpi``)."""

from __future__ import annotations

import pytest
from PIL import Image

import continuum_nav as cn
from continuum_nav import animation, plots
from continuum_nav.bench.summary import RATES_DPI, rates_figure, summarize
from continuum_nav.figure_text import fit_titles, title_artists
from continuum_nav.plots import new_figure

#: A short run whose scenario name is far longer than any figure is wide.
LONG = """
name = "a-scenario-with-a-very-long-name-that-no-figure-title-has-room-for-on-one-line-of-text-at-all"
dt = 0.01
duration = 0.6
[[goals]]
position = [0.05, 0.0, 0.25]
[[obstacles]]
center = [0.07, 0.0, 0.15]
radius = 0.015
"""


@pytest.fixture(scope="module")
def result():
    return cn.simulate(cn.Scenario.from_toml(LONG), seed=1)


def _assert_titles_inside(fig, least: int = 1):
    """Every title's drawn box lies within the figure's (pixels), and there are titles."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    titles = list(title_artists(fig))
    assert len(titles) >= least
    for text in titles:
        box = text.get_window_extent(renderer)
        assert box.x0 >= 0 and box.x1 <= W and box.y0 >= 0 and box.y1 <= H, (text.get_text(), box.bounds, (W, H))
    return titles


@pytest.mark.parametrize("figure", ["snapshot_figure", "clearance_figure", "estimation_figure"])
def test_run_figure_titles_lie_inside_the_figure(result, figure):
    fig = getattr(plots, figure)(result)
    titles = _assert_titles_inside(fig)
    main = fig._suptitle.get_text()
    assert ("\n" in main) == (figure != "estimation_figure")  # wrapped where the figure is narrower than the line
    assert "".join(main.split()) == "".join(f"{result.scenario.name} ({result.method}, seed 1)".split())
    # the title does not run into the panels below it
    renderer = fig.canvas.get_renderer()
    top = fig._suptitle.get_window_extent(renderer)
    for ax in fig.axes:
        if ax.name != "3d" and ax.get_visible():
            assert ax.get_window_extent(renderer).y1 <= top.y0 + 1, (figure, ax.get_title())
    assert len(titles) >= (1 if figure == "clearance_figure" else 2)


def test_a_title_that_fits_is_left_alone():
    fig = new_figure((8.0, 4.0))
    ax = fig.subplots()
    ax.set_title("short")
    fig.suptitle("also short")
    fit_titles(fig)
    assert ax.get_title() == "short" and fig._suptitle.get_text() == "also short"
    # a suptitle placed above the top edge is moved back in
    fig.suptitle("above the top", y=1.08)
    fit_titles(fig)
    _assert_titles_inside(fig, least=2)


def test_benchmark_rates_figure_title_is_not_cut_off():
    """One family, one method: the narrowest figure, whose one-line title used to be cut at both sides."""
    rows = [{"family": "trap", "method": "guarded", "case": "trap-0-0000", "seed": 0, "error": None, "success": True,
             "reached": True, "held": True, "collided": False, "min_clearance": 0.004, "clearance_p5": 0.004,
             "clearance_p50": 0.01, "time_to_goal": 3.0, "path_length": 0.1, "max_length_change": 0.003,
             "mean_length_change": 0.002, "final_tip_error": 0.001, "ticks": 500, "us_per_tick": 50.0}]
    fig = rates_figure(summarize(rows))
    assert fig.dpi == RATES_DPI
    (title,) = [t for t in _assert_titles_inside(fig) if "success" in t.get_text()]
    assert "k of n runs" in title.get_text()


def test_tendon_curves_are_labelled(result):
    fig = plots.estimation_figure(result)
    legend_texts = [t.get_text() for sub in fig.subfigs for lg in sub.legends for t in lg.get_texts()]
    for j, angle in enumerate((0, 120, 240)):
        assert f"tendon {j} ({angle} deg)" in legend_texts
    assert {"true", "estimated"} <= set(legend_texts)
    # every tendon curve carries its own label, and the three tendons of a segment differ in colour
    ax = fig.subfigs[0].axes[0]
    labels = [ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    assert labels == [f"tendon {j} ({a} deg), {kind}" for j, a in enumerate((0, 120, 240)) for kind in ("true", "estimated")]
    colours = {ln.get_label(): ln.get_color() for ln in ax.get_lines()}
    assert len({colours[f"tendon {j} ({a} deg), true"] for j, a in enumerate((0, 120, 240))}) == 3
    assert all(colours[f"tendon {j} ({a} deg), true"] == colours[f"tendon {j} ({a} deg), estimated"]
               for j, a in enumerate((0, 120, 240)))


@pytest.mark.parametrize("size, dpi", [((640, 360), None), ((501, 333), 60.0), ((1920, 1080), None)])
def test_gif_frames_have_the_size_asked_for(result, tmp_path, size, dpi):
    path = tmp_path / "a.gif"
    n = animation.animate(result, path, max_frames=2, size=size, dpi=dpi)
    with Image.open(path) as im:
        assert n == 2 and im.n_frames == 2
        for k in range(im.n_frames):
            im.seek(k)
            assert im.size == size


def test_mp4_frames_are_1920x1080(result, tmp_path):
    if animation.ffmpeg_exe() is None:
        pytest.skip("no ffmpeg")
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    path = tmp_path / "a.mp4"
    assert animation.animate(result, path, max_frames=3, size="1920x1080") == 3
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == (1920, 1080)
    frames = list(reader)
    assert len(frames) == 3 and all(len(f) == 1920 * 1080 * 3 for f in frames)
    with pytest.raises(ValueError, match="even width and height"):
        animation.animate(result, tmp_path / "b.mp4", max_frames=2, size=(641, 360))


def test_dpi_alone_scales_the_cropped_frames(result, tmp_path):
    sizes = []
    for dpi in (80, 160):
        animation.animate(result, tmp_path / f"{dpi}.gif", max_frames=1, dpi=dpi)
        with Image.open(tmp_path / f"{dpi}.gif") as im:
            sizes.append(im.size)
    assert sizes[1][0] == pytest.approx(2 * sizes[0][0], rel=0.08) and sizes[1][1] == pytest.approx(2 * sizes[0][1], rel=0.08)


@pytest.mark.parametrize(
    "size, dpi, word",
    [("12x", None, "--size"), ("0x100", None, "--size"), ("1920x1080x3", None, "--size"), (None, 0.0, "--dpi"),
     (None, float("nan"), "--dpi"), ("200x1080", None, "no room")],
)
def test_bad_sizes_and_dpis_name_the_option(size, dpi, word):
    with pytest.raises(ValueError, match=word):
        animation.cli_options(size, dpi)


def test_cli_run_size_and_dpi(tmp_path):
    typer_testing = pytest.importorskip("typer.testing")
    from continuum_nav.cli import app

    out = tmp_path / "run"
    res = typer_testing.CliRunner().invoke(app, ["run", "paper-fig11-8", "--animate", "--format", "gif", "--size", "400x240",
                                                 "--speed", "16", "--no-mcap", "--quiet", "--out", str(out)])
    assert res.exit_code == 0, res.output
    with Image.open(out / "animation.gif") as im:
        assert im.size == (400, 240)
    bad = typer_testing.CliRunner().invoke(app, ["run", "paper-fig11-8", "--size", "wide", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "--size" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()
