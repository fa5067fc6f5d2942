"""Expert demonstrations as Minari datasets: collected, loaded back, replayed, filtered, and never left half-written."""

import os
import signal
import subprocess
import sys
import time

import minari  # noqa: F401 - declared in the "demos" extra that `make test` installs: missing, it fails loudly
import numpy as np
import pytest

import fm2gym  # noqa: F401 - registers the ids
from fm2gym import demos
from fm2gym.cli import main
from fm2gym.expert import FM2Expert

ENV_ID, KWARGS = "fm2gym/Grasp-v0", {"object": "box"}
DATASET_ID = "fm2gym/grasp/expert-v0"


class _Still:
    """A policy that never moves the fingers: its Grasp-v0 episodes time out unsuccessful."""

    def __init__(self, env):
        self.shape = env.action_space.shape

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(self.shape, np.float32), state


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """A dataset of three expert episodes (seeds 0, 1, 2) and the folder it was written under."""
    out = tmp_path_factory.mktemp("demos")
    return demos.collect(ENV_ID, 3, out, env_kwargs=KWARGS, progress=False), out


def test_three_episodes_round_trip_through_minari(three):
    path, out = three
    assert path == out / DATASET_ID and (path / "data" / "main_data.hdf5").is_file()
    dataset = demos.load(DATASET_ID, out)
    assert len(dataset) == 3 and demos.episode_seeds(dataset) == [0, 1, 2]
    info = demos.collection_info(dataset)
    assert info["env_id"] == ENV_ID and info["env_kwargs"] == KWARGS and info["algorithm_name"] == "FM2Expert"
    assert (info["attempts"], info["episodes"], info["success_rate"]) == (3, 3, 1.0)
    assert "FM2Expert" in dataset.storage.metadata["description"]
    assert dataset.storage.metadata["algorithm_name"] == "FM2Expert"
    for episode in dataset:
        n = len(episode.actions)
        assert episode.actions.shape == (n, 9) and episode.actions.dtype == np.float32
        shapes = {key: value.shape for key, value in episode.observations.items()}
        assert shapes == {"observation": (n + 1, 103), "achieved_goal": (n + 1, 9), "desired_goal": (n + 1, 9)}
        assert episode.terminations[-1] and episode.infos["is_success"][-1] and not episode.infos["is_success"][0]
        assert len(episode.rewards) == n and not episode.truncations.any()


def test_replay_reproduces_each_episode_and_the_env_is_recovered_with_its_kwargs(three):
    dataset = demos.load(DATASET_ID, three[1])
    env = dataset.recover_environment()
    try:
        assert env.spec.id == ENV_ID and env.spec.kwargs["object"] == "box"
        assert [demos.replay(dataset, i, env=env) for i in range(3)] == pytest.approx([0.0] * 3, abs=1e-6)
    finally:
        env.close()
    env = dataset.recover_environment(eval_env=True)
    assert env.spec.kwargs["object"] == "box"
    env.close()


def test_collect_refuses_bad_arguments_before_collecting(three, tmp_path):
    with pytest.raises(ValueError, match="a dataset already exists"):
        demos.collect(ENV_ID, 1, three[1], env_kwargs=KWARGS)
    with pytest.raises(ValueError, match="episodes must be a positive whole number.*got 0"):
        demos.collect(ENV_ID, 0, tmp_path)
    with pytest.raises(ValueError, match="'fm2gym/Nope-v0' is not a registered"):
        demos.collect("fm2gym/Nope-v0", 1, tmp_path)
    with pytest.raises(ValueError, match="'no-version' is not a Minari dataset id"):
        demos.collect(ENV_ID, 1, tmp_path, dataset_id="no-version")
    with pytest.raises(ValueError, match="env_kwargs must be JSON values"):
        demos.collect(ENV_ID, 1, tmp_path, env_kwargs={"object": object()})
    assert list(tmp_path.iterdir()) == []


def test_successful_only_drops_the_failed_episodes(tmp_path, monkeypatch):
    real = demos._episode

    def odd_seeds_fail(env, expert, seed):
        return real(env, _Still(env) if seed % 2 else expert, seed)

    monkeypatch.setattr(demos, "_episode", odd_seeds_fail)
    demos.collect(ENV_ID, 2, tmp_path, env_kwargs=KWARGS, successful_only=True, progress=False)
    dataset = demos.load(DATASET_ID, tmp_path)
    assert demos.episode_seeds(dataset) == [0, 2]
    assert all(episode.infos["is_success"][-1] for episode in dataset)
    info = demos.collection_info(dataset)
    assert (info["attempts"], info["successes"], info["episodes"], info["successful_only"]) == (3, 2, 2, True)
    assert info["success_rate"] == pytest.approx(2 / 3)


def test_successful_only_gives_up_and_leaves_nothing(tmp_path, monkeypatch):
    real = demos._episode
    monkeypatch.setattr(demos, "_episode", lambda env, expert, seed: real(env, _Still(env), seed))
    with pytest.raises(RuntimeError, match="only 0 of 5 expert episodes .* succeeded, wanted 1"):
        demos.collect(ENV_ID, 1, tmp_path, env_kwargs=KWARGS, successful_only=True, progress=False)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_an_interrupted_collection_leaves_nothing_behind(tmp_path, monkeypatch, error):
    real, calls = FM2Expert.predict, []

    def predict_then_fail(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > 70:  # in the second episode: the first (49 steps) is written by then
            raise error("interrupted")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(FM2Expert, "predict", predict_then_fail)
    monkeypatch.setenv("MINARI_DATASETS_PATH", "/somewhere/else")
    out = tmp_path / "out"
    with pytest.raises(error, match="interrupted"):
        demos.collect(ENV_ID, 3, out, env_kwargs=KWARGS, progress=False)
    assert list(out.iterdir()) == [] and os.environ["MINARI_DATASETS_PATH"] == "/somewhere/else"


def test_cli_collect_writes_the_dataset_and_prints_its_path_and_success_rate(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a relative --out, as a user types it
    argv = ["collect", "--env", ENV_ID, "--object", "box", "--episodes", "2", "--seed", "5", "--out", "data"]
    assert main(argv + ["--features", "none"]) == 0
    captured = capsys.readouterr()
    assert captured.out.split() == [str(tmp_path / "data" / DATASET_ID)]
    assert "2/2 successful (100%)" in captured.err
    dataset = demos.load(DATASET_ID, "data")
    assert demos.episode_seeds(dataset) == [5, 6]
    assert dataset.observation_space["observation"].shape == (44,)  # no FM2 features


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--episodes", "0"], "--episodes must be at least 1, got 0"),
        (["--env", "fm2gym/Nope-v0"], "--env must be a registered environment id"),
        (["--dataset-id", "nope"], "is not a Minari dataset id"),
    ],
)
def test_cli_collect_rejects_bad_values_before_collecting(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        main(["collect", "--out", str(tmp_path / "out"), *args])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def _start_collection(out) -> subprocess.Popen:
    """A collection of many episodes in a child process, once it is writing episodes into its folder."""
    code = (
        f"from fm2gym import demos; demos.collect({ENV_ID!r}, 500, {str(out)!r}, env_kwargs={KWARGS!r}, progress=False)"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list(out.glob(".collect-*/fm2gym/grasp/expert-v0/data/main_data.hdf5")):
        assert child.poll() is None, child.stderr.read().decode()
        assert time.monotonic() < deadline, "the collection never started writing"
        time.sleep(0.2)
    time.sleep(1.0)  # well into its episodes
    return child


def test_sigterm_during_a_collection_leaves_nothing_behind(tmp_path):
    out = tmp_path / "out"
    child = _start_collection(out)
    child.send_signal(signal.SIGTERM)
    assert child.wait(timeout=60) == 128 + signal.SIGTERM
    assert list(out.iterdir()) == []


def test_the_next_collection_removes_what_a_killed_one_left(tmp_path):
    out = tmp_path / "out"
    child = _start_collection(out)
    child.kill()
    child.wait(timeout=60)
    (stale,) = out.glob(".collect-*")  # SIGKILL runs no clean-up
    demos.collect(ENV_ID, 1, out, dataset_id="fm2gym/grasp/one-v0", env_kwargs=KWARGS, progress=False)
    assert not stale.exists() and sorted(p.name for p in out.iterdir()) == ["fm2gym"]


def test_stale_folders_spare_a_living_collection(tmp_path):
    living = tmp_path / ".collect-living"
    living.mkdir()
    lock = demos._hold_lock(living, create=True)  # held by this process, as a collection holds its own
    dead = tmp_path / ".collect-dead"
    dead.mkdir()
    (dead / ".lock").touch()  # a lock file nobody holds
    young = tmp_path / ".collect-young"
    young.mkdir()  # no lock file yet, made a moment ago
    try:
        assert demos.remove_stale_folders(tmp_path) == [dead]
        assert living.exists() and young.exists()
    finally:
        lock.close()
    assert demos.remove_stale_folders(tmp_path) == [living]


def test_the_default_dataset_id_carries_the_env_s_version():
    assert demos.default_dataset_id("fm2gym/Grasp-v0") == "fm2gym/grasp/expert-v0"
    assert demos.default_dataset_id("fm2gym/ApproachGraspDense-v1") == "fm2gym/approachgraspdense/expert-v1"
