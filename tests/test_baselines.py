"""The SB3 baselines: each algorithm trains, saves, resumes, loads and is evaluated; bad input stops early."""

import json
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from fm2gym.baselines import config, evaluate, train
from stable_baselines3 import PPO

# Small networks and batches: the point is the pipeline end to end, not learning.
SMALL = {
    "ppo": {"n_envs": 2, "normalize": True, "n_steps": 250, "batch_size": 100, "n_epochs": 2},
    "sac": {"learning_starts": 200, "batch_size": 64, "buffer_size": 5000},
    "tqc": {
        "learning_starts": 200,
        "batch_size": 64,
        "buffer_size": 5000,
        "replay_buffer_class": "HerReplayBuffer",
        "replay_buffer_kwargs": "dict(goal_selection_strategy='future', n_sampled_goal=2, copy_info_dict=True)",
        "policy_kwargs": "dict(net_arch=[32, 32], n_critics=2)",
    },
}


def _conf(tmp_path, algo, env_id, **extra):
    params = {"n_timesteps": 1000, "policy": "MultiInputPolicy", **SMALL[algo], **extra}
    path = tmp_path / f"{algo}.yml"
    path.write_text(yaml.safe_dump({env_id: params}))
    return path


def _train(tmp_path, algo, env_id, *more):
    args = ["--algo", algo, "--env", env_id, "--conf-file", str(_conf(tmp_path, algo, env_id)), "--object", "box"]
    args += ["--log-dir", str(tmp_path / "runs"), "--eval-freq", "500", "--eval-episodes", "1"]
    return train.main(args + ["--checkpoint-freq", "500", "--no-progress-bar", *more])


@pytest.mark.parametrize(
    "algo, env_id", [("ppo", "fm2gym/ApproachDense-v0"), ("sac", "fm2gym/GraspDense-v0"), ("tqc", "fm2gym/Grasp-v0")]
)
def test_each_algorithm_trains_saves_loads_and_is_evaluated(tmp_path, algo, env_id):
    run = _train(tmp_path, algo, env_id)
    info = json.loads((run / "run.json").read_text())
    assert info["algo"] == algo and info["num_timesteps"] >= 1000
    assert (run / "model.zip").is_file() and (run / "evaluations.npz").is_file()
    assert sorted(p.name for p in (run / "checkpoints").glob("model_*_steps.zip"))  # checkpoints to resume from
    evals = np.load(run / "evaluations.npz")
    assert "successes" in evals and len(evals["timesteps"]) >= 1
    assert "is_success" in (run / "monitor" / "0.monitor.csv").read_text().splitlines()[1]
    out = tmp_path / "eval"
    report = evaluate.main(
        ["--env", env_id, "--object", "box", "--episodes", "2", "--agent", "random", "--agent", str(run / "model.zip")]
        + ["--curves", str(run), "--out", str(out)]
    )
    for label in ("random", run.name):
        rows, summary = report["agents"][label]["episodes"], report["agents"][label]["summary"]
        assert summary["episodes"] == len(rows) == 2
        assert summary["successes"] == sum(r["success"] for r in rows)  # the count is of these episodes
    assert [r["seed"] for r in report["agents"]["random"]["episodes"]] == [
        r["seed"] for r in report["agents"][run.name]["episodes"]
    ]  # both agents on the same seeds
    assert (out / "results.md").read_text().count("|") > 20 and (out / "curves.png").stat().st_size > 0


def test_training_resumes_from_a_checkpoint_with_its_replay_buffer(tmp_path):
    run = _train(tmp_path, "tqc", "fm2gym/Grasp-v0")
    with pytest.raises(ValueError, match="already holds a run .model.zip, run.json.: pass --resume"):
        _train(tmp_path, "tqc", "fm2gym/Grasp-v0")  # a fresh run would replace the finished one
    checkpoint = run / "checkpoints" / "model_500_steps.zip"
    assert (run / "checkpoints" / "model_replay_buffer_500_steps.pkl").is_file()
    before = np.load(run / "evaluations.npz")["timesteps"].tolist()
    episodes = len((run / "monitor" / "0.monitor.csv").read_text().splitlines())
    resumed = _train(tmp_path, "tqc", "fm2gym/Grasp-v0", "--resume", str(checkpoint))  # into the same run
    assert resumed == run
    info = json.loads((run / "run.json").read_text())
    assert info["num_timesteps"] >= 1500 and info["resumed_from"] == str(checkpoint)  # 500, then 1000 more
    after = np.load(run / "evaluations.npz")["timesteps"].tolist()
    # the curve keeps the evaluations up to the checkpoint and goes on from there
    assert after[0] == before[0] == 500 and after == sorted(set(after)) and after[-1] >= 1500
    assert len((run / "monitor" / "0.monitor.csv").read_text().splitlines()) > episodes


def test_ppo_resumes_with_its_observation_normaliser(tmp_path):
    import pickle

    def statistics():
        with open(run / "vecnormalize.pkl", "rb") as f:
            return pickle.load(f).obs_rms["observation"]

    run = _train(tmp_path, "ppo", "fm2gym/ApproachDense-v0", "--eval-freq", "0")
    mean = statistics().mean.copy()
    _train(tmp_path, "ppo", "fm2gym/ApproachDense-v0", "--eval-freq", "0", "--resume", str(run / "model.zip"))
    resumed = statistics()
    assert resumed.count > 2000  # the saved statistics went on counting, not a fresh normaliser
    assert np.isfinite(resumed.mean).all() and not np.array_equal(resumed.mean, mean)


def test_the_expert_on_the_same_seeds_as_the_agents(tmp_path):
    report = evaluate.main(
        ["--env", "fm2gym/Grasp-v0", "--object", "box", "--episodes", "2", "--agent", "expert", "--agent", "random"]
        + ["--out", str(tmp_path)]
    )
    expert, rand = report["agents"]["expert"], report["agents"]["random"]
    assert [r["seed"] for r in expert["episodes"]] == [r["seed"] for r in rand["episodes"]] == [1000, 1001]
    assert expert["summary"]["success_rate"] == 1.0 and rand["summary"]["success_rate"] == 0.0
    assert expert["summary"]["grasp_rate"] == 1.0
    assert expert["summary"]["contact_error"] < 0.01 and expert["summary"]["epsilon"] > 0
    lo, hi = expert["summary"]["success_ci95"]
    assert 0 < lo < 1 and hi == pytest.approx(1.0)


def test_the_shipped_hyperparameter_files_are_valid():
    for algo in ("ppo", "sac", "tqc"):
        table = yaml.safe_load((config.HYPERPARAMS_DIR / f"{algo}.yml").read_text())
        for env_id in table:
            config.check_env_id(env_id)
            config.model_kwargs(config.read_hyperparams(algo, env_id))


@pytest.mark.parametrize(
    "args, message",
    [
        (["--algo", "dqn", "--env", "fm2gym/Grasp-v0"], "unknown algorithm 'dqn'"),
        (["--algo", "tqc", "--env", "fm2gym/Grsp-v0"], "unknown env id 'fm2gym/Grsp-v0'; did you mean fm2gym/Grasp-v0"),
        (["--algo", "tqc", "--env", "fm2gym/Grasp-v0", "--demos", "nowhere"], "--demos 'nowhere' is not a directory"),
        (["--algo", "tqc", "--env", "fm2gym/Grasp-v0", "--resume", "nothing.zip"], "--resume 'nothing.zip' does not"),
    ],
)
def test_bad_algorithm_or_env_stops_before_training(tmp_path, args, message):
    with pytest.raises(ValueError, match=message):
        train.main(args + ["--log-dir", str(tmp_path)])
    assert not any(tmp_path.iterdir())  # nothing was built


@pytest.mark.parametrize(
    "extra, message",
    [
        ({"seed": 3}, "'seed' is set by the command line"),
        ({"learning_rate": "lin_fast"}, "learning_rate 'lin_fast': expected a number or 'lin_<initial value>'"),
        ({"policy_kwargs": "dict(net_arch=[64, 64)"}, "cannot evaluate"),
    ],
)
def test_a_bad_hyperparameter_value_is_named_before_training(tmp_path, extra, message):
    conf = _conf(tmp_path, "tqc", "fm2gym/Grasp-v0", **extra)
    with pytest.raises(ValueError, match=message):
        train.main(["--algo", "tqc", "--env", "fm2gym/Grasp-v0", "--conf-file", str(conf), "--log-dir", str(tmp_path)])


def test_a_broken_hyperparameter_file_is_named(tmp_path):
    conf = tmp_path / "bad.yml"
    conf.write_text("fm2gym/Grasp-v0:\n")
    with pytest.raises(ValueError, match="expected a mapping of settings"):
        config.read_hyperparams("tqc", "fm2gym/Grasp-v0", conf)
    conf.write_text("fm2gym/Grasp-v0: [unclosed\n")
    with pytest.raises(ValueError, match="is not valid YAML"):
        config.read_hyperparams("tqc", "fm2gym/Grasp-v0", conf)
    with pytest.raises(ValueError, match="unknown env id 'CartPole-v1'"):
        config.check_env_id("CartPole-v1")


def test_a_misspelled_hyperparameter_is_named(tmp_path):
    conf = _conf(tmp_path, "tqc", "fm2gym/Grasp-v0", learning_rat=0.001)
    with pytest.raises(ValueError, match="unknown hyperparameter 'learning_rat' for tqc; did you mean 'learning_rate'"):
        train.main(["--algo", "tqc", "--env", "fm2gym/Grasp-v0", "--conf-file", str(conf), "--log-dir", str(tmp_path)])
    assert not (tmp_path / "tqc_Grasp-v0_fm2_s0").exists()


def test_the_command_line_reports_bad_input_in_one_line():
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "fm2gym.baselines.train", "--algo", "a2c", "--env", "fm2gym/Grasp-v0"],
        capture_output=True,
        text=True,
    )
    assert out.returncode != 0 and "train.py: unknown algorithm 'a2c'" in out.stderr


def test_evaluate_rejects_a_missing_agent(tmp_path):
    with pytest.raises(ValueError, match="agent 'nope.zip'"):
        evaluate.main(["--env", "fm2gym/Grasp-v0", "--agent", "nope.zip", "--out", str(tmp_path)])


@pytest.fixture(scope="module")
def grasp_demos(tmp_path_factory):
    """Two expert episodes of Grasp-v1 (box) as a Minari dataset; the folder it lies under."""
    from fm2gym import demos

    data = tmp_path_factory.mktemp("demos")
    demos.collect("fm2gym/Grasp-v1", 2, data, env_kwargs={"object": "box"}, progress=False)
    return data


def test_expert_demonstrations_seed_the_replay_buffer(tmp_path, grasp_demos):
    from fm2gym import demos

    data = grasp_demos
    steps = sum(len(e.actions) for e in demos.load("fm2gym/grasp/expert-v1", data).iterate_episodes())
    run = _train(tmp_path, "tqc", "fm2gym/Grasp-v1", "--demos", str(data), "--n-timesteps", "300", "--eval-freq", "0")
    info = json.loads((run / "run.json").read_text())
    assert info["demos"] == str(data) and info["num_timesteps"] == 300
    with pytest.raises(ValueError, match="needs an off-policy algorithm"):
        _train(tmp_path, "ppo", "fm2gym/ApproachDense-v1", "--demos", str(data))
    assert steps > 0


def test_seeded_transitions_are_the_demonstrations(tmp_path, grasp_demos):
    from sb3_contrib import TQC
    from stable_baselines3.common.env_util import make_vec_env

    from fm2gym import demos

    data = grasp_demos
    episodes = list(demos.load("fm2gym/grasp/expert-v1", data).iterate_episodes())
    env = make_vec_env("fm2gym/Grasp-v1", n_envs=1, env_kwargs={"object": "box"})
    params = config.read_hyperparams("tqc", "fm2gym/Grasp-v1", _conf(tmp_path, "tqc", "fm2gym/Grasp-v1"))
    model = TQC(env=env, **config.model_kwargs(params))
    added = train.seed_replay_buffer(model, data)
    env.close()
    assert added == sum(len(e.actions) for e in episodes) == model.replay_buffer.size()
    np.testing.assert_array_equal(model.replay_buffer.actions[: len(episodes[0].actions), 0], episodes[0].actions)
    # The infos that v1's rewards read came with them: HER relabels the demonstrations and recomputes.
    last = model.replay_buffer.infos[len(episodes[0].actions) - 1, 0]
    assert last["tip_contacts"] == 3 and not last["other_contact"]  # the expert's grasp, its last step
    batch = model.replay_buffer.sample(64, env=None)
    assert batch.rewards.shape == (64, 1) and set(np.unique(batch.rewards)) <= {-1.0, 0.0}


def test_demonstrations_of_another_id_are_refused(tmp_path, grasp_demos):
    with pytest.raises(ValueError, match="collected on fm2gym/Grasp-v1, the agent trains on fm2gym/GraspDense-v1"):
        _train(tmp_path, "tqc", "fm2gym/GraspDense-v1", "--demos", str(grasp_demos))


def test_a_behaviour_clone_is_evaluated_like_any_agent(tmp_path, grasp_demos):
    from fm2gym.baselines import bc

    from fm2gym import demos

    policy, _ = bc.train_bc(demos.load("fm2gym/grasp/expert-v1", grasp_demos), epochs=2)
    path = policy.save(tmp_path / "bc.pt")
    report = evaluate.main(
        ["--env", "fm2gym/Grasp-v1", "--object", "box", "--episodes", "1", "--agent", f"clone={path}"]
        + ["--out", str(tmp_path / "eval")]
    )
    assert report["agents"]["clone"]["summary"]["episodes"] == 1
    assert report["agents"]["clone"]["features"] == "fm2"


def test_demonstrations_of_other_observations_are_refused(tmp_path, grasp_demos):
    with pytest.raises(ValueError, match="--demos: dataset 'fm2gym/grasp/expert-v1' has observation/action spaces"):
        _train(tmp_path, "tqc", "fm2gym/Grasp-v1", "--demos", str(grasp_demos), "--features", "none")


def test_evaluate_refuses_two_agents_of_one_label(tmp_path):
    with pytest.raises(ValueError, match="two agents share a label"):
        evaluate.main(["--env", "fm2gym/Grasp-v0", "--agent", "random", "--agent", "random", "--out", str(tmp_path)])


def test_the_zoos_normalize_dict_reaches_vecnormalize(tmp_path):
    import pickle

    conf = _conf(tmp_path, "ppo", "fm2gym/ApproachDense-v0", normalize="dict(norm_obs=True, norm_reward=False)")
    run = train.main(
        ["--algo", "ppo", "--env", "fm2gym/ApproachDense-v0", "--conf-file", str(conf), "--log-dir", str(tmp_path)]
        + ["--n-timesteps", "500", "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar"]
    )
    with open(run / "vecnormalize.pkl", "rb") as f:
        saved = pickle.load(f)
    assert saved.norm_obs and not saved.norm_reward


def test_the_fm2_reward_is_shaped_at_the_agent_s_discount(tmp_path):
    conf = _conf(tmp_path, "ppo", "fm2gym/Grasp-v1", gamma=0.9)
    base = ["--algo", "ppo", "--env", "fm2gym/Grasp-v1", "--conf-file", str(conf), "--log-dir", str(tmp_path)]
    base += ["--n-timesteps", "64", "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar", "--overwrite"]
    run = train.main(base + ["--reward-type", "fm2"])
    kwargs = json.loads((run / "run.json").read_text())["env_kwargs"]
    assert kwargs["reward_type"] == "fm2" and kwargs["gamma"] == 0.9
    run = train.main(base + ["--reward-type", "dense"])  # the other rewards have no discount of their own
    assert "gamma" not in json.loads((run / "run.json").read_text())["env_kwargs"]


def test_an_interrupted_save_keeps_the_last_good_file(tmp_path):
    good = tmp_path / "model.zip"
    good.write_bytes(b"the last good model")

    def interrupted(path):
        path.write_bytes(b"half a mod")
        raise KeyboardInterrupt  # a second Ctrl-C during the save

    with pytest.raises(KeyboardInterrupt):
        train.atomic_write(good, interrupted)
    assert good.read_bytes() == b"the last good model" and sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]
    train.atomic_write(good, lambda path: path.write_bytes(b"a new model"))
    assert good.read_bytes() == b"a new model" and sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]


def test_a_run_shorter_than_its_eval_freq_is_evaluated_at_its_end(tmp_path):
    run = _train(tmp_path, "sac", "fm2gym/GraspDense-v0", "--eval-freq", "5000")  # 1000 steps in all
    timesteps = np.load(run / "evaluations.npz")["timesteps"].tolist()
    assert timesteps == [1000]


_SLOW_SAVE = """
import sys, time
import stable_baselines3
from fm2gym.baselines import train

learn, save = stable_baselines3.PPO.learn, stable_baselines3.PPO.save

def announced_learn(self, *args, **kwargs):
    print("learning", flush=True)
    return learn(self, *args, **kwargs)

def slow_save(self, path, *args, **kwargs):
    save(self, path, *args, **kwargs)
    print("saving", flush=True)
    time.sleep(120)  # still inside model.save when the second Ctrl-C comes

stable_baselines3.PPO.learn, stable_baselines3.PPO.save = announced_learn, slow_save
train.main(sys.argv[1:])
"""


def test_ctrl_c_twice_during_the_final_save_keeps_the_last_good_model(tmp_path):
    run = _train(tmp_path, "ppo", "fm2gym/ApproachDense-v1", "--eval-freq", "0", "--checkpoint-freq", "0")
    good = (run / "model.zip").read_bytes()
    args = ["--algo", "ppo", "--env", "fm2gym/ApproachDense-v1", "--object", "box", "--no-progress-bar"]
    args += ["--conf-file", str(_conf(tmp_path, "ppo", "fm2gym/ApproachDense-v1", n_timesteps=10**7))]
    args += ["--log-dir", str(tmp_path / "runs"), "--eval-freq", "0", "--checkpoint-freq", "0"]
    args += ["--resume", str(run / "model.zip")]
    # Ctrl-C as a terminal sends it: the child's SIGINT at its default even where the tests run in a shell's
    # background (`make test &`), whose children inherit SIGINT ignored and so never raise KeyboardInterrupt.
    child = subprocess.Popen(
        [sys.executable, "-c", _SLOW_SAVE, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert child.stdout.readline().strip() == "learning", child.stderr.read()
    time.sleep(2.0)
    # The first Ctrl-C: training stops and the final save begins. Once, on a loaded machine, the child learnt
    # on after it: it is sent again every 5 s until the save has begun (at most a minute, never a hang).
    for _ in range(12):
        child.send_signal(signal.SIGINT)
        if select.select([child.stdout], [], [], 5.0)[0]:
            break
    else:
        child.kill()
        pytest.fail("training did not stop on Ctrl-C within a minute")
    assert child.stdout.readline().strip() == "saving", child.stderr.read()
    child.send_signal(signal.SIGINT)  # the second, during model.save
    assert child.wait(timeout=60) != 0
    assert (run / "model.zip").read_bytes() == good
    assert not [p.name for p in run.iterdir() if p.name.startswith(".")]  # no temporary file left
    PPO.load(run / "model.zip")
