"""Extending the env is adding one class or one entry, in one file: here a toy task ("touch the object with the
index fingertip"), a reward ("pay for the index fingertip only") and an observation term (the palm's height
above the table), each defined in this file alone and used without touching an existing class."""

import inspect
import pickle

import gymnasium as gym
import numpy as np
import pytest
from fm2gym.envs.grasp_env import FM2GraspEnv
from fm2gym.envs.observations import ObsTerm
from fm2gym.envs.rewards import REWARDS, Reward, goal_distances
from fm2gym.envs.tasks import Task
from gymnasium.utils.env_checker import check_env


class TouchWithIndex(Task):
    """From the pre-grasp pose, touch the object with the index fingertip; the palm held still."""

    name = "touch_index"
    moves_palm = False

    def start(self, ctx):
        return ctx.pregrasp.pregrasp, ctx.pregrasp.preshape

    def success(self, ctx, obs, info):
        return any(c.link == "index_tip" and c.other == "object" for c in ctx.contacts)


class IndexTipOnly(Reward):
    """Minus the index fingertip's distance (m) to its contact target: the other fingertips earn nothing."""

    name = "index_tip"
    info_keys = ()

    def __call__(self, achieved, desired, infos, ctx):
        return -goal_distances(achieved, desired)[:, 1]  # goals are (thumb, index, middle) fingertips


class WithPalmHeight(FM2GraspEnv):
    """The env with one more observation term: the palm's height (m) above the table top (z = 0)."""

    obs_terms = FM2GraspEnv.obs_terms + (
        ObsTerm("palm_height", lambda hand, patch: 1, lambda v: v.sensed["palm_position"][2:3]),
    )


def _files(*objects) -> set[str]:
    """The source files that define ``objects``: where an extension's code had to go."""
    return {inspect.getsourcefile(o if inspect.isclass(o) or inspect.isfunction(o) else type(o)) for o in objects}


@pytest.mark.filterwarnings("ignore:.*observation space (minimum|maximum) value is:UserWarning")  # unbounded Box
def test_a_toy_task_is_one_class_and_a_registration():
    assert _files(TouchWithIndex) == {__file__}  # one file touched
    gym.register(
        "toy/TouchWithIndex-v0",
        entry_point=FM2GraspEnv,
        max_episode_steps=60,
        kwargs={"task": TouchWithIndex(), "object": "box"},
    )
    env = gym.make("toy/TouchWithIndex-v0")
    try:
        check_env(env.unwrapped, skip_render_check=True)
        obs, info = env.reset(seed=0)
        assert env.action_space.shape == (9,) and not info["is_success"]
        close_index = np.zeros(9, np.float32)
        close_index[3 + 2] = 0.3  # the index finger's alpha: flex it toward the object
        for _ in range(60):
            obs, reward, terminated, truncated, info = env.step(close_index)
            if terminated or truncated:
                break
        assert terminated and info["is_success"]
        clone = pickle.loads(pickle.dumps(env.unwrapped))  # EzPickle: the task travels with the options
        assert clone.task == "touch_index"
        clone.close()
    finally:
        env.close()
        gym.registry.pop("toy/TouchWithIndex-v0")


def test_a_new_reward_is_one_class_by_instance_or_by_registered_name():
    assert _files(IndexTipOnly) == {__file__}  # one file touched
    by_instance = gym.make("fm2gym/GraspDense-v1", reward_type=IndexTipOnly(), object="box")
    REWARDS["index_tip"] = {1: IndexTipOnly}
    try:
        by_name = gym.make("fm2gym/GraspDense-v1", reward_type="index_tip", object="box")
        for env in (by_instance, by_name):
            obs, _ = env.reset(seed=3)
            obs, reward, *_ = env.step(np.zeros(9, np.float32))
            index = obs["achieved_goal"][3:6] - obs["desired_goal"][3:6]
            assert reward == pytest.approx(-np.linalg.norm(index.astype(float)), rel=1e-6)
            assert env.unwrapped.reward_type == "index_tip"
        with pytest.raises(ValueError, match=r"version must be one of \(1,\) for reward_type 'index_tip'"):
            gym.make("fm2gym/GraspDense-v0", reward_type="index_tip")
        by_name.close()
    finally:
        del REWARDS["index_tip"]
        by_instance.close()
    with pytest.raises(ValueError, match="reward_type must be one of"):
        gym.make("fm2gym/GraspDense-v1", reward_type="index_tip")


def test_a_new_observation_term_is_one_entry():
    assert _files(WithPalmHeight) == {__file__}  # one file touched
    plain = gym.make("fm2gym/Grasp-v1", object="box").unwrapped
    more = WithPalmHeight(task="grasp", object="box")
    try:
        a, _ = plain.reset(seed=5)
        b, _ = more.reset(seed=5)
        n = plain.observation_space["observation"].shape[0]
        assert more.observation_space["observation"].shape == (n + 1,)
        assert more.obs_layout["palm_height"] == slice(n, n + 1)
        np.testing.assert_array_equal(b["observation"][:n], a["observation"])  # the other terms unchanged
        palm_z = b["observation"][more.obs_layout["palm_position"]][2]
        assert b["observation"][more.obs_layout["palm_height"]][0] == palm_z
    finally:
        plain.close()
        more.close()
