"""The FM2 expert's demonstrations with noise injected into the actions it takes: DART (Laskey, Lee, Fox, Dragan and
Goldberg, 2017: "disturbances for augmenting robot trajectories"), for behaviour cloning and DAPG's cloning.

Behaviour cloning from the expert's own episodes never sees a state the expert would not reach, so a cloned
policy's small errors carry it where it has no example of how to come back. DART perturbs the expert while it
demonstrates: each step the action taken is the expert's plus Gaussian noise of standard deviation ``noise``
(clipped to [-1, 1]), while the label kept is the expert's own action, so the demonstrations show how the
expert recovers from the small errors a clone makes. The expert reads the environment's targets at every step
(``FM2Expert(follow_targets=True)``), which the noise moves, so each label is the step from where the hand's
targets are toward the plan (``scripts/bench_expert_recovery.py``: 24 of 30 episodes still succeed at noise 0.1).

The labels kept are not the actions taken, so the episodes are arrays for fitting, not a Minari dataset of the
environment's transitions (``fm2gym collect`` writes those).
"""

from __future__ import annotations

import numbers

import gymnasium as gym
import numpy as np
from fm2gym.baselines.bc import flatten_observation

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert

__all__ = ["MAX_NOISE", "MAX_SETTLE", "check_demonstrations", "is_dart", "noisy_demonstrations", "noisy_episodes"]

#: The largest DART noise (action units: the actions lie in [-1, 1]).
MAX_NOISE = 1.0
#: The most steps the expert may wait between its grasp and its lift (``settle``).
MAX_SETTLE = 1000


def check_demonstrations(noise, settle, where: str) -> None:
    """A ValueError (prefixed by ``where``) for a DART ``noise`` or an expert's ``settle`` out of its range."""
    if isinstance(noise, bool) or not isinstance(noise, numbers.Real) or not 0 <= noise <= MAX_NOISE:
        raise ValueError(
            f"{where}: noise must be a number in [0, {MAX_NOISE}] (DART's, in action units), got {noise!r}"
        )
    if settle is not None and (
        isinstance(settle, bool) or not isinstance(settle, int) or not 0 <= settle <= MAX_SETTLE
    ):
        raise ValueError(
            f"{where}: settle must be None or a whole number of steps in [0, {MAX_SETTLE}], got {settle!r}"
        )


def is_dart(noise: float, settle: int | None) -> bool:
    """Whether a trial with these settings learns from DART's arrays (:func:`noisy_episodes`: noise, or a wait of
    its own) rather than from the expert's Minari episodes."""
    return bool(noise) or settle is not None


def noisy_episodes(
    env_id: str, env_kwargs: dict, episodes: int, first_seed: int, noise: float, settle: int | None = None
) -> tuple[dict[str, np.ndarray], np.ndarray, int]:
    """``episodes`` episodes of the FM2 expert (waiting ``settle`` steps between its grasp and its lift; None for
    its own wait) from the seeds ``first_seed`` on, each
    action taken perturbed by Gaussian noise of standard deviation ``noise`` (in action units; the noise of an
    episode drawn from a generator seeded with its seed); returns the Dict observations each label was given at
    (by key, one float32 row per step), the expert's own actions at them (float32 rows) and the episodes that
    succeeded."""
    env = gym.make(env_id, **env_kwargs)
    expert = FM2Expert(env, follow_targets=True, **({} if settle is None else {"settle": settle}))
    observations, labels, wins = {}, [], 0
    try:
        for seed in range(first_seed, first_seed + episodes):
            rng = np.random.default_rng(seed)
            obs, info = env.reset(seed=seed)
            done = False
            while not done:
                label, _ = expert.predict(obs)
                for key, value in obs.items():
                    observations.setdefault(key, []).append(np.asarray(value, dtype=np.float32))
                labels.append(label)
                taken = np.clip(label + noise * rng.standard_normal(label.shape), -1.0, 1.0).astype(np.float32)
                obs, _, terminated, truncated, info = env.step(taken if noise > 0 else label)
                done = terminated or truncated
            wins += bool(info["is_success"])
    finally:
        env.close()
    stacked = {key: np.asarray(rows, dtype=np.float32) for key, rows in observations.items()}
    return stacked, np.asarray(labels, dtype=np.float32), wins


def noisy_demonstrations(
    env_id: str, env_kwargs: dict, episodes: int, first_seed: int, noise: float, settle: int | None = None
) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`noisy_episodes` with the observations flattened as the BC policy reads them
    (:func:`fm2gym.baselines.bc.flatten_observation`): inputs, labels and the episodes that succeeded."""
    observations, labels, wins = noisy_episodes(env_id, env_kwargs, episodes, first_seed, noise, settle)
    return flatten_observation(observations), labels, wins
