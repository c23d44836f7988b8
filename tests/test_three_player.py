"""quatanim's ``three`` player (``quatanim.skeleton``, ``player="three"``) against three.js r187 itself.

three.js (``tests/three_node.py``: GLTFLoader, meshoptimizer's decoder, an AnimationMixer) plays every
animated file here: the Khronos sample assets (``../shared/khronos`` or ``$QUATANIM_KHRONOS_DIR``,
skipped when absent), the corpus, the samples, and CMU clips written by ``quatanim compress``
(``--error 0.0001 --shell 0.03``, EXT_meshopt_compression and ``--no-meshopt`` int16): files whose
decoded quaternions are 1 +- ~2e-5 long, where three.js and the glTF specification part. Every node's
world matrix must agree to :data:`TOLERANCE` of the skeleton's size, at every key time, between keys
and after the last key. Both sides read the same float32 keys and compute in float64, so they agree
to about 1e-16; the tolerance is kept a thousand times below what separates the two players on the
compressed clips (about 1e-5, :func:`test_on_compressed_clips_the_players_really_differ`), so that
the normalised player could not pass for the three one.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import three_node
from mocap_sample import CMU_CLIP_ERROR, CMU_CLIP_SHELL, MOCAP_HOW, cmu_clip_names, write_cmu_clip
from quatanim import io
from quatanim.skeleton import skeleton_of, world_transforms

ROOT = Path(__file__).resolve().parents[1]
from khronos_assets import VARIABLE as KHRONOS_VARIABLE, khronos_dir  # noqa: E402
#: Agreement asked of the three player, relative to the skeleton's size (origins) and absolute (linear parts).
TOLERANCE = 1e-8
#: float32's machine epsilon: the noise of keys stored as float32.
FLOAT32_EPSILON = float(np.finfo(np.float32).eps)
#: CMU clips compressed here, and how.
COMPRESSED = [(0, True), (0, False), (1, True)]


def gltf_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*") if p.suffix in (".glb", ".gltf"))


def check_times(clip) -> np.ndarray:
    """Every key time, the midpoints and 3/10 of every key interval, before 0 and past the last key."""
    keys = np.unique(np.concatenate([t.times for t in clip.tracks]))
    inside = [keys[:-1] + fraction * np.diff(keys) for fraction in (0.3, 0.5)]
    return np.unique(np.concatenate([keys, *inside, [min(keys[0], 0.0) - 0.25, keys[-1] + 0.25]]))


def load_animated(path: Path):
    """``(asset, skeleton)`` of a file with animations of nodes, else None."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        asset = io.load(str(path))
    skeleton = skeleton_of(asset)
    if skeleton is None or not any(clip.tracks for clip in asset.clips):
        return None
    return asset, skeleton


def compare(asset, skeleton, played: dict[int, dict[int, np.ndarray]], player: str = "three") -> dict:
    """Per animation: the largest differences of the origins (relative to the size) and of the linear parts."""
    out = {}
    for clip in asset.clips:
        if not clip.tracks:
            continue
        index = clip.meta["index"]
        by_node = played[index]
        times = check_times(clip)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            world = world_transforms(skeleton, clip, times, player=player)
        nodes = np.array(sorted(by_node))
        three = np.stack([by_node[i] for i in nodes], axis=1)
        size = max(float(np.abs(three[..., :3, 3]).max()), 1e-6)
        out[index] = (float(np.abs(world.origin[:, nodes] - three[..., :3, 3]).max()) / size,
                      float(np.abs(world.linear[:, nodes] - three[..., :3, :3]).max()))
    return out


def play_files(paths) -> dict[Path, tuple]:
    """``path -> (asset, skeleton, {animation: {node: (T, 4, 4)}})`` for the animated files, one node process."""
    loaded = {path: found for path in paths if (found := load_animated(path)) is not None}
    requests = [(str(path), clip.meta["index"], check_times(clip)) for path, (asset, _) in loaded.items()
                for clip in asset.clips if clip.tracks]
    answers = iter(three_node.play_many(requests)) if requests else iter(())
    played = {}
    for path, (asset, skeleton) in loaded.items():
        played[path] = (asset, skeleton, {clip.meta["index"]: next(answers) for clip in asset.clips if clip.tracks})
    return played


@pytest.fixture(scope="module")
def repository_files():
    three_node.require_three()
    return play_files(gltf_files(ROOT / "samples") + gltf_files(ROOT / "tests" / "corpus"))


@pytest.fixture(scope="module")
def khronos_files():
    three_node.require_three()
    folder = khronos_dir()
    if folder is None or not gltf_files(folder):
        pytest.skip(f"no Khronos sample assets: lay them in ../shared/khronos or set {KHRONOS_VARIABLE}")
    return play_files(gltf_files(folder))


@pytest.fixture(scope="module")
def compressed_clips(tmp_path_factory):
    three_node.require_three()
    from quatanim.api import compress_file

    names = cmu_clip_names()
    if len(names) < 2:
        pytest.skip(MOCAP_HOW)
    folder = tmp_path_factory.mktemp("compressed")
    paths = []
    for clip, meshopt in COMPRESSED:
        source = write_cmu_clip(names[clip], folder)
        path = folder / f"{names[clip]}_{'meshopt' if meshopt else 'int16'}.glb"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            compress_file(str(source), str(path), error=CMU_CLIP_ERROR, shell=CMU_CLIP_SHELL, meshopt=meshopt)
        paths.append(path)
    return play_files(paths)


def assert_agrees(files: dict) -> None:
    assert files, "no animated file"
    problems = []
    for path, (asset, skeleton, played) in files.items():
        for animation, (origin, linear) in compare(asset, skeleton, played).items():
            if origin > TOLERANCE or linear > TOLERANCE:
                problems.append(f"{path.name} animation {animation}: origins {origin:.3g} of the size, "
                                f"linear parts {linear:.3g}")
    assert not problems, "the three player differs from three.js:\n" + "\n".join(problems)


def test_the_three_player_agrees_with_three_js_on_the_samples_and_the_corpus(repository_files):
    assert_agrees(repository_files)
    names = {path.name for path in repository_files}
    # meshopt (EXT and KHR), quantised and sparse accessors, KHR_animation_pointer (three.js skips it), STEP and
    # CUBICSPLINE are all among them
    assert {"rig_c.glb", "rig_khr.glb", "sparse_quantized.glb", "pointer.gltf", "interpolations.gltf"} <= names


def test_the_three_player_agrees_with_three_js_on_the_khronos_assets(khronos_files):
    assert_agrees(khronos_files)


def test_the_three_player_agrees_with_three_js_on_compressed_clips(compressed_clips):
    assert_agrees(compressed_clips)


def test_on_compressed_clips_the_players_really_differ(compressed_clips):
    # three.js itself, against the normalised player: far more than float32 noise apart (the decoded
    # quaternions are 1 +- ~2e-5 long: three's slerp branch keeps that, its compose turns it into a scale)
    for path, (asset, skeleton, played) in compressed_clips.items():
        (origin, linear), = compare(asset, skeleton, played, player="normalised").values()
        assert linear > 50 * FLOAT32_EPSILON, path.name
        assert origin > 100 * TOLERANCE, path.name
