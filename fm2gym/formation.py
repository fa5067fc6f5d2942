"""The formation laws of the approach phase (the paper's eqs. 4-7): how the followers (the finger joints)
move as the leader (the palm centre) follows its FM2 path, driven by the velocity map ``W``.

The laws' map
-------------
``W`` is the grey level of one velocity map, :func:`laws_map`: the distance from a point to the nearest
solid of the scene *or wall of the environment* (the floor and four sides of the approach grid's box; the
space above the hand is open), over a saturation ``s`` (``PlannerConfig.laws_saturation``, 0.15 m, longer
than the hand's 0.1 m reach), capped at 1::

    W(x) = min(1, D(x) / s),     D(x) = min(distance to the solids, distance to the environment's walls)

The paper makes its map from "all the obstacles and walls" as wave sources and normalises it to [0, 1];
its hand starts at the environment's border, so ``W`` at the leader first rises (the opening, its Fig. 5's
blue ellipse) and falls once the object is nearer than any wall (the closing, the green ellipse). Read
with the walls, the same holds here: the palm starts a hand's width and a margin (0.11 m) inside a side
wall, and ``W`` rises as the palm heads for the middle, above the object. The environment has no ceiling
(why the walls, and why no ceiling: see docs/planner-notes.md, "The laws' map and its walls"). ``W`` is
evaluated exactly at the leader (the scene's analytic distances), not interpolated on the grid.

Opening (eqs. 4-5), while the gradient of ``W`` along the leader's motion is positive or null::

    alpha_i = min(alpha_{i-1}, (1 - W) alpha_limit)                                 (4)
    beta_i  = max(beta_{i-1},  W beta_open)                                          (5)
    |gamma_i - gamma_open| <= (1 - W) |gamma_limit - gamma_open|                     (the same law for gamma)

with the paper's open configuration alpha_open = 0, beta_open = 90 deg, gamma_open = +-10 deg. As printed,
eq. (4) multiplies ``(1 - W)`` by alpha_max = 0, which would snap alpha to 0 at the first step; it is read
with the flexion limit alpha_limit (90 deg) in its place, the form that opens the hand as ``W`` grows, as
eq. (5) does for beta. The paper gives no law for gamma; it follows the same rule.

Closing (eqs. 6-7), from the first step at which the gradient turns negative (the switch)::

    alpha_i = alpha_{i-1} - K1 dW_i                                                  (6)
    beta_i  = beta_{i-1}  + K2 dW_i                                                  (7)

Sign conventions, once: ``dW_i = W(p_i) - W(p_{i-1})`` is the change of the grey level at the leader over
plan step ``i``, the gradient along its motion times the step's length (negative while closing, so eq. 6
raises alpha and eq. 7 lowers beta: both close the finger); ``K1`` and ``K2`` are in radians per unit of
``W``, so a stage over which ``W`` falls by ``dW`` closes alpha by ``K1 dW`` whatever the step length. Each
finger closes until the grey level at its fingertip, on the fingertips' map :func:`tip_map`, stops rising
(the step at which its change turns negative: the local maximum the paper closes toward); it then holds.
Angles stay within the joint limits (a clamp, as a hand's limits are).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from fm2gym import fm2
from fm2gym.hand import HandSpec

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fm2gym.scene import Scene

__all__ = ["laws_map", "tip_map", "opening_step", "closing_step", "tip_past_maximum"]


def laws_map(
    scene: Scene, lower: ArrayLike, upper: ArrayLike, saturation: float, box_walls: bool = True
) -> Callable[[np.ndarray], np.ndarray]:
    """``W`` at points (..., 3) on the laws' map: the distance (m) to the scene's solids (the table and the
    layout's among them) and, with ``box_walls``, to the walls of the box ``lower``-``upper`` (m; its floor and
    four sides, not its top), over ``saturation`` (m), in [0, 1]."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)

    def w(points: ArrayLike) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 3)
        if not box_walls:
            return fm2.grey_level(scene.signed_distance(flat[:, None, :])[:, 0], saturation).reshape(p.shape[:-1])
        # The floor and the four sides; the environment has no ceiling (the space above the hand is open).
        walls = np.minimum((flat - lower).min(axis=1), (upper - flat)[:, :2].min(axis=1))
        # The solids' distances a point at a time (a stack of one-point products): the same rounding however
        # many points are asked for at once, whatever the BLAS kernel.
        d = np.minimum(scene.signed_distance(flat[:, None, :])[:, 0], walls)
        return fm2.grey_level(d, saturation).reshape(p.shape[:-1])

    return w


def tip_map(
    scene: Scene, palm: ArrayLike, rot: ArrayLike, radii: ArrayLike, saturation: float
) -> Callable[[np.ndarray], np.ndarray]:
    """``W`` at fingertips (..., F, 3; world) on the fingertips' map: the distance (m) from each fingertip's
    surface (``radii`` (F,), m) to the scene's solids and to the palm plane of a palm at ``palm`` with
    rotation ``rot``, over ``saturation`` (m), in [0, 1]. ``palm`` may be a stack that broadcasts against the
    fingertips (e.g. (S, 1, 3) for fingertips (S, F, 3): one palm pose per row). Fingertips (K, S, F, 3) are
    K stacks read at once, each with the arithmetic of a call on its (S, F, 3) alone."""
    radii = np.asarray(radii, dtype=float)

    def w(tips: ArrayLike) -> np.ndarray:
        t = np.asarray(tips, dtype=float)
        # One distance query per stack (a BLAS kernel may round a product of more rows otherwise).
        stacks = t.reshape(-1, int(np.prod(t.shape[-3:-1])), 3) if t.ndim >= 4 else t.reshape(1, -1, 3)
        d = scene.signed_distance(stacks).reshape(t.shape[:-1])
        plane = (t - np.asarray(palm, dtype=float)) @ np.asarray(rot)[:, 2]
        return fm2.grey_level(np.minimum(d, plane) - radii, saturation)

    return w


def opening_step(spec: HandSpec, angles: np.ndarray, w_leader: float) -> np.ndarray:
    """One step of eqs. (4)-(5) (and gamma's like law) at grey level ``w_leader``: (F, 3) angles in radians,
    (gamma, beta, alpha) per finger."""
    q = np.array(angles, dtype=float)
    open_ = spec.open_angles()
    lo, hi = spec.lower(), spec.upper()
    w = float(np.clip(w_leader, 0.0, 1.0))
    q[:, 2] = np.minimum(q[:, 2], (1.0 - w) * hi[:, 2])  # (4), alpha_open = 0
    q[:, 1] = np.maximum(q[:, 1], w * open_[:, 1])  # (5)
    g_open = open_[:, 0]
    g_room = (1.0 - w) * np.maximum(hi[:, 0] - g_open, g_open - lo[:, 0])
    q[:, 0] = g_open + np.clip(q[:, 0] - g_open, -g_room, g_room)
    return np.clip(q, lo, hi)


def closing_step(spec: HandSpec, angles: np.ndarray, dw: float, k1: float, k2: float, active: np.ndarray) -> np.ndarray:
    """One step of eqs. (6)-(7): the fingers in ``active`` (F,) move by ``-K1 dw`` in alpha and ``K2 dw`` in
    beta, ``dw`` the change of ``W`` at the leader over the step (see the module's sign conventions)."""
    q = np.array(angles, dtype=float)
    on = np.asarray(active, dtype=bool)
    q[on, 2] -= k1 * dw  # (6)
    q[on, 1] += k2 * dw  # (7)
    return np.clip(q, spec.lower(), spec.upper())


def tip_past_maximum(change: np.ndarray) -> np.ndarray:
    """Whether each fingertip's grey level has reached its local maximum (F,): its change over the step is
    negative, after changes that were positive or null (a finger that was closing stops at the first fall;
    one whose grey level already falls at the switch does not close)."""
    return np.asarray(change) < -1e-12
