"""What a reset's planning costs at cheaper settings of the planner: the first stage of the FM2 plan
(``plan_pregrasp``) and the fingertips' grasp waves, stage by stage, on the same seeded scenes at the default
:class:`fm2gym.planner.PlannerConfig` and at coarser approach grids, with the scenes each setting cannot plan,
written into BENCHMARKS.md.

    python scripts/bench_reset.py [--scenes 60] [--rounds 2] [--out BENCHMARKS.md]

The settings run scene by scene in turn (every setting on a scene before the next scene), ``--rounds``
times, so that a noisy host slows them alike; the medians are over every plannable scene of every round. A
coarser grid changes the plans (and the expert's and the features' values): it would be a new version of
every id, so this measures what such a version could gain before it is made.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from fm2gym import fm2
from fm2gym.hand import resolve_hand
from fm2gym.planner import GraspPlanningError, PlannerConfig, plan_pregrasp
from fm2gym.planning.grasp_phase import grasp_waves
from fm2gym.scene import sample_scene

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_reset:begin -->", "<!-- bench_reset:end -->"
SETTINGS = {
    "default (approach grid 15 mm)": {},
    "approach grid 20 mm": {"approach_spacing": 0.02},
    "approach grid 25 mm": {"approach_spacing": 0.025},
}
STAGES = ("contacts", "approach_grid", "approach_waves", "approach_descent", "approach_laws", "grasp_waves")


def plan_once(scene, cfg: PlannerConfig) -> tuple[float, dict[str, float]] | None:
    """Seconds of the first stage and the grasp waves of ``scene`` at ``cfg``, and each stage's; None where
    the planner cannot plan the scene."""
    t0 = time.perf_counter()
    try:
        pre = plan_pregrasp(scene, cfg)
        grasp_waves(pre)
    except (fm2.NoPathError, GraspPlanningError):
        return None
    return time.perf_counter() - t0, dict(pre.timings)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=60)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    hand = resolve_hand("three_finger")
    scenes = [sample_scene(np.random.default_rng(s), "random", hand=hand) for s in range(args.scenes)]
    configs = {name: PlannerConfig(**kw) for name, kw in SETTINGS.items()}
    totals = {name: [] for name in configs}
    stages = {name: {s: [] for s in STAGES} for name in configs}
    failed = {name: 0 for name in configs}
    for _ in range(args.rounds):
        for scene in scenes:
            for name, cfg in configs.items():
                out = plan_once(scene, cfg)
                if out is None:
                    failed[name] += 1
                    continue
                totals[name].append(out[0])
                for s in STAGES:
                    stages[name][s].append(out[1].get(s, 0.0))
    if not all(totals.values()):
        raise SystemExit(f"a setting planned none of the scenes: {failed}")
    ms = {name: 1000 * statistics.median(v) for name, v in totals.items()}
    lines = [
        BEGIN,
        "## A reset's planning at cheaper settings (`scripts/bench_reset.py`)",
        "",
        f"The first stage of the plan and the fingertips' grasp waves (what a Grasp or ApproachGrasp reset with "
        f"FM2 features plans), three-finger hand, {args.scenes} seeded scenes (random object), {args.rounds} "
        f"rounds, the settings alternated scene by scene; medians (ms) over the plannable scenes; {machine()}.",
        "",
        "| setting | " + " | ".join(STAGES) + " | total | ratio to default | unplannable scenes |",
        "|---|" + "---:|" * (len(STAGES) + 3),
    ]
    first = next(iter(configs))
    for name in configs:
        cells = [f"{1000 * statistics.median(stages[name][s]):.1f}" for s in STAGES]
        n = args.scenes * args.rounds
        lines.append(
            f"| {name} | {' | '.join(cells)} | {ms[name]:.1f} | {ms[name] / ms[first]:.2f} | {failed[name]}/{n} |"
        )
    lines += ["", END]
    print("\n".join(lines))
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
