"""Seed sweeps as Ray Tune trials: a grid of train-then-evaluate runs, resumable from committed results.

    fm2gym sweep grasp-features.yml --out docs/results/sweeps [--max-concurrent 2] [--address ray://host:10001]

The file (YAML) names the sweep and gives, for every key, one value or a list; the grid is every
combination of the lists::

    name: grasp-features
    algo: [tqc]
    env: [fm2gym/Grasp-v1]
    features: [fm2, none]
    reward_type: [sparse]      # optional: the id's own reward by default
    object: random             # optional
    seed: [0, 1, 2, 3, 4]
    n_timesteps: 300000
    eval_episodes: 30          # the held-out seeds, the same for every trial
    eval_freq: 10000           # optional: the learning curve's spacing (steps; default a tenth of the run)
    curve_episodes: 10         # optional: episodes per point of the learning curve
    hyperparams: {}            # optional overrides of baselines/hyperparams/<algo>.yml
    settings:                  # optional: named sets of overrides on top of those, a grid key like the others
      shipped: {}
      batch512: {batch_size: 512}

``algo: bc`` trials clone the FM2 expert instead (:mod:`fm2gym.baselines.sweep_bc`: each collects its own
demonstrations, ``hyperparams`` ``demos``, ``epochs``, ``batch_size`` and ``lr``, and has no learning curve);
``algo: dagger`` trials go on from there with DAgger's rounds (``rounds``, ``episodes``, ``beta``:
:mod:`fm2gym.baselines.dagger`).
Each other trial trains with ``train.py`` (its seed; its curve evaluated on seeds from ``seed + 10000``) and then
evaluates the final agent on the held-out seeds ``HELD_OUT_SEED + i`` (``i < eval_episodes``), which no
training or tuning sees. It writes ``DIR/<name>/<trial>/``: ``run.json`` and ``evaluations.npz`` (from
train.py) and ``results.json`` (the held-out success, by the policy's mean action and by sampled actions, and
the wall time); the model stays in the trial's
``model/`` folder, which is not meant for git. A trial whose ``results.json`` exists is skipped, so a sweep
goes on where it stopped, later or on another machine, from committed results (a finished trial without the
sampled-action evaluation gets it, if its model is still in ``model/``). The FM2 expert's success on
the same held-out seeds is written once per env and object (``expert_<env>_<object>.json``), and so are
the floors' (``floors_<env>_<object>.json``: zero, random and the best constant action).

Trials run as Ray Tune trials of one CPU each, at most ``--max-concurrent`` at once (default: the cores), on a
local Ray or, with ``--address``, an existing Ray cluster; each trial's PyTorch uses one thread, so that
trials do not fight over cores. Ray Tune's own experiment folder is ``DIR/<name>/tune``. At the end the
sweep's report is written (:mod:`fm2gym.baselines.report`).

Without ``--address`` the sweep always starts a Ray of its own (``address="local"``), whatever ``RAY_ADDRESS``
or a cluster left in ``/tmp/ray`` say; with it, a cluster that does not take a connection within
:data:`CONNECT_TIMEOUT_S` is a one-line error naming it (a port that answers but is not Ray's is left to
Ray's own retries, which take minutes).

Everything is checked before Ray starts: the file's keys and values, every trial's hyperparameters
(:func:`fm2gym.baselines.config.check_values`: batch sizes, ``n_steps``, network sizes, fractions) and the
folders, each one plain path component under ``--out``. A trial that fails all the same does not stop the
others: its one-line error is written to its folder's ``error.json``, the report of the finished trials lists
it, and the sweep ends with :class:`TrialsFailed` (the command exits 1); a rerun tries it again.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import shutil
import socket
import time
from pathlib import Path

import yaml
from fm2gym.baselines import report
from fm2gym.baselines.sweep_bc import IMITATION, check_bc

#: The episodes' measures a trial's, the expert's and each floor's results hold beside success (``metrics``), as
#: :func:`fm2gym.baselines.evaluate.summarize` names them: the agents against the planner.
METRICS = (
    "length",
    "palm_length",
    "palm_turning_per_metre",
    "palm_min_clearance",
    "episodes_touching",
    "contact_error",
    "epsilon",
    "wall_time",
)
#: The first held-out evaluation seed: episode i of every final evaluation starts from HELD_OUT_SEED + i.
HELD_OUT_SEED = 200_000
#: What a trial's results record of the expert's demonstrations it learned from (BC, DAgger, DAPG).
DEMO_KEYS = ("demo_episodes", "demo_steps", "demo_seeds", "demo_success")
GRID_KEYS = ("algo", "env", "features", "reward_type", "object", "seed")
REQUIRED = ("name", "algo", "env", "seed", "n_timesteps", "eval_episodes")
SCALARS = ("n_timesteps", "eval_episodes", "eval_freq", "curve_episodes", "hyperparams")
#: Named sets of hyperparameter overrides: a grid key whose trials' folders end in ``_<setting>``.
SETTINGS = "settings"
#: Seconds a ``--address`` cluster has to take a connection.
CONNECT_TIMEOUT_S = 5.0


class TrialsFailed(SystemExit):
    """Trials of a sweep failed; the others' report, written, lists them. A SystemExit, so that the command
    exits 1 with this message rather than a traceback."""


def plain_component(name) -> bool:
    """Whether ``name`` is one plain path component: a non-empty string of letters, digits, '-', '_' and '.',
    not '.' or '..' (so no separator, no absolute path)."""
    return isinstance(name, str) and name not in ("", ".", "..") and all(c.isalnum() or c in "-_." for c in name)


def read_sweep(path: str | Path) -> dict:
    """The sweep file, checked: a ValueError naming the key and what was expected."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"sweep file {str(path)!r} does not exist")
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ValueError(f"{str(path)!r} is not valid YAML: {err}") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{str(path)!r} must be a mapping of the sweep's keys, got {type(spec).__name__}")
    unknown = set(spec) - set(GRID_KEYS) - set(SCALARS) - {"name", SETTINGS}
    if unknown:
        expected = sorted((*GRID_KEYS, *SCALARS, SETTINGS))
        raise ValueError(f"{str(path)!r}: unknown keys {sorted(unknown)}; expected {expected}")
    algos = spec.get("algo") if isinstance(spec.get("algo"), list) else [spec.get("algo")]
    only_bc = bool(algos) and all(a in IMITATION for a in algos)  # n_timesteps is the RL trials' budget
    missing = [k for k in REQUIRED if k not in spec and not (k == "n_timesteps" and only_bc)]
    if missing:
        raise ValueError(f"{str(path)!r}: missing keys {missing}")
    name = spec["name"]
    if not plain_component(name):
        raise ValueError(
            f"name must be a folder name, one plain path component (letters, digits, '-', '_', '.'; not '.' or "
            f"'..'), got {name!r}"
        )
    for key in ("n_timesteps", "eval_episodes", "eval_freq", "curve_episodes"):
        if key in spec and not (isinstance(spec[key], int) and not isinstance(spec[key], bool) and spec[key] >= 1):
            raise ValueError(f"{key} must be a whole number of at least 1, got {spec[key]!r}")
    if not isinstance(spec.get("hyperparams", {}), dict):
        raise ValueError(f"hyperparams must be a mapping of settings, got {spec['hyperparams']!r}")
    if SETTINGS in spec:
        named = spec[SETTINGS]
        if not (isinstance(named, dict) and named):
            raise ValueError(f"settings must be a non-empty mapping of names to overrides, got {named!r}")
        for label, overrides in named.items():
            if not (isinstance(label, str) and label and all(c.isalnum() for c in label)):
                raise ValueError(f"a setting's name must be letters and digits, got {label!r}")
            if not isinstance(overrides, dict):
                raise ValueError(f"setting {label!r} must be a mapping of overrides, got {overrides!r}")
    for key in GRID_KEYS:
        if key in spec:
            values = spec[key] if isinstance(spec[key], list) else [spec[key]]
            if not values:
                raise ValueError(f"{key} must be a value or a non-empty list, got []")
            if key == "seed" and not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in values):
                raise ValueError(f"seed must be whole numbers, at least 0, got {values!r}")
    return spec


def trials(spec: dict) -> list[dict]:
    """Every trial of the grid: one value of each grid key, the scalars, and its folder name; seed by seed
    (every configuration's seed 0 first), so that a sweep stopped part way has as many seeds of each."""
    keys = ["seed"] + [k for k in GRID_KEYS if k in spec and k != "seed"]
    lists = [spec[k] if isinstance(spec[k], list) else [spec[k]] for k in keys]
    named = spec.get(SETTINGS) or {None: {}}
    out = []
    for *values, setting in itertools.product(*lists, list(named)):
        t = dict(zip(keys, values, strict=True))
        t.setdefault("features", "fm2")
        t.setdefault("object", "random")
        t.setdefault("reward_type", None)
        t.update({k: spec[k] for k in SCALARS if k in spec})
        t["setting"] = setting
        if named[setting]:
            t["hyperparams"] = {**spec.get("hyperparams", {}), **named[setting]}
        t["trial"] = trial_name(t)
        out.append(t)
    names = [t["trial"] for t in out]
    for t in out:
        if not plain_component(t["trial"]):
            values = {k: t[k] for k in ("algo", "env", "features", "reward_type", "object")}
            raise ValueError(f"trial folder {t['trial']!r} is not one plain path component; its values: {values}")
    if len(set(names)) != len(names):
        raise ValueError("two trials of the grid would share a folder: a list repeats a value")
    return out


def trial_name(t: dict) -> str:
    """The trial's folder name: algo, env, features, reward, object, seed and (if named) setting."""
    env = t["env"].split("/")[-1]
    reward = t["reward_type"] or "id"
    setting = f"_{t['setting']}" if t.get("setting") else ""
    return f"{t['algo']}_{env}_{t['features']}_{reward}_{t['object']}_s{t['seed']}{setting}"


def run_trial(t: dict, sweep_dir: str) -> dict:
    """Train one trial, then evaluate it on the held-out seeds; writes and returns its ``results.json``."""
    import torch
    from fm2gym.baselines import evaluate, train

    torch.set_num_threads(1)
    folder = report._under(sweep_dir, Path(sweep_dir) / t["trial"])
    if t["algo"] in IMITATION:
        return _finish(t, folder, _bc_results(t, folder))
    model_dir = folder / "model"
    argv = ["--algo", t["algo"], "--env", t["env"], "--features", t["features"], "--object", t["object"]]
    argv += ["--seed", str(t["seed"]), "--n-timesteps", str(t["n_timesteps"]), "--torch-threads", "1"]
    argv += ["--log-dir", str(folder), "--name", "model", "--no-progress-bar", "--checkpoint-freq", "0"]
    argv += ["--eval-freq", str(t.get("eval_freq", max(1, t["n_timesteps"] // 10))), "--overwrite"]
    argv += ["--eval-episodes", str(t.get("curve_episodes", 10))]
    if t["reward_type"]:
        argv += ["--reward-type", t["reward_type"]]
    if t.get("hyperparams"):
        argv += ["--hyperparams", json.dumps(t["hyperparams"])]
    start = time.perf_counter()
    train.main(argv)
    train_wall = time.perf_counter() - start
    run = json.loads((model_dir / "run.json").read_text())
    start = time.perf_counter()
    rows = evaluate.run_agent(
        t["env"], str(model_dir / "model.zip"), t["eval_episodes"], HELD_OUT_SEED, run["env_kwargs"]
    )
    summary = evaluate.summarize(rows)
    # The small results beside the model's folder, for git: the settings and the learning curve.
    shutil.copy(model_dir / "run.json", folder / "run.json")
    if (model_dir / "evaluations.npz").is_file():
        shutil.copy(model_dir / "evaluations.npz", folder / "evaluations.npz")
    results = {
        **{k: t.get(k) for k in GRID_KEYS},
        "setting": t.get("setting"),
        "hyperparams": t.get("hyperparams") or {},
        "reward_type": run["env_kwargs"].get("reward_type") or _id_reward(t["env"]),
        "n_timesteps": int(run.get("num_timesteps", t["n_timesteps"])),
        # A run that learned from the expert's demonstrations too (dapg) names them: steps not counted above.
        **{k: run[k] for k in DEMO_KEYS if k in run},
        "eval_seeds": [HELD_OUT_SEED, HELD_OUT_SEED + t["eval_episodes"] - 1],
        "success": summary["success_rate"],
        "successes": [bool(r["success"]) for r in rows],
        "success_ci95": summary["success_ci95"],
        "metrics": episode_metrics(rows),
        "train_wall_s": train_wall,
        "eval_wall_s": time.perf_counter() - start,
        "machine": _machine(),
    }
    return _finish(t, folder, results)


def _bc_results(t: dict, folder: Path) -> dict:
    """A behaviour-cloning trial's results (:mod:`fm2gym.baselines.sweep_bc`), as :func:`run_trial` writes them."""
    from fm2gym.baselines.sweep_bc import run_bc_trial

    out = run_bc_trial(t, folder, HELD_OUT_SEED)
    return {
        **{k: t.get(k) for k in GRID_KEYS},
        "setting": t.get("setting"),
        "hyperparams": t.get("hyperparams") or {},
        "bc_settings": out["settings"],
        "reward_type": out["env_kwargs"].get("reward_type") or _id_reward(t["env"]),
        "n_timesteps": out["n_timesteps"],
        **{k: out[k] for k in (*DEMO_KEYS, "final_loss", "rounds") if k in out},
        "eval_seeds": [HELD_OUT_SEED, HELD_OUT_SEED + t["eval_episodes"] - 1],
        "success": out["summary"]["success_rate"],
        "successes": [bool(r["success"]) for r in out["rows"]],
        "success_ci95": out["summary"]["success_ci95"],
        "metrics": episode_metrics(out["rows"]),
        "train_wall_s": out["train_wall_s"],
        "eval_wall_s": out["eval_wall_s"],
        "machine": _machine(),
    }


def _finish(t: dict, folder: Path, results: dict) -> dict:
    """Write a trial's ``results.json`` (last: its presence says the trial is done), then add the
    sampled-action evaluation where the trial's model has one; returns the results."""
    from fm2gym.baselines import train

    # Written last, beside its place and moved there: its presence says the trial is done.
    train.atomic_write(folder / "results.json", lambda p: p.write_text(json.dumps(results, indent=2)))
    (folder / "error.json").unlink(missing_ok=True)  # an earlier run's failure, now done
    # Then the sampled-action evaluation: should it fail, the training is kept, and a rerun adds it.
    try:
        add_sampled(folder, verify=False)
    except Exception as err:  # whatever it is, it is reported, and the trial stays done
        print(f"{t['trial']}: no sampled-action evaluation ({type(err).__name__}: {err}); a rerun adds it")
    return json.loads((folder / "results.json").read_text())


def sampled_results(env_id: str, model_dir: Path, env_kwargs: dict, episodes: int, first_seed: int) -> dict:
    """The held-out evaluation again, the agent sampling its policy's actions instead of taking their mean
    (each episode's sampling seeded by its seed): ``success_sampled``, ``successes_sampled``, its interval
    and wall time. A Gaussian policy's mean can come to rest a few mm outside a small success region that
    its samples find (docs/results/learnability.md, section 10); the report shows both."""
    from fm2gym.baselines import evaluate

    start = time.perf_counter()
    rows = evaluate.run_agent(
        env_id, str(model_dir / "model.zip"), episodes, first_seed, env_kwargs, deterministic=False
    )
    summary = evaluate.summarize(rows)
    return {
        "success_sampled": summary["success_rate"],
        "successes_sampled": [bool(r["success"]) for r in rows],
        "success_sampled_ci95": summary["success_ci95"],
        "eval_sampled_wall_s": time.perf_counter() - start,
    }


def episode_metrics(rows: list[dict]) -> dict:
    """The episodes' measures beside success (:data:`METRICS` of :func:`fm2gym.baselines.evaluate.summarize`:
    episode length in steps, palm path length m and turning rad/m, palm min clearance m, contact error m and
    epsilon over the episodes that touch, wall time s per episode), None where a mean has no episode."""
    from fm2gym.baselines import evaluate

    summary = evaluate.summarize(rows)
    return {k: (float(summary[k]) if math.isfinite(summary[k]) else None) for k in METRICS}


def add_sampled(folder: Path, verify: bool = True) -> bool:
    """Give a finished trial that lacks them the sampled-action evaluation (:func:`sampled_results`) and the
    mean-action episodes' measures (``metrics``, :func:`episode_metrics`), on its own held-out seeds, from its
    model if the model is still there; whether anything was added. With ``verify``, or where the measures are
    missing, the model's mean-action evaluation is run again first and must give the trial's recorded
    successes (else a ValueError): the model in ``model/`` is the one that made them."""
    path = folder / "results.json"
    results = json.loads(path.read_text())
    model_dir = folder / "model"
    bc = results.get("algo") in IMITATION  # a cloned policy: no sampled actions, its own file and options
    model = model_dir / ("model.pt" if bc else "model.zip")
    done = "metrics" in results and (bc or "successes_sampled" in results)
    if done or not model.is_file():
        return False
    import torch
    from fm2gym.baselines import evaluate, train
    from fm2gym.baselines.sweep_bc import bc_env_kwargs

    env_kwargs = bc_env_kwargs(results) if bc else json.loads((model_dir / "run.json").read_text())["env_kwargs"]
    first, episodes = results["eval_seeds"][0], len(results["successes"])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        if verify or "metrics" not in results:
            rows = evaluate.run_agent(results["env"], str(model), episodes, first, env_kwargs)
            if [bool(r["success"]) for r in rows] != results["successes"]:
                raise ValueError(f"{folder}: the model in model/ does not give the recorded successes")
            results["metrics"] = episode_metrics(rows)
        if not bc and "successes_sampled" not in results:
            results.update(sampled_results(results["env"], model_dir, env_kwargs, episodes, first))
    finally:
        torch.set_num_threads(threads)
    train.atomic_write(path, lambda p: p.write_text(json.dumps(results, indent=2)))
    return True


def _task_file(kind: str, env_id: str, obj: str, task: dict) -> str:
    """The name of the expert's or the floors' (``kind``) results for ``env_id``, ``obj`` and the task options
    ``task`` (:func:`fm2gym.baselines.report.task_kwargs`; none: the names they always had)."""
    tag = report.task_tag(task)
    return f"{kind}_{env_id.split('/')[-1]}_{obj}" + (f"_{tag}" if tag else "") + ".json"


def _trial_task(t: dict) -> dict:
    """A trial's task options: those of its hyperparameters' ``env_kwargs`` that change the task."""
    hp = t.get("hyperparams") or {}
    return report.task_kwargs(hp.get("env_kwargs"))


def expert_results(env_id: str, obj: str, episodes: int, out: Path, task: dict | None = None) -> dict:
    """The FM2 expert's success on the held-out seeds of ``env_id`` with ``obj`` and the task options ``task``
    (the trials' :func:`fm2gym.baselines.report.task_kwargs`), computed once."""
    task = report.task_kwargs(task)
    path = report._under(out, out / _task_file("expert", env_id, obj, task))
    if path.is_file():
        data = json.loads(path.read_text())
        if data["episodes"] >= episodes and "metrics" in data:  # one without the measures is made again
            return data
    from fm2gym.baselines import evaluate

    rows = evaluate.run_agent(env_id, "expert", episodes, HELD_OUT_SEED, {"object": obj, **task})
    data = {
        "env": env_id,
        "object": obj,
        **({"task": report.task_tag(task), "task_kwargs": task} if task else {}),
        "episodes": episodes,
        "eval_seeds": [HELD_OUT_SEED, HELD_OUT_SEED + episodes - 1],
    }
    data["success"] = evaluate.summarize(rows)["success_rate"]
    data["metrics"] = episode_metrics(rows)
    path.write_text(json.dumps(data, indent=2))
    return data


def floor_results(env_id: str, obj: str, episodes: int, out: Path, task: dict | None = None) -> dict:
    """The floors' success (zero, random, the best constant: :mod:`fm2gym.baselines.floors`) on the held-out
    seeds of ``env_id`` with ``obj``, computed once; the constant is chosen on the floors' tuning seeds (as
    many as the held-out episodes, at most ``floors.TUNING_EPISODES``), with the task options ``task`` as
    :func:`expert_results`."""
    task = report.task_kwargs(task)
    path = report._under(out, out / _task_file("floors", env_id, obj, task))
    if path.is_file():
        try:
            data = json.loads(path.read_text())
            if data["episodes"] == episodes:  # the trials' own held-out seeds, no more
                return data
        except (ValueError, KeyError, TypeError):
            pass  # unreadable (a sweep killed while writing it): made again
    from fm2gym.baselines import evaluate, floors

    choice = floors.choose_constant(env_id, min(floors.TUNING_EPISODES, episodes), {"object": obj, **task})
    constant = "constant:" + ",".join(repr(v) for v in choice["action"])
    data = {"env": env_id, "object": obj, "episodes": episodes}
    if task:
        data |= {"task": report.task_tag(task), "task_kwargs": task}
    data["eval_seeds"] = [HELD_OUT_SEED, HELD_OUT_SEED + episodes - 1]
    for name, agent in (("zero", "zero"), ("random", "random"), ("constant", constant)):
        rows = evaluate.run_agent(env_id, agent, episodes, HELD_OUT_SEED, {"object": obj, **task})
        data[name] = evaluate.summarize(rows)["success_rate"]
        data.setdefault("metrics", {})[name] = episode_metrics(rows)
    data["constant_choice"] = {k: v for k, v in choice.items() if k != "grid"}
    from fm2gym.baselines import train

    train.atomic_write(path, lambda p: p.write_text(json.dumps(data, indent=2)))
    return data


def _id_reward(env_id: str) -> str:
    import gymnasium as gym

    import fm2gym  # noqa: F401 - registers the ids

    return gym.spec(env_id).kwargs.get("reward_type", "sparse")


def _machine() -> str:
    from fm2gym.machine import describe

    return describe(cores=True)


def check_trials(grid: list[dict]) -> None:
    """Every trial's algorithm, env id, features, reward and hyperparameters known and of values SB3 takes: the
    error ``train.py`` or SB3 would raise, before any trial starts, naming the setting and the key."""
    from fm2gym.baselines import config
    from fm2gym.envs.rewards import REWARDS

    for t in grid:
        if t["algo"] not in IMITATION:
            config.algorithm(t["algo"])
        config.check_env_id(t["env"])
        if t["features"] not in ("fm2", "none"):
            raise ValueError(f"features must be fm2 or none, got {t['features']!r}")
        if t["reward_type"] is not None and t["reward_type"] not in REWARDS:
            raise ValueError(f"reward_type must be one of {sorted(REWARDS)}, got {t['reward_type']!r}")
        where = f"setting {t['setting']!r}" if t.get("setting") else "hyperparams"
        where = f"{where} of trial {t['trial']}"
        if t["algo"] in IMITATION:
            check_bc(t, where)
            continue
        try:
            params = config.read_hyperparams(t["algo"], t["env"])
            params = config.with_overrides(t["algo"], params, t.get("hyperparams"))
            config.check_values(t["algo"], params, where)
        except ValueError as err:
            raise ValueError(str(err) if str(err).startswith(where) else f"{where}: {err}") from None


def run_sweep(
    path: str | Path,
    out: str | Path,
    max_concurrent: int | None = None,
    address: str | None = None,
    reps: int = report.REPS,
) -> Path:
    """Run every unfinished trial of the sweep file ``path`` into ``out/<name>``, then write its report (its
    bootstrap at ``reps`` resamples). Returns the sweep's folder; raises :class:`TrialsFailed`, after the
    report of the others is written, where trials failed."""
    report.check_reps(reps)  # before hours of training, not after
    spec = read_sweep(path)
    grid = trials(spec)
    check_trials(grid)  # a typo in the grid stops the sweep before Ray starts
    sweep_dir = report._under(out, Path(out).resolve() / spec["name"])
    for t in grid:
        report._under(sweep_dir, sweep_dir / t["trial"])
    if address is not None:
        check_address(address)  # a dead cluster is named now, not after the expert's evaluation
    sweep_dir.mkdir(parents=True, exist_ok=True)
    report._under(sweep_dir, sweep_dir / "sweep.yml").write_text(yaml.safe_dump(spec, sort_keys=False))
    todo = [t for t in grid if not (sweep_dir / t["trial"] / "results.json").is_file()]
    print(f"sweep {spec['name']}: {len(grid)} trials, {len(grid) - len(todo)} done, {len(todo)} to run")
    # Trials finished before the sampled-action evaluation existed get it, where their models are still here.
    added = 0
    for t in (t for t in grid if t not in todo):
        try:
            added += add_sampled(sweep_dir / t["trial"])
        except (ValueError, KeyError, OSError) as err:  # one trial's folder does not stop the sweep
            print(f"{t['trial']}: no sampled-action evaluation ({err})")
    if added:
        print(f"sweep {spec['name']}: {added} finished trials given sampled actions or the episodes' measures")
    # The expert first (a minute at most): a sweep stopped part way still reports it beside its trials.
    tasks = {(t["env"], t["object"], json.dumps(_trial_task(t), sort_keys=True)) for t in grid}
    for env_id, obj, task in sorted(tasks):
        expert_results(env_id, obj, spec["eval_episodes"], sweep_dir, json.loads(task))
        floor_results(env_id, obj, spec["eval_episodes"], sweep_dir, json.loads(task))
    failures = _tune(todo, sweep_dir, max_concurrent or os.cpu_count() or 1, address) if todo else []
    for f in failures:  # beside the trial's other files, where the report finds it
        folder = report._under(sweep_dir, sweep_dir / f["trial"])
        folder.mkdir(exist_ok=True)
        report._under(sweep_dir, folder / "error.json").write_text(json.dumps(f, indent=2))
    written = report.write_report(sweep_dir, reps=reps)
    if failures:
        listed = "".join(f"\n  {f['trial']}: {f['error']}" for f in failures)
        raise TrialsFailed(
            f"sweep {spec['name']}: {len(failures)} of {len(todo)} trials failed (see {written}):{listed}"
        )
    return sweep_dir


def check_address(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """A ValueError naming ``address`` (``host:port`` or ``ray://host:port``) unless it takes a TCP connection
    within ``timeout`` seconds: Ray's own connection to a dead cluster retries for many minutes."""
    target = address
    if address == "auto":  # the cluster RAY_ADDRESS or /tmp/ray names
        from ray._private.services import canonicalize_bootstrap_address

        target = canonicalize_bootstrap_address("auto")
        if target is None:
            raise ValueError("--address auto: no Ray cluster is running here (none in RAY_ADDRESS or /tmp/ray)")
    host, _, port = target.split("://", 1)[-1].rpartition(":")
    if not (host and port.isdigit()):
        raise ValueError(f"--address {address!r}: expected host:port or ray://host:port")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as err:
        raise ValueError(f"--address {address!r}: no Ray cluster answers there ({err})") from None


def _one_line(err: BaseException) -> str:
    """``err`` as one line: its kind and the first line of its message (a Ray error's cause, unwrapped)."""
    err = getattr(err, "cause", None) or err
    lines = str(err).strip().splitlines()
    return f"{type(err).__name__}: {lines[0] if lines else ''}"[:500]


def _run_or_error(t: dict, sweep_dir: str) -> dict:
    """:func:`run_trial`'s results, or ``{"error": ...}``, its error in one line, where it raised: a trial's
    failure comes back to the driver as a result, not as Ray's traceback."""
    try:
        return run_trial(t, sweep_dir)
    except Exception as err:  # whatever the trial raised, it is the trial's failure, not the sweep's
        return {"error": _one_line(err)}


def _tune(todo: list[dict], sweep_dir: Path, max_concurrent: int, address: str | None) -> list[dict]:
    """The trials as one Ray Tune grid of one CPU each: the failed ones (``{"trial", "error"}`` and the trial's
    grid values), each with its one-line error, not retried. Without ``address``, a Ray of its own."""
    import ray
    from ray import tune

    os.environ.setdefault("RAY_CHDIR_TO_TRIAL_DIR", "0")  # trials keep the sweep's working directory
    started = not ray.is_initialized()
    if started:
        try:
            ray.init(
                address=address or "local",  # never RAY_ADDRESS's or /tmp/ray's cluster, which may be dead
                num_cpus=None if address else max_concurrent,
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
            )
        except (ConnectionError, RuntimeError, TimeoutError) as err:
            raise ValueError(f"cannot start or join Ray at {address or 'a local Ray'}: {_one_line(err)}") from None
    try:

        def trainable(config):
            return _run_or_error(config["trial"], str(sweep_dir))

        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": 1}),
            param_space={"trial": tune.grid_search(todo)},
            tune_config=tune.TuneConfig(max_concurrent_trials=max_concurrent),
            run_config=tune.RunConfig(name="tune", storage_path=str(sweep_dir), verbose=0),
        )
        results = tuner.fit()
        failures = []
        for r in results:
            error = _one_line(r.error) if r.error is not None else (r.metrics or {}).get("error")
            if error:  # raised by the trial, or its worker died
                t = r.config["trial"]
                failures.append({"trial": t["trial"], **{k: t.get(k) for k in (*GRID_KEYS, "setting")}, "error": error})
        return failures
    finally:
        if started:
            ray.shutdown()
