"""Behaviour cloning of the FM2 expert on a small Grasp-v0 (box) dataset: it learns, saves, loads and acts."""

import gymnasium as gym
import minari  # noqa: F401 - declared in the "demos" extra that `make test` installs: missing, it fails loudly
import numpy as np
import pytest
import torch
from fm2gym.baselines import bc
from stable_baselines3.common import vec_env

import fm2gym  # noqa: F401 - registers the ids
from fm2gym import demos

ENV_ID, KWARGS, DATASET_ID = "fm2gym/Grasp-v0", {"object": "box"}, "fm2gym/grasp/expert-v0"
EPISODES, EPOCHS, BATCH = 5, 100, 32  # 245 steps: 800 Adam steps, a few seconds on one core


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """Train on one thread: on a busy two-core machine torch's default two threads make it several times slower."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    """The Minari storage root holding five expert episodes of Grasp-v0 with a box, reset with seeds 0..4."""
    out = tmp_path_factory.mktemp("bc_data")
    demos.collect(ENV_ID, EPISODES, out, env_kwargs=KWARGS, progress=False)
    return out


@pytest.fixture(scope="module")
def dataset(data_dir):
    return demos.load(DATASET_ID, data_dir)


@pytest.fixture(scope="module")
def trained(dataset):
    return bc.train_bc(dataset, EPOCHS, batch_size=BATCH, seed=0)


def _obs(dataset, rows):
    """The Dict observations of the first episode at ``rows`` (a slice: batched; an int: single)."""
    return {key: value[rows] for key, value in dataset[0].observations.items()}


def test_the_loss_falls(trained):
    _, losses = trained
    assert len(losses) == EPOCHS and losses[-1] < 0.5 * losses[0]


def test_the_same_seed_trains_the_same_policy(dataset):
    (a, la), (b, lb), (c, lc) = (bc.train_bc(dataset, 2, batch_size=BATCH, seed=s) for s in (0, 0, 1))
    assert la == lb and la != lc
    assert all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values(), strict=True))


def test_save_and_load_give_the_same_predictions_and_environment(trained, dataset, tmp_path):
    policy, _ = trained
    loaded = bc.BCPolicy.load(policy.save(tmp_path / "bc" / "model.pt"))
    batch, single = _obs(dataset, slice(0, 20)), _obs(dataset, 7)
    actions, state = loaded.predict(batch)
    assert state is None and actions.shape == (20, 9) and actions.dtype == np.float32
    assert np.array_equal(actions, policy.predict(batch)[0]) and np.abs(actions).max() <= 1.0
    one = loaded.predict(single)[0]
    assert one.shape == (9,) and np.array_equal(one, policy.predict(single)[0])
    assert np.allclose(one, actions[7], atol=1e-6)  # a row of a batch: the same up to float32 rounding
    assert (loaded.env_id, loaded.env_kwargs) == (ENV_ID, KWARGS)
    assert torch.equal(loaded.obs_mean, policy.obs_mean) and torch.equal(loaded.obs_std, policy.obs_std)
    env = loaded.make_env()
    assert env.spec.id == ENV_ID and env.spec.kwargs["object"] == "box"
    env.close()


def test_predict_takes_a_vecenvs_batched_observation(trained):
    venv = vec_env.DummyVecEnv([lambda: gym.make(ENV_ID, **KWARGS)] * 2)
    try:
        venv.seed(0)
        actions, _ = trained[0].predict(venv.reset())
        assert actions.shape == (2, 9) and actions.dtype == np.float32
        venv.step(actions)
    finally:
        venv.close()


def test_bad_inputs_are_refused(trained, dataset, tmp_path):
    with pytest.raises(ValueError, match="expected a Dict observation with keys"):
        trained[0].predict(np.zeros(112, np.float32))
    with pytest.raises(ValueError, match="epochs must be a positive whole number, got 0"):
        bc.train_bc(dataset, 0)
    torch.save({"weights": torch.zeros(1)}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="is not a behaviour-cloning policy"):
        bc.BCPolicy.load(tmp_path / "other.pt")


def _closest_approach(env, policy, seed):
    """The smallest mean fingertip-to-contact-target distance (m) over one episode of ``policy`` from ``seed``."""
    obs, _ = env.reset(seed=seed)
    closest, done = np.inf, False
    while not done:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        gap = np.linalg.norm((obs["achieved_goal"] - obs["desired_goal"]).reshape(-1, 3), axis=1).mean()
        closest, done = min(closest, float(gap)), terminated or truncated
    return closest


class _Random:
    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.rng.uniform(-1, 1, 9).astype(np.float32), state


def test_the_clone_brings_the_fingertips_closer_to_their_contacts_than_random_actions(trained):
    """A sanity check, on the training seeds 0..2 (fine for that, not a measure of generalisation), in
    GraspDense-v0: the clone's closest approach of the fingertips to their contact targets, averaged over the
    seeds, is well under that of uniform random actions (measured: clones of seeds 0-3 ~4-9 mm, random 15 mm).

    The final distance is not compared: five demonstrations of ~49 steps, each ending at the grasp, show nothing
    of what to do after a near miss, so the clone drifts away in the rest of the 100 steps, further than random
    actions, which jitter about the start.
    """
    env = gym.make("fm2gym/GraspDense-v0", **KWARGS)
    try:
        clone = np.mean([_closest_approach(env, trained[0], seed) for seed in range(3)])
        random = np.mean([_closest_approach(env, _Random(seed), seed) for seed in range(3)])
    finally:
        env.close()
    assert clone < 0.75 * random, (clone, random)


def test_main_trains_saves_and_prints_the_loss_of_each_epoch(data_dir, tmp_path, capsys):
    out, root = tmp_path / "model.pt", str(data_dir)
    assert bc.main(["--dataset-dir", root, "--dataset-id", DATASET_ID, "--epochs", "2", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out.split() == [str(out)]
    assert "epoch 1/2: loss" in captured.err and "epoch 2/2: loss" in captured.err
    assert bc.BCPolicy.load(out).env_id == ENV_ID
    with pytest.raises(SystemExit):
        bc.main(["--dataset-dir", root, "--dataset-id", DATASET_ID, "--epochs", "0"])
    assert "--epochs must be at least 1, got 0" in capsys.readouterr().err


def test_with_eight_demonstrations_the_clone_grasps_where_random_actions_never_do(tmp_path):
    """Success, the task's own measure, on the eight training seeds (a sanity check, not generalisation):
    the clone of 8 episodes after 300 epochs grasps in 4 of them (measured), uniform random actions in none."""
    from fm2gym.expert import run_episode

    demos.collect(ENV_ID, 8, tmp_path, env_kwargs=KWARGS, progress=False)
    clone, _ = bc.train_bc(demos.load(DATASET_ID, tmp_path), 300, batch_size=32, seed=0)
    env = gym.make(ENV_ID, **KWARGS)
    try:
        cloned = sum(run_episode(env, clone, seed)[0]["is_success"] for seed in range(8))
        chance = sum(run_episode(env, _Random(seed), seed)[0]["is_success"] for seed in range(8))
    finally:
        env.close()
    assert chance == 0 and cloned >= 2, (cloned, chance)
