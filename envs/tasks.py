"""The tasks of the fm2gym environments: what an episode starts from, what its goals are and when it succeeds.

A task is one class, as panda-gym's are; :class:`~fm2gym.envs.grasp_env.FM2GraspEnv` composes one with the
hand in physics, a reward and the FM2 fields, and never asks which task it has. A task sees the episode only
through a :class:`TaskContext` (read-only: the scene, the plan's first stage, the hand, this step's contacts
and object pose, the tolerances, the control step) and keeps its own episode state (e.g. the lift's counters).
A new task is a subclass of :class:`Task`, passed as ``task=`` (or entered in :data:`TASKS` under its name).

Each released behaviour version of a task is its own class (``ApproachV2`` beside ``Approach``); a released
class is never changed. :data:`TASKS` maps each ``task=`` name to its classes by env version.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fm2gym.contacts import CLOSURE_EPSILON, grasp_quality
from fm2gym.fields import approach_arrival, wave_arrival
from fm2gym.hand import HandSpec
from fm2gym.planner import Pregrasp
from fm2gym.scene import Scene

if TYPE_CHECKING:  # the physics' contact type, for annotations: no PyBullet loaded to name it
    from fm2gym.sim import Contact

__all__ = [
    "Task",
    "TaskContext",
    "Approach",
    "ApproachV2",
    "Grasp",
    "GraspV2",
    "ApproachGrasp",
    "ApproachGraspV2",
    "ApproachGraspV3",
    "TASKS",
    "precision_grasp",
]

#: How high (m) above its start the object is held, and for how long (s), for ``approach_grasp``'s success.
LIFT_HEIGHT, LIFT_HOLD = 0.05, 1.0
#: Below this height (m) above its start, an object that rose has been dropped.
DROP_HEIGHT = 0.01


@dataclass(frozen=True)
class TaskContext:
    """What a task reads of the episode: set at reset (``scene``, ``pregrasp``, ``hand``, ``object_start``,
    tolerances in m, ``dt`` in s) and per step (``contacts``, the hand's :class:`fm2gym.sim.Contact` list, and
    ``object_position``, m; both as the observation read them)."""

    scene: Scene
    pregrasp: Pregrasp
    hand: HandSpec
    object_start: np.ndarray
    palm_tolerance: float
    contact_tolerance: float
    dt: float
    contacts: tuple[Contact, ...] | list[Contact] = ()
    object_position: np.ndarray | None = None
    rng: np.random.Generator | None = None  # the env's generator, for a task's random start (set at reset)


class Task:
    """A task's interface. ``name`` is its option value; ``moves_palm``: whether actions move the palm (the
    first three action values); ``palm_goal``: whether the goal is the palm's position (else the fingertips');
    ``tip_goals``: whether each fingertip has a goal of its own (its FM2 arrival time in the features).
    For a scripted policy (:class:`fm2gym.expert.FM2Expert`): ``plan_part``, the part of the episode's plan
    the task runs ("approach": up to the pre-grasp pose; "grasp": from it; "whole"), and ``lifts``, whether
    the object is to be lifted once grasped. ``contact_tolerance`` and ``distance_threshold`` (m) are its
    defaults of the env options of those names."""

    name = "task"
    moves_palm = True
    palm_goal = False
    tip_goals = True
    plan_part = "whole"
    lifts = False
    contact_tolerance = 0.01
    distance_threshold = 0.01

    def start(self, ctx: TaskContext) -> tuple[np.ndarray, np.ndarray]:
        """The palm position (m) and joint angles (F, 3; rad) the episode starts from."""
        return np.asarray(ctx.scene.palm_start), np.asarray(ctx.scene.start_angles)

    def goal(self, ctx: TaskContext) -> np.ndarray:
        """The desired goal (float64): the fingertips' contact targets unless the palm's is the goal."""
        pre = ctx.pregrasp
        return (pre.pregrasp if self.palm_goal else pre.tip_targets.ravel()).astype(float)

    def reset(self, ctx: TaskContext) -> None:
        """Clear the task's own episode state (none by default)."""

    def palm_arrival(self, ctx: TaskContext) -> np.ndarray:
        """The palm's arrival-time field on the scene grid (s of FM2 travel; unreached cells filled): the
        approach wave's, to its goal above the pre-grasp pose (:func:`fm2gym.fields.wave_arrival`)."""
        return wave_arrival(ctx.pregrasp)

    def success(self, ctx: TaskContext, obs: dict, info: dict) -> bool:
        """Whether the step succeeded; may add the task's own entries to ``info``."""
        raise NotImplementedError


class Approach(Task):
    """Bring the palm to the pre-grasp pose, touching nothing, with every contact reachable by its finger
    (versions 0 and 1)."""

    name = "approach"
    palm_goal = True
    plan_part = "approach"
    tip_goals = False  # the fingertips have no goal of their own while approaching

    def palm_arrival(self, ctx: TaskContext) -> np.ndarray:
        # The wave's time plus the descent's length, which is flat or rising along the descent.
        pre = ctx.pregrasp
        return wave_arrival(pre) + np.linalg.norm(pre.pre_approach - pre.pregrasp)

    def success(self, ctx: TaskContext, obs: dict, info: dict) -> bool:
        pre = ctx.pregrasp
        palm = obs["achieved_goal"].astype(float)
        near = np.linalg.norm(palm - pre.pregrasp) <= ctx.palm_tolerance
        # The fingers' inverse kinematics only once the palm is there (the costliest test, by far).
        return bool(near and not ctx.contacts) and all(
            ctx.hand.inverse(i, t, palm, pre.palm_rotation, closest=False).reachable
            for i, t in enumerate(pre.tip_targets)
        )


class ApproachV2(Approach):
    """Version 2 of :class:`Approach`: the palm's arrival time leads to the pre-grasp pose."""

    def palm_arrival(self, ctx: TaskContext) -> np.ndarray:
        return approach_arrival(ctx.pregrasp)


class Grasp(Task):
    """From the pre-grasp pose, close the fingers into the planned precision grasp (the palm held still)."""

    name = "grasp"
    moves_palm = False
    plan_part = "grasp"

    def start(self, ctx: TaskContext) -> tuple[np.ndarray, np.ndarray]:
        return ctx.pregrasp.pregrasp, ctx.pregrasp.preshape

    def palm_arrival(self, ctx: TaskContext) -> np.ndarray:
        return np.zeros(ctx.pregrasp.grid.shape)  # the palm is held at its goal: T = 0, no descent

    def success(self, ctx: TaskContext, obs: dict, info: dict) -> bool:
        grasped, error, epsilon = precision_grasp(ctx)
        info["grasped"] = grasped
        info["contact_error"], info["epsilon"] = error, epsilon
        return grasped


class GraspV2(Grasp):
    """Version 2 of :class:`Grasp`: a precision grasp that needs closed-loop control. The fingers start from
    the planner's pre-shape jittered by up to :attr:`jitter` (rad, uniform per joint, within the joint
    limits), and each contact must lie within 4 mm of its target (:attr:`contact_tolerance`, near the FM2
    expert's precision; v1's 10 mm let a constant action succeed: docs/versions.md)."""

    jitter = 0.1
    contact_tolerance = 0.004
    distance_threshold = 0.004

    def start(self, ctx: TaskContext) -> tuple[np.ndarray, np.ndarray]:
        palm, q = super().start(ctx)
        noise = ctx.rng.uniform(-self.jitter, self.jitter, np.shape(q))
        return palm, np.clip(q + noise, ctx.hand.lower(), ctx.hand.upper())


class ApproachGrasp(Grasp):
    """Approach, grasp, and lift the object 5 cm, holding it for a second (versions 0 and 1)."""

    name = "approach_grasp"
    moves_palm = True
    plan_part = "whole"
    lifts = True

    def __init__(self):
        self.lift_hold, self.lifted, self.grasped_once = 0, False, False

    def start(self, ctx: TaskContext) -> tuple[np.ndarray, np.ndarray]:
        return Task.start(self, ctx)

    def palm_arrival(self, ctx: TaskContext) -> np.ndarray:
        return Task.palm_arrival(self, ctx)

    def reset(self, ctx: TaskContext) -> None:
        self.lift_hold, self.lifted, self.grasped_once = 0, False, False

    def success(self, ctx: TaskContext, obs: dict, info: dict) -> bool:
        grasped = super().success(ctx, obs, info)
        self.grasped_once = self.grasped_once or grasped
        height = ctx.object_position[2] - ctx.object_start[2]
        self.lifted = self.lifted or height >= LIFT_HEIGHT
        # Held: up in the hand after a precision grasp (which link holds it during the lift is free).
        held = self.grasped_once and any(c.other == "object" for c in ctx.contacts) and height >= LIFT_HEIGHT
        self.lift_hold = self.lift_hold + 1 if held else 0
        info["lift_height"] = float(height)
        info["dropped"] = bool(self.lifted and height < DROP_HEIGHT)
        return self.lift_hold >= int(round(LIFT_HOLD / ctx.dt))


class ApproachGraspV2(ApproachGrasp):
    """Version 2 of :class:`ApproachGrasp`: the palm's arrival time leads to the pre-grasp pose."""

    def palm_arrival(self, ctx: TaskContext) -> np.ndarray:
        return approach_arrival(ctx.pregrasp)


class ApproachGraspV3(ApproachGraspV2):
    """Version 3 of :class:`ApproachGrasp`: its ``info`` also says whether a precision grasp has been made at
    some step (``grasped_once``), which version 3's dense reward reads."""

    def success(self, ctx: TaskContext, obs: dict, info: dict) -> bool:
        done = super().success(ctx, obs, info)
        info["grasped_once"] = bool(self.grasped_once)
        return done


def precision_grasp(ctx: TaskContext, on_object: list[Contact] | None = None) -> tuple[bool, float, float]:
    """Whether the fingertips hold a precision grasp (every fingertip on the object, no other link on it, each
    contact within ``ctx.contact_tolerance`` of its target, force closure); with the largest contact error (m)
    and the Ferrari-Canny epsilon of the measured contacts (inf and 0 until every fingertip touches the
    object). ``on_object``: the hand's contacts with the object (default: this step's)."""
    if on_object is None:
        on_object = [c for c in ctx.contacts if c.other == "object"]
    tip_names = [f"{f.name}_tip" for f in ctx.hand.fingers]
    points, normals = [], []
    for name in tip_names:
        mine = [c for c in on_object if c.link == name]
        if not mine:
            return False, float("inf"), 0.0
        c = max(mine, key=lambda c: c.force)
        points.append(c.position)
        normals.append(-c.normal)  # into the object
    centre = ctx.object_position
    targets = ctx.pregrasp.contacts + (centre - ctx.object_start)  # the contact targets move with the object
    error = float(np.linalg.norm(np.array(points) - targets, axis=1).max())
    epsilon = float(grasp_quality(np.array(points), np.array(normals), centre, ctx.scene.object.friction))
    only_tips = not any(c.link not in tip_names for c in on_object)
    return bool(only_tips and error <= ctx.contact_tolerance and epsilon > CLOSURE_EPSILON), error, epsilon


#: The tasks by their ``task=`` option value, then by env version: each version's class.
TASKS: dict[str, dict[int, type[Task]]] = {
    "approach": {0: Approach, 1: Approach, 2: ApproachV2},
    "grasp": {0: Grasp, 1: Grasp, 2: GraspV2},
    "approach_grasp": {0: ApproachGrasp, 1: ApproachGrasp, 2: ApproachGraspV2, 3: ApproachGraspV3},
}
