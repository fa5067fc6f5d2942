"""The paper's two-phase FM2 grasp planner, kinematic: scene -> :class:`Plan`.

1. Contacts and pre-grasp: a contact triangle with its barycentre at the object's centre
   (:mod:`fm2gym.contacts`), and a palm stand-off from the fingers' workspace analysis
   (:func:`fm2gym.workspace.standoff_range`) at which every contact is reachable and the hand, closed on
   the contacts, touches nothing else.
2. Approach (section III-B): an FM2 path for the leader (the palm centre) on the scene grid, in the
   configuration space of the open hand (obstacles grown by the hand's half width and swept back along the
   approach by the fingers' length), to a point above the pre-grasp pose, then straight down the approach
   axis onto it. The formation laws of :mod:`fm2gym.formation` drive the fingers from the grey level of the
   laws' map at the leader (the scene's solids and the environment's walls): eqs. (4)-(5) open the hand
   while the grey level does not fall, the first negative gradient switches to eqs. (6)-(7), which close
   each finger until its fingertip's grey level passes its maximum, and the approach stops where the grey
   level at the leader reaches its value at the pre-grasp pose (the stand-off of the workspace analysis).
3. Grasp (section III-C): the palm fixed, each fingertip a leader: the cells outside its finger's workspace
   become walls, both FM2 waves are recomputed around it, and its path runs to its contact point; the paths
   are timed to arrive together and followed by the fingers' inverse kinematics until the grey level of each
   contact's map at its fingertip says the contact is reached.

The palm's orientation is fixed throughout (the paper moves the leader only): the palm faces the approach
direction, its x axis along the object's.

:func:`plan_pregrasp` makes stages 1 and 2 (a :class:`Pregrasp`), which is what an environment needs at
reset; :func:`plan_grasp` goes on from there to the whole :class:`Plan`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fm2gym import fm2, formation
from fm2gym.contacts import Contacts, fingertips_apart, grasp_quality
from fm2gym.fields import grasp_waves
from fm2gym.grid import VoxelGrid
from fm2gym.hand import HandSpec
from fm2gym.metrics import arc_lengths, path_metrics
from fm2gym.objects import kind
from fm2gym.scene import Scene
from fm2gym.urdf import DISTAL_COLLISION_RADIUS
from fm2gym.workspace import standoff_range

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "PlannerConfig",
    "Plan",
    "Pregrasp",
    "GraspPlanningError",
    "NoSwitchError",
    "Approach",
    "plan_grasp",
    "plan_pregrasp",
    "hand_points",
    "PHASES",
]

PHASES = ("open", "close", "grasp")
#: The clearance (m) of the closed and the open hand from everything but the contacts that a contact set is
#: first asked for: a ranked family's set (three fingers), and a spread-search set (five fingers), which is
#: passed over for a later one while it is closer (the clearest is taken if none is clear by this much).
RANKED_CLEARANCE = 0.001
SPREAD_CLEARANCE = 0.002


class GraspPlanningError(ValueError):
    """No feasible precision grasp: no contact set is reachable from a collision-free palm stand-off."""


class NoSwitchError(GraspPlanningError):
    """The paper's switch never fired: the grey level at the leader did not fall before the stop."""


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings; lengths in metres, angles in radians.

    ``approach_spacing`` and ``grasp_spacing`` are the cell sizes of the approach grid and of the fingers'
    grids; ``saturation`` the distance beyond which the palm path's velocity map is 1. ``laws_saturation``
    is the same for the laws' map (:func:`fm2gym.formation.laws_map`, the grey level at the leader that
    drives eqs. 4-7), and ``tip_saturation`` for the fingertips' map (:func:`fm2gym.formation.tip_map`,
    whose grey level stops each finger's closing). ``k1`` and ``k2`` are the closing gains of eqs. (6)-(7)
    (rad per unit of grey level). ``palm_step`` and ``close_step`` are the palm's advance per plan step
    while the hand opens and while it closes, and ``dt`` the time of one step. ``grasp_saturation`` is the
    saturation of the fingertips' FM2 maps in the grasp phase, ``tip_step`` the longest fingertip's advance
    per grasp step (the others arrive with it) and ``contact_tol`` the fingertip gap to the object (m) at
    which the grey level says a contact is reached. ``standoff_step`` is the resolution of the stand-off
    scan (the thumb's feasible stand-offs can span under a millimetre) and ``margin`` the room around the
    scene. ``sleeve_length`` is the length of the approach sleeve above the palm's FM2 goal (0: none), a tube
    of walls around the approach axis, open at its far end, that the palm's FM2 path enters and follows so
    that it meets the final straight stretch to the pre-grasp pose at a small turn (see :func:`_sleeve`).
    ``feature_spacing`` and ``feature_extent`` are the cell size and half width (m) of the fingertips' grid
    of the environments' FM2 fields (:mod:`fm2gym.fields`), centred on the object.
    """

    approach_spacing: float = 0.015
    grasp_spacing: float = 0.004
    saturation: float = 0.06
    laws_saturation: float = 0.15
    tip_saturation: float = 0.04
    k1: float = 1.0
    k2: float = 1.0
    palm_step: float = 0.004
    close_step: float = 0.002
    dt: float = 0.02
    grasp_saturation: float = 0.02
    tip_step: float = 0.0008
    contact_tol: float = 0.0005
    standoff_step: float = 0.0005
    margin: float = 0.05
    sleeve_length: float = 0.06
    feature_spacing: float = 0.008
    feature_extent: float = 0.1

    def __post_init__(self):
        positive = (
            "approach_spacing",
            "grasp_spacing",
            "saturation",
            "laws_saturation",
            "tip_saturation",
            "palm_step",
            "close_step",
            "grasp_saturation",
            "tip_step",
            "contact_tol",
            "standoff_step",
            "feature_spacing",
            "feature_extent",
        )
        for name in positive + ("dt", "margin"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"PlannerConfig.{name} must be positive, got {v!r}")
        if not (np.isfinite(self.sleeve_length) and self.sleeve_length >= 0):
            raise ValueError(f"PlannerConfig.sleeve_length must be a length >= 0 (m), got {self.sleeve_length!r}")
        for name in ("k1", "k2"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"PlannerConfig.{name} must be a non-negative gain (rad per unit W), got {v!r}")


@dataclass
class Plan:
    """A kinematic grasp plan, one row per step of ``dt`` seconds, and the first stage it went on from.

    ``palm_positions`` (N, 3); ``angles`` (N, F, 3) in radians; ``phase`` (N,) of "open", "close" (the
    approach's two stages) and "grasp"; ``followers`` (N, F, 4, 3) every joint and fingertip in the world.
    What the laws read: ``leader_grey`` (N,) the grey level at the leader on the laws' map,
    ``leader_grey_gradient`` (N,; 1/m) its gradient along the leader's motion (0 where the palm stands
    still), ``tip_grey`` (N, F) each fingertip's on the fingertips' map (the approach: at the step's angles,
    the least over the final straight stretch's palm poses, where the fingertips will be) and on its
    contact's map (the grasp). ``first_stage`` is the :class:`Pregrasp` it was planned from (the scene, the
    settings, the contacts and the pre-grasp pose, the approach's grid, maps and waves), whose scene,
    ``config``, ``palm_rotation``, ``contacts``, ``normals`` (inward), ``tip_targets``, ``pregrasp`` and
    ``standoff`` the plan shows as its own. ``metrics`` holds the path and grasp measures and the planning
    time per stage (s).
    """

    first_stage: Pregrasp
    times: np.ndarray
    palm_positions: np.ndarray
    angles: np.ndarray
    phase: np.ndarray
    followers: np.ndarray
    palm_path: fm2.PlannedPath
    finger_paths: list[np.ndarray]
    leader_grey: np.ndarray | None = None
    leader_grey_gradient: np.ndarray | None = None
    tip_grey: np.ndarray | None = None
    metrics: dict[str, float | str | bool] = field(default_factory=dict)

    # The first stage's results, as the plan's own.
    scene = property(lambda self: self.first_stage.scene)
    config = property(lambda self: self.first_stage.config)
    palm_rotation = property(lambda self: self.first_stage.palm_rotation)
    contacts = property(lambda self: self.first_stage.contacts)
    normals = property(lambda self: self.first_stage.normals)
    tip_targets = property(lambda self: self.first_stage.tip_targets)
    pregrasp = property(lambda self: self.first_stage.pregrasp)
    standoff = property(lambda self: self.first_stage.standoff)

    @property
    def n_steps(self) -> int:
        return len(self.times)

    def phase_slice(self, name: str) -> slice:
        idx = np.nonzero(self.phase == name)[0]
        return slice(int(idx[0]), int(idx[-1]) + 1) if len(idx) else slice(0, 0)


def _points_per_link(spec: HandSpec, link_step: float = 0.005) -> int:
    """How many points :func:`hand_points` puts on each phalanx (the same on every one)."""
    return max(2, int(np.ceil(max(max(f.lengths) for f in spec.fingers) / link_step)) + 1)


def hand_points(
    spec: HandSpec,
    followers: np.ndarray,
    palm_position: ArrayLike,
    palm_rotation: ArrayLike,
    link_step: float = 0.005,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points on the hand's centre lines, for one plan step or a batch of them.

    ``followers`` is (..., F, 4, 3) and ``palm_position`` (..., 3). Points run along every phalanx every
    ``link_step`` (m) or less and over the palm's front and back faces. Returns ``points`` (..., M, 3), the
    link ``radius`` of each (M,) (0 on the palm, whose faces are its surface) and ``is_tip`` (M,).
    """
    fol = np.asarray(followers, dtype=float)
    n = _points_per_link(spec, link_step)
    s = np.linspace(0.0, 1.0, n)[:, None]
    a, b = fol[..., :-1, None, :], fol[..., 1:, None, :]  # (..., F, 3 links, 1, 3)
    links = (a + s * (b - a)).reshape(fol.shape[:-3] + (-1, 3))  # (..., F*3*n, 3)
    radii = np.repeat([f.radius for f in spec.fingers], 3 * n)
    is_tip = np.zeros(len(radii), bool)
    is_tip[3 * n - 1 :: 3 * n] = True
    hx, hy, hz = spec.palm_half_extents
    gx, gy = np.meshgrid(np.linspace(-hx, hx, 5), np.linspace(-hy, hy, 5), indexing="ij")
    faces = np.concatenate([np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1) for z in (0.0, -2 * hz)])
    palm = faces @ np.asarray(palm_rotation).T + np.asarray(palm_position, dtype=float)[..., None, :]
    points = np.concatenate([links, palm], axis=-2)
    return points, np.concatenate([radii, np.zeros(len(faces))]), np.concatenate([is_tip, np.zeros(len(faces), bool)])


def _closed_hand(spec, palms, rot, angles):
    """Points on the hand's centre lines (H, M, 3) for palms (H, 3) and angles (H, F, 3), with each point's
    link radius and fingertip flag (M,): :func:`hand_points` for several palm positions at once."""
    fol = spec.forward(angles, None, rot).points + palms[:, None, None, :]
    return hand_points(spec, fol, palms, rot)


def _final_clearance(spec, scene, hand) -> np.ndarray:
    """Smallest surface clearance (m) of the hand closed on its contacts, per palm position (H,): to the
    object, leaving out the fingertips (they touch it), and to the table and the obstacles, fingertips
    included. ``hand`` is :func:`_closed_hand`'s points, radii and fingertip flags."""
    pts, radii, _ = hand
    # The distal phalanx as the URDF's collision shape has it (fm2gym.urdf): thinner than the fingertip
    # (DISTAL_COLLISION_RADIUS of its radius) and ending a fingertip radius short of the tip, whose sphere
    # is the contact. For the object its points run from the distal joint to that end (the fingertip's
    # point among them moves there), so that the part nearest the contact is checked: points up to the tip,
    # less those inside the fingertip's sphere, left up to a point spacing of it unchecked, where the
    # physics touched (FiveFingerGrasp cylinders).
    radii = np.broadcast_to(radii, pts.shape[:2]).copy()
    n = _points_per_link(spec)
    s = np.linspace(0.0, 1.0, n)[:, None]
    near = pts.copy()
    for f, finger in enumerate(spec.fingers):
        distal = slice((3 * f + 2) * n, (3 * f + 3) * n)
        joint, tip = pts[:, distal.start], pts[:, distal.stop - 1]  # (H, 3)
        axis = tip - joint
        end = tip - finger.radius * axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        near[:, distal] = joint[:, None] + s[None] * (end - joint)[:, None]
        radii[:, distal] *= DISTAL_COLLISION_RADIUS
    to_object = scene.object.primitive().signed_distance(near.reshape(-1, 3)).reshape(pts.shape[:2]) - radii
    out = to_object.min(axis=1)
    if scene.primitives(include_object=False):
        to_rest = scene.signed_distance(pts.reshape(-1, 3), include_object=False).reshape(pts.shape[:2]) - radii
        out = np.minimum(out, to_rest.min(axis=1))
    return out


def _finger_gaps(spec, hand) -> np.ndarray:
    """The smallest surface gap (m) between links of two different fingers, per hand pose (H,), from
    :func:`_closed_hand`'s points and radii: below zero, two fingers pass through each other."""
    pts, radii, _ = hand
    per_finger = 3 * _points_per_link(spec)
    fingers = pts[:, : spec.n_fingers * per_finger].reshape(len(pts), spec.n_fingers, per_finger, 3)
    r = radii[: spec.n_fingers * per_finger].reshape(spec.n_fingers, per_finger)
    gaps = np.full(len(pts), np.inf)
    for i in range(spec.n_fingers):
        for j in range(i + 1, spec.n_fingers):
            d = np.linalg.norm(fingers[:, i, :, None] - fingers[:, j, None], axis=-1) - (r[i][:, None] + r[j][None])
            gaps = np.minimum(gaps, d.min(axis=(1, 2)))
    return gaps


def _hand_clearance(spec, scene, palms, rot, angles) -> np.ndarray:
    """Smallest surface clearance (m) of the hand at ``angles`` (H, F, 3) with its palm at ``palms`` (H, 3)."""
    pts, radii, _ = _closed_hand(spec, palms, rot, angles)
    return (scene.signed_distance(pts.reshape(-1, 3)).reshape(pts.shape[:2]) - radii).min(axis=1)


def _choose_grasp(scene: Scene, spec: HandSpec, rot: np.ndarray, cfg: PlannerConfig, timings: dict):
    """The first candidate contact set (best guess first) with force closure and a stand-off from which the
    contacts are reachable (the offline workspace analysis), the closed hand touches nothing else, and the
    open hand touches nothing; of the spread search's candidates (not ``ranked``), the first clear of
    everything by 2 mm, or else the clearest. Returns (contacts world, tip targets world, stand-off,
    final angles,
    epsilon)."""
    t0 = time.perf_counter()
    obj = scene.object
    centre = np.asarray(obj.position)
    approach = rot[:, 2]
    extent = float(np.abs(rot.T @ obj.rotation @ np.diag(_half_extents(obj))).sum(axis=1)[2])
    radii = np.array([f.radius for f in spec.fingers])
    reasons = []
    fallback = None  # the clearest feasible spread-search candidate not clear by 2 mm: (clearance, result)
    for cand in kind(obj.kind).contact_candidates(obj.size, rot.T @ obj.rotation, spec):
        targets_axes = cand.points - radii[:, None] * cand.normals  # fingertip centres, palm axes
        if not fingertips_apart(targets_axes, radii):
            reasons.append(f"{cand.label}: the fingertips would touch each other")
            continue
        # Clear by a millimetre first; a spread-search set (not ranked) is passed over under 2 mm.
        wanted = RANKED_CLEARANCE if cand.ranked else SPREAD_CLEARANCE
        rng_h = standoff_range(spec, targets_axes, step=cfg.standoff_step)
        if rng_h is None:
            reasons.append(f"{cand.label}: no stand-off reaches every contact")
            continue
        lo, hi = rng_h
        lo = max(lo, extent + 0.005)  # the palm stays clear of the object
        best, touching, open_touching, crossing = None, 0, 0, 0
        heights = np.linspace(lo, hi, 5) if hi >= lo else np.empty(0)
        # Each finger's inverse kinematics at every height at once (palm frame: the contact h further ahead).
        ik = [spec.reachable(i, targets_axes[i] + np.outer(heights, (0.0, 0.0, 1.0))) for i in range(spec.n_fingers)]
        targets_world = centre + targets_axes @ rot.T
        reach = np.all([ok for ok, _ in ik], axis=0) if len(heights) else np.zeros(0, bool)
        palms = centre - heights[reach, None] * approach  # the stand-offs every contact is reachable from
        closed = np.stack([a[reach] for _, a in ik], axis=1)  # (H, F, 3)
        # The closed hand's points once, for its clearance to the scene and between its fingers.
        hand = _closed_hand(spec, palms, rot, closed) if len(palms) else None
        finals = _final_clearance(spec, scene, hand) if len(palms) else []
        finger_gaps = _finger_gaps(spec, hand) if len(palms) else []
        clear = []  # (height, palm, angles, clearance) where the closed hand touches nothing else
        for h, palm, angles, clearance, gap in zip(heights[reach], palms, closed, finals, finger_gaps, strict=True):
            if gap < 0.0002:
                crossing += 1
                continue
            if clearance < 0.0002:
                touching += 1
                continue
            clear.append((h, palm, angles, float(clearance)))
        # The open hand at every such height at once: the approach opens it before it closes.
        open_clears = []
        if clear:
            palms = np.array([c[1] for c in clear])
            open_hand = np.repeat(spec.open_angles()[None], len(clear), axis=0)
            open_clears = _hand_clearance(spec, scene, palms, rot, open_hand)
        for (h, _, angles, clearance), open_clear in zip(clear, open_clears, strict=True):
            open_clear = float(open_clear)
            if open_clear < 0.0002:
                open_touching += 1
            else:
                # Clear by `wanted` first, then the farthest from the joint limits: a grip that can
                # still squeeze (a finger at its limit cannot press on).
                margin = float(np.min(np.minimum(angles - spec.lower(), spec.upper() - angles)))
                key = (min(clearance, open_clear) >= wanted, margin, min(clearance, open_clear))
                if best is None or key > best[0]:
                    best = (key, h, angles, targets_world)
        if best is None:
            if touching:
                why = "the closed hand would touch the object or the table"
            elif open_touching:
                why = "the open hand would touch"
            elif crossing:
                why = "two fingers would touch each other"
            else:
                why = "no stand-off clear of the object"
            reasons.append(f"{cand.label}: {why}")
            continue
        eps = grasp_quality(cand.points, cand.normals, friction=obj.friction)
        if eps <= 1e-3:
            reasons.append(f"{cand.label}: no force closure")
            continue
        key, h, angles, targets_world = best
        contacts = Contacts(centre + cand.points @ rot.T, cand.normals @ rot.T, cand.label)
        chosen = (contacts, targets_world, h, angles, eps)
        if key[0] or cand.ranked:  # clear by a millimetre, or its family's preference: taken
            timings["contacts"] = time.perf_counter() - t0
            return chosen
        # Feasible but closer: kept while a later candidate may be clear by 2 mm.
        if fallback is None or key[2] > fallback[0]:
            fallback = (key[2], chosen)
        reasons.append(f"{cand.label}: the hand comes within {wanted * 1000:.0f} mm of the object or the table")
    if fallback is not None:
        timings["contacts"] = time.perf_counter() - t0
        return fallback[1]
    if not reasons:
        raise GraspPlanningError(
            f"no feasible precision grasp: no contact set of a {obj.kind} of size {obj.size} within the reach "
            f"of the {spec.n_fingers} fingers of {spec.name}"
        )
    raise GraspPlanningError("no feasible precision grasp: " + "; ".join(reasons))


def _half_extents(obj) -> np.ndarray:
    return kind(obj.kind).half_extents(obj.size)


def _hand_extent(spec: HandSpec) -> tuple[float, float]:
    """The open hand's half width across the approach and its length along it (m)."""
    fol = spec.forward(spec.open_angles()).points
    radius = max(f.radius for f in spec.fingers)
    lateral = max(np.linalg.norm(fol[..., :2], axis=-1).max() + radius, np.hypot(*spec.palm_half_extents[:2]))
    length = fol[..., 2].max() + radius
    return float(lateral), float(length)


def _approach_grid(scene, spec, rot, pre, cfg):
    """The scene grid and the occupancy of the palm's configuration space (open hand, fixed orientation)."""
    lateral, length = _hand_extent(spec)
    pts = np.array([scene.palm_start, pre, scene.object.position])
    lower = pts.min(axis=0) - lateral - cfg.margin
    upper = pts.max(axis=0) + lateral + cfg.margin
    # The grid's box is the environment whose walls the laws' map sees (fm2gym.formation): walls nearer the
    # object than the laws' saturation would make the grey level at the leader fall before the object does.
    room = cfg.laws_saturation + lateral
    lower = np.minimum(lower, np.asarray(scene.object.position) - room)
    upper = np.maximum(upper, np.asarray(scene.object.position) + room)
    if scene.table_height is not None:
        lower[2] = scene.table_height - 2 * cfg.approach_spacing
    # The pre-grasp pose on a cell centre, so that an approach axis along a grid axis runs through a column of
    # cell centres: the sleeve's free tube is then centred on it, and the palm's FM2 path arrives along it (off
    # the centres, the path ran down a column beside the axis and met the final stretch at up to 14 deg).
    lower = pre - np.ceil((pre - lower) / cfg.approach_spacing) * cfg.approach_spacing
    grid = VoxelGrid.from_bounds(lower, upper, cfg.approach_spacing)
    centres = grid.cell_centres().reshape(-1, 3)
    sdf = scene.signed_distance(centres).reshape(grid.shape)
    grown = sdf <= lateral + cfg.approach_spacing  # a cell's worth of margin: paths run between cell centres
    # Sweep the grown solids back along the approach by the fingers' length: a palm there would put its
    # fingers into them.
    cspace = grown.copy()
    shift = -rot[:, 2] / np.asarray(grid.spacing)
    n = int(np.ceil(length / cfg.approach_spacing))
    for k in range(1, n + 1):
        off = np.rint(k * shift).astype(int)
        src = tuple(slice(max(0, -o), s - max(0, o)) for o, s in zip(off, grid.shape, strict=True))
        dst = tuple(slice(max(0, o), s - max(0, -o)) for o, s in zip(off, grid.shape, strict=True))
        cspace[dst] |= grown[src]
    return grid, sdf, cspace


@dataclass(eq=False)
class Approach:
    """The approach phase as the formation laws made it, one row per plan step: ``palm_positions`` (N, 3),
    ``angles`` (N, F, 3; rad), ``phase`` (N,) "open" or "close", ``leader_grey`` (N,) and
    ``leader_grey_gradient`` (N,; 1/m) the laws' map at the leader and its gradient along the motion,
    ``tip_grey`` (N, F) the fingertips' map at each fingertip, at the row's angles and the least over the
    final straight stretch's palm poses (where the fingertips will be). ``switch_step`` is the first "close" row (the
    paper's rule: the first negative gradient) and ``stop_step`` the last row (the grey level at the leader
    reached ``stop_grey``, the stop the workspace analysis gives). ``palm_path`` is the leader's FM2 path."""

    palm_positions: np.ndarray
    angles: np.ndarray
    phase: np.ndarray
    leader_grey: np.ndarray
    leader_grey_gradient: np.ndarray
    tip_grey: np.ndarray
    switch_step: int
    stop_step: int
    stop_grey: float
    palm_path: fm2.PlannedPath


@dataclass(eq=False)
class Pregrasp:
    """The plan's first stage and the approach phase: what an environment needs at reset.

    ``palm_rotation`` (3, 3) the palm's fixed orientation; ``contacts`` and ``normals`` (F, 3, world; normals
    inward), ``tip_targets`` (F, 3) the fingertip centres at contact, ``pregrasp`` the palm's pre-grasp
    position, ``standoff`` (m) its distance behind the object's centre and ``preshape`` (F, 3; rad) the angles
    the approach's laws end at. ``grid`` is the scene grid of the approach with ``distance`` (m) to the scene's
    solids and ``cspace`` the open hand's configuration-space obstacles; ``waves`` the FM2 waves on it toward
    ``pre_approach``, the palm's FM2 goal above the pre-grasp pose; ``approach`` the laws' rows
    (:class:`Approach`), made with the approach ``sleeve``'s walls added to ``cspace`` (None where the route
    goes without: the palm starts in them or they wall it off). ``config`` is the planner's settings and
    ``timings`` the seconds per stage. ``grasp_waves`` holds the grasp phase's fingertip waves
    (:func:`fm2gym.fields.grasp_waves`, made on first use: by the environment's features or by
    :func:`plan_grasp`).
    """

    scene: Scene
    config: PlannerConfig
    palm_rotation: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    tip_targets: np.ndarray
    standoff: float
    pregrasp: np.ndarray
    preshape: np.ndarray
    grid: VoxelGrid
    distance: np.ndarray
    cspace: np.ndarray
    pre_approach: np.ndarray
    waves: fm2.Waves
    approach: Approach
    timings: dict[str, float] = field(default_factory=dict)
    sleeve: np.ndarray | None = None
    grasp_waves: list | None = None


def plan_pregrasp(scene: Scene, config: PlannerConfig | None = None) -> Pregrasp:
    """The contacts, the pre-grasp pose, the approach's FM2 waves and the approach phase of ``scene`` (the
    palm's FM2 path with the formation laws of eqs. 4-7): :func:`plan_grasp` goes on from there.

    Raises :class:`fm2gym.fm2.NoPathError` when the palm cannot reach the object (its start inside an
    obstacle, or the object enclosed), :class:`NoSwitchError` when the grey level at the leader never falls
    before the stop, and :class:`GraspPlanningError` when no contact set is feasible or the laws bring the
    hand into a solid.
    """
    cfg = config or PlannerConfig()
    spec = scene.hand
    timings: dict[str, float] = {}
    # The palm faces the approach with its x axis along the object's, or turned a quarter, whichever grasps.
    base = scene.palm_rotation
    errors = []
    for rot in (base, base @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])):
        try:
            contacts, tip_targets, standoff, _, _ = _choose_grasp(scene, spec, rot, cfg, timings)
            break
        except GraspPlanningError as err:
            errors.append(str(err))
    else:
        raise GraspPlanningError(" | ".join(errors))
    axis = rot[:, 2]
    centre = np.asarray(scene.object.position)
    pregrasp = centre - standoff * axis

    t0 = time.perf_counter()
    grid, sdf, cspace = _approach_grid(scene, spec, rot, pregrasp, cfg)
    start = np.asarray(scene.palm_start, dtype=float)
    if scene.signed_distance(start[None])[0] <= 0:
        raise fm2.NoPathError(f"start {fm2.fmt_point(start)} of the palm lies inside an obstacle")
    # The FM2 goal: the first free configuration back along the approach axis from the pre-grasp pose.
    pre_approach = None
    for d in np.arange(0.0, 0.6, cfg.approach_spacing / 2):
        p = pregrasp - d * axis
        if not grid.contains(p):
            break
        cell = tuple(grid.nearest_index(p))
        if not cspace[cell]:
            pre_approach = p - 2 * cfg.approach_spacing * axis
            break
    if pre_approach is None or not grid.contains(pre_approach) or cspace[tuple(grid.nearest_index(pre_approach))]:
        raise fm2.NoPathError(f"goal: no collision-free pre-approach pose above the object at {fm2.fmt_point(centre)}")
    timings["approach_grid"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    # The goal lies in the sleeve's free tube by construction; a palm that starts in its walls, or that the
    # walls cut off, goes without the sleeve.
    sleeve = _sleeve(grid, pre_approach, axis, cfg) if cfg.sleeve_length > 0 else None
    if sleeve is not None and sleeve[tuple(grid.nearest_index(start))]:
        sleeve = None
    if sleeve is not None:
        try:
            palm_waves = fm2.waves(cspace | sleeve, pre_approach, grid.spacing, grid.origin, saturation=cfg.saturation)
            palm_waves.check_start(start)
        except fm2.NoPathError:
            sleeve = None
    if sleeve is None:
        palm_waves = fm2.waves(cspace, pre_approach, grid.spacing, grid.origin, saturation=cfg.saturation)
        palm_waves.check_start(start)
    timings["approach_waves"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    palm_path = palm_waves.path(start)
    timings["approach_descent"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    approach = _approach_laws(scene, spec, rot, grid, palm_path, pregrasp, cfg)
    timings["approach_laws"] = time.perf_counter() - t0
    return Pregrasp(
        scene=scene,
        config=cfg,
        palm_rotation=rot,
        contacts=contacts.points,
        normals=contacts.normals,
        tip_targets=tip_targets,
        standoff=float(standoff),
        pregrasp=pregrasp,
        preshape=approach.angles[-1].copy(),
        grid=grid,
        distance=sdf,
        cspace=cspace,
        pre_approach=pre_approach,
        waves=palm_waves,
        approach=approach,
        timings=timings,
        sleeve=sleeve,
    )


def _sleeve(grid: VoxelGrid, goal: np.ndarray, axis: np.ndarray, cfg: PlannerConfig) -> np.ndarray:
    """The approach sleeve's walls (boolean, on ``grid``): the cells whose centres lie more than half a cell
    and at most three cells from the approach ``axis``, from three cells short of the FM2 ``goal`` to
    ``sleeve_length`` back from it (cells exactly on those bounds fall either side by rounding, so the walls
    are two to three cells thick): around a free tube one cell wide, the column of cell centres on the axis,
    which :func:`_approach_grid` puts through the pre-grasp pose. The palm's
    FM2 path can reach the goal only through the tube's open end, so it arrives along the axis, which the
    final straight stretch to the pre-grasp pose follows. Without the sleeve the two met at 34 deg (median;
    at most 42) in 24 plans (seeds 20000-20007 per object), as FM2 heads for its goal in a straight line from
    wherever the palm starts; with it, at 0 deg in 150 of 150 plans (seeds 30000-30049). A tube five cells
    across (the axis's column and its four neighbours) let the path run down beside the axis and jump onto
    it at the goal, a turn of up to 15 deg (18 of the 150 over 10 deg)."""
    h = float(grid.spacing[0])
    rel = grid.cell_centres() - goal
    along = -(rel @ axis)  # how far back from the goal, along the approach
    radial = np.linalg.norm(rel + along[..., None] * axis, axis=-1)
    return (along >= -3 * h) & (along <= cfg.sleeve_length) & (radial > 0.5 * h) & (radial <= 3 * h)


def _approach_laws(scene, spec, rot, grid, palm_path, pregrasp, cfg) -> Approach:
    """The leader along its route (the FM2 path, then the approach axis to the pre-grasp pose) with the
    formation laws: eqs. (4)-(5) while the grey level at the leader does not fall, eqs. (6)-(7) from the
    first step at which it falls, each finger until its fingertip's grey level passes its maximum, and the
    stop where the grey level at the leader reaches its value at the pre-grasp pose (the workspace
    analysis's stand-off)."""
    route = np.vstack([palm_path.points, pregrasp[None]])
    arc = arc_lengths(route)
    w_leader = formation.laws_map(scene, grid.lower, grid.upper, cfg.laws_saturation)
    radii = np.array([f.radius for f in spec.fingers])
    stop_grey = float(w_leader(pregrasp))

    # The fingertips' grey level is read where the fingertips will be at the stop, with the palm at the
    # pre-grasp pose: closing climbs toward each fingertip's local maximum there, so the pre-shape the palm
    # carries down is safe where the approach ends (see fm2gym.formation).
    # Along the final straight stretch too (palm poses 5 mm apart or a little more), where the fingertips pass
    # the object's widest part.
    seg = pregrasp - palm_path.points[-1]
    stretch = pregrasp - np.outer(np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(seg) / 0.005) + 1)), seg)
    final_grey = formation.tip_map(scene, stretch[None, :, None, :], rot, radii, cfg.tip_saturation)

    # Read in batches, row for row what a step-by-step reading gives (the same arithmetic per point): the
    # leader's route and grey level do not depend on the fingers, so each stage's are read at once; while
    # closing, the rows up to the next fingertip that passes its maximum are read at once.
    def tip_grey(qs):  # each fingertip's least grey level over the stretch's palm poses, for angles (K, F, 3)
        tips = spec.fingertips(qs, np.zeros(3), rot)[:, None] + stretch[None, :, None, :]  # (K, S, F, 3)
        return final_grey(tips).min(axis=1)  # each angle set's (S, F) fingertips, one query each

    end = float(arc[-1])
    if not np.isfinite(end):
        raise GraspPlanningError(f"the leader's route is not finite (length {end}): no approach to follow")

    def leader(s, step):  # from arc length s to the route's end, `step` (m) at a time: the steps, points, W
        ds, s_rows = [], []
        while s < end:
            ds.append(min(step, end - s))
            s += ds[-1]
            s_rows.append(s)
        ds, s_rows = np.array(ds), np.array(s_rows)
        pts = np.stack([np.interp(s_rows, arc, route[:, k]) for k in range(3)], axis=-1).reshape(-1, 3)
        return ds, s_rows, pts, w_leader(pts)

    q = np.asarray(scene.start_angles, dtype=float)
    w0 = float(w_leader(route[0]))
    rows_p, rows_q, rows_stage, rows_w, rows_grad = [route[0]], [q], ["open"], [w0], [0.0]
    switch_step = None
    # Opening, eqs. (4)-(5), until the first negative gradient of W along the motion (the switch).
    ds, s_open, p_open, w_open = leader(0.0, cfg.palm_step)
    if len(s_open):
        grads = np.diff(np.concatenate([[w0], w_open])) / ds
        falls = np.nonzero(grads < -1e-9)[0]
        n_open = int(falls[0]) if len(falls) else len(s_open)
        for k in range(n_open):
            q = formation.opening_step(spec, q, float(w_open[k]))
            rows_p.append(p_open[k])
            rows_q.append(q)
            rows_stage.append("open")
            rows_w.append(float(w_open[k]))
            rows_grad.append(float(grads[k]))
        tips_rows = list(tip_grey(np.array(rows_q)))
        if len(falls):
            switch_step = n_open + 1
            # Closing, eqs. (6)-(7): the switch's step (at the opening's step length), then close_step steps
            # until W at the leader reaches the stop.
            k = n_open
            ds_c, _, p_close, w_close = leader(float(s_open[k]), cfg.close_step)
            p_c = np.vstack([p_open[k : k + 1], p_close])
            w_c = np.concatenate([[w_open[k]], w_close])
            g_c = np.concatenate([[grads[k]], np.diff(w_c) / ds_c])
            stops = np.nonzero(w_c <= stop_grey + 1e-12)[0]
            n_close = int(stops[0]) + 1 if len(stops) else len(w_c)
            dws = np.diff(np.concatenate([[rows_w[-1]], w_c[:n_close]]))
            active = np.ones(spec.n_fingers, bool)
            j = 0
            while j < n_close:
                # The rows from j on with the active set as it is: closed, read, up to the first pass.
                qs, qj = [], q
                for dw in dws[j:n_close]:
                    qj = formation.closing_step(spec, qj, float(dw), cfg.k1, cfg.k2, active)
                    qs.append(qj)
                tg = tip_grey(np.array(qs))
                change = np.diff(np.vstack([tips_rows[-1][None], tg]), axis=0)
                passed = active[None] & formation.tip_past_maximum(change)
                hit = np.nonzero(passed.any(axis=1))[0]
                m = int(hit[0]) if len(hit) else len(qs)
                for i in range(m):  # the rows before the pass, as read
                    rows_q.append(qs[i])
                    tips_rows.append(tg[i])
                q = qs[m - 1] if m else q
                if m < len(qs):  # a finger whose fingertip's grey level falls has passed its maximum: it holds
                    gone = passed[m]
                    active &= ~gone
                    q_new = qs[m].copy()
                    q_new[gone] = q[gone]
                    q = q_new
                    rows_q.append(q)
                    tips_rows.append(tip_grey(q[None])[0])
                    m += 1
                for i in range(j, j + m):
                    rows_p.append(p_c[i])
                    rows_stage.append("close")
                    rows_w.append(float(w_c[i]))
                    rows_grad.append(float(g_c[i]))
                j += m
    else:
        tips_rows = list(tip_grey(q[None]))
    p, w = rows_p[-1], rows_w[-1]
    if switch_step is None:
        raise NoSwitchError(
            f"the grey level at the leader never fell before the stop (W from {rows_w[0]:.3f} to {w:.3f}): "
            "no switch from opening to closing"
        )
    if np.linalg.norm(p - pregrasp) > 1e-6:
        raise GraspPlanningError(
            f"the stop (grey level {stop_grey:.3f} at the leader) fired {np.linalg.norm(p - pregrasp) * 1000:.1f} mm "
            "before the pre-grasp pose"
        )
    pos, ang, ph, wl, gl, tg = map(np.array, (rows_p, rows_q, rows_stage, rows_w, rows_grad, tips_rows))
    clear = _hand_clearance(spec, scene, pos, rot, ang)
    if clear.min() <= 0:
        k = int(np.argmin(clear))
        raise GraspPlanningError(
            f"the approach's laws bring the hand {-clear[k] * 1000:.1f} mm into a solid at step {k} ({ph[k]} stage)"
        )
    return Approach(pos, ang, ph, wl, gl, tg, int(switch_step), len(rows_p) - 1, stop_grey, palm_path)


def plan_grasp(scene: Scene, config: PlannerConfig | None = None, pregrasp: Pregrasp | None = None) -> Plan:
    """Plan the whole grasp of ``scene``: approach with the formation laws, then the precision grasp.

    ``pregrasp``, the first stage already made by :func:`plan_pregrasp` for this scene, is reused, with its
    config unless ``config`` is given (which must then be the same). Raises what :func:`plan_pregrasp`
    raises, and :class:`fm2gym.fm2.NoPathError` when a fingertip cannot reach its contact.
    """
    if pregrasp is None:
        pre = plan_pregrasp(scene, config)
    else:
        pre = pregrasp
        if pre.scene is not scene and pre.scene != scene:
            raise ValueError("pregrasp was planned for another scene")
        if config is not None and config != pre.config:
            raise ValueError(f"pregrasp was planned with another config: {pre.config}, not {config}")
    cfg = pre.config
    spec = scene.hand
    rot, tip_targets, palm_pre = pre.palm_rotation, pre.tip_targets, pre.pregrasp
    app = pre.approach

    # --- grasp: one FM2 path per fingertip inside its workspace, the palm fixed ---------------------------
    # The waves are the first stage's (fm2gym.fields.grasp_waves): an environment may have made them at reset.
    waves = grasp_waves(pre)
    timings = dict(pre.timings)
    t0 = time.perf_counter()
    q = app.angles[-1].copy()
    tips_now = spec.fingertips(q, palm_pre, rot)
    finger_paths = [w.path(tip) for w, tip in zip(waves, tips_now, strict=True)]
    timings["grasp_descent"] = time.perf_counter() - t0

    # Step 3: each fingertip covers its path, the longest at tip_step a step and the others in proportion so
    # that they arrive together, until the grey level at the fingertip says its contact is reached.
    t0 = time.perf_counter()

    def contact_grey(
        tips: np.ndarray,
    ) -> np.ndarray:  # each fingertip's grey level on its contact's map: distance to it, normalised
        return fm2.grey_level(np.linalg.norm(tips - tip_targets, axis=1), cfg.tip_saturation)

    reached_grey = cfg.contact_tol / cfg.tip_saturation
    longest = max(arc_lengths(path)[-1] for path in finger_paths)
    n = max(2, int(np.ceil(longest / cfg.tip_step)) + 1)
    sampled = [_resample_n(path, n) for path in finger_paths]
    reached = np.zeros(spec.n_fingers, bool)
    angles, tip_rows = [], []
    for k in range(1, n):
        q = q.copy()
        for f in np.nonzero(~reached)[0]:
            q[f] = spec.inverse(f, sampled[f][k], palm_pre, rot, seed=q[f]).angles
        tip_w = contact_grey(spec.fingertips(q, palm_pre, rot))
        reached |= tip_w <= reached_grey
        angles.append(q)
        tip_rows.append(tip_w)
        if reached.all():
            break
    if not reached.all():
        names = [spec.fingers[f].name for f in np.nonzero(~reached)[0]]
        raise fm2.NoPathError(f"the fingertips of {names} end their FM2 paths short of their contacts")
    timings["grasp_ik"] = time.perf_counter() - t0

    n_grasp = len(angles)
    n_total = len(app.angles) + n_grasp
    palm_all = np.vstack([app.palm_positions, np.repeat(palm_pre[None], n_grasp, axis=0)])
    angles = np.concatenate([app.angles, np.stack(angles)])
    followers = spec.forward(angles, None, None).points @ rot.T + palm_all[:, None, None, :]
    plan = Plan(
        first_stage=pre,
        times=np.arange(n_total) * cfg.dt,
        palm_positions=palm_all,
        angles=angles,
        phase=np.concatenate([app.phase, np.full(n_grasp, "grasp")]),
        followers=followers,
        palm_path=app.palm_path,
        finger_paths=finger_paths,
        leader_grey=np.concatenate([app.leader_grey, np.full(n_grasp, app.leader_grey[-1])]),
        leader_grey_gradient=np.concatenate([app.leader_grey_gradient, np.zeros(n_grasp)]),
        tip_grey=np.concatenate([app.tip_grey, np.array(tip_rows)]),
    )
    t0 = time.perf_counter()
    plan.metrics = _metrics(plan, cfg)
    plan.metrics.update(_law_metrics(plan, app, cfg.approach_spacing), sleeve=pre.sleeve is not None)
    timings["metrics"] = time.perf_counter() - t0
    plan.metrics.update({f"time_{k}": v for k, v in timings.items()})
    plan.metrics["time_total"] = float(sum(timings.values()))
    return plan


def _law_metrics(plan: Plan, app: Approach, spacing: float) -> dict:
    """What the laws did: the switch and the stop, and the final straight segment of the palm's route: its
    length (m) and its turn (deg) from the FM2 path's chord over its last two cells of the approach grid
    (``spacing`` m each; finer, the chord would measure the descent's last sub-cell step, not the path)."""
    fm2_pts = app.palm_path.points
    seg = plan.pregrasp - fm2_pts[-1]
    seg_len = float(np.linalg.norm(seg))
    turn = 0.0
    if seg_len > 1e-9:
        back_arc = arc_lengths(fm2_pts[::-1])
        k = min(int(np.searchsorted(back_arc, 2 * spacing)), len(fm2_pts) - 1)
        chord = fm2_pts[-1] - fm2_pts[len(fm2_pts) - 1 - k]
        if np.linalg.norm(chord) > 1e-12:
            c = chord @ seg / (np.linalg.norm(chord) * seg_len)
            turn = float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    return {
        "switch": "grey_gradient",
        "switch_step": int(app.switch_step),
        "stop_step": int(app.stop_step),
        "stop_grey": float(app.stop_grey),
        "final_segment_length": seg_len,
        "final_segment_turn_deg": turn,
    }


def _resample_n(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points at equal arc-length fractions of a polyline (so paths of any length arrive together)."""
    s = arc_lengths(points)
    if s[-1] == 0:
        return np.repeat(points[:1], n, axis=0)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, points[:, k]) for k in range(3)], axis=1)


def _metrics(plan: Plan, cfg: PlannerConfig) -> dict[str, float]:
    spec, scene = plan.scene.hand, plan.scene
    out = {}
    approach = plan.phase != "grasp"
    palm = path_metrics(plan.palm_positions[approach])
    out.update({f"palm_{k}": v for k, v in palm.items()})
    pts, radii, _ = hand_points(spec, plan.followers, plan.palm_positions, plan.palm_rotation)
    d = scene.signed_distance(pts.reshape(-1, 3)).reshape(pts.shape[:2])  # (N, M)
    grasp = plan.phase == "grasp"
    tips = plan.followers[:, :, -1]  # (N, F, 3)
    radius = np.array([f.radius for f in spec.fingers])
    near_tip = (np.linalg.norm(pts[:, :, None, :] - tips[:, None, :, :], axis=-1) < 1.5 * radius).any(axis=-1)
    surface = d - radii
    min_point = float(d.min())
    min_surface = float(surface[~grasp].min()) if (~grasp).any() else np.inf
    min_link_grasp = float(np.where(near_tip, np.inf, surface)[grasp].min()) if grasp.any() else np.inf
    out["min_point_distance"] = min_point  # > 0: no hand point inside a solid, at any step
    out["approach_min_clearance"] = min_surface
    out["grasp_min_link_clearance"] = min_link_grasp
    tips = plan.followers[-1, :, -1]
    errors = np.linalg.norm(tips - plan.tip_targets, axis=1)
    out["contact_error_max"] = float(errors.max())
    out["contact_error_mean"] = float(errors.mean())
    radii = np.array([f.radius for f in spec.fingers])
    reached = tips + radii[:, None] * plan.normals
    out["epsilon"] = grasp_quality(reached, plan.normals, np.asarray(scene.object.position), scene.object.friction)
    out["standoff"] = plan.standoff
    out["steps"] = plan.n_steps
    out["duration"] = float(plan.times[-1])
    closing = plan.phase_slice("close")
    out["open_error_at_close_deg"] = (
        float(np.degrees(np.abs(plan.angles[closing.start - 1] - spec.open_angles()).max())) if closing.stop else np.nan
    )
    out["success"] = float(out["min_point_distance"] > 0 and out["contact_error_max"] <= 0.002 and out["epsilon"] > 0)
    return out
