"""``check`` reports as errors what makes the Khronos validator fail for glTF animation data.

Each case is built by hand, run through the validator (which must reject it, so that the case
is what the rule claims) and through ``quatanim check`` (exit 1, the rule's code at the sampler).
Every file quatanim itself writes must pass both.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gltf_validator import validate
from quatanim.check import check_file
from quatanim.io import gltf
from quatanim.track import Asset, Clip, Track
from test_io_gltf import minimal, sample, save_glb


def one_key_cubic():
    document, blob = minimal(times=(0.5,), outputs=np.array([[0, 0, 0, 1.0]] * 3), interpolation="CUBICSPLINE")
    return document, blob


def count_mismatch():
    document, blob = minimal()
    document["accessors"][0]["count"] = 2  # 2 key times, 3 outputs
    return document, blob


def no_bounds():
    document, blob = minimal()
    del document["accessors"][0]["min"], document["accessors"][0]["max"]
    return document, blob


def unnormalized_short_rotation():
    outputs = np.round(np.array([[0, 0, 0, 1.0], [0, 0.6, 0, 0.8], [0, 1.0, 0, 0]]) * 32767)
    return minimal(outputs=outputs, component=5122, normalized=False)


def normalized_translation():
    return minimal(outputs=np.array([[0, 0, 0], [100, 0, 0], [0, 100, 0]]), path="translation", component=5122,
                   normalized=True)


CASES = {
    "CUBIC_TOO_FEW_KEYS": (one_key_cubic, "ANIMATION_SAMPLER_INPUT_ACCESSOR_TOO_FEW_ELEMENTS"),
    "SAMPLER_COUNT": (count_mismatch, "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT"),
    "SAMPLER_INPUT_BOUNDS": (no_bounds, "ANIMATION_SAMPLER_INPUT_ACCESSOR_WITHOUT_BOUNDS"),
    "ACCESSOR_FORMAT": (unnormalized_short_rotation, None),
    "ACCESSOR_FORMAT ": (normalized_translation, None),
}


@pytest.mark.parametrize("code", list(CASES))
def test_what_the_validator_rejects_check_reports(code, tmp_path, run_cli):
    make, validator_code = CASES[code]
    path = save_glb(tmp_path, *make())
    report = validate(path)[0]
    assert report.num_errors >= 1, report.summary()
    if validator_code is not None:
        assert validator_code in report.codes(0), report.summary()
    findings = check_file(path)
    errors = [f for f in findings if f.severity == "error"]
    assert code.strip() in [f.code for f in errors], findings
    assert any("animations[0].samplers[0]" in f.location for f in errors)
    result = run_cli(["check", path])
    assert result.status == 1 and code.strip() in result.stdout.decode()


def test_valid_files_have_no_sampler_findings():
    for name in ("rig.glb", "interpolations.gltf", "quantized.gltf", "sparse.glb", "multi_animation.glb"):
        codes = {f.code for f in check_file(sample(name))}
        assert not codes & {"CUBIC_TOO_FEW_KEYS", "SAMPLER_COUNT", "SAMPLER_INPUT_BOUNDS", "ACCESSOR_FORMAT"}, name


def test_a_one_key_cubicspline_track_is_written_as_linear(tmp_path):
    track = Track("bone", "rotation", [0.25], [[1.0, 0, 0, 0]], "CUBICSPLINE", in_tangents=[[0, 0, 0, 0]],
                  out_tangents=[[0, 0, 0, 0]])
    half = np.sqrt(0.5)
    moving = Track("bone2", "rotation", [0.0, 1.0], [[1.0, 0, 0, 0], [half, 0, half, 0]], "CUBICSPLINE",
                   in_tangents=np.zeros((2, 4)), out_tangents=np.zeros((2, 4)))
    out = str(tmp_path / "out.glb")
    gltf.write(Asset([Clip("take", [track, moving])], "take.csv", "csv"), out)
    report = validate(out)[0]
    assert report.num_errors == 0, report.summary()
    with open(out, "rb") as stream:
        data = stream.read()
    length = int.from_bytes(data[12:16], "little")
    samplers = json.loads(data[20:20 + length])["animations"][0]["samplers"]
    assert [s["interpolation"] for s in samplers] == ["LINEAR", "CUBICSPLINE"]
    assert not [f for f in check_file(out) if f.severity == "error"], check_file(out)
