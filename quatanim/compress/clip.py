"""One clip: every track's storage chosen within the bound (:func:`compress_clip`).

The steps, each in its own room: the output's key times (:func:`.measure.output_frames`), every
track's candidates (:mod:`.candidates`), the candidates played on the dense grid by every player
(:func:`.measure.play`), their contributions and the budget split (:mod:`.plan`), then the exact
searches (:mod:`.search`), and the tracks the writer stores (:func:`output_tracks`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..track import Clip, Track
from .settings import DECIMATION, DECIMATION_BITS, DEFAULTS, PATHS, PLAYERS, PRUNE_SHARE, STATIC_SHARE


@dataclass
class ClipResult:
    """What :func:`compress_clip` chose for one clip."""

    name: str
    tracks: list[Track]
    rest_writes: dict[tuple[str, str], np.ndarray]
    choices: dict[tuple[str, str], object]
    times: np.ndarray
    grid: np.ndarray
    frames: int
    animated: int
    point_names: list[str]
    errors: np.ndarray = field(repr=False)  # (grid, points) exact share of each point's bound
    inflation: float = 1.0


def chosen_tracks(skeleton, reference: Clip) -> tuple[list[Track], list[Track]]:
    """The tracks whose storage is chosen (TRS of an animatable node), and the others (kept as they are)."""
    index = {name: i for i, name in enumerate(skeleton.names)}
    chosen = [t for t in reference.tracks if t.path in PATHS and t.target in index
              and index[t.target] not in skeleton.matrices]
    if not chosen:
        raise InputError(f"animation {reference.name!r} has no rotation, translation or scale track of a node; "
                         "expected an animated hierarchy")
    return chosen, [t for t in reference.tracks if t not in chosen]


def track_candidates(skeleton, world, tracks, frames, at_frames, at_grid, bounds, use_meshopt,
                     rest_write) -> list[list]:
    """Every track's candidates (:mod:`.candidates`), each with its local error on the grid."""
    from ..skeleton import descendants
    from .candidates import candidates, decimated_candidates, held_candidates, input_candidate
    from .measure import local_error

    index = {name: i for i, name in enumerate(skeleton.names)}
    below = descendants(skeleton)
    reach = [float(np.max((np.linalg.norm(world.origin[:, below[n]] - world.origin[:, n][:, None], axis=-1)
                           + bounds.shell[below[n]]) / bounds.error[below[n]])) for n in range(len(skeleton.names))]
    lists = []
    for k, (track, values) in enumerate(zip(tracks, at_frames)):
        node = index[track.target]
        rest = {"rotation": skeleton.rotations, "translation": skeleton.offsets, "scale": skeleton.scales}[track.path]
        held = held_candidates(track, values, rest[node], rest_write)
        lever = reach[node] if track.path != "translation" else float(np.max(1.0 / bounds.error[below[node]]))
        moved = local_error(track.path, at_grid[k], np.broadcast_to(held[0].constant, at_grid[k].shape))
        if float(moved.max()) * lever <= STATIC_SHARE:
            lists.append(held)  # a track that does not move as far as the bound can see: held, never encoded
            continue
        options = candidates(track, values, rest[node], use_meshopt, 2.0 * float(bounds.error.max()), rest_write)
        if (use_meshopt and track.path == "rotation" and track.interpolation != "STEP"
                and frames.size >= 4 * max(DECIMATION, default=1)):
            for step in DECIMATION:  # every n-th frame (and the last): fewer keys where the budget allows
                if decimation_share(track, frames, values, step) * bounds.shell[node] / bounds.error[node] <= 1.0:
                    options += decimated_candidates(frames, values, step, range(DECIMATION_BITS, 3, -1))
        if track.times.size != frames.size or track.interpolation == "CUBICSPLINE":
            options.insert(0, input_candidate(track, frames, use_meshopt))  # its own keys, as it is
        lists.append(options)
    return lists


def decimation_share(track, frames: np.ndarray, values: np.ndarray, step: int) -> float:
    """The largest chord between ``values`` at ``frames`` and every ``step``-th of them slerped: a track whose
    own shell this moves beyond the bound is not worth storing at fewer keys."""
    from .measure import local_error, play

    pick = np.unique(np.append(np.arange(0, frames.size, step), frames.size - 1))
    sparse = Track(track.target, track.path, frames[pick], values[pick], "LINEAR")
    return float(local_error(track.path, values, play([sparse], frames)[0]).max(initial=0.0))


def play_candidates(tracks, lists, frames, grid, at_grid, player) -> dict:
    """``{(k, s): values}``: candidate ``s`` of track ``k`` played on the grid by ``player``."""
    from .candidates import FRAME_KINDS
    from .measure import play

    owners, keyed = [], []
    for k, (track, options) in enumerate(zip(tracks, lists)):
        interpolation = "STEP" if track.interpolation == "STEP" else "LINEAR"
        for s, option in enumerate(options):
            if option.track is not None:
                keyed.append(option.track)
            elif option.kind in FRAME_KINDS:
                keyed.append(Track(track.target, track.path, frames if option.times is None else option.times,
                                   option.values, interpolation))
            else:
                continue
            owners.append((k, s))
    values = dict(zip(owners, play(keyed, grid, player)))
    for k, options in enumerate(lists):
        for s, option in enumerate(options):
            if (k, s) not in values:
                values[k, s] = np.broadcast_to(option.constant, at_grid[k].shape)
    return values


def prune(skeleton, tracks, lists, played, at_grid, bounds) -> tuple[list, dict]:
    """Each candidate's local error (:func:`.measure.local_error`, as ``played`` plays it), and the lists without
    the candidates that alone move their own node's shell by more than :data:`.settings.PRUNE_SHARE` of its bound
    (rotations: chord times the shell; translations: the distance); the most exact candidate always stays."""
    from .measure import local_error

    index = {name: i for i, name in enumerate(skeleton.names)}
    kept_lists, kept_played = [], {}
    for k, (track, options) in enumerate(zip(tracks, lists)):
        node = index[track.target]
        lever = {"rotation": bounds.shell[node], "translation": 1.0}.get(track.path, 0.0) / bounds.error[node]
        kept = []
        errors = local_error(track.path, at_grid[k][None], np.stack([played[k, s] for s in range(len(options))]))
        for s, option in enumerate(options):
            option.error = errors[s]
            if not kept or float(option.error.max(initial=0.0)) * lever <= PRUNE_SHARE:
                kept_played[k, len(kept)] = played[k, s]
                kept.append(option)
        kept_lists.append(kept)
    return kept_lists, kept_played


def compress_clip(skeleton, reference: Clip, template: Clip, bounds, *, use_meshopt: bool = DEFAULTS["meshopt"],
                  rest_write: bool = False, subdivisions: int = DEFAULTS["subdivisions"],
                  players=PLAYERS) -> ClipResult:
    """Choose every track's storage for one clip (see the module docstring).

    Parameters
    ----------
    skeleton : quatanim.skeleton.Skeleton
        The hierarchy both the input and the output are played on.
    reference : Clip
        The input as read (its tracks played with their own interpolation).
    template : Clip
        The same clip as the output file's reader sees it (glTF node and channel indices in
        its tracks' ``meta``); its tracks are matched to ``reference``'s by target and path.
    bounds : Bounds
        Each point's bound and shell (:func:`.bounds.resolve`).
    use_meshopt : bool
        Choose among meshopt's filters (else float32, normalized integers, held values).
    rest_write : bool
        A held value may be written into its node (the file has no other animation).
    players : sequence of str
        The players the bound holds for (the max over them is measured).

    Returns
    -------
    ClipResult
    """
    from .measure import Measure, dense, output_frames, play
    from .plan import contributions
    from .search import inflate, refine

    tracks, kept = chosen_tracks(skeleton, reference)
    players = tuple(players)
    frames = output_frames(skeleton, reference, tracks, bounds, subdivisions)
    grid = np.union1d(dense(frames, subdivisions), np.concatenate([t.times for t in tracks]))
    measure = Measure(skeleton, reference, grid, bounds, players)
    at_frames, at_grid = play(tracks, frames), play(tracks, grid)
    world = measure.worlds[players[0]]
    lists = track_candidates(skeleton, world, tracks, frames, at_frames, at_grid, bounds, use_meshopt, rest_write)
    lists, first = prune(skeleton, tracks, lists, play_candidates(tracks, lists, frames, grid, at_grid, players[0]),
                         at_grid, bounds)
    played = {players[0]: first}
    for player in players[1:]:  # the others add the norm error a player that does not normalise sees
        played[player] = play_candidates(tracks, lists, frames, grid, at_grid, player)
        for (k, s) in played[player] if player == "three" else ():
            if "pointer" in tracks[k].meta:  # three.js plays no KHR_animation_pointer channel: the rest value
                node = skeleton.names.index(tracks[k].target)
                rest = {"rotation": skeleton.rotations, "translation": skeleton.offsets, "scale": skeleton.scales}
                played[player][k, s] = np.broadcast_to(rest[tracks[k].path][node], at_grid[k].shape)
        for (k, s), values in played[player].items():
            if tracks[k].path == "rotation":
                squared = np.sum(np.asarray(values, dtype=np.float64) ** 2, axis=-1)
                lists[k][s].error = lists[k][s].error + np.abs(1.0 - squared)
    levers, sizes = contributions(skeleton, world, tracks, lists, bounds)

    def overrides(choice) -> dict:
        return {p: {(t.target, t.path): played[p][k, int(s)] for k, (t, s) in enumerate(zip(tracks, choice))}
                for p in players}

    best = inflate(levers, sizes, lambda choice, limit: measure.shares(overrides(choice), limit))
    if best is None:
        worst = float(measure.shares(overrides(np.zeros(len(lists), dtype=np.int64))).max(initial=0.0))
        raise InputError(f"animation {reference.name!r}: even the input's own storage moves a point by "
                         f"{worst:.4g} of its bound; expected a larger --error (or --shell)")
    index = {name: i for i, name in enumerate(skeleton.names)}
    choice, shares = refine(tracks, index, lists, played, sizes, best[1], measure.caches(overrides(best[1])))
    out, rest_writes, choices = output_tracks(tracks, lists, choice, frames, template)
    out += [{(t.target, t.path): t for t in template.tracks}.get((t.target, t.path), t) for t in kept]
    return ClipResult(reference.name, out, rest_writes, choices, frames, grid, int(frames.size),
                      len({t.target for t in tracks}), world.names, shares, best[3])


def output_tracks(tracks, lists, choice, frames, template: Clip) -> tuple[list, dict, dict]:
    """The tracks the writer stores (``meta["stored"]``: the chosen encoding), the held values written into
    nodes, and each track's chosen candidate."""
    templates = {(t.target, t.path): t for t in template.tracks}
    out, rest_writes, choices = [], {}, {}
    for k, s in enumerate(choice):
        track, option = tracks[k], lists[k][int(s)]
        choices[track.target, track.path] = option
        if option.kind == "rest":
            continue
        if option.kind == "rest-write":
            rest_writes[track.target, track.path] = option.constant
            continue
        base = templates.get((track.target, track.path), track)
        if option.kind == "input":
            out.append(base)
            continue
        times = frames[:1] if option.kind == "constant" else frames if option.times is None else option.times
        interpolation = "STEP" if track.interpolation == "STEP" and option.kind != "constant" else "LINEAR"
        meta = {key: value for key, value in base.meta.items() if key in ("node", "channel", "sampler", "pointer")}
        meta["stored"] = option.stored
        out.append(Track(track.target, track.path, times, option.values, interpolation, where=track.where,
                         meta=meta))
    return out, rest_writes, choices
