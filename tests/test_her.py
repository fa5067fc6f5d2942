"""Rewards that HER can recompute: compute_reward on relabelled goals with the infos SB3's HerReplayBuffer
passes gives what step() gives for those goals, and a buffer that passes none fails loudly."""

import gymnasium as gym
import numpy as np
import pytest
import yaml
from fm2gym.baselines.config import HYPERPARAMS_DIR, _eval_expression
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert


def _expert_episode(env, seed: int, steps: int = 60):
    """One expert episode: observations (T + 1), actions, rewards and infos (T)."""
    obs, _ = env.reset(seed=seed)
    expert = FM2Expert(env)
    out = {"obs": [obs], "actions": [], "rewards": [], "infos": []}
    for _ in range(steps):
        action = expert.predict(obs)[0]
        obs, reward, terminated, truncated, info = env.step(action)
        for key, value in (("obs", obs), ("actions", action), ("rewards", reward), ("infos", info)):
            out[key].append(value)
        if terminated or truncated:
            break
    return out


def test_every_her_config_copies_the_infos_the_rewards_read():
    for path in HYPERPARAMS_DIR.glob("*.yml"):
        for env_id, params in yaml.safe_load(path.read_text()).items():
            if params.get("replay_buffer_class") == "HerReplayBuffer":
                assert _eval_expression(params["replay_buffer_kwargs"]).get("copy_info_dict") is True, (path, env_id)


@pytest.mark.parametrize("reward_type", ["sparse", "dense", "fm2"])
def test_relabelled_rewards_are_those_step_gives_for_the_goals(reward_type):
    env = gym.make("fm2gym/Grasp-v0", object="box", reward_type=reward_type)
    u = env.unwrapped
    ep = _expert_episode(env, seed=3)
    ag = np.array([o["achieved_goal"] for o in ep["obs"]], dtype=float)
    dg = ep["obs"][0]["desired_goal"].astype(float)
    n = len(ep["actions"])
    assert max(i["tip_contacts"] for i in ep["infos"]) == 3  # the contact terms are at stake
    # The episode's own goal: compute_reward on the stored rows is step()'s reward.
    np.testing.assert_allclose(u.compute_reward(ag[1:], np.repeat(dg[None], n, 0), ep["infos"]), ep["rewards"])
    # HER's "future" relabelling: the goal of step t is an achieved goal of a later step.
    rng = np.random.default_rng(0)
    t = np.arange(n)
    future = np.minimum(t + 1 + rng.integers(0, 10, n), n)
    goals = ag[future]
    got = u.compute_reward(ag[1:], goals, ep["infos"])
    d = np.linalg.norm((ag[1:] - goals).reshape(n, -1, 3), axis=-1)
    sparse = np.all(d <= u.distance_threshold, axis=1) - 1.0
    if reward_type == "sparse":
        want = sparse
    elif reward_type == "dense":
        info = {
            k: np.array([i[k] for i in ep["infos"]], dtype=float)
            for k in ("tip_contacts", "other_contact", "collision")
        }
        want = -d.sum(1) + 0.1 * info["tip_contacts"] - 0.5 * info["other_contact"] - 0.5 * info["collision"]
    else:  # a goal other than the episode's: the Euclidean potential (see the env's docstring)
        prev = np.array([i["prev_achieved_goal"] for i in ep["infos"]], dtype=float)
        dist = lambda a: np.linalg.norm((a - goals).reshape(n, -1, 3), axis=-1).sum(1)  # noqa: E731
        want = sparse + u.gamma * -dist(ag[1:]) + dist(prev)
    np.testing.assert_allclose(got, want, atol=1e-9)
    env.close()


@pytest.mark.parametrize("reward_type", ["dense", "fm2"])
def test_her_buffer_samples_recompute_rewards_from_copied_infos_and_empty_infos_fail(reward_type):
    def sample(copy_info_dict: bool):
        vec = DummyVecEnv([lambda: gym.make("fm2gym/Grasp-v0", object="box", reward_type=reward_type)])
        env = vec.envs[0]
        buf = HerReplayBuffer(
            2000, vec.observation_space, vec.action_space, env=vec, n_sampled_goal=4, copy_info_dict=copy_info_dict
        )
        ep = _expert_episode(env, seed=3)
        for k in range(len(ep["actions"])):
            done = k == len(ep["actions"]) - 1
            buf.add(
                {key: v[None] for key, v in ep["obs"][k].items()},
                {key: v[None] for key, v in ep["obs"][k + 1].items()},
                ep["actions"][k][None],
                np.array([ep["rewards"][k]]),
                np.array([done]),
                [dict(ep["infos"][k], **({"TimeLimit.truncated": False} if done else {}))],
            )
        return buf.sample(256)

    batch = sample(copy_info_dict=True)
    assert np.all(np.isfinite(batch.rewards.numpy()))
    if reward_type == "dense":  # the contact terms survive relabelling: not all rewards are pure distances
        d = np.linalg.norm(
            (batch.next_observations["achieved_goal"] - batch.observations["desired_goal"]).numpy().reshape(256, -1, 3),
            axis=-1,
        ).sum(1)
        assert np.any(np.abs(batch.rewards.numpy().ravel() + d) > 0.05)
    with pytest.raises(ValueError, match="copy_info_dict=True"):
        sample(copy_info_dict=False)
