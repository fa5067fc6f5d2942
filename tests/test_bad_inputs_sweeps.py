"""Hostile and broken input to the zoo's settings, sweeps and reports (issue 35, points 1, 2, 6, 7, 12, 14).

A hyperparameter string is parsed, never run; a sweep writes nowhere but under ``--out``; a failed or unreadable
trial is listed, not lost; ``--reps`` has a ceiling; a local sweep starts its own Ray and a dead ``--address``
is one line. Only the slow test starts Ray.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from fm2gym.baselines import config, report, sweep, train

from fm2gym.cli import main

ROOT = Path(__file__).resolve().parents[1]
HOSTILE = "[torch.os.system('id'),dict()][1]"
#: The settings whose strings the zoo (and fm2gym) evaluate.
EVALUATED = ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs", "normalize", "monitor_kwargs")
SWEEP = "name: s\nalgo: ppo\nenv: fm2gym/GraspDense-v1\nseed: [0]\nn_timesteps: 64\neval_episodes: 2\n"


def _old_eval(text, key=None):
    """config._eval_expression before issue 35: the reference the parser must agree with on trusted strings."""
    import torch
    from stable_baselines3 import HerReplayBuffer

    names = {"dict": dict, "HerReplayBuffer": HerReplayBuffer, "nn": torch.nn, "th": torch, "torch": torch}
    return eval(text, {"__builtins__": {}}, names)  # noqa: S307 - only the shipped, trusted strings


def _same(a, b) -> bool:
    """Equal settings: the same values, classes and (for schedules) the same values along the run."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return type(a) is type(b) and len(a) == len(b) and all(map(_same, a, b))
    if callable(a) and not isinstance(a, type):
        return callable(b) and all(a(p) == b(p) for p in (1.0, 0.5, 0.0))
    return type(a) is type(b) and a == b


def _fake_trial(folder: Path, seed: int, success: float, name: str | None = None) -> Path:
    """A finished trial's results.json, as run_trial writes it (no learning curve)."""
    trial = folder / (name or f"ppo_GraspDense-v1_fm2_dense_random_s{seed}")
    trial.mkdir(parents=True, exist_ok=True)
    results = {
        **{"algo": "ppo", "env": "fm2gym/GraspDense-v1", "features": "fm2", "reward_type": "dense"},
        **{"object": "random", "seed": seed, "n_timesteps": 1000, "machine": "test"},
        "eval_seeds": [sweep.HELD_OUT_SEED, sweep.HELD_OUT_SEED + 1],
        "success": success,
        "successes": [success >= 0.5, success >= 1.0],
        "train_wall_s": 60.0,
        "eval_wall_s": 6.0,
    }
    (trial / "results.json").write_text(json.dumps(results))
    return trial


# 1. A hyperparameter string is parsed, never run.


def test_a_hyperparameter_string_that_runs_code_is_refused_by_name_and_runs_nothing(tmp_path):
    marker = tmp_path / "ran"
    payload = f"[torch.os.system('touch {marker}'),dict()][1]"
    # A sweep file's hyperparams and a named setting: refused before Ray (or the expert) starts.
    for extra in (
        f"hyperparams: {{policy_kwargs: {json.dumps(payload)}}}",
        f"settings: {{a: {{policy_kwargs: {json.dumps(HOSTILE)}}}}}",
    ):
        f = tmp_path / "s.yml"
        f.write_text(SWEEP + extra + "\n")
        with pytest.raises(ValueError, match="policy_kwargs"):
            sweep.check_trials(sweep.trials(sweep.read_sweep(f)))
        with pytest.raises(SystemExit):
            main(["sweep", str(f), "--out", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()
    # A zoo file's entry, and train's --hyperparams on top of the shipped file.
    conf = tmp_path / "ppo.yml"
    conf.write_text(yaml.safe_dump({"fm2gym/GraspDense-v1": {"n_timesteps": 64, "policy_kwargs": payload}}))
    with pytest.raises(ValueError, match=r"policy_kwargs .*torch\.os\.system.* is not allowed"):
        config.model_kwargs(config.read_hyperparams("ppo", "fm2gym/GraspDense-v1", conf))
    base = ["--algo", "ppo", "--env", "fm2gym/GraspDense-v1", "--log-dir", str(tmp_path / "runs"), "--n-envs", "1"]
    base += ["--n-timesteps", "64", "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress-bar"]
    for argv in (["--conf-file", str(conf)], ["--hyperparams", json.dumps({"policy_kwargs": HOSTILE})]):
        with pytest.raises(ValueError, match="policy_kwargs"):
            train.main(base + argv)
    assert not marker.exists()
    # The other evaluated settings, and the other shapes of code: each refused, naming its key.
    for key, text in [
        ("normalize", "__import__('os').system('id')"),
        ("monitor_kwargs", "dict(info_keywords=open('/etc/passwd').read())"),
        ("replay_buffer_class", "HerReplayBuffer.__init__.__globals__"),
        ("policy_kwargs", "dict(activation_fn=nn.modules.activation.os)"),
        ("policy_kwargs", "(lambda: 1)()"),
        ("policy_kwargs", "[x for x in ()]"),
        ("policy_kwargs", "dict(a=1)['a']"),
        ("policy_kwargs", "dict(**{'a': 1})"),
        ("policy_kwargs", "nn.ReLU()"),
        ("policy_kwargs", "2 ** 2 ** 40"),
    ]:
        params = {"n_timesteps": 1, key: text}
        with pytest.raises(ValueError, match=f"^{key} .* is not allowed"):
            {"normalize": config.normalize_kwargs, "monitor_kwargs": config.monitor_kwargs}.get(
                key, config.model_kwargs
            )(params)


def _shipped():
    """(where, algo, settings) of every hyperparameter file's entry and every sweep file's overrides."""
    for path in sorted((ROOT / "baselines" / "hyperparams").glob("*.yml")):
        for env_id, params in yaml.safe_load(path.read_text()).items():
            yield f"{path.name} [{env_id}]", path.stem, env_id, params
    files = [
        *(ROOT / "baselines" / "sweeps").glob("*.yml"),
        *(ROOT / "docs" / "results" / "sweeps").glob("*/sweep.yml"),
    ]
    for path in sorted(files):
        spec = yaml.safe_load(path.read_text())
        for label, overrides in {"hyperparams": spec.get("hyperparams") or {}, **(spec.get("settings") or {})}.items():
            for algo in spec["algo"] if isinstance(spec["algo"], list) else [spec["algo"]]:
                if algo in ("bc", "dagger"):  # imitation: no SB3 hyperparameters (baselines/sweep_bc.py)
                    continue
                for env_id in spec["env"] if isinstance(spec["env"], list) else [spec["env"]]:
                    params = config.with_overrides(algo, config.read_hyperparams(algo, env_id), overrides)
                    yield f"{path.relative_to(ROOT)} {label}", algo, env_id, params


def test_every_shipped_setting_reads_as_the_old_evaluator_read_it(monkeypatch):
    new = config._eval_expression
    read = (config.model_kwargs, config.normalize_kwargs, config.monitor_kwargs)
    seen = set()
    for where, _, _, params in _shipped():
        ours = [f(params) for f in read]
        with monkeypatch.context() as m:
            m.setattr(config, "_eval_expression", _old_eval)
            theirs = [f(params) for f in read]
        assert all(map(_same, ours, theirs)), where
        seen.update(params[k] for k in EVALUATED if isinstance(params.get(k), str))
    assert {"HerReplayBuffer", "dict(net_arch=[64, 64])", "dict(net_arch=[256, 256])"} <= seen
    # The zoo's own conventions too (its files for other envs): activations, optimisers, signs, literals.
    zoo = [
        "dict(activation_fn=nn.ReLU, net_arch=dict(pi=[64], vf=[64]), log_std_init=-2, ortho_init=False)",
        "dict(optimizer_class=th.optim.Adam, optimizer_kwargs=dict(eps=1e-5), activation_fn=th.nn.Tanh)",
        "dict(net_arch=dict(qf=[400, 300], pi=[256]), activation_fn=torch.nn.LeakyReLU, n_critics=2)",
        "{'norm_obs': True, 'norm_reward': False, 'gamma': 0.99}",
        "dict(info_keywords=('is_success',))",
        "dict(goal_selection_strategy='future', n_sampled_goal=4, copy_info_dict=True)",
        "dict(use_sde=True, log_std_init=-3.5, full_std=+1, squash_output=None)",
    ]
    for text in sorted(seen) + zoo:
        assert _same(new(text), _old_eval(text)), text


# 2. Nothing written outside --out.


def test_a_sweep_name_must_be_one_plain_path_component(tmp_path):
    f = tmp_path / "s.yml"
    for name in ("..", ".", "../x", "/tmp/x", "a/b", "a\\b", "", "x/.."):
        f.write_text(SWEEP.replace("name: s", f"name: {json.dumps(name)}"))
        with pytest.raises(ValueError, match=r"one plain path component.*got " + re.escape(repr(name))):
            sweep.read_sweep(f)
    for features in ("../../../evil", "a/b"):  # a grid value makes the trial's folder: it must stay one too
        f.write_text(SWEEP + f"features: {json.dumps(features)}\n")
        with pytest.raises(ValueError, match="is not one plain path component"):
            sweep.trials(sweep.read_sweep(f))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yml"]


def test_sweep_and_report_write_only_under_their_folder(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("keep")
    folder = tmp_path / "s"
    _fake_trial(folder, 0, 1.0)
    (folder / "aggregate.json").symlink_to(outside)  # a report through it would write outside its folder
    with pytest.raises(ValueError, match="outside"):
        report.write_report(folder, reps=100)
    assert outside.read_text() == "keep" and not (folder / "report.md").exists()
    assert report._under(folder, folder / "x" / "y") == folder / "x" / "y"
    for path in (folder / ".." / "x", folder / "aggregate.json", tmp_path):
        with pytest.raises(ValueError, match="outside"):
            report._under(folder, path)
    # The sweep's folder, OUT/<name>, a link to elsewhere: refused before anything is written there.
    (tmp_path / "out").mkdir()
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "out" / "s").symlink_to(tmp_path / "elsewhere")
    (tmp_path / "s.yml").write_text(SWEEP)
    with pytest.raises(ValueError, match="outside"):
        sweep.run_sweep(tmp_path / "s.yml", tmp_path / "out", reps=100)
    assert not any((tmp_path / "elsewhere").iterdir())


# 6. A failed trial is listed; values SB3 refuses are named before Ray starts.


def _no_ray(*args, **kwargs):
    raise AssertionError("the sweep went on to its work: Ray or the expert was started")


@pytest.mark.parametrize(
    "setting, key",
    [
        ("{batch_size: 0}", "batch_size"),
        ("{batch_size: 1}", "batch_size"),  # PPO normalises advantages over a batch
        ("{n_steps: 0}", "n_steps"),
        ("{n_steps: 1, n_envs: 1}", "n_steps"),
        ("{n_envs: 0}", "n_envs"),
        ("{gamma: 2}", "gamma"),
        ("{gae_lambda: -0.1}", "gae_lambda"),
        ("{policy_kwargs: 'dict(net_arch=[64, 0])'}", "policy_kwargs"),
        ("{policy_kwargs: 'dict(net_arch=dict(pi=[64], vf=[2.5]))'}", "policy_kwargs"),
        ("{n_epochs: 1.5}", "n_epochs"),
    ],
)
def test_a_value_sb3_refuses_is_named_with_its_setting_before_ray_starts(tmp_path, monkeypatch, setting, key):
    monkeypatch.setattr(sweep, "_tune", _no_ray)
    monkeypatch.setattr(sweep, "expert_results", _no_ray)
    monkeypatch.setattr(sweep, "floor_results", _no_ray)
    f = tmp_path / "s.yml"
    f.write_text(SWEEP + f"settings: {{good: {{}}, bad: {setting}}}\n")
    with pytest.raises(ValueError, match=f"setting 'bad' .*: {key} "):
        sweep.run_sweep(f, tmp_path / "out", reps=100)
    assert not (tmp_path / "out").exists()


def test_a_negative_seed_is_refused(tmp_path):
    f = tmp_path / "s.yml"
    f.write_text(SWEEP.replace("seed: [0]", "seed: [0, -1]"))
    with pytest.raises(ValueError, match=r"seed must be whole numbers, at least 0, got \[0, -1\]"):
        sweep.read_sweep(f)


def test_a_trial_s_error_comes_back_as_one_line_not_a_traceback(tmp_path):
    (t,) = sweep.trials(sweep.read_sweep(_write(tmp_path / "s.yml", SWEEP)))
    out = sweep._run_or_error({**t, "n_timesteps": 0}, str(tmp_path))  # train refuses it at once
    assert list(out) == ["error"] and out["error"].startswith("ValueError: ") and "n-timesteps" in out["error"]
    assert "\n" not in out["error"]

    class Wrapped(Exception):  # as Ray wraps a task's error: its cause, and a traceback in its text
        cause = KeyError("batch_size")

    assert sweep._one_line(Wrapped("Traceback (most recent call last):\n  ...")) == "KeyError: 'batch_size'"


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_a_sweep_with_a_failed_trial_reports_the_others_lists_it_and_exits_non_zero(tmp_path, monkeypatch, capsys):
    f = _write(tmp_path / "s.yml", SWEEP.replace("seed: [0]", "seed: [0, 1]"))

    def tune(todo, sweep_dir, max_concurrent, address):  # seed 0 finishes, seed 1 fails
        assert [t["seed"] for t in todo] == [0, 1]
        _fake_trial(sweep_dir, 0, 1.0, todo[0]["trial"])
        return [{"trial": todo[1]["trial"], "seed": 1, "error": "ValueError: Expected parameter loc ... nan"}]

    monkeypatch.setattr(sweep, "_tune", tune)
    monkeypatch.setattr(sweep, "expert_results", lambda *a: None)
    monkeypatch.setattr(sweep, "floor_results", lambda *a: None)
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", str(f), "--out", str(tmp_path / "out"), "--reps", "100"])
    assert exit_.value.code not in (0, None) and "1 of 2 trials failed" in str(exit_.value.code)
    folder = tmp_path / "out" / "s"
    failed = "ppo_GraspDense-v1_fm2_id_random_s1"
    agg = json.loads((folder / "aggregate.json").read_text())
    assert [r["seeds"] for r in agg["rows"]] == [[0]]
    assert [(x["trial"], x["error"]) for x in agg["failed"]] == [(failed, "ValueError: Expected parameter loc ... nan")]
    text = (folder / "report.md").read_text()
    assert "from 1 trials (1 failed, listed below)" in text and f"| {failed} | ValueError: Expected" in text
    assert json.loads((folder / failed / "error.json").read_text())["error"].startswith("ValueError")
    # The report alone lists it too, and says so.
    capsys.readouterr()
    assert main(["report", str(folder), "--reps", "100"]) == 0
    assert "1 failed trials" in capsys.readouterr().err
    assert json.loads((folder / "aggregate.json").read_text())["failed"][0]["trial"] == failed
    # Once it finishes (a rerun), it is no longer listed.
    _fake_trial(folder, 1, 0.5, failed)
    report.write_report(folder, reps=100)
    assert json.loads((folder / "aggregate.json").read_text())["failed"] == []


# 7. A corrupt trial file is named, skipped and listed.


def test_a_corrupt_trial_file_is_named_skipped_and_listed(tmp_path, capsys):
    folder = tmp_path / "s"
    good = _fake_trial(folder, 0, 1.0)
    truncated = _fake_trial(folder, 1, 0.5) / "results.json"
    truncated.write_text(truncated.read_text()[:40])
    random_npz = _fake_trial(folder, 2, 0.5) / "evaluations.npz"
    random_npz.write_bytes(np.random.default_rng(0).bytes(300))
    nan = _fake_trial(folder, 3, 0.5) / "results.json"
    nan.write_text(nan.read_text().replace('"success": 0.5', '"success": NaN'))
    np.savez(good / "evaluations.npz", timesteps=np.array([500, 1000]), successes=np.array([[0.0, 1.0], [1.0, 1.0]]))
    assert main(["report", str(folder), "--reps", "100"]) == 0
    err = capsys.readouterr().err
    for path in (truncated, random_npz, nan):
        assert str(path) in err
    agg = json.loads((folder / "aggregate.json").read_text())
    assert [r["seeds"] for r in agg["rows"]] == [[0]]
    assert sorted(x["path"] for x in agg["failed"]) == sorted(map(str, (truncated, random_npz, nan)))
    assert "not readable JSON" in next(x["error"] for x in agg["failed"] if x["path"] == str(truncated))
    assert "Failed trials" in (folder / "report.md").read_text()


def test_every_committed_trial_reads_without_a_failure():
    for folder in sorted((ROOT / "docs" / "results" / "sweeps").iterdir()):
        failed = []
        report.load_trials(folder, failed)
        assert failed == [], folder


# 12. --reps has a ceiling.


def test_reps_above_the_documented_maximum_is_a_usage_error_naming_it(tmp_path, capsys):
    f = _write(tmp_path / "s.yml", SWEEP)
    for command in (["report", str(tmp_path)], ["sweep", str(f), "--out", str(tmp_path / "out")]):
        with pytest.raises(SystemExit) as exit_:
            main([*command, "--reps", "1000000001"])
        assert exit_.value.code == 2
        assert (
            "--reps (the bootstrap's resamples) must be at most 1,000,000; got 1,000,000,001" in capsys.readouterr().err
        )
    assert report.MAX_REPS == 1_000_000 and "MAX_REPS" in report.__doc__
    report.check_reps(report.MAX_REPS)


# 14. A local sweep starts its own Ray; a dead --address is one line.


def test_a_local_sweep_starts_its_own_ray_whatever_ray_address_names(tmp_path, monkeypatch):
    import ray

    calls = []

    class Stop(Exception):
        pass

    def init(**kwargs):
        calls.append(kwargs)
        raise Stop

    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")  # a cluster that is gone
    monkeypatch.setenv("RAY_CHDIR_TO_TRIAL_DIR", "0")
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", init)
    monkeypatch.setattr(ray, "shutdown", lambda: None)
    with pytest.raises(Stop):
        sweep._tune([{"trial": "t"}], tmp_path, 2, None)
    assert calls[0]["address"] == "local" and calls[0]["num_cpus"] == 2
    with pytest.raises(Stop):
        sweep._tune([{"trial": "t"}], tmp_path, 2, "10.1.2.3:6379")
    assert calls[1]["address"] == "10.1.2.3:6379" and calls[1]["num_cpus"] is None


def test_an_unreachable_cluster_is_a_one_line_error_naming_it(tmp_path):
    f = _write(tmp_path / "s.yml", SWEEP)
    command = [sys.executable, "-m", "fm2gym.cli", "sweep", str(f), "--out", str(tmp_path / "out")]
    done = subprocess.run([*command, "--address", "127.0.0.1:1"], capture_output=True, text=True, timeout=90)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-2000:]
    last = done.stderr.strip().splitlines()[-1]
    assert "--address '127.0.0.1:1': no Ray cluster answers there" in last, done.stderr[-2000:]
    assert not (tmp_path / "out").exists()
    for address, match in (("nowhere", "expected host:port"), ("ray://127.0.0.1:1", "no Ray cluster answers")):
        with pytest.raises(ValueError, match=match):
            sweep.check_address(address, timeout=2)


# The whole of it on Ray: one trial fails inside SB3, the other finishes, with a dead RAY_ADDRESS set.


@pytest.mark.slow
def test_a_real_sweep_with_a_failing_trial_on_ray(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")
    f = _write(
        tmp_path / "s.yml",
        SWEEP.replace("eval_episodes: 2", "eval_episodes: 1")
        + "eval_freq: 64\ncurve_episodes: 1\nhyperparams: {n_envs: 1, n_steps: 32, batch_size: 32, n_epochs: 1}\n"
        + "settings: {good: {}, bad: {policy_kwargs: 'dict(no_such_argument=1)'}}\n",
    )
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", str(f), "--out", str(tmp_path / "out"), "--max-concurrent", "2", "--reps", "100"])
    message = str(exit_.value.code)
    assert "1 of 2 trials failed" in message and "no_such_argument" in message, message
    folder = tmp_path / "out" / "s"
    agg = json.loads((folder / "aggregate.json").read_text())
    assert {r["setting"] for r in agg["rows"]} == {"good"}
    ((failed),) = agg["failed"]
    assert failed["trial"].endswith("_bad") and failed["error"].startswith("TypeError") and "\n" not in failed["error"]
    assert failed["trial"] in (folder / "report.md").read_text()
