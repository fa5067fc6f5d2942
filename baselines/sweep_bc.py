"""Behaviour cloning and DAgger as a sweep's algorithms (``algo: bc``, ``algo: dagger``): each trial collects its
own FM2-expert demonstrations, fits a BC policy on them (:mod:`fm2gym.baselines.bc`), a DAgger trial then runs
its rounds from there (:mod:`fm2gym.baselines.dagger`), and the policy is evaluated on the sweep's held-out seeds
like any other trial.

A trial's settings (the sweep file's ``hyperparams`` or a named ``settings`` entry), with their defaults in
:data:`BC_DEFAULTS`: ``demos`` (expert episodes, at most :data:`MAX_DEMOS`), ``epochs``, ``batch_size`` and
``lr``, and two of the demonstrations: ``noise``, DART's (:mod:`fm2gym.baselines.dart`: the expert's actions
taken with Gaussian noise of this standard deviation, its own actions kept as the labels; 0, the default, for
the expert's own episodes as ``fm2gym collect`` writes them), and ``settle``, the expert's wait between its grasp
and its lift in steps (None, the default, for the expert's own, 15: a wait the observation does not show,
which a clone cannot time). Trial ``seed`` s collects from the seeds ``DEMO_SEED + s * DEMO_SEED_STRIDE + i``
(``i < demos``; disjoint from the held-out seeds 200000.., the floors' tuning seeds 300000.. and every other
training seed's), so each training seed has its demonstrations of its own (the same seed's trials share theirs:
a setting of 25 episodes has the first 25 of one of 100), and seeds the fit. The dataset stays in the trial's
``model/`` folder (not for git) with the policy (``model.pt``); ``results.json`` records ``n_timesteps`` 0
(no environment step of learning), ``demo_episodes``, ``demo_steps``, ``demo_seeds`` (DART's and a ``settle``
trial's also ``demo_success``, the share of its demonstrations that succeeded), the settings used
(``bc_settings``), and ``train_wall_s`` the collection and the fit together. A DAgger trial's settings add
:data:`fm2gym.baselines.dagger.DAGGER_DEFAULTS` (``rounds``, ``episodes``, ``beta``); its round ``i`` runs from
the seeds ``DAGGER_SEED + s * DEMO_SEED_STRIDE + (i - 1) * episodes`` on, its ``n_timesteps`` are the rounds'
environment steps (the demonstrations' not counted), and its results keep each round's record (``rounds``).
"""

from __future__ import annotations

import math
import numbers
import shutil
import time
from pathlib import Path

__all__ = ["BC_DEFAULTS", "DEMO_SEED", "DEMO_SEED_STRIDE", "IMITATION", "MAX_DEMOS", "check_bc", "run_bc_trial"]

BC_DEFAULTS = {"demos": 100, "epochs": 50, "batch_size": 256, "lr": 1e-3, "noise": 0.0, "settle": None}
#: The first demonstration seed, and the seeds between two training seeds' demonstrations.
DEMO_SEED, DEMO_SEED_STRIDE = 400_000, 10_000
MAX_DEMOS = DEMO_SEED_STRIDE
#: The sweep's algorithms that learn from the expert's labels alone, without SB3.
IMITATION = ("bc", "dagger")


def _defaults(t: dict) -> dict:
    from fm2gym.baselines.dagger import DAGGER_DEFAULTS

    return {**BC_DEFAULTS, **(DAGGER_DEFAULTS if t["algo"] == "dagger" else {})}


def _settings(t: dict) -> dict:
    return {**_defaults(t), **(t.get("hyperparams") or {})}


def check_bc(t: dict, where: str) -> None:
    """A ValueError (prefixed by ``where``) for a BC trial's setting that is unknown or out of its range."""
    unknown = sorted(set(t.get("hyperparams") or {}) - set(_defaults(t)))
    if unknown:
        raise ValueError(
            f"{where}: {unknown[0]!r} is not a {t['algo']} setting; the settings are {sorted(_defaults(t))}"
        )
    s = _settings(t)
    for name, most in (("demos", MAX_DEMOS), ("epochs", 10_000), ("batch_size", 1 << 20)):
        v = s[name]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= most:
            raise ValueError(f"{where}: {name} must be a whole number in [1, {most}], got {v!r}")
    lr = s["lr"]
    if not (isinstance(lr, numbers.Real) and not isinstance(lr, bool) and math.isfinite(lr) and lr > 0):
        raise ValueError(f"{where}: lr must be a positive, finite learning rate, got {lr!r}")
    from fm2gym.baselines.dart import check_demonstrations, is_dart

    check_demonstrations(s["noise"], s["settle"], where)
    if t["algo"] == "dagger" and is_dart(s["noise"], s["settle"]):
        raise ValueError(f"{where}: noise and settle are behaviour cloning's (algo: bc), not DAgger's")
    if t["algo"] == "dagger":
        from fm2gym.baselines.dagger import check_dagger

        check_dagger(s, where)
        if s["rounds"] * s["episodes"] > DEMO_SEED_STRIDE:  # a seed's episodes stay apart from the next seed's
            raise ValueError(
                f"{where}: rounds * episodes must be at most {DEMO_SEED_STRIDE}, got {s['rounds']} * {s['episodes']}"
            )


def bc_env_kwargs(t: dict) -> dict:
    """The env options a BC trial (``t``, or its ``results.json``) collects and is evaluated with."""
    env_kwargs = {"object": t["object"], "features": t["features"]}
    if t.get("reward_type"):
        env_kwargs["reward_type"] = t["reward_type"]
    return env_kwargs


def run_bc_trial(t: dict, folder: Path, held_out_seed: int) -> dict:
    """Collect, fit (and for DAgger run its rounds) and evaluate one trial into ``folder``; returns its results
    (not yet written)."""
    from fm2gym.baselines import bc, evaluate
    from fm2gym.baselines.dart import is_dart, noisy_demonstrations

    from fm2gym.demos import collect

    s = _settings(t)
    model_dir = folder / "model"
    shutil.rmtree(model_dir, ignore_errors=True)  # an interrupted earlier try's
    model_dir.mkdir(parents=True)
    env_kwargs = bc_env_kwargs(t)
    dataset_id = "fm2gym/sweep/expert-v0"
    start = time.perf_counter()
    first = DEMO_SEED + t["seed"] * DEMO_SEED_STRIDE
    if is_dart(s["noise"], s["settle"]):  # DART's demonstrations, or the expert's with a wait of its own
        inputs, labels, wins = noisy_demonstrations(t["env"], env_kwargs, s["demos"], first, s["noise"], s["settle"])
        demo_steps, demo_success = len(inputs), wins / s["demos"]
        policy, losses = bc.fit_bc(
            inputs, labels, s["epochs"], s["batch_size"], s["lr"], t["seed"], env_id=t["env"], env_kwargs=env_kwargs
        )
    else:
        collect(
            t["env"], s["demos"], model_dir / "datasets", dataset_id, seed=first, env_kwargs=env_kwargs, progress=False
        )
        dataset = bc.load_dataset(dataset_id, model_dir / "datasets")
        policy, losses = bc.train_bc(dataset, s["epochs"], batch_size=s["batch_size"], lr=s["lr"], seed=t["seed"])
        demo_steps, demo_success = int(dataset.total_steps), None
    rounds = []
    if t["algo"] == "dagger":
        from fm2gym.baselines import dagger

        inputs, actions = bc.dataset_arrays(dataset)
        fit = dagger.bc_fit(s["epochs"], s["batch_size"], s["lr"], t["seed"], t["env"], env_kwargs)
        first_round = dagger.DAGGER_SEED + t["seed"] * DEMO_SEED_STRIDE
        policy, rounds = dagger.dagger(
            t["env"],
            env_kwargs,
            inputs,
            actions,
            fit,
            policy,
            s["rounds"],
            s["episodes"],
            s["beta"],
            first_round,
            t["seed"],
        )
        losses = [rounds[-1]["final_loss"]]
    policy.save(model_dir / "model.pt")
    train_wall = time.perf_counter() - start
    start = time.perf_counter()
    rows = evaluate.run_agent(t["env"], str(model_dir / "model.pt"), t["eval_episodes"], held_out_seed, env_kwargs)
    summary = evaluate.summarize(rows)
    return {
        "settings": s,
        "env_kwargs": env_kwargs,
        "n_timesteps": sum(r["steps"] for r in rounds),
        "demo_episodes": s["demos"],
        "demo_steps": demo_steps,
        **({"demo_success": demo_success} if demo_success is not None else {}),
        "demo_seeds": [first, first + s["demos"] - 1],
        "final_loss": float(losses[-1]),
        **({"rounds": rounds} if t["algo"] == "dagger" else {}),
        "rows": rows,
        "summary": summary,
        "train_wall_s": train_wall,
        "eval_wall_s": time.perf_counter() - start,
    }
