"""Benchmark of the FM2 core on 3-D grids, against one bare ``skfmm.travel_time`` call in the same run.

For each grid size it times the distance transforms (edt, scipy, scikit-fmm), the velocity map, the arrival
time, the descent and the whole ``fm2.plan``, each the median of ``--repeats`` runs, and writes cells per
second and the ratios to the bare ``travel_time`` into BENCHMARKS.md (between this script's markers).

    python scripts/bench_fm2.py [--sizes 64 128] [--repeats 3] [--out BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import skfmm

from fm2gym import fm2
from fm2gym.grid import Box, Cylinder, Sphere, VoxelGrid
from fm2gym.machine import describe

BEGIN, END = "<!-- bench_fm2:begin -->", "<!-- bench_fm2:end -->"


def scene(n: int):
    """A 1 m cube at n cells a side with a fixed clutter of boxes, balls and cylinders; start and goal."""
    grid = VoxelGrid.from_bounds((0, 0, 0), (1, 1, 1), 1.0 / (n - 1))
    rng = np.random.default_rng(0)
    prims = []
    for _ in range(12):
        c = tuple(rng.uniform(0.2, 0.8, 3))
        kind = rng.integers(3)
        if kind == 0:
            prims.append(Box(c, tuple(rng.uniform(0.03, 0.12, 3))))
        elif kind == 1:
            prims.append(Sphere(c, float(rng.uniform(0.04, 0.1))))
        else:
            prims.append(Cylinder(c, float(rng.uniform(0.03, 0.08)), float(rng.uniform(0.05, 0.15))))
    occ = grid.rasterize(prims, border=1)
    return grid, occ, np.array([0.06, 0.06, 0.06]), np.array([0.94, 0.94, 0.94])


def timed(fn, repeats):
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def bench(n: int, repeats: int) -> dict[str, float]:
    grid, occ, start, goal = scene(n)
    sp = grid.spacing
    out = {}
    for method in fm2.DISTANCE_METHODS:
        out[f"distance ({method})"], _ = timed(lambda m=method: fm2.distance_map(occ, sp, m), repeats)
    out["velocity map"], w = timed(lambda: fm2.velocity_map(occ, sp), repeats)
    out["arrival time"], t = timed(lambda: fm2.arrival_time(w, goal, sp, grid.origin), repeats)
    out["descent"], _ = timed(lambda: fm2.descend(t, start, sp, grid.origin, goal=goal), repeats)
    dist, radius = fm2.goal_front(grid, goal)
    phi = np.ma.MaskedArray(dist - radius, mask=occ)
    speed = np.where(occ, 1.0, w)
    # The plan and the bare call alternate, so that both see the same load on a shared machine; the
    # target is the median of the per-pair ratios.
    plans, bares, ratios = [], [], []
    for _ in range(repeats):
        t_plan, path = timed(lambda: fm2.plan(occ, start, goal, sp, grid.origin), 1)
        t_bare, _ = timed(lambda: skfmm.travel_time(phi, speed, dx=sp), 1)
        plans.append(t_plan)
        bares.append(t_bare)
        ratios.append(t_plan / t_bare)
    out["whole plan"] = statistics.median(plans)
    out["bare skfmm.travel_time"] = statistics.median(bares)
    out["_ratio"] = statistics.median(ratios)
    out["_ratios"] = ratios
    out["_path_points"] = len(path.points)
    return out


def machine() -> str:
    """The machine, Python version, OpenBLAS kernel and date that every benchmark section states."""
    return f"{describe()}, {time.strftime('%Y-%m-%d')}"


def table(results: dict[int, dict[str, float]], repeats: int) -> str:
    lines = [
        BEGIN,
        "## FM2 core (`scripts/bench_fm2.py`)",
        "",
        f"3-D grids of a 1 m cube with 12 obstacles; median of {repeats} runs; {machine()}. "
        "Ratio: time / one bare `skfmm.travel_time` on the same grid, same run.",
        "",
    ]
    for n, res in results.items():
        cells = n**3
        bare = res["bare skfmm.travel_time"]
        lines += [
            f"### {n}³ = {cells:,} cells (path of {res['_path_points']} points)",
            "",
            "| stage | time (s) | cells / s | ratio to bare travel_time |",
            "|---|---:|---:|---:|",
        ]
        for stage, sec in res.items():
            if not stage.startswith("_"):
                lines.append(f"| {stage} | {sec:.3f} | {cells / sec:,.0f} | {sec / bare:.2f} |")
        pairs = ", ".join(f"{r:.2f}" for r in res["_ratios"])
        lines += [
            "",
            f"Whole plan / bare travel_time, median of {len(res['_ratios'])} alternated pairs: "
            f"**{res['_ratio']:.2f}×** (target ≤ 1.3×; pairs: {pairs})",
            "",
        ]
    lines.append(END)
    return "\n".join(lines)


def write(md: Path, section: str, begin: str = BEGIN, end: str = END):
    """Replace the section between ``begin`` and ``end`` in ``md`` (or append it)."""
    text = md.read_text() if md.exists() else "# Benchmarks\n\nMade by `make bench`; each section by its script.\n"
    if begin in text and end in text:
        text = text[: text.index(begin)] + section + text[text.index(end) + len(end) :]
    else:
        text = text.rstrip() + "\n\n" + section + "\n"
    md.write_text(text)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    results = {n: bench(n, args.repeats) for n in args.sizes}
    section = table(results, args.repeats)
    print(section)
    write(args.out, section)


if __name__ == "__main__":
    main()
