"""Behaviour cloning as a sweep's algorithm (``algo: bc``): each trial collects its own FM2-expert
demonstrations, fits a BC policy on them (:mod:`fm2gym.baselines.bc`) and is evaluated on the sweep's
held-out seeds like any other trial.

A trial's settings (the sweep file's ``hyperparams`` or a named ``settings`` entry), with their defaults in
:data:`BC_DEFAULTS`: ``demos`` (expert episodes, at most :data:`MAX_DEMOS`), ``epochs``, ``batch_size`` and
``lr``. Trial ``seed`` s collects from the seeds ``DEMO_SEED + s * DEMO_SEED_STRIDE + i`` (``i < demos``;
disjoint from the held-out seeds 200000.., the floors' tuning seeds 300000.. and every other training seed's),
so each training seed has its demonstrations of its own (the same seed's trials share theirs: a setting of 25
episodes has the first 25 of one of 100), and seeds the fit. The dataset stays in the trial's
``model/`` folder (not for git) with the policy (``model.pt``); ``results.json`` records ``n_timesteps`` 0
(no environment step of learning), ``demo_episodes``, ``demo_steps``, ``demo_seeds``, the settings used
(``bc_settings``), and ``train_wall_s`` the collection and the fit together.
"""

from __future__ import annotations

import math
import numbers
import shutil
import time
from pathlib import Path

__all__ = ["BC_DEFAULTS", "DEMO_SEED", "DEMO_SEED_STRIDE", "MAX_DEMOS", "check_bc", "run_bc_trial"]

BC_DEFAULTS = {"demos": 100, "epochs": 50, "batch_size": 256, "lr": 1e-3}
#: The first demonstration seed, and the seeds between two training seeds' demonstrations.
DEMO_SEED, DEMO_SEED_STRIDE = 400_000, 10_000
MAX_DEMOS = DEMO_SEED_STRIDE


def _settings(t: dict) -> dict:
    return {**BC_DEFAULTS, **(t.get("hyperparams") or {})}


def check_bc(t: dict, where: str) -> None:
    """A ValueError (prefixed by ``where``) for a BC trial's setting that is unknown or out of its range."""
    unknown = sorted(set(t.get("hyperparams") or {}) - set(BC_DEFAULTS))
    if unknown:
        raise ValueError(f"{where}: {unknown[0]!r} is not a bc setting; the settings are {sorted(BC_DEFAULTS)}")
    s = _settings(t)
    for name, most in (("demos", MAX_DEMOS), ("epochs", 10_000), ("batch_size", 1 << 20)):
        v = s[name]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= most:
            raise ValueError(f"{where}: {name} must be a whole number in [1, {most}], got {v!r}")
    lr = s["lr"]
    if not (isinstance(lr, numbers.Real) and not isinstance(lr, bool) and math.isfinite(lr) and lr > 0):
        raise ValueError(f"{where}: lr must be a positive, finite learning rate, got {lr!r}")


def bc_env_kwargs(t: dict) -> dict:
    """The env options a BC trial (``t``, or its ``results.json``) collects and is evaluated with."""
    env_kwargs = {"object": t["object"], "features": t["features"]}
    if t.get("reward_type"):
        env_kwargs["reward_type"] = t["reward_type"]
    return env_kwargs


def run_bc_trial(t: dict, folder: Path, held_out_seed: int) -> dict:
    """Collect, fit and evaluate one BC trial into ``folder``; returns its results (not yet written)."""
    from fm2gym.baselines import bc, evaluate

    from fm2gym.demos import collect

    s = _settings(t)
    model_dir = folder / "model"
    shutil.rmtree(model_dir, ignore_errors=True)  # an interrupted earlier try's
    model_dir.mkdir(parents=True)
    env_kwargs = bc_env_kwargs(t)
    dataset_id = "fm2gym/sweep/expert-v0"
    start = time.perf_counter()
    first = DEMO_SEED + t["seed"] * DEMO_SEED_STRIDE
    collect(t["env"], s["demos"], model_dir / "datasets", dataset_id, seed=first, env_kwargs=env_kwargs, progress=False)
    dataset = bc.load_dataset(dataset_id, model_dir / "datasets")
    policy, losses = bc.train_bc(dataset, s["epochs"], batch_size=s["batch_size"], lr=s["lr"], seed=t["seed"])
    policy.save(model_dir / "model.pt")
    train_wall = time.perf_counter() - start
    start = time.perf_counter()
    rows = evaluate.run_agent(t["env"], str(model_dir / "model.pt"), t["eval_episodes"], held_out_seed, env_kwargs)
    summary = evaluate.summarize(rows)
    return {
        "settings": s,
        "env_kwargs": env_kwargs,
        "n_timesteps": 0,
        "demo_episodes": s["demos"],
        "demo_steps": int(dataset.total_steps),
        "demo_seeds": [first, first + s["demos"] - 1],
        "final_loss": float(losses[-1]),
        "rows": rows,
        "summary": summary,
        "train_wall_s": train_wall,
        "eval_wall_s": time.perf_counter() - start,
    }
