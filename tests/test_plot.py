"""Tests for quatanim.plot and ``quatanim plot``: valid images, unchanged data path, missing matplotlib."""

from __future__ import annotations

import hashlib
import os
import shutil
import struct
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from quatanim import plot as plot_module
from quatanim.errors import InputError, QuatanimError
from quatanim.plot import (DEFAULTS, KEY_MARKERS, SAMPLES_PER_INTERVAL, angular_speed, compute, compute_overlay,
                           figure, plot_diff, plot_overlay, plot_track, select_track)
from quatanim.track import Asset, Clip, Track

from mocap_sample import five_keys_csv, mocap_bvh
from quat_helpers import hamilton, relative_angle_deg

SAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "samples")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def resample():
    """quatanim.resample (sampling goes through it). Imported, not importorskip'ed: a broken
    resample module must fail these tests, not skip them."""
    import quatanim.resample

    return quatanim.resample


def about_z(degrees):
    half = np.radians(np.asarray(degrees, dtype=float)) / 2
    return np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=-1)


def uneven_track():
    """Keys about z: 90° in the first second, then 10° per second (speeds 90 and 10 °/s)."""
    return Track("hip", "rotation", [0.0, 1.0, 2.0, 3.0], about_z([0, 90, 100, 110]), where="hip.csv")


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_SIGNATURE
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13
    return struct.unpack(">II", data[16:24])


def digest(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


# --------------------------------------------------------------------------- images


def test_png_is_valid_and_of_the_default_size(tmp_path, resample):
    output = tmp_path / "curves.png"
    plot_track(uneven_track(), str(output))
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], DEFAULTS["height"])
    assert [p.name for p in tmp_path.iterdir()] == ["curves.png"]  # no temporary file left


def test_png_size_follows_width_and_height(tmp_path, resample):
    output = tmp_path / "small.PNG"
    plot_track(uneven_track(), str(output), width=640, height=480)
    assert png_size(output.read_bytes()) == (640, 480)


def test_svg_is_valid_xml_of_the_expected_size(tmp_path, resample):
    output = tmp_path / "curves.svg"
    plot_track(uneven_track(), str(output), methods=("slerp",))
    root = ElementTree.parse(output).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    points = 72 / DEFAULTS["dpi"]
    assert root.get("width") == f"{DEFAULTS['width'] * points:g}pt"
    assert root.get("height") == f"{DEFAULTS['height'] * points:g}pt"


def test_unknown_suffix_is_refused_before_writing(tmp_path):
    with pytest.raises(InputError, match=r"expected a file name ending in \.png or \.svg"):
        plot_track(uneven_track(), str(tmp_path / "curves.jpg"))
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- the data path


def test_plot_draws_the_library_curves_and_leaves_the_input_alone(tmp_path, resample):
    from quatanim.io import load

    sample_tracks = resample.sample_tracks

    source = tmp_path / "walk_cycle.csv"
    shutil.copy(os.path.join(SAMPLES, "walk_cycle.csv"), source)
    before = digest(source)
    asset = load(str(source))
    _, track = select_track(asset)
    keys_before = track.values.copy()
    data = plot_track(track, str(tmp_path / "walk.png"), methods=("slerp", "squad"), inputs=[str(source)])
    assert digest(source) == before
    np.testing.assert_array_equal(track.values, keys_before)
    # The grid: every key interval split into the same number of equal steps, every key on it.
    intervals = track.times.size - 1
    steps = max(SAMPLES_PER_INTERVAL, -(-DEFAULTS["samples"] // intervals))
    expected_grid = np.append((track.times[:-1, None] + np.diff(track.times)[:, None] * np.arange(steps) / steps)
                              .ravel(), track.times[-1])
    for method in ("slerp", "squad"):
        series = data.by_label(method)
        np.testing.assert_allclose(series.times, expected_grid, rtol=0, atol=1e-12)
        assert np.all(np.isin(track.times, series.times))
        expected = sample_tracks([track.times], [track.values], series.times, method=method)[:, 0]
        np.testing.assert_allclose(series.quats, expected, rtol=0, atol=1e-12)
    # What is drawn is those arrays: the first panel's lines are the curves' components.
    fig = figure(data)
    lines = fig.axes[0].get_lines()
    np.testing.assert_array_equal(lines[0].get_ydata(), data.by_label("slerp").quats[:, 0])
    np.testing.assert_array_equal(lines[4 + 3].get_ydata(), data.by_label("squad").quats[:, 3])
    # The keys are drawn on the curve, at the keys' own times.
    dots = [line for line in lines if line.get_marker() == "o"]
    assert len(dots) == 4
    np.testing.assert_array_equal(dots[0].get_xdata(), track.times)
    played = sample_tracks([track.times], [track.values], track.times, method="slerp")[:, 0]
    np.testing.assert_allclose(np.abs(dots[0].get_ydata()), np.abs(played[:, 0]), atol=1e-12)


def test_speed_shows_slerp_jumps_and_squad_smoothness(resample):
    data = compute(uneven_track(), methods=("slerp", "squad"))
    slerp, squad = data.by_label("slerp"), data.by_label("squad")
    times, speed = slerp.speed_times, slerp.speed
    # Slerp: 90 °/s in the first second, 10 °/s after (a jump at the key at t = 1).
    np.testing.assert_allclose(speed[times < 1.0], 90.0, rtol=1e-9)
    np.testing.assert_allclose(speed[(times > 1.0) & (times < 2.0)], 10.0, rtol=1e-9)
    # No interval straddles a key, so no sample is left out: a curve without gaps is drawn without gaps.
    assert np.all(np.isfinite(speed)) and np.all(np.isfinite(squad.speed))

    def jump(times, speed, key=1.0):
        before = speed[np.searchsorted(times, key) - 1]
        after = speed[np.searchsorted(times, key)]
        return abs(after - before)

    assert jump(times, speed) == pytest.approx(80.0, rel=1e-9)
    assert jump(squad.speed_times, squad.speed) < 0.05 * 80.0  # squad: continuous across the key


def test_no_gaps_on_steep_rises_of_dense_capture(tmp_path, resample):
    """The issue's wrist: 455 frames with quick flicks. Every speed sample is drawn (no NaN)."""
    from quatanim.io import load

    source = tmp_path / "mocap.bvh"
    source.write_text(mocap_bvh())
    _, track = select_track(load(str(source)), node="LeftWrist")
    data = compute(track, methods=("slerp", "squad"))
    for series in data.series:
        assert np.all(np.isfinite(series.speed))
        assert series.times.size == SAMPLES_PER_INTERVAL * 454 + 1
    assert np.nanmax(data.by_label("slerp").speed) > 400  # the flicks are there


def test_step_speed_leaves_out_only_the_jumps(resample):
    track = uneven_track().replace(interpolation="STEP")
    series = compute(track, methods=("auto",)).by_label("auto")
    gaps = np.isnan(series.speed)
    assert np.count_nonzero(gaps) == 3  # the jumps onto the keys at 1, 2, 3 s
    np.testing.assert_array_equal(series.speed[~gaps], 0.0)


def test_zoom_samples_the_window_as_densely(resample):
    track = Track("hip", "rotation", np.arange(200) * 0.1, about_z(np.arange(200) * 3.0))
    data = compute(track, methods=("slerp",), start=5.0, end=6.0)
    times = data.by_label("slerp").times
    assert data.window == (5.0, 6.0)
    assert times[0] == pytest.approx(5.0) and times[-1] == pytest.approx(6.0)
    assert times.size >= DEFAULTS["samples"]
    fig = figure(data)
    assert fig.axes[-1].get_xlim() == (5.0, 6.0)
    with pytest.raises(InputError, match="expected --start before --end"):
        compute(track, start=3.0, end=2.0)


def test_key_markers_thin_out_to_ticks_on_dense_data(resample):
    from matplotlib.markers import TICKUP

    def markers(track, **window):
        fig = figure(compute(track, methods=("slerp",), **window))
        return [(line.get_marker(), len(line.get_xdata())) for line in fig.axes[0].get_lines()
                if line.get_marker() not in (None, "None", "")]

    few = Track("hip", "rotation", np.arange(KEY_MARKERS) * 0.1, about_z(np.arange(KEY_MARKERS)))
    many = Track("hip", "rotation", np.arange(KEY_MARKERS + 1) * 0.1, about_z(np.arange(KEY_MARKERS + 1)))
    assert markers(few) == [("o", KEY_MARKERS)] * 4
    assert markers(many) == [(TICKUP, KEY_MARKERS + 1)]
    assert markers(many, start=0.0, end=5.0) == [("o", 51)] * 4  # zoomed in: dots again


def test_each_speed_line_is_visible_where_methods_overlap(resample):
    fig = figure(compute(uneven_track(), methods=("slerp", "squad")))
    slerp, squad = (line for line in fig.axes[2].get_lines() if line.get_label() in ("slerp", "squad"))
    assert slerp.get_linewidth() > 2 * squad.get_linewidth()  # underneath and wider
    assert slerp.get_zorder() < squad.get_zorder()
    assert slerp.get_color() != squad.get_color()
    components = [line.get_color() for line in fig.axes[0].get_lines()[:4]]
    assert len(set(components)) == 4  # one colour per component


def test_angular_speed_by_hand():
    times, speed = angular_speed(np.array([0.0, 0.5, 1.5]), about_z([0, 30, 40]))
    np.testing.assert_allclose(times, [0.25, 1.0])
    np.testing.assert_allclose(speed, [60.0, 10.0], rtol=1e-12)


def test_euler_panel_is_continuous_past_180(resample):
    track = Track("top", "rotation", np.arange(5.0), about_z([0, 100, 200, 300, 400]))
    data = compute(track, methods=("slerp",), order="ZYX")
    yaw = data.by_label("slerp").euler[:, 0]
    assert np.max(np.abs(np.diff(yaw))) < 1.0  # no 360° jump
    assert yaw[-1] == pytest.approx(400.0, abs=1e-6)


# --------------------------------------------------------------------------- selecting


def test_select_track_by_node_and_errors():
    tracks = [Track("root", "translation", [0, 1], [[0, 0, 0]] * 2), uneven_track(),
              Track("head", "rotation", [0, 1], about_z([0, 5]))]
    asset = Asset([Clip("walk", tracks)], "walk.csv", "csv")
    assert select_track(asset)[1].target == "hip"
    assert select_track(asset, node="head")[1].target == "head"
    with pytest.raises(InputError, match=r"no rotation track for node 'neck' in animation 'walk'; "
                                         r"the file has: 'hip', 'head'"):
        select_track(asset, node="neck")
    with pytest.raises(InputError, match="has no rotation track"):
        select_track(Asset([Clip("walk", tracks[:1])], "walk.csv", "csv"))


# --------------------------------------------------------------------------- without matplotlib


def hide_matplotlib(monkeypatch):
    for name in list(sys.modules):
        if name == "matplotlib" or name.startswith("matplotlib."):
            monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "matplotlib", None)


def test_missing_matplotlib_says_how_to_install(tmp_path, monkeypatch):
    hide_matplotlib(monkeypatch)
    with pytest.raises(QuatanimError) as caught:
        plot_track(uneven_track(), str(tmp_path / "curves.png"))
    assert str(caught.value) == "plotting needs matplotlib, an optional extra; install it with: pip install 'quatanim[plot]'"
    assert list(tmp_path.iterdir()) == []


def test_cli_missing_matplotlib(tmp_path, resample):
    code = ("import sys; sys.modules['matplotlib'] = None; from quatanim.cli import main; "
            f"main(['plot', {os.path.join(SAMPLES, 'walk_cycle.csv')!r}, '-o', {str(tmp_path / 'c.png')!r}])")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stderr == ("Error: plotting needs matplotlib, an optional extra; install it with: "
                             "pip install 'quatanim[plot]'\n")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- CLI


def run(*args):
    return subprocess.run([sys.executable, "-m", "quatanim", *args], capture_output=True, text=True, timeout=60)


def test_cli_png_from_csv(tmp_path, resample):
    output = tmp_path / "curves.png"
    source = os.path.join(SAMPLES, "walk_cycle.csv")
    before = digest(source)
    result = run("plot", source, "--method", "slerp,squad", "-o", str(output))
    assert result.returncode == 0, result.stderr
    assert result.stdout == ""
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], DEFAULTS["height"])
    assert digest(source) == before


def test_cli_svg_from_glb_node(tmp_path, resample):
    output = tmp_path / "curves.svg"
    result = run("plot", os.path.join(SAMPLES, "rig.glb"), "--method", "auto,squad", "--order", "XYZ", "-o", str(output))
    assert result.returncode == 0, result.stderr
    assert ElementTree.parse(output).getroot().tag == "{http://www.w3.org/2000/svg}svg"


def test_cli_bvh_input(tmp_path, resample):
    source = tmp_path / "take.bvh"
    source.write_text("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
                      "MOTION\nFrames: 4\nFrame Time: 0.1\n0 0 0\n30 10 0\n60 20 5\n90 0 0\n")
    output = tmp_path / "take.png"
    result = run("plot", str(source), "--node", "Hips", "-o", str(output))
    assert result.returncode == 0, result.stderr
    assert png_size(output.read_bytes())[0] == DEFAULTS["width"]


def test_cli_usage_errors(tmp_path, resample):
    source = os.path.join(SAMPLES, "walk_cycle.csv")
    for args, needle in [
        (["-o", str(tmp_path / "c.jpg")], "expected a file name ending in .png or .svg"),
        (["-o", str(tmp_path / "c.png"), "--method", "slerp,cubic"], "unknown method 'cubic'"),
        (["-o", str(tmp_path / "c.png"), "--order", "XXY"], "--order"),
        ([], "Missing option '-o'"),
    ]:
        result = run("plot", source, *args)
        assert result.returncode == 2, (args, result.stderr)
        assert needle in result.stderr
    result = run("plot", source, "--node", "neck", "-o", str(tmp_path / "c.png"))
    assert result.returncode == 1
    assert "no rotation track for node 'neck'" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_cli_defaults_are_the_library_defaults():
    from quatanim.cli.plot import METHODS_DEFAULT, ORDER_DEFAULT

    assert tuple(METHODS_DEFAULT.split(",")) == DEFAULTS["methods"]
    assert ORDER_DEFAULT == DEFAULTS["order"]
    assert plot_module.INSTALL_HINT == "pip install 'quatanim[plot]'"


# --------------------------------------------------------------------------- two files


def test_overlay_draws_both_files_and_the_angle_between_them(tmp_path, resample):
    a = uneven_track()
    # B: the same keys turned by 2° about x at the key at 1 s, stored with the opposite sign.
    values = a.values.copy()
    half = np.radians(2.0) / 2
    values[1] = hamilton(values[1], np.array([np.cos(half), np.sin(half), 0, 0]))
    b = a.replace(values=-values, where="b.csv")
    output = tmp_path / "overlay.png"
    data = plot_overlay(a, b, str(output), labels=("a.csv", "b.csv"), tolerance=np.radians(1.5))
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], DEFAULTS["height"])
    times, degrees = data.difference
    first, second = data.series
    expected_a = resample.sample_tracks([a.times], [a.values], times)[:, 0]
    expected_b = resample.sample_tracks([b.times], [b.values], times)[:, 0]
    np.testing.assert_allclose(first.quats, expected_a, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(second.quats * expected_b, axis=1)), 1.0, atol=1e-12)
    # The angle of a* b, from a Hamilton product written in the test.
    np.testing.assert_allclose(degrees, relative_angle_deg(expected_a, expected_b), atol=1e-9)
    assert degrees.max() == pytest.approx(2.0, abs=1e-9) and times[np.argmax(degrees)] == 1.0
    # B is drawn in A's hemisphere, so equal rotations draw as one curve.
    assert np.all(np.sum(first.quats * second.quats, axis=1) > 0)
    fig = figure(data)
    assert len(fig.axes) == 4
    tolerance_lines = [l for l in fig.axes[3].get_lines() if l.get_label().startswith("tolerance")]
    assert len(tolerance_lines) == 1
    np.testing.assert_allclose(tolerance_lines[0].get_ydata(), 1.5, rtol=1e-12)


def test_diff_plot_draws_the_worst_channels(tmp_path, resample):
    from quatanim.diff import diff_assets

    tracks = [Track(name, "rotation", [0.0, 1.0, 2.0], about_z([0, 10 * i, 20])) for i, name in
              enumerate(("a", "b", "c", "d"), start=1)]
    turned = [t.replace(values=about_z([0, 10 * i + i, 20])) for i, t in enumerate(tracks, start=1)]
    report = diff_assets(Asset([Clip("walk", tracks)], "one.csv", "csv"), Asset([Clip("walk", turned)], "two.csv",
                                                                               "csv"))
    output = tmp_path / "diff.png"
    drawn = plot_diff(report, str(output), tolerance=np.radians(2.5))
    assert [c.node for c in drawn] == ["d", "c", "b"]  # 4°, 3°, 2° differences
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], 3 * 300 + 100)
    assert plot_diff(report, str(tmp_path / "one.svg"), count=1)[0].node == "d"


# --------------------------------------------------------------------------- looked at


@pytest.mark.parametrize("case", ["mocap", "five"])
def test_pictures_of_the_issue_cases(tmp_path, resample, case):
    """The 455-frame capture and the 5-key clip the issue asks to look at: valid images, dense-data rules."""
    from quatanim.io import load

    source = tmp_path / ("mocap.bvh" if case == "mocap" else "five.csv")
    source.write_text(mocap_bvh() if case == "mocap" else five_keys_csv())
    _, track = select_track(load(str(source)), node="LeftWrist" if case == "mocap" else None)
    output = tmp_path / f"{case}.png"
    data = plot_track(track, str(output), methods=("slerp", "squad"))
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], DEFAULTS["height"])
    marker = figure(data).axes[0].get_lines()[-1].get_marker()
    assert marker == ("o" if case == "five" else 2)  # dots for 5 keys, ticks (TICKUP) for 455


def test_cli_draws_an_overview_unless_one_node_is_asked_for(tmp_path, monkeypatch, run_cli):
    """Several rotation tracks and no --node: the overview; --node, one track, or two files: one node."""
    drawn = []
    monkeypatch.setattr(plot_module, "plot_overview", lambda clip, output, asset, *a, **k: drawn.append(
        ("overview", len(clip.tracks), k["start"], k["end"])))
    monkeypatch.setattr(plot_module, "plot_track", lambda track, output, *a, **k: drawn.append(
        ("track", track.target, k["start"], k["end"])))
    monkeypatch.setattr(plot_module, "plot_overlay", lambda a, b, output, *args, **k: drawn.append(
        ("overlay", a.target, b.target)))
    walk = os.path.join(SAMPLES, "walk.bvh")
    out = str(tmp_path / "c.png")
    for args in (["plot", walk, "-o", out, "--start", "0.2", "--end", "0.8"],
                 ["plot", walk, "--node", "Spine", "-o", out, "--start", "0.2"],
                 ["plot", os.path.join(SAMPLES, "walk_cycle.csv"), "-o", out],
                 ["plot", walk, walk, "-o", out]):
        result = run_cli(args)
        assert result.status == 0, result.stderr
    assert drawn[0] == ("overview", 8, 0.2, 0.8)  # 7 rotations and the root's translation
    assert drawn[1] == ("track", "Spine", 0.2, None)
    assert drawn[2] == ("track", "walk_cycle", None, None)
    # Two files without --node: the node of A that turns most. A slerp's path is the sum of its key-to-key
    # angles; the legs swing most, LeftLeg and RightLeg alike (mirrored), and LeftLeg comes first.
    from quatanim.io import load

    tracks = [t for t in load(walk).clips[0].tracks if t.path == "rotation"]
    totals = {t.target: np.sum(relative_angle_deg(t.values[:-1], t.values[1:])) for t in tracks}
    assert max(totals, key=totals.get) in ("LeftLeg", "RightLeg")
    assert totals["LeftLeg"] == pytest.approx(totals["RightLeg"], rel=1e-9)
    assert drawn[3] == ("overlay", "LeftLeg", "LeftLeg")


def test_cli_title_names_the_file_not_its_path(tmp_path, monkeypatch, run_cli):
    seen = {}

    def capture(track, output, *args, title=None, **kwargs):
        seen["title"], seen["window"] = title, (kwargs.get("start"), kwargs.get("end"))

    monkeypatch.setattr(plot_module, "plot_track", capture)
    source = tmp_path / "deep" / "dir" / "walk_cycle.csv"
    source.parent.mkdir(parents=True)
    shutil.copy(os.path.join(SAMPLES, "walk_cycle.csv"), source)
    result = run_cli(["plot", source, "--start", "0.5", "--end", "1", "-o", tmp_path / "c.png"])
    assert result.status == 0, result.stderr
    assert seen["title"].endswith("— walk_cycle.csv") and str(tmp_path) not in seen["title"]
    assert seen["window"] == (0.5, 1.0)


def test_cli_overlay_and_its_usage_errors(tmp_path, run_cli, resample):
    source = os.path.join(SAMPLES, "walk.bvh")
    reduced = tmp_path / "walk_small.glb"
    assert run_cli(["reduce", source, "--tolerance", "0.5deg", "-o", reduced, "-q"]).status == 0
    output = tmp_path / "overlay.png"
    result = run_cli(["plot", source, reduced, "--node", "LeftLeg", "--tolerance", "0.5deg", "-o", output])
    assert result.status == 0, result.stderr
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], DEFAULTS["height"])
    for args, needle in [
        ([source, "--tolerance", "1deg"], "give a second input B"),
        ([source, reduced, "--method", "slerp,squad"], "expected one method with two inputs"),
        ([source, "--start", "2", "--end", "1"], "expected --start before --end"),
    ]:
        result = run_cli(["plot", *args, "-o", tmp_path / "bad.png"])
        assert result.status == 2, (args, result.stderr)
        assert needle in result.stderr
    result = run_cli(["plot", source, reduced, "--node", "Nope", "-o", tmp_path / "bad.png"])
    assert result.status == 1 and "no rotation track for node 'Nope'" in result.stderr
    assert not (tmp_path / "bad.png").exists()


def test_cli_diff_plot(tmp_path, run_cli, resample):
    source = os.path.join(SAMPLES, "walk.bvh")
    reduced = tmp_path / "small.glb"
    assert run_cli(["reduce", source, "--tolerance", "0.2deg", "-o", reduced, "-q"]).status == 0
    output = tmp_path / "diff.png"
    result = run_cli(["diff", source, reduced, "--tolerance", "0.1deg", "--plot", output, "-q"])
    assert result.status == 1  # 0.2° reduction against a 0.1° gate
    # Seven rotation channels: the difference overview (tests/test_plot_overview.py), as tall as its layout.
    from quatanim.diff import diff_assets
    from quatanim.io import load
    from quatanim.plot import diff_overview

    assets = load(source), load(str(reduced))
    expected = diff_overview(diff_assets(*assets), np.radians(0.1), assets=assets)
    assert len(expected.strips.names) == 7
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], expected.layout.height)
    result = run_cli(["diff", source, reduced, "--plot", tmp_path / "diff.jpg"])
    assert result.status == 2 and "expected a file name ending in .png or .svg" in result.stderr


def test_diff_plot_of_vector_channels(tmp_path, resample):
    from quatanim.diff import diff_assets

    a = Track("hip", "translation", [0.0, 1.0], [[0.0, 0, 0], [1.0, 0, 0]])
    b = a.replace(values=[[0.0, 0, 0], [1.0, 0.25, 0]])
    report = diff_assets(Asset([Clip("c", [a])], "a.csv", "csv"), Asset([Clip("c", [b])], "b.csv", "csv"))
    output = tmp_path / "vectors.png"
    (channel,) = plot_diff(report, str(output), tolerance_distance=0.1)
    assert channel.path == "translation" and channel.max == pytest.approx(0.25)
    assert png_size(output.read_bytes()) == (DEFAULTS["width"], 400)


def test_cli_plot_input_format_reads_a_csv_saved_as_txt(tmp_path, run_cli):
    pytest.importorskip("matplotlib")
    source = tmp_path / "walk.txt"
    shutil.copy(os.path.join(SAMPLES, "walk_cycle.csv"), source)
    out = tmp_path / "curves.png"
    refused = run_cli(["plot", str(source), "-o", str(out)])
    assert refused.status == 1 and "cannot tell the format from the suffix '.txt'" in refused.stderr
    assert not out.exists()
    done = run_cli(["plot", str(source), "--input-format", "csv", "-o", str(out)])
    assert done.status == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
