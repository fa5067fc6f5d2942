"""Soak: the process's memory over many random steps and resets, every task and every object kind.

python scripts/bench_soak.py [--steps 100000] [--warmup 30000] [--every 1000] [--out BENCHMARKS.md]

Per task, ``--steps`` random steps (uniform actions from a seeded space) in three envs, one per object kind,
taking turns episode by episode, resets included (each episode runs to its time limit or its end). The
resident set size (RSS, from /proc/self/statm) is sampled every ``--every`` steps. Growth is the largest RSS
after ``--warmup`` steps minus the RSS at ``--warmup``: the target is under 5 MiB per task. The three tasks
run one after the other in one process, so a later task's figure includes what an earlier one left.
Writes its table into BENCHMARKS.md and every sample into ``runs/bench/soak.json``.

Why the warm-up is long: the process's heap settles over the first few hundred resets, then stays. Measured
on Approach-v0 (box, one step per episode): after 30 resets, RSS rose 2.3 MiB over the next 180; after 300,
0.04 MiB. glibc's malloc raises its mmap threshold as large arrays are freed, so the FM2 maps of later resets
come from the heap; with the threshold fixed (``MALLOC_MMAP_THRESHOLD_=65536``) the same 180 resets after 30
rose 0.9 MiB. What leaked for good was PyBullet's: a cylinder's hull given as vertices (27 KiB a reset, never
freed), now loaded from a file (``fm2gym/urdf.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import gymnasium as gym

import fm2gym  # noqa: F401 - registers the ids

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_soak:begin -->", "<!-- bench_soak:end -->"
TASKS = ("fm2gym/Approach-v1", "fm2gym/Grasp-v1", "fm2gym/ApproachGrasp-v1")
OBJECTS = ("box", "cylinder", "sphere")
TARGET_MIB = 5.0


def rss_mib() -> float:
    """This process's resident set size (MiB)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(env_id: str, steps: int, every: int, seed: int = 0) -> dict:
    """``steps`` random steps over the three object kinds in turn; RSS samples, resets, steps/s."""
    envs = [gym.make(env_id, object=obj) for obj in OBJECTS]
    for i, env in enumerate(envs):
        env.action_space.seed(seed + i)
    samples, resets, t0 = [(0, rss_mib())], 0, time.perf_counter()
    episode, done, env = 0, True, envs[0]
    for step in range(1, steps + 1):
        if done:
            env = envs[episode % len(envs)]
            env.reset(seed=seed * 1_000_000 + episode)
            episode, resets = episode + 1, resets + 1
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
        if step % every == 0:
            samples.append((step, rss_mib()))
    wall = time.perf_counter() - t0
    for env in envs:
        env.close()
    return {"env_id": env_id, "steps": steps, "resets": resets, "wall_s": wall, "samples": samples}


def growth(samples: list[tuple[int, float]], warmup: int) -> tuple[float, float]:
    """The RSS at the first sample at or after ``warmup`` steps, and the largest rise above it after (MiB)."""
    after = [rss for step, rss in samples if step >= warmup]
    return after[0], max(after) - after[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="random steps per task")
    parser.add_argument("--warmup", type=int, default=30_000, help="steps per task before growth is counted")
    parser.add_argument("--every", type=int, default=1000, help="steps between RSS samples")
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    parser.add_argument("--samples", type=Path, default=Path("runs/bench/soak.json"))
    args = parser.parse_args()
    if not 0 < args.warmup < args.steps:
        parser.error(f"--warmup must lie between 0 and --steps ({args.steps}), got {args.warmup}")
    lines = [
        BEGIN,
        "## Memory over a soak (`scripts/bench_soak.py`)",
        "",
        f"{args.steps:,} random steps per task, the three object kinds taking turns episode by episode, resets "
        f"included, all in one process; RSS sampled every {args.every:,} steps; growth: the largest RSS after "
        f"{args.warmup:,} steps minus the RSS then (the heap settles over the first few hundred resets: "
        f"see the script's docstring). {machine()}. Target: under {TARGET_MIB:g} MiB per task.",
        "",
        "| task | resets | RSS at warm-up (MiB) | growth after (MiB) | final RSS (MiB) | steps/s, resets included |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    results = []
    for env_id in TASKS:
        r = soak(env_id, args.steps, args.every)
        base, grew = growth(r["samples"], args.warmup)
        r.update(rss_at_warmup=base, growth_mib=grew)
        results.append(r)
        lines.append(
            f"| {env_id} | {r['resets']:,} | {base:.1f} | {grew:.2f} | {r['samples'][-1][1]:.1f} | "
            f"{r['steps'] / r['wall_s']:.0f} |"
        )
        print(lines[-1], flush=True)
    lines += ["", END]
    write(args.out, "\n".join(lines), BEGIN, END)
    args.samples.parent.mkdir(parents=True, exist_ok=True)
    args.samples.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
