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
    results = []
    for env_id in ENV_IDS:
        for features in ("fm2", "none"):
            rate, reset = measure(env_id, args.steps, args.resets, features=features)
            results.append((env_id, features, rate, reset))
            print(f"{env_id} {features}: {rate:,.0f} steps/s, reset {reset * 1000:.0f} ms", flush=True)
    try:
        import panda_gym  # noqa: F401

        panda = measure("PandaPickAndPlace-v3", args.steps, args.resets)[0]
    except ImportError:
        panda = None
    rows = [
        f"| {env_id} | {features} | {rate:,.0f} | {f'{rate / panda:.2f}' if panda else '-'} | {reset * 1000:.0f} |"
        for env_id, features, rate, reset in results
    ]
    if panda:
        rows.append(f"| PandaPickAndPlace-v3 (panda-gym 3, same run) | - | {panda:,.0f} | 1.00 | - |")
    else:
        rows.append("| PandaPickAndPlace-v3 | - | not installed (`pip install -e '.[bench]'`) | - | - |")
    lines = [
        BEGIN,
        "## Environment speed (`scripts/bench_env.py`)",
        "",
        f"Single process, random actions: {args.steps} steps (step() alone; resets apart), and the median of "
        f"{args.resets} resets; {machine()}. Targets: Grasp-v0 >= 1500 steps/s, ApproachGrasp-v0 >= 1000 (FM2 "
        "features), median reset < 30 ms; the issue puts PandaPickAndPlace-v3 at about 800 steps/s, so in ratios "
        "to it, measured in the same run: 1.9 and 1.25.",
        "",
        "| id | features | steps / s | ratio to PandaPickAndPlace-v3 | median reset (ms) |",
        "|---|---|---:|---:|---:|",
        *rows,
        "",
        END,
    ]
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
