"""Benchmark of the two-phase grasp planner: planning time of one episode by stage on the default scene
(a box, seed 3; target under 150 ms in all), and the share of seeded scenes planned to a successful grasp
(seeds 0-49 per object, 0-19 with three obstacles), written into BENCHMARKS.md; then the paper's claims,
measured on ``--scenes`` scenes per object from seed ``--first-seed`` (seeds no test uses):

- FM2 against plain FM: the palm path's clearance and turning per metre, same grid, goal and start;
- no local minima: over ``--starts`` random free starts on each object's first scene, how often the descent
  of FM2's arrival time needs its discrete fallback (:func:`fm2gym.fm2.descend`);
- pre-closing shortens the grasp phase: the fingertips' travel and the grasp phase's steps with the closing
  stage (K1 = K2 = 1) and without it (K1 = K2 = 0: the hand stays as the opening left it);
- the formation plans fewer degrees of freedom: the approach's planning time (the palm's FM2 and the laws)
  against one FM2 plan per fingertip from the start pose on the same grid.

The finger workspaces are computed once per hand and cached (in memory and on disk); the first call pays
for them and is left out, as every later episode of a run reuses them.

    python scripts/bench_planner.py [--repeats 15] [--scenes 50] [--starts 1000] [--first-seed 30000]
        [--out BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

from fm2gym import fm2
from fm2gym.planner import GraspPlanningError, NoSwitchError, PlannerConfig, plan_grasp, plan_pregrasp
from fm2gym.scene import sample_scene

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_planner:begin -->", "<!-- bench_planner:end -->"
CLAIMS_BEGIN, CLAIMS_END = "<!-- bench_planner_claims:begin -->", "<!-- bench_planner_claims:end -->"
OBJECTS = ("box", "cylinder", "sphere")
STAGES = (
    "contacts",
    "approach_grid",
    "approach_waves",
    "approach_descent",
    "approach_laws",
    "grasp_waves",
    "grasp_descent",
    "grasp_ik",
)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--scenes", type=int, default=50)
    parser.add_argument("--starts", type=int, default=1000)
    parser.add_argument("--first-seed", type=int, default=30000)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    parser.add_argument("--claims-only", action="store_true", help="measure only the paper's claims")
    args = parser.parse_args()
    if not args.claims_only:
        timing(args)
    section = claims(args.scenes, args.starts, args.first_seed)
    print(section)
    write(args.out, section, CLAIMS_BEGIN, CLAIMS_END)


def timing(args):
    """Planning time by stage, and the share of seeded scenes planned."""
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


def _grasp_phase(plan) -> tuple[float, int]:
    """The grasp phase's fingertip travel (m, summed over the fingers) and its steps."""
    part = plan.phase_slice("grasp")
    tips = plan.followers[part, :, -1]
    return float(np.linalg.norm(np.diff(tips, axis=0), axis=2).sum()), part.stop - part.start


def _laws(plan) -> tuple:
    """What the approach's laws did in ``plan``: the paper's switch (1/0), approach steps beyond beta <= 90
    deg or |gamma| <= 10 deg, closing steps where alpha fell or beta rose, W at the start, the path length
    (m) from the switch to the pre-grasp pose, the final stretch's turn (deg) and the sleeve's use (1/0)."""
    deg = np.pi / 180
    approach = plan.phase != "grasp"
    q = plan.angles[approach]
    beyond = int(np.sum((q[..., 1] > 90 * deg + 1e-9).any(axis=1) | (np.abs(q[..., 0]) > 10 * deg + 1e-9).any(axis=1)))
    close = q[plan.phase[approach] == "close"]
    wrong = int(np.sum((np.diff(close[..., 2], axis=0) < -1e-12) | (np.diff(close[..., 1], axis=0) > 1e-12)))
    m = plan.metrics
    palm = plan.palm_positions[m["switch_step"] : int(np.sum(approach))]
    after_switch = float(np.linalg.norm(np.diff(palm, axis=0), axis=1).sum())
    return (
        m["switch"] == "grey_gradient",
        beyond,
        wrong,
        float(plan.leader_grey[0]),
        after_switch,
        m["final_segment_turn_deg"],
        bool(m["sleeve"]),
        m["final_segment_length"],
    )


def _descents(pre, cfg, kind: str, seed: int, n_starts: int, rng) -> list[str]:
    """Rows of the descent study: FM2's arrival time on the palm's configuration space alone (the paper's
    claim) and with the approach sleeve's walls (the planner's), from the same random free starts."""
    grid = pre.grid
    bare = fm2.waves(pre.cspace, pre.pre_approach, grid.spacing, grid.origin, saturation=cfg.saturation)
    free = np.argwhere(~np.ma.getmaskarray(pre.waves.arrival) & ~np.ma.getmaskarray(bare.arrival))
    picks = free[rng.choice(len(free), n_starts, replace=len(free) < n_starts)]
    beside = ndimage.binary_dilation(pre.sleeve, iterations=2) if pre.sleeve is not None else np.zeros(grid.shape, bool)
    rows = []
    for label, waves in (("configuration space", bare), ("with the sleeve", pre.waves)):
        used, steps, fallbacks, near_goal, in_sleeve = 0, 0, 0, 0, 0
        for cell in picks:
            stats = {}
            start = grid.index_to_world(cell.astype(float))
            fm2.descend(waves.arrival, start, grid.spacing, grid.origin, goal=waves.goal, stats=stats)
            used += stats["fallback_steps"] > 0
            steps, fallbacks = steps + stats["steps"], fallbacks + stats["fallback_steps"]
            points = stats["fallback_points"]
            near = np.linalg.norm(points - waves.goal, axis=1) <= 2 * grid.spacing[0]
            near_goal += int(near.sum())
            in_sleeve += int(beside[tuple(grid.nearest_index(points[~near]).T)].sum()) if (~near).any() else 0
        rows.append(
            f"| {kind}, seed {seed}, {label} | {len(picks)} | {used} | {fallbacks}/{steps} | {near_goal} | "
            f"{in_sleeve} |"
        )
    return rows


def _gain_sweep(cfg, first: int, n: int, gains=(0.0, 0.5, 1.0, 2.0, 4.0)) -> list[str]:
    """Rows of the closing gains' sweep (see :func:`claims`)."""
    rows = []
    for k in gains:
        swept = dataclasses.replace(cfg, k1=k, k2=k)
        ok, travel, steps, closing, clearance = 0, [], [], [], []
        for kind in OBJECTS:
            for seed in range(first, first + n):
                try:
                    plan = plan_grasp(sample_scene(seed, kind), swept)
                except (fm2.NoPathError, GraspPlanningError):
                    continue
                if not plan.metrics["success"]:
                    continue
                ok += 1
                t, g = _grasp_phase(plan)
                travel.append(t)
                steps.append(g)
                close = plan.angles[plan.phase == "close"]
                closing.append(np.degrees(np.abs(close[-1] - close[0]).max()) if len(close) else 0.0)
                stop = int(np.sum(plan.phase != "grasp")) - 1
                tips = plan.followers[stop, :, -1]
                radii = np.array([f.radius for f in plan.scene.hand.fingers])
                clearance.append(float((plan.scene.signed_distance(tips) - radii).min()))
        rows.append(
            f"| {k:g} | {ok}/{3 * n} | {np.median(travel) * 1000:.0f} | {np.median(steps):.0f} | "
            f"{np.median(closing):.1f} | {np.median(clearance) * 1000:.1f} |"
        )
    return rows


def _per_fingertip_time(pre, cfg) -> tuple[float, int]:
    """Seconds for one FM2 plan per fingertip, from the start pose to its target, on the approach's grid
    (solids grown by the fingertip's radius and a cell; the goal moved back along the approach axis to the
    first free cell of that grid), and how many of them found no path."""
    scene, spec, grid = pre.scene, pre.scene.hand, pre.grid
    starts = spec.fingertips(np.asarray(scene.start_angles), np.asarray(scene.palm_start), pre.palm_rotation)
    back = -pre.palm_rotation[:, 2] * grid.spacing[0] / 2
    failed = 0
    t0 = time.perf_counter()
    for f, finger in enumerate(spec.fingers):
        occupancy = pre.distance <= finger.radius + grid.spacing[0]
        goal = pre.tip_targets[f].copy()
        while grid.contains(goal) and occupancy[tuple(grid.nearest_index(goal))]:
            goal += back
        try:
            fm2.plan(occupancy, starts[f], goal, grid.spacing, grid.origin, saturation=cfg.saturation)
        except fm2.NoPathError:
            failed += 1
    return time.perf_counter() - t0, failed


def claims(n_scenes: int, n_starts: int, first: int) -> str:
    """The paper's claims, measured (see the module docstring); returns the BENCHMARKS.md section."""
    cfg = PlannerConfig()
    open_cfg = dataclasses.replace(cfg, k1=0.0, k2=0.0)
    rows_fm, rows_closing, rows_time, rows_descent, rows_laws = [], [], [], [], []
    rng = np.random.default_rng(first)
    for kind in OBJECTS:
        fm = {"fm2": [], "fm": []}
        closing = {"with": [], "without": []}
        laws = []
        times, failures, tip_failures, no_switch = {"formation": [], "palm": [], "per_fingertip": []}, 0, 0, 0
        for seed in range(first, first + n_scenes):
            try:  # FM2 against FM among three obstacles, where the two differ
                cluttered = plan_pregrasp(sample_scene(seed, kind, clutter=3), cfg)
            except (fm2.NoPathError, GraspPlanningError):
                cluttered = None
            if cluttered is not None:
                grid = cluttered.grid
                for method in fm:
                    sat = cfg.saturation if method == "fm2" else None
                    w = fm2.waves(cluttered.cspace, cluttered.pre_approach, grid.spacing, grid.origin, sat, method)
                    path = w.path(cluttered.scene.palm_start)
                    solid = grid.sample(cluttered.distance, path.points)  # the palm's distance to the solids
                    free = path.clearance  # its distance to the configuration-space obstacles (FM2's map)
                    turning = path.metrics()["turning_per_metre"]
                    fm[method].append((turning, free.min(), free.mean(), path.length, solid.mean()))
            scene = sample_scene(seed, kind)
            try:
                pre = plan_pregrasp(scene, cfg)
                with_plan, without_plan = plan_grasp(scene, pregrasp=pre), plan_grasp(scene, open_cfg)
            except (fm2.NoPathError, GraspPlanningError) as err:
                failures += 1
                no_switch += isinstance(err, NoSwitchError)
                continue
            laws.append(_laws(with_plan))
            closing["with"].append(_grasp_phase(with_plan))
            closing["without"].append(_grasp_phase(without_plan))
            t = pre.timings
            times["palm"].append(t["approach_waves"] + t["approach_descent"])
            times["formation"].append(times["palm"][-1] + t["approach_laws"])
            seconds, failed = _per_fingertip_time(pre, cfg)
            times["per_fingertip"].append(seconds)
            tip_failures += failed
            if seed == first:  # the descent from random free starts, on each object's first scene
                rows_descent += _descents(pre, cfg, kind, seed, n_starts, rng)
        planned = n_scenes - failures
        a, b = np.array(fm["fm2"]), np.array(fm["fm"])
        rows_fm.append(
            f"| {kind} + 3 obstacles | {len(a)} | {np.median(a[:, 1]) * 1000:.0f} / {np.median(b[:, 1]) * 1000:.0f} | "
            f"{np.median(a[:, 2]) * 1000:.0f} / {np.median(b[:, 2]) * 1000:.0f} | "
            f"{np.median(a[:, 4]) * 1000:.0f} / {np.median(b[:, 4]) * 1000:.0f} | "
            f"{np.median(a[:, 0]):.2f} / {np.median(b[:, 0]):.2f} | "
            f"{np.median(a[:, 3]) * 100:.1f} / {np.median(b[:, 3]) * 100:.1f} | "
            f"{int((a[:, 2] > b[:, 2] + 1e-9).sum())}/{len(a)} |"
        )
        lw = np.array(laws)
        rows_laws.append(
            f"| {kind} | {planned}/{n_scenes} | {no_switch} | {int(lw[:, 0].sum())} | {int(lw[:, 1].sum())} | "
            f"{int(lw[:, 2].sum())} | {lw[:, 3].min():.2f}-{lw[:, 3].max():.2f} | "
            f"{np.median(lw[:, 4]) * 100:.1f} | {np.median(lw[:, 5]):.1f} / {lw[:, 5].max():.1f} | "
            f"{lw[:, 7].min() * 100:.1f}-{lw[:, 7].max() * 100:.1f} | {int(lw[:, 6].sum())} |"
        )
        w, wo = np.array(closing["with"]), np.array(closing["without"])
        rows_closing.append(
            f"| {kind} | {planned} | {np.median(w[:, 0]) * 1000:.0f} / {np.median(wo[:, 0]) * 1000:.0f} | "
            f"{np.median(w[:, 1]):.0f} / {np.median(wo[:, 1]):.0f} | {int((w[:, 0] < wo[:, 0]).sum())}/{planned} |"
        )
        f, palm, p = (np.array(times[k]) for k in ("formation", "palm", "per_fingertip"))
        rows_time.append(
            f"| {kind} | {planned} | {np.median(palm) * 1000:.1f} | {np.median(f) * 1000:.1f} | "
            f"{np.median(p) * 1000:.1f} | {tip_failures}/{3 * planned} | {np.median(p / f):.2f} |"
        )
    rows_gains = _gain_sweep(cfg, first, min(n_scenes, 20))
    last = first + n_scenes - 1
    lines = [
        CLAIMS_BEGIN,
        "## The paper's claims, measured (`scripts/bench_planner.py`)",
        "",
        f"{n_scenes} scenes per object, seeds {first}-{last} (no test uses them), default `PlannerConfig`; "
        f"{machine()}. Medians over the planned scenes; *a / b* reads FM2 / FM, with / without closing.",
        "",
        "The approach by the paper's laws (`PlannerConfig()`'s defaults): scenes planned, scenes where the "
        "switch never fired, scenes whose switch "
        "was the paper's rule (the first negative grey-level gradient at the leader), approach steps beyond "
        "the paper's limits (beta <= 90 deg, |gamma| <= 10 deg; it and the switch's column check invariants "
        "of the code), closing finger-steps where alpha fell or beta rose (against eqs. 6-7), the grey level "
        "W at the leader at the start, the palm's path from the switch to "
        "the pre-grasp pose, the turn where the FM2 path meets the final straight stretch (median / max), "
        "that stretch's length, and the plans that used the approach sleeve:",
        "",
        "| object | planned | no switch (`NoSwitchError`) | paper's switch | steps beyond the limits | "
        "closing finger-steps against eqs. 6-7 | W at the start | switch to pre-grasp (cm) | final turn (deg) | "
        "final stretch (cm) | sleeve |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *rows_laws,
        "",
        f"The closing gains K1 = K2 = K of eqs. 6-7 swept on the first {min(n_scenes, 20)} scenes per object: "
        "plans that succeed, the grasp phase's fingertip travel and steps, the largest closing of a joint "
        "during the approach (median), and the fingertips' smallest surface clearance at the stop (median):",
        "",
        "| K (rad per unit W) | planned and successful | fingertip travel (mm) | grasp steps | closing (deg) | "
        "fingertip clearance at the stop (mm) |",
        "|---:|---:|---:|---:|---:|---:|",
        *rows_gains,
        "",
        "FM2 against plain FM (Fast Marching at unit speed), the palm's path on the same configuration-space "
        "grid, goal and start, in the same scenes with three obstacles: its clearance in the configuration "
        "space (the distance FM2's velocity map is made of; the minimum is at the goal, the same for both), its "
        "mean distance to the scene's solids, its turning per metre and length, and the scenes where FM2's "
        "mean clearance is the larger:",
        "",
        "| scenes | planned | min clearance (mm) | mean clearance (mm) | mean distance to the solids (mm) | "
        "turning (rad/m) | length (cm) | FM2 clearer |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
        *rows_fm,
        "",
        f"No local minima: the descent of the palm's FM2 arrival time from {n_starts} random free starts on "
        "each object's first scene; a discrete step is taken where a Runge-Kutta step would not lower the "
        "arrival time:",
        "",
        "| scene and arrival time | starts | starts needing a discrete step | discrete steps / all steps | "
        "of them within two cells of the goal | others within two cells of the sleeve's walls |",
        "|---|---:|---:|---:|---:|---:|",
        *rows_descent,
        "",
        "Pre-closing shortens the grasp phase: the fingertips' travel in the grasp phase (summed over the "
        "fingers) and its steps, with the closing stage (K1 = K2 = 1) and without it (K1 = K2 = 0):",
        "",
        "| object | scenes | fingertip travel (mm) | grasp steps | shorter with closing |",
        "|---|---:|---:|---:|---:|",
        *rows_closing,
        "",
        "The formation plans fewer degrees of freedom: the approach's planning time (the palm's FM2 waves and "
        "descent, then with the laws) against one FM2 plan per fingertip from the start pose on the same grid "
        "(ms; the per-fingertip plans also need inverse kinematics at every step, not timed, and do not "
        "coordinate the fingers):",
        "",
        "| object | scenes | palm FM2 | formation (palm FM2 + laws) | one FM2 plan per fingertip | "
        "fingertip plans with no path | per fingertip / formation |",
        "|---|---:|---:|---:|---:|---:|---:|",
        *rows_time,
        "",
        CLAIMS_END,
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
