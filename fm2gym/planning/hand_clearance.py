"""The hand as points, for the planner's collision checks: points on the centre lines of its phalanges and
on its palm's faces, with each point's link radius (m), and from them the hand's surface clearance (m) to
the scene and between its fingers. World frame, metres.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fm2gym.urdf import DISTAL_COLLISION_RADIUS

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fm2gym.hand import HandSpec

__all__ = ["closed_hand", "final_clearance", "finger_gaps", "hand_clearance", "hand_points", "points_per_link"]


def points_per_link(spec: HandSpec, link_step: float = 0.005) -> int:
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
    n = points_per_link(spec, link_step)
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


def closed_hand(spec, palms, rot, angles):
    """Points on the hand's centre lines (H, M, 3) for palms (H, 3) and angles (H, F, 3), with each point's
    link radius and fingertip flag (M,): :func:`hand_points` for several palm positions at once."""
    fol = spec.forward(angles, None, rot).points + palms[:, None, None, :]
    return hand_points(spec, fol, palms, rot)


def final_clearance(spec, scene, hand) -> np.ndarray:
    """Smallest surface clearance (m) of the hand closed on its contacts, per palm position (H,): to the
    object, leaving out the fingertips (they touch it), and to the table and the obstacles, fingertips
    included. ``hand`` is :func:`closed_hand`'s points, radii and fingertip flags."""
    pts, radii, _ = hand
    # The distal phalanx as the URDF's collision shape has it (fm2gym.urdf): thinner than the fingertip
    # (DISTAL_COLLISION_RADIUS of its radius) and ending a fingertip radius short of the tip, whose sphere
    # is the contact. For the object its points run from the distal joint to that end (the fingertip's
    # point among them moves there), so that the part nearest the contact is checked (see
    # docs/planner-notes.md, "The distal phalanx's clearance").
    radii = np.broadcast_to(radii, pts.shape[:2]).copy()
    n = points_per_link(spec)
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


def finger_gaps(spec, hand) -> np.ndarray:
    """The smallest surface gap (m) between links of two different fingers, per hand pose (H,), from
    :func:`closed_hand`'s points and radii: below zero, two fingers pass through each other."""
    pts, radii, _ = hand
    per_finger = 3 * points_per_link(spec)
    fingers = pts[:, : spec.n_fingers * per_finger].reshape(len(pts), spec.n_fingers, per_finger, 3)
    r = radii[: spec.n_fingers * per_finger].reshape(spec.n_fingers, per_finger)
    gaps = np.full(len(pts), np.inf)
    for i in range(spec.n_fingers):
        for j in range(i + 1, spec.n_fingers):
            d = np.linalg.norm(fingers[:, i, :, None] - fingers[:, j, None], axis=-1) - (r[i][:, None] + r[j][None])
            gaps = np.minimum(gaps, d.min(axis=(1, 2)))
    return gaps


def hand_clearance(spec, scene, palms, rot, angles) -> np.ndarray:
    """Smallest surface clearance (m) of the hand at ``angles`` (H, F, 3) with its palm at ``palms`` (H, 3)."""
    pts, radii, _ = closed_hand(spec, palms, rot, angles)
    return (scene.signed_distance(pts.reshape(-1, 3)).reshape(pts.shape[:2]) - radii).min(axis=1)
