"""The FM2 fields of an episode, for observation features and the "fm2" reward's potential.

Made once per episode from the plan's first stage (:class:`fm2gym.planner.Pregrasp`), with its settings
(:class:`fm2gym.planner.PlannerConfig`): on the approach's scene grid the palm's grey level ``W`` (the laws'
map) and an arrival time ``T`` (the task's: the palm's FM2 wave, or 0 where the palm holds still); on a
small grid around the object (``feature_spacing`` cells, ``feature_extent`` about its centre) the fingertips'
grey level and, per finger, the arrival time of an FM2 wave toward its contact run only inside the finger's
workspace with the palm at the pre-grasp pose, the paper's grasp phase. Every field comes with its gradient,
stacked as channels so one interpolation samples them all (:class:`fm2gym.grid.FieldSampler`).
Pure NumPy and SciPy: the planning layer, no Gymnasium or PyBullet.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import binary_dilation, distance_transform_edt

from fm2gym import fm2
from fm2gym.grid import FieldSampler, VoxelGrid

if TYPE_CHECKING:
    from fm2gym.hand import HandSpec
    from fm2gym.planner import Pregrasp

__all__ = ["episode_fields", "extend_box", "with_gradients", "workspace_voxels"]


@functools.lru_cache(maxsize=64)
def workspace_voxels(hand: HandSpec, finger: int, spacing: float) -> np.ndarray:
    """The centres (palm frame, m) of finger ``finger``'s workspace voxels at ``spacing`` (m); made once."""
    ws = hand.workspace(finger, spacing)
    return ws.grid.cell_centres()[ws.mask]


def episode_fields(pre: Pregrasp, palm_arrival: np.ndarray, tip_goals: bool = True) -> dict[str, FieldSampler]:
    """The episode's fields: ``"palm"`` on the scene grid (W, grad W, T, grad T) with ``palm_arrival`` as T,
    and ``"tip"`` on the fingertips' grid (W, grad W, then T, grad T per finger; without ``tip_goals``, the
    fingertips having no goal of their own, W and grad W alone)."""
    cfg = pre.config
    grid = pre.grid
    palm_w = fm2.grey_level(pre.distance, cfg.laws_saturation)
    palm_t = palm_arrival
    # A small grid around the object for the fingertips (8 mm cells, 10 cm around the centre by default).
    centre = np.asarray(pre.scene.object.position)
    half = cfg.feature_extent
    tip_grid = VoxelGrid.from_bounds(centre - half, centre + half, cfg.feature_spacing)
    pts = tip_grid.cell_centres().reshape(-1, 3)
    hand = pre.scene.hand
    radius = max(f.radius for f in hand.fingers)
    obj_d = pre.scene.object.primitive().signed_distance(pts)
    others = pre.scene.signed_distance(pts, include_object=False)
    dist = np.minimum(obj_d - max(0.0, radius - tip_grid.spacing[0]), others - radius).reshape(tip_grid.shape)
    tip_w = fm2.grey_level(dist, cfg.tip_saturation)
    occ = tip_w <= 0
    tip_t = []
    # Where the fingertips have no goal of their own (approaching), their arrival times are not needed.
    for f, target in enumerate(pre.tip_targets if tip_goals else []):
        # The paper's grasp phase: each finger's wave runs only inside its workspace with the palm at the
        # pre-grasp pose (about 1,000 of the grid's 17,576 cells). Elsewhere T is that of the nearest cell
        # the wave reached plus the distance to it: it rises away from the workspace.
        voxels = workspace_voxels(hand, f, cfg.grasp_spacing) @ pre.palm_rotation.T + pre.pregrasp
        cells = np.rint(tip_grid.world_to_index(np.vstack([voxels, target]))).astype(int)
        cells = cells[np.all((cells >= 0) & (cells < tip_grid.shape), axis=1)]
        # A box around them, one cell wider: the mask grows by a cell (the palm's constraint gives a little,
        # and it joins cells that touch only at an edge, which a wave cannot cross).
        i_lo = np.maximum(cells.min(0) - 1, 0)
        i_hi = np.minimum(cells.max(0) + 1, np.array(tip_grid.shape) - 1)
        sub, box = tip_grid.window(i_lo, i_hi)
        inside = np.zeros(sub.shape, dtype=bool)
        inside[tuple((cells - i_lo).T)] = True
        inside = binary_dilation(inside, iterations=1)
        occ_f = occ[box] | ~inside
        occ_f[tuple(sub.nearest_index(target))] = False
        w_f = np.where(occ_f, 0.0, np.maximum(tip_w[box], 1e-3))
        t = fm2.arrival_time(w_f, target, sub.spacing, sub.origin)
        gap, nearest = distance_transform_edt(np.ma.getmaskarray(t), sampling=sub.spacing, return_indices=True)
        tip_t.append(extend_box(t.data[tuple(nearest)] + gap, i_lo, tip_grid))
    # Each grid's fields and their gradients stacked as channels, so one interpolation serves them all.
    palm_stack = with_gradients(grid, [palm_w, palm_t])  # W, grad W, T, grad T
    tip_stack = with_gradients(tip_grid, [tip_w, *tip_t])  # W, grad W, then T, grad T per finger
    return {"palm": FieldSampler(grid, palm_stack), "tip": FieldSampler(tip_grid, tip_stack)}


def extend_box(values: np.ndarray, lower_index: np.ndarray, grid: VoxelGrid) -> np.ndarray:
    """A field computed on a box of ``grid``'s cells (starting at cell ``lower_index``) over the whole grid:
    outside the box, the value at the nearest box cell plus the distance to it (m). An arrival time so
    extended still has its single minimum inside the box, and rises away from it at unit slope."""
    index, gap = [], []
    for axis, (n, start, size, h) in enumerate(zip(grid.shape, lower_index, values.shape, grid.spacing, strict=True)):
        cells = np.arange(n)
        nearest = np.clip(cells, start, start + size - 1)
        shape = [1] * grid.ndim
        shape[axis] = n
        index.append((nearest - start).reshape(shape))
        gap.append(((cells - nearest) * h).reshape(shape) ** 2)
    return values[tuple(index)] + np.sqrt(sum(gap))


def with_gradients(grid: VoxelGrid, fields) -> np.ndarray:
    """Fields on ``grid`` stacked with their gradients (per metre) as channels: (*shape, 4 * len(fields)).

    In float32, as the observations are: half the memory to fill at each reset. Features differ from float64
    stacks by about 1e-7, which is enough to change a trained agent's rollouts now and then.
    """
    out = []
    for f in fields:
        f = np.asarray(f, dtype=np.float32)
        out.append(f)
        out.extend(np.gradient(f, *grid.spacing))
    return np.stack(out, axis=-1)
