"""The FM2 expert in physics: it succeeds on seeded episodes and works as an SB3 policy."""

import gymnasium as gym
import numpy as np
import pytest

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert, run_episode


def _success_rate(env_id, obj, seeds):
    env = gym.make(env_id, object=obj)
    expert = FM2Expert(env)
    try:
        wins = sum(run_episode(env, expert, seed)[0]["is_success"] for seed in seeds)
    finally:
        env.close()
    return wins / len(seeds)


TASK_IDS = ["fm2gym/Approach-v0", "fm2gym/Grasp-v0", "fm2gym/ApproachGrasp-v0"]


@pytest.mark.parametrize("obj", ["box", "cylinder", "sphere"])
@pytest.mark.parametrize("env_id", TASK_IDS)
def test_expert_succeeds_in_physics_10_episodes(env_id, obj):
    assert _success_rate(env_id, obj, range(10)) >= 0.9


@pytest.mark.slow
@pytest.mark.parametrize("obj", ["box", "cylinder", "sphere"])
@pytest.mark.parametrize("env_id", TASK_IDS)
def test_expert_95_percent_of_100_episodes(env_id, obj):
    assert _success_rate(env_id, obj, range(100)) >= 0.95


def test_expert_with_sb3_evaluate_policy_and_a_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    vec = make_vec_env("fm2gym/Grasp-v0", n_envs=2, seed=0, env_kwargs={"object": "box"})
    try:
        expert = FM2Expert(vec)
        successes = []

        def on_step(local, _globals):  # as SB3's EvalCallback counts successes
            if local["done"]:
                successes.append(local["info"]["is_success"])

        episode_rewards, lengths = evaluate_policy(
            expert, vec, n_eval_episodes=4, return_episode_rewards=True, callback=on_step
        )
        assert len(episode_rewards) == 4 and all(n < 100 for n in lengths)  # ended by success, not the limit
        assert successes[:4] == [True] * 4
        # Sparse rewards: -1 for each step whose fingertips are off their goals, which the last one is not.
        assert all(-(n - 1) <= r < 0 for r, n in zip(episode_rewards, lengths, strict=True))
    finally:
        vec.close()


def test_expert_is_deterministic():
    env = gym.make("fm2gym/Grasp-v0", object="cylinder")
    expert = FM2Expert(env)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=4)
        actions = []
        for _ in range(20):
            action, _ = expert.predict(obs)
            actions.append(action)
            obs, *_ = env.step(action)
        runs.append(np.array(actions))
    env.close()
    np.testing.assert_array_equal(runs[0], runs[1])


def test_expert_reads_one_view_through_wrappers_and_subprocess_workers():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    wrapped = gym.wrappers.RecordEpisodeStatistics(gym.make("fm2gym/Grasp-v0", object="box"))
    try:
        assert run_episode(wrapped, FM2Expert(wrapped), 3)[0]["is_success"]
    finally:
        wrapped.close()
    vec = make_vec_env(
        "fm2gym:fm2gym/Grasp-v0", n_envs=2, seed=0, env_kwargs={"object": "box"}, vec_env_cls=SubprocVecEnv
    )
    try:
        expert, obs, done = FM2Expert(vec), vec.reset(), np.zeros(2, bool)
        successes = [None, None]
        for _ in range(100):
            obs, _, dones, infos = vec.step(expert.predict(obs)[0])
            for i in np.flatnonzero(dones & ~done):
                successes[i] = infos[i]["is_success"]
            done |= dones
            if done.all():
                break
        assert successes == [True, True]
    finally:
        vec.close()
