"""The rewards of the fm2gym environments, one class each, batched as goal-conditioned rewards are (HER).

A reward is called with a batch of achieved and desired goals (B, G; m), the matching ``info`` dicts and a
:class:`RewardContext` (the env's thresholds, the task's kind of goal, and the episode's goal and FM2 fields),
and returns (B,) rewards. It declares the ``info`` keys it reads (:attr:`Reward.info_keys`), so that a buffer
that keeps too few (SB3's ``HerReplayBuffer`` without ``copy_info_dict``) is named, not silently wrong.

Each released version of a reward is its own class, and :data:`REWARDS` maps each ``reward_type=`` name to
its classes by env version. A new reward is a subclass of :class:`Reward`, passed as ``reward_type=`` or
entered in :data:`REWARDS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fm2gym.fields import EpisodeFields

__all__ = [
    "Reward",
    "RewardContext",
    "Sparse",
    "SparseV0",
    "Dense",
    "DenseV0",
    "FM2Shaped",
    "FM2ShapedV0",
    "LiftSparse",
    "LiftDense",
    "FM2ShapedLift",
    "REWARDS",
    "CONTACT_INFO_KEYS",
    "REWARD_INFO_KEYS",
    "goal_distances",
]

#: The contacts a step's ``info`` reports: fingertips on the object, another link on it, the hand on
#: anything else.
CONTACT_INFO_KEYS = ("tip_contacts", "other_contact", "collision")


@dataclass(frozen=True)
class RewardContext:
    """What a reward reads besides the goals and infos: ``distance_threshold`` (m), the hand's
    ``n_fingers``, the task's ``tip_goals`` / ``palm_goal`` (:class:`fm2gym.envs.tasks.Task`), the agent's
    discount ``gamma``; the episode's desired ``goal`` and FM2 ``fields`` (None before a reset, or
    without fields); and the height (m) the task lifts the object to (``lift_height``, its ``LIFT_HEIGHT``)."""

    distance_threshold: float
    n_fingers: int
    tip_goals: bool
    palm_goal: bool
    gamma: float
    goal: np.ndarray | None = None
    fields: EpisodeFields | None = None
    lift_height: float = 0.05


def goal_distances(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """Each 3-D goal's distance (m) in a batch of concatenated goals (B, 3k): (B, k)."""
    return np.linalg.norm((achieved - desired).reshape(len(achieved), -1, 3), axis=-1)


def contact_terms(infos: Sequence[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The infos' fingertips on the object (float), another link on it and a collision (bool), (B,) each."""
    touch = np.array([i["tip_contacts"] for i in infos], dtype=float)
    other = np.array([i["other_contact"] for i in infos], dtype=bool)
    hit = np.array([i["collision"] for i in infos], dtype=bool)
    return touch, other, hit


class Reward:
    """A reward's interface: ``name`` (its ``reward_type=`` value), ``id_suffix`` (the registered ids' name
    part: ``""`` for ``fm2gym/Grasp-v1``, ``"Dense"`` for ``fm2gym/GraspDense-v1``; None when it has no
    ids of its own), ``info_keys`` (what it reads of each info)."""

    name = "reward"
    id_suffix: str | None = None
    info_keys: tuple[str, ...] = ()

    def check_infos(self, infos: Sequence[dict]) -> None:
        """Raise ``ValueError`` naming the keys of :attr:`info_keys` that some info lacks."""
        missing = [k for k in self.info_keys if any(k not in i for i in infos)]
        if missing:  # e.g. SB3's HerReplayBuffer without copy_info_dict=True passes empty infos
            raise ValueError(
                f"reward_type={self.name!r} needs {missing} in every info passed to compute_reward (with "
                "SB3's HerReplayBuffer, set replay_buffer_kwargs copy_info_dict=True)"
            )

    def __call__(
        self, achieved: np.ndarray, desired: np.ndarray, infos: Sequence[dict], ctx: RewardContext
    ) -> np.ndarray:
        """The (B,) rewards of goals ``achieved`` and ``desired`` (B, G; float64, m) with their infos."""
        raise NotImplementedError


class SparseV0(Reward):
    """0 when every achieved goal is within ``distance_threshold`` of its desired goal, else -1."""

    name = "sparse"
    id_suffix = ""

    def reached(self, achieved, desired, infos, ctx) -> np.ndarray:
        """Whether each goal of the batch is reached (B,)."""
        return np.all(goal_distances(achieved, desired) <= ctx.distance_threshold, axis=1)

    def __call__(self, achieved, desired, infos, ctx):
        return self.reached(achieved, desired, infos, ctx).astype(float) - 1.0


class Sparse(SparseV0):
    """Version 1 of :class:`SparseV0`: the goal is reached only touching as the task's success asks (every
    fingertip on the object and no other link on it; approaching, nothing at all)."""

    info_keys = CONTACT_INFO_KEYS

    def reached(self, achieved, desired, infos, ctx):
        reached = super().reached(achieved, desired, infos, ctx)
        touch, other, hit = contact_terms(infos)
        if ctx.tip_goals:
            return reached & (touch == ctx.n_fingers) & ~other
        return reached & (touch == 0) & ~other & ~hit


class DenseV0(Reward):
    """Minus the summed goal distances (m), minus 0.5 when another link touches the object and 0.5 when the
    hand touches the table or an obstacle, plus 0.1 per fingertip touching the object."""

    name = "dense"
    id_suffix = "Dense"
    info_keys = CONTACT_INFO_KEYS

    def contact(self, touch: np.ndarray, ctx: RewardContext) -> np.ndarray:
        """The contact term of each step, from its fingertips on the object."""
        return 0.1 * touch

    def __call__(self, achieved, desired, infos, ctx):
        touch, other, hit = contact_terms(infos)
        d = goal_distances(achieved, desired)
        return -d.sum(axis=1) + self.contact(touch, ctx) - 0.5 * other - 0.5 * hit


class Dense(DenseV0):
    """Version 1 of :class:`DenseV0`: the contact term is a penalty, minus 0.1 per fingertip not touching the
    object (approaching: per fingertip touching it), so that no step's reward is above 0."""

    def contact(self, touch, ctx):
        if ctx.tip_goals:
            return -0.1 * (ctx.n_fingers - touch)
        return -0.1 * touch  # approaching, a fingertip on the object is a contact the task forbids


class FM2ShapedV0(Reward):
    """The sparse reward plus potential-based shaping ``gamma * Phi(s') - Phi(s)``, ``Phi`` minus the summed
    FM2 arrival times (s) of the achieved goals to the episode's desired ones (the Euclidean distance, m, for
    other goals, as HER relabels them)."""

    name = "fm2"
    sparse: type[SparseV0] = SparseV0

    @property
    def info_keys(self) -> tuple[str, ...]:
        return ("prev_achieved_goal",) + self.sparse.info_keys

    def __call__(self, achieved, desired, infos, ctx):
        sparse = self.sparse()(achieved, desired, infos, ctx)
        prev = np.array([i["prev_achieved_goal"] for i in infos], dtype=float)
        return sparse + ctx.gamma * potential(achieved, desired, ctx) - potential(prev, desired, ctx)


class FM2Shaped(FM2ShapedV0):
    """Version 1 of :class:`FM2ShapedV0`: shaping on version 1's sparse reward (:class:`Sparse`)."""

    sparse = Sparse


class LiftSparse(Reward):
    """Version 3's sparse reward, for ``approach_grasp``: 0 exactly on the steps that succeed (the object held
    up after a precision grasp: ``info["is_success"]``), else -1, whatever the goals (so HER's relabelled goals
    change nothing: docs/versions.md)."""

    name = "sparse"
    id_suffix = ""
    info_keys = ("is_success",)

    def __call__(self, achieved, desired, infos, ctx):
        return np.array([i["is_success"] for i in infos], dtype=float) - 1.0


class LiftDense(Dense):
    """Version 3's dense reward, for ``approach_grasp``: staged, rising through the approach, the grasp and
    the lift. Until a precision grasp has been made, version 1's dense reward less 1 (at most -1); from then
    on, -1 plus, while the hand touches the object, its height above its start as a fraction of the lift's
    (m / m, at most 1), less 0.5 while the hand touches the table or an obstacle. No step earns above 0."""

    info_keys = CONTACT_INFO_KEYS + ("grasped_once", "lift_height")

    def __call__(self, achieved, desired, infos, ctx):
        grasping = super().__call__(achieved, desired, infos, ctx) - 1.0
        once = np.array([i["grasped_once"] for i in infos], dtype=bool)
        height = np.array([i["lift_height"] for i in infos], dtype=float)
        touch, other, hit = contact_terms(infos)
        held = (touch > 0) | other  # the object in the hand, whichever links hold it
        lifting = -1.0 + held * np.clip(height / ctx.lift_height, 0.0, 1.0) - 0.5 * hit
        return np.where(once, lifting, grasping)


class FM2ShapedLift(FM2ShapedV0):
    """Version 3's "fm2" reward, for ``approach_grasp``: shaping on :class:`LiftSparse`."""

    sparse = LiftSparse


def potential(achieved: np.ndarray, desired: np.ndarray, ctx: RewardContext) -> np.ndarray:
    """Minus the summed FM2 arrival times of the achieved goals to the desired ones, (B,) (see FM2ShapedV0)."""
    if ctx.goal is None:
        raise RuntimeError("the fm2 reward's potential needs the episode's goal: call reset() before compute_reward()")
    out = np.empty(len(achieved))
    goal, f = ctx.goal, ctx.fields
    own = np.all(np.isclose(desired, goal[None], atol=1e-6), axis=1)
    for b in range(len(achieved)):
        pts = achieved[b].reshape(-1, 3)
        if own[b] and f is not None:
            if ctx.palm_goal:
                out[b] = -f.palm(pts)[0, 4]
            else:
                out[b] = -f.tip_arrivals(pts)[:, 0].sum()
        else:
            out[b] = -np.linalg.norm(pts - desired[b].reshape(-1, 3), axis=1).sum()
    return out


#: The rewards by their ``reward_type=`` value, then by env version: each version's class.
REWARDS: dict[str, dict[int, type[Reward]]] = {
    "sparse": {0: SparseV0, 1: Sparse, 2: Sparse, 3: LiftSparse},
    "dense": {0: DenseV0, 1: Dense, 2: Dense, 3: LiftDense},
    "fm2": {0: FM2ShapedV0, 1: FM2Shaped, 2: FM2Shaped, 3: FM2ShapedLift},
}


#: What every env's ``info`` carries for the rewards besides the goals (HER's buffer and the demonstrations
#: keep them, and a reward's own :attr:`Reward.info_keys` beside them).
REWARD_INFO_KEYS = CONTACT_INFO_KEYS + ("prev_achieved_goal",)
