"""The FM2 expert's success from states another policy led to: what DAgger's labels are worth.

python scripts/bench_expert_recovery.py [--env fm2gym/ApproachGrasp-v3] [--episodes 30] [--first-seed 300000]
    [--out BENCHMARKS.md]

DAgger (``fm2gym.baselines.dagger``) labels the learner's states with the expert's actions, so the expert must
succeed from states its own plan does not pass through. The expert here reads the environment's targets at
every step (``FM2Expert(follow_targets=True)``, as DAgger asks it) and other actions are mixed into its own:

- ``random K``: K uniformly random actions first (the hand wanders off before the expert takes over);
- ``noise s``: every action the expert's plus Gaussian noise of standard deviation s, clipped to [-1, 1];
- ``mix p``: each step, with probability p, a random action in place of the expert's (DAgger's roll-in with a
  learner that is no better than chance);
- ``slow s``: every action the expert's times s (the hand lags the plan's clock, as a slow learner's would);
- ``none``: the expert alone, to compare with its own record of the targets (``follow_targets=False``).

The seeds are the floors' tuning seeds (300000..), none of the sweeps' held-out ones; the perturbations draw from
a generator seeded with the episode's seed, so a rerun gives the same table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

#: (name, kind, amount): the perturbations of the table, in its order.
PERTURBATIONS = (
    ("none, own targets", "own", 0.0),
    ("none", "none", 0.0),
    ("random 10", "random", 10),
    ("random 30", "random", 30),
    ("noise 0.1", "noise", 0.1),
    ("noise 0.3", "noise", 0.3),
    ("mix 0.1", "mix", 0.1),
    ("mix 0.3", "mix", 0.3),
    ("slow 0.5", "slow", 0.5),
)


def episode(env: gym.Env, expert: FM2Expert, seed: int, kind: str, amount: float) -> tuple[bool, int]:
    """One episode from ``seed`` under one perturbation; returns (success, steps)."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    space = env.action_space
    steps, done = 0, False
    while not done:
        action, _ = expert.predict(obs)  # asked every step, so that its closed-loop state follows the episode
        if kind == "random" and steps < amount or kind == "mix" and rng.random() < amount:
            action = rng.uniform(space.low, space.high).astype(np.float32)
        elif kind == "noise":
            action = np.clip(action + rng.normal(0.0, amount, action.shape), -1, 1).astype(np.float32)
        elif kind == "slow":
            action = (action * amount).astype(np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        done = terminated or truncated
    return bool(info["is_success"]), steps


def table(env_id: str, episodes: int, first: int) -> list[str]:
    rows = []
    for name, kind, amount in PERTURBATIONS:
        env = gym.make(env_id)
        expert = FM2Expert(env, follow_targets=kind != "own")
        t0, wins, lengths = time.perf_counter(), 0, []
        for seed in range(first, first + episodes):
            ok, steps = episode(env, expert, seed, kind, amount)
            wins += ok
            lengths.append(steps)
        env.close()
        row = f"| {name} | {wins}/{episodes} | {np.mean(lengths):.0f} | {(time.perf_counter() - t0) / episodes:.2f} |"
        print(row, flush=True)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="fm2gym/ApproachGrasp-v3")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--first-seed", type=int, default=300_000)
    parser.add_argument("--out", default=None, help="write the table into this markdown file (BENCHMARKS.md)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    rows = table(args.env, args.episodes, args.first_seed)
    if args.out:
        begin = f"<!-- bench_expert_recovery {args.env}:begin -->"
        end = f"<!-- bench_expert_recovery {args.env}:end -->"
        body = [
            begin,
            f"## The expert from states other actions led to, {args.env} (`scripts/bench_expert_recovery.py`)",
            "",
            f"`python scripts/bench_expert_recovery.py --env {args.env} --episodes {args.episodes}` on {machine()}:",
            f"the expert on seeds {args.first_seed}-{args.first_seed + args.episodes - 1} with other actions mixed",
            "into its own (see the script's docstring); it reads the env's targets at every step except in the first",
            "row.",
            "",
            "| perturbation | success | mean steps | s / episode |",
            "|---|---:|---:|---:|",
            *rows,
            "",
            end,
        ]
        write(Path(args.out), "\n".join(body), begin, end)
    return 0


if __name__ == "__main__":
    sys.exit(main())
