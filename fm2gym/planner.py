"""The paper's two-phase FM2 grasp planner, kinematic: scene -> :class:`Plan`.

1. Contacts and pre-grasp: a contact triangle with its barycentre at the object's centre
   (:mod:`fm2gym.grasp`), and a palm stand-off from the fingers' workspace analysis
   (:func:`fm2gym.workspace.standoff_range`) at which every contact is reachable and the hand, closed on
   the contacts, touches nothing else.
2. Approach (section III-B): an FM2 path for the leader (the palm centre) on the scene grid, in the
   configuration space of the open hand (obstacles grown by the hand's half width and swept back along the
   approach by the fingers' length), to a point above the pre-grasp pose, then straight down the approach
   axis onto it. The formation laws of :mod:`fm2gym.formation` open the hand while the velocity map at the
   leader does not decrease, then close each finger toward its local maximum of the velocity map. The laws
   read the velocity map of the scene itself (distance to the real solids, saturated at
   ``PlannerConfig.laws_saturation`` at the leader and ``tip_saturation`` at the fingertips).
3. Grasp (section III-C): the palm fixed, each fingertip a leader: the cells outside its finger's workspace
   become walls, both FM2 waves are recomputed around it, and its path runs to its contact point; the three
   paths are timed to arrive together and followed by the fingers' inverse kinematics.

The palm's orientation is fixed throughout (the paper moves the leader only): the palm faces the approach
direction, its x axis along the object's.

:func:`plan_pregrasp` makes stage 1 and the approach's two FM2 waves (a :class:`Pregrasp`; ``approach=False``
leaves the waves out), which is what an environment needs at reset; :func:`plan_grasp` goes on from there to
the whole :class:`Plan`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from fm2gym import fm2, formation
from fm2gym.grasp import Contacts, contact_candidates, grasp_quality
from fm2gym.grid import PointSampler, VoxelGrid
from fm2gym.hand import DEG, HandSpec
from fm2gym.metrics import path_metrics
from fm2gym.scene import Scene
from fm2gym.workspace import standoff_range

__all__ = [
    "PlannerConfig",
    "Plan",
    "Pregrasp",
    "GraspPlanningError",
    "plan_grasp",
    "plan_pregrasp",
    "hand_points",
    "PHASES",
]

PHASES = ("open", "close", "grasp")


class GraspPlanningError(ValueError):
    """No feasible precision grasp: no contact set is reachable from a collision-free palm stand-off."""


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings; lengths in metres, angles in radians.

    ``approach_spacing`` and ``grasp_spacing`` are the cell sizes of the approach grid and of the fingers'
    grids; ``saturation`` the distance beyond which the palm path's velocity map is 1, and
    ``laws_saturation`` the same for the map whose value at the leader switches the approach from opening to
    closing (longer than the fingers, so the hand starts closing before its fingertips reach the table), and
    ``tip_saturation`` for the map the fingertips climb while closing (short, so a fingertip moves only when a
    solid is near it); ``palm_step`` and ``close_step`` the palm's
    advance per plan step while the hand opens and while it closes, and ``dt`` the time of one step;
    ``open_rate`` the largest joint change per step while opening; ``preshape_reach`` how far from its
    contact (m) a fingertip's closing target may lie; ``grasp_steps`` the steps of the grasp phase;
    ``open_tol`` how close to the open angles counts as open; ``margin`` the room around the scene.
    """

    approach_spacing: float = 0.015
    grasp_spacing: float = 0.004
    saturation: float = 0.06
    laws_saturation: float = 0.15
    tip_saturation: float = 0.04
    palm_step: float = 0.004
    close_step: float = 0.002
    dt: float = 0.02
    open_rate: float = 3 * DEG
    preshape_reach: float = 0.04
    grasp_steps: int = 50
    open_tol: float = 1 * DEG
    margin: float = 0.05

    def __post_init__(self):
        positive = (
            "approach_spacing",
            "grasp_spacing",
            "saturation",
            "laws_saturation",
            "tip_saturation",
            "palm_step",
            "close_step",
            "preshape_reach",
        )
        for name in positive + ("dt", "open_rate", "margin"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"PlannerConfig.{name} must be positive, got {v!r}")
        if int(self.grasp_steps) != self.grasp_steps or self.grasp_steps < 2:
            raise ValueError(f"PlannerConfig.grasp_steps must be an integer >= 2, got {self.grasp_steps!r}")


@dataclass
class Plan:
    """A kinematic grasp plan, one row per step of ``dt`` seconds.

    ``palm_positions`` (N, 3) and the fixed ``palm_rotation`` (3, 3); ``angles`` (N, F, 3) in radians;
    ``phase`` (N,) of "open", "close" (the approach's two stages) and "grasp"; ``followers`` (N, F, 4, 3)
    every joint and fingertip in the world. ``contacts`` and ``normals`` (F, 3, world; normals inward),
    ``tip_targets`` (F, 3) the fingertip centres at contact, ``pregrasp`` the palm's pre-grasp position and
    ``standoff`` its distance behind the object's centre. ``metrics`` holds the path and grasp measures and
    the planning time per stage (s).
    """

    scene: Scene
    times: np.ndarray
    palm_positions: np.ndarray
    palm_rotation: np.ndarray
    angles: np.ndarray
    phase: np.ndarray
    followers: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    tip_targets: np.ndarray
    pregrasp: np.ndarray
    standoff: float
    palm_path: fm2.Path
    finger_paths: list[np.ndarray]
    metrics: dict[str, float] = field(default_factory=dict)
    approach_grid: VoxelGrid | None = None  # the scene grid of the approach ...
    approach_distance: np.ndarray | None = None  # ... the distance (m) to the scene's solids on it ...
    approach_cspace: np.ndarray | None = None  # ... and the open hand's configuration-space obstacles
    pre_approach: np.ndarray | None = None  # the FM2 goal of the palm, above the pre-grasp pose
    preshape: np.ndarray | None = None  # the angles the closing stage ends at

    @property
    def n_steps(self) -> int:
        return len(self.times)

    def phase_slice(self, name: str) -> slice:
        idx = np.nonzero(self.phase == name)[0]
        return slice(int(idx[0]), int(idx[-1]) + 1) if len(idx) else slice(0, 0)


def hand_points(spec: HandSpec, followers: np.ndarray, palm_position, palm_rotation, link_step: float = 0.005):
    """Points on the hand's centre lines, for one plan step or a batch of them.

    ``followers`` is (..., F, 4, 3) and ``palm_position`` (..., 3). Points run along every phalanx every
    ``link_step`` (m) or less and over the palm's front and back faces. Returns ``points`` (..., M, 3), the
    link ``radius`` of each (M,) (0 on the palm, whose faces are its surface) and ``is_tip`` (M,).
    """
    fol = np.asarray(followers, dtype=float)
    longest = max(max(f.lengths) for f in spec.fingers)
    n = max(2, int(np.ceil(longest / link_step)) + 1)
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


def _final_clearance(spec, scene, palms, rot, angles, targets_world) -> np.ndarray:
    """Smallest surface clearance (m) of the hand closed on its contacts, per palm position (H,): to the
    object, leaving out the fingertips (they touch it), and to the table and the obstacles, fingertips
    included. ``palms`` (H, 3), ``angles`` (H, F, 3), ``targets_world`` (F, 3)."""
    pts, radii, tips = _closed_hand(spec, palms, rot, angles)
    # Points within a fingertip radius of the tip are part of the fingertip's contact, not a second contact.
    near_tip = np.zeros(pts.shape[:2], bool)
    for f, finger in enumerate(spec.fingers):
        near_tip |= np.linalg.norm(pts - targets_world[f], axis=-1) < 1.5 * finger.radius
    keep = ~(tips | near_tip)
    flat = pts.reshape(-1, 3)
    to_object = scene.object.primitive().signed_distance(flat).reshape(pts.shape[:2]) - radii
    out = np.where(keep, to_object, np.inf).min(axis=1)
    if scene.primitives(include_object=False):
        to_rest = scene.signed_distance(flat, include_object=False).reshape(pts.shape[:2]) - radii
        out = np.minimum(out, to_rest.min(axis=1))
    return out


def _hand_clearance(spec, scene, palms, rot, angles) -> np.ndarray:
    """Smallest surface clearance (m) of the hand at ``angles`` (H, F, 3) with its palm at ``palms`` (H, 3)."""
    pts, radii, _ = _closed_hand(spec, palms, rot, angles)
    return (scene.signed_distance(pts.reshape(-1, 3)).reshape(pts.shape[:2]) - radii).min(axis=1)


def _retreats(normals_palm: np.ndarray) -> np.ndarray:
    """Directions (F, 3, 3) in which a fingertip may back off its contact: outward and back toward the palm,
    outward, back."""
    out, back = -normals_palm, np.array([0.0, 0.0, -1.0])
    rays = np.stack([out + 0.7 * back, out, np.broadcast_to(back, out.shape)], axis=1)
    return rays / np.linalg.norm(rays, axis=2, keepdims=True)


def _tip_velocity(scene: Scene, palms, rot, saturation: float):
    """W at fingertips (H, ..., 3) in the frames of palms at ``palms`` (H, 3), from the exact distance to the
    scene's solids and to the palm plane (a solid for the fingertips too)."""
    palms = np.asarray(palms, dtype=float)

    def w(tips_palm):
        world = tips_palm @ rot.T + palms.reshape((len(palms),) + (1,) * (tips_palm.ndim - 2) + (3,))
        d = scene.signed_distance(world.reshape(-1, 3)).reshape(world.shape[:-1])
        return np.clip(np.minimum(d, tips_palm[..., 2]) / saturation, 0.0, 1.0)

    return w


def _choose_grasp(scene: Scene, spec: HandSpec, rot: np.ndarray, cfg: PlannerConfig, timings: dict):
    """The first candidate contact set (best guess first) with force closure and a stand-off from which the
    contacts are reachable, the closed hand touches nothing else, and every finger has a collision-free
    pre-shape (its closing target, :func:`fm2gym.formation.closing_target`). Returns (contacts world,
    tip targets world, stand-off, final angles, pre-shape angles, epsilon)."""
    t0 = time.perf_counter()
    obj = scene.object
    centre = np.asarray(obj.position)
    approach = rot[:, 2]
    extent = float(np.abs(rot.T @ obj.rotation @ np.diag(_half_extents(obj))).sum(axis=1)[2])
    radii = np.array([f.radius for f in spec.fingers])
    reasons = []
    size = obj.size
    if obj.kind == "box":  # the box's half extents along the palm's axes (the palm may be turned a quarter)
        size = tuple(np.abs(rot.T @ obj.rotation) @ np.asarray(obj.size))
    for cand in contact_candidates(obj.kind, size, spec.n_fingers):
        targets_axes = cand.points - radii[:, None] * cand.normals  # fingertip centres, palm axes
        rng_h = standoff_range(spec, targets_axes, step=0.002)
        if rng_h is None:
            reasons.append(f"{cand.label}: no stand-off reaches every contact")
            continue
        lo, hi = rng_h
        lo = max(lo, extent + 0.005)  # the palm stays clear of the object
        best, touching, no_preshape = None, 0, 0
        heights = np.linspace(lo, hi, 5) if hi >= lo else np.empty(0)
        # Each finger's inverse kinematics at every height at once (palm frame: the contact h further ahead).
        ik = [spec.reachable(i, targets_axes[i] + np.outer(heights, (0.0, 0.0, 1.0))) for i in range(spec.n_fingers)]
        targets_world = centre + targets_axes @ rot.T
        reach = np.all([ok for ok, _ in ik], axis=0) if len(heights) else np.zeros(0, bool)
        palms = centre - heights[reach, None] * approach  # the stand-offs every contact is reachable from
        closed = np.stack([a[reach] for _, a in ik], axis=1)  # (H, F, 3)
        finals = _final_clearance(spec, scene, palms, rot, closed, targets_world) if len(palms) else []
        clear = []  # (height, palm, angles, clearance) where the closed hand touches nothing else
        for h, palm, angles, clearance in zip(heights[reach], palms, closed, finals, strict=True):
            if clearance < 0.0002:
                touching += 1
                continue
            clear.append((h, palm, angles, float(clearance)))
        # The pre-shapes at every such height at once.
        preshapes, pre_clears = [], []
        if clear:
            palms = np.array([c[1] for c in clear])
            targets_palm = (targets_world[None] - palms[:, None, :]) @ rot
            tip_w = _tip_velocity(scene, palms, rot, cfg.tip_saturation)
            retreats = _retreats(cand.normals)
            preshapes = formation.closing_target(spec, targets_palm, retreats, tip_w, cfg.preshape_reach)
            pre_clears = _hand_clearance(spec, scene, palms, rot, preshapes)
        for (h, _, angles, clearance), preshape, pre_clear in zip(clear, preshapes, pre_clears, strict=True):
            pre_clear = float(pre_clear)
            if pre_clear < 0.0002:
                no_preshape += 1
            else:
                # Clear by a millimetre first, then the farthest from the joint limits: a grip that can
                # still squeeze (a finger at its limit cannot press on).
                margin = float(np.min(np.minimum(angles - spec.lower(), spec.upper() - angles)))
                key = (min(clearance, pre_clear) >= 0.001, margin, min(clearance, pre_clear))
                if best is None or key > best[0]:
                    best = (key, h, angles, preshape, targets_world)
        if best is None:
            why = "the closed hand would touch the object or the table" if touching else "no collision-free pre-shape"
            reasons.append(f"{cand.label}: {why if touching or no_preshape else 'no stand-off clear of the object'}")
            continue
        eps = grasp_quality(cand.points, cand.normals, friction=obj.friction)
        if eps <= 1e-3:
            reasons.append(f"{cand.label}: no force closure")
            continue
        timings["contacts"] = time.perf_counter() - t0
        _, h, angles, preshape, targets_world = best
        contacts = Contacts(centre + cand.points @ rot.T, cand.normals @ rot.T, cand.label)
        return contacts, targets_world, h, angles, preshape, eps
    raise GraspPlanningError("no feasible precision grasp: " + "; ".join(reasons))


def _half_extents(obj) -> np.ndarray:
    if obj.kind == "box":
        return np.asarray(obj.size)
    if obj.kind == "cylinder":
        return np.array([obj.size[0], obj.size[0], obj.size[1]])
    return np.full(3, obj.size[0])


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
    if scene.table_height is not None:
        lower[2] = scene.table_height - 2 * cfg.approach_spacing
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
class Pregrasp:
    """The plan's first stage and the approach's FM2 waves: what an environment needs at reset.

    ``palm_rotation`` (3, 3) the palm's fixed orientation; ``contacts`` and ``normals`` (F, 3, world; normals
    inward), ``tip_targets`` (F, 3) the fingertip centres at contact, ``pregrasp`` the palm's pre-grasp
    position, ``standoff`` (m) its distance behind the object's centre and ``preshape`` (F, 3; rad) the angles
    the approach closes to. ``grid`` is the scene grid of the approach with ``distance`` (m) to the scene's
    solids and ``cspace`` the open hand's configuration-space obstacles; ``waves`` the FM2 waves on it toward
    ``pre_approach``, the palm's FM2 goal above the pre-grasp pose (None when made with ``approach=False``).
    ``config`` is the planner's settings and ``timings`` the seconds per stage.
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
    waves: fm2.Waves | None
    timings: dict[str, float] = field(default_factory=dict)


def plan_pregrasp(scene: Scene, config: PlannerConfig | None = None, approach: bool = True) -> Pregrasp:
    """The contacts, the pre-grasp pose and the approach's FM2 waves of ``scene``: the first stage of
    :func:`plan_grasp`, and (with the waves) a proof that the palm can reach the object (they reach its start).

    ``approach=False`` leaves the waves out (``waves`` is None), for a palm that starts at the pre-grasp pose;
    :func:`plan_grasp` then makes them. Raises :class:`fm2gym.fm2.NoPathError` when the palm cannot reach the
    object (its start inside an obstacle, or, with the waves, the object enclosed) and
    :class:`GraspPlanningError` when no contact set is feasible.
    """
    cfg = config or PlannerConfig()
    spec = scene.hand
    timings: dict[str, float] = {}
    # The palm faces the approach with its x axis along the object's, or turned a quarter, whichever grasps.
    base = scene.palm_rotation
    errors = []
    for rot in (base, base @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])):
        try:
            contacts, tip_targets, standoff, _, preshape, _ = _choose_grasp(scene, spec, rot, cfg, timings)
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
    palm_waves = _approach_waves(grid, cspace, pre_approach, start, cfg, timings) if approach else None
    return Pregrasp(
        scene=scene,
        config=cfg,
        palm_rotation=rot,
        contacts=contacts.points,
        normals=contacts.normals,
        tip_targets=tip_targets,
        standoff=float(standoff),
        pregrasp=pregrasp,
        preshape=preshape,
        grid=grid,
        distance=sdf,
        cspace=cspace,
        pre_approach=pre_approach,
        waves=palm_waves,
        timings=timings,
    )


def _approach_waves(grid, cspace, pre_approach, start, cfg, timings) -> fm2.Waves:
    """The approach's two FM2 waves toward ``pre_approach``, checked to reach the palm's ``start``."""
    t0 = time.perf_counter()
    waves = fm2.waves(cspace, pre_approach, grid.spacing, grid.origin, saturation=cfg.saturation)
    waves.check_start(start)
    timings["approach_waves"] = time.perf_counter() - t0
    return waves


def plan_grasp(scene: Scene, config: PlannerConfig | None = None, pregrasp: Pregrasp | None = None) -> Plan:
    """Plan the whole grasp of ``scene``: approach with the formation laws, then the precision grasp.

    ``pregrasp``, the first stage already made by :func:`plan_pregrasp` for this scene, is reused, with its
    config unless ``config`` is given (which must then be the same). Raises :class:`fm2gym.fm2.NoPathError`
    when the palm cannot reach the object (its start inside an obstacle, or the object enclosed) or a
    fingertip its contact, and :class:`GraspPlanningError` when no contact set is feasible.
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
    timings = dict(pre.timings)
    rot, tip_targets, preshape, palm_pre = pre.palm_rotation, pre.tip_targets, pre.preshape, pre.pregrasp
    _, length = _hand_extent(spec)
    grid, sdf = pre.grid, pre.distance
    start = np.asarray(scene.palm_start, dtype=float)

    # --- approach: FM2 path of the leader in the open hand's configuration space -------------------------
    waves = pre.waves or _approach_waves(grid, pre.cspace, pre.pre_approach, start, cfg, timings)
    t0 = time.perf_counter()
    palm_path = waves.path(start)
    timings["approach_descent"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    route = np.vstack([palm_path.points, palm_pre[None]])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
    w = PointSampler(grid, np.minimum(np.maximum(sdf, 0.0) / cfg.laws_saturation, 1.0))

    q = np.asarray(scene.start_angles, dtype=float)
    positions, angles, phases = [], [], []
    stage = "open"
    w_prev = w.value(route[0])
    s_along = 0.0
    while True:
        p = np.array([np.interp(s_along, arc, route[:, k]) for k in range(3)])
        w_here = w.value(p)
        if stage == "open":
            # Close once open and W at the leader falls -- or, open, once the fingertips are a finger's
            # length from the end of the path, should W not have fallen by then.
            falling = w_here < w_prev - 1e-9 or arc[-1] - s_along <= length + cfg.margin
            if formation.is_open(spec, q, cfg.open_tol) and falling:
                stage = "close"
                close_from, s_close = q.copy(), s_along
                close_to = preshape
            else:
                q = formation.opening_step(spec, q, w_here, cfg.open_rate)
        if stage == "close":
            fraction = (s_along - s_close) / max(arc[-1] - s_close, 1e-9)
            q = formation.interpolate(close_from, close_to, fraction)
        w_prev = w_here
        positions.append(p)
        angles.append(q.copy())
        phases.append(stage)
        if s_along >= arc[-1]:
            break
        s_along = min(arc[-1], s_along + (cfg.palm_step if stage == "open" else cfg.close_step))
    palm_positions = np.array(positions)
    timings["approach_laws"] = time.perf_counter() - t0

    # --- grasp: one FM2 path per fingertip inside its workspace, the palm fixed ---------------------------
    t0 = time.perf_counter()
    tips_now = spec.fingertips(q, palm_pre, rot)
    finger_paths = [
        _finger_path(scene, spec, f, palm_pre, rot, tips_now[f], tip_targets[f], cfg) for f in range(spec.n_fingers)
    ]
    timings["grasp_fm2"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    n = cfg.grasp_steps
    sampled = [_resample_n(path, n) for path in finger_paths]
    for k in range(1, n):
        q = q.copy()
        for f in range(spec.n_fingers):
            target = tip_targets[f] if k == n - 1 else sampled[f][k]
            sol = spec.inverse(f, target, palm_pre, rot, seed=q[f])
            q[f] = sol.angles
        angles.append(q)
        phases.append("grasp")
    timings["grasp_ik"] = time.perf_counter() - t0

    n_total = len(angles)
    palm_all = np.vstack([palm_positions, np.repeat(palm_pre[None], n - 1, axis=0)])
    angles = np.stack(angles)
    followers = spec.forward(angles, None, None).points @ rot.T + palm_all[:, None, None, :]
    plan = Plan(
        scene=scene,
        times=np.arange(n_total) * cfg.dt,
        palm_positions=palm_all,
        palm_rotation=rot,
        angles=angles,
        phase=np.array(phases),
        followers=followers,
        contacts=pre.contacts,
        normals=pre.normals,
        tip_targets=tip_targets,
        pregrasp=palm_pre,
        standoff=pre.standoff,
        palm_path=palm_path,
        finger_paths=finger_paths,
        approach_grid=grid,
        approach_distance=sdf,
        approach_cspace=pre.cspace,
        pre_approach=pre.pre_approach,
        preshape=preshape,
    )
    t0 = time.perf_counter()
    plan.metrics = _metrics(plan, cfg)
    timings["metrics"] = time.perf_counter() - t0
    plan.metrics.update({f"time_{k}": v for k, v in timings.items()})
    plan.metrics["time_total"] = float(sum(timings.values()))
    return plan


def _resample_n(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points at equal arc-length fractions of a polyline (so paths of any length arrive together)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return np.repeat(points[:1], n, axis=0)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, points[:, k]) for k in range(3)], axis=1)


def _finger_path(scene, spec, f, palm, rot, start_world, target_world, cfg) -> np.ndarray:
    """FM2 path (world points) of fingertip ``f`` to its target, walled in by the finger's workspace."""
    finger = spec.fingers[f]
    ws = spec.workspace(f, cfg.grasp_spacing)
    start = rot.T @ (start_world - palm)
    goal = rot.T @ (target_world - palm)
    # Only the part of the workspace around the two ends matters; cropping keeps the waves small.
    lo_i = np.floor(ws.grid.world_to_index(np.minimum(start, goal) - 0.025)).astype(int)
    hi_i = np.ceil(ws.grid.world_to_index(np.maximum(start, goal) + 0.025)).astype(int)
    lo_i = np.clip(lo_i, 0, np.array(ws.grid.shape) - 2)
    hi_i = np.clip(hi_i, lo_i + 1, np.array(ws.grid.shape) - 1)
    sub, sl = ws.grid.window(lo_i, hi_i)
    centres = sub.cell_centres().reshape(-1, 3)
    world = centres @ rot.T + palm
    obj_sdf = scene.object.primitive().signed_distance(world)
    others = [p.signed_distance(world) for p in scene.primitives(include_object=False)]
    blocked = obj_sdf <= max(0.0, finger.radius - cfg.grasp_spacing)
    for d in others:
        blocked |= d <= finger.radius
    blocked |= centres[:, 2] < finger.radius  # in front of the palm plane
    walls = ~ws.mask[sl]
    occupancy = blocked.reshape(sub.shape) | walls
    # The ends are free by construction (reachable, clear of solids); keep their cells open for the waves.
    for p in (start, goal):
        occupancy[tuple(sub.nearest_index(p))] = False
    path = fm2.plan(occupancy, start, goal, sub.spacing, sub.origin, saturation=0.02)
    return path.points @ rot.T + palm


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
