"""DAgger with the FM2 expert as the teacher: the expert that follows the env's targets, the rounds, the sweep."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from fm2gym.baselines import bc, dagger, report, sweep, sweep_bc

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.mark.parametrize("follow", [False, True])
def test_an_expert_that_follows_the_targets_steps_from_the_env_s_own(follow):
    env = gym.make("fm2gym/Grasp-v2", object="box")
    expert = FM2Expert(env, follow_targets=follow)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(5):  # another policy moves the targets, the expert is asked all along
        expert.predict(obs)
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    action, _ = expert.predict(obs)
    env.step(action)
    off = np.abs(expert._tracks[0].joint_targets - env.unwrapped.joint_targets).max()
    # Its own record after the step is where the env's targets are only when it follows them.
    assert (off < 1e-6) == follow
    env.close()


def test_dagger_rounds_aggregate_the_expert_s_labels_and_repeat_with_the_seed():
    env_id, env_kwargs = "fm2gym/Grasp-v2", {"object": "box", "features": "none"}
    env = gym.make(env_id, **env_kwargs)
    expert = FM2Expert(env)
    inputs, actions = [], []
    obs, _ = env.reset(seed=1)
    done = False
    while not done:
        action, _ = expert.predict(obs)
        inputs.append(bc.flatten_observation(obs))
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
    env.close()
    inputs, actions = np.asarray(inputs), np.asarray(actions)
    fit = dagger.bc_fit(2, 64, 1e-3, 0, env_id, env_kwargs)

    def run():
        policy, _ = fit(inputs, actions)
        return dagger.dagger(env_id, env_kwargs, inputs, actions, fit, policy, 2, 1, 0.5, 500, rng_seed=4)

    policy, log = run()
    assert [r["round"] for r in log] == [1, 2] and [r["beta"] for r in log] == [0.5, 0.25]
    assert log[0]["rows"] == len(inputs) + log[0]["steps"] and log[1]["rows"] == log[0]["rows"] + log[1]["steps"]
    assert all(0 <= r["expert_share"] <= 1 and np.isfinite(r["final_loss"]) for r in log)
    assert dagger.total_steps(log) == log[0]["steps"] + log[1]["steps"]
    again, log_again = run()
    assert [r["steps"] for r in log_again] == [r["steps"] for r in log]
    for a, b in zip(policy.state_dict().values(), again.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    assert policy.env_id == env_id and policy.env_kwargs == env_kwargs


def test_a_dagger_trial_counts_its_rounds_steps_and_reports_without_a_curve(tmp_path):
    spec = {
        "name": "dagger",
        "algo": "dagger",
        "env": "fm2gym/Grasp-v2",
        "features": "none",
        "seed": 1,
        "eval_episodes": 2,
        "hyperparams": {"demos": 1, "epochs": 2, "batch_size": 64, "rounds": 1, "episodes": 1},
    }
    (grid_trial,) = sweep.trials(spec)
    sweep.check_trials([grid_trial])
    out = tmp_path / "dagger"
    r = sweep.run_trial(grid_trial, str(out))
    assert r["algo"] == "dagger" and r["n_timesteps"] == r["rounds"][0]["steps"] > 0
    assert r["demo_seeds"] == [sweep_bc.DEMO_SEED + sweep_bc.DEMO_SEED_STRIDE] * 2
    assert r["bc_settings"]["beta"] == 0.5 and len(r["successes"]) == 2 and set(r["metrics"]) == set(sweep.METRICS)
    assert "successes_sampled" not in r and (out / grid_trial["trial"] / "model" / "model.pt").is_file()
    report.write_report(out, reps=500)
    agg = json.loads((out / "aggregate.json").read_text())
    assert agg["rows"][0]["algo"] == "dagger" and agg["rows"][0]["n_timesteps"] == r["n_timesteps"]
