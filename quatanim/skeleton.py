"""Node hierarchies: world transforms as played, and world-space (shell) error.

Viewers show world-space motion: a joint's rotation error moves every point of
every descendant, by more the farther the point is. This module is the one
place where a node hierarchy is composed (forward kinematics) and where the
difference of two world transforms is measured; ``quatanim compress``,
``diff --shell`` and ``reduce --distance`` all use it.

- :func:`skeleton_of` reads the hierarchy of an asset: glTF nodes (rest TRS or
  ``matrix``, children), a BVH skeleton (``OFFSET``\\ s, ``End Site``\\ s as
  leaf points) or a USD stage's prims and joints (rest TRS); CSV has none.
- :func:`local_pose` plays a clip's tracks at any times through
  :func:`quatanim.curves.play.play_tracks` (each with its own interpolation, as
  glTF plays it); nodes without a track keep their rest value.
- :func:`world_transforms` composes ``world = parent_world · T · R · S`` (glTF's
  order; column vectors) into a :class:`World`: per time and point, the linear
  part ``(3, 3)`` and the origin ``(3,)``. The points are the skeleton's nodes
  followed by its End Sites (a site moves with its joint, offset by the site's
  ``OFFSET``).
- Two players (``player=``, :data:`PLAYERS`): ``normalised`` plays the glTF
  specification (rotations normalised, then slerped; ``R`` a rotation), ``three``
  plays as three.js r187 does: keys as decoded (float32), ``slerpFlat``
  (:func:`quatanim.curves.three_sample`), and ``R`` from ``Matrix4.compose`` of the
  quaternion as it is (:func:`three_rotation_matrices`: for ``q = s·u`` it is
  ``s² R(u) + (1 - s²) I``, not a rotation).
- :func:`shell_error` is ACL's precise metric taken over the whole sphere: for
  each point, the largest distance between the images under the two transforms
  of a point at distance ``D`` from it (see its docstring: exact, closed form
  for rigid transforms).

The chain levers of ``reduce --distance`` (:func:`chain_levers`) are
computed here too, from the same skeleton. Meshes drawn on these world transforms (linear
blend skinning, the radii of ``compress --shell skin``) are :mod:`quatanim.skinning`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .choices import DEFAULT_PLAYER, PLAYERS
from .errors import InputError
from .io.hierarchy import Skeleton, skeleton_of  # noqa: F401 - the hierarchy an input describes
from .track import Clip

__all__ = ["Skeleton", "World", "skeleton_of", "local_pose", "world_transforms", "shell_error",
           "shell_error_bound", "world_errors", "WorldCache", "rigid_hierarchy", "chain_levers", "displacement",
           "descendants", "RIGID_TOLERANCE", "PLAYERS", "three_rotation_matrices"]

#: Linear parts whose columns are orthonormal within this (max |LᵀL - I|) are treated as rigid
#: (rotations), for which :func:`shell_error` has a closed form.
RIGID_TOLERANCE = 1e-9
#: Linear parts this close to rotations (max |LᵀL - I|) may take :func:`shell_error`'s cheap upper bound.
NEAR_RIGID = 1e-2
#: ... where the bound's slack is at most this share of it (else the exact maximum is computed).
NEAR_RIGID_SLACK = 0.02
#: Bisection steps of the general (non-rigid) shell error: the multiplier is found to the last bit.
_BISECTIONS = 80


@dataclass
class World:
    """World transforms of a skeleton's points at some times.

    Attributes
    ----------
    names : list of str
        Point names: the nodes, then the End Sites.
    times : ndarray, shape (T,)
    linear : ndarray, shape (T, P, 3, 3)
        Rotation times scale of each point's frame in world space (column vectors).
    origin : ndarray, shape (T, P, 3)
        Each point's position.
    """

    names: list[str]
    times: np.ndarray
    linear: np.ndarray
    origin: np.ndarray


def descendants(skeleton: Skeleton) -> list[np.ndarray]:
    """Per node, the points it moves (itself, the nodes below it and their sites), as indices of :class:`World`."""
    n = len(skeleton.names)
    below: list[list[int]] = [[] for _ in range(n)]
    for point, parent in enumerate(skeleton.point_parents):
        k, guard = (point if point < n else int(parent)), 0
        while k >= 0 and guard <= n:
            below[k].append(point)
            k, guard = skeleton.parents[k], guard + 1
    return [np.array(sorted(points), dtype=np.int64) for points in below]


# ---------------------------------------------------------------------------
# Playing and composing


def local_pose(skeleton: Skeleton, clip: Clip | None, times, overrides: dict | None = None,
               player: str = DEFAULT_PLAYER):
    """Each node's local translation, rotation and scale at ``times``, as the clip plays them.

    Parameters
    ----------
    skeleton : Skeleton
    clip : Clip or None
        Its rotation, translation and scale tracks whose target is a node name
        are played with their own interpolation (:func:`quatanim.curves.play.play_tracks`,
        holding the end keys outside their range); other tracks are ignored.
    times : array_like, shape (T,)
    overrides : dict of (str, str) -> ndarray, optional
        ``(node, path) -> values (T, k)`` used instead of playing that track
        (a candidate encoding, already played at ``times`` by ``player``).
    player : {"normalised", "three"}
        ``normalised``: every rotation is normalised (rest, played and overridden values).
        ``three``: the tracks are played as three.js does (``play_tracks(..., player="three")``)
        and no rotation is normalised (rest rotations as the file writes them); a time before 0
        plays as 0, as three's ``AnimationAction`` clamps it (a clip played once and held), and
        ``KHR_animation_pointer`` channels are not played (three's ``GLTFLoader`` skips channels
        without a target node; a separate plugin plays them).

    Returns
    -------
    (translation (T, J, 3), rotation (T, J, 4), scale (T, J, 3))
        Rest values where no track animates a node.
    """
    from .curves.play import play_tracks

    _check_player(player)

    times = np.asarray(times, dtype=np.float64).reshape(-1)
    index = {name: i for i, name in enumerate(skeleton.names)}
    count = times.size
    translation = np.broadcast_to(skeleton.offsets, (count, *skeleton.offsets.shape)).copy()
    rotation = np.broadcast_to(skeleton.rotations, (count, *skeleton.rotations.shape)).copy()
    scale = np.broadcast_to(skeleton.scales, (count, *skeleton.scales.shape)).copy()
    arrays = {"translation": translation, "rotation": rotation, "scale": scale}
    overrides = overrides or {}
    tracks = []
    if clip is not None:
        for track in clip.tracks:
            if track.path in arrays and track.target in index and (track.target, track.path) not in overrides \
                    and not (player == "three" and "pointer" in track.meta):
                tracks.append(track)
    played = np.maximum(times, 0.0) if player == "three" else times
    for track, values in zip(tracks, play_tracks(tracks, played, player=player) if tracks else []):
        arrays[track.path][:, index[track.target]] = values
    for (target, path), values in overrides.items():
        if target in index and path in arrays:
            arrays[path][:, index[target]] = values
    if player == "normalised":
        norms = np.linalg.norm(rotation, axis=-1, keepdims=True)
        rotation /= np.where(norms > 0, norms, 1.0)
    return translation, rotation, scale


def _check_player(player: str) -> None:
    if player not in PLAYERS:
        raise InputError(f"unknown player {player!r}; expected one of {', '.join(PLAYERS)}")


def _rotation_matrices(quats: np.ndarray, player: str = DEFAULT_PLAYER) -> np.ndarray:
    """``(..., 4)`` quaternions -> ``(..., 3, 3)`` rotation parts (active, column vectors), as ``player`` composes."""
    if player == "three":
        return three_rotation_matrices(quats)
    from .convert import to_matrix

    return to_matrix(quats)


def three_rotation_matrices(quats) -> np.ndarray:
    """The upper-left ``(..., 3, 3)`` of three.js's ``Matrix4.compose`` of ``(..., 4)`` quaternions as they are.

    three.js r187 writes ``1 - (yy + zz)``, ``xy - wz``, ... with ``yy = y · 2y`` and never
    normalises, so for ``q = s·u`` (``|u| = 1``) the matrix is ``s² R(u) + (1 - s²) I``: a
    rotation only when ``s = 1``; otherwise it also scales what it moves by about ``s²``.

    Examples
    --------
    >>> m = three_rotation_matrices([0.0, 0.0, 0.0, 1.001])   # 1.001 x (half turn about z)
    >>> np.round(np.diag(m), 6).tolist()   # s^2 (-1, -1, 1) + (1 - s^2)
    [-1.004002, -1.004002, 1.0]
    """
    from .convert import to_matrix

    # three's x·(2y) and 1 - (y·2y + z·2z) are, in floating point, exactly convert's 2(xy) and 1 - 2(y² + z²)
    return to_matrix(quats, normalize=False)


def world_transforms(skeleton: Skeleton, clip: Clip | None = None, times=None, *, pose=None,
                     overrides: dict | None = None, player: str = DEFAULT_PLAYER) -> World:
    """Every point's world transform at ``times``: ``world = parent_world · T · R · S``.

    Parameters
    ----------
    skeleton : Skeleton
    clip : Clip, optional
        Played with :func:`local_pose` (nodes without a track keep their rest values).
    times : array_like, shape (T,)
    pose : tuple, optional
        ``(translation, rotation, scale)`` as :func:`local_pose` returns, instead of ``clip``.
    overrides : dict, optional
        Passed to :func:`local_pose`.
    player : {"normalised", "three"}
        Passed to :func:`local_pose`; ``three`` composes ``R`` as three.js does
        (:func:`three_rotation_matrices`, the quaternion as it is).

    Returns
    -------
    World
        Nodes in the skeleton's order, then its End Sites (each at its ``OFFSET`` in its
        joint's frame, with the joint's linear part).

    Examples
    --------
    >>> skeleton = Skeleton(["hip", "knee"], [-1, 0], [[0, 1, 0], [0, -0.5, 0]])
    >>> world = world_transforms(skeleton, None, [0.0])
    >>> world.origin[0, 1].tolist()
    [0.0, 0.5, 0.0]
    """
    times = np.zeros(1) if times is None else np.asarray(times, dtype=np.float64).reshape(-1)
    _check_player(player)
    if pose is None:
        pose = local_pose(skeleton, clip, times, overrides, player)
    translation, rotation, scale = pose
    count, n = times.size, len(skeleton.names)
    local = _rotation_matrices(rotation, player) * scale[..., None, :]  # R · diag(S): scale the columns
    offsets = translation
    for node, matrix in skeleton.matrices.items():
        local[:, node] = matrix[:3, :3]
        offsets[:, node] = matrix[:3, 3]
    sites = skeleton.sites
    linear = np.empty((count, n + len(sites), 3, 3))
    origin = np.empty((count, n + len(sites), 3))
    parents = np.asarray(skeleton.parents, dtype=np.int64)
    for level in skeleton.levels():
        roots = level[parents[level] < 0]
        inner = level[parents[level] >= 0]
        linear[:, roots] = local[:, roots]
        origin[:, roots] = offsets[:, roots]
        if inner.size:
            above = parents[inner]
            linear[:, inner] = np.matmul(linear[:, above], local[:, inner])
            origin[:, inner] = origin[:, above] + np.einsum("tnij,tnj->tni", linear[:, above], offsets[:, inner])
    if sites:
        joints = np.array([p for p, _, _ in sites], dtype=np.int64)
        site_offsets = np.array([o for _, o, _ in sites])
        linear[:, n:] = linear[:, joints]
        origin[:, n:] = origin[:, joints] + np.einsum("tnij,nj->tni", linear[:, joints], site_offsets)
    return World(skeleton.point_names, times, linear, origin)


# ---------------------------------------------------------------------------
# Shell error


def _vee(m: np.ndarray) -> np.ndarray:
    """The axial vector of the skew part of ``(..., 3, 3)`` matrices: ``sin θ · axis`` for a rotation."""
    return 0.5 * np.stack((m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]),
                          axis=-1)


def shell_error(a_linear, a_origin, b_linear, b_origin, shell: float, rigid: bool | None = None,
                upper: bool = False) -> np.ndarray:
    """The largest distance between the images under two transforms of a point at ``shell`` from the origin.

    For transforms ``A(p) = L_A p + o_A`` and ``B(p) = L_B p + o_B`` (a joint's
    frame in world space, as played by two files) this is
    ``max_{|u| = 1} |(L_A - L_B) D u + (o_A - o_B)|``: the worst displacement of any
    point of the sphere of radius ``D`` around the joint, ACL's shell metric taken
    over the whole sphere rather than at a few vertices. It is **exact**:

    - rigid transforms (``L_A``, ``L_B`` rotations; :data:`RIGID_TOLERANCE`): with
      ``R = L_Aᵀ L_B`` a rotation by ``θ`` about ``n`` and ``δ = L_Aᵀ (o_A - o_B)``
      split into ``δ∥`` (along ``n``) and ``δ⊥``, ``I - R`` maps the unit sphere onto
      the disk of radius ``c = 2 sin(θ/2)`` perpendicular to ``n``, so the maximum is
      ``sqrt((c D + |δ⊥|)² + |δ∥|²)`` (``|δ|`` when ``θ = 0``; ``c D`` when ``δ = 0``);
    - otherwise the maximum of the quadratic ``|M u + b|²`` on the unit sphere
      (``M = D (L_A - L_B)``, ``b = o_A - o_B``), from the stationarity condition
      ``(MᵀM - λ I) u = -Mᵀ b`` in the eigenbasis of ``MᵀM``, with the multiplier
      ``λ ≥`` the largest eigenvalue found by bisection to machine precision
      (including the degenerate case where ``Mᵀ b`` has no component along the top
      eigenvector).

    Parameters
    ----------
    a_linear, b_linear : array_like, shape (..., 3, 3)
    a_origin, b_origin : array_like, shape (..., 3)
    shell : float or array_like, shape broadcastable to (...)
        The radius ``D`` (file units), one for all or one per point (per-node shells); 0 gives the
        distance of the origins.
    rigid : bool, optional
        True when the caller knows every linear part is a rotation (a hierarchy without scale):
        the check is skipped. By default each pair is checked.
    upper : bool
        Searches that only compare the error with a bound may take, for pairs that are nearly but not
        exactly rigid (``|LᵀL - I|`` within :data:`NEAR_RIGID`: three.js's compose of a quaternion a
        few 1e-5 off unit length), the cheap upper bound of :func:`_near_rigid_shell` instead of the
        exact maximum where it is tight (never below it; above it by at most :data:`NEAR_RIGID_SLACK`
        of itself).

    Returns
    -------
    ndarray, shape (...)
        In file units.

    Examples
    --------
    >>> turn = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])   # 90° about z
    >>> round(float(shell_error(np.eye(3), np.zeros(3), turn, np.zeros(3), 2.0)), 12)   # 2 · 2 sin(45°)
    2.828427124746
    """
    la, lb = np.asarray(a_linear, dtype=np.float64), np.asarray(b_linear, dtype=np.float64)
    delta = np.asarray(a_origin, dtype=np.float64) - np.asarray(b_origin, dtype=np.float64)
    la, lb = np.broadcast_arrays(la, lb)
    delta = np.broadcast_to(delta, la.shape[:-1])
    shape = la.shape[:-2]
    shells = np.broadcast_to(np.asarray(shell, dtype=np.float64), shape).reshape(-1)
    la, lb, delta = la.reshape(-1, 3, 3), lb.reshape(-1, 3, 3), delta.reshape(-1, 3)
    out = np.empty(la.shape[0])
    if rigid:
        out[:] = _rigid_shell(la, lb, delta, shells)
        return out.reshape(shape)
    deviations = [_gram_deviation(linear) for linear in (la, lb)]  # (E = LᵀL - I, max |E|) per side
    rigid = (deviations[0][1] <= RIGID_TOLERANCE) & (deviations[1][1] <= RIGID_TOLERANCE)
    if rigid.all():
        out[:] = _rigid_shell(la, lb, delta, shells)
    elif rigid.any():
        out[rigid] = _rigid_shell(la[rigid], lb[rigid], delta[rigid], shells[rigid])
    general = ~rigid
    if upper and general.any():
        near = np.flatnonzero(general & (deviations[0][1] <= NEAR_RIGID) & (deviations[1][1] <= NEAR_RIGID))
        bound, slack = _near_rigid_shell(la[near], lb[near], deviations[0][0][near], deviations[1][0][near],
                                         delta[near], shells[near])
        tight = slack <= NEAR_RIGID_SLACK * bound  # else the exact maximum (a real scale, say)
        out[near[tight]] = bound[tight]
        general[near[tight]] = False
    if general.any():
        out[general] = _general_shell(shells[general, None, None] * (la[general] - lb[general]), delta[general])
    return out.reshape(shape)


def _gram_deviation(linear: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``E = LᵀL - I`` of ``(n, 3, 3)`` linear parts and ``max |E|`` (0 for a rotation)."""
    gram = _transposed_product(linear, linear)
    gram[:, [0, 1, 2], [0, 1, 2]] -= 1.0
    return gram, np.abs(gram).reshape(-1, 9).max(axis=1)


def _near_rigid_shell(la, lb, ea, eb, delta, shell) -> tuple[np.ndarray, np.ndarray]:
    """An upper bound of the shell error of nearly rigid pairs, and its slack: the rigid formula on their
    nearest rotations, plus (the slack) ``D`` times what the linear parts differ from them.

    ``Q = L (I - E / 2)`` with ``E = LᵀL - I`` (one Newton–Schulz step) and
    ``|M u + b| <= |D (Q_A - Q_B) u + b| + D (|L_A - Q_A| + |L_B - Q_B|)`` (Frobenius norms bound the
    spectral ones), where ``|L - Q| = |L E| / 2 <= sqrt(1 + |E|) |E| / 2``; the first term by
    :func:`_rigid_shell`, with ``D |QᵀQ - I|`` (twice, and ``|δ|`` times it) added for what ``Q`` is not a
    rotation: ``QᵀQ - I = -3/4 E² + 1/4 E³`` (``E`` symmetric), at most ``3/4 |E|² + 1/4 |E|³``.
    """
    parts = []
    for linear, e in ((la, ea), (lb, eb)):
        size = np.linalg.norm(e.reshape(-1, 9), axis=1)
        q = linear - 0.5 * np.matmul(linear, e)
        parts.append((q, 0.5 * np.sqrt(1.0 + size) * size, 0.75 * size**2 + 0.25 * size**3))
    (qa, da, fa), (qb, db, fb) = parts
    slack = shell * (da + db + 2.0 * (fa + fb)) + np.linalg.norm(delta, axis=1) * fa
    return _rigid_shell(qa, qb, delta, shell) + slack, slack


def _transposed_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``aᵀ b`` for stacks of 3x3 matrices (matmul: measured 2.5x faster than einsum or broadcasting here)."""
    return np.matmul(np.swapaxes(a, -1, -2), b)


def _rigid(linear: np.ndarray, tolerance: float = RIGID_TOLERANCE) -> np.ndarray:
    """Which ``(n, 3, 3)`` linear parts are rotations within ``tolerance`` (max ``|LᵀL - I|``)."""
    gram = _transposed_product(linear, linear)
    gram[:, [0, 1, 2], [0, 1, 2]] -= 1.0
    return np.abs(gram).reshape(-1, 9).max(axis=1) <= tolerance


def _rigid_shell(la: np.ndarray, lb: np.ndarray, delta: np.ndarray, shell) -> np.ndarray:
    relative = _transposed_product(la, lb)  # R = L_Aᵀ L_B
    sine_axis = _vee(relative)
    sine = np.linalg.norm(sine_axis, axis=-1)
    cosine = 0.5 * (relative[:, 0, 0] + relative[:, 1, 1] + relative[:, 2, 2] - 1.0)  # the trace, in its order
    theta = np.arctan2(sine, cosine)
    chord = 2.0 * np.sin(0.5 * theta)
    local = la[:, 0] * delta[:, 0, None] + la[:, 1] * delta[:, 1, None] + la[:, 2] * delta[:, 2, None]  # L_Aᵀ δ
    # The axis: from the skew part, or for θ near π (sin θ ≈ 0, cos θ ≈ -1) from R + I = 2 n nᵀ.
    axis = np.zeros_like(local)
    small = sine > 1e-8
    axis[small] = sine_axis[small] / sine[small, None]
    flipped = ~small & (cosine < 0)
    if flipped.any():
        sym = relative[flipped] + np.eye(3)
        column = np.argmax(np.einsum("nii->ni", sym), axis=1)
        picked = sym[np.arange(sym.shape[0]), :, column]
        axis[flipped] = picked / np.linalg.norm(picked, axis=1, keepdims=True)
    along = np.sum(local * axis, axis=1)
    across = np.sqrt(np.maximum(np.sum(local * local, axis=1) - along**2, 0.0))
    return np.hypot(chord * shell + across, along)


def _general_shell(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``max_{|u|=1} |M u + b|`` for ``(n, 3, 3)`` matrices ``M`` and ``(n, 3)`` vectors ``b``."""
    h, q = np.linalg.eigh(np.einsum("nji,njk->nik", m, m))  # ascending eigenvalues of MᵀM
    g = np.einsum("nji,nj->ni", q, np.einsum("nji,nj->ni", m, b))  # Qᵀ Mᵀ b
    top = h[:, 2]
    lo, hi = top.copy(), top + np.linalg.norm(g, axis=1) + 1e-300
    squares, active = g**2, np.arange(top.size)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(_BISECTIONS):  # Σ g_i² / (λ - h_i)² = 1, decreasing in λ > h_max
            low, high = lo[active], hi[active]
            mid = 0.5 * (low + high)
            gap = mid[:, None] - h[active]
            ratio = np.where(gap > 0, squares[active] / gap**2, np.inf)
            inside = np.sum(np.where(np.isnan(ratio), np.inf, ratio), axis=1) > 1.0
            lo[active], hi[active] = np.where(inside, mid, low), np.where(inside, high, mid)
            # a step that moved neither end repeats itself: that pair has converged
            active = active[(lo[active] != low) | (hi[active] != high)]
            if not active.size:
                break
        gap = hi[:, None] - h
        y = np.where(gap > 0, g / gap, 0.0)
        y = np.where(np.isfinite(y), y, 0.0)
    # |y| = 1 at the root; where g has no component along the top eigenvector (the degenerate case,
    # λ = h_max) the top coordinate takes what the others leave of the unit length.
    rest = 1.0 - np.sum(y[:, :2] ** 2, axis=1)
    y[:, 2] = np.where(y[:, 2] < 0, -1.0, 1.0) * np.sqrt(np.maximum(rest, 0.0))
    y /= np.maximum(np.linalg.norm(y, axis=1, keepdims=True), 1e-300)
    value = np.sum(h * y**2, axis=1) + 2.0 * np.sum(g * y, axis=1)
    value = np.maximum(value, h[:, 2] + 2.0 * np.abs(g[:, 2]))  # the top eigenvector, either sign
    return np.sqrt(np.maximum(value + np.einsum("ni,ni->n", b, b), 0.0))


def shell_error_bound(angle, offset, lever, shell: float) -> np.ndarray:
    """``2 sin(angle/2) (lever + shell) + |offset|``: how far a local rotation error ``angle`` and
    translation error ``offset`` of one joint can move a point ``lever`` away from it, at ``shell``.

    The triangle inequality through a rigid hierarchy: perturbing joint ``k``'s local
    transform moves the shell around a descendant ``j`` by at most this, with ``lever`` the
    distance from ``k`` to ``j``; perturbations of several joints add up at most.
    """
    angle = np.asarray(angle, dtype=np.float64)
    return 2.0 * np.sin(0.5 * angle) * (np.asarray(lever, dtype=np.float64) + shell) + np.asarray(offset)


# ---------------------------------------------------------------------------
# Chains: the static-offset levers of ``reduce --distance``


def chains(clip: Clip, tolerance: float, distance: float, skeleton: Skeleton | None, errors=None, distances=None):
    """Per rotation target: (angle tolerance, lever, [(chain id, r_iC)]), the chain counts and the budget.

    ``reduce --distance`` (see :mod:`quatanim.reduce`, "Distance and hierarchies"):
    the displacement budget ``T = 2 D sin(θ/2)`` of every chain end is split evenly over
    the chain's animated rotation joints, each joint taking the smallest angle its chains
    allow. Bone lengths are the rest offsets (the longest key where a translation track
    animates one).
    """
    budget = 2.0 * distance * math.sin(tolerance / 2.0)
    errors, distances, budgets = errors or {}, distances or {}, []  # per node (reduce: "Per-node bounds")
    rotated = {t.target for t in clip.tracks if t.path == "rotation"}
    joints: dict[str, list[tuple[int, float]]] = {name: [] for name in rotated}
    counts: list[int] = []
    index = {name: i for i, name in enumerate(skeleton.names)} if skeleton is not None else {}
    if skeleton is not None:
        n = len(skeleton.names)
        lengths = np.linalg.norm(skeleton.offsets, axis=1)
        for track in clip.tracks:  # animated bone lengths: the longest key
            if track.path == "translation" and track.target in index:
                lengths[index[track.target]] = max(lengths[index[track.target]],
                                                   float(np.max(np.linalg.norm(track.values, axis=1))))
        has_child = [False] * n
        for i, p in enumerate(skeleton.parents):
            if 0 <= p < n:
                has_child[p] = True
        for leaf in (i for i in range(n) if not has_child[i]):
            path = []
            k, guard = leaf, 0
            while 0 <= k < n and guard <= n:
                path.append(k)
                k, guard = skeleton.parents[k], guard + 1
            animated = [k for k in path if skeleton.names[k] in rotated]
            if not animated:
                continue
            chain = len(counts)
            counts.append(len(animated))
            end = distances.get(skeleton.names[leaf], distance)
            budgets.append(min((errors[skeleton.names[k]] for k in path if skeleton.names[k] in errors),
                               default=2.0 * end * math.sin(tolerance / 2.0)))
            reach = end + skeleton.ends.get(leaf, 0.0)  # from joint path[i] to the chain end
            for k in path:  # leaf first, going up
                if skeleton.names[k] in rotated:
                    joints[skeleton.names[k]].append((chain, reach))
                reach += lengths[k]
    for name in rotated:  # not in the hierarchy: a chain of its own
        if not joints[name]:
            end = distances.get(name, distance)
            joints[name].append((len(counts), end))
            budgets.append(errors.get(name, 2.0 * end * math.sin(tolerance / 2.0)))
            counts.append(1)
    result = {}
    for name, links in joints.items():
        angles = [2.0 * math.asin(min(1.0, budgets[c] / (2.0 * counts[c] * max(r, 1e-300)))) for c, r in links]
        result[name] = (min(angles), max(r for _, r in links), links)
    return result, counts, (budgets if errors or distances else budget)


def chain_levers(clip: Clip, distance: float, skeleton: Skeleton | None) -> dict[str, float]:
    """Per rotation target of ``clip``: its lever at ``distance``, as ``reduce(..., distance=D)`` uses it.

    The lever is ``D`` plus the bone lengths from the joint to the farthest end of
    its chains (``D`` alone without a hierarchy). :func:`displacement` turns an
    angle into the displacement of that chain end.
    """
    found, _, _ = chains(clip, 0.0, float(distance), skeleton)
    return {name: lever for name, (_, lever, _) in found.items()}


def displacement(angle, lever):
    """``2 lever sin(angle / 2)``: how far a rotation error ``angle`` (radians) moves a point ``lever`` away."""
    return 2.0 * np.asarray(lever, dtype=np.float64) * np.sin(np.asarray(angle, dtype=np.float64) / 2.0)


def chain_error(found, errors: dict[str, float], counts) -> float:
    """The largest chain-end displacement the per-joint angle ``errors`` can add up to (see :func:`chains`)."""
    total = [0.0] * len(counts)
    for name, (_, _, links) in found.items():
        for chain, reach in links:
            total[chain] += 2.0 * reach * math.sin(errors.get(name, 0.0) / 2.0)
    return max(total, default=0.0)


# ---------------------------------------------------------------------------
# Two animations compared in world space

#: World transforms are composed for at most this many (time, point) pairs at once (bounded memory).
CHUNK_POINTS = 400_000


def world_errors(skeleton_a: Skeleton, clip_a: Clip | None, skeleton_b: Skeleton, clip_b: Clip | None, times,
                 shell: float, overrides_b: dict | None = None,
                 world_a: World | None = None, rigid: bool | None = None,
                 player: str = DEFAULT_PLAYER, upper: bool = False) -> tuple[list[str], np.ndarray]:
    """The shell error (:func:`shell_error`) of every point the two skeletons share, at ``times``.

    Each clip is played on its own skeleton (:func:`world_transforms`); points are
    matched by name (nodes, then End Sites, in ``skeleton_a``'s order). An End Site
    of ``skeleton_a`` whose joint is in ``skeleton_b`` but which ``skeleton_b`` lacks
    (a glTF converted from the BVH has no End Site nodes) is placed on ``skeleton_b``'s
    joint at the same offset. ``shell`` is one radius, or one per point of ``skeleton_a`` (nodes, then
    End Sites). ``world_a``, when given, is ``clip_a``'s :class:`World` at ``times``
    (computed once by a caller that compares many candidates against it). Both clips are
    played by ``player`` (``clip_a`` only when ``world_a`` is not given); ``rigid`` is ignored
    for the ``three`` player, whose linear parts are rotations only for unit quaternions. ``upper``
    is passed to :func:`shell_error` (a search's cheap upper bound for nearly rigid pairs).

    Returns
    -------
    (names, errors)
        ``errors`` has shape ``(T, len(names))``, in file units.
    """
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    _check_player(player)
    rigid = None if player == "three" else rigid
    have = set(skeleton_b.point_names)
    joints_b = {name: i for i, name in enumerate(skeleton_b.names)}
    extra = [(joints_b[skeleton_a.names[p]], offset, name) for p, offset, name in skeleton_a.sites
             if name not in have and skeleton_a.names[p] in joints_b]
    if extra:
        skeleton_b = replace(skeleton_b, sites=[*skeleton_b.sites, *extra], ends={})
    names_b = {name: i for i, name in enumerate(skeleton_b.point_names)}
    shared = [(i, names_b[name]) for i, name in enumerate(skeleton_a.point_names) if name in names_b]
    ia = np.array([i for i, _ in shared], dtype=np.int64)
    ib = np.array([j for _, j in shared], dtype=np.int64)
    errors = np.empty((times.size, len(shared)))
    shell = np.asarray(shell, dtype=np.float64)
    shell = shell[ia] if shell.ndim else shell
    points = max(len(skeleton_a.point_names), len(skeleton_b.point_names), 1)
    step = max(1, CHUNK_POINTS // points)
    for first in range(0, times.size, step):
        part = times[first:first + step]
        if world_a is None:
            world_part = world_transforms(skeleton_a, clip_a, part, player=player)
        else:
            world_part = World(world_a.names, part, world_a.linear[first:first + step],
                               world_a.origin[first:first + step])
        chunk = None if overrides_b is None else {key: np.asarray(values)[first:first + step]
                                                  for key, values in overrides_b.items()}
        world_b = world_transforms(skeleton_b, clip_b, part, overrides=chunk, player=player)
        errors[first:first + step] = shell_error(world_part.linear[:, ia], world_part.origin[:, ia],
                                                 world_b.linear[:, ib], world_b.origin[:, ib], shell, rigid,
                                                 upper)
    return [skeleton_a.point_names[i] for i in ia], errors


class WorldCache:
    """World transforms and shell errors of a pose, updated joint by joint (for searches over storages).

    Holds the pose (local translation, rotation, scale per node at ``times``), its :class:`World`
    and the shell error of every point against ``reference`` (a :class:`World` at the same times).
    :meth:`trial` recomposes only the subtree of the node whose local value changes and returns the
    largest error anywhere with that change; :meth:`commit` keeps it. ``player`` composes the pose
    (which it played: :func:`local_pose`) and the trial values; with ``three`` no rotation is
    normalised and ``rigid`` is ignored. ``shell`` is one radius or one per point; ``weights`` (one per
    point, default 1) scale each point's error before the maximum (a per-node bound ``b`` gives weight
    ``1 / b``: the maximum is then the largest share of its bound); ``upper`` is passed to
    :func:`shell_error`.
    """

    def __init__(self, skeleton: Skeleton, pose, reference: World, shell, rigid: bool | None = None,
                 player: str = DEFAULT_PLAYER, weights=None, upper: bool = False):
        _check_player(player)
        self.skeleton = skeleton
        self.translation, self.rotation, self.scale = (np.array(a, dtype=np.float64) for a in pose)
        self.reference = reference
        points = len(skeleton.point_names)
        self.shell = np.broadcast_to(np.asarray(shell, dtype=np.float64), (points,))
        self.weights = np.ones(points) if weights is None else np.broadcast_to(np.asarray(weights, float), (points,))
        self.player = player
        self.rigid = None if player == "three" else rigid
        self.upper = upper
        self.world = world_transforms(skeleton, None, reference.times,
                                      pose=(self.translation.copy(), self.rotation, self.scale), player=player)
        self.errors = shell_error(reference.linear, reference.origin, self.world.linear, self.world.origin,
                                  self.shell, self.rigid, upper) * self.weights
        self.below = descendants(skeleton)
        order = [node for level in skeleton.levels() for node in level]
        self.rank = np.empty(len(order), dtype=np.int64)
        self.rank[order] = np.arange(len(order))
        self._pending = None

    def _compose(self, nodes: np.ndarray, translation, rotation, scale):
        """Linear parts and origins of ``nodes`` (a subtree, any order) with the given pose of those nodes."""
        skeleton = self.skeleton
        n = len(skeleton.names)
        nodes = nodes[nodes < n]
        nodes = nodes[np.argsort(self.rank[nodes], kind="stable")]
        local = _rotation_matrices(rotation, self.player) * scale[..., None, :]
        offsets = translation.copy()
        slot = {int(node): i for i, node in enumerate(nodes)}
        for node, matrix in skeleton.matrices.items():
            if node in slot:
                local[:, slot[node]] = matrix[:3, :3]
                offsets[:, slot[node]] = matrix[:3, 3]
        linear = np.empty_like(local)
        origin = np.empty_like(offsets)
        for i, node in enumerate(nodes):
            parent = skeleton.parents[node]
            if parent < 0:
                linear[:, i], origin[:, i] = local[:, i], offsets[:, i]
                continue
            if parent in slot:
                parent_linear, parent_origin = linear[:, slot[parent]], origin[:, slot[parent]]
            else:
                parent_linear, parent_origin = self.world.linear[:, parent], self.world.origin[:, parent]
            linear[:, i] = np.matmul(parent_linear, local[:, i])
            origin[:, i] = parent_origin + np.einsum("tij,tj->ti", parent_linear, offsets[:, i])
        return nodes, slot, linear, origin

    def trial(self, node: int, path: str, values: np.ndarray) -> float:
        """The largest shell error over every point and time if ``node``'s ``path`` took ``values`` (T, k)."""
        points = self.below[node]
        n = len(self.skeleton.names)
        nodes = points[points < n]
        translation = self.translation[:, nodes].copy()
        rotation = self.rotation[:, nodes].copy()
        scale = self.scale[:, nodes].copy()
        column = int(np.flatnonzero(nodes == node)[0])
        target = {"translation": translation, "rotation": rotation, "scale": scale}[path]
        values = np.asarray(values, dtype=np.float64)
        if path == "rotation" and self.player == "normalised":
            values = values / np.linalg.norm(values, axis=-1, keepdims=True)
        target[:, column] = values
        ordered, slot, linear, origin = self._compose(nodes, translation, rotation, scale)
        all_linear = np.empty((linear.shape[0], points.size, 3, 3))
        all_origin = np.empty((linear.shape[0], points.size, 3))
        index = {int(p): i for i, p in enumerate(points)}
        joints = np.flatnonzero(points < n)
        composed = [slot[int(p)] for p in points[joints]]
        all_linear[:, joints], all_origin[:, joints] = linear[:, composed], origin[:, composed]
        for site, (joint, offset, _) in enumerate(self.skeleton.sites):
            point = n + site
            if point in index:
                joint_linear = linear[:, slot[joint]]
                all_linear[:, index[point]] = joint_linear
                all_origin[:, index[point]] = origin[:, slot[joint]] + joint_linear @ offset
        errors = shell_error(self.reference.linear[:, points], self.reference.origin[:, points], all_linear,
                             all_origin, self.shell[points], self.rigid, self.upper) * self.weights[points]
        rest = np.delete(self.errors, points, axis=1)
        self._pending = (node, path, values, points, all_linear, all_origin, errors)
        return float(max(errors.max(initial=0.0), rest.max(initial=0.0)))

    @property
    def pending(self):
        """The change of the last :meth:`trial` (to :meth:`commit` later, after other trials)."""
        return self._pending

    def commit(self, pending=None) -> None:
        """Keep the change of the last :meth:`trial` (or ``pending``, one :attr:`pending` kept earlier)."""
        node, path, values, points, linear, origin, errors = self._pending if pending is None else pending
        {"translation": self.translation, "rotation": self.rotation, "scale": self.scale}[path][:, node] = values
        self.world.linear[:, points] = linear
        self.world.origin[:, points] = origin
        self.errors[:, points] = errors
        self._pending = None


def rigid_hierarchy(skeleton: Skeleton, *clips) -> bool:
    """True when every world transform of ``skeleton`` playing ``clips`` is a rotation: unit rest scales,
    rotation-only ``matrix`` nodes, and no scale track (so :func:`shell_error` may skip its check)."""
    if not np.allclose(skeleton.scales, 1.0, rtol=0, atol=RIGID_TOLERANCE):
        return False
    for matrix in skeleton.matrices.values():
        gram = matrix[:3, :3].T @ matrix[:3, :3]
        if np.abs(gram - np.eye(3)).max() > RIGID_TOLERANCE:
            return False
    return not any(t.path == "scale" for clip in clips if clip is not None for t in clip.tracks)
