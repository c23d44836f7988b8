"""quatanim.skeleton's two players: ``normalised`` (the glTF specification) and ``three`` (three.js r187),
against hand-derived values and scipy (a test-only oracle). The comparison with three.js itself is
``tests/test_three_player.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from quatanim.choices import PLAYERS
from quatanim.errors import InputError
from quatanim.skeleton import (Skeleton, WorldCache, local_pose, three_rotation_matrices, world_errors,
                               world_transforms)
from quatanim.track import Clip, Track
from quat_helpers import to_scipy

#: 1 + 2^-10, exact in float32.
S = 1.0009765625
QUARTER_Z = [math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)]


def test_the_players_are_named_once():
    assert PLAYERS == ("normalised", "three")


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1),
       st.floats(0.9, 1.1))
def test_compose_of_s_times_u_is_s2_r_plus_1_minus_s2_identity(q, s):
    unit = np.asarray(q) / np.linalg.norm(q)
    rotation = Rotation.from_quat(to_scipy(unit)).as_matrix()
    expected = s * s * rotation + (1 - s * s) * np.eye(3)
    np.testing.assert_allclose(three_rotation_matrices(s * unit), expected, rtol=0, atol=1e-13)


@pytest.mark.filterwarnings("ignore::quatanim.errors.RenormalizedWarning")
def test_a_non_unit_key_scales_and_shears_the_child_in_the_three_player_only():
    # hip at the origin turned by S x (half turn about z), knee 1 along x in the hip's frame:
    # normalised: R x = (-1, 0, 0); three: (S^2 R + (1 - S^2) I) x = (1 - 2 S^2, 0, 0)
    skeleton = Skeleton(["hip", "knee"], [-1, 0], [[0, 0, 0], [1, 0, 0]])
    clip = Clip("c", [Track("hip", "rotation", [0.0], [[0, 0, 0, S]])])
    spec = world_transforms(skeleton, clip, [0.0])
    three = world_transforms(skeleton, clip, [0.0], player="three")
    np.testing.assert_allclose(spec.origin[0, 1], [-1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(three.origin[0, 1], [1 - 2 * S * S, 0, 0], atol=1e-15)
    # the linear parts differ by (S^2 - 1)(R - I) = (S^2 - 1) diag(-2, -2, 0): at the hip a unit shell
    # moves by at most 2 (S^2 - 1)
    names, errors = _between_players(skeleton, clip, 1.0)
    assert errors[0, 0] == pytest.approx(2 * (S * S - 1), rel=1e-9)


def _between_players(skeleton, clip, shell):
    from quatanim.skeleton import shell_error

    spec = world_transforms(skeleton, clip, [0.0])
    three = world_transforms(skeleton, clip, [0.0], player="three")
    return spec.names, shell_error(spec.linear, spec.origin, three.linear, three.origin, shell)


@pytest.mark.filterwarnings("ignore::quatanim.errors.RenormalizedWarning", "ignore::quatanim.errors.LongArcWarning")
def test_local_pose_normalises_only_in_the_normalised_player():
    skeleton = Skeleton(["hip"], [-1], [[0, 0, 0]], rotations=[[2.0, 0, 0, 0]])
    clip = Clip("c", [Track("hip", "rotation", [0.0, 1.0], [[1, 0, 0, 0], [0, 0, 0, S]])])
    _, spec, _ = local_pose(skeleton, clip, [0.5])
    _, three, _ = local_pose(skeleton, clip, [0.5], player="three")
    assert np.linalg.norm(spec[0, 0]) == pytest.approx(1.0, abs=1e-15)
    assert np.linalg.norm(three[0, 0]) == pytest.approx(math.sqrt(0.5 + 0.5 * S * S), abs=1e-15)
    # a rest rotation as the file writes it
    _, rest, _ = local_pose(skeleton, None, [0.0], player="three")
    np.testing.assert_array_equal(rest[0, 0], [2.0, 0, 0, 0])


def test_unit_keys_give_the_same_world_in_both_players():
    rng = np.random.default_rng(3)
    skeleton = Skeleton(["a", "b", "c"], [-1, 0, 1], rng.normal(size=(3, 3)))
    times = np.arange(6) / 5
    clip = Clip("c", [Track(name, "rotation", times, Rotation.random(6, random_state=i).as_quat()[:, [3, 0, 1, 2]])
                      for i, name in enumerate("abc")] +
                     [Track("a", "translation", times, rng.normal(size=(6, 3)))])
    grid = np.linspace(0, 1, 23)
    spec = world_transforms(skeleton, clip, grid)
    three = world_transforms(skeleton, clip, grid, player="three")
    np.testing.assert_allclose(three.origin, spec.origin, rtol=0, atol=1e-6)
    np.testing.assert_allclose(three.linear, spec.linear, rtol=0, atol=1e-6)


def test_the_world_cache_of_the_three_player_matches_a_full_recompute():
    skeleton = Skeleton(["a", "b", "c"], [-1, 0, 1], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    times = np.array([0.0, 0.5, 1.0])
    reference = world_transforms(skeleton, None, times)
    pose = local_pose(skeleton, None, times, player="three")
    cache = WorldCache(skeleton, pose, reference, 0.5, rigid=True, player="three")
    values = np.tile(np.multiply(S, QUARTER_Z), (3, 1)).astype(np.float32).astype(float)  # as three.js keeps keys
    worst = cache.trial(1, "rotation", values)
    clip = Clip("c", [Track("b", "rotation", times, values)])
    _, errors = world_errors(skeleton, None, skeleton, clip, times, 0.5, player="three")
    assert worst == pytest.approx(errors.max(), rel=1e-12)
    assert worst > 1.0  # a quarter turn of b moves c's shell


def test_an_unknown_player_is_an_input_error():
    skeleton = Skeleton(["a"], [-1], [[0, 0, 0]])
    for call in (lambda: local_pose(skeleton, None, [0.0], player="babylon"),
                 lambda: world_transforms(skeleton, None, [0.0], player="Three"),
                 lambda: world_errors(skeleton, None, skeleton, None, [0.0], 1.0, player="both")):
        with pytest.raises(InputError, match="expected one of normalised, three"):
            call()


def test_the_three_player_plays_times_before_0_at_0_and_skips_pointer_channels():
    # AnimationAction (played once) clamps its time to [0, duration]: at t < 0 the interpolant runs at 0,
    # where slerpFlat's lerp branch normalises the first key (the raw key would be held before the keys)
    skeleton = Skeleton(["hip", "arm"], [-1, 0], [[0, 0, 0], [1, 0, 0]])
    keys = S * np.array([[1.0, 0, 0, 0], [0.9999, 0.0141418, 0, 0]])
    clip = Clip("c", [Track("hip", "rotation", [0.0, 1.0], keys),
                      Track("arm", "rotation", [0.0, 1.0], [[0, 1.0, 0, 0]] * 2, meta={"pointer": "/nodes/1/rotation"})])
    _, before, _ = local_pose(skeleton, clip, [-1.0, 0.0], player="three")
    np.testing.assert_array_equal(before[0], before[1])
    assert np.linalg.norm(before[0, 0]) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_array_equal(before[:, 1], [[1.0, 0, 0, 0]] * 2)  # the pointer channel is not played
