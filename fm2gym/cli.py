"""The ``fm2gym`` command line.

- ``fm2gym demo [--out DIR]``: every figure of the project.
- ``fm2gym figures {fm2,hand} [--out DIR]``: one family of figures.
- ``fm2gym plan [--object box] [--seed 3] [--clutter 0] [--out DIR]``: plan one grasp, draw the paper's
  Figs. 5-10 and write its metrics as JSON.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

FIGURES = {"fm2": ("fm2_2d", "fm2_3d"), "hand": ("hand_stick", "hand_workspaces")}
OBJECTS = ("box", "cylinder", "sphere", "random")


def _figures(names, out: Path) -> list[Path]:
    from fm2gym import figures

    return [getattr(figures, fn)(out) for name in names for fn in FIGURES[name]]


def _plan(kind: str, seed: int, clutter: int, out: Path) -> list[Path]:
    from fm2gym.plan_figures import write_plan_figures
    from fm2gym.planner import plan_grasp
    from fm2gym.scene import sample_scene

    plan = plan_grasp(sample_scene(seed, kind, clutter=clutter))
    m = plan.metrics
    print(
        f"planned {kind} seed {seed}: success {bool(m['success'])}, {m['steps']:.0f} steps, "
        f"palm path {m['palm_length']:.3f} m, min clearance {m['approach_min_clearance'] * 1000:.1f} mm, "
        f"contact error {m['contact_error_max'] * 1000:.2f} mm, epsilon {m['epsilon']:.3f}, "
        f"planning {m['time_total'] * 1000:.0f} ms",
        file=sys.stderr,
    )
    return write_plan_figures(plan, out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="fm2gym", description="FM2 precision-grasp benchmark tools")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="make every figure of the project into --out")
    demo.add_argument("--out", type=Path, default=Path("runs/demo"))
    fig = sub.add_parser("figures", help="make one family of figures")
    fig.add_argument("which", choices=sorted(FIGURES))
    fig.add_argument("--out", type=Path, default=Path("runs/figures"))
    plan = sub.add_parser("plan", help="plan one grasp and draw the paper's Figs. 5-10")
    plan.add_argument("--object", choices=OBJECTS, default="box")
    plan.add_argument("--seed", type=int, default=3)
    plan.add_argument("--clutter", type=int, default=0)
    plan.add_argument("--out", type=Path, default=Path("runs/plan"))
    args = parser.parse_args(argv)

    if args.command == "plan":
        if args.clutter < 0:
            parser.error(f"--clutter must be a non-negative number of obstacles, got {args.clutter}")
        paths = _plan(args.object, args.seed, args.clutter, args.out)
    elif args.command == "demo":
        paths = _figures(sorted(FIGURES), args.out) + _plan("box", 3, 0, args.out / "plan")
    else:
        paths = _figures([args.which], args.out)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
