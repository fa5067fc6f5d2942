"""Stage 1, the contacts and the pre-grasp: which contact set the hand takes and from how far (m).

A contact triangle (or five-finger set) with its barycentre at the object's centre (:mod:`fm2gym.contacts`,
the candidates of :func:`fm2gym.objects.kind`) and a palm stand-off from the fingers' workspace analysis
(:func:`fm2gym.workspace.standoff_range`) at which every contact is reachable and the hand, closed on the
contacts, touches nothing else, nor the open hand anything. The palm's orientation is fixed: it faces the
approach direction, its x axis along the object's, or turned a quarter (:func:`choose_palm_rotation`).
World frame, metres; the candidates' points in the palm's axes.
"""

from __future__ import annotations

import time

import numpy as np

from fm2gym.contacts import Contacts, fingertips_apart, grasp_quality
from fm2gym.hand import HandSpec
from fm2gym.objects import is_square, kind
from fm2gym.planning.hand_clearance import closed_hand, final_clearance, finger_gaps, hand_clearance
from fm2gym.planning.types import GraspPlanningError, PlannerConfig
from fm2gym.scene import Scene, palm_rotation_for
from fm2gym.workspace import standoff_range

__all__ = [
    "RANKED_CLEARANCE",
    "SPREAD_CLEARANCE",
    "TILTED_CLEARANCE",
    "TOUCHING",
    "choose_grasp",
    "choose_palm_rotation",
    "half_extents",
]

#: The clearance (m) of the closed and the open hand from everything but the contacts that a contact set is
#: first asked for: a ranked family's set (three fingers), and a spread-search set (five fingers), which is
#: passed over for a later one while it is closer (the clearest is taken if none is clear by this much).
RANKED_CLEARANCE = 0.001
SPREAD_CLEARANCE = 0.002
#: The closed hand's least clearance (m) from everything but the contacts below which it counts as touching, and
#: the same for a palm tilted from the object's axes (:func:`fm2gym.objects.is_square`; the shelf's tilted approach
#: axes, :func:`fm2gym.planning.pipeline.approach_axes`).
TOUCHING = 0.0002
TILTED_CLEARANCE = 0.002
#: The palm's second orientation: the first turned a quarter about the approach axis.
QUARTER_TURN = ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))


def choose_palm_rotation(scene: Scene, spec: HandSpec, cfg: PlannerConfig, timings: dict, approach=None):
    """The palm faces the approach (``approach``, the scene's where None) with its x axis along the object's,
    or turned a quarter, whichever grasps (:func:`choose_grasp`, the first orientation first; on a given
    ``approach``, the one whose x axis is the more nearly level first, so that the two fingers opposite the
    thumb close square onto an upright object's sides). Returns (rotation, contacts, tip targets, stand-off);
    raises :class:`GraspPlanningError` with both orientations' reasons when neither grasps."""
    base = scene.palm_rotation if approach is None else palm_rotation_for(scene.object, approach)
    rotations = [base, base @ np.array(QUARTER_TURN)]
    if approach is not None:  # the palm's x axis level first
        rotations.sort(key=lambda rot: abs(float(rot[2, 0])))
    errors = []
    for rot in rotations:
        try:
            contacts, tip_targets, standoff, _, _ = choose_grasp(scene, spec, rot, cfg, timings)
            return rot, contacts, tip_targets, standoff
        except GraspPlanningError as err:
            errors.append(str(err))
    raise GraspPlanningError(" | ".join(errors))


def choose_grasp(scene: Scene, spec: HandSpec, rot: np.ndarray, cfg: PlannerConfig, timings: dict):
    """The first candidate contact set (best guess first) with force closure and a stand-off from which the
    contacts are reachable (the offline workspace analysis), the closed hand touches nothing else, and the
    open hand touches nothing; of the spread search's candidates (not ``ranked``), the first clear of
    everything by 2 mm, or else the clearest. Returns (contacts world, tip targets world, stand-off,
    final angles, epsilon)."""
    t0 = time.perf_counter()
    obj = scene.object
    centre = np.asarray(obj.position)
    extent = float(np.abs(rot.T @ obj.rotation @ np.diag(half_extents(obj))).sum(axis=1)[2])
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
        best, why = _best_standoff(scene, spec, rot, targets_axes, rng_h, extent, wanted)
        if best is None:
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


def _best_standoff(scene, spec, rot, targets_axes, rng_h, extent, wanted):
    """Of five stand-offs across ``rng_h`` (m; the palm kept 5 mm clear of the object's ``extent`` along the
    approach), the best from which every contact (``targets_axes``, fingertip centres in palm axes) is
    reachable and neither the closed nor the open hand touches: ((key, stand-off, closed angles, tip targets
    world), None), or (None, why none is)."""
    lo, hi = rng_h
    lo = max(lo, extent + 0.005)  # the palm stays clear of the object
    centre = np.asarray(scene.object.position)
    approach = rot[:, 2]
    heights = np.linspace(lo, hi, 5) if hi >= lo else np.empty(0)
    # Each finger's inverse kinematics at every height at once (palm frame: the contact h further ahead).
    ik = [spec.reachable(i, targets_axes[i] + np.outer(heights, (0.0, 0.0, 1.0))) for i in range(spec.n_fingers)]
    targets_world = centre + targets_axes @ rot.T
    reach = np.all([ok for ok, _ in ik], axis=0) if len(heights) else np.zeros(0, bool)
    palms = centre - heights[reach, None] * approach  # the stand-offs every contact is reachable from
    closed = np.stack([a[reach] for _, a in ik], axis=1)  # (H, F, 3)
    # A palm tilted from the object's axes closes its fingers across the object's sides at a slant, and its
    # phalanges come nearer them than planned (docs/planner-notes.md, "The shelf"): it keeps more room.
    least = TOUCHING if is_square(rot.T @ scene.object.rotation) else TILTED_CLEARANCE
    clear, touching, crossing = _closed_hand_clear(scene, spec, rot, heights[reach], palms, closed, least)
    best, open_touching = _open_hand_best(scene, spec, rot, clear, wanted, targets_world)
    if best is not None:
        return best, None
    if touching:
        why = "the closed hand would touch the object or the table"
    elif open_touching:
        why = "the open hand would touch"
    elif crossing:
        why = "two fingers would touch each other"
    else:
        why = "no stand-off clear of the object"
    return None, why


def _closed_hand_clear(scene, spec, rot, heights, palms, closed, least=None):
    """The stand-offs ``heights`` (palms (H, 3), closed angles (H, F, 3)) at which the hand closed on the
    contacts touches nothing else: [(height, palm, angles, clearance)], and how many were passed over for
    touching the scene and for two fingers touching each other."""
    # The closed hand's points once, for its clearance to the scene and between its fingers.
    hand = closed_hand(spec, palms, rot, closed) if len(palms) else None
    finals = final_clearance(spec, scene, hand) if len(palms) else []
    gaps = finger_gaps(spec, hand) if len(palms) else []
    clear = []  # (height, palm, angles, clearance) where the closed hand touches nothing else
    touching, crossing = 0, 0
    for h, palm, angles, clearance, gap in zip(heights, palms, closed, finals, gaps, strict=True):
        if gap < 0.0002:
            crossing += 1
            continue
        if clearance < (TOUCHING if least is None else least):
            touching += 1
            continue
        clear.append((h, palm, angles, float(clearance)))
    return clear, touching, crossing


def _open_hand_best(scene, spec, rot, clear, wanted, targets_world):
    """Of the closed hand's ``clear`` stand-offs, the best at which the open hand touches nothing too: clear
    by ``wanted`` (m) first, then the farthest from the joint limits, then the clearest. Returns ((key,
    stand-off, closed angles, ``targets_world``) or None, how many the open hand touched at)."""
    best, open_touching = None, 0
    if not clear:
        return best, open_touching
    # The open hand at every such height at once: the approach opens it before it closes.
    palms = np.array([c[1] for c in clear])
    open_hand = np.repeat(spec.open_angles()[None], len(clear), axis=0)
    open_clears = hand_clearance(spec, scene, palms, rot, open_hand)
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
    return best, open_touching


def half_extents(obj) -> np.ndarray:
    """The object's half extents (m) along its own axes."""
    return kind(obj.kind).half_extents(obj.size)
