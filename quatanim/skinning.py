"""Meshes as a viewer draws them: linear blend skinning, rigid meshes, morph targets, and the radii of
``compress --shell skin``.

The joints' world transforms come from :mod:`quatanim.skeleton` (the one place that composes a
hierarchy, with either player); this module blends them per vertex, as the glTF specification and
three.js do:

- :func:`meshes_of`: every mesh a file draws (glTF nodes with a ``mesh``), from the reader's plain
  arrays (:attr:`quatanim.io.gltf.GltfSource.geometry`) and the node names;
- :func:`skin_vertices`: every vertex at any times, ``v' = Σ_j w_j · world_j · IBM_j · v`` (rigid:
  ``world_node · v``), morph targets first; :func:`skin_errors`: how far two animations draw them apart;
- :func:`skin_bounds`: per node, the radius of the vertices it moves and its share of a bound, with the
  proof that a bound on every joint's shell error at its radius bounds every drawn vertex.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .choices import DEFAULT_PLAYER, PLAYERS
from .errors import InputError, SkinWeightWarning
from .skeleton import CHUNK_POINTS, Skeleton, World, world_transforms
from .track import Asset, Clip

__all__ = ["WEIGHT_SUM_TOLERANCE", "Mesh", "meshes_of", "morph_weights", "skin_vertices", "skin_errors", "SkinBounds",
           "skin_bounds"]

#: Vertex weights whose sum differs from 1 by more than this get a :class:`SkinWeightWarning`.
WEIGHT_SUM_TOLERANCE = 2e-3
#: Vertices skinned at once: (times x vertices) of one chunk (bounded memory).
CHUNK_VERTICES = 200_000


@dataclass
class Mesh:
    """A mesh as a viewer draws it (from the reader's arrays, :attr:`quatanim.io.gltf.GltfSource.geometry`).

    Attributes
    ----------
    name : str
        The mesh's name (``mesh<i>``), with ``@<node>`` when the mesh is drawn by several nodes.
    node : str
        The node that draws it (for a skinned mesh its transform is ignored, as glTF says).
    positions : ndarray, shape (V, 3)
        Bind-pose positions (every primitive, concatenated).
    joints : list of str, optional
        The skin's joint node names (None: a rigid mesh, moved by ``node``).
    inverse_binds : ndarray, shape (J, 4, 4), optional
    influences : ndarray of int, shape (V, 4 n), optional
        Indices into ``joints``; ``weights`` (V, 4 n) beside them (every JOINTS_n/WEIGHTS_n set).
    targets : ndarray, shape (K, V, 3)
        Morph target position deltas; ``default_weights`` (K,) when no track animates them.
    """

    name: str
    node: str
    positions: np.ndarray
    joints: list[str] | None = None
    inverse_binds: np.ndarray | None = None
    influences: np.ndarray | None = None
    weights: np.ndarray | None = None
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    default_weights: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def skinned(self) -> bool:
        return self.joints is not None

    def blend(self, player: str = "normalised") -> np.ndarray:
        """The weights of every joint per vertex, shape (V, J), as ``player`` uses them.

        ``normalised`` (the glTF specification): every JOINTS_n/WEIGHTS_n set, as stored (the
        specification requires them to sum to 1; the sum is not corrected). ``three``: three.js's
        ``GLTFLoader`` reads JOINTS_0/WEIGHTS_0 only and ``normalizeSkinWeights`` divides them by
        their sum (``(1, 0, 0, 0)`` when it is 0).
        """
        count, joints = self.positions.shape[0], len(self.joints)
        influences, weights = self.influences, self.weights
        if player == "three":
            influences, weights = influences[:, :4], weights[:, :4].copy()
            total = weights.sum(axis=1)
            weights[total == 0] = (1.0, 0.0, 0.0, 0.0)
            weights /= np.where(total == 0, 1.0, total)[:, None]
        matrix = np.zeros((count, joints))
        rows = np.repeat(np.arange(count), influences.shape[1])
        np.add.at(matrix, (rows, np.clip(influences.ravel(), 0, joints - 1)), weights.ravel())
        return matrix



def meshes_of(asset: Asset) -> list[Mesh]:
    """Every mesh ``asset`` draws (glTF: each node with a ``mesh``), skinned or rigid; [] without any."""
    geometry = getattr(asset.source, "geometry", None) if asset.source is not None else None
    if geometry is None:
        return []
    names = list(getattr(asset.source, "node_names", None) or [])
    counts: dict[int, int] = {}
    for mesh in geometry.meshes:
        counts[mesh.mesh] = counts.get(mesh.mesh, 0) + 1
    found = []
    for mesh in geometry.meshes:
        label = mesh.name if counts[mesh.mesh] == 1 else f"{mesh.name}@{names[mesh.node]}"
        built = Mesh(label, names[mesh.node], mesh.positions, targets=mesh.targets,
                     default_weights=mesh.default_weights)
        if mesh.skin is not None:
            skin = geometry.skins[mesh.skin]
            built.joints = [names[j] for j in skin.joints]
            built.inverse_binds = skin.inverse_binds
            built.influences, built.weights = mesh.joints, mesh.weights
            if mesh.joints.size and int(mesh.joints.max()) >= len(skin.joints):
                raise InputError(f"mesh {mesh.name!r}: a JOINTS value is {int(mesh.joints.max())}, but "
                                 f"{skin.name} has {len(skin.joints)} joints; expected indices below that",
                                 asset.path)
        found.append(built)
    return found


def _node_index(skeleton: Skeleton, name: str, mesh: Mesh) -> int:
    try:
        return skeleton.names.index(name)
    except ValueError:
        raise InputError(f"mesh {mesh.name!r} is moved by node {name!r}, which the other file does not have; "
                         "expected both files to share the mesh's joints") from None


def morph_weights(mesh: Mesh, clip: Clip | None, times, player: str = DEFAULT_PLAYER) -> np.ndarray:
    """The morph target weights of ``mesh`` at ``times``, shape (T, K): its node's ``weights`` track as
    ``player`` plays it, else the default weights."""
    from .curves.play import play_tracks

    times = np.asarray(times, dtype=np.float64).reshape(-1)
    count = mesh.targets.shape[0]
    track = None if clip is None else next((t for t in clip.tracks if t.target == mesh.node and t.path == "weights"
                                            and t.values.shape[1] == count), None)
    if track is None:
        return np.broadcast_to(mesh.default_weights[:count], (times.size, count))
    return play_tracks([track], times, player=player)[0]


def skin_vertices(skeleton: Skeleton, mesh: Mesh, clip: Clip | None, times, player: str = "normalised",
                  world: World | None = None) -> np.ndarray:
    """Every vertex of ``mesh`` as drawn at ``times``, world space, shape (T, V, 3).

    Morph targets first (``v = v₀ + Σ_k w_k δ_k``, glTF 3.7.2.2), then:

    - skinned: linear blend skinning, ``v' = Σ_j w_j · world_j · IBM_j · v`` (glTF 3.7.3.3; the mesh node's
      own transform is ignored). three.js draws the same: ``GLTFLoader`` binds with an identity
      ``bindMatrix`` and in its default "attached" mode ``bindMatrixInverse`` is the inverse of the mesh's
      ``matrixWorld``, which cancels the ``matrixWorld`` it is drawn with;
    - rigid: ``v' = world_node · v``.

    ``player`` chooses how the hierarchy is played (:func:`world_transforms`) and the weights
    (:meth:`Mesh.blend`). ``world`` is the skeleton's :class:`World` at ``times`` when the caller has it.
    The skinning matrices are blended per vertex (one matrix product over the joints), in chunks of
    :data:`CHUNK_VERTICES` (time, vertex) pairs.

    Examples
    --------
    >>> skeleton = Skeleton(["bone"], [-1], [[0.0, 1.0, 0.0]])
    >>> mesh = Mesh("box", "bone", np.array([[1.0, 0.0, 0.0]]))
    >>> skin_vertices(skeleton, mesh, None, [0.0]).tolist()   # rigid: the bone's frame
    [[[1.0, 1.0, 0.0]]]
    """
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    if world is None:
        world = world_transforms(skeleton, clip, times, player=player)
    count = mesh.positions.shape[0]
    morphed = mesh.targets.shape[0] > 0 and mesh.targets.shape[1] == count
    weights_k = morph_weights(mesh, clip, times, player) if morphed else None
    if mesh.skinned:
        nodes = np.array([_node_index(skeleton, name, mesh) for name in mesh.joints], dtype=np.int64)
        blend = mesh.blend(player)  # (V, J)
        ibm = mesh.inverse_binds
    else:
        nodes = np.array([_node_index(skeleton, mesh.node, mesh)], dtype=np.int64)
        blend = np.ones((count, 1))
        ibm = np.eye(4)[None]
    out = np.empty((times.size, count, 3))
    step = max(1, CHUNK_VERTICES // max(count, 1))
    for first in range(0, times.size, step):
        part = slice(first, first + step)
        linear = world.linear[part][:, nodes]  # (t, J, 3, 3)
        skin_linear = linear @ ibm[:, :3, :3]
        skin_origin = np.einsum("tjab,jb->tja", linear, ibm[:, :3, 3]) + world.origin[part][:, nodes]
        matrices = np.concatenate((skin_linear, skin_origin[..., None]), axis=-1)  # (t, J, 3, 4)
        blended = np.matmul(blend, matrices.reshape(matrices.shape[0], len(nodes), 12)).reshape(-1, count, 3, 4)
        if morphed:
            bind = mesh.positions + np.einsum("tk,kvi->tvi", weights_k[part], mesh.targets)
        else:
            bind = np.broadcast_to(mesh.positions, (blended.shape[0], count, 3))
        out[part] = np.einsum("tvab,tvb->tva", blended[..., :3], bind) + blended[..., 3]
    return out


def skin_errors(skeleton_a: Skeleton, clip_a: Clip | None, skeleton_b: Skeleton, clip_b: Clip | None, mesh: Mesh,
                times, player: str = "normalised") -> np.ndarray:
    """How far every vertex of ``mesh`` is drawn apart by two animations, shape (T, V), file units.

    The mesh (positions, skin, weights, targets) is the same for both: A's. Each animation is played
    on its own skeleton and the mesh's joints are matched by name, so a file whose mesh was re-encoded
    (reordered, quantised) is measured on its animation. ``player`` plays both.
    """
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    out = np.empty((times.size, mesh.positions.shape[0]))
    points = max(len(skeleton_a.point_names), len(skeleton_b.point_names), mesh.positions.shape[0], 1)
    step = max(1, CHUNK_POINTS // points)
    for first in range(0, times.size, step):
        part = times[first:first + step]
        a = skin_vertices(skeleton_a, mesh, clip_a, part, player)
        b = skin_vertices(skeleton_b, mesh, clip_b, part, player)
        out[first:first + step] = np.linalg.norm(a - b, axis=-1)
    return out


@dataclass
class SkinBounds:
    """What the meshes of a file ask of each node's world error (:func:`skin_bounds`).

    Attributes
    ----------
    radii : dict of str -> float
        Per node, the radius ``r`` of the sphere around it that holds every vertex it moves (in its
        frame); 0 for a node that moves no vertex.
    shares : dict of str -> float
        Per node, the fraction of the bound ``E`` its shell error may use: ``1 / max(1, s)`` with ``s``
        the largest weight sum of the vertices it moves (1 for well-formed skins and rigid meshes).
    morph : dict of str -> ndarray
        Per mesh, ``max_v |δ_k(v)|`` of each morph target ``k`` (the lever of a weight error).
    gain : float
        The largest stretch ``σ_max(world_j · IBM_j)`` of a skinning matrix over the poses given (1 for
        rigid joints and bind matrices): a bind-pose displacement is drawn at most this much longer.
    """

    radii: dict[str, float]
    shares: dict[str, float]
    morph: dict[str, np.ndarray] = field(default_factory=dict)
    gain: float = 1.0

    def errors(self, error: float, morph_error: float = 0.0) -> dict[str, float]:
        """Per node, the shell error allowed at its radius for every vertex to stay within ``error``.

        ``morph_error`` is the part of ``error`` that animated morph weights use
        (:meth:`morph_displacement`); the joints share the rest.
        """
        joints = float(error) - float(morph_error)
        if joints <= 0:
            raise InputError(f"the morph weights' error {morph_error:g} uses the whole bound {error:g}; expected "
                             "less for the joints to keep")
        return {name: joints * share for name, share in self.shares.items()}

    def morph_displacement(self, weight_errors: dict[str, np.ndarray]) -> float:
        """The largest bind-pose-to-drawn displacement that errors ``|Δw_k|`` of morph weights cause (per
        mesh, the weights' errors (K,)): ``gain · max over meshes of Σ_k |Δw_k| · max_v |δ_k(v)|``."""
        total = 0.0
        for name, levers in self.morph.items():
            errors = np.abs(np.asarray(weight_errors.get(name, np.zeros(levers.size)), dtype=np.float64))
            total = max(total, float(np.sum(errors[:levers.size] * levers)))
        return self.gain * total


def skin_bounds(skeleton: Skeleton, meshes: list[Mesh], clips=(), path: str | None = None) -> SkinBounds:
    """Per node, the radius of the vertices it moves and its share of the bound: ``compress --shell skin``.

    Radii. For a skinned mesh, ``r_j = max |IBM_j · v|`` over the bind-pose vertices ``v`` that joint
    ``j`` influences with a non-zero weight (in any JOINTS_n/WEIGHTS_n set): ``IBM_j · v`` is the vertex in
    the joint's frame, the point the joint's motion moves. For a rigid mesh, ``r = max |v|`` in its node's
    frame. A node that moves no vertex gets 0 (its own position still counts: its descendants' world
    transforms go through it). Morph targets widen the radii: with ``W_k`` the largest ``|w_k|`` a weight
    takes (its track's keys in ``clips``, or its default), ``|IBM_j (v + Σ_k w_k δ_k)|
    <= |IBM_j v| + σ_max(IBM_j) Σ_k W_k |δ_k(v)|``, and that is the radius used.

    The bound (linear blend skinning). Let ``A`` and ``B`` be two animations of the same mesh, ``M_j^A``,
    ``M_j^B`` the affine maps ``world_j · IBM_j`` of joint ``j`` and ``p_j = IBM_j v``. A vertex is drawn at
    ``Σ_j w_j M_j^A v`` and ``Σ_j w_j M_j^B v``, so with ``w_j >= 0``::

        |Δv| = |Σ_j w_j (M_j^A - M_j^B) v| <= Σ_j w_j |(world_j^A - world_j^B) p_j| <= Σ_j w_j e_j(r_j),

    where ``e_j(r) = max_{|p| <= r} |(world_j^A - world_j^B) p|`` is the joint's world shell error at
    radius ``r`` (:func:`shell_error`): ``p ↦ (L_A - L_B) p + (o_A - o_B)`` is affine and its norm convex,
    so its maximum over the ball ``|p| <= r`` is reached on the sphere ``|p| = r``, and ``|p_j| <= r_j`` for
    every vertex ``j`` influences. If every joint keeps ``e_j(r_j) <= E_j``, then
    ``|Δv| <= Σ_j w_j E_j``. With ``s(v) = Σ_j w_j(v)`` and ``E_j = E / max(1, max_{v ∈ V_j} s(v))``
    (``V_j``: the vertices ``j`` influences), ``Σ_j w_j(v) E_j <= Σ_j w_j(v) E / max(1, s(v)) <= E``: every
    drawn vertex stays within ``E``. For weights summing to 1 this is ``|Δv| <= max_j e_j(r_j) <= E``; a
    sum above 1 shrinks the joints' share (:attr:`SkinBounds.shares`), and three.js, which divides the
    weights by their sum (:meth:`Mesh.blend`), is covered by the ``max(1, ·)``. Vertices whose sum
    differs from 1 by more than :data:`WEIGHT_SUM_TOLERANCE` raise a
    :class:`~quatanim.errors.SkinWeightWarning`. A rigid mesh is the case of one joint with weight 1.

    Morph weights. With bind-pose vertices ``v_A = v + Σ_k w_k^A δ_k`` and ``v_B`` (weights ``w^B``),
    ``skin_A(v_A) - skin_B(v_B) = [skin_A(v_A) - skin_A(v_B)] + [skin_A(v_B) - skin_B(v_B)]``. The first
    term is the linear part ``Σ_j w_j L_j^A`` of A's skinning applied to ``Σ_k Δw_k δ_k``, at most
    ``g · Σ_k |Δw_k| max_v |δ_k(v)|`` (``g``, :attr:`SkinBounds.gain`, the largest ``σ_max`` of a joint's
    skinning matrix, times the weight sum); the second is the joints' term above at ``v_B`` (inside the
    widened radii). So ``E = E_w + E_joints`` splits the bound: the weights' storage may use ``E_w``
    (:meth:`SkinBounds.morph_displacement`), the joints ``E - E_w`` (:meth:`SkinBounds.errors`).
    ``quatanim compress`` keeps morph weight tracks as stored (``Δw = 0``), so ``E_w = 0``.

    Parameters
    ----------
    skeleton : Skeleton
    meshes : list of Mesh
        :func:`meshes_of`.
    clips : sequence of Clip
        The animations (morph weight ranges; and the poses for :attr:`SkinBounds.gain`).
    path : str, optional
        The file, for the warning.

    Returns
    -------
    SkinBounds
        Every skeleton node is in ``radii`` and ``shares``.
    """
    import warnings

    radii = {name: 0.0 for name in skeleton.names}
    sums = {name: 1.0 for name in skeleton.names}
    morph: dict[str, np.ndarray] = {}
    stretch = 1.0
    for mesh in meshes:
        count = mesh.positions.shape[0]
        spread = np.zeros(count)
        if mesh.targets.shape[0] and mesh.targets.shape[1] == count:
            reach = np.abs(mesh.default_weights[:mesh.targets.shape[0]]).astype(np.float64)
            for clip in clips:
                for track in clip.tracks:
                    if track.target == mesh.node and track.path == "weights" and \
                            track.values.shape[1] == reach.size:
                        reach = np.maximum(reach, np.abs(track.values).max(axis=0))
            lengths = np.linalg.norm(mesh.targets, axis=-1)  # (K, V)
            spread = reach @ lengths
            morph[mesh.name] = lengths.max(axis=1)
        if not mesh.skinned:
            radius = float(np.max(np.linalg.norm(mesh.positions, axis=1) + spread, initial=0.0))
            radii[mesh.node] = max(radii.get(mesh.node, 0.0), radius)
            continue
        weights = mesh.weights
        total = weights.sum(axis=1)
        off = np.abs(total - 1.0) > WEIGHT_SUM_TOLERANCE
        if off.any():
            worst = int(np.argmax(np.abs(total - 1.0)))
            warnings.warn(f"{path or 'the file'}: mesh {mesh.name!r}: {int(off.sum())} of {count} vertices have "
                          f"skin weights that do not sum to 1 (vertex {worst}: {total[worst]:.6g}); the bound "
                          "uses the actual sums", SkinWeightWarning, stacklevel=2)
        moved = (weights > 0)
        for j, name in enumerate(mesh.joints):
            members = np.flatnonzero((moved & (mesh.influences == j)).any(axis=1))
            if not members.size:
                continue
            ibm = mesh.inverse_binds[j]
            local = mesh.positions[members] @ ibm[:3, :3].T + ibm[:3, 3]
            sigma = float(np.linalg.norm(ibm[:3, :3], 2))
            radius = float(np.max(np.linalg.norm(local, axis=1) + sigma * spread[members]))
            radii[name] = max(radii.get(name, 0.0), radius)
            sums[name] = max(sums.get(name, 1.0), float(total[members].max()))
        largest = 1.0
        for clip in clips or [None]:  # the stretch of a skinning matrix, over the poses
            world = world_transforms(skeleton, clip, _pose_times(clip))
            pairs = [(skeleton.names.index(name), j) for j, name in enumerate(mesh.joints) if name in skeleton.names]
            if pairs:
                nodes, joints = (np.array(column, dtype=np.int64) for column in zip(*pairs))
                linear = world.linear[:, nodes] @ mesh.inverse_binds[joints, :3, :3]
                largest = max(largest, float(np.linalg.norm(linear, 2, axis=(-2, -1)).max()))
        stretch = max(stretch, largest * max(1.0, float(total.max(initial=1.0))))  # times the weight sum
    shares = {name: 1.0 / max(1.0, value) for name, value in sums.items()}
    return SkinBounds(radii, shares, morph, stretch)


def _pose_times(clip: Clip | None) -> np.ndarray:
    if clip is None or not clip.tracks:
        return np.zeros(1)
    return np.unique(np.concatenate([t.times for t in clip.tracks]))
