"""A new task is one class: a toy task ("touch the object with the index fingertip") without touching the others."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from fm2gym.envs.grasp_env import FM2GraspEnv
from fm2gym.envs.tasks import Task
from gymnasium.utils.env_checker import check_env


class TouchWithIndex(Task):
    """From the pre-grasp pose, touch the object with the index fingertip; the palm held still."""

    name = "touch_index"
    moves_palm = False

    def start(self, env):
        return env.pregrasp.pregrasp, env.pregrasp.preshape

    def success(self, env, obs, info):
        return any(c.link == "index_tip" and c.other == "object" for c in env.contacts)


@pytest.mark.filterwarnings("ignore:.*observation space (minimum|maximum) value is:UserWarning")  # unbounded Box
def test_a_toy_task_is_one_class_and_a_registration():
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
