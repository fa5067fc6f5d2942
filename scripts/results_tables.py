"""Copy the committed reports' tables into the Markdown files that show them, so that no number there is typed by
hand; with ``--check``, fail where a file's copy differs from its report.

    python scripts/results_tables.py            # rewrite the blocks of docs/results/README.md and README.md
    python scripts/results_tables.py --check    # exit 1, naming each block that is not its report's

A block is a pair of comments around the copy, naming the report (relative to the file that holds the block)
and the parts of it to copy, in order:

    <!-- report: sweeps/grasp-features/report.md rows pairs -->
    ...the copy, rewritten by this script...
    <!-- /report -->

Besides the blocks, an IQM quoted in a table cell with its interval and a link to its report, as the README's
environments table quotes the best agent (``0.98 [0.97, 1.00] ([report](docs/results/sweeps/x/report.md))``),
must be a row of that report: ``--check`` names any that is not.

Parts: ``rows`` (the configurations' table: IQM success with its interval, the floors and P(> best floor)),
``floors`` (the floors' table), ``pairs`` (the probabilities of improvement) and ``planner`` (the agents against
the planner: each task's measures beside the expert's and the floors', and the ratios to the expert's).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FILES = ("docs/results/README.md", "README.md")
BLOCK = re.compile(r"(<!-- report: (\S+)((?: \w+)+) -->\n)(.*?)(<!-- /report -->)", re.S)
#: Each part's table by the first cells of its header.
HEADERS = {"rows": "| algo |", "floors": "| floor |", "pairs": "| a | b |"}
PARTS = (*HEADERS, "planner")
#: An IQM and its interval quoted with a link to its report, within a few characters (a footnote mark between).
QUOTED = re.compile(r"(\d\.\d\d) (\[\d\.\d\d, \d\.\d\d\])[^|\[]{0,8}\[report\]\(([^)\s]+)\)")


def tables(text: str) -> list[list[str]]:
    """The Markdown tables of ``text``: each a list of its lines."""
    out, current = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            current.append(line)
        elif current:
            out.append(current)
            current = []
    if current:
        out.append(current)
    return out


def part(report: str, name: str, where: str) -> str:
    """The part ``name`` of the report's text ``report``; a ValueError naming ``where`` if it has none."""
    if name == "planner":
        section = report.partition("## Against the planner\n")[2]
        if not section:
            raise ValueError(f"{where}: the report has no 'against the planner' section")
        kept = []
        for line in section.splitlines():
            if line.startswith(("## ", "![")):  # the next section, or the figures
                break
            kept.append(line)
        return "\n".join(kept).strip()
    if name not in HEADERS:
        raise ValueError(f"{where}: part {name!r} is not one of {', '.join(PARTS)}")
    found = [t for t in tables(report) if t[0].startswith(HEADERS[name])]
    if not found:
        raise ValueError(f"{where}: the report has no {name} table")
    return "\n".join(found[0])


def filled(path: Path) -> str:
    """The text of ``path`` with every block's copy made again from its report."""
    text = path.read_text()

    def copy(m: re.Match) -> str:
        report_path = path.parent / m.group(2)
        where = f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}: block {m.group(2)}"
        if not report_path.is_file():
            raise ValueError(f"{where}: no such report")
        report = report_path.read_text()
        body = "\n\n".join(part(report, name, where) for name in m.group(3).split())
        return f"{m.group(1)}{body}\n{m.group(5)}"

    return BLOCK.sub(copy, text)


def misquoted(path: Path) -> list[str]:
    """The IQMs quoted in ``path`` (:data:`QUOTED`) that no row of their linked report holds, each as
    ``"<IQM> <interval> (<report>)"``."""
    wrong = []
    for m in QUOTED.finditer(path.read_text()):
        report = path.parent / m.group(3)
        rows = report.read_text() if report.is_file() else ""
        if f"| {m.group(1)} | {m.group(2)} |" not in rows:
            wrong.append(f"{m.group(1)} {m.group(2)} ({m.group(3)})")
    return wrong


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("files", nargs="*", default=[str(ROOT / f) for f in FILES], help="Markdown files with blocks")
    p.add_argument("--check", action="store_true", help="change nothing; exit 1 where a block is not its report's")
    args = p.parse_args(argv)
    stale = []
    for name in args.files:
        path = Path(name).resolve()
        for quote in misquoted(path):
            stale.append(f"{path}: {quote} is no row of its report")
        new = filled(path)
        if new != path.read_text():
            stale.append(f"{path}: blocks")
            if not args.check:
                path.write_text(new)
    misquotes = [s for s in stale if not s.endswith(": blocks")]
    if misquotes or (args.check and stale):
        print(
            "not their reports' (run python scripts/results_tables.py for blocks):\n  " + "\n  ".join(stale),
            file=sys.stderr,
        )
        return 1
    for s in stale:
        print(f"rewrote {s}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as err:  # a block that names no report, or a part its report lacks
        sys.exit(f"results_tables: {err}")
