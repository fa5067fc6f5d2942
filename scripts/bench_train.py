"""Training throughput: environment steps per second of PPO (1 and 2 workers), SAC and TQC on each task, and
the share of the time spent in the environment, written into BENCHMARKS.md.

python scripts/bench_train.py [--steps 6000] [--out BENCHMARKS.md]

Each run trains one agent at its ``baselines/hyperparams/<algo>.yml`` settings for ``--steps`` steps (SAC
and TQC after their ``learning_starts``, so that their gradient steps count), one run at a time, one
PyTorch thread. The environment's share is the time inside the vectorised env's ``step`` (for
SubprocVecEnv, the main process's wait on its workers) over the run's wall time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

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


def run(algo: str, env_id: str, workers: int, steps: int) -> dict:
    """One timed training run: steps/s and the env's share of the wall time."""
    cls = config.algorithm(algo)
    params = config.read_hyperparams(algo, env_id)
    kwargs = config.model_kwargs(params)
    n_envs = workers if workers > 1 else int(params.get("n_envs", 1))
    vec = make_vec_env(
        f"fm2gym:{env_id}" if workers > 1 else env_id,
        n_envs=n_envs,
        seed=0,
        env_kwargs={"object": "random"},
        vec_env_cls=SubprocVecEnv if workers > 1 else None,
    )
    timed = TimedVecEnv(vec)
    env = VecNormalize(timed, gamma=kwargs.get("gamma", 0.99)) if config.normalize_kwargs(params) is not None else timed
    model = cls(env=env, seed=0, verbose=0, **kwargs)
    warm = int(kwargs.get("learning_starts", 0))
    if warm:
        model.learn(warm)  # the random steps before learning: not what a run spends its hours on
        timed.seconds = 0.0
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - start
    env.close()
    return {"steps_per_s": steps / wall, "env_share": timed.seconds / wall, "n_envs": n_envs}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--out", type=Path, default=Path("BENCHMARKS.md"))
    args = parser.parse_args()
    torch.set_num_threads(1)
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
