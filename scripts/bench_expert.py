"""The FM2 expert's success in physics: N seeded episodes per task and object, written into BENCHMARKS.md.

python scripts/bench_expert.py [--hand five_finger] [--layout bin] [--paper-route] [--episodes 100]
    [--first-seeds 0 10000] [--jobs 2] [--out BENCHMARKS.md]

Each block of seeds runs ``--episodes`` consecutive seeds from one of ``--first-seeds``: 0-99 are the seeds the
physics settings were measured on, 10000-10099 seeds that no setting was tuned on.

``--jobs`` runs that many (task, object) pairs at once, one process each; every pair's episodes are the same
whatever the number of jobs (the wall time per episode is then measured on a busier machine). ``--hand``
picks the hand (the ``fm2gym/FiveFinger...`` ids for ``five_finger``) and ``--layout`` the scenes' layout
(:data:`fm2gym.layouts.LAYOUTS`), and ``--paper-route`` plans with the env option ``planner="paper_route"``
(the route's turns bounded, the stop read on the grey level, the laws' map from the scene's solids); each hand,
layout and planner has its own section.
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
from fm2gym.hand import HANDS
from fm2gym.layouts import EPISODE_SCALE, LAYOUTS

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

TASK_NAMES = ("Approach", "Grasp", "ApproachGrasp")
HAND_PREFIX = {"three_finger": "", "five_finger": "FiveFinger"}  # per name of fm2gym.hand.HANDS: its ids' prefix
OBJECTS = ("box", "cylinder", "sphere")


def run(env_id: str, obj: str, first: int, episodes: int, layout: str = "table", planner: str | None = None) -> dict:
    """The expert's success, failed seeds, mean length, wall time per episode (s) and replans over seeds
    first..first+episodes-1, in ``layout``'s scenes, planned with the env's ``planner`` option."""
    steps = round(gym.spec(env_id).max_episode_steps * EPISODE_SCALE[layout])  # the layout's longer episodes
    env = gym.make(env_id, object=obj, layout=layout, planner=planner, max_episode_steps=steps)
    expert = FM2Expert(env)
    wins, failed, lengths, t0 = 0, [], [], time.perf_counter()
    for seed in range(first, first + episodes):
        info, steps, _, _ = run_episode(env, expert, seed)
        wins += bool(info["is_success"])
        if not info["is_success"]:
            failed.append(seed)
        lengths.append(steps)
    env.close()
    return {
        "success": wins,
        "failed": failed,
        "episodes": episodes,
        "length": float(np.mean(lengths)),
        "seconds": (time.perf_counter() - t0) / episodes,
        "replans": expert.replans,
    }


def _run(args: tuple) -> dict:
    return run(*args)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hand", choices=tuple(HANDS), default="three_finger")
    parser.add_argument("--layout", choices=LAYOUTS, default="table", help="the scenes' layout")
    parser.add_argument(
        "--paper-route", action="store_true", help="plan the palm's route as the paper draws it (planner='paper_route')"
    )
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--first-seeds", type=int, nargs="+", default=[0, 10000])
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    prefix = HAND_PREFIX[args.hand]
    tasks = [f"fm2gym/{prefix}{name}-v1" for name in TASK_NAMES]
    tag = "bench_expert" + ("" if args.hand == "three_finger" else f"_{args.hand}")
    tag += ("" if args.layout == "table" else f"_{args.layout}") + ("_paper_route" if args.paper_route else "")
    command = f"--hand {args.hand}" + ("" if args.layout == "table" else f" --layout {args.layout}")
    command += " --paper-route" if args.paper_route else ""
    begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
    lines = [
        begin,
        f"## FM2 expert in physics, {args.hand.replace('_', '-')} hand"
        + ("" if args.layout == "table" else f", {args.layout} layout")
        + (", the paper's route" if args.paper_route else "")
        + f" (`scripts/bench_expert.py {command}`)",
        "",
        f"{args.episodes} seeds per task, object and block of seeds; {machine()}; {args.jobs} job(s) at once. "
        "Target: 95% each."
        + (
            ""
            if EPISODE_SCALE[args.layout] == 1
            else f" Episodes {EPISODE_SCALE[args.layout]}x the ids' step limits (`fm2gym.layouts.EPISODE_SCALE`)."
        ),
        "",
        "| task | object | seeds | success | failed seeds | mean length (steps) | wall time / episode (s) | replans |",
        "|---|---|---|---:|---|---:|---:|---:|",
    ]
    runs = [(env_id, obj, first) for env_id in tasks for obj in OBJECTS for first in args.first_seeds]
    planner = "paper_route" if args.paper_route else None
    pairs = [(*run_, args.episodes, args.layout, planner) for run_ in runs]
    with multiprocessing.Pool(args.jobs) as pool:
        for (env_id, obj, first, n, *_), r in zip(pairs, pool.imap(_run, pairs), strict=True):
            pct = 100 * r["success"] / r["episodes"]
            failed = " ".join(map(str, r["failed"][:10])) + (" ..." if len(r["failed"]) > 10 else "")
            lines.append(
                f"| {env_id} | {obj} | {first}-{first + n - 1} | {r['success']}/{r['episodes']} ({pct:.0f}%) | "
                f"{failed or '-'} | {r['length']:.0f} | {r['seconds']:.2f} | {r['replans']} |"
            )
            print(lines[-1], flush=True)
    lines += ["", end]
    write(args.out, "\n".join(lines), begin, end)


if __name__ == "__main__":
    main()
