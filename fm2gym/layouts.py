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
- ``"shelf"``: a compartment around the object, open toward the palm's start (the front: its bearing from
  the object's centre): a back, two sides and a top, 8 mm thick, square to the front. The sides' inner faces
  lie 9-12 cm from the object's bounding cylinder, the back's 8-11 cm behind it, the front edge 2-5 cm in
  front of it, the top's underside 24-30 cm above the table (the open hand, 13 cm across and 10 cm long,
  fits under it above the object; the open hand is kept 8 cm from solids by the planner's configuration
  space, hence the room). The palm starts in front, 26-34 cm from the object (horizontally) and 16-22 cm
  above the table, under the top: it comes in from the front, and it cannot come down from above. The start
  lies beyond the laws' saturation (15 cm) from the shelf, where the grey level at the leader is 1, so that
  the laws open the hand before the shelf closes it (from 18-26 cm, 2 and 7 of 30 cylinder and ball scenes
  had a pre-shape curled past a contact, and no grasp; docs/planner-notes.md, "The shelf, and approach axes
  other than vertical").

The palm's start comes first for ``clutter_near``, whose first box stands between it and the object, and
for ``shelf``, which opens toward it; the ``"table"`` layout draws in the order it always has, so its scenes
are the same as before layouts existed.
"""

from __future__ import annotations

import math

import numpy as np

from fm2gym.grid import Box

__all__ = [
    "APPROACH_TILTS",
    "EPISODE_SCALE",
    "LAYOUTS",
    "NEAR_OBSTACLES",
    "bin_walls",
    "bounding_radius",
    "near_obstacles",
    "opening_bearing",
    "shelf_walls",
]

#: The layouts :func:`fm2gym.scene.sample_scene` builds.
LAYOUTS = ("table", "clutter_near", "bin", "shelf")
#: The boxes of ``"clutter_near"``.
NEAR_OBSTACLES = 3
#: The gap (m) from the object's bounding cylinder to a near obstacle's nearest face, and to a bin's walls.
NEAR_GAP, BIN_GAP = (0.03, 0.08), (0.04, 0.07)
BIN_WALL, BIN_RIM = 0.008, (0.03, 0.07)
#: The shelf's gaps (m) from the object's bounding cylinder to its sides' and its back's inner faces and to its
#: front edge, its top's underside above the table (m), and the palm start's distance from the object
#: (horizontally) and height above the table (m).
SHELF_SIDE, SHELF_BACK, SHELF_FRONT = (0.09, 0.12), (0.08, 0.11), (0.02, 0.05)
SHELF_TOP, SHELF_START, SHELF_START_HEIGHT = (0.24, 0.30), (0.26, 0.34), (0.16, 0.22)
#: How much longer than on the table an episode must be allowed to run on each layout (the ids' step limits,
#: ``gym.make(..., max_episode_steps=...)``): the shelf's approach runs 146 plan steps (median; 98 on the table),
#: its closing stage starting where the grey level first falls, 15 cm out from the shelf's mouth.
EPISODE_SCALE = {"table": 1.0, "clutter_near": 1.0, "bin": 1.0, "shelf": 1.6}
#: The approach axes' tilts (rad, from the scene's approach toward the palm start's side) the planner tries on
#: each layout, in order, where ``PlannerConfig.approach_tilts`` is None: the vertical approach alone (the
#: paper's) but in the shelf, whose top leaves the vertical approach no room above some objects
#: (docs/planner-notes.md, "The shelf, and approach axes other than vertical").
APPROACH_TILTS = {
    "table": (0.0,),
    "clutter_near": (0.0,),
    "bin": (0.0,),
    "shelf": (0.0, math.radians(15), math.radians(30)),
}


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


def shelf_walls(rng: np.random.Generator, obj, base: float, front_bearing: float) -> list[Box]:
    """``"shelf"``'s back, sides and top around ``obj`` on a table at height ``base`` (m), open toward
    ``front_bearing`` (rad, from the object's centre)."""
    radius = bounding_radius(obj)
    side, back = radius + rng.uniform(*SHELF_SIDE), radius + rng.uniform(*SHELF_BACK)  # inner faces from the centre
    front = radius + rng.uniform(*SHELF_FRONT)
    top = rng.uniform(*SHELF_TOP)
    t = BIN_WALL / 2
    u = np.array([math.cos(front_bearing), math.sin(front_bearing), 0.0])  # toward the front
    v = np.array([-u[1], u[0], 0.0])
    rot = tuple(tuple(float(x) for x in row) for row in np.stack([u, v, (0.0, 0.0, 1.0)], axis=1))  # hashable
    centre = np.array([obj.position[0], obj.position[1], base])
    depth = (front + back + 2 * t) / 2  # the sides' and the top's half length, front edge to the back's rear
    mid = (front - back - 2 * t) / 2  # their centre, along u from the object's
    height = (top + 2 * t) / 2  # the back's and the sides' half height, up to the top's upper face

    def box(along: float, across: float, up: float, half) -> Box:
        c = centre + along * u + across * v + up * np.array([0.0, 0.0, 1.0])
        return Box(tuple(float(x) for x in c), tuple(float(h) for h in half), rotation=rot)

    return [
        box(-back - t, 0.0, height, (t, side + 2 * t, height)),
        box(mid, side + t, height, (depth, t, height)),
        box(mid, -side - t, height, (depth, t, height)),
        box(mid, 0.0, top + t, (depth, side + 2 * t, t)),
    ]


def opening_bearing(scene) -> float | None:
    """The bearing (rad, world) toward which ``scene``'s layout opens sideways (the shelf's front, toward the
    palm's start), or None where it is open above (every other layout)."""
    if scene is None or scene.layout != "shelf":
        return None
    return math.atan2(scene.palm_start[1] - scene.object.position[1], scene.palm_start[0] - scene.object.position[0])
