"""Hyperparameter files in rl-baselines3-zoo's format, read and checked before any training starts.

A file ``baselines/hyperparams/<algo>.yml`` maps an env id to its settings, exactly as rl-baselines3-zoo
reads them (so ``rl_zoo3 train --algo tqc --env fm2gym/Grasp-v1 --gym-packages fm2gym --conf-file
baselines/hyperparams/tqc.yml`` uses the same file). Two kinds of key:

- the zoo's own: ``n_timesteps``, ``n_envs``, ``policy``, ``normalize``, ``env_kwargs``, ``monitor_kwargs``,
  ``env_wrapper``, ``vec_env_wrapper``, ``callback``, ``frame_stack``, ``noise_type``, ``noise_std``;
- the algorithm's constructor arguments (``learning_rate``, ``batch_size``, ``replay_buffer_class``, ...).

``policy_kwargs``, ``replay_buffer_class``, ``replay_buffer_kwargs`` and ``monitor_kwargs`` may be Python
expressions in strings (``"dict(net_arch=[256, 256])"``), and ``learning_rate`` may be ``"lin_<value>"``,
a linear schedule, as in the zoo. Any other key is a misspelling and stops with its name.
"""

from __future__ import annotations

import difflib
import inspect
from pathlib import Path

import yaml

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"

# The zoo's keys that are not constructor arguments. Of these, fm2gym's train.py uses n_timesteps, n_envs,
# policy, normalize, env_kwargs and monitor_kwargs; it refuses the rest (wrappers, callbacks, frame stacks,
# action noise) with a message rather than silently ignoring them.
ZOO_KEYS = {"n_timesteps", "n_envs", "policy", "normalize", "env_kwargs", "monitor_kwargs"}
SET_BY_TRAIN = {"seed", "verbose", "tensorboard_log", "device", "_init_setup_model"}  # as in the zoo
ZOO_KEYS_UNSUPPORTED = {"env_wrapper", "vec_env_wrapper", "callback", "frame_stack", "noise_type", "noise_std"}


def algorithms() -> dict[str, type]:
    """The algorithms train.py offers, by the names the zoo uses."""
    from sb3_contrib import TQC
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC, "tqc": TQC}


def algorithm(name: str) -> type:
    """The SB3 class of ``name``; a ValueError naming it and the choices otherwise."""
    algos = algorithms()
    if name not in algos:
        raise ValueError(f"unknown algorithm {name!r}; expected one of {sorted(algos)}")
    return algos[name]


def check_env_id(env_id: str) -> None:
    """A ValueError naming ``env_id`` unless it is one of fm2gym's registered ids."""
    import gymnasium as gym

    import fm2gym  # noqa: F401 - registers the ids

    if env_id not in gym.registry or not env_id.startswith("fm2gym/"):
        close = difflib.get_close_matches(env_id, [i for i in gym.registry if i.startswith("fm2gym/")], n=3)
        hint = f"; did you mean {' or '.join(close)}?" if close else ""
        raise ValueError(f"unknown env id {env_id!r}{hint}")


def _eval_expression(text: str):
    """The zoo's string-valued settings are Python expressions over a few names; evaluate them so."""
    import torch
    from stable_baselines3 import HerReplayBuffer

    names = {"dict": dict, "HerReplayBuffer": HerReplayBuffer, "nn": torch.nn, "th": torch, "torch": torch}
    try:
        return eval(text, {"__builtins__": {}}, names)  # noqa: S307 - the zoo's format; files are the user's own
    except Exception as err:
        raise ValueError(f"cannot evaluate {text!r}: {err}") from None


def read_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict:
    """The raw settings of ``env_id`` in ``path`` (``hyperparams/<algo>.yml`` by default), every key checked.

    Raises ValueError naming an unknown algorithm, a missing file or env entry, or a misspelled key (with
    the closest valid one).
    """
    algorithm(algo)  # an unknown algorithm stops here, before the file is read
    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"hyperparameter file {str(path)!r} does not exist")
    try:
        table = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ValueError(f"{str(path)!r} is not valid YAML: {err}") from None
    if not isinstance(table, dict):
        raise ValueError(f"{str(path)!r} must map env ids to settings, got a {type(table).__name__}")
    if env_id not in table:
        raise ValueError(f"{str(path)!r} has no entry for {env_id!r}; it has {sorted(table)}")
    if not isinstance(table[env_id], dict):
        raise ValueError(f"{str(path)!r} [{env_id}]: expected a mapping of settings, got {table[env_id]!r}")
    params = dict(table[env_id])
    check_keys(algo, params, f"{str(path)!r} [{env_id}]")
    if "n_timesteps" not in params:
        raise ValueError(f"{str(path)!r} [{env_id}]: n_timesteps is required")
    return params


def check_keys(algo: str, params: dict, where: str) -> None:
    """A ValueError (prefixed by ``where``) for a key of ``params`` that is not a setting of ``algo`` in the
    zoo's format: set by the command line, a zoo key train.py does not support, or misspelled."""
    cls = algorithm(algo)
    allowed = ZOO_KEYS | (set(inspect.signature(cls.__init__).parameters) - {"self", "env", "kwargs"} - SET_BY_TRAIN)
    for key in params:
        if key in SET_BY_TRAIN:
            raise ValueError(f"{where}: {key!r} is set by the command line, not the file")
        if key in ZOO_KEYS_UNSUPPORTED:
            raise ValueError(f"{where}: the zoo key {key!r} is not supported by fm2gym's train.py")
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(f"{where}: unknown hyperparameter {key!r} for {algo}{hint}")


def with_overrides(algo: str, params: dict, overrides: dict | None) -> dict:
    """``params`` with ``overrides`` (a mapping of the same keys, e.g. a sweep's ``hyperparams``) on top,
    each key checked as the file's are; ``env_kwargs`` are merged, not replaced."""
    if not overrides:
        return dict(params)
    if not isinstance(overrides, dict):
        raise ValueError(f"hyperparameter overrides must be a mapping of settings, got {overrides!r}")
    check_keys(algo, overrides, "hyperparameter overrides")
    out = {**params, **overrides}
    if "env_kwargs" in overrides:
        out["env_kwargs"] = {**params.get("env_kwargs", {}), **overrides["env_kwargs"]}
    return out


def model_kwargs(params: dict) -> dict:
    """The constructor arguments of a checked settings dict, with the zoo's strings turned into objects."""
    from stable_baselines3.common.utils import LinearSchedule

    out = {k: v for k, v in params.items() if k not in ZOO_KEYS}
    out["policy"] = params.get("policy", "MultiInputPolicy")
    for key in ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs"):
        if isinstance(out.get(key), str):
            out[key] = _eval_expression(out[key])
    for key in ("learning_rate", "clip_range", "clip_range_vf", "delta_std"):  # the zoo's schedules
        value = out.get(key)
        if isinstance(value, str):
            kind, _, initial = value.partition("_")
            try:
                start = float(initial)
            except ValueError:
                start = None
            if kind != "lin" or start is None:
                raise ValueError(f"{key} {value!r}: expected a number or 'lin_<initial value>'")
            out[key] = LinearSchedule(start, 0.0, 1.0)
    if isinstance(out.get("train_freq"), list):
        out["train_freq"] = tuple(out["train_freq"])
    return out


def normalize_kwargs(params: dict) -> dict | None:
    """VecNormalize's keyword arguments from the zoo's ``normalize`` (true, or a dict or its string); None
    when the file asks for no normalisation."""
    value = params.get("normalize", False)
    if isinstance(value, str):
        value = _eval_expression(value)
    if isinstance(value, dict):
        return dict(value)
    return {} if value else None


def monitor_kwargs(params: dict) -> dict:
    """Monitor's keyword arguments: the file's, and always ``info_keywords=("is_success",)``."""
    value = params.get("monitor_kwargs") or {}
    value = _eval_expression(value) if isinstance(value, str) else dict(value)
    keywords = tuple(value.get("info_keywords", ()))
    value["info_keywords"] = keywords + (("is_success",) if "is_success" not in keywords else ())
    return value
