"""rl-baselines3-zoo reads every hyperparameter file of baselines/hyperparams/ (the ``zoo`` extra)."""

import argparse

import pytest
import yaml
from fm2gym.baselines.config import HYPERPARAMS_DIR, model_kwargs, read_hyperparams

import fm2gym  # noqa: F401 - registers the ids

exp_manager = pytest.importorskip("rl_zoo3.exp_manager", reason="the zoo extra: pip install -e '.[zoo]'")


@pytest.mark.parametrize("path", sorted(HYPERPARAMS_DIR.glob("*.yml")), ids=lambda p: p.stem)
def test_the_zoo_reads_every_entry_as_train_py_does(path, tmp_path, capsys):
    for env_id in yaml.safe_load(path.read_text()):
        manager = exp_manager.ExperimentManager(
            argparse.Namespace(), path.stem, env_id, str(tmp_path), config=str(path), verbose=0
        )
        hyperparams, _ = manager.read_hyperparameters()
        processed, *_ = manager._preprocess_hyperparams(hyperparams)
        ours = model_kwargs(read_hyperparams(path.stem, env_id, path))
        assert processed["policy"] == ours["policy"]
        for key in ("learning_rate", "batch_size", "gamma", "buffer_size", "n_steps", "replay_buffer_class"):
            if key in ours:
                theirs = processed[key]
                if key == "learning_rate":  # the zoo wraps a constant in a schedule: its value at the start
                    theirs, mine = theirs(1.0), ours[key](1.0) if callable(ours[key]) else ours[key]
                else:
                    mine = ours[key]
                assert theirs == mine, (path.name, env_id, key)
        kwargs = processed.get("replay_buffer_kwargs")
        if kwargs:  # the zoo evaluates the HER settings' string as train.py does
            assert kwargs == ours["replay_buffer_kwargs"]
        assert manager.n_timesteps == int(read_hyperparams(path.stem, env_id, path)["n_timesteps"])
