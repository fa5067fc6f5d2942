"""Why behaviour cloning misses the whole task, measured on the floors' tuning seeds (never the held-out ones).

python scripts/diagnose_imitation.py [--env fm2gym/ApproachGrasp-v3] [--demos 100] [--noise 0.1] [--settle 0]
    [--seed 0] [--episodes 30]

Fits a BC policy as a sweep's ``bc`` trial does (``fm2gym.baselines.sweep_bc``: the training seed's demonstration
seeds, 50 epochs) on the FM2 expert's episodes, DART-style where ``--noise`` is above 0
(``fm2gym.baselines.dart``), with the expert's wait between grasp and lift set by ``--settle`` (its own, 15 steps,
when left out), and runs it on the tuning seeds 300000.. . Prints one JSON line: success, the share of episodes
that made a precision grasp at some step (``grasped_once``), and per episode the object's highest rise (cm), the
diagnosis of the lift: a clone that grasps but does not lift has learned the wait, not the lift.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import gymnasium as gym
from fm2gym.baselines.bc import fit_bc
from fm2gym.baselines.dart import noisy_demonstrations
from fm2gym.baselines.floors import TUNING_SEED
from fm2gym.baselines.sweep_bc import DEMO_SEED, DEMO_SEED_STRIDE

import fm2gym  # noqa: F401 - registers the ids


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="fm2gym/ApproachGrasp-v3")
    p.add_argument("--demos", type=int, default=100)
    p.add_argument("--noise", type=float, default=0.0, help="DART's noise (action units); 0 for none")
    p.add_argument("--settle", type=int, default=None, help="the expert's wait before the lift (steps)")
    p.add_argument("--seed", type=int, default=0, help="the training seed: its demonstrations and its fit")
    p.add_argument("--episodes", type=int, default=30, help="tuning episodes to evaluate on")
    args = p.parse_args(argv)
    if args.demos < 1 or args.episodes < 1 or not 0 <= args.noise <= 1:
        p.error(
            f"--demos and --episodes must be at least 1 and --noise in [0, 1], got {args.demos}, "
            f"{args.episodes}, {args.noise}"
        )
    start = time.perf_counter()
    kwargs = {"object": "random", "features": "fm2"}
    first = DEMO_SEED + args.seed * DEMO_SEED_STRIDE
    inputs, labels, wins = noisy_demonstrations(args.env, kwargs, args.demos, first, args.noise, args.settle)
    policy, losses = fit_bc(inputs, labels, 50, seed=args.seed, env_id=args.env, env_kwargs=kwargs)
    env = gym.make(args.env, **kwargs)
    rises, successes, grasped = [], 0, 0
    for seed in range(TUNING_SEED, TUNING_SEED + args.episodes):
        obs, info = env.reset(seed=seed)
        done, top = False, 0.0
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
            top = max(top, info["lift_height"])
            done = terminated or truncated
        successes += bool(info["is_success"])
        grasped += bool(info.get("grasped_once", False))
        rises.append(round(100 * top, 1))
    env.close()
    print(
        json.dumps(
            {
                "env": args.env,
                "demos": args.demos,
                "noise": args.noise,
                "settle": args.settle,
                "seed": args.seed,
                "demo_steps": len(inputs),
                "demo_success": wins / args.demos,
                "final_loss": losses[-1],
                "tuning_seeds": [TUNING_SEED, TUNING_SEED + args.episodes - 1],
                "success": successes / args.episodes,
                "grasped_once": grasped / args.episodes,
                "highest_rise_cm": rises,
                "wall_s": round(time.perf_counter() - start),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
