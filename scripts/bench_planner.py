"""Benchmark of the two-phase grasp planner: planning time of one episode by stage on the default scene
(a box, seed 3; target under 150 ms in all), and the share of seeded scenes planned to a successful grasp
(seeds 0-49 per object, 0-19 with three obstacles), written into BENCHMARKS.md.

The finger workspaces are computed once per hand and cached (in memory and on disk); the first call pays
for them and is left out, as every later episode of a run reuses them.

    python scripts/bench_planner.py [--repeats 15] [--out BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from fm2gym.planner import PlannerConfig, plan_grasp
from fm2gym.scene import sample_scene

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_planner:begin -->", "<!-- bench_planner:end -->"
STAGES = ("contacts", "approach_grid", "approach_waves", "approach_descent", "approach_laws", "grasp_fm2", "grasp_ik")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    cfg = PlannerConfig()
    scenes = {
        "box, seed 3 (default)": sample_scene(3, "box"),
        "cylinder, seed 3": sample_scene(3, "cylinder"),
        "sphere, seed 3": sample_scene(3, "sphere"),
        "box + 3 obstacles, seed 3": sample_scene(3, "box", 3),
    }
    rows = []
    for name, scene in scenes.items():
        plan_grasp(scene, cfg)  # warm-up: workspaces cached
        runs = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            plan = plan_grasp(scene, cfg)
            runs.append((time.perf_counter() - t0, plan.metrics))
        total = statistics.median(r[0] for r in runs)
        stages = {s: statistics.median(r[1][f"time_{s}"] for r in runs) for s in STAGES}
        rows.append((name, total, stages, plan.metrics))
    lines = [
        BEGIN,
        "## Grasp planner (`scripts/bench_planner.py`)",
        "",
        f"One episode's planning, median of {args.repeats} runs after a warm-up; {machine()}. Grids: approach "
        f"{cfg.approach_spacing * 100:.1f} cm cells over the scene's bounding box plus the hand's reach and "
        f"{cfg.margin * 100:.0f} cm; fingers "
        f"{cfg.grasp_spacing * 1000:.0f} mm cells, each cropped to its path's ends plus 2.5 cm. Times in ms.",
        "",
        "| scene | " + " | ".join(STAGES) + " | whole plan_grasp | steps | success |",
        "|---|" + "---:|" * (len(STAGES) + 3),
    ]
    for name, total, stages, m in rows:
        cells = " | ".join(f"{stages[s] * 1000:.1f}" for s in STAGES)
        lines.append(f"| {name} | {cells} | **{total * 1000:.0f}** | {m['steps']:.0f} | {bool(m['success'])} |")
    lines += ["", "Target: under 150 ms in all for the default scene.", ""]
    lines += ["| scenes | planned to a successful grasp | min surface clearance, approach (mm) |", "|---|---:|---:|"]
    for kind, clutter, n in (("box", 0, 50), ("cylinder", 0, 50), ("sphere", 0, 50), ("random", 3, 20)):
        ok, clearance = 0, []
        for seed in range(n):
            try:
                m = plan_grasp(sample_scene(seed, kind, clutter=clutter), cfg).metrics
            except ValueError:  # NoPathError, GraspPlanningError
                continue
            ok += bool(m["success"])
            clearance.append(m["approach_min_clearance"])
        label = f"{kind}, seeds 0-{n - 1}" + (f", {clutter} obstacles" if clutter else "")
        lines.append(f"| {label} | {ok}/{n} | {min(clearance) * 1000:.2f} |")
    lines += ["", END]
    section = "\n".join(lines)
    print(section)
    write(args.out, section, BEGIN, END)


if __name__ == "__main__":
    main()
