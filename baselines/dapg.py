"""PPO augmented with the FM2 expert's demonstrations, in the manner of DAPG (Rajeswaran et al., 2018: learning
dexterous manipulation on the Adroit hand from a few demonstrations): the policy's mean is first fitted to the
expert's actions (behaviour cloning), then PPO learns with a behaviour-cloning term whose weight decays.

The smallest form on SB3, since no library that installs with our pins offers it (``imitation`` needs the old
``gym``): PPO itself is SB3's, untouched. Before each rollout, :class:`DecayingBC` takes ``bc_steps`` gradient
steps on ``MSE(mean action, expert action)`` over batches of the demonstrations, with an Adam optimiser of its
own whose learning rate is ``bc_lr * weight_k``, ``weight_k = bc_weight * bc_decay ** k`` at the k-th rollout
(DAPG's decaying demonstration term, here as steps of its own between PPO's updates rather than a term of PPO's
loss; the weight scales the step rather than the loss because Adam's steps do not depend on the loss's scale,
and PPO's optimiser is not used, so that its momentum does not carry PPO's last steps into the BC steps). Once
``weight_k`` falls under :data:`MIN_WEIGHT` times ``bc_weight`` the term stops. The rollout is then collected
with the policy it leaves, so PPO's ratios start at 1. The policy's log standard deviation is left to PPO (only
the mean is fitted: a cloned spread would start PPO without exploration).

A run's ``dapg`` hyperparameter (a sweep setting's ``{dapg: {...}}``, PPO only) asks for it; its keys, with the
defaults of :data:`DAPG_DEFAULTS`: ``demos`` (expert episodes, collected by the run from the seeds
``DEMO_SEED + seed * DEMO_SEED_STRIDE``, the BC trials' seeds, so a BC trial and a DAPG trial of one seed learn
from the same episodes), ``bc_epochs`` (the pre-training's passes), ``bc_lr`` (its Adam learning rate),
``bc_batch_size``, ``bc_weight``, ``bc_decay`` and ``bc_steps`` (0: pre-training alone), and two of the
demonstrations as behaviour cloning's sweep settings have them (:mod:`fm2gym.baselines.sweep_bc`): ``noise``,
DART's (:mod:`fm2gym.baselines.dart`: the expert perturbed while it demonstrates, its own actions the labels; 0,
the default, for the expert's own episodes) and ``settle``, the expert's grasp-to-lift wait in steps (None, the
default, for its own). Observations are
normalised as PPO's are: a run that normalises first updates its normaliser with the demonstrations'
observations, then normalises them with its statistics of the moment at every use.
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

__all__ = [
    "DAPG_DEFAULTS",
    "MIN_WEIGHT",
    "DecayingBC",
    "bc_pretrain",
    "check_dapg",
    "check_keys",
    "dapg_settings",
    "demo_arrays",
]

DAPG_DEFAULTS = {
    "demos": 25,
    "bc_epochs": 50,
    "bc_lr": 1e-3,
    "bc_batch_size": 256,
    "bc_weight": 1.0,
    "bc_decay": 0.95,
    "bc_steps": 10,
    "noise": 0.0,
    "settle": None,
}
#: The fraction of ``bc_weight`` under which the decaying term stops (after ``log(1e-3) / log(bc_decay)``
#: rollouts: 135 at the default decay).
MIN_WEIGHT = 1e-3
_WHOLE = {"demos": 10_000, "bc_epochs": 10_000, "bc_batch_size": 1 << 20, "bc_steps": 10_000}  # and their bounds


def dapg_settings(value: dict | None) -> dict:
    """The ``dapg`` hyperparameter with its defaults filled in."""
    return {**DAPG_DEFAULTS, **(value or {})}


def check_dapg(algo: str, value) -> None:
    """A ValueError naming the ``dapg`` setting that is unknown or out of range, or an algorithm other than PPO."""
    if algo != "ppo":
        raise ValueError(f"dapg: demonstration-augmented training is PPO's (DAPG), not {algo}'s")
    if not isinstance(value, dict):
        raise ValueError(f"dapg must be a mapping of its settings {sorted(DAPG_DEFAULTS)}, got {value!r}")
    unknown = sorted(set(value) - set(DAPG_DEFAULTS))
    if unknown:
        raise ValueError(f"dapg: {unknown[0]!r} is not a setting; the settings are {sorted(DAPG_DEFAULTS)}")
    s = dapg_settings(value)
    for name, most in _WHOLE.items():
        v, least = s[name], 0 if name == "bc_steps" else 1
        if isinstance(v, bool) or not isinstance(v, int) or not least <= v <= most:
            raise ValueError(f"dapg: {name} must be a whole number in [{least}, {most}], got {v!r}")
    for name, low, high in (("bc_lr", 0.0, math.inf), ("bc_weight", 0.0, math.inf), ("bc_decay", 0.0, 1.0)):
        v = s[name]
        inside = low < v < math.inf if name == "bc_lr" else low <= v <= high and math.isfinite(v)
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or not inside:
            what = "a positive, finite number" if name == "bc_lr" else f"a finite number in [{low:g}, {high:g}]"
            raise ValueError(f"dapg: {name} must be {what}, got {v!r}")
    from fm2gym.baselines.dart import check_demonstrations

    check_demonstrations(s["noise"], s["settle"], "dapg")


def demo_arrays(dataset_dir: str | Path, observation_space, action_space) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Every (observation, action) pair of the Minari datasets in ``dataset_dir``: the observations by key
    (N, ...) and the actions (N, A); a dataset of other spaces is refused."""
    from fm2gym import demos

    _check_dict(observation_space)
    obs, actions = {}, []
    for dataset in demos.load_all(dataset_dir):
        if (dataset.observation_space, dataset.action_space) != (observation_space, action_space):
            raise ValueError(
                f"dapg: dataset {dataset.spec.dataset_id!r} has other observation/action spaces than the agent's"
            )
        for episode in dataset.iterate_episodes():
            n = len(episode.actions)
            for k, v in episode.observations.items():
                obs.setdefault(k, []).append(np.asarray(v[:n], dtype=np.float32))  # each step's, not the last
            actions.append(np.asarray(episode.actions, dtype=np.float32))
    if not actions:
        raise ValueError(f"dapg: no demonstration in {str(dataset_dir)!r}")
    return {k: np.concatenate(v) for k, v in obs.items()}, np.concatenate(actions)


def check_keys(obs: dict[str, np.ndarray], observation_space) -> None:
    """A ValueError where demonstrations' observations (by key) do not have the agent's Dict keys and shapes."""
    _check_dict(observation_space)
    want = {k: space.shape for k, space in observation_space.spaces.items()}
    have = {k: tuple(v.shape[1:]) for k, v in obs.items()}
    if have != want:
        raise ValueError(f"dapg: the demonstrations' observations {have} are not the agent's {want}")


def _check_dict(observation_space) -> None:
    """A ValueError unless the agent's observation space is a Dict (fm2gym's), as the demonstrations' are."""
    from gymnasium import spaces

    if not isinstance(observation_space, spaces.Dict):
        raise ValueError(f"dapg: the agent's observations must be a Dict space (fm2gym's), got {observation_space}")


def _normalised(env, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``obs`` as the policy sees it: through the run's VecNormalize, where it has one."""
    vec = env
    while vec is not None and not isinstance(vec, VecNormalize):
        vec = getattr(vec, "venv", None)
    return vec.normalize_obs(obs) if vec is not None else obs


def _bc_loss(policy, obs: dict[str, np.ndarray], actions: np.ndarray) -> torch.Tensor:
    """The mean squared error of the policy's mean action against the expert's."""
    tensor, _ = policy.obs_to_tensor(obs)
    mean = policy.get_distribution(tensor).distribution.mean
    return torch.nn.functional.mse_loss(mean, torch.as_tensor(actions, device=mean.device))


def bc_pretrain(model, obs: dict[str, np.ndarray], actions: np.ndarray, settings: dict, seed: int) -> list[float]:
    """Fit ``model``'s policy mean to the demonstrations (``bc_epochs`` passes of Adam at ``bc_lr`` over batches
    of ``bc_batch_size``, shuffled by ``seed``), after updating the run's normaliser (if any) with their
    observations; returns each epoch's mean loss."""
    env = model.get_env()
    vec = env
    while vec is not None and not isinstance(vec, VecNormalize):
        vec = getattr(vec, "venv", None)
    if vec is not None and vec.norm_obs:  # a Dict space: one running mean and variance per normalised key
        for k, rms in vec.obs_rms.items():
            rms.update(obs[k])
    policy = model.policy
    optimiser = torch.optim.Adam(policy.parameters(), lr=settings["bc_lr"])
    rng = np.random.default_rng(seed)
    losses = []
    n, batch = len(actions), settings["bc_batch_size"]
    for _ in range(settings["bc_epochs"]):
        order, total = rng.permutation(n), 0.0
        for start in range(0, n, batch):
            idx = order[start : start + batch]
            loss = _bc_loss(policy, _normalised(env, {k: v[idx] for k, v in obs.items()}), actions[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / n)
    return losses


class DecayingBC(BaseCallback):
    """Before each rollout, ``bc_steps`` steps of an Adam optimiser of its own on the behaviour-cloning loss at
    the learning rate ``bc_lr * bc_weight * bc_decay ** k`` (k: the rollouts so far; none once under
    :data:`MIN_WEIGHT` of ``bc_weight``), on batches of the demonstrations drawn by ``seed``; logs the weight
    and the loss (``dapg/``). A resumed run sets ``rollouts`` to go on with the decay (its Adam moments and
    batch draws start afresh)."""

    def __init__(self, obs: dict[str, np.ndarray], actions: np.ndarray, settings: dict, seed: int):
        super().__init__()
        self.obs, self.actions, self.settings = obs, actions, settings
        self.rng = np.random.default_rng(seed)
        self.rollouts = 0
        self.optimiser = None  # made with the model's policy, on the first rollout
        #: Each rollout's weight (0: no step), and how many BC steps were taken.
        self.weights: list[float] = []
        self.steps_taken = 0

    def weight(self) -> float:
        """This rollout's weight; 0 without steps, or once under :data:`MIN_WEIGHT` of ``bc_weight``."""
        s = self.settings
        w = s["bc_weight"] * s["bc_decay"] ** self.rollouts
        return w if s["bc_steps"] and w > 0 and w >= MIN_WEIGHT * s["bc_weight"] else 0.0

    def _on_rollout_start(self) -> None:
        s, weight = self.settings, self.weight()
        self.rollouts += 1
        self.weights.append(weight)
        if weight == 0.0:
            return
        policy, env = self.model.policy, self.model.get_env()
        if self.optimiser is None:
            self.optimiser = torch.optim.Adam(policy.parameters(), lr=s["bc_lr"])
        for group in self.optimiser.param_groups:
            group["lr"] = s["bc_lr"] * weight
        total = 0.0
        for _ in range(s["bc_steps"]):
            idx = self.rng.integers(len(self.actions), size=min(s["bc_batch_size"], len(self.actions)))
            loss = _bc_loss(policy, _normalised(env, {k: v[idx] for k, v in self.obs.items()}), self.actions[idx])
            self.optimiser.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), self.model.max_grad_norm)
            self.optimiser.step()
            total += float(loss.detach())
        self.steps_taken += s["bc_steps"]
        self.logger.record("dapg/bc_weight", weight)
        self.logger.record("dapg/bc_loss", total / s["bc_steps"])

    def _on_step(self) -> bool:
        return True
