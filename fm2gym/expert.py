"""The scripted expert: the FM2 planner's plan, tracked in physics, as an SB3-style policy.

``FM2Expert(env).predict(observation, state=None, episode_start=None, deterministic=True)`` returns the
action that takes the environment's commanded palm and joint targets to the plan's next step, so
``stable_baselines3.common.evaluation.evaluate_policy`` and vectorised environments work with it. The plan is
the environment's ``env.plan``, made on the episode's first action; when the palm drifts more than ``replan_distance``
from it during the approach, the expert replans from where the hand is. After the plan's last step it
presses the fingertips into their contacts along the contact normals, ``grasp_squeeze`` metres: pressed
harder, a finger's distal phalanx, which lies beside the fingertip, touches the object too and the grasp is no
longer a precision grasp (docs/physics.md); a fingertip still off the object then (the object moved as the others
arrived) reaches on, ``squeeze_step`` metres a step while it is off, up to ``max_squeeze``. The grasp task's episode
ends there. In the ``approach_grasp`` task, once every fingertip has touched the object for ``touch_steps`` steps
(the observation's contact flags), it presses on, ``squeeze_step`` metres a step, to ``squeeze`` metres (so the grip
holds), waits until ``settle`` steps after the plan's end, then lifts the palm ``lift`` metres, ``lift_step`` metres
a step, closed-loop: each time the object falls ``slip`` metres further behind the palm it presses the fingertips
``squeeze_step`` deeper, up to ``max_squeeze``; then it holds. Where the environment could make no whole plan
(``env.plan`` is None and ``env.plan_error`` says why: rare, a fingertip path walled off by clutter), the expert
holds the hand still for the episode and warns once.

By default the expert keeps its own record of the targets it has commanded. With ``follow_targets=True`` it
reads the environment's targets at every step instead, so that it can be asked for an action from states
another policy led to (DAgger's labels, :mod:`fm2gym.baselines.dagger`): its action is then always the step
from the targets the environment holds toward the plan's.

What it reads of the environment is one public view, ``env.expert_view()`` (one call a step, also to a
VecEnv's worker), and the plan when a new episode starts; it reaches the plan's targets by inverting the
env's own :class:`~fm2gym.actions.ActionModel`, and replans with the plan's (the env's) planner settings.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from fm2gym import fm2
from fm2gym.actions import ActionModel
from fm2gym.planner import GraspPlanningError, Plan, plan_grasp

if TYPE_CHECKING:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecEnv

__all__ = ["FM2Expert", "run_episode"]


def run_episode(
    env: gym.Env, policy: Any, seed: int, render_every: int = 0
) -> tuple[dict, int, float, list[np.ndarray]]:
    """One episode of ``policy`` (anything with SB3's ``predict``) in a Gymnasium ``env`` from ``seed``.

    Returns ``(last info, steps, summed reward, frames)``; ``frames`` holds ``env.render()`` every
    ``render_every`` steps (none when 0).
    """
    obs, info = env.reset(seed=seed)
    steps, total, frames, done = 0, 0.0, [], False
    while not done:
        if render_every and steps % render_every == 0:
            frames.append(env.render())
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        steps, total = steps + 1, total + float(reward)
        done = terminated or truncated
    return info, steps, total, frames


@dataclasses.dataclass
class _Track:
    """What the expert follows in one environment: its plan and the targets it has commanded."""

    plan_id: int
    plan: Plan | None  # None where the environment could make no whole plan
    offset: int  # plan step of the episode's first step (the grasp task starts at the grasp phase)
    palm_target: np.ndarray
    joint_targets: np.ndarray
    part: str  # the task's plan_part and lifts (fm2gym.envs.tasks.Task), read once per episode
    lifts: bool
    actions: ActionModel  # the environment's action scaling, inverted to reach the plan's targets
    layout: dict[str, slice]  # the environment's observation layout (``obs_layout``)
    depth: float = 0.0  # how far (m) the fingertips are pressed into their contacts
    squeeze: tuple[np.ndarray, np.ndarray] | None = None  # (depths, joint targets) last computed
    presses: tuple[Plan, list] | None = None  # (plan, FM2Expert._presses of it): the squeeze's directions
    lifted: float = 0.0  # how far (m) the palm target has been raised above the pre-grasp pose
    object_start: np.ndarray | None = None  # the object's position (m) when the squeeze began
    lag: float = 0.0  # how far (m) the object had fallen behind the palm when the grip last tightened
    touched: int = 0  # consecutive steps with every fingertip on the object, since the plan's end
    reach: np.ndarray | None = None  # (F,) how much further (m) each fingertip presses, having not touched


class FM2Expert:
    """Tracks the FM2 plan of each environment in ``env`` (a Gymnasium env or an SB3 VecEnv)."""

    def __init__(
        self,
        env: gym.Env | VecEnv,
        replan_distance: float = 0.02,
        squeeze: float = 0.004,
        grasp_squeeze: float = 0.0005,
        max_squeeze: float = 0.012,
        squeeze_step: float = 0.0005,
        slip: float = 0.003,
        lift: float = 0.08,
        lift_step: float = 0.0005,
        settle: int = 15,
        touch_steps: int = 2,
        follow_targets: bool = False,
    ):
        self.env = env
        self.replan_distance, self.squeeze, self.lift = float(replan_distance), float(squeeze), float(lift)
        self.max_squeeze, self.squeeze_step, self.slip = float(max_squeeze), float(squeeze_step), float(slip)
        self.grasp_squeeze = float(grasp_squeeze)
        self.lift_step, self.settle, self.touch_steps = float(lift_step), int(settle), int(touch_steps)
        self.follow_targets = bool(follow_targets)
        self._tracks: dict[int, _Track] = {}
        self.replans = 0

    # --- access to the environments, single or vectorised --------------------------------------------------
    # The env's public view (FM2GraspEnv.expert_view), one call a step, through wrappers and VecEnv workers;
    # the plan itself only when a new episode has one.
    def _view(self, i: int) -> dict:
        if hasattr(self.env, "env_method"):  # an SB3 VecEnv
            return self.env.env_method("expert_view", indices=[i])[0]
        return self.env.unwrapped.expert_view()

    def _plan(self, i: int):
        if hasattr(self.env, "get_attr"):
            return self.env.get_attr("plan", indices=[i])[0]
        return self.env.unwrapped.plan

    def _n_envs(self) -> int:
        return getattr(self.env, "num_envs", 1)

    # --- the policy ------------------------------------------------------------------------------------------
    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3's policy interface; returns (actions, state). Deterministic whatever ``deterministic`` says."""
        obs = observation["observation"]
        batched = np.ndim(obs) == 2
        obs_b = np.atleast_2d(obs)
        actions = np.stack([self._act(i, obs_b[i]) for i in range(len(obs_b))]).astype(np.float32)
        return (actions if batched else actions[0]), state

    def _track(self, i: int, view: dict) -> _Track:
        tr = self._tracks.get(i)
        if tr is None or tr.plan_id != view["plan_id"]:
            plan = self._plan(i)
            part, lifts = view["plan_part"], view["lifts"]
            if plan is None:
                warnings.warn(
                    f"no plan for this episode ({view['plan_error']}): the expert holds the hand still",
                    stacklevel=3,
                )
            offset = int(np.nonzero(plan.phase != "grasp")[0][-1]) if part == "grasp" and plan is not None else 0
            tr = _Track(
                view["plan_id"],
                plan,
                offset,
                view["palm_target"],
                view["joint_targets"],
                part,
                lifts,
                view["action_model"],
                view["obs_layout"],
                depth=self.grasp_squeeze,
            )
            self._tracks[i] = tr
        return tr

    def _act(self, i: int, obs: np.ndarray) -> np.ndarray:
        view = self._view(i)
        tr = self._track(i, view)
        if self.follow_targets:  # another policy may have moved them since this one's last action
            tr.palm_target, tr.joint_targets = view["palm_target"], view["joint_targets"]
        part = tr.part
        if tr.plan is None:  # nothing to follow: the targets stay where they are
            return np.zeros(tr.actions.size)
        step_count = view["step_count"]
        k = step_count + tr.offset
        plan = tr.plan
        layout = tr.layout
        palm_now = obs[layout["palm_position"]].astype(float)
        spec = plan.scene.hand
        n = spec.n_fingers
        q_now = obs[layout["joint_angles"]].reshape(n, 3).astype(float)
        if part != "grasp" and k < plan.n_steps and plan.phase[min(k, plan.n_steps - 1)] != "grasp":
            if np.linalg.norm(palm_now - plan.palm_positions[k]) > self.replan_distance:
                tr = self._replan(tr, palm_now, q_now, step_count)
                plan, k = tr.plan, step_count + tr.offset
        # The approach task ends at the pre-grasp pose: its plan stops where the grasp phase would start.
        end = int(np.nonzero(plan.phase != "grasp")[0][-1]) + 1 if part == "approach" else plan.n_steps
        if k + 1 < end:
            palm_goal, q_goal = plan.palm_positions[k + 1], plan.angles[k + 1]
        elif part == "approach":
            palm_goal, q_goal = plan.pregrasp, plan.angles[end - 1]
        else:
            after = k + 1 - plan.n_steps
            object_now = obs[layout["object_position"]].astype(float)
            if tr.object_start is None:
                tr.object_start = object_now  # where the object is when the squeeze begins: the lift's reference
            if tr.lifts:
                all_on = bool(np.all(obs[layout["tip_contacts"]] > 0.5))
                tr.touched = tr.touched + 1 if all_on else 0
                if tr.touched >= self.touch_steps or tr.depth > self.grasp_squeeze:
                    tr.depth = min(tr.depth + self.squeeze_step, max(tr.depth, self.squeeze))
                if after > self.settle and tr.depth >= self.squeeze:
                    self._lift(tr, palm_now, object_now)
            # A fingertip still off the object (it moved as the others arrived) reaches on toward its contact.
            off = obs[layout["tip_contacts"]] < 0.5
            if tr.reach is None:
                tr.reach = np.zeros(n)
            tr.reach = np.where(off, np.minimum(tr.reach + self.squeeze_step, self.max_squeeze), tr.reach)
            depth = tr.depth + tr.reach
            if tr.presses is None or tr.presses[0] is not plan:
                tr.presses = (plan, self._presses(plan))
            if tr.squeeze is None or not np.array_equal(tr.squeeze[0], depth):
                tr.squeeze = (depth, self._squeezed(plan, depth, tr.presses[1]))
            q_goal = tr.squeeze[1]
            palm_goal = plan.pregrasp - plan.palm_rotation[:, 2] * tr.lifted
        action, tr.palm_target, tr.joint_targets = tr.actions.action_for(
            tr.palm_target, tr.joint_targets, palm_goal, q_goal
        )
        return action

    def _lift(self, tr: _Track, palm_now: np.ndarray, object_now: np.ndarray):
        """One step of the closed-loop lift: raise the palm target ``lift_step`` while the object follows the
        palm; each time it slips ``slip`` metres further behind, press the fingertips ``squeeze_step`` deeper
        (up to ``max_squeeze``)."""
        up = -tr.plan.palm_rotation[:, 2]
        palm_rise = float((palm_now - tr.plan.pregrasp) @ up)
        object_rise = float((object_now - tr.object_start) @ up)
        lag = palm_rise - object_rise
        if lag - tr.lag > self.slip:  # slipped since the grip last tightened: tighten, and accept this lag
            tr.depth = min(tr.depth + self.squeeze_step, self.max_squeeze)
            tr.lag = lag
        tr.lifted = min(tr.lifted + self.lift_step, self.lift)

    def _squeezed(self, plan: Plan, depth, presses: list | None = None) -> np.ndarray:
        """Joint targets that press each fingertip ``depth`` metres (one value, or one per finger) into its
        contact along the contact normal; ``presses`` are :meth:`_presses` of ``plan``, made here if not given.

        The position-controlled joints act as springs (torque ~ target - angle), so the offset is taken along
        the Jacobian's transpose, ``dq ~ J^T n``: the spring torques then make a fingertip force along the
        normal ``n`` whatever the finger's pose, scaled so that the free fingertip would move ``depth``.
        (Targets from inverse kinematics, ``dq = J^-1 n depth``, would press along ``J^-T J^-1 n`` instead,
        far from the normal on a nearly straight thumb, whose Jacobian is ill-conditioned: docs/notes.md.)"""
        spec = plan.scene.hand
        q0 = plan.angles[-1]
        out = q0.copy()
        depth = np.broadcast_to(np.asarray(depth, dtype=float), (spec.n_fingers,))
        for f, (push, moved) in enumerate(presses if presses is not None else self._presses(plan)):
            if moved > 1e-12:
                out[f] = q0[f] + depth[f] * push / moved
        return np.clip(out, spec.lower(), spec.upper())

    @staticmethod
    def _presses(plan: Plan) -> list[tuple[np.ndarray, float]]:
        """Per finger, at the plan's last pose, the joint offset ``J^T n`` along which its fingertip presses on
        its contact normal ``n`` and how far (m) that offset moves the free fingertip: made once a plan."""
        spec = plan.scene.hand
        q0 = plan.angles[-1]
        h = 1e-6
        tips = spec.fingertips(q0, plan.pregrasp, plan.palm_rotation)
        out = []
        for f in range(spec.n_fingers):
            jac = np.empty((3, 3))
            for j in range(3):
                q = q0.copy()
                q[f, j] += h
                jac[:, j] = (spec.fingertips(q, plan.pregrasp, plan.palm_rotation)[f] - tips[f]) / h
            push = jac.T @ plan.normals[f]
            out.append((push, np.linalg.norm(jac @ push)))
        return out

    def _replan(self, tr: _Track, palm_now, q_now, step_count: int) -> _Track:
        spec = tr.plan.scene.hand
        q = np.clip(q_now, spec.lower(), spec.upper())
        scene = dataclasses.replace(tr.plan.scene, palm_start=tuple(palm_now), start_angles=tuple(map(tuple, q)))
        try:
            plan = plan_grasp(scene, tr.plan.config)  # the environment's planner settings
        except (fm2.NoPathError, GraspPlanningError):
            return tr  # keep following the old plan
        self.replans += 1
        # The new plan's step 0 is now: shift it so the env's step counter indexes it.
        tr.plan, tr.offset = plan, -step_count
        return tr
