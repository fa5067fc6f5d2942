"""Bad and hostile input to the baselines' command lines (issue 35): train, evaluate and bc.

Every bad value is named before any work is done (train's counts and fractions, a ``--resume`` of another
run's kind, bc's learning rate, an ``--out`` that cannot be written, a damaged policy or dataset); a planted
``vecnormalize.pkl`` is not unpickled; SIGTERM and a dead SubprocVecEnv worker still leave the agent saved.

The command-line cases run in a child interpreter with a timeout: a table of them runs each through its module's
``__main__`` (as ``python -m`` does) in one child, so that the table costs one interpreter's start; SIGTERM and
the dead worker are sent to a real ``python -m fm2gym.baselines.train`` child.
"""

import json
import os
import pickle
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import pytest
import torch
import yaml
from fm2gym.baselines import bc, config, evaluate, train
from stable_baselines3 import PPO

import fm2gym  # noqa: F401 - registers the ids
from fm2gym import demos

ENV_ID = "fm2gym/Grasp-v1"  # without the FM2 features, the fastest env
FAST = ["--features", "none", "--object", "box", "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar"]
TINY_PPO = {
    "n_timesteps": 64,
    "policy": "MultiInputPolicy",
    "n_envs": 1,
    "n_steps": 32,
    "batch_size": 32,
    "n_epochs": 1,
    "policy_kwargs": "dict(net_arch=[16, 16])",
}

# Runs each argv of the JSON list in sys.argv[1] through its module's __main__, as `python -m` would, and prints
# one JSON line: per case the exit code ("uncaught" for an exception that escaped: a traceback), stdout, stderr.
_CLI = r"""
import contextlib, io, json, runpy, sys, traceback
results = []
for argv in json.loads(sys.argv[1]):
    sys.argv = list(argv)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            runpy.run_module(argv[0], run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as stop:
            code = stop.code
            if isinstance(code, str):  # sys.exit("message"): Python prints it and exits with 1
                print(code, file=sys.stderr)
                code = 1
            code = code or 0
        except BaseException:
            traceback.print_exc()
            code = "uncaught"
    results.append({"argv": argv, "code": code, "stdout": out.getvalue(), "stderr": err.getvalue()})
print(json.dumps(results))
"""


def _cli(*cases: list[str], timeout: float = 120) -> list[dict]:
    """Each case (module, then its arguments) run as its command line in one child interpreter."""
    child = subprocess.run(
        [sys.executable, "-c", _CLI, json.dumps([list(c) for c in cases])],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert child.returncode == 0, child.stderr[-3000:]
    return json.loads(child.stdout.strip().splitlines()[-1])


def _refused(result: dict, *words: str, code: int | None = None) -> None:
    """``result`` exited non-zero (``code`` if given) with a message holding ``words``, and no traceback."""
    text = result["stderr"]
    assert result["code"] not in (0, "uncaught") and "Traceback" not in text, (result["argv"], text[-2000:])
    assert code is None or result["code"] == code, (result["argv"], result["code"], text[-2000:])
    for word in words:
        assert word in text, (result["argv"], word, text[-2000:])


def _conf(folder: Path, env_id: str = ENV_ID, **extra) -> Path:
    path = folder / f"ppo_{len(list(folder.glob('ppo_*.yml')))}.yml"
    path.write_text(yaml.safe_dump({env_id: {**TINY_PPO, **extra}}))
    return path


def _train_args(conf: Path, log_dir: Path, *more: str, env_id: str = ENV_ID) -> list[str]:
    return ["--algo", "ppo", "--env", env_id, "--conf-file", str(conf), "--log-dir", str(log_dir), *FAST, *more]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """A finished 64-step PPO run of Grasp-v1 without normalisation (its run.json says so)."""
    folder = tmp_path_factory.mktemp("tiny_run")
    return train.main(_train_args(_conf(folder), folder / "runs"))


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory) -> Path:
    """One expert episode of Grasp-v1 (box, no features) as a Minari dataset: the storage root."""
    folder = tmp_path_factory.mktemp("bc_data")
    demos.collect(ENV_ID, 1, folder, env_kwargs={"object": "box", "features": "none"}, progress=False)
    return folder


class _Planted:
    """A pickle that, when loaded, creates the file ``marker``: what a hostile vecnormalize.pkl could do."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


# --- 3: what is unpickled ------------------------------------------------------------------------------------
def test_the_help_of_evaluate_and_of_train_resume_says_only_load_agents_you_trust():
    helps = _cli(["fm2gym.baselines.evaluate", "--help"], ["fm2gym.baselines.train", "--help"])
    for result in helps:
        text = " ".join(result["stdout"].split())  # argparse wraps the lines
        assert result["code"] == 0 and "only load agents you trust" in text, result["stdout"]
    resume = " ".join(helps[1]["stdout"].split()).rsplit("--resume RESUME", 1)[1]  # its help, past the usage
    assert resume.index("only load agents you trust") < resume.index("--overwrite")  # in --resume's own help


def test_a_planted_vecnormalize_is_not_loaded_where_run_json_says_no_normalisation(tiny_run, tmp_path):
    marker = tmp_path / "the planted pickle ran"
    (tiny_run / "vecnormalize.pkl").write_bytes(pickle.dumps(_Planted(marker)))
    try:
        assert "normalize" not in json.loads((tiny_run / "run.json").read_text())["hyperparams"]
        env = gym.make(ENV_ID, features="none", object="box")
        agent = evaluate.load_agent(str(tiny_run / "model.zip"), env, 0)
        env.close()
        assert isinstance(agent, PPO) and not marker.exists()  # the model itself, never normalised
        # A resume that would normalise: refused by name before the planted file could be read.
        conf = _conf(tmp_path, normalize=True)
        args = _train_args(conf, tmp_path / "runs", "--resume", str(tiny_run / "model.zip"))
        with pytest.raises(ValueError, match=r"normalize False \(this run: True\)"):
            train.main(args)
        assert not marker.exists()
    finally:
        (tiny_run / "vecnormalize.pkl").unlink()


# --- 4 and 5: nothing lost --------------------------------------------------------------------------------------
def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _start_training(tmp_path: Path, *more: str, env_id: str = ENV_ID) -> tuple[subprocess.Popen, Path]:
    """A real `train` child with a budget far beyond the test's (it is stopped), and its run folder once it
    is learning: SB3 has made its TensorBoard run folder, which it does as learn() begins."""
    conf = _conf(tmp_path, env_id, n_timesteps=10**7)
    args = _train_args(conf, tmp_path / "runs", "--name", "run", *more, env_id=env_id)
    child = subprocess.Popen(
        [sys.executable, "-m", "fm2gym.baselines.train", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # a signal for it alone, never for the tests
    )
    run = tmp_path / "runs" / "run"
    deadline = time.monotonic() + 90
    while not list((run / "tb").glob("run_*")):
        if child.poll() is not None or time.monotonic() > deadline:
            child.kill()
            pytest.fail(f"the run did not begin learning: {child.communicate()[1][-3000:]}")
        time.sleep(0.1)
    time.sleep(1.0)  # some steps taken
    return child, run


def test_sigterm_saves_the_agent_and_marks_the_run_interrupted(tmp_path):
    child, run = _start_training(tmp_path)
    child.send_signal(signal.SIGTERM)
    try:
        _, err = child.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        child.kill()
        pytest.fail("train did not stop within a minute of SIGTERM")
    assert child.returncode == 0, err[-3000:]
    info = json.loads((run / "run.json").read_text())
    assert info["status"] == "interrupted" and info["signal"] == "SIGTERM", info
    assert PPO.load(run / "model.zip").num_timesteps == info["num_timesteps"]
    assert not [p.name for p in run.iterdir() if p.name.startswith(".")]  # no temporary file left


def test_a_dead_worker_is_named_by_learn_and_its_envs_still_close(tmp_path):
    """The short version of the next test: a real SubprocVecEnv (of CartPole, whose workers start fast), one
    worker killed, ``train.learn`` on it."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    env = make_vec_env("CartPole-v1", n_envs=2, vec_env_cls=SubprocVecEnv)
    try:
        model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, n_epochs=1)
        victim = env.processes[1]
        os.kill(victim.pid, signal.SIGKILL)
        args = SimpleNamespace(no_progress_bar=True, resume=None)
        settings = SimpleNamespace(n_timesteps=10**6, name="run", run_dir=tmp_path)
        with train.StopSignals() as stop:
            outcome = train.learn(args, settings, model, [], {"status": "running"}, stop)
    finally:
        train.close_envs(env, force=True)  # it would block on the dead worker's pipe if it asked them to close
    assert outcome == {"status": "failed", "error": f"SubprocVecEnv worker 1 (pid {victim.pid}) was killed by SIGKILL"}
    assert env.closed and not any(p.is_alive() for p in env.processes)
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "running"  # written as learning began


@pytest.mark.slow  # 15-30 s: the run's and its two workers' interpreters start
def test_a_dead_subproc_worker_is_named_and_the_last_agent_saved(tmp_path):
    child, run = _start_training(tmp_path, "--vec-env", "subproc", "--n-envs", "2")
    # SB3 starts its workers from a forkserver, itself the run's child: the workers are its grandchildren.
    workers = sorted(w for c in _children(child.pid) for w in _children(c))
    assert len(workers) == 2, workers
    os.kill(workers[1], signal.SIGKILL)
    try:
        _, err = child.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        child.kill()
        pytest.fail("train did not end within a minute of its worker's death")
    named = f"(pid {workers[1]}) was killed by SIGKILL"
    assert child.returncode == 1 and named in err and "Traceback" not in err, err[-3000:]
    info = json.loads((run / "run.json").read_text())
    assert info["status"] == "failed" and named in info["error"] and "worker" in info["error"], info
    assert PPO.load(run / "model.zip").num_timesteps == info["num_timesteps"]


# --- 8: every bad value named, before the work ------------------------------------------------------------------
def test_bad_counts_and_fractions_are_named_before_anything_is_built(tmp_path):
    conf = _conf(tmp_path)
    cases = {
        "--n-envs must be at least 1, got 0": ["--n-envs", "0"],  # once a ZeroDivisionError in the rounding
        "--torch-threads must be at least 1, got 0": ["--torch-threads", "0"],
        "--eval-freq must be at least 0, got -5": ["--eval-freq", "-5"],
        "hyperparameters: gamma must be a number in [0, 1], got 2": ["--hyperparams", '{"gamma": 2}'],
    }
    logs = [tmp_path / f"runs{i}" for i in range(len(cases))]
    results = _cli(
        *(["fm2gym.baselines.train", *_train_args(conf, log), *a] for log, a in zip(logs, cases.values(), strict=True))
    )
    for message, result in zip(cases, results, strict=True):
        _refused(result, f"train.py: {message}", code=1)
    assert not any(log.exists() for log in logs)  # nothing was built


def test_a_resume_under_another_algorithm_env_or_reward_is_refused_by_name(tiny_run, tmp_path):
    resume = ["--resume", str(tiny_run / "model.zip"), "--name", "resumed", "--n-timesteps", "32"]
    sac = ["--algo", "sac", "--env", ENV_ID, "--log-dir", str(tmp_path / "runs"), *FAST, *resume]
    cases = {
        "--algo 'ppo' (this run: 'sac')": ["fm2gym.baselines.train", *sac],  # once TypeError 'use_sde'
        "--env 'fm2gym/Grasp-v1' (this run: 'fm2gym/GraspDense-v1')": [
            "fm2gym.baselines.train",
            *_train_args(
                _conf(tmp_path, "fm2gym/GraspDense-v1"), tmp_path / "runs", *resume, env_id="fm2gym/GraspDense-v1"
            ),
        ],
        "--reward-type 'sparse' (this run: 'dense')": [  # once the sparse reward's experience went on silently
            "fm2gym.baselines.train",
            *_train_args(_conf(tmp_path), tmp_path / "runs", *resume, "--reward-type", "dense"),
        ],
    }
    for message, result in zip(cases, _cli(*cases.values()), strict=True):
        _refused(result, message, str(tiny_run / "run.json"), code=1)
    assert not (tmp_path / "runs").exists()


# --- 9: bc's learning rate and a diverged policy -----------------------------------------------------------------
def test_bc_refuses_a_learning_rate_that_is_not_positive_and_finite(dataset_dir, tmp_path):
    base = ["fm2gym.baselines.bc", "--dataset-dir", str(dataset_dir), "--dataset-id", "fm2gym/grasp/expert-v1"]
    values = ("inf", "nan", "0", "-1")
    results = _cli(*([*base, "--epochs", "1", "--lr", v, "--out", str(tmp_path / f"{v}.pt")] for v in values))
    for value, result in zip(values, results, strict=True):
        _refused(result, f"--lr must be a positive, finite learning rate, got {float(value)}", code=2)
    assert not list(tmp_path.glob("*.pt"))  # no NaN policy saved
    with pytest.raises(ValueError, match="lr must be a positive, finite learning rate, got inf"):
        bc.train_bc(demos.load("fm2gym/grasp/expert-v1", dataset_dir), 1, lr=float("inf"))


def test_a_policy_whose_weights_are_not_finite_is_not_saved(tmp_path):
    policy = bc.BCPolicy(4, 2, hidden=(8,))
    with torch.no_grad():
        policy.net[0].weight[0, 0] = float("nan")
    with pytest.raises(ValueError, match=r"not saving .*net\.0\.weight are not finite .*training diverged"):
        policy.save(tmp_path / "diverged.pt")
    assert not (tmp_path / "diverged.pt").exists()


# --- 10: an --out that cannot be written, a damaged policy or dataset --------------------------------------------
def test_an_out_that_is_a_file_or_under_one_is_refused_before_the_work(tmp_path, dataset_dir):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    below = a_file / "sub"
    evaluate_ = ["fm2gym.baselines.evaluate", "--env", ENV_ID, "--agent", "random", "--episodes", "1", "--out"]
    bc_ = ["fm2gym.baselines.bc", "--dataset-dir", str(dataset_dir), "--dataset-id", "fm2gym/grasp/expert-v1"]
    cases = {
        f"evaluate.py: --out {str(a_file)!r} is a file, not a folder": [*evaluate_, str(a_file)],
        f"evaluate.py: --out {str(below)!r}: {str(a_file)!r} is a file": [*evaluate_, str(below)],
        f"train.py: --log-dir {str(a_file)!r} is a file, not a folder": [
            "fm2gym.baselines.train",
            *_train_args(_conf(tmp_path), a_file),
        ],
        f"--out {str(below / 'm.pt')!r}: {str(a_file)!r} is a file, not a folder": [*bc_, "--out", str(below / "m.pt")],
        f"--out {str(tmp_path)!r}: is a folder": [*bc_, "--out", str(tmp_path)],
    }
    for message, result in zip(cases, _cli(*cases.values()), strict=True):
        _refused(result, message)
        assert "successful" not in result["stderr"] and "epoch 1" not in result["stderr"]  # no work done
    assert a_file.read_text() == "not a folder"


def test_an_out_that_is_not_writable_is_refused(tmp_path, dataset_dir, monkeypatch, capsys):
    # As root every folder is writable to access(2), whatever its mode: what access says is what counts.
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    new = tmp_path / "new"
    with pytest.raises(ValueError, match=re.escape(f"--out '{new}': '{tmp_path}' is not writable")):
        evaluate.main(["--env", ENV_ID, "--agent", "random", "--episodes", "1", "--out", str(new)])
    with pytest.raises(ValueError, match=re.escape(f"--log-dir '{new}': '{tmp_path}' is not writable")):
        train.main(_train_args(_conf(tmp_path), new))
    with pytest.raises(SystemExit):
        bc.main(
            ["--dataset-dir", str(dataset_dir), "--dataset-id", "fm2gym/grasp/expert-v1", "--out", str(new / "m.pt")]
        )
    assert f"--out '{new / 'm.pt'}': '{tmp_path}' is not writable" in capsys.readouterr().err
    assert not new.exists()


def test_a_damaged_policy_or_dataset_is_named_with_what_is_wrong(tmp_path, dataset_dir):
    empty, half = tmp_path / "empty.pt", tmp_path / "half.pt"
    empty.touch()
    bc.BCPolicy(4, 2, hidden=(8,)).save(half)
    half.write_bytes(half.read_bytes()[: half.stat().st_size // 2])
    broken = {}
    for kind in ("truncated", "bad_json", "no_spec"):
        root = tmp_path / kind
        shutil.copytree(dataset_dir, root)
        data = demos.dataset_path("fm2gym/grasp/expert-v1", root) / "data"
        if kind == "truncated":
            (data / "main_data.hdf5").write_bytes((data / "main_data.hdf5").read_bytes()[:1000])
        else:
            (data / "metadata.json").write_text('{"total_episodes":' if kind == "bad_json" else "{}")
        broken[kind] = (root, data)
    bc_ = ["fm2gym.baselines.bc", "--dataset-id", "fm2gym/grasp/expert-v1", "--out", str(tmp_path / "m.pt")]
    evaluate_ = ["fm2gym.baselines.evaluate", "--env", ENV_ID, "--episodes", "1", "--out", str(tmp_path / "eval")]
    results = _cli(
        [*evaluate_, "--agent", str(empty)],
        [*evaluate_, "--agent", str(half)],
        *([*bc_, "--dataset-dir", str(root)] for root, _ in broken.values()),
    )
    _refused(results[0], f"evaluate.py: {empty} is empty (0 bytes)", code=1)  # once an EOFError
    _refused(results[1], f"evaluate.py: {half} cannot be read as a behaviour-cloning policy", code=1)
    (_, truncated), (_, bad_json), (_, no_spec) = broken.values()
    _refused(results[2], f"{truncated / 'main_data.hdf5'} cannot be read", "truncated file", code=2)  # once h5py's
    _refused(results[3], f"{bad_json / 'metadata.json'} cannot be read", "Expecting value", code=2)
    _refused(results[4], f"{no_spec / 'metadata.json'} cannot be read", code=2)  # once an AssertionError
    assert not (tmp_path / "m.pt").exists()


# --- 13: the five-finger ids' hyperparameters -------------------------------------------------------------------
def test_every_five_finger_id_has_its_three_finger_twins_entry():
    five = [i for i in gym.registry if i.startswith("fm2gym/FiveFinger")]
    assert len(five) >= 16
    for algo in ("ppo", "sac", "tqc"):
        table = yaml.safe_load((config.HYPERPARAMS_DIR / f"{algo}.yml").read_text())
        twins = [(i, i.replace("FiveFinger", "", 1)) for i in five if i.replace("FiveFinger", "", 1) in table]
        assert len(twins) >= 10, (algo, twins)
        for env_id, twin in twins:
            assert config.read_hyperparams(algo, env_id) == config.read_hyperparams(algo, twin), (algo, env_id)
            args = train.parse_args(["--algo", algo, "--env", env_id, "--log-dir", "unused"])
            assert train.resolve_settings(args).n_timesteps >= 1  # train resolves it: nothing is built


@pytest.mark.slow
def test_tqc_trains_a_few_steps_on_a_five_finger_id_with_its_shipped_entry(tmp_path):
    small = '{"learning_starts": 110, "batch_size": 32, "buffer_size": 2000}'  # HER samples after one episode
    run = train.main(
        ["--algo", "tqc", "--env", "fm2gym/FiveFingerGrasp-v1", "--log-dir", str(tmp_path), "--n-timesteps", "150"]
        + ["--hyperparams", small, *FAST]
    )
    assert json.loads((run / "run.json").read_text())["status"] == "done"
