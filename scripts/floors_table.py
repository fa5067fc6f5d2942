"""The floors table of docs/results/floors/: the zero, random and best-constant actions and the FM2 expert on
the held-out seeds of each newest id, one ``evaluate`` run per id (a ``Dense`` twin has its id's success:
the same task, success test and floors; only its reward differs).

    python scripts/floors_table.py [--episodes 100] [--ids fm2gym/Grasp-v2 ...] [--per-object fm2gym/ApproachGrasp-v3]

Each id's run goes to ``docs/results/floors/<id>/`` (results.json, results.md) and is skipped when its
results are there; ``--per-object`` ids get the expert's success per object kind too. The table
(``docs/results/floors/README.md``) is written from whatever results exist.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "floors"
HELD_OUT_SEED = 200_000
IDS = (
    "fm2gym/Grasp-v2",
    "fm2gym/Approach-v2",
    "fm2gym/ApproachGrasp-v3",
    "fm2gym/FiveFingerGrasp-v2",
    "fm2gym/FiveFingerApproach-v2",
    "fm2gym/FiveFingerApproachGrasp-v3",
)
AGENTS = ("zero", "random", "constant", "expert")
OBJECTS = ("box", "cylinder", "sphere")


def run(env_id: str, episodes: int, obj: str = "random", agents=AGENTS) -> Path:
    """``evaluate`` of ``agents`` on ``env_id`` (held-out seeds), unless its results exist."""
    from fm2gym.baselines import evaluate

    out = OUT / env_id.split("/")[-1] / ("" if obj == "random" else obj)
    if not (out / "results.json").is_file():
        argv = ["--env", env_id, "--episodes", str(episodes), "--seed", str(HELD_OUT_SEED), "--object", obj]
        evaluate.main(argv + [a for agent in agents for a in ("--agent", agent)] + ["--out", str(out)])
    return out


def table() -> str:
    """The floors table from the results under :data:`OUT`."""
    lines = [
        "# Floors: what a trivial policy achieves on each newest id",
        "",
        f"Success on the held-out seeds {HELD_OUT_SEED}.. (object drawn per episode; the expert per object where",
        "listed), with its 95% Wilson interval. `constant`: the best of `fm2gym.baselines.floors.constant_grid`,",
        "chosen on the tuning seeds 300000-300019 (its action: per finger gamma, beta, alpha rates, after the",
        "palm's three where the palm moves). Made by `python scripts/floors_table.py`.",
        "",
        "| id (and its Dense twin) | episodes | zero | random | best constant | its action | expert | by object |",
        "|---|---:|---|---|---|---|---|---|",
    ]
    for folder in sorted(p for p in OUT.iterdir() if (p / "results.json").is_file()):
        res = json.loads((folder / "results.json").read_text())
        agents = res["agents"]

        def cell(name, agents=agents):
            s = agents[name]["summary"]
            return f"{s['success_rate']:.2f} [{s['success_ci95'][0]:.2f}, {s['success_ci95'][1]:.2f}]"

        action = agents["constant"]["constant_choice"]["action"]
        moves_palm = agents["constant"]["task"] != "grasp"
        per_object = []
        for obj in OBJECTS:
            f = folder / obj / "results.json"
            if f.is_file():
                e = json.loads(f.read_text())["agents"]["expert"]["summary"]
                per_object.append(f"{obj} {e['successes']}/{e['episodes']}")
        n = agents["expert"]["summary"]["episodes"]
        lines.append(
            f"| `{res['env_id']}` | {n} | {cell('zero')} | {cell('random')} | {cell('constant')} | "
            f"{_short(action, moves_palm)} | {cell('expert')} | {', '.join(per_object) or '-'} |"
        )
    return "\n".join(lines) + "\n"


def _short(action: list[float], moves_palm: bool) -> str:
    """An action of the grid by its parts: the palm's rates, then one finger's (all fingers share them)."""
    if moves_palm:
        return f"palm {tuple(action[:3])}, fingers {tuple(action[3:6])}"
    return f"fingers {tuple(action[:3])}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=100, help="held-out episodes per agent")
    p.add_argument("--ids", nargs="*", default=list(IDS), help="the ids to run")
    p.add_argument("--per-object", nargs="*", default=[], help="ids whose expert runs per object too")
    args = p.parse_args(argv)
    import fm2gym  # noqa: F401 - registers the ids

    for env_id in args.ids:
        run(env_id, args.episodes)
    for env_id in args.per_object:
        for obj in OBJECTS:
            run(env_id, args.episodes, obj, agents=("expert",))
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "README.md").write_text(table())
    print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
