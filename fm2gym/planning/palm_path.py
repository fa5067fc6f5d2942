"""Stage 2's route, the leader's FM2 path (the paper's section III-B): the palm centre's path on the scene grid
to a point above the pre-grasp pose, in the configuration space of the open hand at its fixed orientation.

:func:`approach_grid` makes the scene grid and its configuration-space obstacles (the scene's solids grown
by the open hand's half width and swept back along the approach by the fingers' length);
:func:`approach_goal` the FM2 goal, the first free configuration back along the approach axis from the
pre-grasp pose; :func:`sleeve_walls` the approach sleeve, walls around the axis that bring the path onto
it; :func:`palm_route` all of it and the path. From the path's end, the goal, the route runs straight down
the axis onto the pre-grasp pose (:mod:`fm2gym.planning.laws`); with ``PlannerConfig.route_max_turn`` the
corner there may be rounded, so that the path ends on that stretch below the goal
(:func:`fm2gym.planning.route_turns.bound_turns_onto`). World frame, metres; FM2 times in seconds at up to
1 m/s.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from fm2gym import fm2
from fm2gym.grid import VoxelGrid
from fm2gym.hand import HandSpec
from fm2gym.planning.route_turns import bound_turns_onto
from fm2gym.planning.types import PlannerConfig
from fm2gym.scene import Scene

__all__ = ["PalmRoute", "approach_goal", "approach_grid", "approach_waves", "hand_extent", "palm_route", "sleeve_walls"]


@dataclass(eq=False)
class PalmRoute:
    """The leader's FM2 route: the scene ``grid`` with ``distance`` (m) to the scene's solids and ``cspace``
    the open hand's configuration-space obstacles, the FM2 goal ``pre_approach`` above the pre-grasp pose,
    the ``waves`` toward it, the approach ``sleeve``'s walls they were made with (None: without) and the
    palm's FM2 ``path`` from its start."""

    grid: VoxelGrid
    distance: np.ndarray
    cspace: np.ndarray
    pre_approach: np.ndarray
    waves: fm2.Waves
    sleeve: np.ndarray | None
    path: fm2.PlannedPath


def palm_route(
    scene: Scene, spec: HandSpec, rot: np.ndarray, pregrasp: np.ndarray, cfg: PlannerConfig, timings: dict
) -> PalmRoute:
    """The leader's FM2 route to the pre-grasp pose ``pregrasp`` (m, world) for the palm turned by ``rot``,
    its stages' seconds in ``timings``. Raises :class:`fm2gym.fm2.NoPathError` when the palm starts inside
    an obstacle, no free goal lies above the object or the waves do not reach the start."""
    axis = rot[:, 2]
    t0 = time.perf_counter()
    grid, sdf, cspace = approach_grid(scene, spec, rot, pregrasp, cfg)
    start = np.asarray(scene.palm_start, dtype=float)
    if scene.signed_distance(start[None])[0] <= 0:
        raise fm2.NoPathError(f"start {fm2.fmt_point(start)} of the palm lies inside an obstacle")
    pre_approach = approach_goal(grid, cspace, pregrasp, axis, np.asarray(scene.object.position), cfg)
    timings["approach_grid"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    palm_waves, sleeve = approach_waves(grid, cspace, start, pre_approach, axis, cfg)
    timings["approach_waves"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    path = palm_waves.path(start)
    timings["approach_descent"] = time.perf_counter() - t0
    if cfg.route_max_turn is not None:
        t0 = time.perf_counter()
        relaxed = bound_turns_onto(path.points, pregrasp, grid, palm_waves.occupancy, cfg.route_max_turn, cfg.palm_step)
        path = palm_waves.along(relaxed, dict(path.timings))
        timings["approach_turns"] = time.perf_counter() - t0
    return PalmRoute(grid, sdf, cspace, pre_approach, palm_waves, sleeve, path)


def hand_extent(spec: HandSpec) -> tuple[float, float]:
    """The open hand's half width across the approach and its length along it (m)."""
    fol = spec.forward(spec.open_angles()).points
    radius = max(f.radius for f in spec.fingers)
    lateral = max(np.linalg.norm(fol[..., :2], axis=-1).max() + radius, np.hypot(*spec.palm_half_extents[:2]))
    length = fol[..., 2].max() + radius
    return float(lateral), float(length)


def approach_grid(scene, spec, rot, pre, cfg):
    """The scene grid and the occupancy of the palm's configuration space (open hand, fixed orientation)."""
    lateral, length = hand_extent(spec)
    pts = np.array([scene.palm_start, pre, scene.object.position])
    lower = pts.min(axis=0) - lateral - cfg.margin
    upper = pts.max(axis=0) + lateral + cfg.margin
    # The grid's box is the environment whose walls the laws' map sees (fm2gym.formation): walls nearer the
    # object than the laws' saturation would make the grey level at the leader fall before the object does.
    room = cfg.laws_saturation + lateral
    lower = np.minimum(lower, np.asarray(scene.object.position) - room)
    upper = np.maximum(upper, np.asarray(scene.object.position) + room)
    if scene.table_height is not None:
        lower[2] = scene.table_height - 2 * cfg.approach_spacing
    # The pre-grasp pose on a cell centre, so that an approach axis along a grid axis runs through a column of
    # cell centres: the sleeve's free tube is then centred on it, and the palm's FM2 path arrives along it (see
    # docs/planner-notes.md, "The pre-grasp pose on a cell centre").
    lower = pre - np.ceil((pre - lower) / cfg.approach_spacing) * cfg.approach_spacing
    grid = VoxelGrid.from_bounds(lower, upper, cfg.approach_spacing)
    centres = grid.cell_centres().reshape(-1, 3)
    sdf = scene.signed_distance(centres).reshape(grid.shape)
    grown = sdf <= lateral + cfg.approach_spacing  # a cell's worth of margin: paths run between cell centres
    # Sweep the grown solids back along the approach by the fingers' length: a palm there would put its
    # fingers into them.
    cspace = grown.copy()
    shift = -rot[:, 2] / np.asarray(grid.spacing)
    n = int(np.ceil(length / cfg.approach_spacing))
    for k in range(1, n + 1):
        off = np.rint(k * shift).astype(int)
        if np.any(np.abs(off) >= grid.shape):  # swept out of the grid (a coarse grid, a long hand): no cells
            break
        src = tuple(slice(max(0, -o), s - max(0, o)) for o, s in zip(off, grid.shape, strict=True))
        dst = tuple(slice(max(0, o), s - max(0, -o)) for o, s in zip(off, grid.shape, strict=True))
        cspace[dst] |= grown[src]
    return grid, sdf, cspace


def approach_goal(
    grid: VoxelGrid, cspace: np.ndarray, pregrasp: np.ndarray, axis: np.ndarray, centre: np.ndarray, cfg: PlannerConfig
) -> np.ndarray:
    """The palm's FM2 goal: two cells back along the approach ``axis`` from the first free configuration
    behind the pre-grasp pose (half-cell steps, up to 0.6 m). Raises :class:`fm2gym.fm2.NoPathError` where
    there is none (the object at ``centre`` named)."""
    # The FM2 goal: the first free configuration back along the approach axis from the pre-grasp pose.
    pre_approach = None
    for d in np.arange(0.0, 0.6, cfg.approach_spacing / 2):
        p = pregrasp - d * axis
        if not grid.contains(p):
            break
        cell = tuple(grid.nearest_index(p))
        if not cspace[cell]:
            pre_approach = p - 2 * cfg.approach_spacing * axis
            break
    if pre_approach is None or not grid.contains(pre_approach) or cspace[tuple(grid.nearest_index(pre_approach))]:
        raise fm2.NoPathError(f"goal: no collision-free pre-approach pose above the object at {fm2.fmt_point(centre)}")
    return pre_approach


def approach_waves(
    grid: VoxelGrid,
    cspace: np.ndarray,
    start: np.ndarray,
    pre_approach: np.ndarray,
    axis: np.ndarray,
    cfg: PlannerConfig,
) -> tuple[fm2.Waves, np.ndarray | None]:
    """The palm's FM2 waves (plain FM's where ``cfg.path_method`` says so) toward ``pre_approach`` on
    ``cspace``, with the approach sleeve's walls where ``cfg.sleeve_length`` asks for them and the palm's
    ``start`` neither lies in them nor is walled off by them: (waves, the sleeve's walls or None)."""
    # The goal lies in the sleeve's free tube by construction; a palm that starts in its walls, or that the
    # walls cut off, goes without the sleeve.
    sleeve = sleeve_walls(grid, pre_approach, axis, cfg) if cfg.sleeve_length > 0 else None
    if sleeve is not None and sleeve[tuple(grid.nearest_index(start))]:
        sleeve = None
    if sleeve is not None:
        try:
            palm_waves = fm2.waves(
                cspace | sleeve, pre_approach, grid.spacing, grid.origin, cfg.saturation, method=cfg.path_method
            )
            palm_waves.check_start(start)
        except fm2.NoPathError:
            sleeve = None
    if sleeve is None:
        palm_waves = fm2.waves(cspace, pre_approach, grid.spacing, grid.origin, cfg.saturation, method=cfg.path_method)
        palm_waves.check_start(start)
    return palm_waves, sleeve


def sleeve_walls(grid: VoxelGrid, goal: np.ndarray, axis: np.ndarray, cfg: PlannerConfig) -> np.ndarray:
    """The approach sleeve's walls (boolean, on ``grid``): the cells whose centres lie more than half a cell
    and at most three cells from the approach ``axis``, from three cells short of the FM2 ``goal`` to
    ``sleeve_length`` back from it (cells exactly on those bounds fall either side by rounding, so the walls
    are two to three cells thick): around a free tube one cell wide, the column of cell centres on the axis,
    which :func:`approach_grid` puts through the pre-grasp pose. The palm's FM2 path can reach the goal only
    through the tube's open end, so it arrives along the axis, which the final straight stretch to the
    pre-grasp pose follows; without the sleeve FM2 heads for its goal in a straight line from wherever the
    palm starts, and meets the stretch at a turn (the figures, and why the tube is one cell wide: see
    docs/planner-notes.md, "The approach sleeve")."""
    h = float(grid.spacing[0])
    rel = grid.cell_centres() - goal
    along = -(rel @ axis)  # how far back from the goal, along the approach
    radial = np.linalg.norm(rel + along[..., None] * axis, axis=-1)
    return (along >= -3 * h) & (along <= cfg.sleeve_length) & (radial > 0.5 * h) & (radial <= 3 * h)
