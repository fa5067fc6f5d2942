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
        ({"bc_lr": 0}, r"dapg: bc_lr must be a finite number positive, got 0"),
        ({"bc_weight": float("nan")}, r"dapg: bc_weight must be a finite number in \[0, inf\]"),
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
