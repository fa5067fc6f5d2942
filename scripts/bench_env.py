"""Environment speed, single process, random actions: steps per second per id, and reset time (which
includes the first stage of the FM2 plan and the FM2 maps), written into BENCHMARKS.md. When panda-gym is
installed, PandaPickAndPlace-v3 runs in blocks alternated with each id's, so that both see the same load on a
shared machine and the ratio holds.

Targets (issues 14 and 31): every id's step at most 1.3 x its physics alone, at least 1.2 x PandaPickAndPlace-v3 with
resets included, and a median reset at most 12 PandaPickAndPlace-v3 steps.

    python scripts/bench_env.py [--steps 2000] [--blocks 5] [--resets 20] [--out BENCHMARKS.md]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym
from fm2gym.envs import ENV_IDS
from gymnasium.envs.registration import find_highest_version, parse_env_id

from fm2gym.sim import SOLVER_ITERATIONS

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_env:begin -->", "<!-- bench_env:end -->"


def newest(env_id: str) -> str:
    """The id's highest registered version (v2 where the palm moves, Approach and ApproachGrasp; v1 otherwise)."""
    namespace, name, _ = parse_env_id(env_id)
    return f"{namespace}/{name}-v{find_highest_version(namespace, name)}"


IDS = [newest(i) for i in ENV_IDS]  # the three-finger ids


class Stepper:
    """An env stepped with random actions, block by block; only step() is timed (resets apart)."""

    def __init__(self, env_id: str, **kwargs):
        self.env = gym.make(env_id, **kwargs)
        self.env.action_space.seed(0)
        self.env.reset(seed=0)
        #: Seconds of the timed step() calls spent in fm2gym's hand robot's ``set_action`` (the command and the
        #: physics steps): the physics within the same steps, which a noisy host slows with the rest of them.
        self.in_step_physics = 0.0
        robot = getattr(self.env.unwrapped, "robot", None)
        self._set_action = getattr(robot, "set_action", None)
        if env_id.startswith("fm2gym/"):

            def set_action(action, act=self._set_action):
                t0 = time.perf_counter()
                act(action)
                self.in_step_physics += time.perf_counter() - t0

            robot.set_action = set_action

    def resets(self, n: int) -> float:
        """Median time (s) of ``n`` seeded resets."""
        times = []
        for seed in range(n):
            t0 = time.perf_counter()
            self.env.reset(seed=seed)
            times.append(time.perf_counter() - t0)
        return statistics.median(times)

    def block(self, steps: int) -> tuple[float, float]:
        """Seconds spent in ``steps`` calls of step(), and in the resets that ended episodes among them."""
        spent = resetting = 0.0
        for _ in range(steps):
            action = self.env.action_space.sample()
            t0 = time.perf_counter()
            _, _, term, trunc, _ = self.env.step(action)
            spent += time.perf_counter() - t0
            if term or trunc:
                t0 = time.perf_counter()
                self.env.reset()
                resetting += time.perf_counter() - t0
        return spent, resetting

    def physics_block(self, steps: int) -> float:
        """Seconds spent in the physics alone over ``steps`` random actions: the same world and commands as a
        step, without the observation, reward or info (fm2gym's hand robot's ``set_action``); the episodes
        are reset, untimed, at the id's time limit."""
        limit = self.env.spec.max_episode_steps
        spent = 0.0
        for i in range(steps):
            action = self.env.action_space.sample()
            t0 = time.perf_counter()
            self._set_action(action)
            spent += time.perf_counter() - t0
            if (i + 1) % limit == 0:
                self.env.reset()
        return spent


def reset_parts(env_id: str, resets: int) -> dict[str, float]:
    """Median milliseconds of each part of a reset, each part timed alone on the scene that the reset drew."""
    from fm2gym.planner import plan_pregrasp

    env = gym.make(env_id)
    u = env.unwrapped
    parts: dict[str, list[float]] = {}

    def timed(name, fn, *args):
        t0 = time.perf_counter()
        out = fn(*args)
        parts.setdefault(name, []).append(time.perf_counter() - t0)
        return out

    for seed in range(resets):
        env.reset(seed=seed)
        pre = timed("first stage of the plan (`plan_pregrasp`)", plan_pregrasp, u.scene, u.planner_config)
        parts.setdefault("... of which contacts and stand-off", []).append(pre.timings["contacts"])
        parts.setdefault("... of which the approach's two FM2 waves", []).append(pre.timings.get("approach_waves", 0))
        parts.setdefault("... of which the approach's laws", []).append(pre.timings.get("approach_laws", 0))
        timed("FM2 feature maps (fingertip waves, gradients)", u._feature_fields, pre)
        # The waves' own cost, approach and fingertips: each velocity map (its distance transform) and arrival
        # time (scikit-fmm's march), as the waves timed them.
        waves = [pre.waves] + [w.waves for w in pre.grasp_waves or []]
        marches = sum(w.timings["velocity_map"] + w.timings["arrival_time"] for w in waves)
        name = "the FM2 waves alone in the two above (velocity maps, arrival times)"
        parts.setdefault(name, []).append(marches)
        start = u._task.start(u._episode_context(pre))
        timed("physics: swap the bodies, place the hand", u.robot.reset, u.scene, pre.palm_rotation, *start)
        timed("first observation and info", lambda: u._info(u._observation()))  # noqa: B023 - called at once
    env.close()
    return {name: statistics.median(v) * 1000 for name, v in parts.items()}


def solver_cost(steps: int, rounds: int = 2, iterations=(50, 100)) -> list[tuple[int, list[float]]]:
    """Grasp-v1's steps per second (random actions) at each number of Bullet solver iterations per physics
    step, the settings alternated ``rounds`` times so that they see the same load."""
    import fm2gym.sim

    default = fm2gym.sim.SOLVER_ITERATIONS
    rates = {n: [] for n in iterations}
    try:
        for _ in range(rounds):
            for n in iterations:
                fm2gym.sim.SOLVER_ITERATIONS = n  # read when the simulation is made, in gym.make
                env = Stepper("fm2gym/Grasp-v1")
                rates[n].append(steps / env.block(steps)[0])
                env.env.close()
    finally:
        fm2gym.sim.SOLVER_ITERATIONS = default
    return list(rates.items())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--blocks", type=int, default=5, help="alternated blocks per id, --steps in all")
    parser.add_argument("--resets", type=int, default=20)
    parser.add_argument("--scene-pool", type=int, default=20, help="the pooled env's pool size")
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    if args.scene_pool < 1:
        parser.error(f"--scene-pool must be at least 1 scene, got {args.scene_pool}")
    try:
        import panda_gym  # noqa: F401

        panda = Stepper("PandaPickAndPlace-v3")
    except ImportError:
        panda = None
    per_block = max(1, args.steps // args.blocks)
    results, panda_rates, panda_steps = [], [], []
    for env_id in IDS:
        for features in ("fm2", "none"):
            env = Stepper(env_id, features=features)
            reset = env.resets(args.resets)
            # The same id with a training scene pool, every scene made before the timing.
            pool_env = Stepper(env_id, features=features, scene_pool=args.scene_pool)
            pool_env.env.unwrapped.scene_pool.fill()
            pooled = pool_env.resets(args.resets)
            ours = physics = with_resets = 0.0
            ratios, pool_ratios, panda_step = [], [], []
            for _ in range(args.blocks):
                t, t_reset = env.block(per_block)
                ours, with_resets = ours + t, with_resets + t + t_reset
                physics += env.physics_block(per_block)
                pt, pt_reset = pool_env.block(per_block)
                if panda is not None:
                    p_step, p_reset = panda.block(per_block)
                    panda_rates.append(per_block / (p_step + p_reset))
                    panda_step.append(p_step / per_block)
                    ratios.append((p_step + p_reset) / (t + t_reset))
                    p_step, p_reset = panda.block(per_block)
                    pool_ratios.append((p_step + p_reset) / (pt + pt_reset))
            env.env.close()
            pool_env.env.close()
            panda_steps.extend(panda_step)
            n = per_block * args.blocks
            ratio = statistics.median(ratios) if ratios else None
            in_panda_steps = reset / statistics.median(panda_step) if panda_step else None
            within = ours / env.in_step_physics
            results.append(
                (
                    env_id,
                    features,
                    n / ours,
                    n / physics,
                    ours / physics,
                    within,
                    n / with_resets,
                    ratio,
                    reset,
                    in_panda_steps,
                    pooled,
                    pooled / statistics.median(panda_step) if panda_step else None,
                    statistics.median(pool_ratios) if pool_ratios else None,
                )
            )
            print(results[-1], flush=True)
    rows = [
        f"| {env_id} | {features} | {rate:,.0f} | {bare:,.0f} | {over:.2f} | {within:.2f} | {rate_r:,.0f} | "
        f"{f'{ratio:.2f}' if ratio else '-'} | {reset * 1000:.0f} | {f'{k:.0f}' if k else '-'} | "
        f"{pooled * 1000:.1f} | {f'{kp:.1f}' if kp else '-'} | {f'{pr:.2f}' if pr else '-'} |"
        for env_id, features, rate, bare, over, within, rate_r, ratio, reset, k, pooled, kp, pr in results
    ]
    if panda is not None:
        rows.append(
            "| PandaPickAndPlace-v3 (panda-gym 3, alternated) | - | - | - | - | - | "
            f"{statistics.median(panda_rates):,.0f} (median of its blocks) | 1.00 | - | - | - | - | - |"
        )
    else:
        rows.append(
            "| PandaPickAndPlace-v3 | - | - | - | - | - | not installed (`pip install -e '.[bench]'`) | - | - | - | - "
            "| - | - |"
        )
    split = (newest("fm2gym/Grasp-v1"), newest("fm2gym/ApproachGrasp-v1"))
    parts = {env_id: reset_parts(env_id, args.resets) for env_id in split}
    print(parts, flush=True)
    solver = solver_cost(per_block * args.blocks)
    print(solver, flush=True)
    lines = [
        BEGIN,
        "## Environment speed (`scripts/bench_env.py`)",
        "",
        f"Single process, random actions: {per_block * args.blocks} steps per id in {args.blocks} blocks, each "
        "followed by a block of the same env's physics alone (its hand robot's `set_action`: the command and "
        "the physics steps, no observation, reward or info) and a block of PandaPickAndPlace-v3. Steps/s: "
        "step() alone; step / its own physics: step()'s time over the time its own command and physics steps "
        "took within it (the same steps, so a host that slows down slows both); with resets: the episodes' "
        "resets within the blocks counted too; the ratio to "
        "PandaPickAndPlace-v3 (resets included for both) is the median of the blocks' ratios. Reset: the median "
        f"of {args.resets} seeded resets, also in PandaPickAndPlace-v3 steps (the median of its step times in "
        f"the same run); with a scene pool: the same id made with `scene_pool={args.scene_pool}` (every scene of "
        f"the pool made beforehand), its {args.resets} seeded resets' median, and its blocks (random actions, "
        f"resets included) alternated with blocks of PandaPickAndPlace-v3 of their own. {machine()}. "
        "Targets (issues 14, 31): a step at most 1.3 x its physics, at least 1.2 x "
        "PandaPickAndPlace-v3 with resets, a reset at most 12 of its steps.",
        "",
        "| id | features | steps / s | physics only, steps / s | step / physics (time) | step / its own physics "
        "| steps / s with resets | ratio to PandaPickAndPlace-v3, with resets | median reset (ms) "
        "| reset in Panda steps | median reset, scene pool (ms) | pooled reset in Panda steps "
        "| ratio to PandaPickAndPlace-v3 with resets, scene pool |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
        f"Where a reset's time goes, with FM2 features (ms, median of {args.resets} seeds, each part timed alone"
        + (", and in PandaPickAndPlace-v3 steps: the median of its step times in the run" if panda_steps else "")
        + "):",
        "",
        "| part | " + " | ".join(split) + " |",
        "|---|" + "---:|" * len(split),
        *(
            f"| {name} | "
            + " | ".join(
                f"{parts[env_id][name]:.1f}"
                + (f" ({parts[env_id][name] / 1000 / statistics.median(panda_steps):.1f})" if panda_steps else "")
                for env_id in split
            )
            + " |"
            for name in parts[split[0]]
        ),
        "",
        f"The physics' cost: Grasp-v1 (FM2 features, random actions, {per_block * args.blocks} steps a round) at "
        "each number of Bullet solver iterations per physics step, alternated over two rounds "
        f"(fm2gym uses {SOLVER_ITERATIONS}; at 50 the last finger's flexion joint oscillates, `fm2gym/sim.py`):",
        "",
        "| solver iterations | steps / s (each round) |",
        "|---:|---|",
        *(f"| {n} | {', '.join(f'{r:,.0f}' for r in rates)} |" for n, rates in solver),
        "",
        END,
    ]
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
