"""The FM2 fields of an episode, for observation features and the "fm2" reward's potential: distances in
metres, arrival times in seconds at up to 1 m/s, grey levels in [0, 1].

Made once per episode from the plan's first stage (:class:`fm2gym.planner.Pregrasp`), with its settings
(:class:`fm2gym.planner.PlannerConfig`): on the approach's scene grid the palm's grey level ``W`` (the laws'
map) and an arrival time ``T`` (the task's: the palm's FM2 wave, or 0 where the palm holds still); on a
small grid around the object (``feature_spacing`` cells, ``feature_extent`` about its centre) the fingertips'
grey level (``tip_saturation``); and per finger the paper's grasp phase (section III-C,
:func:`~fm2gym.planning.grasp_phase.finger_wave`): an FM2 wave toward its contact, the palm at the pre-grasp
pose, on the finger's workspace grid (``grasp_spacing`` cells, palm frame, ``grasp_saturation``), the cells
outside the workspace walls. :func:`fm2gym.planner.plan_grasp` descends these same waves
(:func:`~fm2gym.planning.grasp_phase.grasp_waves`, made once per :class:`~fm2gym.planner.Pregrasp`), so the
fingertip features are the fields the expert follows; :class:`FingerWave`, :func:`finger_wave` and
:func:`grasp_waves` are the planner's (:mod:`fm2gym.planning.grasp_phase`), importable from here too.
Every field comes with its gradient, stacked as channels so one interpolation samples them all
(:class:`fm2gym.grid.FieldSampler`). Pure NumPy and SciPy: the planning layer, no Gymnasium or PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fm2gym import fm2
from fm2gym.grid import FieldSampler, VoxelGrid, _cell, _nlinear
from fm2gym.planning.grasp_phase import WINDOW_MARGIN, FingerWave, finger_wave, grasp_waves  # noqa: F401
from fm2gym.planning.sampling import beyond_window, row_norms, to_palm, with_gradients
from fm2gym.planning.types import Pregrasp

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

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
            local = to_palm(tips, self._palm, self._rot)
            inside = np.minimum(np.maximum(local, self._wlower), self._wupper)
            parts.append(inside)
        base, frac = _cell((np.concatenate(parts) - lower) / spacing, shape)
        block = self._flat[start + (base * strides).sum(axis=1)[:, None] + offsets]
        out = _nlinear(frac, block)
        palm, tip = out[:n], out[n : n + f, :4]
        if not self.fingers:
            return palm, tip, None
        return palm, tip, beyond_window(out[n + f :, :4].astype(float), local, inside, self._rot)

    def tip_arrivals(self, tips: ArrayLike) -> np.ndarray:
        """Each fingertip's arrival time and its gradient (world) on its own finger's wave: (F, 4), as
        :meth:`FingerWave.arrival` gives them."""
        if not self.fingers:
            raise ValueError("these fields have no finger waves (made without tip_goals): no fingertip arrival times")
        tips = np.asarray(tips, dtype=float).reshape(-1, 3)
        return self.sample(np.empty((0, 3)), tips)[2]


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
    the pose and rises past it (why not :func:`wave_arrival` plus the descent's length, v1's field: see
    docs/planner-notes.md, "The palm's arrival time along the descent")."""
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
