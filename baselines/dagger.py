"""DAgger (Ross, Gordon and Bagnell, 2011: dataset aggregation) with the FM2 expert as the teacher, top to bottom.

The FM2 expert can be asked for an action from any state, not only from those of its own plan: its arrival time
is defined everywhere, it replans when the palm is 2 cm off its plan, and with ``follow_targets=True`` it steps
from whatever targets the environment holds (``scripts/bench_expert_recovery.py`` measures its success from
states other actions led to). DAgger uses that: the learner drives, the expert labels the states the learner
reaches, and the learner is fitted again on all labels so far, so that it learns to come back from its own
mistakes, which behaviour cloning from the expert's states alone never sees.

1. Round 0 is behaviour cloning (:func:`fm2gym.baselines.bc.fit_bc`) on the expert's own episodes (a sweep
   trial's demonstrations).
2. Round ``i`` (1..``rounds``) runs ``episodes`` episodes; at each step the action taken is the expert's with
   probability ``beta ** i`` and the current policy's otherwise (Ross et al.'s mixture, decaying), while the
   expert's action is recorded as the label whatever was taken.
3. After each round the policy is fitted anew, from its seed, on every label so far (the aggregate).

The last round's policy is the result (no selection on evaluation episodes, which would need seeds of their
own). ``rounds * episodes`` episodes of at most the env's episode length is the interaction's bound; the
aggregate grows by as many rows, about 300 a whole ApproachGrasp episode, held in memory (a few MB).
"""

from __future__ import annotations

import numbers
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from fm2gym.baselines.bc import BCPolicy, fit_bc, flatten_observation

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert

__all__ = ["DAGGER_DEFAULTS", "DAGGER_SEED", "bc_fit", "check_dagger", "dagger", "total_steps"]

#: A DAgger trial's settings beyond behaviour cloning's, with their defaults.
DAGGER_DEFAULTS = {"rounds": 8, "episodes": 20, "beta": 0.5}
#: The first seed of the rounds' episodes; training seed s uses DAGGER_SEED + s * DEMO_SEED_STRIDE onward, apart
#: from the held-out (200000..), the floors' (300000..) and the demonstrations' (400000..) seeds.
DAGGER_SEED = 500_000
_MOST = {"rounds": 100, "episodes": 1_000}  # bounds: at most 100,000 episodes of interaction


def check_dagger(settings: dict, where: str) -> None:
    """A ValueError (prefixed by ``where``) for a DAgger setting out of its range."""
    for name, most in _MOST.items():
        v = settings[name]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= most:
            raise ValueError(f"{where}: {name} must be a whole number in [1, {most}], got {v!r}")
    beta = settings["beta"]
    if not (isinstance(beta, numbers.Real) and not isinstance(beta, bool) and 0 <= beta <= 1):
        raise ValueError(f"{where}: beta must be a number in [0, 1] (the expert's share, decaying), got {beta!r}")


def dagger(
    env_id: str,
    env_kwargs: dict,
    inputs: np.ndarray,
    actions: np.ndarray,
    fit: Callable[[np.ndarray, np.ndarray], tuple[BCPolicy, list[float]]],
    policy: BCPolicy,
    rounds: int,
    episodes: int,
    beta: float,
    first_seed: int,
    rng_seed: int = 0,
) -> tuple[BCPolicy, list[dict]]:
    """DAgger from the expert's rows (``inputs``, ``actions``) and ``policy``, round 0's, fitted on them;
    ``fit(inputs, actions)`` makes a policy and its epochs' losses. Round ``i``'s episode ``j`` starts from seed
    ``first_seed + (i - 1) * episodes + j``; the mixture draws from a generator seeded with ``rng_seed``.
    Returns the last policy and, per round, its episodes' steps, the share of steps the expert took, the
    episodes' success under the mixture, the aggregate's rows, the fit's last loss and the wall time (s)."""
    rng = np.random.default_rng(rng_seed)
    env = gym.make(env_id, **env_kwargs)
    expert = FM2Expert(env, follow_targets=True)
    log = []
    try:
        for i in range(1, rounds + 1):
            start, share = time.perf_counter(), beta**i
            new_inputs, new_actions, steps, expert_steps, wins = [], [], 0, 0, 0
            for j in range(episodes):
                obs, info = env.reset(seed=first_seed + (i - 1) * episodes + j)
                done = False
                while not done:
                    label, _ = expert.predict(obs)
                    new_inputs.append(flatten_observation(obs))
                    new_actions.append(label)
                    by_expert = rng.random() < share
                    action = label if by_expert else policy.predict(obs)[0]
                    obs, _, terminated, truncated, info = env.step(action)
                    steps, expert_steps = steps + 1, expert_steps + by_expert
                    done = terminated or truncated
                wins += bool(info["is_success"])
            inputs = np.concatenate([inputs, np.asarray(new_inputs, dtype=np.float32)])
            actions = np.concatenate([actions, np.asarray(new_actions, dtype=np.float32)])
            policy, losses = fit(inputs, actions)
            log.append(
                {
                    "round": i,
                    "beta": share,
                    "steps": steps,
                    "expert_share": expert_steps / steps,
                    "success": wins / episodes,
                    "rows": len(inputs),
                    "final_loss": float(losses[-1]),
                    "wall_s": time.perf_counter() - start,
                }
            )
    finally:
        env.close()
    return policy, log


def bc_fit(epochs: int, batch_size: int, lr: float, seed: int, env_id: str, env_kwargs: dict):
    """The ``fit`` of :func:`dagger` that behaviour cloning's settings make: :func:`fit_bc` from ``seed``."""

    def fit(inputs: np.ndarray, actions: np.ndarray) -> tuple[BCPolicy, list[float]]:
        return fit_bc(inputs, actions, epochs, batch_size, lr, seed, env_id=env_id, env_kwargs=env_kwargs)

    return fit


def total_steps(log: list[dict]) -> int:
    """The environment steps of a run's rounds (the demonstrations' not counted)."""
    return int(sum(r["steps"] for r in log))
