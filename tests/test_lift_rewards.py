"""ApproachGrasp's version 3 rewards agree with its success, lift included: the sparse reward is 0 exactly on
the steps that succeed, the dense one rises through the grasp and the lift, and both are what
``compute_reward`` gives from the goals and infos that HER's buffer keeps."""

import gymnasium as gym
import numpy as np
import pytest
from fm2gym.baselines.floors import RandomAgent
from fm2gym.envs.tasks import LIFT_HEIGHT

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert


def _episode(env, policy, seed: int) -> tuple[np.ndarray, list]:
    """One episode's rewards, and its infos with the goals of each step."""
    obs, _ = env.reset(seed=seed)
    rewards, steps = [], []
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs, deterministic=True)[0])
        rewards.append(reward)
        steps.append((obs["achieved_goal"], obs["desired_goal"], info))
        done = terminated or truncated
    return np.array(rewards), steps


@pytest.fixture(scope="module", params=["fm2gym/ApproachGrasp-v3", "fm2gym/ApproachGraspDense-v3"])
def expert_episode(request):
    env = gym.make(request.param, object="box")
    yield env.unwrapped, *_episode(env, FM2Expert(env), seed=1)
    env.close()


def test_the_sparse_reward_is_zero_exactly_when_the_step_succeeds():
    env = gym.make("fm2gym/ApproachGrasp-v3", object="box")
    try:
        for policy, seed in ((FM2Expert(env), 1), (RandomAgent(env.action_space, 2), 2)):
            rewards, steps = _episode(env, policy, seed)
            success = np.array([info["is_success"] for _, _, info in steps])
            np.testing.assert_array_equal(rewards == 0.0, success)
            assert set(rewards) <= {0.0, -1.0}
        assert success.sum() == 0 and rewards[-1] == -1.0  # the random episode: no success
    finally:
        env.close()


def test_the_expert_succeeds_and_its_rewards_are_what_compute_reward_gives(expert_episode):
    u, rewards, steps = expert_episode
    assert steps[-1][2]["is_success"]
    ag = np.array([a for a, _, _ in steps], dtype=float)
    dg = np.array([d for _, d, _ in steps], dtype=float)
    np.testing.assert_array_equal(u.compute_reward(ag, dg, [i for _, _, i in steps]), rewards)
    with pytest.raises(ValueError, match="is_success|grasped_once"):
        u.compute_reward(
            ag[:1], dg[:1], [{k: v for k, v in steps[0][2].items() if k not in ("is_success", "grasped_once")}]
        )


def test_the_dense_reward_rises_through_the_grasp_and_the_lift(expert_episode):
    u, rewards, steps = expert_episode
    if u.reward_type != "dense":
        pytest.skip("the sparse id's rewards are -1 until success")
    grasp = next(t for t, (_, _, info) in enumerate(steps) if info["grasped_once"])
    assert rewards[:grasp].max() <= -1.0 < rewards[grasp + 1 :].max()  # the lift pays more than the grasp
    lift = np.array([info["lift_height"] for _, _, info in steps[grasp:]])
    rising = (lift[1:] > lift[:-1] + 1e-4) & (lift[1:] < LIFT_HEIGHT)  # below the lift's height, the object up
    assert rising.sum() > 10 and np.all(np.diff(rewards[grasp:])[rising] > 0)  # the higher, the more
    assert rewards.max() <= 0.0
