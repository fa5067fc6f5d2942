"""Off-line analysis of the fingers' workspaces (the paper's section III-B), cached in memory and on disk.

A :class:`Workspace` is one finger's reachable fingertip region as a voxel mask in the palm frame (m), made
by :func:`finger_workspace` for any :class:`~fm2gym.hand.HandSpec` and keyed on disk by the spec's content
(:meth:`~fm2gym.hand.HandSpec.key`), so a changed spec gets workspaces of its own.

A finger's reachable fingertip set is its planar chain's reach ``P`` (the (u, v) points of all beta, alpha
within limits, in the finger plane) swept about the closing direction ``c`` by gamma. The distance from a
point to that set is therefore the smallest, over gamma, of the point's distance off the finger plane and
its in-plane distance to ``P``; the in-plane distance comes from one 2-D Euclidean distance transform of
``P`` rasterised at a twentieth of the voxel size. A voxel is in the mask when its centre is within one
voxel spacing of the set.

:func:`standoff_range` answers the approach phase's question: how far along the approach axis may the palm
stand from given contact points, so that every contact is reachable by its finger.
"""

from __future__ import annotations

import functools
import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from fm2gym.grid import VoxelGrid

if TYPE_CHECKING:  # at run time a spec is only called: no import of fm2gym.hand needed
    from importlib.resources.abc import Traversable

    from numpy.typing import ArrayLike

    from fm2gym.hand import HandSpec

__all__ = [
    "MAX_WORKSPACE_CELLS",
    "Workspace",
    "cache_dir",
    "check_hand",
    "finger_workspace",
    "standoff_range",
    "file_name",
    "shipped_dir",
    "save",
    "workspace_cells",
]

# The most cells one finger's workspace may take to compute (workspace_cells: the planar raster's plus the voxel
# grid's times the abduction sweep's steps), so that a spec with long fingers is refused in a line instead of
# running for many minutes or asking for hundreds of GiB (10 m fingers did). The stock fingers take 22 to 26
# million at the planner's 4 mm cells (8 to 12 s each); the count grows as the fourth power of the reach (and of
# 1 / spacing), the time about 0.45 s a million: 1.5x the stock lengths take 115 million (about 50 s a finger),
# 2x 342 million (220 s a finger; all timed on 2 shared cores). The bound allows about 1.6x the stock lengths at
# 4 mm (the stock hands down to 2.5 mm cells) and refuses 2x.
MAX_WORKSPACE_CELLS = 150_000_000


@dataclass(frozen=True)
class Workspace:
    """A finger's workspace: ``mask`` over ``grid`` (palm frame, m) marks the voxels whose centre lies within
    one voxel spacing of a reachable fingertip position, so every reachable point's voxel is in the mask and
    no voxel of the mask is farther than one voxel from the reachable region."""

    grid: VoxelGrid
    mask: np.ndarray
    finger: str

    def contains(self, points_palm: ArrayLike) -> np.ndarray:
        """Whether palm-frame points fall in voxels of the mask (False outside the grid)."""
        pts = np.atleast_2d(np.asarray(points_palm, dtype=float))
        idx = self.grid.world_to_index(pts)
        inside = np.all((idx > -0.5) & (idx < np.array(self.grid.shape) - 0.5), axis=1)
        out = np.zeros(len(pts), dtype=bool)
        out[inside] = self.mask[tuple(self.grid.nearest_index(pts[inside]).T)]
        return out


def cache_dir() -> Path:
    """Where workspaces are cached on disk: ``$FM2GYM_CACHE`` or ``~/.cache/fm2gym``."""
    return Path(os.environ.get("FM2GYM_CACHE", Path.home() / ".cache" / "fm2gym"))


def _plane_grid(finger, res: float) -> VoxelGrid:
    """The finger plane's raster (u, v) at ``res``: room for the planar reach P and a margin."""
    span = 1.6 * finger.reach + 4 * res
    return VoxelGrid.from_bounds((-span, -span), (span, span), res)


def _voxel_grid(finger, spacing: float) -> VoxelGrid:
    """The workspace's voxel grid (palm frame): a cube about the finger's base, its reach and two voxels wide."""
    margin = finger.reach + 2 * spacing
    base = np.asarray(finger.base, dtype=float)
    return VoxelGrid.from_bounds(base - margin, base + margin, spacing)


def _gamma_steps(finger, res: float) -> int:
    """The abduction sweep's steps: each moves the fingertip by at most ``res``."""
    lo, hi = finger.lower()[0], finger.upper()[0]
    return int(np.ceil((hi - lo) * finger.reach / res)) + 1


def workspace_cells(finger, spacing: float) -> int:
    """The cells :func:`finger_workspace` computes for ``finger`` (a :class:`~fm2gym.hand.FingerSpec`) at
    ``spacing`` (m): the planar raster's (at a twentieth of the spacing) plus the voxel grid's times the abduction
    sweep's steps (an upper bound: the sweep samples only the voxels near the reach). Its time is about
    proportional; see :data:`MAX_WORKSPACE_CELLS`."""
    res = spacing / 20
    plane = math.prod(_plane_grid(finger, res).shape)
    return plane + math.prod(_voxel_grid(finger, spacing).shape) * _gamma_steps(finger, res)


def _check_size(finger, spacing: float) -> None:
    cells = workspace_cells(finger, spacing)
    if cells > MAX_WORKSPACE_CELLS:
        raise ValueError(
            f"finger {finger.name!r}: its workspace at {spacing * 1000:g} mm cells would take {cells:,} cells to "
            f"compute, more than MAX_WORKSPACE_CELLS ({MAX_WORKSPACE_CELLS:,}, about a minute; reach "
            f"{finger.reach:.3f} m, the cells grow as its fourth power): use shorter fingers or coarser cells"
        )


def check_hand(spec: HandSpec, spacing: float) -> None:
    """Refuse a hand whose finger workspaces at ``spacing`` (m) would exceed :data:`MAX_WORKSPACE_CELLS`: a
    ValueError naming the first such finger, its cell count and the bound. Cheap (no workspace is computed)."""
    spacing = _check_spacing(spacing)
    for finger in spec.fingers:
        _check_size(finger, spacing)


def _check_spacing(spacing) -> float:
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float, np.integer, np.floating)):
        raise ValueError(f"spacing must be a positive voxel size in metres, got {spacing!r}")
    if not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be a positive voxel size in metres, got {spacing!r}")
    return float(spacing)


def _planar_distance(finger, res: float):
    """The in-plane distance field to the planar reach P: a 2-D grid (u, v) and the distances (m)."""
    lo, hi = finger.lower(), finger.upper()
    L1, L2, L3 = finger.lengths
    reach = finger.reach
    step = res / reach  # a joint step that moves the fingertip by at most ``res``
    betas = np.arange(lo[1], hi[1] + step, step)
    alphas = np.arange(lo[2], hi[2] + step, step)
    b, a = np.meshgrid(np.minimum(betas, hi[1]), np.minimum(alphas, hi[2]), indexing="ij")
    tip = np.exp(1j * b) * (L1 + L2 * np.exp(-1j * a) + L3 * np.exp(-1j * (1 + finger.coupling) * a))
    grid = _plane_grid(finger, res)
    hit = np.zeros(grid.shape, dtype=bool)
    idx = grid.nearest_index(np.stack([tip.real.ravel(), tip.imag.ravel()], axis=1))
    hit[tuple(idx.T)] = True
    hit = ndimage.binary_closing(hit, iterations=1) | hit
    dist = ndimage.distance_transform_edt(~hit, sampling=res)
    return grid, dist


def _compute(spec: HandSpec, index: int, spacing: float) -> Workspace:
    finger = spec.fingers[index]
    res = spacing / 20
    plane_grid, plane_dist = _planar_distance(finger, res)
    base = np.asarray(finger.base, dtype=float)
    grid = _voxel_grid(finger, spacing)
    centres = grid.cell_centres().reshape(-1, 3)
    d = (centres - base) @ finger.frame  # components along c, y, z
    u, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    lo, hi = finger.lower()[0], finger.upper()[0]
    n_gamma = _gamma_steps(finger, res)
    best = np.full(len(centres), np.inf)
    # Only voxels near the reach need the sweep; the rest are farther than the reach plus one voxel.
    near = np.abs(np.linalg.norm(d, axis=1)) <= finger.reach + 1.5 * spacing
    un, dyn, dzn = u[near], dy[near], dz[near]
    near_best = np.full(near.sum(), np.inf)
    for gamma in np.linspace(lo, hi, n_gamma):
        v = np.cos(gamma) * dzn - np.sin(gamma) * dyn
        off = np.cos(gamma) * dyn + np.sin(gamma) * dzn
        inplane = plane_grid.sample(plane_dist, np.stack([un, v], axis=1))
        near_best = np.minimum(near_best, off**2 + inplane**2)
    best[near] = np.sqrt(near_best)
    # Less the planar raster's own error, so that no mask voxel lies farther than one spacing from the set.
    mask = (best <= spacing - np.sqrt(2) * res).reshape(grid.shape)
    return Workspace(grid=grid, mask=mask, finger=finger.name)


def file_name(spec: HandSpec, index: int, spacing: float) -> str:
    """The file of finger ``index``'s mask at ``spacing``, keyed by the spec's hash."""
    return f"{spec.key()}_{spec.fingers[index].name}_{spacing:.6f}.npz"


def shipped_dir() -> Traversable:
    """Where the package ships precomputed masks (the stock hands' at the planner's grasp spacing, made by
    ``scripts/make_workspaces.py``), so that a stock hand's first reset does not compute them (any other
    spec's are computed once, then read from :func:`cache_dir`)."""
    from importlib.resources import files

    return files("fm2gym") / "assets" / "workspaces"


def _load(path, finger: str) -> Workspace | None:
    try:
        with path.open("rb") as f, np.load(f) as data:
            grid = VoxelGrid(tuple(data["origin"]), tuple(data["spacing"]), tuple(data["shape"]))
            return Workspace(grid=grid, mask=data["mask"].astype(bool), finger=finger)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None  # missing or broken: computed (and a broken cache file overwritten)


def save(ws: Workspace, path: Path) -> None:
    """Write a workspace mask where :func:`finger_workspace` finds it (atomically)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, origin=ws.grid.origin, spacing=ws.grid.spacing, shape=ws.grid.shape, mask=ws.mask)
    tmp.replace(path)


@functools.lru_cache(maxsize=32)
def _cached(spec: HandSpec, index: int, spacing: float, disk: bool) -> Workspace:
    if not disk:
        return _compute(spec, index, spacing)
    name = file_name(spec, index, spacing)
    for path in (shipped_dir() / name, cache_dir() / "workspaces" / name):
        ws = _load(path, spec.fingers[index].name)
        if ws is not None:
            return ws
    ws = _compute(spec, index, spacing)
    save(ws, cache_dir() / "workspaces" / name)
    return ws


def finger_workspace(spec: HandSpec, index: int, spacing: float = 0.005, cache: bool = True) -> Workspace:
    """The workspace mask of finger ``index`` at ``spacing`` (m), computed once per spec and spacing.

    With ``cache`` the mask is kept in memory, read from the masks the package ships (:func:`shipped_dir`) or
    else from ``cache_dir()/workspaces``, and saved there once computed; files are keyed by the spec's hash.
    A finger whose workspace would take more than :data:`MAX_WORKSPACE_CELLS` cells to compute is a ValueError
    (before any is computed; :func:`check_hand` checks a whole hand).
    """
    spacing = _check_spacing(spacing)
    index = spec.finger_index(index)
    _check_size(spec.fingers[index], spacing)
    return _cached(spec, index, spacing, bool(cache))


def standoff_range(spec: HandSpec, contacts: ArrayLike, step: float = 0.001) -> tuple[float, float] | None:
    """The palm stand-offs (m) from which every contact point is reachable by its finger.

    ``contacts`` is (n_fingers, 3): contact ``i`` for finger ``i``, relative to the object's centre in axes
    aligned with the palm frame (z is the approach direction). A palm whose centre stands ``h`` behind the
    object's centre along the approach axis sees contact ``i`` at ``contacts[i] + (0, 0, h)``. Scans ``h``
    at ``step`` from 0 to the longest reach and returns the longest run of feasible stand-offs as
    ``(h_min, h_max)``, every scanned ``h`` in it feasible, or None when no stand-off is feasible.
    """
    pts = np.asarray(contacts, dtype=float)
    if pts.shape != (spec.n_fingers, 3):
        raise ValueError(f"contacts must have shape ({spec.n_fingers}, 3), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"contacts must be finite (m), got {pts.tolist()}")
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be a positive distance in metres, got {step!r}")
    top = max(f.reach for f in spec.fingers) + float(np.abs(pts[:, 2]).max())
    heights = np.arange(0.0, top + step, step)
    ok = np.ones(len(heights), dtype=bool)
    for i in range(len(pts)):  # each finger at the stand-offs every finger before it reaches
        at = np.nonzero(ok)[0]
        if not len(at):
            return None
        ok[at] = spec.reachable(i, pts[i] + np.outer(heights[at], (0.0, 0.0, 1.0)))[0]
    if not ok.any():
        return None
    # Runs of consecutive feasible stand-offs: starts where ok rises, ends where it falls.
    edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    longest = int(np.argmax(ends - starts))
    return float(heights[starts[longest]]), float(heights[ends[longest]])
