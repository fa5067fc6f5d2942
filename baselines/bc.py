"""Behaviour cloning of the FM2 expert from a Minari dataset, in plain PyTorch, top to bottom.

    fm2gym collect --env fm2gym/Grasp-v1 --object box --episodes 50 --out runs/datasets
    python -m fm2gym.baselines.bc --dataset-dir runs/datasets --dataset-id fm2gym/grasp/expert-v1 \\
        --epochs 50 --out runs/bc/model.pt

The policy is an MLP (256-256, ReLU, tanh output) regressed on the expert's actions with a mean squared error.
It sees the Dict observation flattened as ``observation`` then ``desired_goal`` (``OBS_KEYS``; ``achieved_goal``,
the fingertip positions, is left out: the observation holds them already), normalised by the dataset's per-feature
mean and standard deviation (see ``MIN_STD`` and ``CLIP``), which the module keeps in its buffers. It is an
SB3-style policy (``predict``), so ``stable_baselines3.common.evaluation.evaluate_policy`` and
:func:`fm2gym.expert.run_episode` run it; ``BCPolicy.load(path)`` gives back the weights, the normalisation and
the environment id and keyword arguments it was trained on (``policy.make_env()`` rebuilds that environment).
"""

from __future__ import annotations

import argparse
import math
import numbers
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

if TYPE_CHECKING:
    import gymnasium as gym
    from minari import MinariDataset

__all__ = [
    "OBS_KEYS",
    "BCPolicy",
    "dataset_arrays",
    "fit_bc",
    "flatten_observation",
    "load_dataset",
    "main",
    "train_bc",
]

OBS_KEYS = ("observation", "desired_goal")  # the order in which the Dict observation is concatenated
_FORMAT = "fm2gym-bc-v1"  # written into every saved policy, checked on load
# Input normalisation. Some features hardly vary in the expert's data (the object's orientation before it is
# touched: std ~1e-5); scaled by their own spread, the small changes the policy itself causes would become huge
# inputs and the policy would fly off. So the spread is taken as at least MIN_STD (a centimetre, a hundredth of a
# radian) and normalised inputs are clipped to +-CLIP standard deviations (as SB3's VecNormalize does).
MIN_STD = 1e-2
CLIP = 10.0


def flatten_observation(observation: dict[str, np.ndarray]) -> np.ndarray:
    """The policy's input: ``observation`` then ``desired_goal`` of a Dict observation, concatenated along the last
    axis as float32 (one row for a single observation, one row per environment for a batched one)."""
    try:
        parts = [np.asarray(observation[key], dtype=np.float32) for key in OBS_KEYS]
    except (KeyError, TypeError, IndexError):
        raise ValueError(
            f"expected a Dict observation with keys {OBS_KEYS}, got {type(observation).__name__}"
        ) from None
    return np.concatenate(parts, axis=-1)


def dataset_arrays(dataset: MinariDataset) -> tuple[np.ndarray, np.ndarray]:
    """(inputs, actions) of every step of a Minari ``dataset``: the flattened observation each action was taken
    from (the last observation of an episode has no action and is dropped), float32, one row per step."""
    inputs, actions = [], []
    for episode in dataset.iterate_episodes():
        inputs.append(flatten_observation(episode.observations)[:-1])
        actions.append(np.asarray(episode.actions, dtype=np.float32))
    if not inputs:
        raise ValueError(f"dataset {dataset.spec.dataset_id!r} has no episodes to learn from")
    return np.concatenate(inputs), np.concatenate(actions)


class BCPolicy(nn.Module):
    """MLP from the normalised flattened observation to an action in [-1, 1] (tanh output)."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: Sequence[int] = (256, 256),
        env_id: str | None = None,
        env_kwargs: dict | None = None,
    ):
        super().__init__()
        self.obs_dim, self.act_dim, self.hidden = int(obs_dim), int(act_dim), tuple(int(h) for h in hidden)
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs or {})
        layers, width = [], self.obs_dim
        for h in self.hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers += [nn.Linear(width, self.act_dim), nn.Tanh()]
        self.net = nn.Sequential(*layers)
        self.register_buffer("obs_mean", torch.zeros(self.obs_dim))
        self.register_buffer("obs_std", torch.ones(self.obs_dim))

    def set_normalisation(self, inputs: np.ndarray) -> None:
        """Take the input normalisation from ``inputs`` (rows of flattened observations): per-feature mean and
        standard deviation, the latter at least ``MIN_STD``."""
        mean, std = inputs.mean(axis=0), np.maximum(inputs.std(axis=0), MIN_STD)
        self.obs_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.obs_std.copy_(torch.as_tensor(std, dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Actions in [-1, 1] for a batch ``x`` of flattened (not yet normalised) observations."""
        return self.net(((x - self.obs_mean) / self.obs_std).clamp(-CLIP, CLIP))

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3's policy interface: (float32 actions in [-1, 1], state) for a single Dict observation or a batched
        one (a VecEnv's); the policy is deterministic whatever ``deterministic`` says."""
        x = flatten_observation(observation)
        if x.shape[-1] != self.obs_dim:
            raise ValueError(f"observation flattens to {x.shape[-1]} features, the policy expects {self.obs_dim}")
        self.eval()
        with torch.no_grad():
            actions = self(torch.as_tensor(np.atleast_2d(x))).numpy()
        actions = np.clip(actions, -1.0, 1.0).astype(np.float32)
        return (actions if x.ndim == 2 else actions[0]), state

    def make_env(self, **overrides) -> gym.Env:
        """The environment the policy was trained on: ``gym.make(env_id, **env_kwargs, **overrides)``."""
        import gymnasium as gym

        import fm2gym  # noqa: F401 - registers the ids

        if self.env_id is None:
            raise ValueError("this policy was saved without an env_id, so its environment is unknown")
        return gym.make(self.env_id, **{**self.env_kwargs, **overrides})

    def save(self, path: str | Path) -> Path:
        """Write the weights, normalisation, architecture and training env id + kwargs to ``path``; returns it.
        A policy whose weights are not all finite (its training diverged) is refused with a ValueError."""
        path = Path(path)
        broken = [name for name, t in self.state_dict().items() if t.is_floating_point() and not t.isfinite().all()]
        if broken:
            raise ValueError(
                f"not saving {path}: the policy's {', '.join(broken)} are not finite (NaN or infinite): its training "
                "diverged; try a smaller learning rate"
            )
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "format": _FORMAT,
                "obs_keys": list(OBS_KEYS),
                "obs_dim": self.obs_dim,
                "act_dim": self.act_dim,
                "hidden": list(self.hidden),
                "env_id": self.env_id,
                "env_kwargs": self.env_kwargs,
                "state_dict": self.state_dict(),
            },
            path,
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> BCPolicy:
        """A policy written by :meth:`save` (on the CPU, in evaluation mode); a ValueError naming ``path`` and
        what is wrong for a file that is none (empty, truncated, another format)."""
        if Path(path).is_file() and Path(path).stat().st_size == 0:
            raise ValueError(f"{path} is empty (0 bytes), not a behaviour-cloning policy saved by fm2gym")
        try:
            saved = torch.load(path, map_location="cpu", weights_only=True)
        except FileNotFoundError:
            raise ValueError(f"{path} does not exist") from None
        except Exception as err:  # torch's errors for a file of another kind: EOFError, UnpicklingError, ...
            raise ValueError(f"{path} cannot be read as a behaviour-cloning policy: {_first_line(err)}") from None
        if not isinstance(saved, dict) or saved.get("format") != _FORMAT:
            raise ValueError(f"{path} is not a behaviour-cloning policy saved by fm2gym (expected format {_FORMAT})")
        try:
            if tuple(saved["obs_keys"]) != OBS_KEYS:
                raise ValueError(f"{path} flattens observations as {saved['obs_keys']}, this code as {list(OBS_KEYS)}")
            policy = cls(saved["obs_dim"], saved["act_dim"], saved["hidden"], saved["env_id"], saved["env_kwargs"])
            policy.load_state_dict(saved["state_dict"])
        except (KeyError, TypeError, RuntimeError) as err:  # a key missing, or weights of another shape
            raise ValueError(f"{path}: a damaged behaviour-cloning policy ({type(err).__name__}: {err})") from None
        return policy.eval()


def _first_line(err: BaseException) -> str:
    """``err``'s type and the first line of its message (torch's run on for a page)."""
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0]}" if text else type(err).__name__


def load_dataset(dataset_id: str, dataset_dir: str | Path) -> MinariDataset:
    """:func:`fm2gym.demos.load`, its first episode read as a check, with a ValueError naming the dataset's file
    and what is wrong when it cannot be read (a truncated or foreign ``main_data.hdf5``, a ``metadata.json`` that
    is not Minari's) in place of h5py's, json's or Minari's own error; a missing dataset stays a
    FileNotFoundError."""
    from fm2gym import demos

    data = demos.dataset_path(dataset_id, dataset_dir) / "data"  # a malformed id: demos' own ValueError
    try:
        dataset = demos.load(dataset_id, dataset_dir)
    except FileNotFoundError:
        raise
    except Exception as err:
        if isinstance(err, ValueError) and str(data) in str(err):  # demos' own, naming the file already
            raise
        raise _unreadable(dataset_id, dataset_dir, err) from None
    try:  # Minari opens the episodes' file only when they are read
        if dataset.total_episodes:
            list(dataset.storage.get_episodes(dataset.episode_indices[:1]))
    except Exception as err:
        raise _unreadable(dataset_id, dataset_dir, err) from None
    return dataset


def _unreadable(dataset_id: str, dataset_dir: str | Path, err: BaseException) -> ValueError:
    """The ValueError for a dataset whose files raised ``err``: h5py's OSError names the episodes' file,
    anything else its metadata."""
    from fm2gym import demos

    name = "main_data.hdf5" if isinstance(err, OSError) else "metadata.json"
    where = demos.dataset_path(dataset_id, dataset_dir) / "data" / name
    return ValueError(f"dataset {dataset_id!r}: {where} cannot be read ({_first_line(err)}); collect it again")


def _env_of(dataset) -> tuple[str | None, dict]:
    """The env id and kwargs a dataset was collected on: fm2gym's collection record, else its env spec."""
    from fm2gym import demos

    try:
        info = demos.collection_info(dataset)
        return info["env_id"], dict(info["env_kwargs"])
    except ValueError:
        spec = dataset.env_spec
        return (None, {}) if spec is None else (spec.id, dict(spec.kwargs))


def train_bc(
    dataset: MinariDataset,
    epochs: int,
    batch_size: int = 256,
    lr: float = 1e-3,
    seed: int = 0,
    log: Callable[[int, float], None] | None = None,
) -> tuple[BCPolicy, list[float]]:
    """Behaviour cloning on a Minari ``dataset``: :func:`fit_bc` on its steps (:func:`dataset_arrays`), for the
    environment it was collected on. Returns the policy and the mean loss of each epoch."""
    _check_fit(epochs, batch_size, lr)
    inputs, actions = dataset_arrays(dataset)
    env_id, env_kwargs = _env_of(dataset)
    return fit_bc(inputs, actions, epochs, batch_size, lr, seed, log, env_id=env_id, env_kwargs=env_kwargs)


def _check_fit(epochs, batch_size, lr) -> None:
    for name, value in (("epochs", epochs), ("batch_size", batch_size)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive whole number, got {value!r}")
    if not (isinstance(lr, numbers.Real) and math.isfinite(lr) and lr > 0):
        raise ValueError(f"lr must be a positive, finite learning rate, got {lr!r}")


def fit_bc(
    inputs: np.ndarray,
    actions: np.ndarray,
    epochs: int,
    batch_size: int = 256,
    lr: float = 1e-3,
    seed: int = 0,
    log: Callable[[int, float], None] | None = None,
    env_id: str | None = None,
    env_kwargs: dict | None = None,
) -> tuple[BCPolicy, list[float]]:
    """Regress a new :class:`BCPolicy` on ``actions`` (rows in [-1, 1]) from ``inputs`` (the flattened
    observations they were taken from): ``epochs`` passes of Adam (learning rate ``lr``) over shuffled
    mini-batches of ``batch_size`` rows, minimising the mean squared error, on the CPU; the policy records
    ``env_id`` and ``env_kwargs`` as its environment.

    The same ``seed`` gives the same weights (initialisation and shuffling; torch's global RNG is left as it was).
    Returns the policy and the mean loss of each epoch; ``log(epoch, loss)`` is called after each epoch.
    """
    _check_fit(epochs, batch_size, lr)
    if len(inputs) == 0 or len(inputs) != len(actions):
        raise ValueError(f"expected as many inputs as actions, at least one, got {len(inputs)} and {len(actions)}")
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        policy = BCPolicy(inputs.shape[1], actions.shape[1], env_id=env_id, env_kwargs=env_kwargs)
    policy.set_normalisation(inputs)
    optimizer = torch.optim.Adam(policy.parameters(), lr=lr)
    x, y = torch.as_tensor(inputs), torch.as_tensor(actions)
    generator = torch.Generator().manual_seed(seed)
    losses = []
    policy.train()
    for epoch in range(epochs):
        total = 0.0
        for batch in torch.randperm(len(x), generator=generator).split(batch_size):
            loss = nn.functional.mse_loss(policy(x[batch]), y[batch])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(batch)
        losses.append(total / len(x))
        if log is not None:
            log(epoch, losses[-1])
    return policy.eval(), losses


def main(argv: Sequence[str] | None = None) -> int:
    """Train a BC policy on a local Minari dataset and save it; prints the loss of each epoch."""
    parser = argparse.ArgumentParser(prog="python -m fm2gym.baselines.bc", description=__doc__.splitlines()[0])
    parser.add_argument("--dataset-dir", type=Path, required=True, help="the Minari storage root of the dataset")
    parser.add_argument("--dataset-id", required=True, help="e.g. fm2gym/grasp/expert-v1")
    parser.add_argument("--epochs", type=int, default=50)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/bc/model.pt"))
    args = parser.parse_args(argv)
    if args.epochs < 1:
        parser.error(f"--epochs must be at least 1, got {args.epochs}")
    if args.batch_size < 1:
        parser.error(f"--batch-size must be at least 1, got {args.batch_size}")
    if not (math.isfinite(args.lr) and args.lr > 0):
        parser.error(f"--lr must be a positive, finite learning rate, got {args.lr}")
    problem = _out_problem(args.out)
    if problem:
        parser.error(f"--out {str(args.out)!r}: {problem}")
    try:
        dataset = load_dataset(args.dataset_id, args.dataset_dir)
    except (FileNotFoundError, ValueError) as err:
        parser.error(str(err))
    print(f"{dataset.total_episodes} episodes, {dataset.total_steps} steps of {args.dataset_id}", file=sys.stderr)
    try:
        policy, _ = train_bc(
            dataset,
            args.epochs,
            batch_size=args.batch_size,
            lr=args.lr,
            seed=args.seed,
            log=lambda epoch, loss: print(f"epoch {epoch + 1}/{args.epochs}: loss {loss:.5f}", file=sys.stderr),
        )
    except OSError as err:  # an episode past the first that h5py cannot read
        sys.exit(f"bc: {_unreadable(args.dataset_id, args.dataset_dir, err)}")
    try:
        print(policy.save(args.out))
    except ValueError as err:  # the training diverged
        sys.exit(f"bc: {err}")
    return 0


def _out_problem(out: Path) -> str | None:
    """Why the policy cannot be written to ``out`` (a folder there, a file or an unwritable folder above it),
    or None."""
    if out.is_dir():
        return "is a folder; give the .pt file to write"
    existing = next((p for p in out.parents if p.exists()), Path("."))
    if not existing.is_dir():
        return f"{str(existing)!r} is a file, not a folder"
    if not os.access(existing, os.W_OK | os.X_OK) or (out.exists() and not os.access(out, os.W_OK)):
        return f"{str(out if out.exists() else existing)!r} is not writable"
    return None


if __name__ == "__main__":
    sys.exit(main())
