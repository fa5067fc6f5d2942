"""A sweep's statistics with rliable (Agarwal et al., 2021): IQM with stratified-bootstrap confidence intervals.

    fm2gym report docs/results/sweeps/grasp-features
    fm2gym report docs/results/sweeps/grasp-features docs/results/sweeps/grasp-rewards --out docs/results/sweeps/grasp

Reads every trial's ``results.json`` (held-out success) and ``evaluations.npz`` (the learning curve) under
the sweep's folder (or several sweeps' folders, pooled) and groups the trials into configurations (algo, env,
features, reward_type, object, ``task``, the env options of :data:`TASK_KWARGS` the trials ran with (a
layout: the FM2 expert and the floors are read for the same), the sweep's named ``setting`` if any, and
``actions``: the held-out evaluation
by the policy's mean action, and, where the trials have it, by sampled actions), one score per training seed.
Writes
into the folder (``--out`` for pooled sweeps):

- ``aggregate.json``: ``{"rows": [...], "improvement": [...]}``; a row per configuration with ``n_seeds``,
  (and, where the sweep has ``floors_*.json``, a row per floor, ``"algo"`` zero, random or constant, with
  ``"floor": true``, and on each configuration's row ``best_floor`` and ``p_over_floor`` [``_ci``]),
  ``n_timesteps`` (per trial), ``iqm`` of the final held-out success over seeds (in [0, 1]) with its 95%
  stratified-bootstrap interval ``ci_low``, ``ci_high``, the mean wall time per trial and the FM2 expert's
  success on the same held-out seeds; a pair per two configurations that differ in one key (features,
  reward_type, setting or actions), or in the method (``algo``) and at most its own :data:`METHOD_OWN` (the
  demonstrations of BC, the reward of PPO) by the mean action: ``probability`` that a seed of ``a`` beats one
  of ``b``, with its interval (rliable's, which takes the two as independent sets of seeds: for ``actions``,
  the same trainings evaluated two ways, the pair is made only where both rows have the same seeds);
- ``performance_profile.png``: the fraction of runs above each success level, with bands;
- ``sample_efficiency.png``: IQM success against training steps (the periodic evaluations), with bands;
- ``wall_clock.png``: the same against training wall-clock minutes (behaviour-cloning rows, which learn from
  no environment step, have neither curve, and ``steps_per_s`` null), and in the rows ``steps_per_s`` and
  ``minutes_to_target``, the minutes until the periodic evaluations' IQM first reaches :data:`TARGET`: success
  per hour of this machine, by which the shipped hyperparameters are chosen;
- ``report.md``: the tables and the figures, and "against the planner": per task, each configuration's episodes'
  measures (``metrics`` in its rows: episode length, the palm's path, turning and minimum clearance, contact
  error, epsilon, wall time, each the mean over seeds) beside the FM2 expert's and the floors' on the same
  seeds, and each as a ratio of the expert's, marked better or worse.

A trial that did not finish is listed, not silently left out: one whose ``error.json`` (written by the sweep
when the trial failed) stands in place of a ``results.json``, and one whose ``results.json`` or
``evaluations.npz`` cannot be read (truncated, not JSON or not an ``.npz``, a value of the wrong kind). Such a
trial is skipped with a warning on stderr that names its file and what is wrong, and is listed with its
one-line error under "Failed trials" in ``report.md`` and in ``aggregate.json``'s ``"failed"``; the other
trials are reported as usual. ``reps`` (``--reps``) is at most :data:`MAX_REPS`; every file the report
writes must resolve inside its folder (a symlink out of it is refused).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from fm2gym.baselines.sweep_bc import IMITATION

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

CONFIG_KEYS = ("algo", "env", "features", "reward_type", "object", "task", "setting", "actions")
#: The env options that change the task an agent is scored on, not how it learns (a trial's ``env_kwargs``):
#: the FM2 expert and the floors are evaluated with them, and each row is compared with theirs. Options at the
#: env's defaults are left out (a trial that names ``layout: table`` is the table's).
TASK_KWARGS = (
    "layout",
    "clutter",
    "planner",
    "max_episode_steps",
    "hand",
    "version",
    "distance_threshold",
    "palm_tolerance",
    "contact_tolerance",
    "palm_speed",
    "joint_step",
)
#: The longest task tag; a longer one, or one with characters a file name should not hold, is a hash.
MAX_TAG = 100
#: The floors each agent row is compared with (fm2gym.baselines.floors), by their ``algo`` in the rows.
FLOORS = ("zero", "random", "constant")
#: The success that "minutes to target" waits for: issue 15's bar for an agent that learns the grasp.
TARGET = 0.8
COMPARED = ("features", "reward_type", "setting", "actions")
#: Two methods (``algo``) are compared on the same task where they differ in nothing else but these, as each
#: method's own: behaviour cloning's number of demonstrations (its ``setting``) or PPO's reward (DAgger and
#: BC learn from the expert's actions, not from a reward).
METHOD_OWN = ("setting", "reward_type")
#: The episodes' measures the "against the planner" tables show (a trial's, the expert's and the floors'
#: ``metrics``, as fm2gym.baselines.sweep.METRICS writes them), and which way each is better.
BETTER = {
    "length": "lower",
    "palm_length": "lower",
    "palm_turning_per_metre": "lower",
    "palm_min_clearance": "higher",
    "episodes_touching": "higher",
    "contact_error": "lower",
    "epsilon": "higher",
    "wall_time": "lower",
}
MEASURES = tuple(BETTER)
REPS = 50_000  # bootstrap resamples of the rows' intervals, as rliable's default
#: Resamples of the improvement pairs' intervals and of the figures' bands (at most ``reps``). A band's
#: resample costs a row interval's one times the row's periodic evaluations (timings: ``docs/baselines-notes.md``).
BAND_REPS = 2000
#: The most resamples ``reps`` may ask for: about 5 minutes a row here at the default's 15 s per 50,000.
MAX_REPS = 1_000_000
#: What a trial's ``results.json`` must hold for the report to read it.
RESULT_KEYS = (
    *("algo", "env", "features", "reward_type", "object", "seed", "n_timesteps", "eval_seeds"),
    *("success", "successes", "train_wall_s", "eval_wall_s"),
)


@contextlib.contextmanager
def _seeded(seed: int):
    """rliable 1.2's bootstraps draw from NumPy's global generator (its ``random_state`` reaches nothing):
    seed it, so that a report made twice from the same trials is the same, and give the caller's state back."""
    state = np.random.get_state()  # noqa: NPY002 - the legacy global generator is the one rliable draws from
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def iqm(scores: np.ndarray) -> float:
    """The interquartile mean of ``scores`` (runs, tasks): rliable's aggregate IQM."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(np.asarray(scores, dtype=float)))


def iqm_interval(scores: ArrayLike, reps: int = REPS, seed: int = 0) -> tuple[float, float, float]:
    """IQM of ``scores`` (one per seed) and its 95% stratified-bootstrap percentile interval."""
    from rliable import library as rly
    from rliable import metrics

    x = np.asarray(scores, dtype=float).reshape(-1, 1)
    with _seeded(seed):
        point, interval = rly.get_interval_estimates(
            {"x": x},
            lambda s: np.array([metrics.aggregate_iqm(s)]),
            reps=reps,
        )
    return float(point["x"][0]), float(interval["x"][0, 0]), float(interval["x"][1, 0])


def improvement(a: ArrayLike, b: ArrayLike, reps: int = BAND_REPS, seed: int = 0) -> tuple[float, float, float]:
    """rliable's probability of improvement of ``a`` over ``b`` (scores per seed) with its 95% interval."""
    from rliable import library as rly
    from rliable import metrics

    xa = np.asarray(a, dtype=float).reshape(-1, 1)
    xb = np.asarray(b, dtype=float).reshape(-1, 1)
    with _seeded(seed):
        point, interval = rly.get_interval_estimates(
            {"ab": [xa, xb]},
            lambda x, y: np.array([metrics.probability_of_improvement(x, y)]),
            reps=reps,
        )
    return float(point["ab"][0]), float(interval["ab"][0, 0]), float(interval["ab"][1, 0])


def check_reps(reps: int) -> None:
    """Raise a ValueError that names ``reps`` unless it is a whole number of resamples, at least 1 and at most
    :data:`MAX_REPS`."""
    if isinstance(reps, bool) or not isinstance(reps, (int, np.integer)) or reps < 1:
        raise ValueError(f"reps (the bootstrap's resamples) must be a whole number, at least 1; got {reps!r}")
    if reps > MAX_REPS:
        raise ValueError(f"--reps (the bootstrap's resamples) must be at most {MAX_REPS:,}; got {reps:,}")


def _under(out: str | Path, path: str | Path) -> Path:
    """``path``, after a ValueError unless it resolves (symlinks followed) inside the folder ``out``."""
    base, resolved = Path(out).resolve(), Path(path).resolve()
    if resolved != base and not resolved.is_relative_to(base):
        raise ValueError(f"{str(path)!r} resolves to {str(resolved)!r}, outside {str(base)!r}: refused")
    return Path(path)


def task_kwargs(env_kwargs: dict | None) -> dict:
    """The options of ``env_kwargs`` that change the task (:data:`TASK_KWARGS`), those at the env's defaults
    (:class:`fm2gym.envs.options.EnvOptions`) left out."""
    import dataclasses

    from fm2gym.envs.options import EnvOptions

    defaults = {f.name: f.default for f in dataclasses.fields(EnvOptions)}
    kw = env_kwargs or {}
    return {
        k: kw[k]
        for k in TASK_KWARGS
        if k in kw and kw[k] is not None and not (k != "version" and k in defaults and kw[k] == defaults[k])
    }


def task_tag(env_kwargs: dict | None) -> str:
    """A short, canonical name of the task options of ``env_kwargs`` ("" for none: the id's own task), e.g.
    ``"layout-shelf_max_episode_steps-240"``, a dict's (a ``planner``'s settings) flattened in sorted order
    (``"planner.stop-grey_level"``): the expert's and the floors' files and the rows carry it. One longer than
    :data:`MAX_TAG` or with other characters than letters, digits, ``._-`` is ``"task-"`` and a hash."""
    kw = task_kwargs(env_kwargs)
    pairs = []
    for k in sorted(kw):
        v = kw[k]
        items = sorted(v.items()) if isinstance(v, dict) else [(None, v)]
        pairs += [(k if sub is None else f"{k}.{sub}", x) for sub, x in items]
    tag = "_".join(f"{k}-{v}" for k, v in pairs)
    if len(tag) > MAX_TAG or not all(c.isalnum() or c in "._-" for c in tag):
        digest = hashlib.sha1(json.dumps(kw, sort_keys=True, default=str).encode()).hexdigest()[:12]
        tag = f"task-{digest}"
    return tag


def _label(cfg: dict) -> str:
    return (
        f"{cfg['algo']} {cfg['env'].split('/')[-1]} features={cfg['features']} reward={cfg['reward_type']}"
        + (f" object={cfg['object']}" if cfg["object"] != "random" else "")
        + (f" task={cfg['task']}" if cfg.get("task") else "")
        + (f" setting={cfg['setting']}" if cfg.get("setting") else "")
        + (SAMPLED if cfg.get("actions") == "sampled" else "")
    )


def load_trials(sweep_dir: Path, failed: list[dict] | None = None) -> list[dict]:
    """Every finished trial's results, with its learning curve (steps, success per evaluation) if any: one
    entry with ``actions="mean"`` (the held-out evaluation by the policy's mean action) and, where the trial
    has it, one with ``actions="sampled"`` (by sampled actions; the same training, so no curve of its own).
    A trial that failed (its ``error.json``) or whose files cannot be read is left out, with a warning on
    stderr naming its file, and appended to ``failed`` (``{"trial", "path", "error"}``) where given."""
    failed = [] if failed is None else failed
    out = []
    for path in sorted(Path(sweep_dir).glob("*/results.json")):
        npz, file = path.parent / "evaluations.npz", path
        try:
            r = _read_results(path)
            file = npz
            curve = _read_curve(npz) if npz.is_file() else None
        except ValueError as err:
            print(f"report: skipped {path.parent.name}: {err}", file=sys.stderr)
            failed.append({"trial": path.parent.name, "path": str(file), "error": str(err)})
            continue
        r["actions"] = "mean"
        hp = r.get("hyperparams")
        r["task"] = task_tag(hp.get("env_kwargs") if isinstance(hp, dict) else None)
        if "successes_sampled" in r:
            out.append(
                {
                    **r,
                    "actions": "sampled",
                    "success": r["success_sampled"],
                    "successes": r["successes_sampled"],
                    "eval_wall_s": r["eval_sampled_wall_s"],
                }
            )
        if curve is not None:
            r["curve"] = curve
        out.append(r)
    for path in sorted(Path(sweep_dir).glob("*/error.json")):
        if not (path.parent / "results.json").is_file():  # else it finished on a later run
            failed.append({"trial": path.parent.name, "path": str(path), "error": _read_error(path)})
    return out


def _read_error(path: Path) -> str:
    """The one-line error of a failed trial's ``error.json`` (as the sweep writes it)."""
    try:
        return str(json.loads(path.read_text())["error"])
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
        return f"(its {path.name} cannot be read: {type(err).__name__}: {err})"


def _number(value, least: float = -math.inf, most: float = math.inf) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and least <= value <= most


def _flags(value) -> bool:
    """Whether ``value`` is a non-empty list of episodes' successes."""
    return isinstance(value, list) and bool(value) and all(isinstance(s, bool) for s in value)


def _read_results(path: Path) -> dict:
    """A trial's ``results.json``; a ValueError naming the file where it is not readable JSON or a value is not
    of its kind."""
    try:
        r = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ValueError(f"{path}: not readable JSON ({type(err).__name__}: {err})") from None
    if not isinstance(r, dict):
        raise ValueError(f"{path}: not a mapping of results (a {type(r).__name__})")
    missing = [k for k in RESULT_KEYS if k not in r]
    if missing:
        raise ValueError(f"{path}: no {', '.join(missing)}")
    checks = {
        "success": _number(r["success"], 0, 1),
        "successes": _flags(r["successes"]),
        "seed": isinstance(r["seed"], int) and not isinstance(r["seed"], bool),
        "n_timesteps": _number(r["n_timesteps"], 0 if r.get("algo") in IMITATION else 1),  # bc: none
        "eval_seeds": isinstance(r["eval_seeds"], list) and len(r["eval_seeds"]) == 2,
        "train_wall_s": _number(r.get("train_wall_s"), 1e-9, math.inf),
        "eval_wall_s": _number(r.get("eval_wall_s"), 0),
    }
    if "successes_sampled" in r:
        checks["success_sampled"] = _number(r.get("success_sampled"), 0, 1)
        checks["successes_sampled"] = _flags(r["successes_sampled"])
        checks["eval_sampled_wall_s"] = _number(r.get("eval_sampled_wall_s"), 0)
    bad = [k for k, ok in checks.items() if not ok]
    if bad:
        raise ValueError(f"{path}: {bad[0]} is not what a trial writes, got {r.get(bad[0])!r}")
    return r


def _read_curve(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """A trial's learning curve from its ``evaluations.npz``: the steps and the success of each evaluation
    (None where it has no successes); a ValueError naming the file where it cannot be read."""
    try:
        with np.load(path) as data:
            if "successes" not in data:
                return None
            steps, successes = np.asarray(data["timesteps"]), np.asarray(data["successes"], dtype=float)
    except Exception as err:  # np.load of a file that is not an .npz raises any of a dozen kinds
        raise ValueError(f"{path}: not a readable .npz ({type(err).__name__}: {err})") from None
    if steps.ndim != 1 or successes.ndim != 2 or len(steps) != len(successes):
        raise ValueError(f"{path}: timesteps {steps.shape} and successes {successes.shape} do not match")
    return steps.astype(int), successes.mean(axis=1)


def aggregate(trials: list[dict], experts: dict | None = None, reps: int = REPS) -> dict:
    """The rows and improvement pairs of :func:`write_report`'s ``aggregate.json``."""
    check_reps(reps)
    groups: dict[tuple, list[dict]] = {}
    for t in trials:
        groups.setdefault(tuple(t.get(k) for k in CONFIG_KEYS), []).append(t)
    rows = []
    for key, ts in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        scores = [t["success"] for t in sorted(ts, key=lambda t: t["seed"])]
        point, lo, hi = iqm_interval(scores, reps=reps)
        row = dict(zip(CONFIG_KEYS, key, strict=True))
        row.update(
            n_seeds=len(ts),
            seeds=sorted(t["seed"] for t in ts),
            n_timesteps=int(max(t["n_timesteps"] for t in ts)),
            iqm=point,
            ci_low=lo,
            ci_high=hi,
            scores=scores,
            wall_s=float(np.mean([t["train_wall_s"] + t["eval_wall_s"] for t in ts])),
            eval_episodes=len(ts[0]["successes"]),
            expert=(experts or {}).get((row["env"], row["object"], row.get("task") or "")),
            steps_per_s=(
                float(np.mean([t["n_timesteps"] / t["train_wall_s"] for t in ts]))
                if all(t["n_timesteps"] for t in ts)
                else None  # behaviour cloning: no environment step of learning
            ),
        )
        row["minutes_to_target"] = _minutes_to_target(ts)
        row["metrics"] = seed_mean_metrics(ts)
        # The expert's steps it learned from (BC, DAgger, DAPG), apart from its own environment steps.
        demos = [t.get("demo_steps") for t in ts]
        row["demo_steps"] = float(np.mean(demos)) if all(_number(d, 0) for d in demos) else None
        rows.append(row)
    pairs = []
    for i, a in enumerate(rows):
        for b in rows[i + 1 :]:
            differ = [k for k in CONFIG_KEYS if a[k] != b[k]]
            # The two evaluations of the same trainings are compared only where both have the same seeds.
            same = differ != ["actions"] or a["seeds"] == b["seeds"]
            one = len(differ) == 1 and differ[0] in COMPARED and same
            methods = "algo" in differ and set(differ) <= {"algo", *METHOD_OWN} and a["actions"] == "mean"
            if one or methods:
                p, lo, hi = improvement(a["scores"], b["scores"], reps=min(reps, BAND_REPS))
                key = ", ".join(differ)
                pairs.append(
                    {"a": _label(a), "b": _label(b), "key": key, "probability": p, "ci_low": lo, "ci_high": hi}
                )
    return {"rows": rows, "improvement": pairs}


def _curves(ts: list[dict]) -> tuple[np.ndarray, np.ndarray] | None:
    """The configuration's periodic evaluations: their steps and success, (seeds, evaluations), on the
    evaluations every seed has; None without learning curves."""
    curves = [t["curve"] for t in ts if "curve" in t]
    if not curves:
        return None
    n = min(len(c[0]) for c in curves)
    return np.asarray(curves[0][0][:n]), np.stack([c[1][:n] for c in curves])


def _seconds_per_step(ts: list[dict]) -> float:
    """The configuration's mean training wall-clock per environment step (periodic evaluations included)."""
    return float(np.mean([t["train_wall_s"] / t["n_timesteps"] for t in ts if "curve" in t]))


def _minutes_to_target(ts: list[dict]) -> float | None:
    """Wall-clock minutes of training until the IQM over seeds of the periodic evaluations first reaches
    :data:`TARGET`: that evaluation's step times the configuration's mean training time per step (the
    periodic evaluations included). None where it never does, or without curves."""
    curve = _curves(ts)
    if curve is None:
        return None
    steps, success = curve
    iqms = np.array([iqm(success[:, j : j + 1]) for j in range(success.shape[1])])
    hit = np.flatnonzero(iqms >= TARGET - 1e-9)  # successes are counted in tenths: 0.8 may be 0.7999...
    if not len(hit):
        return None
    return float(steps[hit[0]] * _seconds_per_step(ts) / 60)


#: The label's ending of a configuration's row that samples its policy's actions.
SAMPLED = " actions=sampled"
#: The files a report writes into its folder.
OUTPUTS = ("aggregate.json", "report.md", "performance_profile.png", "sample_efficiency.png", "wall_clock.png")


def write_report(sweep_dir: str | Path | Sequence[str | Path], reps: int = REPS, out: str | Path | None = None) -> Path:
    """Aggregate the sweep in ``sweep_dir`` (see the module docstring) into it; returns ``report.md``.
    Several sweep folders are pooled, as one sweep whose trials are all theirs (so that configurations of two
    sweeps are compared), into ``out``, which several folders need. ``reps`` is the bootstrap's resamples for
    the rows' intervals (the pairs' and the bands' take at most :data:`BAND_REPS`); the time grows with it
    (see ``docs/baselines-notes.md``). Failed and unreadable trials are skipped, each named on stderr, and
    listed in the report (the module docstring)."""
    check_reps(reps)
    dirs = _sweep_dirs(sweep_dir, out)
    sweep_dir = Path(out) if out is not None else dirs[0]
    failed: list[dict] = []
    trials = [t for d in dirs for t in load_trials(d, failed)]
    if not trials and not failed:
        raise ValueError(f"{', '.join(map(str, dirs))}: no finished trial (no */results.json)")
    _check_poolable(trials)
    for name in OUTPUTS:  # a symlink in the folder does not take the report elsewhere
        _under(sweep_dir, sweep_dir / name)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    agg = {**aggregate(trials, _experts(dirs), reps), "failed": failed}
    figures = _figures(sweep_dir, trials, agg["rows"], min(reps, BAND_REPS)) if trials else []
    seeds = trials[0]["eval_seeds"] if trials else None
    add_floors(agg, _floors(dirs), min(reps, BAND_REPS), seeds)  # after the figures: the agents' rows alone there
    (sweep_dir / "aggregate.json").write_text(json.dumps(agg, indent=2))
    command = f"fm2gym report {' '.join(map(_shown, dirs))}{'' if out is None else f' --out {_shown(sweep_dir)}'}"
    lines = [
        f"# Sweep `{sweep_dir.name}`" if len(dirs) == 1 else f"# Sweeps {', '.join(f'`{d.name}`' for d in dirs)}",
        "",
        f"Made by `{command}` from {sum(t['actions'] == 'mean' for t in trials)} trials"
        + (f" ({len(failed)} failed, listed below)" if failed else "")
        + (
            f"; {trials[0].get('machine', '')}. Success is the final agent's on the held-out seeds "
            f"{trials[0]['eval_seeds'][0]}-{trials[0]['eval_seeds'][1]}; IQM over training seeds "
            "with 95% stratified-bootstrap intervals (rliable)."
            if trials
            else "."
        ),
        "",
        *(_rows_table([r for r in agg["rows"] if not r.get("floor")]) if trials else []),
        *_floors_table(agg["rows"]),
        *_improvement_table(agg["improvement"]),
        *_planner_table(agg["rows"], _reference_metrics(dirs)),
        *_failed_table(failed),
        "",
        *(f"![{f.stem}]({f.name})" for f in figures),
        "",
    ]
    report = sweep_dir / "report.md"
    report.write_text("\n".join(lines))
    if failed:
        print(f"report: {len(failed)} failed trials, listed in {report}", file=sys.stderr)
    return report


def _failed_table(failed: list[dict]) -> list[str]:
    """The report's list of failed (or unreadable) trials with their one-line errors, a blank line before it."""
    if not failed:
        return []
    lines = ["", "Failed trials (not in the rows above):", "", "| trial | error |", "|---|---|"]
    for f in failed:
        error = " ".join(f["error"].split()).replace("|", "\\|")
        lines.append(f"| {f['trial']} | {error} |")
    return lines


def _sweep_dirs(sweep_dir: str | Path | Sequence[str | Path], out: str | Path | None) -> list[Path]:
    """The sweep folders :func:`write_report` reads: each existing, none twice, several only with ``out``."""
    dirs = [Path(sweep_dir)] if isinstance(sweep_dir, (str, Path)) else [Path(d) for d in sweep_dir]
    if not dirs:
        raise ValueError("no sweep folder given")
    if len({d.resolve() for d in dirs}) < len(dirs):
        raise ValueError(f"a sweep folder is given twice: {', '.join(map(str, dirs))}")
    if out is None and len(dirs) > 1:
        raise ValueError(f"{len(dirs)} sweep folders are pooled into a folder of their own: give out")
    for d in dirs:
        if not d.is_dir():
            raise ValueError(f"sweep folder {str(d)!r} does not exist")
    return dirs


def _check_poolable(trials: list[dict]) -> None:
    """A ValueError where pooled sweeps count a seed of a configuration twice, or were evaluated on different
    held-out seeds."""
    seen = set()
    for t in trials:
        key = tuple(t.get(k) for k in CONFIG_KEYS) + (t["seed"],)
        if key in seen:
            raise ValueError(f"two trials of {_label(t)} seed {t['seed']}: pool sweeps of different configurations")
        seen.add(key)
        if t["eval_seeds"] != trials[0]["eval_seeds"]:
            raise ValueError(
                f"trials evaluated on different seeds ({t['eval_seeds']} against {trials[0]['eval_seeds']}): "
                "their successes cannot be compared"
            )


def _experts(dirs: list[Path]) -> dict[tuple[str, str, str], float]:
    """The FM2 expert's held-out success by (env, object, task tag), from the sweeps' ``expert_*.json``."""
    experts = {}
    for path in (p for d in dirs for p in d.glob("expert_*.json")):
        try:
            e = json.loads(path.read_text())
            experts[(e["env"], e["object"], e.get("task", ""))] = e["success"]
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
            print(f"report: skipped {path}: not the expert's results ({type(err).__name__}: {err})", file=sys.stderr)
    return experts


def _reference_metrics(dirs: list[Path]) -> dict[tuple[str, str, str], dict[str, dict]]:
    """The measures of the FM2 expert's and each floor's episodes on the held-out seeds by (env, object, task
    tag), ``{"expert": {...}, "zero": {...}, ...}``, from the sweeps' ``expert_*.json`` and ``floors_*.json``
    where they hold them (files made before the measures were kept have none)."""
    found: dict[tuple[str, str, str], dict[str, dict]] = {}
    for path in sorted(p for d in dirs for p in (*d.glob("expert_*.json"), *d.glob("floors_*.json"))):
        try:
            data = json.loads(path.read_text())
            key, measures = (data["env"], data["object"], data.get("task", "")), data.get("metrics")
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
            continue  # named on stderr by _experts or _floors
        if not isinstance(measures, dict):
            continue
        named = {"expert": measures} if path.name.startswith("expert_") else measures
        for name, m in named.items():
            if isinstance(m, dict) and all(k in m for k in MEASURES):
                found.setdefault(key, {})[name] = m
    return found


def _floors(dirs: list[Path]) -> dict[tuple[str, str, str], dict]:
    """The floors' held-out success by (env, object, task tag), from the sweeps' ``floors_*.json`` (zero, random,
    constant and the constant's choice); an unreadable file is skipped, named on stderr."""
    found = {}
    for path in (p for d in dirs for p in d.glob("floors_*.json")):
        try:
            f = json.loads(path.read_text())
            entry = {k: f[k] for k in (*FLOORS, "constant_choice", "eval_seeds")}
            if not all(isinstance(f[k], (int, float)) and 0 <= f[k] <= 1 for k in FLOORS):
                raise ValueError(f"success rates must lie in [0, 1], got {[f[k] for k in FLOORS]}")
            found[(f["env"], f["object"], f.get("task", ""))] = entry
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
            print(f"report: skipped {path}: not the floors' results ({type(err).__name__}: {err})", file=sys.stderr)
    return found


def add_floors(
    agg: dict, floors: dict[tuple[str, str, str], dict], reps: int = BAND_REPS, eval_seeds: list | None = None
) -> None:
    """Floor rows (``"algo"``: zero, random, constant) in ``agg["rows"]`` for each env and object with floors,
    and on each agent row the best floor (``best_floor``) and ``p_over_floor``: rliable's probability that the
    agent's success exceeds it, with its 95% interval (``p_over_floor_ci``). Floors evaluated on other seeds
    than ``eval_seeds`` (the trials') are left out, named on stderr."""
    for key, f in list(floors.items()):
        if eval_seeds is not None and list(f["eval_seeds"]) != list(eval_seeds):
            print(
                f"report: floors of {key} left out: their seeds {f['eval_seeds']} are not the trials'", file=sys.stderr
            )
            del floors[key]
    for row in agg["rows"]:
        f = floors.get((row["env"], row["object"], row.get("task") or ""))
        row["best_floor"] = None if f is None else max(f[k] for k in FLOORS)
        if f is not None:
            p, lo, hi = improvement(row["scores"], [row["best_floor"]] * len(row["scores"]), reps=reps)
            row["p_over_floor"], row["p_over_floor_ci"] = p, [lo, hi]
    for (env, obj, task), f in sorted(floors.items()):
        for name in FLOORS:
            row = dict.fromkeys(CONFIG_KEYS) | {"algo": name, "env": env, "object": obj, "task": task, "floor": True}
            row |= {"iqm": f[name], "eval_seeds": f["eval_seeds"]}
            if name == "constant":
                row["action"] = f["constant_choice"]["action"]
            agg["rows"].append(row)


def seed_mean_metrics(ts: list[dict]) -> dict | None:
    """A configuration's episodes' measures (:data:`MEASURES`): each the mean over its seeds of the trial's
    figure (a mean over its held-out episodes; the palm's minimum clearance the trial's worst episode), None
    where a seed has none (a mean over no episode) or a trial holds no measures (one made before they were
    kept, or a sampled-action row, whose measures are not kept)."""
    if any(t.get("actions", "mean") != "mean" or not isinstance(t.get("metrics"), dict) for t in ts):
        return None
    out = {}
    for k in MEASURES:
        values = [t["metrics"].get(k) for t in ts]
        out[k] = float(np.mean(values)) if all(_number(v) for v in values) else None
    return out


def _planner_table(rows: list[dict], references: dict[tuple[str, str, str], dict[str, dict]]) -> list[str]:
    """The report's "against the planner" tables: per task, each agent's episodes' measures beside the FM2
    expert's and the floors' on the same held-out seeds, then each agent's measures as a ratio of the
    expert's, marked better or worse (none where no row has measures)."""
    agents = [r for r in rows if not r.get("floor") and r.get("metrics")]
    tasks = sorted({_task_key(r) for r in agents})
    if not tasks:
        return []
    lines = [
        "",
        "## Against the planner",
        "",
        "The episodes of the held-out evaluation (mean actions), measured as the FM2 expert's and the floors' on "
        "the same seeds: episode length (steps), the palm's path length (m) and turning (rad/m, where it moves "
        "1 cm or more), its minimum clearance from the scene's solids (mm, the worst episode), the episodes that "
        "end with every fingertip on the object, and over those the contact error (mm, fingertips from their "
        "planned contacts) and the grasp's epsilon (Ferrari-Canny), and the wall time (s) per episode. An agent's "
        "figure is the mean over its training seeds of each seed's.",
    ]
    for key in tasks:
        env, obj, task = key
        refs = references.get(key, {})
        lines += ["", f"{env}, object {obj}" + (f", {task}" if task else "") + ":", ""]
        lines += [
            "| agent | success | length | palm path (m) | turning (rad/m) | palm min clearance (mm) "
            "| ending in contact | contact error (mm) | epsilon | s / episode |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        mine = [r for r in agents if _task_key(r) == key]
        floor_success = {r["algo"]: r["iqm"] for r in rows if r.get("floor") and _task_key(r) == key}
        expert = next((r["expert"] for r in mine if r.get("expert") is not None), None)
        for r in mine:
            cell = f"{r['iqm']:.2f} [{r['ci_low']:.2f}, {r['ci_high']:.2f}]"
            lines.append(_measures_line(_agent_name(r), cell, r["metrics"], r["eval_episodes"]))
        for name in ("expert", *FLOORS):
            if name in refs:
                success = expert if name == "expert" else floor_success.get(name)
                cell = "-" if success is None else f"{success:.2f}"
                lines.append(
                    _measures_line(
                        "FM2 expert" if name == "expert" else f"floor: {name}",
                        cell,
                        refs[name],
                        mine[0]["eval_episodes"],
                    )
                )
        if "expert" in refs:
            lines += _against_expert(mine, refs["expert"])
    return lines


def _task_key(row: dict) -> tuple[str, str, str]:
    return row["env"], row["object"], row.get("task") or ""


def _agent_name(row: dict) -> str:
    return f"{row['algo']} features={row['features']}" + (f" {row['setting']}" if row.get("setting") else "")


def _measures_line(name: str, success: str, m: dict, episodes: int) -> str:
    def cell(key: str, scale: float = 1.0, fmt: str = ".3f") -> str:
        v = m.get(key)
        return "-" if v is None else f"{scale * v:{fmt}}"

    touching = "-" if m.get("episodes_touching") is None else f"{m['episodes_touching']:.1f} of {episodes}"
    return (
        f"| {name} | {success} | {cell('length', fmt='.0f')} | {cell('palm_length')} | "
        f"{cell('palm_turning_per_metre', fmt='.1f')} | {cell('palm_min_clearance', 1000, '.1f')} | {touching} | "
        f"{cell('contact_error', 1000, '.1f')} | {cell('epsilon')} | {cell('wall_time', fmt='.2f')} |"
    )


def _against_expert(agents: list[dict], expert: dict) -> list[str]:
    """Each agent's measures as a ratio of the expert's, each marked better or worse by :data:`BETTER`."""
    names = {
        "length": "length",
        "palm_length": "palm path",
        "palm_turning_per_metre": "turning",
        "palm_min_clearance": "min clearance",
        "contact_error": "contact error",
        "epsilon": "epsilon",
        "wall_time": "s / episode",
    }
    lines = ["", "Each agent's measure over the expert's (x), better or worse than the expert's:", ""]
    lines += ["| agent | " + " | ".join(names.values()) + " |", "|---|" + "---:|" * len(names)]
    for r in agents:
        cells = []
        for k in names:
            a, e = r["metrics"].get(k), expert.get(k)
            if a is None or e is None or e == 0:
                cells.append("-")
                continue
            better = (a > e) if BETTER[k] == "higher" else (a < e)
            cells.append(f"{a / e:.2f}x {'better' if better else 'worse' if a != e else 'same'}")
        lines.append(f"| {_agent_name(r)} | " + " | ".join(cells) + " |")
    return lines


def _floors_table(rows: list[dict]) -> list[str]:
    """The report's table of floors on the same held-out seeds (none without floors), a blank line before."""
    floors = [r for r in rows if r.get("floor")]
    if not floors:
        return []
    lines = ["", "Floors on the same held-out seeds (one run each; `constant`: the best of a grid on tuning seeds):"]
    lines += ["", "| floor | env | object | success | action |", "|---|---|---|---:|---|"]
    for r in floors:
        action = ", ".join(f"{v:g}" for v in r["action"]) if "action" in r else "-"
        where = r["object"] + (f" ({r['task']})" if r.get("task") else "")
        lines.append(f"| {r['algo']} | {r['env']} | {where} | {r['iqm']:.2f} | {action} |")
    return lines


def _rows_table(rows: list[dict]) -> list[str]:
    """The report's table of configurations, with columns for named settings and the evaluation's actions
    only where a row has them."""
    named = any(r["setting"] for r in rows)  # a column for named settings, where a sweep has them
    acted = any(r["actions"] == "sampled" for r in rows)  # and for the evaluation's actions
    tasked = any(r.get("task") for r in rows)  # and for task options (a layout)
    demos = any(r.get("demo_steps") is not None for r in rows)  # and for the demonstrations' steps
    lines = [
        "| algo | env | features | reward | object | "
        + ("task | " if tasked else "")
        + ("setting | " if named else "")
        + ("actions | " if acted else "")
        + "seeds | steps per run | "
        + ("demo steps per run | " if demos else "")
        + "IQM success | 95% CI | wall / run (min) | steps / s | "
        + f"min to IQM {TARGET:.1f} | expert (same seeds) | best floor | P(> best floor) |",
        "|---|---|---|---|---|"
        + ("---|" if tasked else "")
        + ("---|" if named else "")
        + ("---|" if acted else "")
        + "---:|---:|"
        + ("---:|" if demos else "")
        + "---:|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        expert = f"{r['expert']:.2f}" if r["expert"] is not None else "-"
        to_target = f"{r['minutes_to_target']:.0f}" if r["minutes_to_target"] is not None else "-"
        no_curve = r["actions"] == "sampled" or r["algo"] in IMITATION  # no learning curve of its own
        to_target = "n/a" if no_curve else to_target
        rate = "-" if r["steps_per_s"] is None else f"{r['steps_per_s']:.0f}"
        setting = (f"{r.get('task') or '-'} | " if tasked else "") + (f"{r['setting'] or '-'} | " if named else "")
        setting += f"{r['actions'] or 'mean'} | " if acted else ""
        lines.append(
            f"| {r['algo']} | {r['env']} | {r['features']} | {r['reward_type']} | {r['object']} | {setting}"
            f"{r['n_seeds']} | {r['n_timesteps']} | "
            + (("-" if r.get("demo_steps") is None else f"{r['demo_steps']:.0f}") + " | " if demos else "")
            + f"{r['iqm']:.2f} | [{r['ci_low']:.2f}, {r['ci_high']:.2f}] | "
            f"{r['wall_s'] / 60:.1f} | {rate} | {to_target} | {expert} | {_floor_cells(r)} |"
        )
    return lines


def _floor_cells(row: dict) -> str:
    """A row's best floor and P(agent > it) with its interval, or dashes without floors."""
    if row.get("best_floor") is None:
        return "- | -"
    lo, hi = row["p_over_floor_ci"]
    return f"{row['best_floor']:.2f} | {row['p_over_floor']:.2f} [{lo:.2f}, {hi:.2f}]"


def _improvement_table(pairs: list[dict]) -> list[str]:
    """The report's table of improvement pairs (none without pairs), a blank line before it."""
    if not pairs:
        return []
    lines = ["", "| a | b | differs in | P(a > b) | 95% CI |", "|---|---|---|---:|---|"]
    for p in pairs:
        lines.append(
            f"| {p['a']} | {p['b']} | {p['key']} | {p['probability']:.2f} | [{p['ci_low']:.2f}, {p['ci_high']:.2f}] |"
        )
    return lines


def _shown(path: Path) -> str:
    """``path`` as a report names it: relative to the working directory where it lies under it (a sweep's
    driver passes absolute paths), so that reports made on different machines read the same."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


#: The figures' plot height (in) and the height each legend entry below it adds.
_PLOT_HEIGHT, _LEGEND_LINE = 4.0, 0.16


def _figsize(entries: int) -> tuple[float, float]:
    """A figure's size (in) with room for a legend of ``entries`` lines below its plot."""
    return 7.0, _PLOT_HEIGHT + 0.5 + _LEGEND_LINE * entries


def _legend_below(fig, ax, entries: int) -> None:
    """The legend under the plot, where it hides no line, one entry a row."""
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.1, right=0.97, top=1 - 0.35 / height, bottom=(0.55 + _LEGEND_LINE * entries) / height)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.5 / (_PLOT_HEIGHT - 0.35)), frameon=False)


def _line_styles(names: list[str]) -> dict[str, dict]:
    """A colour per configuration (tab10, tab20 past ten, then around again) and its sampled-action row dashed in
    its colour: one map for every figure of a report, so a configuration keeps its colour across them."""
    import matplotlib

    own = list(dict.fromkeys(n.removesuffix(SAMPLED) for n in names))
    cmap = matplotlib.colormaps["tab10" if len(own) <= 10 else "tab20"]
    colour = {n: cmap(i % cmap.N) for i, n in enumerate(own)}
    return {
        n: {"color": colour[n.removesuffix(SAMPLED)], "linestyle": "--" if n.endswith(SAMPLED) else "-"} for n in names
    }


def _figures(sweep_dir: Path, trials: list[dict], rows: list[dict], reps: int = BAND_REPS) -> list[Path]:
    """The performance profile and the sample-efficiency curves, their bands from ``reps`` resamples."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly
    from rliable import metrics

    labels = {tuple(r[k] for k in CONFIG_KEYS): _label(r) for r in rows}
    scores = {_label(r): np.asarray(r["scores"], dtype=float).reshape(-1, 1) for r in rows}
    taus = np.linspace(0.0, 1.0, 51)
    with _seeded(0):
        profiles, cis = rly.create_performance_profile(scores, taus, reps=reps)
    styles = _line_styles([_label(r) for r in rows])  # every row's label, the curves' among them
    fig, ax = plt.subplots(figsize=_figsize(len(profiles)))
    for name, profile in profiles.items():
        ax.plot(taus, profile, label=name, **styles[name])
        ax.fill_between(taus, cis[name][0], cis[name][1], alpha=0.15, color=styles[name]["color"])
    ax.set(xlabel="held-out success", ylabel="fraction of runs above", title="Performance profile", ylim=(-0.02, 1.02))
    _legend_below(fig, ax, len(profiles))
    paths = [sweep_dir / "performance_profile.png"]
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)
    curves: dict[str, list] = {}
    for t in trials:
        if "curve" in t:
            curves.setdefault(labels[tuple(t.get(k) for k in CONFIG_KEYS)], []).append(t)
    if not curves:
        return paths
    # Against training steps, and against training wall-clock (each configuration's mean time per step):
    # what a budget in hours buys, the measure the shipped hyperparameters are chosen by.
    figs = {
        "sample_efficiency": plt.subplots(figsize=_figsize(len(curves))),
        "wall_clock": plt.subplots(figsize=_figsize(len(curves))),
    }
    for name, ts in curves.items():
        steps, success = _curves(ts)
        with _seeded(0):
            point, interval = rly.get_interval_estimates(
                {"x": success[:, None, :]},
                lambda s: np.array([metrics.aggregate_iqm(s[..., j]) for j in range(s.shape[-1])]),
                reps=reps,
            )
        minutes = steps * _seconds_per_step(ts) / 60
        for key, x in (("sample_efficiency", steps), ("wall_clock", minutes)):
            ax = figs[key][1]
            ax.plot(x, point["x"], label=name, **styles[name])
            ax.fill_between(x, interval["x"][0], interval["x"][1], alpha=0.15, color=styles[name]["color"])
    for key, (fig, ax) in figs.items():
        if key == "sample_efficiency":
            ax.set(xlabel="training steps", title="Sample efficiency")
            ax.xaxis.set_major_formatter(matplotlib.ticker.EngFormatter())
        else:
            ax.set(xlabel="training wall-clock (min, periodic evaluations included)", title="Success per wall-clock")
        ax.set(ylabel="IQM success (periodic evaluations)", ylim=(-0.02, 1.02))
        _legend_below(fig, ax, len(curves))
        paths.append(sweep_dir / f"{key}.png")
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    return paths
