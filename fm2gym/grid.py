"""Voxel grids: world <-> index transforms, n-linear sampling, and rasterisation of primitives.

A :class:`VoxelGrid` is a regular grid of cells in n dimensions (2-D and 3-D in practice). Cell ``i`` along
axis ``k`` has its centre at ``origin[k] + i * spacing[k]`` (metres). Fields on the grid are numpy arrays of
``grid.shape``; obstacles are boolean occupancy arrays (``True`` = occupied).

Primitives (:class:`Box`, :class:`Sphere`, :class:`Cylinder`, :class:`HalfSpace`) are described by an exact
signed distance function, so inflating them by the robot's size is a threshold on that distance: a cell is
occupied when the signed distance of its centre is at most the inflation radius.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cache
from itertools import product
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["VoxelGrid", "FieldSampler", "PointSampler", "Box", "Sphere", "Cylinder", "HalfSpace", "as_spacing"]


def as_spacing(spacing: ArrayLike, ndim: int, name: str = "spacing") -> np.ndarray:
    """Return ``spacing`` (a scalar or one value per axis, metres) as a float64 array of length ``ndim``."""
    arr = np.asarray(spacing, dtype=float)
    if arr.ndim == 0:
        arr = np.full(ndim, float(arr))
    if arr.shape != (ndim,):
        raise ValueError(f"{name} must be a scalar or have {ndim} values (one per axis), got {spacing!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be positive and finite, got {spacing!r}")
    return arr


def _as_points(points, ndim: int, name: str = "points") -> tuple[np.ndarray, bool]:
    """Points as an (N, ndim) float array, and whether a single point of shape (ndim,) was given."""
    arr = np.asarray(points, dtype=float)
    single = arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] != ndim:
        raise ValueError(f"{name} must have shape ({ndim},) or (N, {ndim}), got shape {np.shape(points)}")
    return arr, single


@cache
def _unit_corners(ndim: int) -> np.ndarray:
    """The 2^ndim corners of the unit cell, (2^ndim, ndim) of 0 and 1: made once, read by every sample."""
    corners = np.array(list(product((0, 1), repeat=ndim)))
    corners.flags.writeable = False  # shared by every call
    return corners


def _cell(idx: np.ndarray, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Continuous grid coordinates (N, D), clamped into the grid, as each point's lower cell corner and its
    fractional offset in that cell."""
    idx = np.minimum(np.maximum(idx, 0.0), shape - 1.0)  # np.clip's values, at a fraction of its call cost
    base = np.minimum(np.floor(idx).astype(int), shape - 2)
    return base, idx - base


def _nlinear(frac: np.ndarray, block: np.ndarray) -> np.ndarray:
    """n-linear interpolation of each point's cell block (N, 2^D, *channels) at its offsets ``frac`` (N, D)."""
    corners = _unit_corners(frac.shape[1])
    weight = np.multiply.reduce(np.where(corners[None], frac[:, None, :], 1.0 - frac[:, None, :]), axis=2)  # (N, 2^D)
    return np.einsum("nk,nk...->n...", weight, block)


@dataclass(frozen=True)
class VoxelGrid:
    """A regular grid: ``origin`` is the world position of cell 0's centre, ``spacing`` the cell size (m)."""

    origin: tuple[float, ...]
    spacing: tuple[float, ...]
    shape: tuple[int, ...]

    def __post_init__(self):
        shape = tuple(int(n) for n in self.shape)
        if len(shape) == 0 or any(n < 2 for n in shape):
            raise ValueError(f"shape must have at least 2 cells along every axis, got {self.shape!r}")
        spacing = as_spacing(self.spacing, len(shape))
        origin = np.asarray(self.origin, dtype=float)
        if origin.shape != (len(shape),) or not np.all(np.isfinite(origin)):
            raise ValueError(f"origin must be {len(shape)} finite values, got {self.origin!r}")
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "spacing", tuple(float(s) for s in spacing))
        object.__setattr__(self, "origin", tuple(float(o) for o in origin))

    @classmethod
    def from_bounds(cls, lower: Sequence[float], upper: Sequence[float], spacing: ArrayLike) -> VoxelGrid:
        """The grid whose cell centres cover the box ``[lower, upper]`` (m) at the given spacing (m)."""
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        if lower.shape != upper.shape or lower.ndim != 1:
            raise ValueError(f"lower and upper must be two points of one dimension, got {lower!r}, {upper!r}")
        if np.any(upper <= lower):
            raise ValueError(f"upper must exceed lower on every axis, got lower={lower}, upper={upper}")
        spacing = as_spacing(spacing, lower.size)
        shape = np.floor((upper - lower) / spacing + 1e-9).astype(int) + 1
        return cls(tuple(lower), tuple(spacing), tuple(np.maximum(shape, 2)))

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def lower(self) -> np.ndarray:
        """World position of the first cell centre (m)."""
        return np.asarray(self.origin)

    @property
    def upper(self) -> np.ndarray:
        """World position of the last cell centre (m)."""
        return self.lower + (np.asarray(self.shape) - 1) * np.asarray(self.spacing)

    def world_to_index(self, points: ArrayLike) -> np.ndarray:
        """Continuous grid coordinates (cell units) of world points; integers fall on cell centres."""
        pts, single = _as_points(points, self.ndim)
        idx = (pts - self.lower) / np.asarray(self.spacing)
        return idx[0] if single else idx

    def index_to_world(self, index: ArrayLike) -> np.ndarray:
        """World positions (m) of continuous grid coordinates."""
        idx, single = _as_points(index, self.ndim, "index")
        pts = self.lower + idx * np.asarray(self.spacing)
        return pts[0] if single else pts

    def nearest_index(self, points: ArrayLike) -> np.ndarray:
        """Integer index of the cell whose centre is nearest to each point, clamped into the grid."""
        idx = np.rint(self.world_to_index(points)).astype(int)
        return np.clip(idx, 0, np.asarray(self.shape) - 1)

    def contains(self, points: ArrayLike) -> np.ndarray | bool:
        """Whether each point lies within the span of the cell centres (where sampling needs no clamping)."""
        idx = np.atleast_2d(self.world_to_index(points))
        inside = np.all((idx >= -1e-9) & (idx <= np.asarray(self.shape) - 1 + 1e-9), axis=1)
        return bool(inside[0]) if np.ndim(points) == 1 else inside

    def window(self, lower: ArrayLike, upper: ArrayLike) -> tuple[VoxelGrid, tuple[slice, ...]]:
        """The cells from index ``lower`` to ``upper`` (both included) as a grid of their own, with the slices
        that cut a field of this grid down to it."""
        lo, hi = np.asarray(lower, dtype=int), np.asarray(upper, dtype=int)
        if lo.shape != (self.ndim,) or hi.shape != (self.ndim,):
            raise ValueError(f"window bounds must be {self.ndim} indices each, got {lower!r} and {upper!r}")
        if np.any(lo < 0) or np.any(hi >= self.shape) or np.any(hi < lo):
            raise ValueError(
                f"window from {lo.tolist()} to {hi.tolist()} must satisfy 0 <= lower <= upper < {list(self.shape)}"
            )
        sub = VoxelGrid(tuple(self.index_to_world(lo.astype(float))), self.spacing, tuple(hi - lo + 1))
        return sub, tuple(slice(a, b + 1) for a, b in zip(lo, hi, strict=True))

    def cell_centres(self) -> np.ndarray:
        """World positions (m) of every cell centre, shape ``(*shape, ndim)``."""
        axes = [o + s * np.arange(n) for o, s, n in zip(self.origin, self.spacing, self.shape, strict=True)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    # --- sampling -------------------------------------------------------------------------------------
    def _corners(self, points):
        """Lower corner indices, fractional offsets and single-point flag for n-linear interpolation."""
        base, frac = _cell(np.atleast_2d(self.world_to_index(points)), np.asarray(self.shape))
        return base, frac, np.ndim(points) == 1

    def _check_field(self, values: np.ndarray, channels: bool = False):
        shape = np.shape(values)[: self.ndim] if channels else np.shape(values)
        if shape != self.shape:
            raise ValueError(f"field must have the grid's shape {self.shape}, got {np.shape(values)}")

    def sample(self, values: np.ndarray, points: ArrayLike) -> np.ndarray | float:
        """n-linear interpolation of a field at world points; points outside are clamped to the border.

        ``values`` has the grid's shape, or the grid's shape followed by channel axes (several fields stacked,
        sampled in one pass: the result then has those trailing axes too).
        """
        self._check_field(values, channels=True)
        base, frac, single = self._corners(points)
        idx = base[:, None, :] + _unit_corners(self.ndim)[None]  # (N, 2^D, D): every point's cell block at once
        out = _nlinear(frac, values[tuple(idx[..., k] for k in range(self.ndim))])
        if single:
            return float(out[0]) if out.ndim == 1 else out[0]
        return out

    def sample_point(self, values: np.ndarray, point: ArrayLike) -> np.ndarray:
        """:meth:`sample` at one world point (channels allowed), by slicing the 2^D cell block around it:
        the same result at a fraction of the cost, for per-step loops."""
        hi = np.asarray(self.shape) - 1.0
        idx = np.clip((np.asarray(point, dtype=float) - self.lower) / np.asarray(self.spacing), 0.0, hi)
        base = np.minimum(np.floor(idx), hi - 1).astype(int)
        frac = idx - base
        block = values[tuple(slice(b, b + 2) for b in base)]
        for f in frac:  # contract one axis at a time: (1 - f) * low + f * high
            block = block[0] * (1.0 - f) + block[1] * f
        return block

    def sample_gradient(self, values: np.ndarray, points: ArrayLike) -> np.ndarray:
        """Gradient of a field (field units per metre) at world points.

        Central differences at the cell centres (one-sided on the border), n-linearly interpolated, so the
        result is continuous in the points, unlike the derivative of the piecewise n-linear interpolant.
        """
        self._check_field(values)
        base, frac, single = self._corners(points)
        shape = np.asarray(self.shape)
        grad = np.zeros((len(base), self.ndim))
        for corner in product((0, 1), repeat=self.ndim):
            c = np.asarray(corner)
            weight = np.prod(np.where(c, frac, 1.0 - frac), axis=1)
            cell = base + c
            for axis in range(self.ndim):
                hi = cell.copy()
                lo = cell.copy()
                hi[:, axis] = np.minimum(cell[:, axis] + 1, shape[axis] - 1)
                lo[:, axis] = np.maximum(cell[:, axis] - 1, 0)
                step = (hi[:, axis] - lo[:, axis]) * self.spacing[axis]
                diff = values[tuple(hi.T)] - values[tuple(lo.T)]
                grad[:, axis] += weight * diff / step
        return grad[0] if single else grad

    # --- rasterisation --------------------------------------------------------------------------------
    def rasterize(self, primitives: Iterable[Primitive], inflate: float = 0.0, border: int = 0) -> np.ndarray:
        """Boolean occupancy: ``True`` where a cell centre is within ``inflate`` (m) of a primitive.

        ``border`` marks that many outer layers of cells as occupied too (walls around the workspace).
        """
        if not np.isfinite(inflate) or inflate < 0:
            raise ValueError(f"inflate must be a non-negative distance in metres, got {inflate!r}")
        if int(border) != border or border < 0:
            raise ValueError(f"border must be a non-negative number of cells, got {border!r}")
        centres = self.cell_centres().reshape(-1, self.ndim)
        occupied = np.zeros(len(centres), dtype=bool)
        for prim in primitives:
            if prim.ndim != self.ndim:
                raise ValueError(f"{prim!r} is {prim.ndim}-D but the grid is {self.ndim}-D")
            occupied |= prim.signed_distance(centres) <= inflate
        occupied = occupied.reshape(self.shape)
        if border:
            b = int(border)
            for axis in range(self.ndim):
                sl = [slice(None)] * self.ndim
                sl[axis] = slice(0, b)
                occupied[tuple(sl)] = True
                sl[axis] = slice(-b, None)
                occupied[tuple(sl)] = True
        return occupied


# --- primitives ---------------------------------------------------------------------------------------
def _rotation(rotation, ndim: int) -> np.ndarray:
    """A rotation matrix from None (identity), a matrix, an angle (2-D, rad) or a quaternion (3-D, xyzw)."""
    if rotation is None:
        return np.eye(ndim)
    rot = np.asarray(rotation, dtype=float)
    if ndim == 2 and rot.ndim == 0:
        c, s = np.cos(rot), np.sin(rot)
        return np.array([[c, -s], [s, c]])
    if ndim == 3 and rot.shape == (4,):
        from scipy.spatial.transform import Rotation

        if not np.isclose(np.linalg.norm(rot), 1.0, atol=1e-6):
            raise ValueError(f"a quaternion rotation must have unit norm, got {rotation!r}")
        return Rotation.from_quat(rot).as_matrix()
    if rot.shape == (ndim, ndim):
        if not np.allclose(rot @ rot.T, np.eye(ndim), atol=1e-6) or np.linalg.det(rot) < 0:
            raise ValueError(f"rotation must be a proper rotation matrix, got {rotation!r}")
        return rot
    raise ValueError(
        f"rotation must be None, a {ndim}x{ndim} matrix"
        + (", or an angle in radians" if ndim == 2 else ", or a unit quaternion (x, y, z, w)")
        + f"; got {rotation!r}"
    )


def _box_sdf(local: np.ndarray, half: np.ndarray) -> np.ndarray:
    q = np.abs(local) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def _positive(value, name):
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return arr


@dataclass(frozen=True)
class Box:
    """A box with centre (m), half extents (m) and an optional rotation (see :func:`_rotation`)."""

    centre: Sequence[float]
    half_extents: Sequence[float]
    rotation: object = None
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        half = _positive(self.half_extents, "half_extents")
        if half.shape != np.shape(self.centre):
            raise ValueError(f"half_extents {self.half_extents!r} and centre {self.centre!r} differ in size")
        object.__setattr__(self, "_rot", _rotation(self.rotation, len(half)))

    @property
    def ndim(self) -> int:
        return len(self.centre)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        local = (points - np.asarray(self.centre, dtype=float)) @ self._rot
        return _box_sdf(local, np.asarray(self.half_extents, dtype=float))


@dataclass(frozen=True)
class Sphere:
    """A ball (a disc in 2-D) with centre (m) and radius (m)."""

    centre: Sequence[float]
    radius: float

    def __post_init__(self):
        _positive(self.radius, "radius")

    @property
    def ndim(self) -> int:
        return len(self.centre)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return np.linalg.norm(points - np.asarray(self.centre, dtype=float), axis=-1) - self.radius


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder (3-D): centre (m), radius (m), half height (m) along the rotated z axis."""

    centre: Sequence[float]
    radius: float
    half_height: float
    rotation: object = None
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if len(self.centre) != 3:
            raise ValueError(f"a Cylinder is 3-D, got centre {self.centre!r}")
        _positive(self.radius, "radius")
        _positive(self.half_height, "half_height")
        object.__setattr__(self, "_rot", _rotation(self.rotation, 3))

    ndim = 3

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        local = (points - np.asarray(self.centre, dtype=float)) @ self._rot
        radial = np.linalg.norm(local[..., :2], axis=-1) - self.radius
        d = np.stack([radial, np.abs(local[..., 2]) - self.half_height], -1)
        return np.linalg.norm(np.maximum(d, 0.0), axis=-1) + np.minimum(d.max(axis=-1), 0.0)


@dataclass(frozen=True)
class HalfSpace:
    """The solid ``{x : normal . x <= offset}`` (a table top is ``normal=(0, 0, 1)``, ``offset=height``)."""

    normal: Sequence[float]
    offset: float

    def __post_init__(self):
        n = np.asarray(self.normal, dtype=float)
        norm = np.linalg.norm(n)
        if n.ndim != 1 or not np.isfinite(norm) or norm == 0:
            raise ValueError(f"normal must be a non-zero vector, got {self.normal!r}")
        if not np.isfinite(self.offset):
            raise ValueError(f"offset must be finite, got {self.offset!r}")

    @property
    def ndim(self) -> int:
        return len(self.normal)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        n = np.asarray(self.normal, dtype=float)
        norm = np.linalg.norm(n)
        return points @ (n / norm) - self.offset / norm


Primitive = Box | Sphere | Cylinder | HalfSpace


class FieldSampler:
    """:meth:`VoxelGrid.sample` of one field (channels allowed) at many points, for per-step loops.

    The field is flattened once and each call gathers every point's cell block in one ``take``, skipping the
    argument checks of :meth:`VoxelGrid.sample`: the same values (the same arithmetic), at a fraction of the
    cost per call. Points are (N, ndim) world points (m); points outside are clamped to the border.
    """

    def __init__(self, grid: VoxelGrid, values: np.ndarray):
        grid._check_field(values, channels=True)
        self.grid = grid
        values = np.asarray(values)
        self._channels = values.shape[grid.ndim :]
        self._flat = values.reshape((-1, *self._channels))
        self._lower = grid.lower
        self._spacing = np.asarray(grid.spacing)
        self._shape = np.asarray(grid.shape)
        strides = np.cumprod((self._shape[1:])[::-1])[::-1].tolist() + [1]  # C order, in cells
        self._strides = np.asarray(strides)
        self._offsets = _unit_corners(grid.ndim) @ self._strides  # (2^D,) flat offsets of a cell's corners

    def __call__(self, points: np.ndarray) -> np.ndarray:
        base, frac = _cell((np.asarray(points, dtype=float) - self._lower) / self._spacing, self._shape)
        return _nlinear(frac, self._flat[(base @ self._strides)[:, None] + self._offsets[None]])


class PointSampler:
    """Fast n-linear value and gradient of one field at one world point at a time.

    The same results as :meth:`VoxelGrid.sample` and :meth:`VoxelGrid.sample_gradient` inside the grid
    (gradients differ on the outermost layer of cells), at a fraction of their per-call cost: made for loops
    that query one point per step, such as path descent or a control loop.
    """

    def __init__(self, grid: VoxelGrid, values: np.ndarray):
        grid._check_field(values)
        self.grid = grid
        # One layer of edge padding so a 4^D block around any inside point exists.
        self._padded = np.pad(np.asarray(values, dtype=float), 1, mode="edge")
        self._lower = grid.lower
        self._spacing = np.asarray(grid.spacing)
        self._hi = np.asarray(grid.shape) - 1.0
        self._lower_f, self._spacing_f, self._hi_f = (a.tolist() for a in (self._lower, self._spacing, self._hi))
        nd = grid.ndim
        self._inner = tuple(slice(1, 3) for _ in range(nd))
        self._shifts = [
            (
                tuple(slice(2, 4) if a == k else slice(1, 3) for a in range(nd)),
                tuple(slice(0, 2) if a == k else slice(1, 3) for a in range(nd)),
            )
            for k in range(nd)
        ]

    def _block(self, point):
        # Per axis in Python floats: the arithmetic of the array form, without its per-call cost.
        coords = np.asarray(point, dtype=float).reshape(-1).tolist()
        if len(coords) != len(self._lower_f) or not all(map(math.isfinite, coords)):
            raise ValueError(f"point must be {len(self._lower_f)} finite coordinates (m), got {point!r}")
        base, weights = [], [1.0]
        for x, lo, h, hi in zip(coords, self._lower_f, self._spacing_f, self._hi_f, strict=True):
            i = min(max((x - lo) / h, 0.0), hi)
            b = int(min(math.floor(i), hi - 1))
            f = i - b
            base.append(b)
            weights = [w * c for w in weights for c in (1.0 - f, f)]
        block = self._padded[tuple(slice(b, b + 4) for b in base)]
        return block, np.array(weights).reshape((2,) * len(base))

    def value(self, point: ArrayLike) -> float:
        block, w = self._block(point)
        return float((block[self._inner] * w).sum())

    def gradient(self, point: ArrayLike) -> np.ndarray:
        block, w = self._block(point)
        return np.array(
            [
                ((block[hi] - block[lo]) * w).sum() / (2 * h)
                for (hi, lo), h in zip(self._shifts, self._spacing, strict=True)
            ]
        )
