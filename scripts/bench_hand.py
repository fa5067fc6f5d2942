"""Benchmark of the hand's kinematics: batched FK and single-fingertip IK, written into BENCHMARKS.md.

Targets: FK >= 1 M fingertip positions per second on a batch of 10,000 configurations; IK under 0.2 ms per
call, so that it can run at every control step.

    python scripts/bench_hand.py [--repeats 7] [--out BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from fm2gym.hand import HANDS, HandSpec

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_hand:begin -->", "<!-- bench_hand:end -->"


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench(spec: HandSpec, repeats: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    q = spec.sample_angles(rng, 10_000)
    n_tips = q.shape[0] * spec.n_fingers
    out = {
        "fingertips (batch 10,000)": n_tips / median_time(lambda: spec.fingertips(q), repeats),
        "forward, all followers and tip frames (batch 10,000)": n_tips / median_time(lambda: spec.forward(q), repeats),
    }
    targets = spec.fingertips(spec.sample_angles(rng, 300))
    calls = [(f, t) for t_row in targets for f, t in enumerate(t_row)]
    spec.inverse(0, targets[0, 0])  # builds the finger's IK table once
    per_call = median_time(lambda: [spec.inverse(f, t) for f, t in calls], repeats) / len(calls)
    far = [(f, t * 3) for f, t in calls[:60]]
    per_far = median_time(lambda: [spec.inverse(f, t) for f, t in far], 3) / len(far)
    out["ik_ms"] = per_call * 1e3
    out["ik_unreachable_ms"] = per_far * 1e3
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    lines = [
        BEGIN,
        "## Hand kinematics (`scripts/bench_hand.py`)",
        "",
        f"Median of {args.repeats} runs; {machine()}.",
        "",
        "| hand | FK fingertips / s | FK with all followers / s | IK per call, reachable (ms) "
        "| IK per call, unreachable: closest configuration (ms) |",
        "|---|---:|---:|---:|---:|",
    ]
    for spec in (make() for make in HANDS.values()):
        r = bench(spec, args.repeats)
        lines.append(
            f"| {spec.name} | {r['fingertips (batch 10,000)']:,.0f} "
            f"| {r['forward, all followers and tip frames (batch 10,000)']:,.0f} "
            f"| {r['ik_ms']:.3f} | {r['ik_unreachable_ms']:.2f} |"
        )
    lines += ["", "Targets: FK ≥ 1,000,000 fingertips / s; reachable IK < 0.2 ms per call.", "", END]
    section = "\n".join(lines)
    print(section)
    write(args.out, section, BEGIN, END)


if __name__ == "__main__":
    main()
