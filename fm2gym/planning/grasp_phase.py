"""Stage 3, the grasp (the paper's section III-C): the palm fixed at the pre-grasp pose, each fingertip a leader.

Per finger (:func:`finger_wave`) the cells of its workspace grid outside its workspace become walls and
FM2's waves run toward its contact (:class:`FingerWave`; :func:`grasp_waves` makes every finger's once per
first stage, which the environments' features sample too). Each fingertip's FM2 path from the pre-shape
runs to its contact; :func:`follow_paths` times the paths to arrive together and follows them by the
fingers' inverse kinematics until the grey level of each contact's map at its fingertip says the contact
is reached. Palm frame for the waves' grids, world for the paths; metres, radians, FM2 times in seconds at
unit speed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import distance_transform_edt

from fm2gym import fm2
from fm2gym.grid import FieldSampler
from fm2gym.metrics import arc_lengths
from fm2gym.planning.sampling import beyond_window, to_palm, with_gradients
from fm2gym.planning.types import PlannerConfig, Pregrasp
from fm2gym.workspace import finger_workspace

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fm2gym.hand import HandSpec
    from fm2gym.scene import Scene

__all__ = [
    "WINDOW_MARGIN",
    "FingerWave",
    "contact_grey",
    "finger_wave",
    "follow_paths",
    "grasp_phase",
    "grasp_waves",
    "resample_n",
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
        local = to_palm(points, self.palm, self.rotation)
        inside = np.clip(local, self._lower, self._upper)
        return beyond_window(self._sampler(inside)[:, :4].astype(float), local, inside, self.rotation)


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
    ws = finger_workspace(spec, spec.finger_index(f), cfg.grasp_spacing)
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


def grasp_phase(pre: Pregrasp, waves: list[FingerWave], timings: dict) -> tuple[list, list, list]:
    """The grasp phase from the first stage ``pre`` on its fingertip ``waves``: each fingertip's FM2 path from
    the pre-shape, the palm at the pre-grasp pose, to its contact, then the paths followed
    (:func:`follow_paths`). Returns (finger paths (world), the grasp rows' angles, their fingertips' grey
    levels on their contacts' maps); the stages' seconds in ``timings``."""
    cfg, spec = pre.config, pre.scene.hand
    rot, tip_targets, palm_pre = pre.palm_rotation, pre.tip_targets, pre.pregrasp
    t0 = time.perf_counter()
    q = pre.approach.angles[-1].copy()
    tips_now = spec.fingertips(q, palm_pre, rot)
    finger_paths = [w.path(tip) for w, tip in zip(waves, tips_now, strict=True)]
    timings["grasp_descent"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    angles, tip_rows = follow_paths(spec, finger_paths, q, palm_pre, rot, tip_targets, cfg)
    timings["grasp_ik"] = time.perf_counter() - t0
    return finger_paths, angles, tip_rows


def follow_paths(spec: HandSpec, finger_paths, q, palm, rot, tip_targets, cfg: PlannerConfig) -> tuple[list, list]:
    """Each fingertip covers its path, the longest at ``tip_step`` a step and the others in proportion so that
    they arrive together, until the grey level at the fingertip says its contact is reached; from angles
    ``q`` with the palm at ``palm``. Returns each step's angles (F, 3) and fingertips' grey levels (F,).
    Raises :class:`fm2gym.fm2.NoPathError` when a fingertip ends its path short of its contact."""
    reached_grey = cfg.contact_tol / cfg.tip_saturation
    longest = max(arc_lengths(path)[-1] for path in finger_paths)
    n = max(2, int(np.ceil(longest / cfg.tip_step)) + 1)
    sampled = [resample_n(path, n) for path in finger_paths]
    reached = np.zeros(spec.n_fingers, bool)
    angles, tip_rows = [], []
    for k in range(1, n):
        q = q.copy()
        for f in np.nonzero(~reached)[0]:
            q[f] = spec.inverse(f, sampled[f][k], palm, rot, seed=q[f]).angles
        tip_w = contact_grey(spec.fingertips(q, palm, rot), tip_targets, cfg.tip_saturation)
        reached |= tip_w <= reached_grey
        angles.append(q)
        tip_rows.append(tip_w)
        if reached.all():
            break
    if not reached.all():
        names = [spec.fingers[f].name for f in np.nonzero(~reached)[0]]
        raise fm2.NoPathError(f"the fingertips of {names} end their FM2 paths short of their contacts")
    return angles, tip_rows


def contact_grey(tips: np.ndarray, tip_targets: np.ndarray, saturation: float) -> np.ndarray:
    """Each fingertip's grey level on its contact's map: its distance (m) to its target, over ``saturation``."""
    return fm2.grey_level(np.linalg.norm(tips - tip_targets, axis=1), saturation)


def resample_n(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points at equal arc-length fractions of a polyline (so paths of any length arrive together)."""
    s = arc_lengths(points)
    if s[-1] == 0:
        return np.repeat(points[:1], n, axis=0)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, points[:, k]) for k in range(3)], axis=1)
