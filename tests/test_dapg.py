"""PPO with the FM2 expert's demonstrations, DAPG-style (``fm2gym.baselines.dapg``, the ``dapg`` hyperparameter)."""

import json

import pytest
from fm2gym.baselines import train
from fm2gym.baselines.dapg import DAPG_DEFAULTS, check_dapg


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ({"demo": 5}, r"dapg: 'demo' is not a setting"),
        ({"demos": 0}, r"dapg: demos must be a whole number in \[1, 10000\], got 0"),
        ({"demos": 2.5}, r"dapg: demos must be a whole number"),
        ({"bc_steps": -1}, r"dapg: bc_steps must be a whole number in \[0, 10000\]"),
        ({"bc_decay": 1.5}, r"dapg: bc_decay must be a finite number in \[0, 1\], got 1.5"),
        ({"bc_lr": 0}, r"dapg: bc_lr must be a positive, finite number, got 0"),
        ({"bc_weight": float("nan")}, r"dapg: bc_weight must be a finite number in \[0, inf\]"),
        ({"noise": -0.1}, r"dapg: noise must be a number in \[0, 1.0\] \(DART's, in action units\), got -0.1"),
        ({"noise": True}, r"dapg: noise must be a number in \[0, 1.0\] \(DART's, in action units\), got True"),
        ({"noise": float("nan")}, r"dapg: noise must be a number in \[0, 1.0\].*got nan"),
        ({"noise": 1.5}, r"dapg: noise must be a number in \[0, 1.0\].*got 1.5"),
        ({"settle": True}, r"dapg: settle must be None or a whole number of steps in \[0, 1000\], got True"),
        ({"settle": 1001}, r"dapg: settle must be None or a whole number of steps in \[0, 1000\], got 1001"),
        ({"settle": 2.5}, r"dapg: settle must be None or a whole number of steps in \[0, 1000\], got 2.5"),
        ([25], r"dapg must be a mapping of its settings"),
    ],
)
def test_a_bad_dapg_setting_is_refused_by_name(value, message):
    with pytest.raises(ValueError, match=message):
        check_dapg("ppo", value)


def test_dapg_is_ppos_and_is_checked_before_a_run_folder_is_made(tmp_path):
    with pytest.raises(ValueError, match=r"demonstration-augmented training is PPO's \(DAPG\), not sac's"):
        check_dapg("sac", {})
    argv = ["--algo", "ppo", "--env", "fm2gym/ApproachGraspDense-v3", "--log-dir", str(tmp_path)]
    with pytest.raises(ValueError, match=r"hyperparameters: dapg: bc_decay must be"):
        train.main([*argv, "--hyperparams", json.dumps({"dapg": {"bc_decay": -0.1}})])
    assert not any(tmp_path.iterdir())


def test_a_dapg_run_clones_the_expert_then_learns_with_a_decaying_term(tmp_path):
    settings = {"demos": 1, "bc_epochs": 3, "bc_steps": 2, "bc_decay": 0.5}
    argv = ["--algo", "ppo", "--env", "fm2gym/ApproachGraspDense-v3", "--seed", "3", "--n-timesteps", "1024"]
    argv += ["--log-dir", str(tmp_path), "--name", "r", "--no-progress-bar", "--eval-freq", "0"]
    argv += ["--hyperparams", json.dumps({"dapg": settings, "n_steps": 128})]
    run_dir = train.main(argv)
    run = json.loads((run_dir / "run.json").read_text())
    assert run["status"] == "done" and run["dapg"] == {**DAPG_DEFAULTS, **settings}
    assert run["demo_episodes"] == 1 and run["demo_seeds"] == [430000, 430000] and run["demo_steps"] > 100
    first, last = run["bc_pretrain_loss"]
    assert last < first  # the policy's mean moved toward the expert's actions
    assert (run_dir / "demos").is_dir() and run["num_timesteps"] == 1024


def test_a_dapg_run_learns_from_darts_demonstrations(tmp_path):
    settings = {"demos": 1, "bc_epochs": 3, "bc_steps": 2, "noise": 0.1, "settle": 0}
    argv = ["--algo", "ppo", "--env", "fm2gym/ApproachGraspDense-v3", "--seed", "3", "--n-timesteps", "256"]
    argv += ["--log-dir", str(tmp_path), "--name", "r", "--no-progress-bar", "--eval-freq", "0"]
    argv += ["--hyperparams", json.dumps({"dapg": settings, "n_steps": 64})]
    seen = []  # the hook's view: the steps taken and the record once the demonstrations are in

    def before_learning(model, env, settings, record):
        seen.append((model.num_timesteps, record.get("demo_steps")))

    run_dir = train.main(argv, before_learning=before_learning)
    run = json.loads((run_dir / "run.json").read_text())
    assert run["status"] == "done" and run["dapg"] == {**DAPG_DEFAULTS, **settings}
    assert run["demo_seeds"] == [430000, 430000] and run["demo_steps"] > 100 and run["demo_success"] in (0.0, 1.0)
    assert not (tmp_path / "r" / "demos").exists()  # DART's arrays are the run's, not a dataset
    first, last = run["bc_pretrain_loss"]
    assert last < first
    assert seen == [(0, run["demo_steps"])]
    # A resume collects the same demonstrations anew (by their seeds) and goes on without cloning again.
    train.main([*argv, "--resume", str(run_dir / "model.zip")], before_learning=before_learning)
    resumed = json.loads((run_dir / "run.json").read_text())
    assert resumed["status"] == "done" and resumed["num_timesteps"] == 512
    assert (resumed["demo_steps"], resumed["demo_success"]) == (run["demo_steps"], run["demo_success"])
    assert seen[1] == (256, run["demo_steps"]) and not (run_dir / "demos").exists()
    with pytest.raises(ValueError, match=r"--resume .* was trained with dapg .*'noise': 0.1"):
        other = {"dapg": {**settings, "noise": 0.2}, "n_steps": 64}
        train.main([*argv[:-1], json.dumps(other), "--resume", str(run_dir / "model.zip")])


def test_demonstrations_of_other_observations_are_refused():
    import numpy as np
    from fm2gym.baselines.dapg import check_keys
    from gymnasium import spaces

    space = spaces.Dict({"observation": spaces.Box(-1, 1, (3,)), "features": spaces.Box(-1, 1, (2,))})
    check_keys({"observation": np.zeros((5, 3)), "features": np.zeros((5, 2))}, space)
    with pytest.raises(ValueError, match=r"dapg: the demonstrations' observations .* are not the agent's"):
        check_keys({"observation": np.zeros((5, 3))}, space)
    with pytest.raises(ValueError, match=r"are not the agent's"):
        check_keys({"observation": np.zeros((5, 4)), "features": np.zeros((5, 2))}, space)
    with pytest.raises(ValueError, match=r"dapg: the agent's observations must be a Dict space"):
        check_keys({"observation": np.zeros((5, 3))}, spaces.Box(-1, 1, (3,)))


def test_the_demonstrations_line_up_and_the_bc_term_decays_then_stops(tmp_path):
    import gymnasium as gym
    import numpy as np
    from fm2gym.baselines.dapg import DecayingBC, bc_pretrain, dapg_settings, demo_arrays
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    import fm2gym  # noqa: F401 - registers the ids
    from fm2gym.demos import collect

    env_id = "fm2gym/ApproachGraspDense-v3"
    collect(env_id, 1, tmp_path / "demos", "fm2gym/test/expert-v0", seed=430000, progress=False)
    venv = VecNormalize(make_vec_env(env_id, n_envs=1, seed=0))
    model = PPO("MultiInputPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0)
    obs, actions = demo_arrays(tmp_path / "demos", model.observation_space, model.action_space)
    first, _ = gym.make(env_id).reset(seed=430000)  # each observation with the action taken from it
    for key, value in first.items():
        np.testing.assert_allclose(obs[key][0], value, rtol=1e-6)
    assert len(actions) == len(obs["observation"])
    settings = dapg_settings({"bc_decay": 0.5, "bc_steps": 3, "bc_epochs": 2})
    losses = bc_pretrain(model, obs, actions, settings, seed=0)
    assert losses[-1] < losses[0] and venv.obs_rms["observation"].count > len(actions)  # normaliser saw the demos
    callback = DecayingBC(obs, actions, settings, seed=0)
    model.learn(16 * 12, callback=callback)
    assert callback.weights[:3] == [1.0, 0.5, 0.25]
    assert callback.weights[10:] == [0.0, 0.0]  # 0.5 ** 10 < MIN_WEIGHT: the term has stopped
    assert callback.steps_taken == 3 * 10 and callback.optimiser is not model.policy.optimizer
