"""The tasks of the fm2gym environments: what an episode starts from, what its goals are and when it succeeds.

A task is one class, as panda-gym's are; :class:`~fm2gym.envs.grasp_env.FM2GraspEnv` composes one with the
hand in physics and the FM2 fields, and never asks which task it has. A new task is a subclass of
:class:`Task` and an entry in :data:`TASK_CLASSES` (or an instance passed as ``task=``).

Every method takes the env, whose episode state it reads: ``env.scene`` and ``env.pregrasp`` (the plan's
first stage), ``env.world`` (the physics), and per step the contacts and the object's position
(``env.contacts``, ``env.object_position``) that the observation read.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fm2gym.contacts import CLOSURE_EPSILON, grasp_quality
from fm2gym.fields import approach_arrival, wave_arrival

if TYPE_CHECKING:
    from fm2gym.envs.grasp_env import FM2GraspEnv

    from fm2gym.sim import Contact

__all__ = ["Task", "Approach", "Grasp", "ApproachGrasp", "TASK_CLASSES", "precision_grasp"]


class Task:
    """A task's interface. ``name`` is its option value; ``moves_palm``: whether actions move the palm (the
    first three action values); ``palm_goal``: whether the goal is the palm's position (else the fingertips');
    ``tip_goals``: whether each fingertip has a goal of its own (its FM2 arrival time in the features).
    For a scripted policy (:class:`fm2gym.expert.FM2Expert`): ``plan_part``, the part of the episode's plan
    the task runs ("approach": up to the pre-grasp pose; "grasp": from it; "whole"), and ``lifts``, whether
    the object is to be lifted once grasped."""

    name = "task"
    moves_palm = True
    palm_goal = False
    tip_goals = True
    plan_part = "whole"
    lifts = False

    def start(self, env: FM2GraspEnv) -> tuple[np.ndarray, np.ndarray]:
        """The palm position (m) and joint angles (F, 3; rad) the episode starts from."""
        return np.asarray(env.scene.palm_start), np.asarray(env.scene.start_angles)

    def goal(self, env: FM2GraspEnv) -> np.ndarray:
        """The desired goal (float64): the fingertips' contact targets unless the palm's is the goal."""
        pre = env.pregrasp
        return (pre.pregrasp if self.palm_goal else pre.tip_targets.ravel()).astype(float)

    def reset(self, env: FM2GraspEnv) -> None:
        """Clear the task's own episode state (none by default)."""

    def palm_arrival(self, env: FM2GraspEnv) -> np.ndarray:
        """The palm's arrival-time field on the scene grid (s of FM2 travel; unreached cells filled): from
        version 2, to the pre-grasp pose (:func:`fm2gym.fields.approach_arrival`); before, to the approach
        wave's goal above it (:func:`fm2gym.fields.wave_arrival`)."""
        return approach_arrival(env.pregrasp) if env.version >= 2 else wave_arrival(env.pregrasp)

    def success(self, env: FM2GraspEnv, obs: dict, info: dict) -> bool:
        """Whether the step succeeded; may add the task's own entries to ``info``."""
        raise NotImplementedError


class Approach(Task):
    """Bring the palm to the pre-grasp pose, touching nothing, with every contact reachable by its finger."""

    name = "approach"
    palm_goal = True
    plan_part = "approach"
    tip_goals = False  # the fingertips have no goal of their own while approaching

    def palm_arrival(self, env: FM2GraspEnv) -> np.ndarray:
        if env.version >= 2:
            return super().palm_arrival(env)
        # v0 and v1: the wave's time plus the descent's length, which is flat or rising along the descent.
        pre = env.pregrasp
        return wave_arrival(pre) + np.linalg.norm(pre.pre_approach - pre.pregrasp)

    def success(self, env: FM2GraspEnv, obs: dict, info: dict) -> bool:
        pre = env.pregrasp
        palm = obs["achieved_goal"].astype(float)
        near = np.linalg.norm(palm - pre.pregrasp) <= env.palm_tolerance
        # The fingers' inverse kinematics only once the palm is there (the costliest test, by far).
        return bool(near and not env.contacts) and all(
            env.hand.inverse(i, t, palm, pre.palm_rotation, closest=False).reachable
            for i, t in enumerate(pre.tip_targets)
        )


class Grasp(Task):
    """From the pre-grasp pose, close the fingers into the planned precision grasp (the palm held still)."""

    name = "grasp"
    moves_palm = False
    plan_part = "grasp"

    def start(self, env: FM2GraspEnv) -> tuple[np.ndarray, np.ndarray]:
        return env.pregrasp.pregrasp, env.pregrasp.preshape

    def palm_arrival(self, env: FM2GraspEnv) -> np.ndarray:
        return np.zeros(env.pregrasp.grid.shape)  # the palm is held at its goal: T = 0, no descent

    def success(self, env: FM2GraspEnv, obs: dict, info: dict) -> bool:
        grasped, error, epsilon = precision_grasp(env)
        info["grasped"] = grasped
        info["contact_error"], info["epsilon"] = error, epsilon
        return grasped


class ApproachGrasp(Grasp):
    """Approach, grasp, and lift the object 5 cm, holding it for a second."""

    name = "approach_grasp"
    moves_palm = True
    plan_part = "whole"
    lifts = True

    def start(self, env: FM2GraspEnv) -> tuple[np.ndarray, np.ndarray]:
        return Task.start(self, env)

    def palm_arrival(self, env: FM2GraspEnv) -> np.ndarray:
        return Task.palm_arrival(self, env)

    def reset(self, env: FM2GraspEnv) -> None:
        env.lift_hold, env.lifted, env.grasped_once = 0, False, False

    def success(self, env: FM2GraspEnv, obs: dict, info: dict) -> bool:
        grasped = super().success(env, obs, info)
        env.grasped_once = env.grasped_once or grasped
        height = env.object_position[2] - env.object_start[2]
        env.lifted = env.lifted or height >= 0.05
        # Held: up in the hand after a precision grasp (which link holds it during the lift is free).
        held = env.grasped_once and any(c.other == "object" for c in env.contacts) and height >= 0.05
        env.lift_hold = env.lift_hold + 1 if held else 0
        info["lift_height"] = float(height)
        info["dropped"] = bool(env.lifted and height < 0.01)
        return env.lift_hold >= int(round(1.0 / env.dt))


def precision_grasp(env: FM2GraspEnv, on_object: list[Contact] | None = None) -> tuple[bool, float, float]:
    """Whether the fingertips hold a precision grasp (every fingertip on the object, no other link on it, each
    contact within ``env.contact_tolerance`` of its target, force closure); with the largest contact error (m)
    and the Ferrari-Canny epsilon of the measured contacts (inf and 0 until every fingertip touches the
    object). ``on_object``: the hand's contacts with the object (default: this step's)."""
    if on_object is None:
        on_object = [c for c in env.contacts if c.other == "object"]
    tip_names = [f"{f.name}_tip" for f in env.hand.fingers]
    points, normals = [], []
    for name in tip_names:
        mine = [c for c in on_object if c.link == name]
        if not mine:
            return False, float("inf"), 0.0
        c = max(mine, key=lambda c: c.force)
        points.append(c.position)
        normals.append(-c.normal)  # into the object
    centre = env.object_position
    targets = env.pregrasp.contacts + (centre - env.object_start)  # the contact targets move with the object
    error = float(np.linalg.norm(np.array(points) - targets, axis=1).max())
    epsilon = float(grasp_quality(np.array(points), np.array(normals), centre, env.scene.object.friction))
    only_tips = not any(c.link not in tip_names for c in on_object)
    return bool(only_tips and error <= env.contact_tolerance and epsilon > CLOSURE_EPSILON), error, epsilon


#: The tasks by their ``task=`` option value.
TASK_CLASSES: dict[str, type[Task]] = {t.name: t for t in (Approach, Grasp, ApproachGrasp)}
