"""The FM2 expert's success in physics: N seeded episodes per task and object, written into BENCHMARKS.md.

python scripts/bench_expert.py [--episodes 100] [--jobs 2] [--out BENCHMARKS.md]

``--jobs`` runs that many (task, object) pairs at once, one process each; every pair's episodes are the same
whatever the number of jobs (the wall time per episode is then measured on a busier machine).
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert, run_episode

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_expert:begin -->", "<!-- bench_expert:end -->"
TASKS = ("fm2gym/Approach-v0", "fm2gym/Grasp-v0", "fm2gym/ApproachGrasp-v0")
OBJECTS = ("box", "cylinder", "sphere")


def run(env_id: str, obj: str, episodes: int) -> dict:
    """The expert's success, mean length, wall time per episode (s) and replans over seeds 0..episodes-1."""
    env = gym.make(env_id, object=obj)
    expert = FM2Expert(env)
    wins, lengths, t0 = 0, [], time.perf_counter()
    for seed in range(episodes):
        info, steps, _, _ = run_episode(env, expert, seed)
        wins += bool(info["is_success"])
        lengths.append(steps)
    env.close()
    return {
        "success": wins,
        "episodes": episodes,
        "length": float(np.mean(lengths)),
        "seconds": (time.perf_counter() - t0) / episodes,
        "replans": expert.replans,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    lines = [
        BEGIN,
        "## FM2 expert in physics (`scripts/bench_expert.py`)",
        "",
        f"Seeds 0-{args.episodes - 1} per task and object; {machine()}; {args.jobs} job(s) at once. Target: 95% each.",
        "",
        "| task | object | success | mean length (steps) | wall time per episode (s) | replans |",
        "|---|---|---:|---:|---:|---:|",
    ]
    pairs = [(env_id, obj, args.episodes) for env_id in TASKS for obj in OBJECTS]
    with multiprocessing.Pool(args.jobs) as pool:
        for (env_id, obj, _), r in zip(pairs, pool.starmap(run, pairs), strict=True):
            pct = 100 * r["success"] / r["episodes"]
            lines.append(
                f"| {env_id} | {obj} | {r['success']}/{r['episodes']} ({pct:.0f}%) | {r['length']:.0f} | "
                f"{r['seconds']:.2f} | {r['replans']} |"
            )
            print(lines[-1], flush=True)
    lines += ["", END]
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
