"""Scene layouts: the solids around the object besides the table, the paper's "more complex environments".

A layout turns a seeded generator, the object and the table's height into box obstacles (grid primitives,
metres, world frame), which the planner's occupancy grids and the PyBullet world both build from. Each is
seeded by the scene's generator and documents its ranges:

- ``"table"``: none of its own (the scene's ``clutter``, kept at least 14 cm from the object, is all).
- ``"clutter_near"``: :data:`NEAR_OBSTACLES` boxes whose nearest face lies 3-8 cm (horizontally) from the
  object's bounding cylinder, the first on the palm start's side of the object (within 20 deg of the
  bearing to the start), the others at bearings at least 60 deg from every earlier one; each 2-5 cm
  across and 4-12 cm tall, among the fingers' way down to the object.
- ``"bin"``: four walls around the object, open above: 8 mm thick, their inner faces 4-7 cm from the
  object's bounding cylinder, the rim 3-7 cm above the table, square to the world axes.

The palm's start (as on the table) comes first for ``clutter_near``, whose first box stands between it and
the object; the ``"table"`` layout draws in the order it always has, so its scenes are the same as before
layouts existed.
"""

from __future__ import annotations

import math

import numpy as np

from fm2gym.grid import Box

__all__ = ["LAYOUTS", "NEAR_OBSTACLES", "bin_walls", "bounding_radius", "near_obstacles"]

#: The layouts :func:`fm2gym.scene.sample_scene` builds.
LAYOUTS = ("table", "clutter_near", "bin")
#: The boxes of ``"clutter_near"``.
NEAR_OBSTACLES = 3
#: The gap (m) from the object's bounding cylinder to a near obstacle's nearest face, and to a bin's walls.
NEAR_GAP, BIN_GAP = (0.03, 0.08), (0.04, 0.07)
BIN_WALL, BIN_RIM = 0.008, (0.03, 0.07)


def bounding_radius(obj) -> float:
    """The radius (m) of the object's vertical bounding cylinder, about its centre."""
    size = obj.size
    return float(math.hypot(size[0], size[1])) if obj.kind == "box" else float(size[0])


def _box_at(obj, bearing: float, gap: float, half: np.ndarray, base: float) -> Box:
    """An axis-aligned box standing on the table along ``bearing`` (rad) from the object, its nearest point
    ``gap`` (m, horizontally) from the object's bounding cylinder."""
    centre = np.asarray(obj.position[:2], dtype=float)
    direction = np.array([math.cos(bearing), math.sin(bearing)])
    target = bounding_radius(obj) + gap

    def distance(d: float) -> float:  # from the object's axis to the box centred d along the bearing
        return float(np.linalg.norm(np.maximum(np.abs(d * direction) - half[:2], 0.0)))

    lo, hi = target, target + float(np.hypot(*half[:2]))  # distance() is below target at lo, above it at hi
    for _ in range(60):  # bisection to well under a micrometre; distance() grows with d
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if distance(mid) < target else (lo, mid)
    xy = centre + hi * direction
    return Box((float(xy[0]), float(xy[1]), base + float(half[2])), tuple(float(h) for h in half))


def near_obstacles(rng: np.random.Generator, obj, base: float, start_bearing: float) -> list[Box]:
    """``"clutter_near"``'s boxes around ``obj`` on a table at height ``base`` (m), the first toward the palm's
    start (``start_bearing``, rad, from the object's centre)."""
    boxes, bearings = [], []
    while len(boxes) < NEAR_OBSTACLES:
        if not boxes:
            bearing = start_bearing + rng.uniform(-math.radians(20), math.radians(20))
        else:
            bearing = rng.uniform(-math.pi, math.pi)
            if any(abs((bearing - b + math.pi) % (2 * math.pi) - math.pi) < math.radians(60) for b in bearings):
                continue
        half = rng.uniform((0.01, 0.01, 0.02), (0.025, 0.025, 0.06))
        boxes.append(_box_at(obj, bearing, rng.uniform(*NEAR_GAP), half, base))
        bearings.append(bearing)
    return boxes


def bin_walls(rng: np.random.Generator, obj, base: float) -> list[Box]:
    """``"bin"``'s four walls around ``obj`` on a table at height ``base`` (m)."""
    cx, cy = obj.position[:2]
    inner = bounding_radius(obj) + rng.uniform(*BIN_GAP)  # the inner faces' distance from the centre
    rim = rng.uniform(*BIN_RIM)
    t, h = BIN_WALL / 2, rim / 2
    outer = inner + BIN_WALL
    z = base + h
    return [
        Box((cx + inner + t, cy, z), (t, outer, h)),
        Box((cx - inner - t, cy, z), (t, outer, h)),
        Box((cx, cy + inner + t, z), (inner, t, h)),
        Box((cx, cy - inner - t, z), (inner, t, h)),
    ]
