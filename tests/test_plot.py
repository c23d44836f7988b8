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
from quatanim.plot import DEFAULTS, angular_speed, compute, figure, plot_track, select_track
from quatanim.track import Asset, Clip, Track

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

    frame_times, sample_tracks = resample.frame_times, resample.sample_tracks

    source = tmp_path / "walk_cycle.csv"
    shutil.copy(os.path.join(SAMPLES, "walk_cycle.csv"), source)
    before = digest(source)
    asset = load(str(source))
    _, track = select_track(asset)
    keys_before = track.values.copy()
    data = plot_track(track, str(tmp_path / "walk.png"), methods=("slerp", "squad"), inputs=[str(source)])
    assert digest(source) == before
    np.testing.assert_array_equal(track.values, keys_before)
    start, end = track.duration
    for method in ("slerp", "squad"):
        grid = data.times[method]
        fps = (DEFAULTS["samples"] - 1) / (end - start)
        np.testing.assert_allclose(grid, frame_times(start, end, fps), rtol=0, atol=1e-12)
        expected = sample_tracks([track.times], [track.values], grid, method=method)[:, 0]
        np.testing.assert_allclose(data.curves[method], expected, rtol=0, atol=1e-12)
    # What is drawn is those arrays: the first panel's lines are the curves' components.
    fig = figure(data)
    lines = fig.axes[0].get_lines()
    np.testing.assert_array_equal(lines[0].get_ydata(), data.curves["slerp"][:, 0])
    np.testing.assert_array_equal(lines[4 + 3].get_ydata(), data.curves["squad"][:, 3])


def test_speed_shows_slerp_jumps_and_squad_smoothness(resample):
    data = compute(uneven_track(), methods=("slerp", "squad"))
    times, speed = data.speed_times["slerp"], data.speed["slerp"]
    # Slerp: 90 °/s in the first second, 10 °/s after (a jump at the key at t = 1).
    np.testing.assert_allclose(speed[times < 0.99], 90.0, rtol=1e-9)
    np.testing.assert_allclose(speed[(times > 1.01) & (times < 1.99)], 10.0, rtol=1e-9)
    # The interval with the key inside is left out (NaN), so the jump is the change across the gap.
    assert np.sum(np.isnan(speed)) == 2  # the keys at t = 1 and t = 2
    squad_times, squad_speed = data.speed_times["squad"], data.speed["squad"]

    def jump(times, speed, key=1.0):
        near = (np.abs(times - key) < 0.01) & ~np.isnan(speed)
        return np.max(speed[near]) - np.min(speed[near])

    assert jump(times, speed) == pytest.approx(80.0, rel=1e-6)
    assert jump(squad_times, squad_speed) < jump(times, speed) / 4


def test_angular_speed_by_hand():
    times, speed = angular_speed(np.array([0.0, 0.5, 1.5]), about_z([0, 30, 40]))
    np.testing.assert_allclose(times, [0.25, 1.0])
    np.testing.assert_allclose(speed, [60.0, 10.0], rtol=1e-12)


def test_euler_panel_is_continuous_past_180(resample):
    track = Track("top", "rotation", np.arange(5.0), about_z([0, 100, 200, 300, 400]))
    data = compute(track, methods=("slerp",), order="ZYX")
    yaw = data.euler["slerp"][:, 0]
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
