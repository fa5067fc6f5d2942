"""Environment speed, single process, random actions: steps per second per id, and reset time (which
includes the FM2 plan and maps), written into BENCHMARKS.md. panda-gym's PandaPickAndPlace-v3 is measured in
the same run when panda-gym is installed, so the ratio holds on a noisy machine.

Targets: at least 1500 steps/s on Grasp-v0 and 1000 on ApproachGrasp-v0 with FM2 features; median reset
under 30 ms.

    python scripts/bench_env.py [--steps 2000] [--resets 20] [--out BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym
from fm2gym.envs import ENV_IDS

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_env:begin -->", "<!-- bench_env:end -->"


def measure(env_id: str, steps: int, resets: int, **kwargs) -> tuple[float, float]:
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(0)
    times = []
    for seed in range(resets):
        t0 = time.perf_counter()
        env.reset(seed=seed)
        times.append(time.perf_counter() - t0)
    env.reset(seed=0)
    stepping = 0.0
    for _ in range(steps):
        action = env.action_space.sample()
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(action)
        stepping += time.perf_counter() - t0
        if term or trunc:
            env.reset()  # timed apart: the reset column
    rate = steps / stepping
    env.close()
    return rate, statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--resets", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    rows = []
    for env_id in ENV_IDS:
        for features in ("fm2", "none"):
            rate, reset = measure(env_id, args.steps, args.resets, features=features)
            rows.append(f"| {env_id} | {features} | {rate:,.0f} | {reset * 1000:.0f} |")
            print(rows[-1], flush=True)
    try:
        import panda_gym  # noqa: F401

        rate, reset = measure("PandaPickAndPlace-v3", args.steps, args.resets)
        rows.append(f"| PandaPickAndPlace-v3 (panda-gym, same run) | - | {rate:,.0f} | {reset * 1000:.0f} |")
    except ImportError:
        rows.append("| PandaPickAndPlace-v3 | - | not installed | - |")
    lines = [
        BEGIN,
        "## Environment speed (`scripts/bench_env.py`)",
        "",
        f"Single process, random actions: {args.steps} steps (step() alone; resets apart), and the median of "
        f"{args.resets} resets; {machine()}. Targets: Grasp-v0 >= 1500 steps/s, ApproachGrasp-v0 >= 1000 (FM2 "
        "features), median reset < 30 ms.",
        "",
        "| id | features | steps / s | median reset (ms) |",
        "|---|---|---:|---:|",
        *rows,
        "",
        END,
    ]
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
