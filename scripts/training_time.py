"""Where a sweep trial's training time went: steps/s against episode length, window by window.

    python scripts/training_time.py docs/results/sweeps/grasp-settings/ppo_GraspDense-v1_fm2_dense_random_s1_net64

Reads the trial's SB3 Monitor files (``model/monitor/*.csv``, one per training env; they stay on the machine
that trained, out of git) and prints, per window of training wall-clock (``--window`` seconds), the
environment steps per second of all envs together, the mean length of the episodes that ended in it and
their success share. As an agent learns, its episodes end early and each reset (the plan and its FM2 maps,
BENCHMARKS.md's environment speed) weighs more of a run's time.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from stable_baselines3.common.monitor import load_results


def windows(trial: Path, window: float) -> list[dict]:
    """Per window of ``window`` seconds: its start (min), steps/s, episodes, mean length, success share."""
    folder = trial / "model" / "monitor"
    if not any(folder.glob("*monitor.csv")):  # load_results would raise its own, less telling error
        raise SystemExit(f"{trial}: no model/monitor/*.csv (the Monitor files stay where the trial trained)")
    df = load_results(str(folder))  # every env's episodes, t (s) counted from the first env's start
    success = df["is_success"].astype(bool) if "is_success" in df else np.zeros(len(df), bool)
    episodes = list(zip(df["t"].astype(float), df["l"].astype(int), success, strict=True))
    end = max(t for t, _, _ in episodes)
    rows = []
    start = 0.0
    while start < end:
        ended = [e for e in episodes if start <= e[0] < start + window]
        steps = sum(length for _, length, _ in ended)
        span = min(window, end - start)
        rows.append(
            {
                "minute": start / 60,
                "steps_per_s": steps / span,
                "episodes": len(ended),
                "mean_length": steps / len(ended) if ended else float("nan"),
                "success": sum(s for _, _, s in ended) / len(ended) if ended else float("nan"),
            }
        )
        start += window
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trial", type=Path, nargs="+", help="a sweep trial's folder (with its model/monitor/)")
    parser.add_argument("--window", type=float, default=600.0, help="window of training wall-clock (s)")
    args = parser.parse_args()
    if not args.window > 0:
        parser.error(f"--window must be a positive number of seconds, got {args.window}")
    for trial in args.trial:
        print(f"{trial.name}\n| minutes | steps / s | episodes | mean length | success |\n|---:|---:|---:|---:|---:|")
        for r in windows(trial, args.window):
            print(
                f"| {r['minute']:.0f} | {r['steps_per_s']:.0f} | {r['episodes']} | {r['mean_length']:.1f} | "
                f"{r['success']:.2f} |"
            )


if __name__ == "__main__":
    main()
