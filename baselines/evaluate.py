"""Evaluate saved agents and the FM2 expert side by side on the same seeded episodes of one fm2gym id.

    python -m fm2gym.baselines.evaluate --env fm2gym/Grasp-v1 --episodes 50 \\
        --agent expert --agent random --agent runs/train/tqc_Grasp-v1_fm2_s0/model.zip \\
        --curves runs/train/tqc_Grasp-v1_fm2_s0 runs/train/tqc_Grasp-v1_none_s0 --out runs/eval/grasp

An agent is ``expert`` (:class:`fm2gym.expert.FM2Expert`), a floor (:mod:`fm2gym.baselines.floors`):
``zero``, ``random`` (uniform actions, seeded) or ``constant`` (the best constant action, chosen on tuning
seeds disjoint from every evaluation's; the choice is written to the results), an SB3
``model.zip`` written by ``train.py`` (its ``run.json`` beside it names the algorithm and the env options;
``vecnormalize.pkl`` beside it is applied when that ``run.json`` says the run normalised, and never read
otherwise), or a behaviour-cloning ``.pt`` from ``bc.py``; ``LABEL=PATH`` names it. An SB3 ``model.zip``
and its ``vecnormalize.pkl`` are unpickled (SB3's format), which can run any code: only load agents you
trust (a ``.pt`` is read with ``torch.load(weights_only=True)``). Episode ``i`` of every agent starts from
seed ``--seed + i``: the scene depends on the seed only, so agents that differ in their observations
(``features``) still face the same episodes.

Per agent: success rate with its 95% Wilson interval; the final distance of the achieved goals from the
desired ones (m); for the grasping tasks, how often a precision grasp was made at some step; episode
length (steps), palm path length (m) and turning per metre (rad/m), the fingertips' mean path length (m),
the palm's minimum clearance (m, its centre to the nearest solid), the final contact error (m) and grasp
epsilon (over the episodes that end with all three fingertips on the object), and wall time per episode
(s, resets included; for the expert, its whole plan too, made on its first action). Writes ``results.json`` and
``results.md`` into ``--out`` and, with ``--curves``, ``curves.png``: success and mean return against
timesteps from the training runs' evaluations.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
from fm2gym.baselines import config
from fm2gym.baselines.floors import TUNING_SEED, ConstantAgent, RandomAgent, ZeroAgent, choose_constant

from fm2gym.help_format import HelpFormatter
from fm2gym.metrics import path_metrics

if TYPE_CHECKING:
    from fm2gym.baselines.bc import BCPolicy
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.vec_env import VecNormalize

    from fm2gym.expert import FM2Expert


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m fm2gym.baselines.evaluate",
        description=__doc__.split("\n\n")[0],
        formatter_class=HelpFormatter,
    )
    p.add_argument("--env", required=True, help="the fm2gym id to evaluate on")
    p.add_argument(
        "--agent",
        action="append",
        default=[],
        help="expert; a floor: zero, random or constant (the best constant action of "
        "fm2gym.baselines.floors.constant_grid on the tuning seeds, written to the results); a model.zip or .pt; "
        "LABEL=PATH (repeatable; default: expert). A model.zip and the "
        "vecnormalize.pkl beside it are unpickled, which can run any code: only load agents you trust",
    )
    p.add_argument("--episodes", type=int, default=20, help="episodes per agent")
    p.add_argument(
        "--constant-episodes", type=int, default=20, help="tuning episodes per candidate of --agent constant"
    )
    p.add_argument("--seed", type=int, default=1000, help="episode i starts from seed + i")
    p.add_argument("--object", default="random", help="box, cylinder, sphere or random")
    p.add_argument("--curves", nargs="*", type=Path, default=[], help="training run directories to plot")
    p.add_argument("--out", type=Path, default=Path("runs/eval"), help="folder for results.json, results.md, PNGs")
    return p.parse_args(argv)


# --- agents ---------------------------------------------------------------------------------------------------
class NormalizedAgent:
    """An SB3 model trained under VecNormalize: its observations normalised by the saved statistics."""

    def __init__(self, model: BaseAlgorithm, vecnormalize: VecNormalize):
        self.model, self.norm = model, vecnormalize

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        return self.model.predict(self.norm.normalize_obs(observation), state, episode_start, deterministic)


#: The agents named rather than loaded: the FM2 expert and the floors (fm2gym.baselines.floors).
NAMED_AGENTS = ("expert", "random", "zero", "constant")


def agent_spec(text: str) -> tuple[str, str]:
    """``LABEL=PATH`` or ``PATH`` (labelled by its run directory) into (label, path)."""
    label, sep, path = text.partition("=")
    if not sep:
        path = label
        p = Path(path)
        label = p.parent.name if p.name == "model.zip" else p.stem
    if path.startswith("constant:"):
        try:
            [float(v) for v in path.split(":", 1)[1].split(",")]
        except ValueError:
            raise ValueError(
                f"agent {path!r}: a constant is 'constant:' and its action's comma-separated numbers"
            ) from None
        return (label if sep else "constant"), path
    if path not in NAMED_AGENTS and not Path(path).is_file():
        raise ValueError(f"agent {path!r}: expected one of {NAMED_AGENTS} or an existing model .zip / .pt file")
    return label, path


# Options that shape what an agent sees and does: they travel with it. The task, reward and object come from
# the evaluation's own --env and --object; a training scene pool stays behind (held-out seeds, new scenes).
_EPISODE_OPTIONS = ("task", "reward_type", "object", "scene_pool")


def _run_json(path: str) -> Path:
    """The run.json of a model: beside a final model.zip, one folder up from a checkpoint."""
    for folder in (Path(path).parent, Path(path).parent.parent):
        if (folder / "run.json").is_file():
            return folder / "run.json"
    raise ValueError(f"agent {path!r}: no run.json beside it (or above its checkpoints) to say its algorithm")


def agent_env_kwargs(path: str) -> dict:
    """The observation and action options an agent was trained with (features, patch size, ...), from its
    run.json or BC file; {} for the expert and random actions."""
    if path in NAMED_AGENTS or path.startswith("constant:"):
        return {}
    if path.endswith(".pt"):
        from fm2gym.baselines.bc import BCPolicy

        kwargs = BCPolicy.load(path).env_kwargs
    else:
        kwargs = json.loads(_run_json(path).read_text())["env_kwargs"]
    return {k: v for k, v in kwargs.items() if k not in _EPISODE_OPTIONS}


def load_agent(
    path: str, env: gym.Env, seed: int
) -> FM2Expert | RandomAgent | ZeroAgent | ConstantAgent | BCPolicy | NormalizedAgent | BaseAlgorithm:
    """The policy behind ``path`` (see the module docstring), ready for ``predict``."""
    if path == "expert":
        from fm2gym.expert import FM2Expert

        return FM2Expert(env)
    if path == "random":
        return RandomAgent(env.action_space, seed)
    if path == "zero":
        return ZeroAgent(env.action_space)
    if path.startswith("constant:"):  # an action given, or the one main chose
        action = [float(v) for v in path.split(":", 1)[1].split(",")]
        if len(action) != env.action_space.shape[0]:
            raise ValueError(
                f"agent {path!r}: {len(action)} numbers, this env's action has {env.action_space.shape[0]}"
            )
        return ConstantAgent(action)
    if path.endswith(".pt"):
        from fm2gym.baselines.bc import BCPolicy

        policy = BCPolicy.load(path)
        expected = sum(env.observation_space[k].shape[0] for k in ("observation", "desired_goal"))
        if policy.obs_dim != expected:
            raise ValueError(f"agent {path!r} takes {policy.obs_dim} inputs; this env's observations give {expected}")
        return policy
    run = json.loads(_run_json(path).read_text())
    # A small replay buffer: evaluation needs the policy, not the hundreds of MB a HER buffer allocates.
    # On the CPU wherever it runs: sampled actions, seeded, are then the same on every machine.
    model = config.algorithm(run["algo"]).load(path, env=_vec(env), custom_objects={"buffer_size": 1}, device="cpu")
    if not config.wrote_vecnormalize(run):  # a vecnormalize.pkl beside it is none of the run's: it is not unpickled
        return model
    norm = Path(path).with_name(Path(path).stem.replace("model", "model_vecnormalize", 1) + ".pkl")
    norm = norm if norm.is_file() else _run_json(path).parent / "vecnormalize.pkl"
    if not norm.is_file():
        raise ValueError(f"agent {path!r}: its run.json says it trained under VecNormalize, but {norm} is missing")
    from stable_baselines3.common.vec_env import VecNormalize

    vec = VecNormalize.load(str(norm), _vec(env))
    vec.training, vec.norm_reward = False, False
    return NormalizedAgent(model, vec)


def _vec(env):
    """A one-env VecEnv around ``env`` for SB3 loaders that want one (HER's buffer, VecNormalize)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: env])


def check_out_dir(option: str, folder: Path) -> None:
    """A ValueError naming ``option`` unless ``folder`` is, or can be made as, a writable folder: it is no
    file and the nearest part of its path that exists is a folder this process may write into."""
    folder = Path(folder)
    existing = next((p for p in (folder, *folder.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        where = "" if existing == folder else f": {str(existing)!r}"
        raise ValueError(f"{option} {str(folder)!r}{where} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {str(folder)!r}: {str(existing)!r} is not writable")


# --- episodes and metrics -------------------------------------------------------------------------------------
def run_agent(
    env_id: str, path: str, episodes: int, seed: int, env_kwargs: dict, deterministic: bool = True
) -> list[dict]:
    """Episodes ``seed .. seed + episodes - 1`` of the agent at ``path``; one row of metrics each. A trained
    agent acts by its policy's mean action, or, without ``deterministic``, samples its policy's actions, the
    sampling of episode ``seed + i`` seeded by that seed (PyTorch's generator). A training scene pool in
    ``env_kwargs`` (a run.json's) is left out: the episodes are the seeds' own scenes."""
    env = gym.make(env_id, **{k: v for k, v in env_kwargs.items() if k != "scene_pool"})
    policy = load_agent(path, env, seed)
    rows = []
    if not deterministic:  # only sampling needs PyTorch here (the expert's evaluations load none)
        import torch
    # Sampling reseeds PyTorch's generator per episode; the caller's state is given back after.
    try:
        with contextlib.nullcontext() if deterministic else torch.random.fork_rng(devices=[]):
            for i in range(episodes):
                start = time.perf_counter()
                obs, info = env.reset(seed=seed + i)
                if not deterministic:
                    torch.manual_seed(seed + i)
                layout = env.unwrapped.obs_layout
                palm, tips = [obs["observation"][layout["palm_position"]].copy()], [_tips(obs, layout)]
                done, steps, grasped = False, 0, False
                while not done:
                    action, _ = policy.predict(obs, deterministic=deterministic)
                    obs, _, terminated, truncated, info = env.step(action)
                    grasped = grasped or bool(info.get("grasped", False))
                    palm.append(obs["observation"][layout["palm_position"]].copy())
                    tips.append(_tips(obs, layout))
                    steps, done = steps + 1, terminated or truncated
                row = _episode_metrics(env.unwrapped, obs, np.array(palm), np.array(tips), info, steps, start)
                rows.append({"seed": seed + i, **row, "grasped": grasped})
    finally:
        env.close()
    return rows


def _tips(obs, layout: dict[str, slice]) -> np.ndarray:
    """Fingertip positions (n, 3) from the observation vector, by the env's ``obs_layout``."""
    return obs["observation"][layout["fingertips"]].reshape(-1, 3).astype(float)


def _thinned(points: np.ndarray, spacing: float = 0.002) -> np.ndarray:
    """The points at least ``spacing`` metres from the previous kept one: physics jitter is no turning."""
    kept = [points[0]]
    for p in points[1:]:
        if np.linalg.norm(p - kept[-1]) >= spacing:
            kept.append(p)
    return np.array(kept)


def _episode_metrics(env, obs, palm, tips, info, steps, start) -> dict:
    palm_m = path_metrics(palm, clearance=env.scene.signed_distance(palm))
    # Turning per metre of a palm that hardly moved (the grasp task holds it still) means nothing: NaN.
    moved = palm_m["length"] >= 0.01
    turning = path_metrics(_thinned(palm))["turning_per_metre"] if moved else float("nan")
    tip_len = np.mean([path_metrics(tips[:, f])["length"] for f in range(tips.shape[1])])
    gap = np.linalg.norm((obs["achieved_goal"] - obs["desired_goal"]).reshape(-1, 3), axis=1).mean()
    return {
        "object": env.scene.object.kind,
        "goal_distance": float(gap),
        "success": bool(info["is_success"]),
        "length": int(steps),
        "palm_length": palm_m["length"],
        "palm_turning_per_metre": turning,
        "tip_length": float(tip_len),
        "palm_min_clearance": palm_m["min_clearance"],
        "contact_error": float(info.get("contact_error", np.inf)),
        "epsilon": float(info.get("epsilon", 0.0)),
        "wall_time": time.perf_counter() - start,
    }


def summarize(rows: list[dict]) -> dict:
    """Aggregate one agent's episodes: success with a 95% Wilson interval, means of the metrics."""
    from scipy.stats import binomtest

    n, k = len(rows), sum(r["success"] for r in rows)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    touching = [r for r in rows if np.isfinite(r["contact_error"])]

    def mean(
        key: str, rs: list[dict] = rows
    ) -> float:  # NaNs left out, as np.nanmean, but no warning where all are NaN
        values = np.array([r[key] for r in rs], dtype=float)
        values = values[~np.isnan(values)]
        return float(values.mean()) if len(values) else float("nan")

    return {
        "episodes": n,
        "successes": k,
        "success_rate": k / n,
        "success_ci95": [float(ci.low), float(ci.high)],
        "grasp_rate": float(np.mean([r["grasped"] for r in rows])),
        "goal_distance": mean("goal_distance"),
        "length": mean("length"),
        "palm_length": mean("palm_length"),
        "palm_turning_per_metre": mean("palm_turning_per_metre"),
        "tip_length": mean("tip_length"),
        "palm_min_clearance": float(np.min([r["palm_min_clearance"] for r in rows])),
        "episodes_touching": len(touching),
        "contact_error": mean("contact_error", touching),
        "epsilon": mean("epsilon", touching),
        "wall_time": mean("wall_time"),
    }


def markdown(env_id: str, results: dict, seed: int) -> str:
    """The comparison as a Markdown table."""
    lines = [
        f"{env_id}, seeds {seed}..{seed + next(iter(results.values()))['summary']['episodes'] - 1}",
        "",
        "| agent | features | success (95% CI) | grasped | goal distance (mm) | length | palm path (m) "
        "| turning (rad/m) | tip path (m) | palm min clearance (mm) | contact error (mm) | epsilon | s/episode |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, r in results.items():
        s = r["summary"]
        lo, hi = s["success_ci95"]
        err = f"{1000 * s['contact_error']:.1f} ({s['episodes_touching']})" if s["episodes_touching"] else "-"
        eps = f"{s['epsilon']:.3f}" if s["episodes_touching"] else "-"
        grasped = "-" if r["task"] == "approach" else f"{100 * s['grasp_rate']:.0f}%"
        lines.append(
            f"| {label} | {r['features']} | {100 * s['success_rate']:.0f}% ({100 * lo:.0f}-{100 * hi:.0f}) "
            f"| {grasped} | {1000 * s['goal_distance']:.1f} "
            f"| {s['length']:.0f} | {s['palm_length']:.3f} | {_num(s['palm_turning_per_metre'], '.1f')} "
            f"| {s['tip_length']:.3f} | {1000 * s['palm_min_clearance']:.1f} | {err} | {eps} | {s['wall_time']:.2f} |"
        )
    lines.append("")
    lines.append(
        "goal distance: the mean distance of the achieved goals (palm or fingertips) from the desired ones at the"
        " episode's end; grasped: the episodes in which a precision grasp was made at some step (Grasp's success;"
        " ApproachGrasp's before the lift); contact error and epsilon: means over the episodes (in brackets) that"
        " end with all fingertips on the object; turning: '-' where the palm does not move"
    )
    return "\n".join(lines) + "\n"


def _num(value: float, fmt: str) -> str:
    return "-" if not np.isfinite(value) else format(value, fmt)


def plot_curves(run_dirs: list[Path], out: Path, title: str = "", expert: float | None = None) -> Path:
    """Success rate and mean return against timesteps from each run's evaluations.npz (SB3's EvalCallback),
    one line a run; ``expert``, the expert's success rate on the evaluation seeds, as a dashed line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax_r) = plt.subplots(1, 2, figsize=(10, 4))
    for run in run_dirs:
        data = np.load(run / "evaluations.npz")
        if "successes" not in data:
            raise ValueError(f"{run}: its evaluations recorded no successes")
        ax.plot(data["timesteps"], data["successes"].mean(axis=1), marker="o", label=run.name)
        ax_r.plot(data["timesteps"], data["results"].mean(axis=1), marker="o", label=run.name)
    if expert is not None:
        ax.axhline(expert, color="k", linestyle="--", linewidth=1, label="FM2 expert")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.05, 1.05)
    ax_r.set_ylabel("mean return")
    for a in (ax, ax_r):
        a.set_xlabel("timesteps")
        a.xaxis.set_major_formatter(matplotlib.ticker.EngFormatter())  # 100k, 1M: labels that do not run together
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{title} (evaluation episodes during training)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> dict:
    args = parse_args(argv)
    config.check_env_id(args.env)
    check_out_dir("--out", args.out)
    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    if args.constant_episodes < 1:
        raise ValueError(f"--constant-episodes must be at least 1, got {args.constant_episodes}")
    specs = [agent_spec(a) for a in args.agent or ["expert"]]
    labels = [label for label, _ in specs]
    tuning = range(TUNING_SEED, TUNING_SEED + args.constant_episodes)
    if (
        "constant" in (path for _, path in specs)
        and range(args.seed, args.seed + args.episodes)[:1]
        and (args.seed < tuning.stop and tuning.start < args.seed + args.episodes)
    ):
        raise ValueError(
            f"--seed {args.seed} and --episodes {args.episodes} overlap the constant's tuning seeds "
            f"{tuning.start}-{tuning.stop - 1} (--constant-episodes): evaluate it on seeds it was not chosen on"
        )
    if len(set(labels)) != len(labels):
        raise ValueError(f"two agents share a label in {labels}; name them LABEL=PATH")
    for run in args.curves:
        if not (run / "evaluations.npz").is_file():
            raise ValueError(f"--curves {str(run)!r}: no evaluations.npz in it")
    args.out.mkdir(parents=True, exist_ok=True)
    results = {}
    for label, path in specs:
        choice = None
        if path == "constant":
            choice = choose_constant(args.env, args.constant_episodes, {"object": args.object})
            path = "constant:" + ",".join(repr(v) for v in choice["action"])
        env_kwargs = {"object": args.object, **agent_env_kwargs(path)}
        rows = run_agent(args.env, path, args.episodes, args.seed, env_kwargs)
        results[label] = {"path": path, "features": env_kwargs.get("features", "fm2"), "summary": summarize(rows)}
        results[label]["task"] = gym.spec(args.env).kwargs["task"]
        results[label]["episodes"] = rows
        if choice is not None:  # which constant, chosen on which seeds
            results[label]["constant_choice"] = choice
        s = results[label]["summary"]
        print(f"{label}: {s['successes']}/{s['episodes']} successful", file=sys.stderr)
    report = {"env_id": args.env, "object": args.object, "seed": args.seed, "agents": results}
    (args.out / "results.json").write_text(json.dumps(report, indent=2))
    table = markdown(args.env, results, args.seed)
    (args.out / "results.md").write_text(table)
    print(table)
    if args.curves:
        expert = results.get("expert", {}).get("summary", {}).get("success_rate")
        print(plot_curves(args.curves, args.out / "curves.png", title=args.env, expert=expert))
    return report


if __name__ == "__main__":
    try:
        main()
    except ValueError as err:
        sys.exit(f"evaluate.py: {err}")
