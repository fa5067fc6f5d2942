"""The formation laws of the approach phase (the paper's eqs. 4-7): how the followers (the finger joints)
move as the leader (the palm centre) follows its FM2 path, driven by the velocity map ``W``.

Opening (eqs. 4-5), while ``W`` at the leader does not decrease along the path::

    alpha_i = min(alpha_{i-1}, alpha_open + (1 - W_leader) (alpha_limit - alpha_open))     (4)
    beta_i  = max(beta_{i-1},  W_leader * beta_open)                                        (5)

with ``alpha_limit`` the flexion limit (90 deg) and the paper's open angles alpha_open = 0, beta_open = 90 deg;
gamma moves toward its open value (+-10 deg) too. As printed in the MED'13 version, eq. (4) multiplies
``(1 - W)`` by alpha_max = 0, which would snap alpha to 0 in one step; reading alpha_max as the flexion
limit is the version that opens the hand gradually as the text describes. Every step is also limited to
``rate`` radians, so a plan never jumps.

Closing (eqs. 6-7), once ``W`` at the leader decreases (the hand nears the object)::

    alpha_i = alpha_{i-1} + dalpha_j        beta_i = beta_{i-1} + dbeta_j                   (6), (7)

The paper closes each finger "so that the position of each fingertip gets as close as possible to its local
maximum in the grey level map", a safe place that also "makes the grasping phase shorter since a part of the
movement is already done", and scales the steps by constants K1, K2 and the fingertip's velocity-map
gradient, stopping a finger where that gradient's sign says the maximum is reached. Here
:func:`closing_target` finds that maximum where it serves the grasp: the first local maximum of ``W`` on a
short ray leaving the contact point (outward along the surface normal and back toward the palm; outward
only, or back only, where the finger cannot reach the first), and the closing stage moves each finger there
in equal joint steps (``dalpha_j``, ``dbeta_j``) while the palm covers the rest of its path. A first-order gradient
climbed from the straight open pose cannot do this: curling a straight finger lifts its tip only to second
order, so the gradient reads "toward the object" while the palm's descent takes the fingertip to the
table. ``W`` is the scene's velocity map with the palm plane added as a solid. (The MED'13 and IROS'13
versions print (6)-(7) with opposite signs on gradients taken along opposite motions; both mean closing.)
"""

from __future__ import annotations

import numpy as np

from fm2gym.hand import HandSpec

__all__ = ["opening_step", "closing_target", "interpolate", "is_open"]


def _toward(current, target, rate):
    return current + np.clip(target - current, -rate, rate)


def opening_step(spec: HandSpec, angles: np.ndarray, w_leader: float, rate: float) -> np.ndarray:
    """One step of eqs. (4)-(5): the hand opens as ``W`` at the leader grows; (F, 3) angles in radians."""
    q = np.array(angles, dtype=float)
    open_ = spec.open_angles()
    alpha_limit = spec.upper()[:, 2]
    alpha_target = np.minimum(q[:, 2], open_[:, 2] + (1.0 - w_leader) * (alpha_limit - open_[:, 2]))
    beta_target = np.where(q[:, 1] <= open_[:, 1], np.maximum(q[:, 1], w_leader * open_[:, 1]), open_[:, 1])
    q[:, 2] = _toward(q[:, 2], alpha_target, rate)
    q[:, 1] = _toward(q[:, 1], beta_target, rate)
    q[:, 0] = _toward(q[:, 0], open_[:, 0], rate)
    return q


def is_open(spec: HandSpec, angles: np.ndarray, tol: float) -> bool:
    """Whether every angle is within ``tol`` (rad) of the open configuration."""
    return bool(np.all(np.abs(np.asarray(angles) - spec.open_angles()) <= tol))


def closing_target(spec: HandSpec, targets, retreats, tip_velocity, reach: float = 0.04, samples: int = 9):
    """Angles (..., F, 3) that put each fingertip at its first local maximum of ``W`` on a ray leaving its
    contact target: the first of the retreat directions on which the finger reaches any point.

    ``targets`` is (F, 3), or (H, F, 3) for H palm poses at once, and ``retreats`` (F, R, 3) unit directions
    in order of preference, in the palm frame; ``tip_velocity`` gives ``W`` at (H, F, R, samples - 1, 3)
    palm-frame points (H = 1 for a single pose). The contact itself is not a candidate (the approach must not
    touch); a finger that reaches no candidate keeps its open angles.
    """
    targets = np.asarray(targets, dtype=float)
    single = targets.ndim == 2
    t = targets[None] if single else targets  # (H, F, 3)
    retreats = np.asarray(retreats, dtype=float)
    d = np.linspace(0.0, reach, samples)[1:]
    n_h, n_f, n_r = len(t), t.shape[1], retreats.shape[1]
    out = np.tile(spec.open_angles(), (n_h, 1, 1))
    pts = t[:, :, None, None, :] + d[None, None, None, :, None] * retreats[None, :, :, None, :]  # (H, F, R, S, 3)
    w_all = tip_velocity(pts)
    for f in range(n_f):
        ok, angles = spec.reachable(f, pts[:, f].reshape(-1, 3))
        ok, angles = ok.reshape(n_h, n_r, len(d)), angles.reshape(n_h, n_r, len(d), 3)
        for k in range(n_h):
            for r in range(n_r):
                w = w_all[k, f, r]
                best = None  # (W, angles) of the last reachable point while W rises
                for j in range(len(d)):
                    if best is not None and w[j] <= best[0] + 1e-12:
                        break  # W stopped rising: the local maximum is behind
                    if ok[k, r, j]:
                        best = (w[j], angles[k, r, j])
                if best is not None:
                    out[k, f] = best[1]
                    break
    return out[0] if single else out


def interpolate(start: np.ndarray, target: np.ndarray, fraction: float) -> np.ndarray:
    """Angles a ``fraction`` in [0, 1] of the way from ``start`` to ``target`` (the equal steps dt_j)."""
    return start + (target - start) * float(np.clip(fraction, 0.0, 1.0))
