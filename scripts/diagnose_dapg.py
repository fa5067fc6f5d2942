"""Whether PPO keeps what DAPG's behaviour cloning gave it, measured on the floors' tuning seeds (never the held-out
ones): the agent's success right after the cloning and again after PPO's steps.

python scripts/diagnose_dapg.py --hyperparams '{"learning_rate": 3e-5}' [--env fm2gym/ApproachGrasp-v3]
    [--reward-type dense] [--demos 200] [--noise 0.1] [--settle 0 | --settle -1] [--seed 0] [--steps 61440]
    [--episodes 20] [--cache demos.pkl]

Builds the run as ``fm2gym.baselines.train`` does with the ``dapg`` hyperparameter (the training seed's
demonstration seeds; DART's, with ``--noise`` and ``--settle``: ``--noise 0 --settle -1`` for the expert's own
episodes) plus ``--hyperparams`` (PPO's own, as a sweep setting's), evaluates its policy's mean action on the
tuning seeds 300000.. after the cloning and after ``--steps`` environment steps of PPO with the decaying BC term,
and prints one JSON line of both successes. ``--cache`` keeps the demonstrations in a pickle between runs of the
same demonstration options (a DART-200 collection is 5-10 min here); the run's folder is a temporary one.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fm2gym.baselines import dart, evaluate, train
from fm2gym.baselines.floors import TUNING_SEED


def cached(path: Path | None, key: dict):
    """``dart.noisy_episodes`` behind a pickle at ``path`` for the demonstration options ``key``."""
    collect = dart.noisy_episodes
    if path is None:
        return collect

    def episodes(*args, **kwargs):
        if path.exists():
            stored = pickle.loads(path.read_bytes())
            if stored["key"] == key:
                return stored["episodes"]
        out = collect(*args, **kwargs)
        path.write_bytes(pickle.dumps({"key": key, "episodes": out}))
        return out

    return episodes


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="fm2gym/ApproachGrasp-v3")
    p.add_argument("--reward-type", default="dense")
    p.add_argument("--hyperparams", default="{}", help="PPO's settings over ppo.yml's, as JSON")
    p.add_argument("--demos", type=int, default=200)
    p.add_argument("--noise", type=float, default=0.1, help="DART's noise (action units); 0 for none")
    p.add_argument("--settle", type=int, default=0, help="the expert's wait before the lift (steps; -1: its own)")
    p.add_argument("--seed", type=int, default=0, help="the training seed: its demonstrations, the run's seed")
    p.add_argument("--steps", type=int, default=61440, help="PPO's environment steps after the cloning")
    p.add_argument("--episodes", type=int, default=20, help="tuning episodes per evaluation")
    p.add_argument("--cache", type=Path, default=None, help="a pickle of the demonstrations, reused if it matches")
    args = p.parse_args(argv)
    if args.episodes < 1 or args.steps < 1:
        p.error(f"--episodes and --steps must be at least 1, got {args.episodes} and {args.steps}")
    extra = json.loads(args.hyperparams)
    if not isinstance(extra, dict) or "dapg" in extra:
        p.error(f"--hyperparams must be a JSON mapping of PPO's settings (the dapg ones are options), got {extra!r}")
    dapg = {"demos": args.demos, "noise": args.noise, "settle": None if args.settle == -1 else args.settle}
    key = {"env": args.env, "seed": args.seed, **dapg}
    dart.noisy_episodes = cached(args.cache, key)  # make_dapg reads it from the module
    start = time.perf_counter()
    measured = {}

    def success(run_dir: Path, env_kwargs: dict) -> float:
        rows = evaluate.run_agent(args.env, str(run_dir / "model.zip"), args.episodes, TUNING_SEED, env_kwargs)
        return float(np.mean([r["success"] for r in rows]))

    def after_cloning(model, env, settings: train.Settings, run: dict) -> None:
        train.save(settings.run_dir, model, env, dict(run, status="done"), 0.0)
        measured["env_kwargs"] = dict(settings.env_kwargs)
        measured["after_bc"] = success(settings.run_dir, measured["env_kwargs"])

    with tempfile.TemporaryDirectory() as log_dir:
        argv = ["--algo", "ppo", "--env", args.env, "--reward-type", args.reward_type, "--seed", str(args.seed)]
        argv += ["--n-timesteps", str(args.steps), "--log-dir", log_dir, "--name", "run", "--no-progress-bar"]
        argv += ["--eval-freq", "0", "--hyperparams", json.dumps({"dapg": dapg, **extra})]
        run_dir = train.main(argv, before_learning=after_cloning)
        run = json.loads((run_dir / "run.json").read_text())
        if run["status"] != "done":
            print(f"PPO's run ended {run['status']!r}: no success after it to report", file=sys.stderr)
            return 1
        after_rl = success(run_dir, measured["env_kwargs"])
    out = {
        "env": args.env,
        "hyperparams": extra,
        "dapg": dapg,
        "seed": args.seed,
        "demo_steps": run["demo_steps"],
        "demo_success": run.get("demo_success"),
        "tuning_seeds": [TUNING_SEED, TUNING_SEED + args.episodes - 1],
        "success_after_bc": measured["after_bc"],
        "steps": int(run["num_timesteps"]),
        "success_after_rl": after_rl,
        "wall_s": round(time.perf_counter() - start),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
