"""The ``fm2gym`` command line: ``fm2gym demo`` and ``fm2gym figures {fm2,hand}``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

FIGURES = {"fm2": ("fm2_2d", "fm2_3d"), "hand": ("hand_stick", "hand_workspaces")}


def _figures(names, out: Path) -> list[Path]:
    from fm2gym import figures

    return [getattr(figures, fn)(out) for name in names for fn in FIGURES[name]]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="fm2gym", description="FM2 precision-grasp benchmark tools")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="make every figure of the project into --out")
    demo.add_argument("--out", type=Path, default=Path("runs/demo"))
    fig = sub.add_parser("figures", help="make one family of figures")
    fig.add_argument("which", choices=sorted(FIGURES))
    fig.add_argument("--out", type=Path, default=Path("runs/figures"))
    args = parser.parse_args(argv)

    names = sorted(FIGURES) if args.command == "demo" else [args.which]
    for path in _figures(names, args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
