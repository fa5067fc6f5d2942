"""The hand's action model: how an action moves the palm's and the joints' targets, and its inverse.

The environments apply it (:meth:`ActionModel.apply`) and the FM2 expert inverts it
(:meth:`ActionModel.action_for`), so the two can never disagree on the scaling. Pure NumPy: the planning
side may use it without Gymnasium or PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["ActionModel"]


@dataclass(frozen=True, eq=False)
class ActionModel:
    """Actions in [-1, 1]: when ``moves_palm``, first the palm's velocity in the world in units of
    ``palm_speed`` (m/s) over a control step of ``dt`` s, then per finger the change of the (gamma, beta,
    alpha) joint targets in units of ``joint_step`` (rad), the targets kept within ``lower`` and ``upper``
    (F, 3; rad)."""

    moves_palm: bool
    palm_speed: float
    joint_step: float
    dt: float
    lower: np.ndarray
    upper: np.ndarray

    @property
    def size(self) -> int:
        return (3 if self.moves_palm else 0) + self.lower.size

    def apply(
        self, palm_target: np.ndarray, joint_targets: np.ndarray, action: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """The targets after ``action`` (clipped to [-1, 1] first): palm (3,; m) and joints (F, 3; rad)."""
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        if self.moves_palm:
            palm_target = palm_target + a[:3] * self.palm_speed * self.dt
            a = a[3:]
        joints = np.clip(joint_targets + a.reshape(-1, 3) * self.joint_step, self.lower, self.upper)
        return palm_target, joints

    def action_for(
        self, palm_target: np.ndarray, joint_targets: np.ndarray, palm_goal: np.ndarray, joint_goal: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The action that brings the targets as near ``palm_goal`` and ``joint_goal`` as one step can, with
        the targets it leaves: (action, palm target, joint targets)."""
        palm_a = np.clip((palm_goal - palm_target) / (self.palm_speed * self.dt), -1, 1)
        joint_a = np.clip((joint_goal - joint_targets) / self.joint_step, -1, 1)
        palm = palm_target + palm_a * self.palm_speed * self.dt
        joints = np.clip(joint_targets + joint_a * self.joint_step, self.lower, self.upper)
        action = np.concatenate([palm_a, joint_a.ravel()]) if self.moves_palm else joint_a.ravel()
        return action, palm, joints
