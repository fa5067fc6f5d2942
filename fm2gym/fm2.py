"""Fast Marching Square (FM2) path planning in n dimensions.

The method of the paper's section II, in three steps on a boolean occupancy grid:

1. :func:`velocity_map` -- the first wave: the distance from every cell to the nearest obstacle, normalised
   to ``[0, 1]`` (0 on obstacles). The paper calls its value the "grey level"; here it is ``W``.
2. :func:`arrival_time` -- the second wave: Fast Marching from the goal with speed ``W`` (scikit-fmm's
   ``travel_time``). The paper's "distances map" of this wave is the arrival time ``T`` (seconds for a unit
   top speed of 1 m/s).
3. :func:`descend` -- the path: gradient descent on the interpolated ``T`` from the start to the goal.

:func:`plan` runs all three between world points and returns a :class:`PlannedPath`. ``T`` has a single minimum (the
goal), so the descent has no local minima, and when no path exists :class:`NoPathError` says why (the
paper's completeness). ``method="fm"`` is plain Fast Marching (binary speed) for comparison.
"""

from __future__ import annotations

import numbers
import time
from dataclasses import dataclass, field
from itertools import product
from typing import TYPE_CHECKING

import numpy as np
import skfmm

from fm2gym.grid import PointSampler, VoxelGrid, as_spacing
from fm2gym.metrics import path_metrics

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "NoPathError",
    "PlannedPath",
    "distance_map",
    "velocity_map",
    "grey_level",
    "arrival_time",
    "descend",
    "plan",
    "waves",
    "Waves",
    "DISTANCE_METHODS",
    "MAX_CELLS",
    "MAX_COORDINATE_CELLS",
    "MIN_STEP",
    "SPACING_RANGE",
]

MAX_CELLS = 2**26  # cells a grid may hold: the waves keep several float arrays of its size (64 Mi cells: GiBs)
MIN_STEP = 0.01  # the descent's smallest step (cells); its step count grows as 1 / step
# The cell sizes (m) the waves are exact for: the edt package works in float32 and the goal's front squares
# distances, so cells much below 1e-19 m or grids much beyond 1e19 m underflow or overflow (a spacing of 1e-200
# planned a one-point "path"); a nanometre to a million kilometres leaves orders of magnitude on both sides.
SPACING_RANGE = (1e-9, 1e9)
# How far (in cells of the finest axis) a grid's cell centres may lie from 0: float64 then places a coordinate
# to better than 1e-3 of a cell (measured: 4e-4 cells at 1e12; at 1e14 the descent took another path).
MAX_COORDINATE_CELLS = 1e12
# A velocity map's largest speed, at least: its arrival times (distance / speed) and the descent's squares of
# their gradients stay within float64 (at 1e-200 the descent's gradients overflowed to a cell-by-cell path).
_MIN_TOP_SPEED = 1e-100

DISTANCE_METHODS = ("edt", "scipy", "fmm")


class NoPathError(ValueError):
    """No path exists: the start or goal is outside the grid or in an obstacle, or the goal is unreachable."""


def _got(value) -> str:
    """A value for an error message, with its type where its repr does not show it: ``'0.1' (a str)``."""
    shown = repr(value)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return shown
    return f"{shown[:80]}{'...' if len(shown) > 80 else ''} (a {type(value).__name__})"


def _real(value, name: str, allowed: str) -> float:
    """A real scalar argument as a float (an int, a float, a NumPy number or a 0-d array of one); a string, a
    bool, a complex number or an array is a ValueError naming ``name``, the value and what is ``allowed``."""
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
        return float(value)
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        return float(value)
    raise ValueError(f"{name} must be {allowed}, got {_got(value)}")


def _real_array(value, name: str, allowed: str) -> np.ndarray:
    """A numeric argument (a scalar, a sequence or an array of real numbers) as a float array; strings, bools,
    complex numbers and ragged or non-numeric sequences are a ValueError naming ``name``, the value and
    what is ``allowed`` (``np.asarray(..., dtype=float)`` would take ``'0.1'`` and ``True`` as numbers)."""
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be {allowed}, got {_got(value)}")
    try:
        arr = np.asarray(value)
    except ValueError:  # a ragged sequence
        raise ValueError(f"{name} must be {allowed}, got {_got(value)}") from None
    if arr.dtype.kind == "O" and all(
        isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) for v in arr.flat
    ):
        arr = arr.astype(float)
    if arr.dtype.kind not in "iuf":
        kind = f"an array of dtype {arr.dtype}" if isinstance(value, np.ndarray) else _got(value)
        raise ValueError(f"{name} must be {allowed}, got {kind}")
    return arr.astype(float, copy=False)


def _spacing(spacing, ndim: int) -> np.ndarray:
    """``spacing`` (a cell size in metres, or one per axis) as a float array, within :data:`SPACING_RANGE`."""
    lo, hi = SPACING_RANGE
    allowed = f"a cell size in metres in [{lo:g}, {hi:g}] (SPACING_RANGE), or one per axis"
    spacing = as_spacing(_real_array(spacing, "spacing", allowed), ndim)
    if np.any(spacing < lo) or np.any(spacing > hi):
        raise ValueError(f"spacing must be {allowed}, got {fmt_point(spacing)}")
    return spacing


def _grid(origin, spacing: np.ndarray, shape: tuple[int, ...]) -> VoxelGrid:
    """The grid of cell size ``spacing`` and ``shape`` whose cell 0 is at ``origin`` (zeros for None)."""
    ndim = len(shape)
    if origin is None:
        origin = np.zeros(ndim)
    else:
        origin = _real_array(origin, "origin", f"the {ndim} finite world coordinates (m) of cell 0's centre")
    grid = VoxelGrid(origin, spacing, shape)
    far = float(np.max(np.maximum(np.abs(grid.lower), np.abs(grid.upper)) / spacing))
    if far > MAX_COORDINATE_CELLS:
        raise ValueError(
            f"origin {fmt_point(grid.origin)} puts the grid's cells up to {far:.3g} cells from 0; at most "
            f"{MAX_COORDINATE_CELLS:g} (MAX_COORDINATE_CELLS), where float64 still places a point within a "
            "small fraction of a cell: plan in coordinates nearer the grid"
        )
    return grid


def _check_step(step) -> float:
    step = _real(step, "step", f"a number of cells in [{MIN_STEP}, 1]")
    if not MIN_STEP <= step <= 1:
        raise ValueError(f"step must be in [{MIN_STEP}, 1] cells, got {step!r}")
    return step


def _check_saturation(saturation) -> float | None:
    if saturation is None:
        return None
    allowed = "a positive, finite distance in metres, or None"
    value = _real(saturation, "saturation", allowed)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"saturation must be {allowed}, got {saturation!r}")
    return value


def _check_method(value, name: str, allowed: tuple[str, ...]) -> str:
    if not (isinstance(value, str) and value in allowed):
        shown = repr(value) if isinstance(value, str) else _got(value)
        raise ValueError(f"{name} must be one of {allowed}, got {shown}")
    return value


def _check_occupancy(occupancy) -> np.ndarray:
    if not isinstance(occupancy, np.ndarray) or occupancy.dtype != bool:
        dtype = getattr(occupancy, "dtype", type(occupancy).__name__)
        raise ValueError(f"occupancy must be a numpy array of dtype bool (True = obstacle), got {dtype}")
    if occupancy.ndim < 1 or min(occupancy.shape) < 2:
        raise ValueError(f"occupancy must have at least 2 cells along every axis, got shape {occupancy.shape}")
    if occupancy.size > MAX_CELLS:
        raise ValueError(
            f"occupancy has {occupancy.size:,} cells (shape {occupancy.shape}); at most {MAX_CELLS:,} (MAX_CELLS): "
            "use coarser cells or a smaller region"
        )
    return occupancy


def distance_map(occupancy: np.ndarray, spacing: ArrayLike = 1.0, method: str = "edt") -> np.ndarray:
    """Distance (m) from every cell centre to the nearest obstacle; 0 on obstacles, ``inf`` with none.

    ``method``: ``"edt"`` (the ``edt`` package's exact Euclidean distance transform, the fastest; on grids
    of other than two or three dimensions, scipy's),
    ``"scipy"`` (scipy's exact transform, same values) or ``"fmm"`` (scikit-fmm's first-order distance from
    the obstacle boundary, as the paper computes its first wave; half a cell smaller than the exact ones).
    """
    occupancy = _check_occupancy(occupancy)
    spacing = _spacing(spacing, occupancy.ndim)
    _check_method(method, "method", DISTANCE_METHODS)
    if not occupancy.any():
        return np.full(occupancy.shape, np.inf)
    free = ~occupancy
    if method == "edt" and occupancy.ndim not in (2, 3):
        method = "scipy"  # the edt package transforms 2-D and 3-D grids only; scipy's gives the same values
    if method == "edt":
        import edt

        dist = edt.edt(np.ascontiguousarray(free, dtype=np.uint8), anisotropy=tuple(spacing), black_border=False)
        dist = np.asarray(dist, dtype=float)
    elif method == "scipy":
        from scipy.ndimage import distance_transform_edt

        dist = distance_transform_edt(free, sampling=spacing)
    else:
        if occupancy.all():
            return np.zeros(occupancy.shape)
        dist = skfmm.distance(np.where(occupancy, -1.0, 1.0), dx=spacing)
        dist = np.maximum(np.asarray(dist, dtype=float), 0.0)
    dist[occupancy] = 0.0
    return dist


def velocity_map(
    occupancy: np.ndarray, spacing: ArrayLike = 1.0, saturation: float | None = None, method: str = "edt"
) -> np.ndarray:
    """The FM2 velocity map ``W`` in ``[0, 1]``: 0 on obstacles, growing with the distance to them.

    ``saturation`` (m): the distance beyond which the speed is 1, ``W = min(d / saturation, 1)``; ``None``
    normalises by the largest distance in the grid. With no obstacle at all, ``W`` is 1 everywhere.
    """
    saturation = _check_saturation(saturation)
    return _normalise(distance_map(occupancy, spacing, method), saturation)


def grey_level(distance: ArrayLike, saturation: float) -> np.ndarray:
    """The velocity map's grey level at distances (m) from the obstacles: ``min(1, d / saturation)``, and 0
    at or inside them (a negative distance). The one place the formula is written."""
    if type(saturation) is not float or not 0 < saturation < np.inf:  # the common case checked in one line
        allowed = "a positive, finite distance in metres"
        value = _real(saturation, "saturation", allowed)
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"saturation must be {allowed}, got {saturation!r}")
        saturation = value
    with np.errstate(over="ignore"):  # a tiny saturation: the quotient overflows to inf, clipped to 1
        return np.clip(np.asarray(distance, dtype=float) / saturation, 0.0, 1.0)


def _normalise(dist: np.ndarray, saturation: float | None) -> np.ndarray:
    if np.isinf(dist).all():
        return np.ones(dist.shape)
    scale = saturation if saturation is not None else dist.max()
    if scale <= 0:
        return np.zeros(dist.shape)
    return grey_level(dist, scale)


def fmt_point(values: ArrayLike) -> str:
    """A point or cell for an error message: ``(0.1, 0.25, 0.3)``."""
    return "(" + ", ".join(f"{float(v):.6g}" for v in np.ravel(values)) + ")"


def _check_point(grid: VoxelGrid, point, name: str, occupancy: np.ndarray | None = None) -> np.ndarray:
    """A world point as an array; NoPathError when it is outside the grid or in an obstacle cell."""
    p = _real_array(point, name, f"{grid.ndim} world coordinates (m), like the grid")
    if p.shape != (grid.ndim,):
        raise ValueError(f"{name} must have {grid.ndim} coordinates, like the grid, got {point!r}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be finite, got {point!r}")
    if not grid.contains(p):
        raise NoPathError(
            f"{name} {fmt_point(p)} is outside the grid, which spans {fmt_point(grid.lower)} to {fmt_point(grid.upper)}"
        )
    if occupancy is not None:
        cell = tuple(grid.nearest_index(p))
        if occupancy[cell]:
            raise NoPathError(f"{name} {fmt_point(p)} lies in an obstacle (cell {fmt_point(cell)})")
    return p


def goal_front(grid: VoxelGrid, goal: ArrayLike) -> tuple[np.ndarray, float]:
    """The second wave's initial front: each cell centre's distance to ``goal`` (m) and the front's radius (m).

    The front is a small sphere around the goal, so the goal need not sit on a cell centre; its radius is
    half a cell diagonal, so at least one cell centre lies inside it wherever the goal is.
    """
    radius = 0.5 * float(np.linalg.norm(grid.spacing)) * (1 + 1e-6)
    dist2 = np.zeros(())
    for axis, (o, s, n, g) in enumerate(zip(grid.origin, grid.spacing, grid.shape, goal, strict=True)):
        shape = [1] * grid.ndim
        shape[axis] = n
        dist2 = dist2 + ((o + s * np.arange(n) - g) ** 2).reshape(shape)
    return np.sqrt(dist2), radius


def arrival_time(
    velocity: np.ndarray, goal: ArrayLike, spacing: ArrayLike = 1.0, origin: ArrayLike | None = None
) -> np.ma.MaskedArray:
    """The second wave: arrival time (s) of a wave leaving ``goal`` (world point, m) at speed ``velocity``.

    Cells with zero speed (obstacles) and cells the wave cannot reach are masked. ``T`` is 0 at the goal and
    equals the distance to the goal divided by the speed where the speed is uniform.
    """
    allowed = "a finite, non-negative array of speeds (a velocity map in [0, 1]; occupancy goes to velocity_map)"
    velocity = _real_array(velocity, "velocity", allowed)
    if velocity.ndim < 1 or not np.all(np.isfinite(velocity)) or np.any(velocity < 0):
        raise ValueError(f"velocity must be {allowed}")
    grid = _grid(origin, _spacing(spacing, velocity.ndim), velocity.shape)
    spacing = np.asarray(grid.spacing)
    goal = _check_point(grid, goal, "goal", velocity <= 0)
    blocked = velocity <= 0
    dist, radius = goal_front(grid, goal)
    # T scales as 1 / speed, so a map of tiny speeds (a saturation far beyond the grid's distances) is marched
    # at unit top speed and its times divided back: skfmm and the goal's floor below lose speeds under 1e-12.
    top = float(velocity.max())
    scale = top if 0 < top < 1e-6 else 1.0
    if top > 0 and top < _MIN_TOP_SPEED:
        raise ValueError(
            f"velocity must be {allowed}; its largest speed is {top:.3g}, below {_MIN_TOP_SPEED:g}, where the "
            "arrival times' gradients overflow (a saturation far beyond the grid's distances?)"
        )
    speed = np.where(blocked, 1.0, velocity / scale)
    v_goal = max(grid.sample(velocity, goal) / scale, 1e-12)
    inside = dist < radius
    try:
        travel = skfmm.travel_time(np.ma.MaskedArray(dist - radius, mask=blocked), speed, dx=spacing)
    except ValueError as err:  # the front touches no free cell outside it: the goal's pocket is that small
        if "zero contour" not in str(err):
            raise
        travel = np.ma.MaskedArray(np.zeros(velocity.shape), mask=True)
    unreached = np.ma.getmaskarray(travel) | blocked
    # skfmm measures from the initial front; add the front's own travel time so T(goal) = 0.
    out = np.where(inside, dist / v_goal, np.ma.getdata(travel) + radius / v_goal)
    if scale != 1.0:
        out = out / scale
    # Obstacles stay masked even inside the initial front (in 4-D a whole-cell neighbour of a goal on a cell
    # centre lies in it, and a path descended through one).
    return np.ma.MaskedArray(out, mask=(unreached & ~inside) | blocked)


def _neighbour_offsets(ndim: int) -> np.ndarray:
    """The cell itself and its 3**ndim - 1 neighbours, as index offsets."""
    return np.array(list(product((-1, 0, 1), repeat=ndim)))


def descend(
    arrival: np.ndarray,
    start: ArrayLike,
    spacing: ArrayLike = 1.0,
    origin: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    step: float = 0.5,
    max_steps: int | None = None,
    stats: dict | None = None,
) -> np.ndarray:
    """The path from ``start`` down the arrival time ``arrival`` to its minimum (the goal), world points (m).

    Classic fourth-order Runge-Kutta on the unit descent direction ``-grad T / |grad T|`` (central
    differences, n-linearly interpolated), in steps of ``step`` cells. Each step must lower ``T`` and land
    in a reached cell; where it does not (a saddle, a plateau, a corner of an obstacle) the descent takes
    a discrete step to the neighbouring cell of least ``T`` instead, which always exists on a Fast Marching
    solution, so the descent ends at the goal. Returns an (N, D) array, start first and the goal last.
    A ``stats`` dict, when given, receives ``steps`` (the descent's steps), ``fallback_steps`` (how many
    of them were discrete) and ``fallback_points`` (where they started, (K, D) world points), which measure
    the paper's claim that FM2's arrival time has no local minima.
    """
    arrival = np.ma.asarray(arrival)
    ndim = arrival.ndim
    step = _check_step(step)
    if max_steps is not None and (
        isinstance(max_steps, (bool, np.bool_)) or not isinstance(max_steps, numbers.Integral) or max_steps < 1
    ):
        raise ValueError(f"max_steps must be a whole number of steps of at least 1, or None, got {_got(max_steps)}")
    if stats is not None and not isinstance(stats, dict):
        raise ValueError(f"stats must be a dict to receive the descent's counts, or None, got {_got(stats)}")
    grid = _grid(origin, _spacing(spacing, ndim), arrival.shape)
    spacing = np.asarray(grid.spacing)
    blocked = np.ma.getmaskarray(arrival)
    finite = np.asarray(arrival.filled(np.inf), dtype=float)
    start = _check_point(grid, start, "start", blocked)
    if goal is None:
        goal = grid.index_to_world(np.array(np.unravel_index(np.argmin(finite), finite.shape), dtype=float))
    goal = _check_point(grid, goal, "goal")
    # Blocked cells get a high arrival time, so the interpolated gradient leads away from them.
    filled = np.where(blocked, finite[~blocked].max() * 1.5 + 1.0, finite)
    h = step * float(spacing.min())
    stop = float(spacing.max())
    offsets = _neighbour_offsets(ndim)
    shape = np.asarray(arrival.shape)
    if max_steps is None:
        max_steps = int(20 * shape.sum() / step)

    field = PointSampler(grid, filled)
    lower, upper = grid.lower, shape - 1

    def direction(p: np.ndarray) -> np.ndarray:
        g = field.gradient(p)
        n = np.linalg.norm(g)
        return -g / n if n > 0 else np.zeros(ndim)

    def free(p: np.ndarray) -> bool:
        idx = (p - lower) / spacing
        inside = bool(np.all((idx >= 0) & (idx <= upper)))
        return inside and not blocked[tuple(np.rint(idx).astype(int))]

    path = [start]
    p = start
    t = field.value(p)
    fallbacks = []
    for _ in range(max_steps):
        if np.linalg.norm(p - goal) <= stop:
            break
        k1 = direction(p)
        k2 = direction(p + 0.5 * h * k1)
        k3 = direction(p + 0.5 * h * k2)
        k4 = direction(p + h * k3)
        d = k1 + 2 * k2 + 2 * k3 + k4
        n = np.linalg.norm(d)
        q = p + h * d / n if n > 0 else p
        tq = field.value(q) if n > 0 else np.inf
        if not (tq < t and free(q)):
            # Discrete fallback: the neighbouring cell centre of least arrival time.
            cell = grid.nearest_index(p)
            cand = cell + offsets
            ok = np.all((cand >= 0) & (cand < shape), axis=1)
            cand = cand[ok]
            values = filled[tuple(cand.T)]
            values[blocked[tuple(cand.T)]] = np.inf
            best = cand[np.argmin(values)]
            q = grid.index_to_world(best.astype(float))
            tq = field.value(q)
            if not tq < t:
                # Already at a cell centre whose neighbours are all higher: that cell holds the goal.
                break
            fallbacks.append(p)
        path.append(q)
        p, t = q, tq
    else:
        raise RuntimeError(f"descent did not reach the goal within {max_steps} steps")
    if stats is not None:
        stats.update(
            steps=len(path) - 1, fallback_steps=len(fallbacks), fallback_points=np.reshape(fallbacks, (-1, ndim))
        )
    if np.linalg.norm(path[-1] - goal) > 0:
        path.append(goal)
    return np.asarray(path)


@dataclass
class PlannedPath:
    """A planned path: ``points`` (N, D) in metres, start first and goal last, with what lies along it.

    ``clearance`` is the distance (m) from each point to the nearest obstacle, ``velocity`` the velocity map
    there, ``arrival`` the arrival time, and ``timings`` the seconds spent in each planning stage.
    """

    points: np.ndarray
    clearance: np.ndarray
    velocity: np.ndarray
    arrival: np.ndarray
    method: str
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def length(self) -> float:
        """Length of the polyline (m)."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def metrics(self) -> dict[str, float]:
        """Length, clearance, smoothness and planning times (see :func:`fm2gym.metrics.path_metrics`)."""
        return path_metrics(self.points, self.clearance, self.timings)

    @property
    def start(self) -> np.ndarray:
        return self.points[0]

    @property
    def goal(self) -> np.ndarray:
        return self.points[-1]


@dataclass(eq=False)
class Waves:
    """FM2's two waves toward one ``goal`` on one grid, ready to give paths from any start.

    ``occupancy`` the grid it was made on, ``distance`` (m) to the nearest obstacle, the velocity map
    ``velocity`` (``W``) and the masked arrival
    time ``arrival`` (s), with the seconds each wave took in ``timings``. Made by :func:`waves`; an
    environment keeps them as observation features and a planner descends them (:meth:`path`).
    """

    grid: VoxelGrid
    goal: np.ndarray
    occupancy: np.ndarray
    distance: np.ndarray
    velocity: np.ndarray
    arrival: np.ma.MaskedArray
    method: str
    timings: dict[str, float] = field(default_factory=dict)

    def check_start(self, start: ArrayLike) -> np.ndarray:
        """``start`` as an array; :class:`NoPathError` when it is off the grid, in an obstacle or cut off."""
        start = _check_point(self.grid, start, "start", self.occupancy)
        if self.arrival.mask[tuple(self.grid.nearest_index(start))]:
            raise NoPathError(
                f"goal {fmt_point(self.goal)} is unreachable from start {fmt_point(start)}: no free corridor joins them"
            )
        return start

    def path(self, start: ArrayLike, step: float = 0.5) -> PlannedPath:
        """The path from ``start`` down the arrival time to the goal (see :func:`descend`)."""
        start = self.check_start(start)
        step = _check_step(step)
        grid = self.grid
        t0 = time.perf_counter()
        points = descend(self.arrival, start, grid.spacing, grid.origin, goal=self.goal, step=step)
        return self.along(points, dict(self.timings, descent=time.perf_counter() - t0))

    def along(self, points: np.ndarray, timings: dict[str, float] | None = None) -> PlannedPath:
        """The :class:`PlannedPath` through ``points`` (N, D; m, on this grid): the clearance, velocity map
        and arrival time sampled at each, with ``timings`` (default: the waves')."""
        grid, dist = self.grid, self.distance
        finite_dist = np.where(np.isinf(dist), np.finfo(float).max, dist)
        return PlannedPath(
            points=points,
            clearance=grid.sample(finite_dist, points) if np.isfinite(dist).any() else np.full(len(points), np.inf),
            velocity=grid.sample(self.velocity, points),
            arrival=grid.sample(self.arrival.filled(self.arrival.max()), points),
            method=self.method,
            timings=dict(self.timings) if timings is None else timings,
        )


def _check_options(method: str, saturation: float | None, distance: str) -> float | None:
    _check_method(method, "method", ("fm2", "fm"))
    _check_method(distance, "distance", DISTANCE_METHODS)
    return _check_saturation(saturation)


def waves(
    occupancy: np.ndarray,
    goal: ArrayLike,
    spacing: ArrayLike = 1.0,
    origin: ArrayLike | None = None,
    saturation: float | None = None,
    method: str = "fm2",
    distance: str = "edt",
) -> Waves:
    """The two waves of FM2 toward ``goal`` (world point, m) on a boolean occupancy grid; the arguments
    as :func:`plan`'s. Raises :class:`NoPathError` when the goal is outside the grid or in an obstacle."""
    occupancy = _check_occupancy(occupancy)
    saturation = _check_options(method, saturation, distance)
    grid = _grid(origin, _spacing(spacing, occupancy.ndim), occupancy.shape)
    spacing = np.asarray(grid.spacing)
    goal = _check_point(grid, goal, "goal", occupancy)
    timings = {}
    t0 = time.perf_counter()
    dist = distance_map(occupancy, spacing, distance)
    speed = _normalise(dist, saturation) if method == "fm2" else (~occupancy).astype(float)
    top = float(speed.max())
    if 0 < top < _MIN_TOP_SPEED:
        raise ValueError(
            f"saturation must be at most {1 / _MIN_TOP_SPEED:g} times the largest distance to an obstacle in the "
            f"grid ({float(dist.max()):.6g} m), so that the velocity map's speeds stay above {_MIN_TOP_SPEED:g}; "
            f"got {saturation!r}"
        )
    timings["velocity_map"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    arrival = arrival_time(speed, goal, spacing, grid.origin)
    timings["arrival_time"] = time.perf_counter() - t0
    return Waves(grid, goal, occupancy, dist, speed, arrival, method, timings)


def plan(
    occupancy: np.ndarray,
    start: ArrayLike,
    goal: ArrayLike,
    spacing: ArrayLike = 1.0,
    origin: ArrayLike | None = None,
    saturation: float | None = None,
    method: str = "fm2",
    distance: str = "edt",
    step: float = 0.5,
) -> PlannedPath:
    """Plan a path from ``start`` to ``goal`` (world points, m) on a boolean occupancy grid.

    ``origin`` is the world position of cell 0's centre (zeros by default) and ``spacing`` the cell size
    (m). ``method="fm2"`` moves at the velocity map's speed (smooth paths that keep clear of obstacles);
    ``method="fm"`` at unit speed in free space (shortest paths, which graze obstacles). ``distance`` picks
    the distance transform (see :func:`distance_map`). Raises :class:`NoPathError` when the start or goal is
    outside the grid or in an obstacle, or the goal cannot be reached from the start. The two waves alone,
    for paths from many starts, come from :func:`waves`.
    """
    occupancy = _check_occupancy(occupancy)
    _check_options(method, saturation, distance)
    grid = _grid(origin, _spacing(spacing, occupancy.ndim), occupancy.shape)
    _check_point(grid, start, "start", occupancy)  # the start's and the step's errors before the waves' cost
    _check_step(step)
    return waves(occupancy, goal, spacing, origin, saturation, method, distance).path(start, step)
