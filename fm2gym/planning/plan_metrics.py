"""The plan's measures: the palm's path, the hand's clearance (m) and the grasp's precision (m) and quality,
and what the approach's laws did (the switch, the stop and the final straight segment's length, m, and
turn, deg).
"""

from __future__ import annotations

import numpy as np

from fm2gym.contacts import grasp_quality
from fm2gym.metrics import arc_lengths, path_metrics
from fm2gym.planning.hand_clearance import hand_points
from fm2gym.planning.types import Approach, Plan, PlannerConfig

__all__ = ["junction_turn", "law_metrics", "plan_metrics"]


def plan_metrics(plan: Plan, cfg: PlannerConfig) -> dict[str, float]:
    """The plan's path and grasp measures: the palm's path over the approach (:func:`fm2gym.metrics.path_metrics`;
    ``max_turn_deg`` its largest turn between successive rows, deg), the hand's least clearance (m) to the
    scene while approaching and grasping, the contact errors (m), the grasp's epsilon quality, the stand-off
    (m), the steps and duration (s), how far from open (deg) the hand was when it began to close, and whether
    the grasp succeeded."""
    spec, scene = plan.scene.hand, plan.scene
    out = {}
    approach = plan.phase != "grasp"
    palm = path_metrics(plan.palm_positions[approach])
    out.update({f"palm_{k}": v for k, v in palm.items()})
    out["max_turn_deg"] = float(np.degrees(palm["max_turning_angle"]))  # the route's sharpest turn, anywhere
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


def junction_turn(fm2_pts: np.ndarray, pregrasp: np.ndarray, spacing: float) -> tuple[float, float]:
    """The final straight segment's length (m), from the FM2 path's end ``fm2_pts[-1]`` to ``pregrasp``, and
    its turn (deg) from the FM2 path's chord over its last two cells of the approach grid (``spacing`` m each;
    finer, the chord would measure the descent's last sub-cell step, not the path). Where the route's turns are
    bounded (``PlannerConfig.route_max_turn``) the path ends on the stretch past a rounded corner, and the chord
    measures the rounding, spread over those cells."""
    seg = pregrasp - fm2_pts[-1]
    seg_len = float(np.linalg.norm(seg))
    turn = 0.0
    if seg_len > 1e-9:
        back_arc = arc_lengths(fm2_pts[::-1])
        k = min(int(np.searchsorted(back_arc, 2 * spacing)), len(fm2_pts) - 1)
        chord = fm2_pts[-1] - fm2_pts[len(fm2_pts) - 1 - k]
        if np.linalg.norm(chord) > 1e-12:
            c = chord @ seg / (np.linalg.norm(chord) * seg_len)
            turn = float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    return seg_len, turn


def law_metrics(plan: Plan, app: Approach, spacing: float) -> dict:
    """What the laws did: the switch and the stop (``stop``: ``PlannerConfig.stop``; ``stop_error_mm`` its
    distance past the pre-grasp pose, mm), and the final straight segment of the palm's route: its
    length (m) and its turn (deg, :func:`junction_turn`)."""
    seg_len, turn = junction_turn(app.palm_path.points, plan.pregrasp, spacing)
    return {
        "switch": "grey_gradient",
        "switch_step": int(app.switch_step),
        "stop_step": int(app.stop_step),
        "stop_grey": float(app.stop_grey),
        # How the approach ended (PlannerConfig.stop) and, read on the grey level, how far past the pose (mm).
        "stop": plan.first_stage.config.stop,
        "stop_error_mm": float(app.stop_error * 1000),
        "final_segment_length": seg_len,
        "final_segment_turn_deg": turn,
    }
