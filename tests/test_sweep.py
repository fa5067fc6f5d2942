"""fm2gym sweep and fm2gym report: the grid, Ray Tune trials that a rerun skips, and rliable's statistics."""

import itertools
import json

import numpy as np
import pytest
from fm2gym.baselines import report, sweep, sweep_bc
from scipy.stats import trim_mean

from fm2gym.cli import main


def test_aggregate_iqm_and_interval_match_a_hand_computed_bootstrap():
    scores = [0.0, 0.2, 0.5, 0.9, 1.0]
    # IQM: the mean of the middle half (of five seeds, the middle three).
    assert report.iqm(np.array(scores)[:, None]) == pytest.approx((0.2 + 0.5 + 0.9) / 3)
    # The bootstrap's exact distribution: every one of the 5^5 equally likely resamples of the seeds.
    exact = [trim_mean(np.array(scores)[list(ix)], 0.25) for ix in itertools.product(range(5), repeat=5)]
    lo, hi = np.percentile(exact, [2.5, 97.5])
    point, ci_low, ci_high = report.iqm_interval(scores, reps=50_000)
    assert point == pytest.approx(0.5333333, abs=1e-6)
    assert ci_low == pytest.approx(lo, abs=0.02) and ci_high == pytest.approx(hi, abs=0.02)
    # One configuration against another that differs in features only: a pair; the other key, none.
    trials = [
        {
            "algo": "ppo",
            "env": "fm2gym/GraspDense-v0",
            "features": f,
            "reward_type": "dense",
            "object": "random",
            "seed": s,
            "success": v,
            "n_timesteps": 1000,
            "successes": [True],
            "train_wall_s": 1.0,
            "eval_wall_s": 1.0,
        }
        for f, vals in (("fm2", [1.0, 1.0, 0.9]), ("none", [0.0, 0.1, 0.0]))
        for s, v in enumerate(vals)
    ]
    agg = report.aggregate(trials, reps=2000)
    assert [r["features"] for r in agg["rows"]] == ["fm2", "none"] and agg["rows"][0]["n_seeds"] == 3
    (pair,) = agg["improvement"]
    assert pair["key"] == "features" and pair["probability"] == 1.0  # every fm2 seed beats every none seed


def test_a_bad_sweep_file_names_the_key(tmp_path):
    f = tmp_path / "s.yml"
    f.write_text("name: x\nalgo: ppo\nenv: fm2gym/Grasp-v0\nseed: [0]\nn_timesteps: 10\neval_episodes: 2\nlr: 1\n")
    with pytest.raises(ValueError, match=r"unknown keys \['lr'\]"):
        sweep.read_sweep(f)
    f.write_text("name: x y\nalgo: ppo\nenv: fm2gym/Grasp-v0\nseed: 0\nn_timesteps: 10\neval_episodes: 2\n")
    with pytest.raises(ValueError, match="name must be a folder name"):
        sweep.read_sweep(f)
    f.write_text("name: x\nalgo: ppo\nenv: fm2gym/Grasp-v0\nseed: 0\nn_timesteps: 0\neval_episodes: 2\n")
    with pytest.raises(ValueError, match="n_timesteps must be a whole number of at least 1, got 0"):
        sweep.read_sweep(f)
    f.write_text(
        "name: x\nalgo: ppo\nenv: fm2gym/Grasp-v0\nseed: 0\nn_timesteps: 10\neval_episodes: 2\n"
        "hyperparams: {n_stpes: 8}\n"
    )
    with pytest.raises(SystemExit):
        main(["sweep", str(f), "--out", str(tmp_path / "out")])


def test_a_bad_bootstrap_size_is_refused_before_any_training(tmp_path, capsys):
    f = tmp_path / "s.yml"
    f.write_text("name: x\nalgo: ppo\nenv: fm2gym/Grasp-v0\nseed: 0\nn_timesteps: 10\neval_episodes: 2\n")
    for command in (["sweep", str(f)], ["report", str(tmp_path)]):
        with pytest.raises(SystemExit):
            main([*command, "--out", str(tmp_path / "out"), "--reps", "0"])
        assert "--reps must be at least 1 (bootstrap resamples), got 0" in capsys.readouterr().err
    for reps in (0, 2.5, True):
        with pytest.raises(ValueError, match=f"reps .* must be a whole number, at least 1; got {reps!r}"):
            sweep.run_sweep(f, tmp_path / "out", reps=reps)
        with pytest.raises(ValueError, match="reps"):
            report.write_report(tmp_path, reps=reps)
    assert not (tmp_path / "out").exists()  # nothing written, no Ray started


def test_a_two_trial_sweep_runs_on_ray_tune_and_a_rerun_skips_it(tmp_path, capsys):
    f = tmp_path / "two.yml"
    f.write_text(
        "name: two\nalgo: ppo\nenv: fm2gym/GraspDense-v0\nfeatures: [fm2, none]\nseed: 0\nn_timesteps: 1024\n"
        "eval_episodes: 2\neval_freq: 1024\ncurve_episodes: 1\n"
        "hyperparams: {n_envs: 1, n_steps: 512, batch_size: 64, n_epochs: 1}\n"
    )
    # The intervals' widths are not what this test checks: a small bootstrap keeps its three reports short.
    fast = ["--reps", "500"]
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), "--max-concurrent", "2", *fast]) == 0
    folder = tmp_path / "out" / "two"
    done = sorted(folder.glob("*/results.json"))
    assert [p.parent.name for p in done] == [
        "ppo_GraspDense-v0_fm2_id_random_s0",
        "ppo_GraspDense-v0_none_id_random_s0",
    ]
    for p in done:
        r = json.loads(p.read_text())
        assert r["n_timesteps"] == 1024 and r["eval_seeds"] == [sweep.HELD_OUT_SEED, sweep.HELD_OUT_SEED + 1]
        assert len(r["successes"]) == 2 and r["success"] == np.mean(r["successes"])
        assert len(r["successes_sampled"]) == 2 and r["success_sampled"] == np.mean(r["successes_sampled"])
        assert (p.parent / "evaluations.npz").is_file() and (p.parent / "run.json").is_file()
        # The agents against the planner: the episodes' measures beside success, the expert's and floors' too.
        assert set(r["metrics"]) == set(sweep.METRICS) and r["metrics"]["length"] >= 1
    expert = json.loads(next(folder.glob("expert_*.json")).read_text())
    floors = json.loads(next(folder.glob("floors_*.json")).read_text())
    assert set(expert["metrics"]) == set(sweep.METRICS) and expert["metrics"]["palm_min_clearance"] > 0
    assert sorted(floors["metrics"]) == ["constant", "random", "zero"]
    agg = json.loads((folder / "aggregate.json").read_text())
    # Two trainings, each evaluated by its mean action and by sampled actions: four rows.
    assert sorted((r["features"], r["actions"]) for r in agg["rows"] if not r.get("floor")) == [
        ("fm2", "mean"),
        ("fm2", "sampled"),
        ("none", "mean"),
        ("none", "sampled"),
    ]
    assert sorted(p["key"] for p in agg["improvement"]) == ["actions", "actions", "features", "features"]
    agents = [r for r in agg["rows"] if not r.get("floor")]
    assert all(r["expert"] is not None and r["reward_type"] == "dense" and r["best_floor"] is not None for r in agents)
    assert sorted(r["algo"] for r in agg["rows"] if r.get("floor")) == ["constant", "random", "zero"]
    assert (folder / "report.md").read_text().count("| ppo | fm2gym/GraspDense-v0 |") == 4
    stamps = [p.stat().st_mtime_ns for p in done]
    capsys.readouterr()
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), *fast]) == 0
    assert "2 trials, 2 done, 0 to run" in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in done] == stamps
    # Sampled actions are the policy's samples, not its mean, and the same seeds sample the same episodes.
    from fm2gym.baselines import evaluate

    model, kwargs = str(done[0].parent / "model" / "model.zip"), json.loads((done[0].parent / "run.json").read_text())
    runs = [
        evaluate.run_agent("fm2gym/GraspDense-v0", model, 2, sweep.HELD_OUT_SEED, kwargs["env_kwargs"], deterministic=d)
        for d in (False, False, True)
    ]
    distances = [[r["goal_distance"] for r in rows] for rows in runs]
    assert distances[0] == distances[1] and distances[0] != distances[2]
    # A trial finished before the sampled evaluation existed gets it on a rerun, from its model; the same
    # sampling seeds give the same episodes.
    old = json.loads(done[0].read_text())
    done[0].write_text(json.dumps({k: v for k, v in old.items() if "sampled" not in k and k != "metrics"}))
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), *fast]) == 0
    assert "1 finished trials given sampled actions or the episodes' measures" in capsys.readouterr().out
    again = json.loads(done[0].read_text())
    assert again["successes_sampled"] == old["successes_sampled"]
    timed = ("wall_time",)  # the clock's, not the episodes'
    assert {k: v for k, v in again["metrics"].items() if k not in timed} == {
        k: v for k, v in old["metrics"].items() if k not in timed
    }
    assert done[1].stat().st_mtime_ns == stamps[1]


def test_the_grid_runs_seed_by_seed(tmp_path):
    f = tmp_path / "s.yml"
    f.write_text(
        "name: x\nalgo: ppo\nenv: fm2gym/Grasp-v0\nfeatures: [fm2, none]\nreward_type: [dense, fm2]\nseed: [0, 1]\n"
        "n_timesteps: 10\neval_episodes: 2\n"
    )
    grid = sweep.trials(sweep.read_sweep(f))
    assert [t["seed"] for t in grid] == [0, 0, 0, 0, 1, 1, 1, 1]  # a sweep stopped part way: equal seeds each
    assert len({t["trial"] for t in grid}) == 8 and grid[0]["trial"] == "ppo_Grasp-v0_fm2_dense_random_s0"


def _fake_trial(folder, reward_type, seed, success):
    """A finished trial's results.json, as run_trial writes it (no learning curve)."""
    trial = folder / f"ppo_GraspDense-v1_fm2_{reward_type}_random_s{seed}"
    trial.mkdir(parents=True)
    results = {
        "algo": "ppo",
        "env": "fm2gym/GraspDense-v1",
        "features": "fm2",
        "reward_type": reward_type,
        "object": "random",
        "seed": seed,
        "n_timesteps": 1000,
        "eval_seeds": [sweep.HELD_OUT_SEED, sweep.HELD_OUT_SEED + 1],
        "success": success,
        "successes": [success >= 0.5, success >= 1.0],
        "train_wall_s": 60.0,
        "eval_wall_s": 6.0,
        "machine": "test",
    }
    (trial / "results.json").write_text(json.dumps(results))
    return trial


def test_report_rows_of_sampled_actions_are_the_same_trainings_other_evaluation(tmp_path):
    folder = tmp_path / "s"
    for seed, (mean, sampled) in enumerate([(0.5, 1.0), (0.0, 1.0), (1.0, 1.0)]):
        path = _fake_trial(folder, "dense", seed, mean) / "results.json"
        r = json.loads(path.read_text())
        r.update(success_sampled=sampled, successes_sampled=[True, True], eval_sampled_wall_s=3.0)
        path.write_text(json.dumps(r))
    agg = json.loads((report.write_report(folder, reps=500).parent / "aggregate.json").read_text())
    mean, sampled = agg["rows"]
    assert (mean["actions"], sampled["actions"]) == ("mean", "sampled")
    assert mean["scores"] == [0.5, 0.0, 1.0] and sampled["scores"] == [1.0, 1.0, 1.0]
    assert sampled["minutes_to_target"] is None and sampled["wall_s"] == pytest.approx(63.0)
    (pair,) = agg["improvement"]
    # P(mean > sampled): of the 9 seed pairs, mean's 1.0 ties the three 1.0s (a half each), the rest lose.
    assert pair["key"] == "actions" and pair["probability"] == pytest.approx(1.5 / 9)
    text = (folder / "report.md").read_text()
    assert "| actions |" in text and "from 3 trials" in text
    # rliable draws from NumPy's global generator: the report seeds it, so a report made twice is the same.
    first = (folder / "aggregate.json").read_text()
    report.write_report(folder, reps=500)
    assert (folder / "aggregate.json").read_text() == first


def test_report_pools_two_sweeps_to_compare_their_configurations(tmp_path):
    a, b, out = tmp_path / "grasp-features", tmp_path / "grasp-rewards", tmp_path / "grasp"
    for seed, v in enumerate([1.0, 1.0, 0.5]):
        _fake_trial(a, "dense", seed, v)
    for seed, v in enumerate([0.0, 0.5, 0.0]):
        _fake_trial(b, "sparse", seed, v)
    (a / "expert_GraspDense-v1_random.json").write_text(
        json.dumps({"env": "fm2gym/GraspDense-v1", "object": "random", "success": 1.0})
    )
    assert main(["report", str(a), str(b), "--out", str(out), "--reps", "500"]) == 0
    agg = json.loads((out / "aggregate.json").read_text())
    assert [(r["reward_type"], r["n_seeds"], r["expert"]) for r in agg["rows"]] == [
        ("dense", 3, 1.0),
        ("sparse", 3, 1.0),
    ]
    (pair,) = agg["improvement"]
    assert pair["key"] == "reward_type" and pair["probability"] == pytest.approx((8 + 0.5) / 9)
    text = (out / "report.md").read_text()
    assert text.startswith("# Sweeps `grasp-features`, `grasp-rewards`") and f"--out {out}" in text
    assert not (a / "aggregate.json").exists()  # the sweeps' own folders are left as they were
    with pytest.raises(SystemExit):  # several folders and nowhere to pool them
        main(["report", str(a), str(b)])
    with pytest.raises(ValueError, match="given twice"):
        report.write_report([a, a], out=out)
    _fake_trial(b, "dense", 0, 1.0)  # a seed that grasp-features has already
    with pytest.raises(ValueError, match="two trials of .*reward=dense seed 0"):
        report.write_report([a, b], out=out)


def test_every_shipped_sweep_file_reads_and_names_known_settings():
    from pathlib import Path

    files = sorted((Path(__file__).parents[1] / "baselines" / "sweeps").glob("*.yml"))
    assert files
    for path in files:
        spec = sweep.read_sweep(path)
        assert spec["name"] == path.stem, path
        grid = sweep.trials(spec)
        sweep.check_trials(grid)
        assert all(t.get("n_timesteps", 0) <= 2_000_000 for t in grid)  # issue 33: at most 2M steps a trial (bc: none)


def test_named_settings_are_a_grid_key_with_their_own_folders_and_comparison(tmp_path):
    f = tmp_path / "hp.yml"
    f.write_text(
        "name: hp\nalgo: ppo\nenv: fm2gym/GraspDense-v1\nseed: [0, 1]\nn_timesteps: 10\neval_episodes: 2\n"
        "hyperparams: {n_envs: 2}\nsettings: {shipped: {}, big: {batch_size: 512, n_envs: 8}}\n"
    )
    grid = sweep.trials(sweep.read_sweep(f))
    assert [t["trial"] for t in grid] == [
        "ppo_GraspDense-v1_fm2_id_random_s0_shipped",
        "ppo_GraspDense-v1_fm2_id_random_s0_big",
        "ppo_GraspDense-v1_fm2_id_random_s1_shipped",
        "ppo_GraspDense-v1_fm2_id_random_s1_big",
    ]
    # A setting's overrides go on top of the sweep's common ones.
    assert grid[0]["hyperparams"] == {"n_envs": 2} and grid[1]["hyperparams"] == {"n_envs": 8, "batch_size": 512}
    # Without settings the folders are named as before, so committed trials still count as done.
    f.write_text("name: hp\nalgo: ppo\nenv: fm2gym/GraspDense-v1\nseed: 0\nn_timesteps: 10\neval_episodes: 2\n")
    assert [t["trial"] for t in sweep.trials(sweep.read_sweep(f))] == ["ppo_GraspDense-v1_fm2_id_random_s0"]
    for bad, match in (
        ("settings: []", "settings must be a non-empty mapping"),
        ("settings: {a-b: {}}", "letters and digits"),
    ):
        f.write_text(
            f"name: hp\nalgo: ppo\nenv: fm2gym/GraspDense-v1\nseed: 0\nn_timesteps: 10\neval_episodes: 2\n{bad}\n"
        )
        with pytest.raises(ValueError, match=match):
            sweep.read_sweep(f)
    base = {"algo": "ppo", "env": "fm2gym/GraspDense-v1", "features": "fm2", "reward_type": "dense", "object": "random"}
    rows = [
        {
            **base,
            "setting": name,
            "seed": s,
            "success": v,
            "n_timesteps": 10,
            "successes": [True],
            "train_wall_s": 1.0,
            "eval_wall_s": 1.0,
        }
        for name, vals in (("big", [0.2, 0.3]), ("shipped", [0.9, 1.0]))
        for s, v in enumerate(vals)
    ]
    (pair,) = report.aggregate(rows, reps=200)["improvement"]
    assert pair["key"] == "setting" and pair["probability"] == 0.0 and "setting=big" in pair["a"]


def test_minutes_to_target_reads_the_periodic_evaluations_and_the_time_per_step():
    base = {"algo": "ppo", "env": "fm2gym/GraspDense-v1", "features": "fm2", "reward_type": "dense", "object": "random"}
    steps = np.array([100, 200, 300])
    trials = [
        {
            **base,
            "seed": s,
            "success": 1.0,
            "n_timesteps": 300,
            "successes": [True],
            "train_wall_s": 60.0,  # 0.2 s a step
            "eval_wall_s": 1.0,
            "curve": (steps, np.array(curve)),
        }
        for s, curve in enumerate([[0.0, 0.5, 0.9], [0.1, 0.9, 1.0]])
    ]
    (row,) = report.aggregate(trials, reps=200)["rows"]
    # IQM of two seeds is their mean: 0.05, 0.7, 0.95; 0.8 is first reached at step 300, 60 s in.
    assert row["minutes_to_target"] == pytest.approx(1.0) and row["steps_per_s"] == pytest.approx(5.0)
    trials[1]["curve"] = (steps, np.array([0.1, 0.5, 0.6]))  # 0.05, 0.5, 0.75: never
    assert report.aggregate(trials, reps=200)["rows"][0]["minutes_to_target"] is None
    for t in trials:
        del t["curve"]
    assert report.aggregate(trials, reps=200)["rows"][0]["minutes_to_target"] is None
    # Success counted in tenths: five seeds at 0.9, 0.8, 0.6, 0.9, 0.7 have an IQM of 0.8, which the float
    # arithmetic makes 0.7999999999999999; it counts as reached.
    five = [dict(trials[0], seed=s, curve=(steps[:1], np.array([v]))) for s, v in enumerate([0.9, 0.8, 0.6, 0.9, 0.7])]
    assert report.aggregate(five, reps=200)["rows"][0]["minutes_to_target"] == pytest.approx(100 * 0.2 / 60)


def test_a_behaviour_cloning_trial_collects_its_own_demos_and_reports_without_a_curve(tmp_path):
    spec = {
        "name": "bc",
        "algo": "bc",
        "env": "fm2gym/Grasp-v2",
        "features": "none",
        "seed": [0, 1],
        "eval_episodes": 2,
        "hyperparams": {"demos": 2, "epochs": 2, "batch_size": 64},
    }
    (tmp_path / "bc.yml").write_text(json.dumps(spec))  # YAML: a file needs no n_timesteps where all are bc
    assert sweep.read_sweep(tmp_path / "bc.yml") == spec
    grid = sweep.trials(spec)
    sweep.check_trials(grid)
    out = tmp_path / "bc"
    results = [sweep.run_trial(t, str(out)) for t in grid]
    for t, r in zip(grid, results, strict=True):
        assert r["algo"] == "bc" and r["n_timesteps"] == 0 and r["demo_episodes"] == 2 and r["demo_steps"] > 0
        first = sweep_bc.DEMO_SEED + t["seed"] * sweep_bc.DEMO_SEED_STRIDE
        assert r["demo_seeds"] == [first, first + 1] and len(r["successes"]) == 2
        assert set(r["metrics"]) == set(sweep.METRICS)
        assert (out / t["trial"] / "model" / "model.pt").is_file() and "successes_sampled" not in r
    # A trial written before the measures existed gets them from its model (no sampled actions for a clone).
    path = out / grid[0]["trial"] / "results.json"
    old = json.loads(path.read_text())
    path.write_text(json.dumps({k: v for k, v in old.items() if k != "metrics"}))
    assert sweep.add_sampled(path.parent) is True and sweep.add_sampled(path.parent) is False
    again = json.loads(path.read_text())
    assert "successes_sampled" not in again and again["metrics"]["length"] == old["metrics"]["length"]
    report.write_report(out, reps=500)
    text = (out / "report.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| bc |"))
    assert "| 2 | 0 |" in row and " | - | " in row  # two seeds, no environment step, no steps/s


@pytest.mark.parametrize(
    "algo, hyperparams, message",
    [
        ("bc", {"demo": 5}, "'demo' is not a bc setting"),
        ("bc", {"demos": 0}, "demos must be a whole number in"),
        ("bc", {"epochs": 2.5}, "epochs must be a whole number in"),
        ("bc", {"lr": -1.0}, "lr must be a positive, finite learning rate"),
        ("bc", {"lr": float("nan")}, "lr must be a positive, finite learning rate"),
        ("bc", {"noise": -0.1}, r"noise must be a number in \[0, 1.0\]"),
        ("bc", {"noise": "0.1"}, r"noise must be a number in \[0, 1.0\]"),
        ("bc", {"settle": 2.5}, "settle must be None or a whole number of steps"),
        ("bc", {"settle": -1}, "settle must be None or a whole number of steps"),
        ("bc", {"rounds": 2}, "'rounds' is not a bc setting"),  # DAgger's, not BC's
        ("dagger", {"round": 5}, "'round' is not a dagger setting"),
        ("dagger", {"rounds": 0}, "rounds must be a whole number in"),
        ("dagger", {"episodes": 2.0}, "episodes must be a whole number in"),
        ("dagger", {"beta": 1.5}, r"beta must be a number in \[0, 1\]"),
        ("dagger", {"beta": True}, r"beta must be a number in \[0, 1\]"),
        ("dagger", {"rounds": 100, "episodes": 101}, "rounds \\* episodes must be at most 10000"),
        ("dagger", {"noise": 0.1}, "noise and settle are behaviour cloning's"),  # DART's noise is BC's
    ],
)
def test_a_bad_imitation_setting_is_named_before_any_trial(algo, hyperparams, message):
    spec = {"name": algo, "algo": algo, "env": "fm2gym/Grasp-v2", "seed": 0, "eval_episodes": 2}
    with pytest.raises(ValueError, match=message):
        sweep.check_trials(sweep.trials({**spec, "hyperparams": hyperparams}))


def test_a_dart_trial_learns_from_the_experts_labels_of_noisy_episodes(tmp_path):
    spec = {"name": "dart", "algo": "bc", "env": "fm2gym/Grasp-v2", "features": "none", "seed": 0}
    spec |= {"eval_episodes": 2, "hyperparams": {"demos": 2, "epochs": 2, "batch_size": 64, "noise": 0.1, "settle": 0}}
    (t,) = sweep.trials(spec)
    sweep.check_trials([t])
    r = sweep.run_trial(t, str(tmp_path))
    assert r["bc_settings"]["noise"] == 0.1 and r["bc_settings"]["settle"] == 0 and r["demo_steps"] > 0
    assert 0 <= r["demo_success"] <= 1 and r["demo_episodes"] == 2 and len(r["successes"]) == 2
    assert not (tmp_path / "dart" / t["trial"] / "model" / "datasets").exists()  # arrays, not a Minari dataset


def test_trials_in_another_layout_meet_the_expert_and_floors_of_their_own_task(tmp_path):
    folder = tmp_path / "s"
    shelf = {"layout": "shelf", "max_episode_steps": 240}
    for seed, v in enumerate([1.0, 0.5, 1.0]):
        path = _fake_trial(folder, "dense", seed, v) / "results.json"
        r = json.loads(path.read_text())
        r["hyperparams"] = {"env_kwargs": {**shelf, "scene_pool": 10}}  # the pool is how it learns: not the task
        path.write_text(json.dumps(r))
    tag = report.task_tag(shelf)
    assert tag == "layout-shelf_max_episode_steps-240" and report.task_tag({"scene_pool": 10}) == ""
    assert (
        sweep._task_file("expert", "fm2gym/GraspDense-v1", "random", shelf) == f"expert_GraspDense-v1_random_{tag}.json"
    )
    assert sweep._task_file("floors", "fm2gym/GraspDense-v1", "random", {}) == "floors_GraspDense-v1_random.json"
    (folder / "expert_table.json").write_text(  # the table's expert, written before tasks had tags
        json.dumps({"env": "fm2gym/GraspDense-v1", "object": "random", "success": 1.0})
    )
    (folder / "expert_shelf.json").write_text(
        json.dumps({"env": "fm2gym/GraspDense-v1", "object": "random", "task": tag, "success": 0.75})
    )
    agg = json.loads((report.write_report(folder, reps=500).parent / "aggregate.json").read_text())
    (row,) = agg["rows"]
    assert row["task"] == tag and row["expert"] == 0.75
    assert f"| {tag} |" in (folder / "report.md").read_text()  # its own column


def test_a_task_tag_is_canonical_short_and_safe_as_a_file_name():
    a = {"planner": {"route_max_turn": 0.4, "laws_walls": "scene"}}
    b = {"planner": {"laws_walls": "scene", "route_max_turn": 0.4}}
    assert report.task_tag(a) == report.task_tag(b) == "planner.laws_walls-scene_planner.route_max_turn-0.4"
    assert report.task_tag({"layout": "table", "clutter": 0, "palm_speed": 0.2}) == ""  # the env's defaults
    assert report.task_tag({"hand": "five_finger", "version": 1}) == "hand-five_finger_version-1"
    odd = report.task_tag({"layout": "a/b c"})
    assert odd.startswith("task-") and len(odd) == 17 and odd == report.task_tag({"layout": "a/b c"})
    assert len(report.task_tag({"planner": {f"k{i}": i for i in range(40)}})) <= report.MAX_TAG


def test_the_report_sets_each_agents_episodes_beside_the_expert_and_floors(tmp_path):
    folder = tmp_path / "s"
    measures = dict.fromkeys(report.MEASURES, 1.0)
    for seed, length in enumerate([80.0, 100.0, 120.0]):  # the agent: 100 steps a seed on average
        path = _fake_trial(folder, "dense", seed, 1.0) / "results.json"
        r = json.loads(path.read_text())
        r["metrics"] = {**measures, "length": length, "epsilon": 0.2, "contact_error": None if seed else 0.004}
        path.write_text(json.dumps(r))
    expert = {"env": "fm2gym/GraspDense-v1", "object": "random", "success": 1.0, "eval_seeds": [200000, 200001]}
    expert["metrics"] = {**measures, "length": 125.0, "epsilon": 0.1, "contact_error": 0.002}
    (folder / "expert_GraspDense-v1_random.json").write_text(json.dumps(expert))
    floors = {k: expert[k] for k in ("env", "object", "eval_seeds")} | {"zero": 0.0, "random": 0.0, "constant": 0.5}
    floors |= {"constant_choice": {"action": [0.0]}, "metrics": {"zero": {**measures, "length": 200.0}}}
    (folder / "floors_GraspDense-v1_random.json").write_text(json.dumps(floors))
    agg = json.loads((report.write_report(folder, reps=500).parent / "aggregate.json").read_text())
    (row,) = [r for r in agg["rows"] if not r.get("floor")]
    assert row["metrics"]["length"] == 100.0 and row["metrics"]["contact_error"] is None  # a seed had none
    text = (folder / "report.md").read_text().split("## Against the planner")[1]
    table, ratios = text.split("over the expert's")
    agent, expert_line, zero = (line for line in table.splitlines() if line.startswith(("| ppo", "| FM2", "| floor")))
    assert (
        agent.split(" | ")[2] == "100"
        and expert_line.split(" | ")[2] == "125"
        and zero.split(" | ")[:3]
        == [
            "| floor: zero",
            "0.00",
            "200",
        ]
    )
    assert "| 0.80x better |" in ratios and "| 2.00x better |" in ratios  # shorter, and a larger epsilon
    assert "contact error" in ratios and "| - |" in ratios  # no ratio where a seed has no figure


def test_two_methods_are_compared_across_their_own_settings_and_rewards_only(tmp_path):
    folder = tmp_path / "s"
    for seed in range(3):
        _fake_trial(folder, "dense", seed, 0.5)  # ppo on the dense reward
        for features in ("fm2", "none"):
            trial = folder / f"dagger_GraspDense-v1_{features}_id_random_s{seed}_demos25"
            trial.mkdir(parents=True)
            r = json.loads((folder / f"ppo_GraspDense-v1_fm2_dense_random_s{seed}" / "results.json").read_text())
            r |= {"algo": "dagger", "reward_type": "sparse", "features": features, "setting": "demos25", "success": 1.0}
            (trial / "results.json").write_text(json.dumps(r))
    pairs = json.loads((report.write_report(folder, reps=500).parent / "aggregate.json").read_text())["improvement"]
    keys = {(p["a"], p["b"]): p["key"] for p in pairs}
    dagger, ppo = (
        "dagger GraspDense-v1 features=fm2 reward=sparse setting=demos25",
        "ppo GraspDense-v1 features=fm2 reward=dense",
    )
    assert keys[(dagger, ppo)] == "algo, reward_type, setting"
    assert keys[(dagger, dagger.replace("fm2", "none"))] == "features"
    assert len(pairs) == 2  # no pair of methods that also differ in the features
