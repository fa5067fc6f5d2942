"""The FM2 fields of an episode, for observation features and the "fm2" reward's potential, and the
grasp phase's fingertip waves, which the planner descends and the features sample: one construction.

Made once per episode from the plan's first stage (:class:`fm2gym.planner.Pregrasp`), with its settings
(:class:`fm2gym.planner.PlannerConfig`): on the approach's scene grid the palm's grey level ``W`` (the laws'
map) and an arrival time ``T`` (the task's: the palm's FM2 wave, or 0 where the palm holds still); on a
small grid around the object (``feature_spacing`` cells, ``feature_extent`` about its centre) the fingertips'
grey level (``tip_saturation``); and per finger the paper's grasp phase (section III-C,
:func:`finger_wave`): an FM2 wave toward its contact, the palm at the pre-grasp pose, on the finger's
workspace grid (``grasp_spacing`` cells, palm frame, ``grasp_saturation``), the cells outside the workspace
walls. :func:`fm2gym.planner.plan_grasp` descends these same waves (:func:`grasp_waves`, made once per
:class:`~fm2gym.planner.Pregrasp`), so the fingertip features are the fields the expert follows.
Every field comes with its gradient, stacked as channels so one interpolation samples them all
(:class:`fm2gym.grid.FieldSampler`). Pure NumPy and SciPy: the planning layer, no Gymnasium or PyBullet.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import distance_transform_edt

from fm2gym import fm2
from fm2gym.grid import FieldSampler, VoxelGrid, _cell, _nlinear

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fm2gym.hand import HandSpec
    from fm2gym.planner import PlannerConfig, Pregrasp
    from fm2gym.scene import Scene

__all__ = [
    "EpisodeFields",
    "FingerWave",
    "approach_arrival",
    "episode_fields",
    "finger_wave",
    "grasp_waves",
    "row_norms",
    "wave_arrival",
    "with_gradients",
]

#: Room (m) around a finger's start and contact that its grasp-phase wave covers: the part of the
#: workspace that matters, which keeps the waves small.
WINDOW_MARGIN = 0.025


@dataclass(eq=False)
class FingerWave:
    """One finger's grasp-phase FM2 waves toward its contact (palm frame: ``waves.grid`` is a window of the
    finger's workspace grid), with the palm at ``palm`` (m, world) turned by ``rotation`` (3, 3; palm axes as
    columns). Its arrival time is defined everywhere: on the window's cells the wave did not reach (the
    walls) it is that of the nearest reached cell plus the distance to it, and beyond the window that of the
    nearest window point plus the distance to it, so it rises away from the workspace at unit slope and its
    descent leads back into it."""

    finger: int
    waves: fm2.Waves
    palm: np.ndarray
    rotation: np.ndarray

    def __post_init__(self):
        t, grid = self.waves.arrival, self.waves.grid
        gap, nearest = distance_transform_edt(np.ma.getmaskarray(t), sampling=grid.spacing, return_indices=True)
        filled = np.ma.getdata(t)[tuple(nearest)] + gap
        self._sampler = FieldSampler(self.waves.grid, with_gradients(self.waves.grid, [filled]))
        self._lower, self._upper = self.waves.grid.lower, self.waves.grid.upper

    def path(self, start: ArrayLike) -> np.ndarray:
        """The FM2 path (world points, m) from fingertip position ``start`` (world) to the contact.
        Raises :class:`fm2gym.fm2.NoPathError` where the wave does not reach the start."""
        local = self.waves.path(self.rotation.T @ (np.asarray(start, dtype=float) - self.palm)).points
        return local @ self.rotation.T + self.palm

    def arrival(self, points: ArrayLike) -> np.ndarray:
        """Arrival time (s at unit speed) and its gradient (world, s/m) at world points (N, 3): (N, 4)."""
        local = _to_palm(points, self.palm, self.rotation)
        inside = np.clip(local, self._lower, self._upper)
        return _beyond_window(self._sampler(inside)[:, :4].astype(float), local, inside, self.rotation)


def finger_wave(
    scene: Scene,
    spec: HandSpec,
    f: int,
    palm: ArrayLike,
    rot: ArrayLike,
    start_world: ArrayLike,
    target_world: ArrayLike,
    cfg: PlannerConfig,
) -> FingerWave:
    """The paper's grasp phase for finger ``f`` (section III-C): the palm fixed at ``palm`` (world, m) turned
    by ``rot``, the cells of the finger's workspace grid (``cfg.grasp_spacing``) outside its workspace, in
    front of the palm plane or within a fingertip radius of a solid become walls, and FM2's waves
    (``cfg.grasp_saturation``) run toward the fingertip's contact target ``target_world``, on the window of
    the grid around it and ``start_world`` (:data:`WINDOW_MARGIN` either side)."""
    palm, rot = np.asarray(palm, dtype=float), np.asarray(rot, dtype=float)
    finger = spec.fingers[f]
    ws = spec.workspace(f, cfg.grasp_spacing)
    start = rot.T @ (np.asarray(start_world, dtype=float) - palm)
    goal = rot.T @ (np.asarray(target_world, dtype=float) - palm)
    lo_i = np.floor(ws.grid.world_to_index(np.minimum(start, goal) - WINDOW_MARGIN)).astype(int)
    hi_i = np.ceil(ws.grid.world_to_index(np.maximum(start, goal) + WINDOW_MARGIN)).astype(int)
    lo_i = np.clip(lo_i, 0, np.array(ws.grid.shape) - 2)
    hi_i = np.clip(hi_i, lo_i + 1, np.array(ws.grid.shape) - 1)
    sub, sl = ws.grid.window(lo_i, hi_i)
    centres = sub.cell_centres().reshape(-1, 3)
    world = centres @ rot.T + palm
    blocked = scene.object.primitive().signed_distance(world) <= max(0.0, finger.radius - cfg.grasp_spacing)
    for p in scene.primitives(include_object=False):
        blocked |= p.signed_distance(world) <= finger.radius
    blocked |= centres[:, 2] < finger.radius  # in front of the palm plane
    occupancy = blocked.reshape(sub.shape) | ~ws.mask[sl]
    # The ends are free by construction (reachable, clear of solids); keep their cells open for the waves.
    for p in (start, goal):
        occupancy[tuple(sub.nearest_index(p))] = False
    waves = fm2.waves(occupancy, goal, sub.spacing, sub.origin, saturation=cfg.grasp_saturation)
    return FingerWave(f, waves, palm, rot)


def grasp_waves(pre: Pregrasp) -> list[FingerWave]:
    """Every finger's grasp-phase waves (:func:`finger_wave`) for a first stage: from the fingertips at the
    pre-shape, the palm at the pre-grasp pose, to the contact targets. Made on first use and kept on ``pre``
    (its ``timings["grasp_waves"]`` says how long they took)."""
    if pre.grasp_waves is None:
        t0 = time.perf_counter()
        spec, rot = pre.scene.hand, pre.palm_rotation
        tips = spec.fingertips(pre.preshape, pre.pregrasp, rot)
        pre.grasp_waves = [
            finger_wave(pre.scene, spec, f, pre.pregrasp, rot, tips[f], pre.tip_targets[f], pre.config)
            for f in range(spec.n_fingers)
        ]
        pre.timings["grasp_waves"] = time.perf_counter() - t0
    return pre.grasp_waves


@dataclass(eq=False)
class EpisodeFields:
    """An episode's fields: ``palm`` on the scene grid (channels W, grad W, T, grad T), ``tip`` the
    fingertips' grey level on the grid around the object (W, grad W) and ``fingers`` each finger's
    grasp-phase waves (empty where the fingertips have no goal of their own)."""

    palm: FieldSampler
    tip: FieldSampler
    fingers: list[FingerWave]

    def __post_init__(self):
        # Every grid's fields in one flat array, 8 channels (the fingertips' 4 and each finger's 4 padded),
        # so that one gather samples the palm, the fingertips and each fingertip on its own finger's window:
        # the arithmetic of the samplers one by one (FieldSampler, FingerWave.arrival), one call a step.
        samplers = [self.palm, self.tip] + [w._sampler for w in self.fingers]
        sizes = [len(s._flat) for s in samplers]
        self._start = np.cumsum([0] + sizes[:-1])
        self._flat = np.zeros((sum(sizes), 8), dtype=np.result_type(*(s._flat for s in samplers)))
        for s, start, size in zip(samplers, self._start, sizes, strict=True):
            self._flat[start : start + size, : s._flat.shape[1]] = s._flat
        for name in ("_lower", "_spacing", "_shape", "_strides", "_offsets"):
            setattr(self, name + "_by_grid", np.stack([getattr(s, name) for s in samplers]))
        if self.fingers:
            self._wlower = np.stack([w._lower for w in self.fingers])
            self._wupper = np.stack([w._upper for w in self.fingers])
            self._palm, self._rot = self.fingers[0].palm, self.fingers[0].rotation
        self._rows = {}  # each sampled row's grid, by the numbers of palm points and fingertips

    def sample(self, palm_points: np.ndarray, tips: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """What :attr:`palm` gives at ``palm_points`` (N, 3; world), :attr:`tip` at ``tips`` (F, 3; world) and
        :meth:`tip_arrivals` at ``tips`` (None without finger waves), in one gather: (N, 8), (F, 4), (F, 4)."""
        n, f = len(palm_points), len(tips)
        rows = self._rows.get((n, f))
        if rows is None:  # each row's grid: its origin, cell size, shape, strides, start and corner offsets
            grids = np.array([0] * n + [1] * f + (list(range(2, 2 + f)) if self.fingers else []))
            rows = self._rows[n, f] = (
                self._lower_by_grid[grids],
                self._spacing_by_grid[grids],
                self._shape_by_grid[grids],
                self._strides_by_grid[grids],
                self._start[grids, None],
                self._offsets_by_grid[grids],
            )
        lower, spacing, shape, strides, start, offsets = rows
        parts = [palm_points, tips]
        if self.fingers:
            local = _to_palm(tips, self._palm, self._rot)
            inside = np.minimum(np.maximum(local, self._wlower), self._wupper)
            parts.append(inside)
        base, frac = _cell((np.concatenate(parts) - lower) / spacing, shape)
        block = self._flat[start + (base * strides).sum(axis=1)[:, None] + offsets]
        out = _nlinear(frac, block)
        palm, tip = out[:n], out[n : n + f, :4]
        if not self.fingers:
            return palm, tip, None
        return palm, tip, _beyond_window(out[n + f :, :4].astype(float), local, inside, self._rot)

    def tip_arrivals(self, tips: ArrayLike) -> np.ndarray:
        """Each fingertip's arrival time and its gradient (world) on its own finger's wave: (F, 4), as
        :meth:`FingerWave.arrival` gives them."""
        if not self.fingers:
            raise ValueError("these fields have no finger waves (made without tip_goals): no fingertip arrival times")
        tips = np.asarray(tips, dtype=float).reshape(-1, 3)
        return self.sample(np.empty((0, 3)), tips)[2]


def row_norms(x: np.ndarray) -> np.ndarray:
    """The Euclidean norm of each row of ``x`` (N, D): ``np.linalg.norm(x, axis=1)``'s arithmetic, without its
    dispatch (a per-step cost in the observation's features)."""
    return np.sqrt(np.add.reduce(x * x, axis=1))


def _to_palm(points: ArrayLike, palm: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World points (N, 3) in the palm frame, row by row (one (1, 3) product per row, stacked): a batched
    (N, 3) product may round otherwise, and the fingertip features must not depend on how many points are
    sampled at once."""
    return ((np.asarray(points, dtype=float).reshape(-1, 3) - palm)[:, None, :] @ rot)[:, 0]


def _beyond_window(s: np.ndarray, local: np.ndarray, inside: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Sampled (T, grad T) rows (N, 4; palm frame) at ``inside``, the window point nearest each ``local``,
    extended to ``local``: T plus the distance, and along the clamped axes the distance's gradient; the
    gradient then turned into the world (row by row, as :func:`_to_palm`)."""
    out = local - inside
    if out.any():  # some point beyond its window (the common case: none)
        gap = row_norms(out)
        far = gap > 0
        s[far, 0] += gap[far]
        s[far, 1:] = np.where(out[far] != 0, out[far] / np.maximum(gap[far, None], 1e-300), s[far, 1:])
    s[:, 1:] = (s[:, None, 1:] @ rot.T)[:, 0]
    return s


def wave_arrival(pre: Pregrasp) -> np.ndarray:
    """The palm's FM2 arrival time (s of travel at up to 1 m/s) to the approach wave's goal, ``pre.pre_approach``
    (the start of the straight descent), on ``pre.grid``; the cells the wave did not reach (solids, the
    open hand's configuration-space obstacles, the sleeve) filled with 1.5 times the largest time plus 1 s."""
    t = pre.waves.arrival
    return t.filled(t.max() * 1.5 + 1.0)


def approach_arrival(pre: Pregrasp) -> np.ndarray:
    """The palm's arrival time (s at up to 1 m/s) to the pre-grasp pose itself, on ``pre.grid``: the FM2 wave to
    ``pre.pre_approach`` (:func:`wave_arrival`) plus the straight descent's length from there; and on the
    descent's column, where that wave does not go (the open hand's obstacles cover it), the straight-line
    distance to the pose. The column is the cells whose centres lie within 1.5 cells of the approach axis
    (for an axis along the grid's, as the planner's is, the axis's own column of cell centres, which runs
    through the pose, and the 8 around it), from ``pre_approach`` to two cells past the pose (a bound met
    in floating point: the second cell past is in on some scenes, out on others), so the time falls to 0 at
    the pose and rises past it.

    :func:`wave_arrival` plus the descent's length (v1's field) misleads along the descent (5-7.5 cm): it
    rises from ``pre_approach`` to the unreached cells' fill over the last 2.5-32.5 mm, and its descent direction
    points back up, or is 0 (ApproachDense-v1, seeds 1000-1049)."""
    grid = pre.grid
    seg = pre.pregrasp - pre.pre_approach
    length = float(np.linalg.norm(seg))
    out = wave_arrival(pre) + length
    h = float(grid.spacing[0])
    centres = grid.cell_centres()
    axis = seg / length
    rel = centres - pre.pre_approach
    along = rel @ axis
    # The radial and direct distances only where they can matter: a reset's time, cell for cell the same values.
    column = (along >= 0.0) & (along <= length + 2 * h)
    column[column] = np.linalg.norm(rel[column] - along[column, None] * axis, axis=-1) <= 1.5 * h
    out[column] = np.minimum(out[column], np.linalg.norm(centres[column] - pre.pregrasp, axis=-1))
    return out


def episode_fields(pre: Pregrasp, palm_arrival: np.ndarray, tip_goals: bool = True) -> EpisodeFields:
    """The episode's fields (:class:`EpisodeFields`) with ``palm_arrival`` as the palm's T; without
    ``tip_goals`` (the fingertips having no goal of their own) no finger waves."""
    cfg = pre.config
    grid = pre.grid
    palm_w = fm2.grey_level(pre.distance, cfg.laws_saturation)
    # A small grid around the object for the fingertips (8 mm cells, 10 cm around the centre by default).
    centre = np.asarray(pre.scene.object.position)
    half = cfg.feature_extent
    tip_grid = VoxelGrid.from_bounds(centre - half, centre + half, cfg.feature_spacing)
    pts = tip_grid.cell_centres().reshape(-1, 3)
    radius = max(f.radius for f in pre.scene.hand.fingers)
    obj_d = pre.scene.object.primitive().signed_distance(pts)
    others = pre.scene.signed_distance(pts, include_object=False)
    dist = np.minimum(obj_d - max(0.0, radius - tip_grid.spacing[0]), others - radius).reshape(tip_grid.shape)
    tip_w = fm2.grey_level(dist, cfg.tip_saturation)
    # Each grid's fields and their gradients stacked as channels, so one interpolation serves them all.
    palm_stack = with_gradients(grid, [palm_w, palm_arrival])  # W, grad W, T, grad T
    tip_stack = with_gradients(tip_grid, [tip_w])  # W, grad W
    fingers = grasp_waves(pre) if tip_goals else []
    return EpisodeFields(FieldSampler(grid, palm_stack), FieldSampler(tip_grid, tip_stack), fingers)


def with_gradients(grid: VoxelGrid, fields: Sequence[ArrayLike]) -> np.ndarray:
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
