"""Hyperparameter files in rl-baselines3-zoo's format, read and checked before any training starts.

A file ``baselines/hyperparams/<algo>.yml`` maps an env id to its settings, exactly as rl-baselines3-zoo
reads them (so ``rl_zoo3 train --algo tqc --env fm2gym/Grasp-v1 --gym-packages fm2gym --conf-file
baselines/hyperparams/tqc.yml`` uses the same file). Two kinds of key:

- the zoo's own: ``n_timesteps``, ``n_envs``, ``policy``, ``normalize``, ``env_kwargs``, ``monitor_kwargs``,
  ``env_wrapper``, ``vec_env_wrapper``, ``callback``, ``frame_stack``, ``noise_type``, ``noise_std``;
- the algorithm's constructor arguments (``learning_rate``, ``batch_size``, ``replay_buffer_class``, ...).

``policy_kwargs``, ``replay_buffer_class``, ``replay_buffer_kwargs``, ``normalize`` and ``monitor_kwargs`` may be
Python expressions in strings (``"dict(net_arch=[256, 256])"``), and ``learning_rate`` may be ``"lin_<value>"``,
a linear schedule, as in the zoo. Any other key is a misspelling and stops with its name.

The zoo ``eval``s those strings; fm2gym parses them and runs nothing (a sweep file, read by many machines, is
data): an expression may hold literals, lists, tuples, dicts, ``dict(...)`` with keyword arguments and the few
names of :data:`ACTIVATIONS` (``nn.ReLU``, ...), :data:`OPTIMIZERS` and :data:`NAMES` (``HerReplayBuffer``);
anything else (another name or attribute, a call, a subscript, an operator, a lambda) is a ValueError naming
the setting and the expression. :func:`check_values` checks the numbers SB3 would refuse only once training
has begun (batch sizes, ``n_steps``, network sizes, fractions).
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
# fm2gym's own additions, not constructor arguments either: ``dapg``, PPO with the expert's demonstrations
# (fm2gym.baselines.dapg).
FM2GYM_KEYS = {"dapg"}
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


#: What the zoo's string-valued settings may name, beside literals (numbers, strings, True/False/None, lists,
#: tuples, dicts) and ``dict(key=value, ...)``: the activation functions of ``torch.nn`` (as ``nn.X``, ``th.nn.X``
#: or ``torch.nn.X``), the optimisers of ``torch.optim`` (``th.optim.X``, ``torch.optim.X``) and SB3's
#: ``HerReplayBuffer``. Nothing else is evaluated: no other name, attribute, call, subscript or operator.
ACTIVATIONS = (
    "CELU", "ELU", "GELU", "Hardswish", "Hardtanh", "Identity", "LeakyReLU", "LogSigmoid", "Mish", "PReLU",
    "ReLU", "ReLU6", "SELU", "SiLU", "Sigmoid", "Softplus", "Softsign", "Tanh", "Tanhshrink",
)  # fmt: skip
OPTIMIZERS = ("Adam", "AdamW", "RMSprop", "SGD")
NAMES = ("HerReplayBuffer",)
#: The settings whose strings are evaluated so, as the zoo does.
EVALUATED = ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs", "normalize", "monitor_kwargs")


def _allowed_names() -> dict[str, object]:
    """The dotted names an expression may use, and what each stands for."""
    import torch
    from stable_baselines3 import HerReplayBuffer

    names: dict[str, object] = {"HerReplayBuffer": HerReplayBuffer}
    for prefix in ("nn", "th.nn", "torch.nn"):
        names.update({f"{prefix}.{a}": getattr(torch.nn, a) for a in ACTIVATIONS})
    for prefix in ("th.optim", "torch.optim"):
        names.update({f"{prefix}.{o}": getattr(torch.optim, o) for o in OPTIMIZERS})
    return names


def _dotted(node) -> str | None:
    """``a.b.c`` of a chain of attributes on a name; None for anything else."""
    import ast

    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


def _evaluate_node(node, names: dict, refuse):
    """The value of one node of a parsed expression, or ``refuse(node)`` for one that is not allowed."""
    import ast

    def value(n):
        return _evaluate_node(n, names, refuse)

    if isinstance(node, ast.Constant) and not isinstance(node.value, bytes):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        operand = value(node.operand)
        if isinstance(operand, bool) or not isinstance(operand, (int, float)):
            return refuse(node)
        return -operand if isinstance(node.op, ast.USub) else operand
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [value(e) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict) and None not in node.keys:  # no ``**`` unpacking
        return {value(k): value(v) for k, v in zip(node.keys, node.values, strict=True)}
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        if node.args or any(k.arg is None for k in node.keywords):
            return refuse(node)
        return {k.arg: value(k.value) for k in node.keywords}
    if isinstance(node, (ast.Name, ast.Attribute)) and _dotted(node) in names:
        return names[_dotted(node)]
    return refuse(node)


def _eval_expression(text: str, key: str = "a hyperparameter"):
    """The value of the zoo's string setting ``key`` (``"dict(net_arch=[256, 256])"``), parsed, never run:
    literals, ``dict(...)`` with keyword arguments and the names of :data:`ACTIVATIONS`, :data:`OPTIMIZERS` and
    :data:`NAMES` only; a ValueError naming ``key`` and the expression for anything else."""
    import ast

    def refuse(node):
        part = ast.get_source_segment(text, node) or ast.dump(node)
        raise ValueError(
            f"{key} {_short(text)}: {_short(part)} is not allowed; a setting's string may hold only literals, lists, "
            "tuples, "
            f"dicts, dict(...) with keyword arguments, nn.<activation> ({', '.join(ACTIVATIONS)}), "
            f"th.optim.<optimiser> ({', '.join(OPTIMIZERS)}) and {', '.join(NAMES)}"
        )

    text = text.strip()
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as err:
        raise ValueError(f"{key}: cannot evaluate {_short(text)}: {err}") from None
    try:
        return _evaluate_node(tree.body, _allowed_names(), refuse)
    except RecursionError:
        raise ValueError(f"{key}: cannot evaluate {_short(text)}: nested too deeply") from None
    except TypeError as err:  # an unhashable dict key
        raise ValueError(f"{key}: cannot evaluate {_short(text)}: {err}") from None


def _short(text: str, most: int = 200) -> str:
    """``text`` quoted as a message shows it, cut to ``most`` characters."""
    return repr(text) if len(text) <= most else repr(text[:most]) + f"... ({len(text)} characters)"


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
    allowed = (
        ZOO_KEYS
        | FM2GYM_KEYS
        | (set(inspect.signature(cls.__init__).parameters) - {"self", "env", "kwargs"} - SET_BY_TRAIN)
    )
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

    out = {k: v for k, v in params.items() if k not in ZOO_KEYS | FM2GYM_KEYS}
    out["policy"] = params.get("policy", "MultiInputPolicy")
    for key in ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs"):
        if isinstance(out.get(key), str):
            out[key] = _eval_expression(out[key], key)
            if key.endswith("_kwargs") and not isinstance(out[key], dict):
                raise ValueError(f"{key} {params[key]!r}: expected a dict(...), got {out[key]!r}")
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
        value = _eval_expression(value, "normalize")
    if isinstance(value, dict):
        return dict(value)
    return {} if value else None


def monitor_kwargs(params: dict) -> dict:
    """Monitor's keyword arguments: the file's, and always ``info_keywords=("is_success",)``."""
    value = params.get("monitor_kwargs") or {}
    value = _eval_expression(value, "monitor_kwargs") if isinstance(value, str) else dict(value)
    keywords = tuple(value.get("info_keywords", ()))
    value["info_keywords"] = keywords + (("is_success",) if "is_success" not in keywords else ())
    return value


#: Counts SB3 needs at least one of (and PPO, which normalises its advantages, two of a batch and a rollout).
COUNTS = ("n_envs", "batch_size", "n_steps", "n_epochs", "buffer_size")
FRACTIONS = ("gamma", "gae_lambda", "tau")


def _whole(value, least: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= least


def check_values(algo: str, params: dict, where: str) -> None:
    """A ValueError (prefixed by ``where``) naming a setting of ``params`` (checked keys, overrides on top)
    whose value SB3 would refuse only after the envs are built or training has begun: a count under 1
    (:data:`COUNTS`), PPO's ``batch_size`` or ``n_steps * n_envs`` under 2, a negative ``learning_starts``, a
    :data:`FRACTIONS` value outside [0, 1], ``net_arch`` sizes that are not positive whole numbers, or a string
    setting that does not parse (:func:`_eval_expression`)."""

    def refuse(key, what, value=None):
        raise ValueError(f"{where}: {key} must be {what}, got {params.get(key) if value is None else value!r}")

    if "dapg" in params:
        from fm2gym.baselines.dapg import check_dapg

        try:
            check_dapg(algo, params["dapg"])
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from None

    for key in COUNTS:
        if key in params and not _whole(params[key], 1):
            refuse(key, "a whole number, at least 1")
    if "learning_starts" in params and not _whole(params["learning_starts"], 0):
        refuse("learning_starts", "a whole number, at least 0")
    n = params.get("n_timesteps", 1)
    if isinstance(n, bool) or not isinstance(n, int | float) or not 1 <= n < float("inf"):
        refuse("n_timesteps", "a number of steps, at least 1")
    for key in FRACTIONS:
        value = params.get(key, 0.0)
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
            refuse(key, "a number in [0, 1]")
    if algo == "ppo" and params.get("normalize_advantage", True):
        defaults = inspect.signature(algorithm(algo).__init__).parameters
        if params.get("batch_size", defaults["batch_size"].default) < 2:
            refuse("batch_size", "at least 2 for PPO, which normalises advantages over a batch")
        n_steps, n_envs = params.get("n_steps", defaults["n_steps"].default), params.get("n_envs", 1)
        if n_steps * n_envs < 2:
            raise ValueError(f"{where}: n_steps * n_envs must be at least 2 for PPO, got {n_steps} * {n_envs}")
    try:
        arch = (model_kwargs(params).get("policy_kwargs") or {}).get("net_arch")
    except ValueError as err:  # a string setting that does not parse, named by the setting
        raise ValueError(f"{where}: {err}") from None
    layers = arch if not isinstance(arch, dict) else [n for sizes in arch.values() for n in _as_list(sizes)]
    if arch is not None and not all(_whole(n, 1) for n in _as_list(layers)):
        refuse("policy_kwargs", "a net_arch of positive whole numbers (layer sizes)", arch)


def _as_list(value) -> list:
    return list(value) if isinstance(value, list | tuple) else [value]


def wrote_vecnormalize(record: dict) -> bool:
    """Whether the run of ``record`` (its ``run.json``) trained under VecNormalize, and so saved a
    ``vecnormalize.pkl``: its hyperparameters' ``normalize``. Only then is such a file unpickled."""
    params = record.get("hyperparams")
    return isinstance(params, dict) and normalize_kwargs(params) is not None
