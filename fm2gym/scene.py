"""Scenes: what is where, sampled from a seeded ``numpy.random.Generator``.

A :class:`Scene` holds the object to grasp, the table, optional clutter, and the hand's start (palm
position and partially closed joint angles), as the paper's simulations randomise them. The same scene
builds the planner's occupancy grids and, later, the PyBullet world: one geometry for both.

World frame: z up, the table top at ``table_height``. The hand approaches from above by default: the palm
normal (its z axis) points down, and the palm's x axis follows the object's yaw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fm2gym.grid import Box, HalfSpace
from fm2gym.hand import DEG, HandSpec
from fm2gym.layouts import LAYOUTS, SHELF_START, SHELF_START_HEIGHT, bin_walls, near_obstacles, shelf_walls
from fm2gym.objects import KINDS, kind

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fm2gym.grid import Primitive

__all__ = [
    "GraspObject",
    "Scene",
    "sample_scene",
    "OBJECT_KINDS",
    "MAX_CLUTTER",
    "yaw_quaternion",
    "palm_rotation_for",
]

MAX_CLUTTER = 20  # clutter boxes a sampled scene may hold (its layout's solids besides, fm2gym.layouts)

OBJECT_KINDS = tuple(KINDS)


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) of a rotation by ``yaw`` (rad) about the world z axis."""
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


@dataclass(frozen=True)
class GraspObject:
    """The object to grasp, standing upright on the table with a yaw (rad) about the vertical.

    ``size`` is ``(hx, hy, hz)`` half extents for a box, ``(radius, half_height)`` for a cylinder (axis
    vertical), ``(radius,)`` for a sphere; metres. ``mass`` in kg; ``friction`` the Coulomb coefficient.
    """

    kind: str
    size: tuple[float, ...]
    position: tuple[float, float, float]
    yaw: float = 0.0
    mass: float = 0.1
    friction: float = 0.8

    def __post_init__(self):
        n = len(kind(self.kind).size_names)
        if len(self.size) != n or not all(np.isfinite(s) and s > 0 for s in self.size):
            raise ValueError(f"a {self.kind}'s size must be {n} positive values (m), got {self.size!r}")
        if not (np.isfinite(self.mass) and self.mass > 0 and np.isfinite(self.friction) and self.friction > 0):
            raise ValueError(f"mass and friction must be positive, got {self.mass!r}, {self.friction!r}")
        if np.shape(self.position) != (3,) or not np.all(np.isfinite(self.position)):
            raise ValueError(f"an object's position must be three finite coordinates (m), got {self.position!r}")
        if not np.isfinite(self.yaw):
            raise ValueError(f"an object's yaw must be a finite angle (rad), got {self.yaw!r}")

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        return yaw_quaternion(self.yaw)

    @property
    def half_height(self) -> float:
        """Half the object's vertical extent (m)."""
        return kind(self.kind).half_height(self.size)

    @property
    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def primitive(self) -> Primitive:
        """The object as a grid primitive (world frame), made once: planning asks for it thousands of times."""
        prim = self.__dict__.get("_primitive")
        if prim is None:
            prim = kind(self.kind).primitive(self.position, self.size, self.rotation)
            object.__setattr__(self, "_primitive", prim)  # a cache, not a field: equality and hash ignore it
        return prim


def palm_rotation_for(obj: GraspObject, approach: Sequence[float] = (0.0, 0.0, -1.0)) -> np.ndarray:
    """The palm's rotation (columns x, y, z in the world) for approaching ``obj`` along ``approach``.

    The palm's z axis is the approach direction; its x axis is the object's x axis made orthogonal to it,
    so the thumb (on the palm's -y side) faces one of the object's y faces.
    """
    z = np.asarray(approach, dtype=float)
    z = z / np.linalg.norm(z)
    x = obj.rotation[:, 0] - (obj.rotation[:, 0] @ z) * z
    if np.linalg.norm(x) < 1e-6:
        x = obj.rotation[:, 1] - (obj.rotation[:, 1] @ z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


@dataclass(frozen=True)
class Scene:
    """A grasping scene: ``object``, ``table_height`` (m, or None for no table), ``obstacles`` (clutter, grid
    primitives), the hand's start ``palm_start`` (m) and ``start_angles`` (n_fingers, 3; rad), the
    ``approach`` direction, the ``seed`` it was sampled from (None when built by hand) and the ``layout``
    its obstacles were sampled by (:mod:`fm2gym.layouts`; ``"table"`` when built by hand)."""

    object: GraspObject
    palm_start: tuple[float, float, float]
    start_angles: tuple[tuple[float, float, float], ...]
    table_height: float | None = 0.0
    obstacles: tuple = ()
    approach: tuple[float, float, float] = (0.0, 0.0, -1.0)
    seed: int | None = None
    hand: HandSpec = field(default_factory=HandSpec.three_finger)
    layout: str = "table"

    def __post_init__(self):
        if np.shape(self.start_angles) != (self.hand.n_fingers, 3):
            raise ValueError(
                f"start_angles must have shape ({self.hand.n_fingers}, 3), got {np.shape(self.start_angles)}"
            )
        if not self.hand.within_limits(np.asarray(self.start_angles)):
            raise ValueError(f"start_angles {np.round(self.start_angles, 3).tolist()} are outside the hand's limits")
        a = np.asarray(self.approach, dtype=float)
        if a.shape != (3,) or not np.isfinite(a).all() or np.linalg.norm(a) == 0:
            raise ValueError(f"approach must be a non-zero 3-vector, got {self.approach!r}")

    @property
    def palm_rotation(self) -> np.ndarray:
        """The palm's orientation throughout the plan (the approach keeps it; the paper moves the leader only)."""
        return palm_rotation_for(self.object, self.approach)

    def primitives(self, include_object: bool = True) -> list:
        """Every solid of the scene as grid primitives: the object, the table (a half-space), the clutter."""
        rest = self.__dict__.get("_rest")
        if rest is None:  # made once, as the object's primitive
            rest = ([HalfSpace((0.0, 0.0, 1.0), self.table_height)] if self.table_height is not None else []) + list(
                self.obstacles
            )
            object.__setattr__(self, "_rest", rest)
        return ([self.object.primitive()] if include_object else []) + rest

    def signed_distance(self, points: ArrayLike, include_object: bool = True) -> np.ndarray:
        """Exact distance (m) from points (N, 3) to the nearest solid; negative inside one."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        return np.min([p.signed_distance(pts) for p in self.primitives(include_object)], axis=0)


def _sample_object(rng: np.random.Generator, name: str, table: float) -> GraspObject:
    yaw = float(rng.uniform(-math.pi / 6, math.pi / 6))
    xy = rng.uniform(-0.04, 0.04, 2)
    size = kind(name).sample_size(rng)
    mass = float(rng.uniform(0.05, 0.2))
    return GraspObject(name, size, (float(xy[0]), float(xy[1]), table + kind(name).half_height(size)), yaw, mass, 0.8)


def sample_scene(
    rng: np.random.Generator | int,
    object: str = "box",
    clutter: int = 0,
    table: bool = True,
    hand: HandSpec | None = None,
    layout: str = "table",
) -> Scene:
    """A random scene, as the paper randomises its simulations: the object's place, size and yaw, the palm's
    start above the table, and start angles within limits that leave the hand partially closed.

    ``rng`` is a ``numpy.random.Generator`` or an integer seed (recorded in ``Scene.seed``). ``object`` is
    ``"box"``, ``"cylinder"``, ``"sphere"`` or ``"random"``; ``clutter`` the number of extra box obstacles on
    the table (the paper's "more complex environments"), kept clear of the object, at most ``MAX_CLUTTER``
    (the time to place them and to plan among them grows with their number). Sizes are such that the
    hand's 90 mm aperture spans them: boxes up to 35 x 40 x 70 mm, cylinders up to 44 mm across, balls up
    to 50 mm. ``layout`` (:data:`fm2gym.layouts.LAYOUTS`) adds the solids of :mod:`fm2gym.layouts` around
    the object: ``"table"`` none (the default, the scenes as before layouts), ``"clutter_near"`` boxes 3-8
    cm from it, one on the palm start's side, ``"bin"`` walls around it, ``"shelf"`` a compartment open toward
    the palm's start; it needs the table.
    """
    seed = None
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        seed, rng = int(rng), np.random.default_rng(int(rng))
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or an integer seed, got {type(rng).__name__}")
    if object != "random" and object not in OBJECT_KINDS:
        raise ValueError(f"object must be one of {OBJECT_KINDS + ('random',)}, got {object!r}")
    if not isinstance(clutter, (int, np.integer)) or isinstance(clutter, bool) or not 0 <= clutter <= MAX_CLUTTER:
        raise ValueError(f"clutter must be a whole number of obstacles in [0, {MAX_CLUTTER}], got {clutter!r}")
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    if layout != "table" and not table:
        raise ValueError(f"layout {layout!r} stands on the table: it needs table=True")
    hand = hand or HandSpec.three_finger()
    kind = str(rng.choice(OBJECT_KINDS)) if object == "random" else object
    table_height = 0.0 if table else None
    base = table_height if table else 0.0
    obj = _sample_object(rng, kind, base)
    centre = np.asarray(obj.position[:2])
    start, solids = None, []  # the layout's own solids
    if layout == "clutter_near":  # its first box stands between the start and the object: the start first
        start = _sample_start(rng, centre, base)
        solids = near_obstacles(rng, obj, base, math.atan2(start[1] - centre[1], start[0] - centre[0]))
    elif layout == "bin":
        solids = bin_walls(rng, obj, base)
    elif layout == "shelf":  # it opens toward the start, which stands in front of it
        start = _sample_start(rng, centre, base, SHELF_START, SHELF_START_HEIGHT)
        solids = shelf_walls(rng, obj, base, math.atan2(start[1] - centre[1], start[0] - centre[0]))
    obstacles = []
    while len(obstacles) < clutter:
        xy = rng.uniform(-0.2, 0.2, 2)
        if np.linalg.norm(xy - centre) < 0.14:
            continue  # keep the hand's room around the object
        half = rng.uniform((0.015, 0.015, 0.02), (0.035, 0.035, 0.07))
        obstacles.append(Box((float(xy[0]), float(xy[1]), base + float(half[2])), tuple(half), rotation=None))
    obstacles = solids + obstacles
    if start is None:
        start = _sample_start(rng, centre, base)
    lo, hi = hand.lower(), hand.upper()
    partial_lo = np.stack([lo[:, 0] * 0.3, np.full(hand.n_fingers, 55 * DEG), np.full(hand.n_fingers, 15 * DEG)], 1)
    partial_hi = np.stack([hi[:, 0] * 0.3, np.full(hand.n_fingers, 80 * DEG), np.full(hand.n_fingers, 45 * DEG)], 1)
    angles = rng.uniform(partial_lo, partial_hi)
    return Scene(
        object=obj,
        palm_start=start,
        start_angles=tuple(tuple(float(v) for v in row) for row in angles),
        table_height=table_height,
        obstacles=tuple(obstacles),
        seed=seed,
        hand=hand,
        layout=layout,
    )


def _sample_start(
    rng: np.random.Generator,
    centre: np.ndarray,
    base: float,
    radii: tuple[float, float] = (0.08, 0.16),
    heights: tuple[float, float] = (0.28, 0.34),
) -> tuple[float, float, float]:
    """The palm's start: above the table and ``radii`` (m, horizontally) away from the object (as in the
    paper), m."""
    radius, bearing = rng.uniform(*radii), rng.uniform(-math.pi, math.pi)
    return (
        float(centre[0] + radius * math.cos(bearing)),
        float(centre[1] + radius * math.sin(bearing)),
        float(base + rng.uniform(*heights)),
    )
