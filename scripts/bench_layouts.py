"""FM2 against plain FM in each scene layout: the palm's route planned both ways on the same scenes, with its
clearance to the scene's obstacles, length and sharpest turn, written into BENCHMARKS.md.

    python scripts/bench_layouts.py [--scenes 50] [--first-seed 40000] [--out BENCHMARKS.md]

Per layout (:data:`fm2gym.layouts.LAYOUTS`; ``"table"`` with three clutter boxes, as the planner's claims
measure it, the others with none besides their own solids) and object, ``--scenes`` seeded scenes; each
planned to its first stage (:func:`fm2gym.planner.plan_pregrasp`: the palm's route with the laws) with
``PlannerConfig(path_method="fm2")`` and ``"fm"``, everything else the same. Clearance: the distance (mm)
from the palm's centre along the route (the approach's rows, the final straight stretch included) to the
nearest obstacle (the layout's solids and the clutter, not the object or the table), its minimum and mean
over the route; and the same minimum over the planned path alone (FM2's or FM's, from the start to the goal
above the pre-grasp pose: the final straight stretch, the same for both, left out). The medians are over
the scenes both methods plan.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fm2gym import fm2
from fm2gym.layouts import LAYOUTS
from fm2gym.metrics import path_metrics
from fm2gym.planner import GraspPlanningError, PlannerConfig, plan_pregrasp
from fm2gym.scene import sample_scene

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_layouts:begin -->", "<!-- bench_layouts:end -->"
OBJECTS = ("box", "cylinder", "sphere")
METHODS = ("fm2", "fm")
CLUTTER = {"table": 3}


def route(scene, method: str) -> tuple[float, float, float, float, float] | None:
    """The palm route's (min clearance, mean clearance, length, max turn, min clearance of the planned path
    alone) at ``method`` (m, m, m, deg, m), or None where the planner cannot plan the scene."""
    try:
        pre = plan_pregrasp(scene, PlannerConfig(path_method=method))
    except (fm2.NoPathError, GraspPlanningError):
        return None
    pts, planned = pre.approach.palm_positions, pre.approach.palm_path.points
    clearance = np.min([p.signed_distance(pts) for p in scene.obstacles], axis=0)
    on_path = np.min([p.signed_distance(planned) for p in scene.obstacles], axis=0)
    m = path_metrics(pts)
    turn = float(np.degrees(m["max_turning_angle"]))
    return float(clearance.min()), float(clearance.mean()), m["length"], turn, float(on_path.min())


def measure(layout: str, kind: str, scenes: int, first: int) -> tuple[str, list[float]]:
    """The table row of one layout and object, and the max turns (deg) of FM2's routes, one per planned scene."""
    rows = {m: [] for m in METHODS}
    failed = dict.fromkeys(METHODS, 0)
    for seed in range(first, first + scenes):
        scene = sample_scene(seed, kind, clutter=CLUTTER.get(layout, 0), layout=layout)
        out = {m: route(scene, m) for m in METHODS}
        for m in METHODS:
            failed[m] += out[m] is None
        if all(v is not None for v in out.values()):
            for m in METHODS:
                rows[m].append(out[m])
    a, b = np.array(rows["fm2"]), np.array(rows["fm"])
    if not len(a):
        return f"| {layout} | {kind} | 0/{scenes} | - | - | - | - | - | - | - | {failed['fm2']} / {failed['fm']} |", []
    med = lambda x, i, k=1000: f"{np.median(x[:, i]) * k:.0f}"  # noqa: E731 - a table cell
    wider = int((a[:, 0] > b[:, 0] + 1e-9).sum())
    return (
        f"| {layout} | {kind} | {len(a)}/{scenes} | {med(a, 0)} / {med(b, 0)} | "
        f"{np.median(a[:, 0] - b[:, 0]) * 1000:+.1f} | {med(a, 1)} / {med(b, 1)} | "
        f"{np.median(a[:, 2]) * 100:.1f} / {np.median(b[:, 2]) * 100:.1f} | "
        f"{med(a, 3, 1)} / {med(b, 3, 1)} | {wider}/{len(a)} | {med(a, 4)} / {med(b, 4)} | "
        f"{np.median(a[:, 4] - b[:, 4]) * 1000:+.1f} | {failed['fm2']} / {failed['fm']} |"
    ), list(a[:, 3])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=50)
    parser.add_argument("--first-seed", type=int, default=40000)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    lines = [
        BEGIN,
        "## FM2 against plain FM in each layout (`scripts/bench_layouts.py`)",
        "",
        f"The palm's route planned with FM2 and with plain FM (`PlannerConfig(path_method=...)`) on the same "
        f"{args.scenes} scenes per layout and object (seeds from {args.first_seed}; `table` with three clutter "
        "boxes); clearance: the palm centre's distance to the nearest obstacle (the layout's solids and the "
        "clutter) along the route, its minimum and mean, and the minimum along the planned path alone (the final "
        f"straight stretch down to the pre-grasp pose, the same for both, left out); medians over the scenes "
        f"both plan; {machine()}.",
        "",
        "| layout | object | planned by both | min clearance (mm), FM2 / FM | median of FM2 - FM (mm) "
        "| mean clearance (mm), FM2 / FM | length (cm), FM2 / FM | max turn (deg), FM2 / FM "
        "| FM2's min clearance larger | min clearance of the planned path alone (mm), FM2 / FM "
        "| its median of FM2 - FM (mm) | unplanned, FM2 / FM |",
        "|---|---|---:|---|---:|---|---|---|---:|---|---:|---|",
    ]
    turns = {}
    for layout in LAYOUTS:
        turns[layout] = []
        for kind in OBJECTS:
            row, layout_turns = measure(layout, kind, args.scenes, args.first_seed)
            lines.append(row)
            turns[layout] += layout_turns
            print(lines[-1], flush=True)
    lines += [
        "",
        "FM2's routes' sharpest turn (`plan.metrics[\"max_turn_deg\"]`: between successive rows of the approach, "
        "the final straight stretch included), per layout over its objects' planned scenes (target of issue 34: at "
        "most 45 deg in 95% of the plans):",
        "",
        "| layout | plans | median (deg) | 95th percentile (deg) | largest (deg) | at most 45 deg |",
        "|---|---:|---:|---:|---:|---:|",
        *(
            f"| {layout} | {len(t)} | {np.median(t):.0f} | {np.percentile(t, 95):.0f} | {max(t):.0f} | "
            f"{100 * np.mean(np.array(t) <= 45):.0f}% |"
            for layout, t in turns.items()
            if t
        ),
        "",
        END,
    ]
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
