"""The floors every agent is shown beside: the zero action, uniform random actions and the best constant action.

A benchmark whose task an open-loop constant solves measures little; each report shows these three on the
same held-out seeds as the agents and the expert. The best constant is chosen from :func:`constant_grid` on
the tuning seeds ``TUNING_SEED .. TUNING_SEED + n - 1``, disjoint from every evaluation seed of the project
(evaluations start at 1000 and 200000), and the choice is written with the results.

    python -m fm2gym.baselines.floors --env fm2gym/GraspDense-v1 --episodes 20

Each agent has SB3's ``predict`` (``fm2gym.expert.run_episode`` and ``evaluate`` run them).
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from fm2gym.help_format import HelpFormatter

__all__ = [
    "ZeroAgent",
    "RandomAgent",
    "ConstantAgent",
    "constant_grid",
    "choose_constant",
    "TUNING_SEED",
    "TUNING_EPISODES",
]

#: The first seed of the episodes the best constant is chosen on (none of the project's evaluations use it),
#: and how many there are by default.
TUNING_SEED, TUNING_EPISODES = 300_000, 20
#: Each finger's (gamma, beta, alpha) rates of the grid (per unit of action): hold, flex the distal joints
#: slowly to fully, curl the finger toward the palm or away, spread or gather, and open.
FINGER_RATES = (
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.1),
    (0.0, 0.0, 0.3),
    (0.0, 0.0, 1.0),
    (0.0, -0.3, 0.3),
    (0.0, -1.0, 1.0),
    (0.0, 0.3, 0.3),
    (0.0, -1.0, 0.0),
    (0.0, 1.0, 0.0),
    (1.0, 0.0, 0.3),
    (-1.0, 0.0, 0.3),
    (0.0, 0.0, -1.0),
)
#: The palm's velocities of the grid (world frame, per unit of action) for the tasks that move it: held,
#: straight down slowly, straight down.
PALM_RATES = ((0.0, 0.0, 0.0), (0.0, 0.0, -0.5), (0.0, 0.0, -1.0))


class _Agent:
    def act(self) -> np.ndarray:
        raise NotImplementedError

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        return self.act(), state


class ConstantAgent(_Agent):
    """The same action at every step, whatever it observes."""

    def __init__(self, action: Sequence[float]):
        self.action = np.asarray(action, dtype=np.float32)

    def act(self) -> np.ndarray:
        return self.action.copy()


class ZeroAgent(ConstantAgent):
    """The zero action: every target held where the episode started."""

    def __init__(self, action_space: gym.spaces.Box):
        super().__init__(np.zeros(action_space.shape, np.float32))


class RandomAgent(_Agent):
    """Uniform random actions from a seeded generator."""

    def __init__(self, action_space: gym.spaces.Box, seed: int):
        self.space, self.rng = action_space, np.random.default_rng(seed)

    def act(self) -> np.ndarray:
        return self.rng.uniform(self.space.low, self.space.high).astype(np.float32)


def constant_grid(n_fingers: int, moves_palm: bool) -> list[np.ndarray]:
    """The constant actions the best constant is chosen from: every finger at one of :data:`FINGER_RATES`
    (the same for all), and, where the palm moves, with each of :data:`PALM_RATES` before them."""
    palms = PALM_RATES if moves_palm else ((),)
    return [
        np.concatenate([palm, np.tile(rates, n_fingers)]).astype(np.float32)
        for palm, rates in itertools.product(palms, FINGER_RATES)
    ]


def scores(env: gym.Env, agent, seeds: Sequence[int]) -> tuple[float, float]:
    """The fraction of the episodes from ``seeds`` that ``agent`` ends in success, and their mean return."""
    from fm2gym.expert import run_episode

    runs = [run_episode(env, agent, seed) for seed in seeds]
    return float(np.mean([bool(r[0]["is_success"]) for r in runs])), float(np.mean([r[2] for r in runs]))


def choose_constant(env_id: str, episodes: int = TUNING_EPISODES, env_kwargs: dict | None = None) -> dict:
    """The best action of :func:`constant_grid` for ``env_id`` by success on ``episodes`` tuning episodes
    (seeds from :data:`TUNING_SEED`), ties broken by the mean return, then by the grid's order; with every
    candidate's success rate."""
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a whole number of tuning episodes, at least 1, got {episodes!r}")
    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        u = env.unwrapped
        grid = constant_grid(u.hand.n_fingers, u.moves_palm)
        seeds = range(TUNING_SEED, TUNING_SEED + int(episodes))
        results = [scores(env, ConstantAgent(a), seeds) for a in grid]
    finally:
        env.close()
    best = max(range(len(grid)), key=lambda i: (results[i], -i))
    return {
        "env": env_id,
        "action": _rounded(grid[best]),
        "tuning_success": results[best][0],
        "tuning_seeds": [seeds.start, seeds.stop - 1],
        "grid": [{"action": _rounded(a), "success": r[0], "return": r[1]} for a, r in zip(grid, results, strict=True)],
    }


def _rounded(action: np.ndarray) -> list[float]:
    """An action as the JSON of results shows it: each value as its float32 reads in decimal."""
    return [float(np.format_float_positional(v, unique=True)) for v in action]


def main(argv: Sequence[str] | None = None) -> dict:
    """Choose the best constant action of one id on its tuning seeds and print it as JSON."""
    p = argparse.ArgumentParser(
        prog="python -m fm2gym.baselines.floors", description=__doc__.split("\n\n")[0], formatter_class=HelpFormatter
    )
    p.add_argument("--env", required=True, help="the fm2gym id")
    p.add_argument("--object", default="random", help="box, cylinder, sphere or random")
    p.add_argument("--episodes", type=int, default=TUNING_EPISODES, help="tuning episodes per constant")
    args = p.parse_args(argv)
    from fm2gym.baselines import config

    config.check_env_id(args.env)
    choice = choose_constant(args.env, args.episodes, {"object": args.object})
    print(json.dumps({k: v for k, v in choice.items() if k != "grid"}))
    return choice


if __name__ == "__main__":
    try:
        main()
    except ValueError as err:
        raise SystemExit(f"floors.py: {err}") from None
