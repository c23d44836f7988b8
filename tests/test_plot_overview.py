"""Tests for quatanim.plot.overview: the overview of what moves, the difference overview, any value per node.

What is drawn is read back from the figure (the strips' image array, the texts, the panels' lines),
never from the PNG; the expected values are hand-derived from the generated clips.
"""

from __future__ import annotations

import os
import struct
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from quatanim.plot import (DEFAULTS, OVERVIEW, compute_overview, diff_overview, overview_figure, plot_diff_overview,
                           plot_node_values, plot_overview, plot_shell_errors)
from quatanim.plot.motion import MAX_SAMPLES

from mocap_sample import JOINTS, one_joint_bvh

pytest.importorskip("matplotlib")

SAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "samples")
SVG = "{http://www.w3.org/2000/svg}"

#: The 19 joints depth first, as JOINTS lists them, with their depths (Hips 0, ..., the wrists 6).
NAMES = [name for name, _, _ in JOINTS]
DEPTHS = [0, 1, 2, 3, 4, 3, 4, 5, 6, 3, 4, 5, 6, 1, 2, 3, 1, 2, 3]
MOVING = "LeftForeArm"


def png_size(path) -> tuple[int, int]:
    data = open(path, "rb").read(24)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def strip_image(fig) -> np.ndarray:
    """The strips as drawn: rows 2i (largest in each pixel) and 2i + 1 (smallest) of node i."""
    (image,) = fig.axes[0].get_images()
    return np.ma.filled(image.get_array(), np.nan)


def svg_texts(path) -> list[str]:
    return ["".join(element.itertext()) for element in ElementTree.parse(path).getroot().iter(f"{SVG}text")]


@pytest.fixture
def clip(tmp_path):
    from quatanim.io import load

    path = tmp_path / "still.bvh"
    path.write_text(one_joint_bvh(MOVING, speed=45.0))
    return load(str(path))


# --------------------------------------------------------------------------- what moves


def test_overview_of_a_clip_where_one_joint_alone_moves(tmp_path, clip):
    output = tmp_path / "overview.png"
    overview = plot_overview(clip.clips[0], str(output), clip)
    strips = overview.strips
    assert strips.names == NAMES and strips.depths == DEPTHS  # the BVH hierarchy, parents first
    fig = overview.figure
    image = strip_image(fig)
    row = NAMES.index(MOVING)
    assert image.shape == (2 * len(NAMES), overview.layout.columns)
    # Its row carries the largest values: 45 °/s everywhere (1.8° per 0.04 s frame), every other row 0.
    np.testing.assert_allclose(image[2 * row:2 * row + 2], 45.0, rtol=1e-6)
    others = np.delete(image, [2 * row, 2 * row + 1], axis=0)
    assert np.nanmax(np.abs(others)) < 1e-6
    assert strips.chosen == row and strips.totals[row] == pytest.approx(90.0, rel=1e-6)  # 45 °/s for 2 s
    # The colour scale is labelled with the quantity and its unit.
    assert fig.axes[1].get_ylabel() == "angular speed (°/s)"
    # The detail panels show that joint: named in their title and in the figure's, and their curves are its own.
    detail = fig.axes[2]
    assert detail.get_title(loc="left").startswith(f"{MOVING} rotation")
    assert f"below, {MOVING}, which turns most" in fig._suptitle.get_text()
    slerp = overview.detail.data.by_label("slerp")
    assert slerp.track.target == MOVING
    np.testing.assert_array_equal(detail.get_lines()[0].get_ydata(), slerp.quats[:, 0])
    half = np.radians(45.0 * slerp.times) / 2  # about the joint's x axis: w = cos(θ/2), x = sin(θ/2)
    np.testing.assert_allclose(np.abs(slerp.quats[:, 0]), np.cos(half), atol=1e-6)
    np.testing.assert_allclose(np.abs(slerp.quats[:, 1]), np.sin(half), atol=1e-6)
    # One label per row, indented by depth, the chosen one in bold; the PNG is as tall as the layout says.
    labels = {text.get_text(): text for text in fig.axes[0].texts}
    assert sorted(labels) == sorted(NAMES)
    x = {name: labels[name].get_position()[0] for name in NAMES}
    assert x["Hips"] < x["Spine"] < x["Chest"] < x["LeftShoulder"] < x["LeftArm"] < x[MOVING]
    assert x["LeftUpLeg"] == x["Spine"] and x["Neck"] == x["LeftShoulder"]
    assert labels[MOVING].get_fontweight() == "bold" and labels["Hips"].get_fontweight() == "normal"
    assert png_size(output) == (DEFAULTS["width"], overview.layout.height)


def test_overview_svg_keeps_node_names_as_text(tmp_path, clip):
    output = tmp_path / "overview.svg"
    plot_overview(clip.clips[0], str(output), clip, name="still.bvh")
    texts = svg_texts(output)
    for name in NAMES:
        assert name in texts
    assert any(f"below, {MOVING}, which turns most" in text for text in texts)
    assert "angular speed (°/s)" in texts
    assert "DejaVuSans-" not in output.read_text()  # no glyph outlines: text stays text


def test_start_and_end_apply_to_the_strips_and_the_panels(clip):
    overview = compute_overview(clip.clips[0], clip, start=0.5, end=1.5)
    assert overview.strips.window == (0.5, 1.5)
    assert overview.detail.data.window == (0.5, 1.5)
    assert overview.strips.totals[NAMES.index(MOVING)] == pytest.approx(45.0, rel=1e-6)  # 1 s at 45 °/s
    fig = overview_figure(overview)
    assert fig.axes[0].get_xlim() == (0.5, 1.5) and fig.axes[-1].get_xlim() == (0.5, 1.5)


def test_glb_rows_follow_the_node_children():
    from quatanim.io import load

    asset = load(os.path.join(SAMPLES, "rig.glb"))
    overview = compute_overview(asset.clips[0], asset)
    # samples/README.md: hips > spine > chest > neck, arm_l, arm_r (hand-derived from the sample's description)
    assert overview.strips.names == ["hips", "spine", "chest", "neck", "arm_l", "arm_r"]
    assert overview.strips.depths == [0, 1, 2, 3, 3, 3]


def test_a_hundred_rows_stay_legible(tmp_path):
    """100 nodes: rows at least 14 pixels high, and no two labels overlap (their drawn extents)."""
    from quatanim.track import Clip, Track

    times = np.linspace(0.0, 1.0, 11)
    tracks = []
    for i in range(100):
        half = np.radians(i * times) / 2
        tracks.append(Track(f"joint_with_a_long_name_{i:03d}", "rotation", times,
                            np.stack([np.cos(half), np.sin(half), 0 * half, 0 * half], axis=-1)))
    overview = plot_overview(Clip("many", tracks), str(tmp_path / "many.png"))
    layout = overview.layout
    assert layout.row >= OVERVIEW["row_height"][0] and layout.font < layout.row
    fig = overview.figure
    renderer = fig.canvas.get_renderer()
    boxes = sorted((text.get_window_extent(renderer) for text in fig.axes[0].texts), key=lambda box: box.y0)
    assert len(boxes) == 100
    for below, above in zip(boxes, boxes[1:]):
        assert below.y1 <= above.y0 + 0.5  # half a pixel of antialiasing at most
    assert all(box.x1 < fig.axes[0].get_window_extent(renderer).x0 for box in boxes)  # left of the strips
    assert overview.strips.chosen == 99


def test_a_long_clip_is_drawn_from_pixel_columns(tmp_path):
    """100,000 frames: the strips have a column per pixel, the panels at most MAX_SAMPLES samples."""
    from quatanim.track import Clip, Track

    times = np.arange(100_000) / 60.0
    half = np.radians(30 * np.sin(times)) / 2
    tracks = [Track(name, "rotation", times, np.stack([np.cos(k * half), np.sin(k * half), 0 * half, 0 * half],
                                                       axis=-1)) for k, name in ((1, "a"), (2, "b"))]
    overview = compute_overview(Clip("long", tracks), width=800)
    assert overview.strips.high.shape == (2, overview.layout.columns) and overview.layout.columns < 800
    assert overview.strips.chosen == 1
    assert all(series.times.size <= MAX_SAMPLES + 2 for series in overview.detail.data.series)


# --------------------------------------------------------------------------- where two files differ


def bent_pair(tmp_path, joint="LeftArm", frame=20, degrees=1.0):
    from quatanim.io import load

    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    a.write_text(one_joint_bvh(MOVING))
    b.write_text(one_joint_bvh(MOVING, bend=(joint, frame, degrees)))
    return load(str(a)), load(str(b))


def test_difference_overview_marks_the_bent_joint_at_its_time(tmp_path):
    from quatanim.diff import diff_assets

    a, b = bent_pair(tmp_path, "LeftArm", frame=20)
    report = diff_assets(a, b)
    output = tmp_path / "diff.png"
    overview = plot_diff_overview(report, str(output), tolerance=np.radians(0.5), assets=(a, b))
    strips, fig = overview.strips, overview.figure
    assert strips.names == NAMES and strips.unit == "°" and strips.tolerance == pytest.approx(0.5)
    image = strip_image(fig)
    row = NAMES.index("LeftArm")
    # The bent key: 1° at 0.8 s (frame 20 of 25 fps), in the pixel column holding 0.8 s; nothing anywhere else.
    assert np.nanmax(image) == pytest.approx(1.0, abs=1e-6)
    worst_row, worst_column = np.unravel_index(np.nanargmax(image), image.shape)
    assert worst_row == 2 * row
    assert strips.edges[worst_column] <= 0.8 <= strips.edges[worst_column + 1]
    assert np.nanmax(np.delete(image, [2 * row, 2 * row + 1], axis=0)) < 1e-6
    far = (strips.edges[1:] < 0.8 - 0.04) | (strips.edges[:-1] > 0.8 + 0.04)  # beyond the neighbouring frames
    assert np.nanmax(image[2 * row, far]) < 1e-6
    # The tolerance is marked on the colour scale (a labelled tick and a line), and the scale is labelled.
    scale = fig.axes[1]
    assert scale.get_ylabel() == "difference (°)"
    assert "0.5 tolerance" in [label.get_text() for label in scale.get_yticklabels()]
    assert any(np.allclose(line.get_ydata(), 0.5) for line in scale.get_lines())
    # The detail panels are the worst node's: A's and B's values, then their difference, titled with its name.
    assert overview.detail.data.node == "LeftArm"
    assert fig.axes[2].get_title(loc="left").startswith("LeftArm rotation — differs most: 1°")
    difference = next(line for line in fig.axes[3].get_lines() if line.get_label() == "difference")
    assert np.max(difference.get_ydata()) == pytest.approx(1.0, abs=1e-6)
    assert png_size(output) == (DEFAULTS["width"], overview.layout.height)


def test_difference_overview_at_a_distance_is_in_file_units(tmp_path):
    from quatanim.diff import diff_assets

    a, b = bent_pair(tmp_path, "LeftArm", frame=20)
    report = diff_assets(a, b, distance=10.0)
    overview = diff_overview(report, tolerance_distance=0.05, assets=(a,))
    strips = overview.strips
    assert strips.unit == "file units" and strips.quantity == "difference at the chain end"
    assert strips.tolerance == 0.05
    channel = next(c for c in report.channels if c.node == "LeftArm" and c.path == "rotation")
    # 1° at the lever of the arm's chain (10 beyond the hand's end, plus the bones): 2 r sin(0.5°)
    assert channel.lever > 10.0
    assert strips.peaks[NAMES.index("LeftArm")] == pytest.approx(2 * channel.lever * np.sin(np.radians(0.5)),
                                                                   rel=1e-6)
    assert overview.detail.title.endswith("(tolerance 0.05 file units)")
    fig = overview_figure(overview)
    assert fig.axes[1].get_ylabel() == "difference at the chain end (file units)"


def test_cli_diff_plot_svg_names_every_node(tmp_path, run_cli):
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    a.write_text(one_joint_bvh(MOVING))
    b.write_text(one_joint_bvh(MOVING, bend=("RightWrist", 10, 1.0)))
    output = tmp_path / "diff.svg"
    result = run_cli(["diff", a, b, "--tolerance", "0.5deg", "--plot", output, "-q"])
    assert result.status == 1, result.stderr  # the gate fails: 1° > 0.5°
    texts = svg_texts(output)
    for name in NAMES:
        assert name in texts
    assert any(text.startswith("RightWrist rotation — differs most") for text in texts)
    assert "difference (°)" in texts


def test_difference_overview_needs_two_rotation_channels(tmp_path, run_cli):
    """One track per file keeps the channels picture (two panels, 300 pixels per channel + 100)."""
    from quatanim.diff import diff_assets
    from quatanim.track import Asset, Clip, Track

    a = Track("hip", "rotation", [0.0, 1.0], [[1.0, 0, 0, 0]] * 2)
    b = a.replace(values=[[1.0, 0, 0, 0], [np.cos(0.01), np.sin(0.01), 0, 0]])
    report = diff_assets(Asset([Clip("c", [a])], "a.csv", "csv"), Asset([Clip("c", [b])], "b.csv", "csv"))
    assert diff_overview(report) is None
    drawn = plot_diff_overview(report, str(tmp_path / "one.png"))
    assert [c.node for c in drawn] == ["hip"] and png_size(tmp_path / "one.png") == (DEFAULTS["width"], 400)


# --------------------------------------------------------------------------- any value per node (the shell entry)


def test_node_values_overview_of_shell_errors(tmp_path):
    times = np.linspace(0.0, 2.0, 201)
    errors = np.zeros((3, times.size))
    errors[1, 150] = 0.02  # a spike at 1.5 s on the second row
    errors[2] = 0.004
    output = tmp_path / "shell.svg"
    overview = plot_shell_errors(["hips", "spine", "arm"], [0, 1, 1], times, errors, str(output), distance=5.0,
                                 tolerance=0.01)
    strips, fig = overview.strips, overview.figure
    assert strips.chosen == 1 and strips.unit == "file units"
    image = strip_image(fig)
    worst_row, worst_column = np.unravel_index(np.nanargmax(image), image.shape)
    assert worst_row == 2 and image[worst_row, worst_column] == pytest.approx(0.02)
    assert strips.edges[worst_column] <= 1.5 <= strips.edges[worst_column + 1]
    np.testing.assert_allclose(image[4:6], 0.004)
    assert fig.axes[1].get_ylabel() == "shell error at 5 (file units)"
    assert "0.01 tolerance" in [label.get_text() for label in fig.axes[1].get_yticklabels()]
    panel = fig.axes[2]
    assert panel.get_title(loc="left") == "spine — largest shell error at 5: 0.02 file units at 1.5 s"
    np.testing.assert_array_equal(panel.get_lines()[0].get_ydata(), errors[1])
    texts = svg_texts(output)
    assert {"hips", "spine", "arm"} <= set(texts)


def test_node_values_are_checked():
    from quatanim.errors import InputError

    with pytest.raises(InputError, match="strictly increasing"):
        plot_node_values(["a"], [0], [0.0, 0.0], np.zeros((1, 2)), "x.png", quantity="error", unit="units")
    with pytest.raises(InputError, match=r"shape \(2,\)"):
        plot_node_values(["a"], [0], [0.0, 1.0], np.zeros((1, 3)), "x.png", quantity="error", unit="units")


def test_manual_pictures_are_there_and_small():
    """The two pictures the manual shows (docs/guides/pictures.md; the overview also on its home page and
    in the README), drawn by `make samples` (samples/make_images.py)."""
    root = os.path.dirname(SAMPLES)

    def page(*parts):
        return open(os.path.join(root, *parts), encoding="utf-8").read()

    assert "(docs/images/overview.png)" in page("README.md")
    assert "(images/overview.png)" in page("docs", "index.md")
    for name in ("overview.png", "diff_overview.png"):
        path = os.path.join(root, "docs", "images", name)
        assert f"(../images/{name})" in page("docs", "guides", "pictures.md")
        assert os.path.getsize(path) < 150_000
        width, height = png_size(path)
        assert width == DEFAULTS["width"] and height > 1000
