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
the scenes both methods plan. Beside them: the approach axes FM2's plans took (the vertical, or tilted toward
the palm's start: the shelf's).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fm2gym import fm2
from fm2gym.layouts import LAYOUTS
from fm2gym.metrics import arc_lengths, path_metrics
from fm2gym.planner import GraspPlanningError, PlannerConfig, plan_pregrasp
from fm2gym.planning.plan_metrics import junction_turn
from fm2gym.planning.types import PAPER_ROUTE_TURN, Pregrasp
from fm2gym.scene import sample_scene

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_layouts:begin -->", "<!-- bench_layouts:end -->"
OBJECTS = ("box", "cylinder", "sphere")
METHODS = ("fm2", "fm")
BOUND_DEG = round(float(np.degrees(PAPER_ROUTE_TURN)))
#: The planners compared: FM2 and plain FM, and FM2 with its route's turns bounded and its stop read on the grey
#: level (the route as the paper draws it), also with the laws' map's box walls.
CONFIGS = {
    "fm2": PlannerConfig(),
    "fm": PlannerConfig(path_method="fm"),
    "bounded": PlannerConfig.paper_route(),
    "bounded_box_walls": PlannerConfig.paper_route(laws_walls="box"),
}
CLUTTER = {"table": 3}
#: How far (m, along the planned path) before its goal, which FM2 and FM share, the clearance "away from the goal"
#: is read.
AWAY = 0.05


def route(scene, method: str) -> tuple[tuple[float, ...], Pregrasp] | None:
    """The palm route's min clearance, mean clearance, length, max turn, min clearance of the planned path
    alone, the turns' relaxation's time, the turn where the path meets the final straight stretch and the
    stop's distance from the pre-grasp pose and the range of the laws' grey level at the leader while the hand
    opens, the approach axis's tilt from the vertical and the planned path's min clearance more than
    :data:`AWAY` (along it) before its goal, planned by ``method`` (a key of :data:`CONFIGS`; m, m, m, deg, m, s,
    deg, m, 1, deg, m), with the first stage itself, or None where the planner cannot plan the scene."""
    try:
        pre = plan_pregrasp(scene, CONFIGS[method])
    except (fm2.NoPathError, GraspPlanningError):
        return None
    pts, planned = pre.approach.palm_positions, pre.approach.palm_path.points
    clearance = np.min([p.signed_distance(pts) for p in scene.obstacles], axis=0)
    on_path = np.min([p.signed_distance(planned) for p in scene.obstacles], axis=0)
    m = path_metrics(pts)
    turn = float(np.degrees(m["max_turning_angle"]))
    relax = pre.timings.get("approach_turns", 0.0)
    junction = junction_turn(planned, pre.pregrasp, pre.grid.spacing[0])[1]
    out = (float(clearance.min()), float(clearance.mean()), m["length"], turn, float(on_path.min()), relax)
    app = pre.approach
    w_open = app.leader_grey[app.phase == "open"]
    tilt = float(np.degrees(np.arccos(np.clip(-pre.palm_rotation[2, 2], -1.0, 1.0))))
    arc = arc_lengths(planned)
    away = on_path[arc[-1] - arc > AWAY]
    away = float(away.min()) if len(away) else float("nan")
    return (*out, junction, abs(app.stop_error), float(np.ptp(w_open)) if len(w_open) else 0.0, tilt, away), pre


def measure(layout: str, kind: str, scenes: int, first: int) -> tuple[str, dict[str, np.ndarray]]:
    """The table row of one layout and object, and per planner of :data:`CONFIGS` the route measures of
    :func:`route` (K, 11), one row per scene it plans."""
    rows = {m: [] for m in CONFIGS}
    failed = dict.fromkeys(METHODS, 0)
    same_switch = [0, 0]  # the paper route's scenes planned with the box's walls too; the same switch and pre-shape
    for seed in range(first, first + scenes):
        scene = sample_scene(seed, kind, clutter=CLUTTER.get(layout, 0), layout=layout)
        planned = {m: route(scene, m) for m in CONFIGS}
        out = {m: None if v is None else v[0] for m, v in planned.items()}
        if planned["bounded"] is not None and planned["bounded_box_walls"] is not None:
            own, boxed = planned["bounded"][1].approach, planned["bounded_box_walls"][1].approach
            same_switch[0] += 1
            same_switch[1] += bool(
                own.switch_step == boxed.switch_step
                and np.array_equal(own.palm_positions, boxed.palm_positions)
                and np.abs(own.angles[-1] - boxed.angles[-1]).max() <= 1e-9
            )
        for m in METHODS:
            failed[m] += out[m] is None
        if all(out[m] is not None for m in METHODS):
            for m in METHODS:
                rows[m].append(out[m])
        if out["bounded"] is not None:
            rows["bounded"].append(out["bounded"])
    per = {m: np.reshape(v, (-1, 11)) for m, v in rows.items()}
    per["same_switch"] = np.array([same_switch])
    a, b = per["fm2"], per["fm"]
    if not len(a):
        return f"| {layout} | {kind} | 0/{scenes} | - | - | - | - | - | - | - | {failed['fm2']} / {failed['fm']} |", per
    med = lambda x, i, k=1000: f"{np.median(x[:, i]) * k:.0f}"  # noqa: E731 - a table cell
    wider = int((a[:, 0] > b[:, 0] + 1e-9).sum())
    return (
        f"| {layout} | {kind} | {len(a)}/{scenes} | {med(a, 0)} / {med(b, 0)} | "
        f"{np.median(a[:, 0] - b[:, 0]) * 1000:+.1f} | {med(a, 1)} / {med(b, 1)} | "
        f"{np.median(a[:, 2]) * 100:.1f} / {np.median(b[:, 2]) * 100:.1f} | "
        f"{med(a, 3, 1)} / {med(b, 3, 1)} | {wider}/{len(a)} | {med(a, 4)} / {med(b, 4)} | "
        f"{np.median(a[:, 4] - b[:, 4]) * 1000:+.1f} | {failed['fm2']} / {failed['fm']} |"
    ), per


def turn_row(layout: str, measures: np.ndarray) -> str:
    """A turns table's row: the sharpest turns (deg, :func:`route`'s fourth column) of a layout's plans."""
    t = measures[:, 3]
    return (
        f"| {layout} | {len(t)} | {np.median(t):.0f} | {np.percentile(t, 95):.0f} | {t.max():.0f} | "
        f"{100 * np.mean(t <= 45):.0f}% |"
    )


def away_rows(routes_by_kind: dict) -> list[str]:
    """The rows of the clearance away from the goal (:func:`route`'s last column), per layout and object."""
    out = []
    for (layout, kind), (a, b) in routes_by_kind.items():
        keep = ~(np.isnan(a[:, 10]) | np.isnan(b[:, 10])) if len(a) else np.zeros(0, bool)
        x, y = a[keep, 10], b[keep, 10]
        if not len(x):
            out.append(f"| {layout} | {kind} | 0 | - | - | - |")
            continue
        out.append(
            f"| {layout} | {kind} | {len(x)} | {np.median(x) * 1000:.0f} / {np.median(y) * 1000:.0f} | "
            f"{np.median(x - y) * 1000:+.1f} | {int((x > y + 1e-9).sum())}/{len(x)} |"
        )
    return out


def tilt_row(layout: str, measures: np.ndarray) -> str:
    """An approach axes table's row: how many of a layout's plans took each tilt (:func:`route`'s last column)."""
    t = np.round(measures[:, 9], 3)
    counts = [int((t == a).sum()) for a in (0, 15, 30)]
    return f"| {layout} | {len(t)} | " + " | ".join(map(str, counts)) + f" | {len(t) - sum(counts)} |"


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
    routes = {}  # per layout and planner, its routes' measures over the layout's objects
    routes_by_kind = {}  # per (layout, object), FM2's and FM's measures on the scenes both plan
    for layout in LAYOUTS:
        per_kind = []
        for kind in OBJECTS:
            row, per = measure(layout, kind, args.scenes, args.first_seed)
            lines.append(row)
            per_kind.append(per)
            routes_by_kind[(layout, kind)] = (per["fm2"], per["fm"])
            print(lines[-1], flush=True)
        routes[layout] = {m: np.concatenate([p[m] for p in per_kind]) for m in (*CONFIGS, "same_switch")}
    lines += [
        "",
        "FM2's routes' sharpest turn (`plan.metrics[\"max_turn_deg\"]`: between successive rows of the approach, "
        "the final straight stretch included), per layout over its objects' planned scenes (target of issue 34: at "
        "most 45 deg in 95% of the plans):",
        "",
        "| layout | plans | median (deg) | 95th percentile (deg) | largest (deg) | at most 45 deg |",
        "|---|---:|---:|---:|---:|---:|",
        *(turn_row(layout, r["fm2"]) for layout, r in routes.items() if len(r["fm2"])),
        "",
        "Where the least clearance lies: the planned paths' minimum clearance more than "
        f"{AWAY * 100:.0f} cm (along the path) before their goal above the pre-grasp pose, which both methods share "
        "(the least clearance above is read at that goal or on the final straight stretch), per layout and object "
        "over the scenes both plan (medians; scenes whose whole path lies that near the goal left out):",
        "",
        "| layout | object | scenes | min clearance away from the goal (mm), FM2 / FM | median of FM2 - FM (mm) "
        "| FM2's larger |",
        "|---|---|---:|---|---:|---:|",
        *away_rows(routes_by_kind),
        "",
        "The approach axes FM2's plans took (`PlannerConfig.approach_tilts`, by default the layout's own, "
        "`fm2gym.layouts.APPROACH_TILTS`: the vertical approach, then tilts toward the palm start's side), per "
        "layout over its objects' planned scenes:",
        "",
        "| layout | plans | vertical | tilted 15 deg | tilted 30 deg | other |",
        "|---|---:|---:|---:|---:|---:|",
        *(tilt_row(layout, r["fm2"]) for layout, r in routes.items() if len(r["fm2"])),
        "",
        "### The route's turns",
        "",
        "The same scenes planned with the route as the paper draws it (`PlannerConfig.paper_route()`): the FM2 "
        f"route's turns bounded (`route_max_turn=np.radians({BOUND_DEG})`, `fm2gym/planning/route_turns.py`: the path "
        f"and the final straight stretch it meets relaxed where two successive 4 mm pieces turn by more than "
        f"{BOUND_DEG} deg), the stop read on the grey "
        'level along a route that runs on toward the object (`stop="grey_level"`) and the laws\' map made from the '
        'scene\'s own solids (`laws_walls="scene"`); every '
        "scene it plans. Its sharpest turn between the approach's rows, the largest turn where the path meets the "
        'final straight stretch (`plan.metrics["final_segment_turn_deg"]`: the path\'s chord over its last two '
        "cells against the stretch), the largest distance of the stop "
        'from the pre-grasp pose (`plan.metrics["stop_error_mm"]`) and how many stops lie more than 1 µm from it, '
        "in how many plans the laws' grey level at the leader stays the same while the hand opens (the paper route's "
        "and, on the scenes both FM2 and FM plan, the default's), in how many the switch, the palm's rows and the "
        'pre-shape are those the paper route gives with the box\'s walls (`laws_walls="box"`), '
        "the route's minimum and mean clearance and "
        'length (medians) and the relaxation\'s time (median ms a plan, `timings["approach_turns"]`, 0 where the '
        "path is within the bound already):",
        "",
        "| layout | plans | median (deg) | 95th percentile (deg) | largest (deg) | at most 45 deg | min clearance (mm) "
        "| largest junction turn (deg) | largest stop error (mm) | stops over 1 µm off "
        "| W flat while opening, paper / default | switch and pre-shape as with the box's walls | mean clearance (mm) "
        "| length (cm) | relaxation (ms) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|---:|---:|---:|",
        *(
            turn_row(layout, r["bounded"])
            + f" {np.median(r['bounded'][:, 0]) * 1000:.0f} | {r['bounded'][:, 6].max():.1f} | "
            f"{r['bounded'][:, 7].max() * 1000:.2g} | {int((r['bounded'][:, 7] > 1e-6).sum())} | "
            f"{int((r['bounded'][:, 8] == 0).sum())} / {int((r['fm2'][:, 8] == 0).sum())} | "
            f"{r['same_switch'][:, 1].sum()}/{r['same_switch'][:, 0].sum()} | "
            f"{np.median(r['bounded'][:, 1]) * 1000:.0f} | "
            f"{np.median(r['bounded'][:, 2]) * 100:.1f} | {np.median(r['bounded'][:, 5]) * 1000:.2f} |"
            for layout, r in routes.items()
            if len(r["bounded"])
        ),
        "",
        END,
    ]
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
