"""The ``fm2gym`` command line.

- ``fm2gym demo [--out DIR]``: every figure of the project.
- ``fm2gym figures {fm2,hand,layouts} [--out DIR]``: one family of figures.
- ``fm2gym plan [--object box] [--seed 3] [--clutter 0] [--layout table] [--hand three_finger] [--paper-route]
  [--out DIR]``:
  plan one grasp, draw the paper's Figs. 5-10 and write its metrics as JSON.
- ``fm2gym expert [--env fm2gym/ApproachGrasp-v3] [--object random] [--episodes 20] [--out DIR]``: run the
  FM2 expert on seeded episodes in physics, print its success rate and metrics, and write a video (GIF)
  of the first episode.
- ``fm2gym collect [--env fm2gym/ApproachGrasp-v3] [--episodes 100] [--out DIR] [--object random]
  [--features fm2] [--seed 0] [--successful-only] [--dataset-id ID]``: record FM2-expert episodes as a local
  Minari dataset (needs the ``demos`` extra), print its folder and the expert's success rate.
- ``fm2gym sweep FILE [--out DIR] [--max-concurrent N] [--address ADDR] [--reps N]``: a grid of training
  runs as Ray Tune trials, each evaluated on held-out seeds, finished trials skipped (needs the ``sweep``
  extra; :mod:`fm2gym.baselines.sweep`), then its report.
- ``fm2gym report DIR [DIR ...] [--out OUT] [--reps N]``: a sweep's (or several pooled sweeps') IQM and intervals,
  performance profile and learning curves with rliable (:mod:`fm2gym.baselines.report`).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from fm2gym.help_format import HelpFormatter

FIGURES = {
    "fm2": ("fm2_2d", "fm2_3d"),
    "hand": ("hand_stick", "hand_workspaces"),
    "layouts": ("layout_routes",),
}
OBJECTS = ("box", "cylinder", "sphere", "random")


def _check_out(parser: argparse.ArgumentParser, out: Path | None) -> None:
    """Refuse, before any work, an ``--out`` the command could not write into: an existing file, a path through a
    file or a broken link, or a folder this user may not write in (the nearest one that exists)."""
    if out is None:
        return
    if out.exists() and not out.is_dir():
        parser.error(f"--out {str(out)!r} is an existing file, not a folder to write into")
    probe = out.absolute()
    while not os.path.lexists(probe):
        probe = probe.parent
    if not probe.is_dir():
        what = "a broken link" if probe.is_symlink() and not probe.exists() else "a file"
        parser.error(f"--out {str(out)!r} cannot be made: {str(probe)!r} is {what}, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        parser.error(f"--out {str(out)!r} is not writable: this user may not write in {str(probe)!r}")


def _check_env(parser: argparse.ArgumentParser, env_id: str) -> None:
    """Refuse an ``--env`` that is not a registered fm2gym environment (one the FM2 expert can drive), by name."""
    import gymnasium as gym

    import fm2gym  # noqa: F401 - registers the ids
    from fm2gym.demos import is_fm2gym_env

    ids = ", ".join(i for i in gym.registry if i.startswith("fm2gym/"))
    if env_id not in gym.registry:
        parser.error(f"--env must be a registered environment id, one of {ids}; got {env_id!r}")
    if not is_fm2gym_env(env_id):
        entry = gym.spec(env_id).entry_point
        parser.error(
            f"--env {env_id!r} is not an fm2gym environment (its entry point is {entry!r}), and the FM2 expert "
            f"drives fm2gym's only: one of {ids}"
        )


def _check_seed(parser: argparse.ArgumentParser, seed: int) -> None:
    if seed < 0:
        parser.error(f"--seed must be a non-negative whole number (NumPy and Gymnasium seeds), got {seed}")


def _figures(names, out: Path) -> list[Path]:
    from fm2gym import figures

    return [getattr(figures, fn)(out) for name in names for fn in FIGURES[name]]


def _plan(
    kind: str,
    seed: int,
    clutter: int,
    out: Path,
    hand: str = "three_finger",
    layout: str = "table",
    paper_route: bool = False,
) -> list[Path]:
    from fm2gym.hand import resolve_hand
    from fm2gym.plan_figures import write_plan_figures
    from fm2gym.planner import PlannerConfig, plan_grasp
    from fm2gym.scene import sample_scene

    spec = resolve_hand(hand)
    cfg = PlannerConfig.paper_route() if paper_route else PlannerConfig()
    plan = plan_grasp(sample_scene(seed, kind, clutter=clutter, hand=spec, layout=layout), cfg)
    m = plan.metrics
    where = f"{hand} hand" + ("" if layout == "table" else f", {layout}") + (", paper route" if paper_route else "")
    print(
        f"planned {kind} seed {seed} ({where}): success {bool(m['success'])}, {m['steps']:.0f} steps, "
        f"palm path {m['palm_length']:.3f} m, sharpest turn {m['max_turn_deg']:.0f} deg, "
        f"min clearance {m['approach_min_clearance'] * 1000:.1f} mm, stop ({m['stop']}) "
        f"{m['stop_error_mm']:.2g} mm from the pre-grasp pose, "
        f"contact error {m['contact_error_max'] * 1000:.2f} mm, epsilon {m['epsilon']:.3f}, "
        f"planning {m['time_total'] * 1000:.0f} ms",
        file=sys.stderr,
    )
    return write_plan_figures(plan, out)


def _expert(env_id: str, obj: str, episodes: int, out: Path) -> list[Path]:
    import gymnasium as gym
    import imageio.v2 as imageio
    import numpy as np
    from tqdm.auto import tqdm

    import fm2gym  # noqa: F401 - registers the ids
    from fm2gym.expert import FM2Expert, run_episode

    env = gym.make(
        env_id,
        object=obj,
        render_mode="rgb_array",
        render_width=320,
        render_height=240,
        camera_distance=0.35,
        camera_pitch=-25.0,
    )
    expert = FM2Expert(env)
    frames, results = [], []
    # A bar on a terminal (none in logs): the episodes take about a second each.
    with tqdm(range(episodes), desc=f"FM2 expert on {env_id}", unit="episode", disable=None) as bar:
        for seed in bar:
            info, steps, ret, shots = run_episode(env, expert, seed, render_every=3 if seed == 0 else 0)
            frames += shots
            results.append((bool(info["is_success"]), steps, ret, env.unwrapped.scene.object.kind))
            bar.set_postfix(success=f"{sum(r[0] for r in results)}/{len(results)}")
    env.close()
    wins = sum(r[0] for r in results)
    print(
        f"FM2 expert on {env_id} ({obj}): {wins}/{episodes} successful ({100 * wins / episodes:.0f}%), "
        f"mean length {np.mean([r[1] for r in results]):.0f} steps, mean return {np.mean([r[2] for r in results]):.1f}",
        file=sys.stderr,
    )
    for kind in sorted({r[3] for r in results}):
        mine = [r for r in results if r[3] == kind]
        print(f"  {kind}: {sum(r[0] for r in mine)}/{len(mine)}", file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    video = out / "expert_episode0.gif"
    imageio.mimsave(video, frames, duration=0.06, loop=0)
    return [video]


def _collect(args, parser) -> list[Path]:
    from fm2gym import demos

    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    _check_seed(parser, args.seed)
    _check_env(parser, args.env)
    dataset_id = args.dataset_id or demos.default_dataset_id(args.env)
    try:
        path = demos.dataset_path(dataset_id, args.out)
    except ValueError as err:
        parser.error(f"--dataset-id: {err}")
    if path.exists():
        parser.error(f"a dataset already exists at {path}; pass another --dataset-id or --out")
    path = demos.collect(
        args.env,
        args.episodes,
        args.out,
        dataset_id=dataset_id,
        seed=args.seed,
        successful_only=args.successful_only,
        env_kwargs={"object": args.object, "features": args.features},
    )
    info = demos.collection_info(demos.load(dataset_id, args.out))
    print(
        f"FM2 expert on {args.env} ({args.object}): {info['successes']}/{info['attempts']} successful "
        f"({100 * info['success_rate']:.0f}%), {info['episodes']} episodes in dataset {dataset_id}",
        file=sys.stderr,
    )
    return [path]


def main(argv: Sequence[str] | None = None) -> int:
    from fm2gym.hand import HANDS  # NumPy only
    from fm2gym.layouts import LAYOUTS  # NumPy only

    fmt = HelpFormatter
    parser = argparse.ArgumentParser(
        prog="fm2gym", description="FM2 precision-grasp benchmark tools", formatter_class=fmt
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="make every figure of the project into --out", formatter_class=fmt)
    demo.add_argument("--out", type=Path, default=Path("runs/demo"), help="folder to write into")
    fig = sub.add_parser("figures", help="make one family of figures", formatter_class=fmt)
    fig.add_argument(
        "which", choices=sorted(FIGURES), help="the family: the FM2 core's, the hand's or the layouts' routes"
    )
    fig.add_argument("--out", type=Path, default=Path("runs/figures"), help="folder to write into")
    plan = sub.add_parser("plan", help="plan one grasp and draw the paper's Figs. 5-10", formatter_class=fmt)
    plan.add_argument("--object", choices=OBJECTS, default="box", help="the object to grasp")
    plan.add_argument("--seed", type=int, default=3, help="the scene's seed")
    plan.add_argument("--clutter", type=int, default=0, help="obstacles on the table (at most 20)")
    plan.add_argument("--layout", choices=LAYOUTS, default="table", help="the solids around the object")
    plan.add_argument("--hand", choices=tuple(HANDS), default="three_finger", help="the hand that grasps")
    plan.add_argument(
        "--paper-route",
        action="store_true",
        help="the palm's route as the paper draws it: turns bounded, the stop read on the grey level, the laws' map "
        "from the scene's solids "
        "(PlannerConfig.paper_route())",
    )
    plan.add_argument("--out", type=Path, default=Path("runs/plan"), help="folder for the figures and metrics.json")
    from fm2gym.baselines.report import BAND_REPS, REPS  # NumPy only

    reps_help = (
        "bootstrap resamples of the rows' 95%% intervals (rliable's default, about 15 s a row here; "
        f"the pairs and bands take at most {BAND_REPS:,})"
    )
    sw = sub.add_parser(
        "sweep", help="run a grid of training runs as Ray Tune trials, then report them", formatter_class=fmt
    )
    sw.add_argument("file", type=Path, help="the sweep's YAML file (see fm2gym.baselines.sweep)")
    sw.add_argument("--out", type=Path, default=Path("runs/sweeps"), help="the sweep's folder is OUT/<name>")
    sw.add_argument("--max-concurrent", type=int, default=None, help="trials at once (default: the cores)")
    sw.add_argument("--address", default=None, help="an existing Ray cluster's address (default: a local Ray)")
    sw.add_argument("--reps", type=int, default=REPS, help=reps_help)
    rep = sub.add_parser("report", help="aggregate a sweep's trials with rliable", formatter_class=fmt)
    rep.add_argument("sweep_dir", type=Path, nargs="+", help="the sweep's folder (OUT/<name>), or several to pool")
    rep.add_argument("--out", type=Path, default=None, help="where pooled sweeps' report goes (default: the folder)")
    rep.add_argument("--reps", type=int, default=REPS, help=reps_help)
    exp = sub.add_parser("expert", help="run the FM2 expert in physics and write a video", formatter_class=fmt)
    exp.add_argument("--env", default="fm2gym/ApproachGrasp-v3", help="a registered fm2gym id")
    exp.add_argument("--object", choices=OBJECTS, default="random", help="the object of every episode")
    exp.add_argument("--episodes", type=int, default=20, help="episodes, seeds 0 to N-1")
    exp.add_argument("--out", type=Path, default=Path("runs/expert"), help="folder for the first episode's GIF")
    col = sub.add_parser("collect", help="record FM2-expert episodes as a local Minari dataset", formatter_class=fmt)
    col.add_argument("--env", default="fm2gym/ApproachGrasp-v3", help="a registered fm2gym id")
    col.add_argument("--episodes", type=int, default=100, help="episodes to keep")
    col.add_argument("--out", type=Path, default=Path("runs/datasets"), help="Minari storage root to write into")
    col.add_argument("--object", choices=OBJECTS, default="random", help="the object of every episode")
    col.add_argument("--features", choices=["fm2", "none"], default="fm2", help="the FM2 observation features")
    col.add_argument("--seed", type=int, default=0, help="episode i is reset with seed + i")
    col.add_argument("--successful-only", action="store_true", help="keep only the successful episodes")
    col.add_argument(
        "--dataset-id", default=None, help="namespace/name-vN (default from --env, e.g. fm2gym/grasp/expert-v1)"
    )
    args = parser.parse_args(argv)
    if getattr(args, "reps", 1) < 1:
        parser.error(f"--reps must be at least 1 (bootstrap resamples), got {args.reps}")
    _check_out(parser, getattr(args, "out", None))

    if args.command == "collect":
        paths = _collect(args, parser)
    elif args.command == "expert":
        if args.episodes < 1:
            parser.error(f"--episodes must be at least 1, got {args.episodes}")
        _check_env(parser, args.env)
        paths = _expert(args.env, args.object, args.episodes, args.out)
    elif args.command == "sweep":
        from fm2gym.baselines import sweep

        if args.max_concurrent is not None and args.max_concurrent < 1:
            parser.error(f"--max-concurrent must be at least 1, got {args.max_concurrent}")
        try:
            folder = sweep.run_sweep(args.file, args.out, args.max_concurrent, args.address, args.reps)
        except ValueError as err:
            parser.error(str(err))
        paths = [folder / "aggregate.json", folder / "report.md"]
    elif args.command == "report":
        from fm2gym.baselines import report

        try:
            paths = [report.write_report(args.sweep_dir, reps=args.reps, out=args.out)]
        except ValueError as err:
            parser.error(str(err))
    elif args.command == "plan":
        from fm2gym.scene import MAX_CLUTTER

        if not 0 <= args.clutter <= MAX_CLUTTER:
            parser.error(f"--clutter must be a number of obstacles in [0, {MAX_CLUTTER}], got {args.clutter}")
        _check_seed(parser, args.seed)
        paths = _plan(args.object, args.seed, args.clutter, args.out, args.hand, args.layout, args.paper_route)
    elif args.command == "demo":
        paths = (
            _figures(sorted(FIGURES), args.out)
            + _plan("box", 3, 0, args.out / "plan")
            + _expert("fm2gym/ApproachGrasp-v3", "random", 20, args.out / "expert")
        )
    else:
        paths = _figures([args.which], args.out)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
