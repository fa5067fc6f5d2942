"""A bound on the palm route's turns (``PlannerConfig.route_max_turn``): the leader's FM2 path, where it turns
more sharply than the bound, resampled into pieces ``PlannerConfig.palm_step`` long and relaxed locally until
no two successive pieces turn by more than the bound, each move kept inside the free configuration space.

Why: the descent turns sharply where it enters the approach sleeve's tube (a V of up to 170 deg, a cell
across, where the arrival time folds into the tube's valley: docs/planner-notes.md, "Layouts, and where FM2
and FM differ"), and the palm's rows follow it. The relaxation moves each point of a sharp turn and its two
neighbours on either side halfway toward the midpoint of its neighbours (Laplacian smoothing), only where
the point and both its pieces stay on free cells, until the turns are within the bound or no point can
move; each sweep first resamples the path into ``palm_step`` pieces again, since relaxation shortens the
pieces at a turn, and a bend of many short pieces, each within the bound, turns the palm's rows (2-4 mm
apart) by more. A path that is within the bound already is returned as it is.

:func:`bound_turns_onto` relaxes the path together with the final straight stretch it meets at its goal, so
that the corner there is rounded too where the cells allow: in the shelf the palm comes in level under the
top and met the stretch down the approach axis at about a right angle (docs/planner-notes.md).

World frame, metres, radians; numpy only.
"""

from __future__ import annotations

import numpy as np

from fm2gym.grid import VoxelGrid

__all__ = ["MAX_RELAX_SWEEPS", "bound_turns", "bound_turns_onto", "piece_turns"]

#: The most relaxation sweeps over a path's sharp turns (each moves every point near one at most once): the
#: bound on the pass's time, 3-5 ms a path on the approach grid at a 25 deg bound, 39 ms in the shelf, whose corner
#: onto the final stretch takes the most sweeps (medians, BENCHMARKS.md, "The route's turns"), a few seconds at a
#: bound of a fraction of a degree, which no path can keep.
MAX_RELAX_SWEEPS = 400


def piece_turns(points: np.ndarray) -> np.ndarray:
    """The turn (rad) at each inner point of a polyline (N, D): the angle between its two pieces; pieces of
    zero length are dropped first."""
    d = np.diff(np.asarray(points, dtype=float), axis=0)
    n = np.linalg.norm(d, axis=1)
    d = d[n > 0] / n[n > 0, None]
    return np.arccos(np.clip((d[:-1] * d[1:]).sum(axis=1), -1.0, 1.0))


def _resample(points: np.ndarray, step: float, grid: VoxelGrid | None = None, blocked: np.ndarray | None = None):
    """The polyline at equal arc steps of at most ``step`` (m), its ends kept. With ``grid`` and ``blocked``, a
    new piece that cuts one of the polyline's corners and would cross a blocked cell keeps that corner (its old
    point put back between the piece's ends); pieces along a straight run, such as the final stretch through the
    obstacle, are the polyline's own."""
    pts = points[np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > 0]]
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    u = np.linspace(0.0, arc[-1], max(2, int(np.ceil(arc[-1] / step)) + 1))
    out = np.stack([np.interp(u, arc, pts[:, k]) for k in range(pts.shape[1])], axis=1)
    if grid is None or len(pts) < 3:
        return out
    corner = np.flatnonzero(piece_turns(pts) > 1e-9) + 1  # the polyline's bends
    piece = np.searchsorted(u, arc[corner], side="right") - 1  # the new piece that spans each
    cuts = (piece < len(out) - 1) & (u[np.minimum(piece, len(u) - 1)] < arc[corner])
    corner, piece = corner[cuts], piece[cuts]
    if not len(corner):
        return out
    bad = ~_pieces_free(grid, blocked, out[piece], out[piece + 1])
    if not bad.any():
        return out
    keep = np.r_[u, arc[corner[bad]]]
    return np.concatenate([out, pts[corner[bad]]])[np.argsort(keep, kind="stable")]


def _pieces_free(grid: VoxelGrid, blocked: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per straight piece from ``a[i]`` to ``b[i]`` (P, 3), whether it stays on free cells of the grid's span
    (sampled every quarter cell or finer)."""
    longest = float(np.linalg.norm(b - a, axis=1).max(initial=0.0))
    n = int(np.ceil(longest / (0.25 * float(np.min(grid.spacing))))) + 1
    samples = a[:, None, :] + np.linspace(0.0, 1.0, n)[None, :, None] * (b - a)[:, None, :]
    return _free_points(grid, blocked, samples.reshape(-1, 3)).reshape(len(a), n).all(axis=1)


def _free_points(grid: VoxelGrid, blocked: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Per point (N, 3), whether it lies in the grid's span on a free cell (its nearest cell centre's)."""
    idx = np.rint(grid.world_to_index(pts)).astype(int)
    ok = np.all((idx >= 0) & (idx < np.asarray(grid.shape)), axis=1)
    ok[ok] = ~blocked[tuple(idx[ok].T)]
    return ok


def _free(grid: VoxelGrid, blocked: np.ndarray, pts: np.ndarray) -> bool:
    """Whether every point lies in the grid's span on a free cell (its nearest cell centre's)."""
    return bool(_free_points(grid, blocked, pts).all())


def _piece_free(grid: VoxelGrid, blocked: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the straight piece from ``a`` to ``b`` stays on free cells (sampled every quarter cell)."""
    n = int(np.ceil(np.linalg.norm(b - a) / (0.25 * float(np.min(grid.spacing))))) + 1
    return _free(grid, blocked, a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))


def bound_turns(points: np.ndarray, grid: VoxelGrid, blocked: np.ndarray, max_turn: float, step: float) -> np.ndarray:
    """``points`` (N, 3; m), a path on ``grid`` whose ``blocked`` cells it must not enter, resampled into
    pieces at most ``step`` (m) long and relaxed until no two successive ones turn by more than ``max_turn``
    (rad), as far as free cells and :data:`MAX_RELAX_SWEEPS` sweeps allow (a best effort: the result's
    :func:`piece_turns` say what it reached); returned as it is where no turn exceeds the bound. Its ends stay
    where they are."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 3 or piece_turns(pts).max(initial=0.0) <= max_turn:
        return pts
    for _ in range(MAX_RELAX_SWEEPS):
        # Each sweep on pieces ``step`` long again: relaxation shortens the pieces at a turn, and a bend of many
        # short pieces, each within the bound, would turn the palm's rows (a piece or two apart) by more.
        pts = _resample(pts, step, grid, blocked)
        turns = piece_turns(pts)
        sharp = np.flatnonzero(turns > max_turn) + 1
        if not len(sharp):
            break
        moved = False
        for i in sorted({j for k in sharp for j in range(k - 2, k + 3) if 0 < j < len(pts) - 1}):
            q = pts[i] + 0.25 * (pts[i - 1] + pts[i + 1] - 2 * pts[i])
            if _piece_free(grid, blocked, pts[i - 1], q) and _piece_free(grid, blocked, q, pts[i + 1]):
                pts[i] = q
                moved = True
        if not moved:
            break
    return pts


def bound_turns_onto(
    points: np.ndarray, end: np.ndarray, grid: VoxelGrid, blocked: np.ndarray, max_turn: float, step: float
) -> np.ndarray:
    """:func:`bound_turns` of ``points`` (N, 3; m) joined by the straight piece from their last point, the
    goal, on to ``end`` (m; it may cross ``blocked`` cells, where nothing moves), so that the turn where the
    path meets that piece is bounded too. Returned up to where the relaxed path reaches the straight piece: the
    goal itself where it still runs through it, else the first point on the piece (the piece on to ``end``
    goes on from there). ``points`` as they are where no turn, the meeting's included, exceeds the bound."""
    pts = np.asarray(points, dtype=float)
    goal, end = pts[-1], np.asarray(end, dtype=float)
    joined = np.vstack([pts, end[None]])
    if len(joined) < 3 or piece_turns(joined).max(initial=0.0) <= max_turn:
        return pts
    relaxed = bound_turns(joined, grid, blocked, max_turn, step)
    tol = 1e-3 * float(np.min(grid.spacing))  # a point resampling or relaxation left a hair off the piece
    k = len(relaxed) - 1  # back from the end, the first point of the run that lies on the piece
    while k > 1 and _on_piece(relaxed[k - 1], goal, end, tol):
        k -= 1
    if _on_piece(goal, relaxed[k - 1], relaxed[k], tol):  # the path still runs through the goal
        return np.vstack([relaxed[:k], goal[None]])
    if k == len(relaxed) - 1 or not _free(grid, blocked, relaxed[k][None]):
        # The relaxed path reaches the piece only at ``end``, or inside the obstacle: the path's own turns only.
        return bound_turns(pts, grid, blocked, max_turn, step)
    return relaxed[: k + 1]


def _on_piece(p: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Whether the point ``p`` lies on the straight piece from ``a`` to ``b`` (within ``tol`` m)."""
    ab = b - a
    t = float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)) if ab @ ab > 0 else 0.0
    return bool(np.linalg.norm(p - (a + t * ab)) <= tol)
