"""The hand as an agent drives it (panda-gym's Robot): its action space, its action, what it senses.

:class:`HandRobot` owns the physics world (:class:`fm2gym.sim.World`) and the targets the actions move
(:class:`fm2gym.actions.ActionModel`); the environment composes it with a task and the FM2 fields.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from fm2gym.actions import ActionModel
from fm2gym.hand import HandSpec
from fm2gym.sim import World

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fm2gym.scene import Scene

__all__ = ["HandRobot"]


class HandRobot:
    """The hand in physics: ``set_action`` moves its palm and joint targets and runs one control step;
    ``get_obs`` reads the hand, the object and the contacts once a step."""

    def __init__(self, hand: HandSpec, moves_palm: bool, palm_speed: float, joint_step: float, gui: bool = False):
        self.hand = hand
        self.world = World(hand, gui=gui)
        self.dt = self.world.dt
        #: How an action moves the targets (and, inverted, which action reaches a target): one model for the
        #: env and the FM2 expert.
        self.action_model = ActionModel(moves_palm, palm_speed, joint_step, self.dt, hand.lower(), hand.upper())
        self.action_space = spaces.Box(-1.0, 1.0, (self.action_model.size,), np.float32)
        self.palm_target, self.joint_targets = np.zeros(3), hand.open_angles()  # set at each reset

    def reset(self, scene: Scene, palm_rotation: np.ndarray, palm_position: ArrayLike, angles: ArrayLike) -> None:
        """Build ``scene`` with the hand at rest at ``palm_position`` (m) and ``angles`` (F, 3; rad)."""
        self.world.build(scene, palm_rotation, palm_position, angles)
        self.palm_target = np.array(palm_position, dtype=float)
        self.joint_targets = np.array(angles, dtype=float)

    def set_action(self, action: ArrayLike) -> None:
        """Move the targets by ``action`` (clipped to [-1, 1]), command them and run one control step."""
        self.palm_target, self.joint_targets = self.action_model.apply(self.palm_target, self.joint_targets, action)
        self.world.command(self.palm_target, self.joint_targets)
        self.world.step()

    def get_obs(self) -> dict:
        """This step's palm pose, joint angles and velocities (F, 3), fingertip centres (F, 3), the object's
        pose and the hand's contacts (:class:`fm2gym.sim.Contact`)."""
        w = self.world
        palm, quat = w.palm_pose()
        q, dq = w.joint_state()
        tips = w.fingertips()
        obj_pos, obj_quat = w.object_pose()
        return {
            "palm_position": palm,
            "palm_quaternion": quat,
            "joint_angles": q,
            "joint_velocities": dq,
            "fingertips": tips,
            "object_position": obj_pos,
            "object_quaternion": obj_quat,
            "contacts": w.contacts(),
        }

    def close(self) -> None:
        self.world.close()
