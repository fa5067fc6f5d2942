"""Training throughput: environment steps per second of PPO (1 and 2 workers), SAC and TQC on each task, and
the share of the time spent in the environment, written into BENCHMARKS.md.

python scripts/bench_train.py [--steps 6000] [--out BENCHMARKS.md]
python scripts/bench_train.py --short-episodes [--steps 6000] [--episode-steps 10] [--scene-pool 200]

Each run trains one agent at its ``baselines/hyperparams/<algo>.yml`` settings for ``--steps`` steps (SAC
and TQC after their ``learning_starts``, so that their gradient steps count), one run at a time, one
PyTorch thread. The environment's share is the time inside the vectorised env's ``step`` (for
SubprocVecEnv, the main process's wait on its workers) over the run's wall time.

``--short-episodes`` times instead the end of a learned run: PPO on the newest GraspDense at its shipped
settings, at the start of a run (episodes as long as an untrained agent's) and with every episode cut at
``--episode-steps`` steps (a Gymnasium ``TimeLimit``), as short as a trained agent's, so that resets weigh
as they do once the agent succeeds within a few steps; without and with a training scene pool
(``scene_pool``). Each setting is timed twice, alternated, and the runs' ratios to the start are reported.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym
import torch
from fm2gym.baselines import config
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnvWrapper, VecNormalize

import fm2gym  # noqa: F401 - registers the ids

sys.path.insert(0, str(Path(__file__).parent))
from bench_fm2 import machine, write  # noqa: E402 - the shared BENCHMARKS.md header and section writer

BEGIN, END = "<!-- bench_train:begin -->", "<!-- bench_train:end -->"
TASKS = ("fm2gym/ApproachDense-v1", "fm2gym/GraspDense-v1", "fm2gym/ApproachGraspDense-v1")
RUNS = (("ppo", 1), ("ppo", 2), ("sac", 1), ("tqc", 1))  # (algo, worker processes; 1: in the main process)
SHORT_BEGIN, SHORT_END = "<!-- bench_train_short:begin -->", "<!-- bench_train_short:end -->"
SHORT_TASK = "fm2gym/GraspDense-v2"


class TimedVecEnv(VecEnvWrapper):
    """Accumulates the seconds spent stepping the wrapped VecEnv."""

    def __init__(self, venv):
        super().__init__(venv)
        self.seconds = 0.0

    def reset(self):
        return self.venv.reset()

    def step_async(self, actions):
        self._t0 = time.perf_counter()
        self.venv.step_async(actions)

    def step_wait(self):
        out = self.venv.step_wait()
        self.seconds += time.perf_counter() - self._t0
        return out


def run(
    algo: str, env_id: str, workers: int, steps: int, episode_steps: int | None = None, scene_pool: int = 0
) -> dict:
    """One timed training run: steps/s and the env's share of the wall time; ``episode_steps`` cuts every
    episode at that many steps, ``scene_pool`` trains on that many fixed scenes (made before the timing)."""
    cls = config.algorithm(algo)
    params = config.read_hyperparams(algo, env_id)
    kwargs = config.model_kwargs(params)
    n_envs = workers if workers > 1 else int(params.get("n_envs", 1))
    vec = make_vec_env(
        f"fm2gym:{env_id}" if workers > 1 else env_id,
        n_envs=n_envs,
        seed=0,
        env_kwargs={"object": "random", "scene_pool": scene_pool},
        vec_env_cls=SubprocVecEnv if workers > 1 else None,
        wrapper_class=gym.wrappers.TimeLimit if episode_steps else None,
        wrapper_kwargs={"max_episode_steps": episode_steps} if episode_steps else None,
    )
    if scene_pool:  # the pool's one-off planning is not what a run's hours go on
        assert workers == 1, "a pool is filled in this process: one worker"
        for e in vec.envs:
            e.unwrapped.scene_pool.fill()
    timed = TimedVecEnv(vec)
    env = VecNormalize(timed, gamma=kwargs.get("gamma", 0.99)) if config.normalize_kwargs(params) is not None else timed
    model = cls(env=env, seed=0, verbose=0, **kwargs)
    warm = int(kwargs.get("learning_starts", 0))
    if warm:
        model.learn(warm)  # the random steps before learning: not what a run spends its hours on
        timed.seconds = 0.0
    start, before = time.perf_counter(), model.num_timesteps
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - start
    done = model.num_timesteps - before  # whole rollouts: PPO's 4 x 512 steps make 6144 of --steps 6000
    env.close()
    return {"steps_per_s": done / wall, "env_share": timed.seconds / wall, "n_envs": n_envs}


def short_episodes(steps: int, episode_steps: int, pool: int) -> list[str]:
    """The section on the end of a learned run: PPO's steps/s with full and cut episodes, with and without a
    scene pool, each setting twice, alternated, as markdown lines."""
    settings = (
        ("start of a run (the id's episodes)", None, 0),
        (f"end of a learned run ({episode_steps}-step episodes)", episode_steps, 0),
        (f"end of a learned run ({episode_steps}-step episodes), scene_pool={pool}", episode_steps, pool),
    )
    rates: dict[str, list[float]] = {name: [] for name, _, _ in settings}
    shares: dict[str, list[float]] = {name: [] for name, _, _ in settings}
    for _ in range(2):
        for name, cut, scenes in settings:
            r = run("ppo", SHORT_TASK, 1, steps, episode_steps=cut, scene_pool=scenes)
            rates[name].append(r["steps_per_s"])
            shares[name].append(r["env_share"])
            print(name, r, flush=True)
    start = statistics.mean(rates[settings[0][0]])
    lines = [
        SHORT_BEGIN,
        "## Training throughput at the end of a learned run (`scripts/bench_train.py --short-episodes`)",
        "",
        f"PPO on {SHORT_TASK} at its shipped settings (4 envs in the main process, FM2 features, "
        f'`object="random"`), {steps} steps a run, each setting run twice, alternated; {machine()}. A trained '
        f"agent succeeds within about {episode_steps} steps, so its runs reset every {episode_steps} steps: "
        "here every episode is cut there (a `TimeLimit`). The scene pool is made before the timing.",
        "",
        "| setting | steps/s (each run) | time in the env | ratio to the start |",
        "|---|---|---:|---:|",
    ]
    for name, _, _ in settings:
        mean = statistics.mean(rates[name])
        share = 100 * statistics.mean(shares[name])
        lines.append(f"| {name} | {', '.join(f'{r:.0f}' for r in rates[name])} | {share:.0f}% | {mean / start:.2f} |")
    return [*lines, "", SHORT_END]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    parser.add_argument("--short-episodes", action="store_true", help="time the end of a learned run instead")
    parser.add_argument("--episode-steps", type=int, default=10, help="the cut episodes' length")
    parser.add_argument("--scene-pool", type=int, default=200, help="the pool's scenes in the pooled setting")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.short_episodes:
        section = short_episodes(args.steps, args.episode_steps, args.scene_pool)
        write(args.out, "\n".join(section), SHORT_BEGIN, SHORT_END)
        return
    lines = [
        BEGIN,
        "## Training throughput (`scripts/bench_train.py`)",
        "",
        f"{args.steps} steps per run at the shipped hyperparameters (`baselines/hyperparams/`), one run at a time, "
        f'one PyTorch thread, `object="random"`; {machine()}.',
        "",
        "| algo | workers | envs | task | steps/s | time in the env |",
        "|---|---:|---:|---|---:|---:|",
    ]
    for env_id in TASKS:
        for algo, workers in RUNS:
            r = run(algo, env_id, workers, args.steps)
            share = 100 * r["env_share"]
            lines.append(f"| {algo} | {workers} | {r['n_envs']} | {env_id} | {r['steps_per_s']:.0f} | {share:.0f}% |")
            print(lines[-1], flush=True)
    lines += ["", END]
    write(args.out, "\n".join(lines), BEGIN, END)


if __name__ == "__main__":
    main()
