"""Train an SB3 agent (PPO, SAC, TQC; HER for the goal-conditioned ids) on an fm2gym environment.

    python -m fm2gym.baselines.train --algo tqc --env fm2gym/Grasp-v1 --features fm2 --seed 0

Hyperparameters come from ``baselines/hyperparams/<algo>.yml`` (rl-baselines3-zoo's format; see
``baselines/config.py``), checked before anything is built. A run writes into ``--log-dir``/``<run name>``:

- ``model.zip`` (and ``vecnormalize.pkl`` when the file asks for normalisation), the final agent;
- ``checkpoints/`` every ``--checkpoint-freq`` steps, with the replay buffer, for ``--resume``;
- ``evaluations.npz``, SB3's EvalCallback record (timesteps, returns, lengths, successes) for the
  learning curves of ``evaluate.py``;
- ``monitor/`` (Monitor files with ``is_success``), ``tb/`` (TensorBoard), ``run.json`` (the settings,
  written at the start; its ``status`` becomes ``done``, ``interrupted`` when Ctrl-C or SIGTERM (a
  scheduler's kill, ``timeout``, Ray stopping a trial) stopped the run, or ``failed`` when a ``--vec-env
  subproc`` worker died (its ``error`` names the worker and its pid); the agent is saved in all three, and
  a failed run then exits non-zero).

Every file of the final save is written beside its place and moved there (:func:`atomic_write`), so an
interrupted save keeps the last good one. A run folder that already holds a run (``model.zip`` or
``run.json``) is refused unless ``--resume`` goes on from it or ``--overwrite`` trains afresh over it.

``--resume`` goes on from a checkpoint or ``model.zip`` of a run whose ``run.json`` (beside it, or above its
``checkpoints/``) trained the same algorithm, env id, reward type, features and normalisation; its
``vecnormalize.pkl`` is loaded only when that ``run.json`` says the run normalised. Loading an agent unpickles
it (SB3's format: the zip's data, the replay buffer, the normaliser), which can run any code: only load
agents you trust.

``--demos DIR`` seeds an off-policy agent's replay buffer with a Minari dataset of expert episodes
(``fm2gym collect``) before learning.

:func:`main` reads top to bottom: :func:`parse_args`, :func:`resolve_settings` (every setting checked before
anything is built), :func:`open_run_dir`, :func:`make_envs`, :func:`make_model` (new or resumed),
:func:`make_callbacks`, :func:`learn` and :func:`save`.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import shutil
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np
import torch
from fm2gym.baselines import config
from fm2gym.baselines.evaluate import check_out_dir
from fm2gym.envs.options import check_scene_pool
from fm2gym.envs.rewards import REWARDS
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

from fm2gym.help_format import HelpFormatter

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
    from stable_baselines3.common.vec_env import VecEnv


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line's options (``--help`` lists them); ``argv`` is ``sys.argv[1:]`` by default."""
    p = argparse.ArgumentParser(
        prog="python -m fm2gym.baselines.train",
        description=__doc__.split("\n\n")[0],
        formatter_class=HelpFormatter,
    )
    p.add_argument("--algo", required=True, help="ppo, sac or tqc")
    p.add_argument("--env", required=True, help="an fm2gym id, e.g. fm2gym/Grasp-v1")
    p.add_argument("--conf-file", default=None, help="hyperparameter file (default: baselines/hyperparams/<algo>.yml)")
    p.add_argument("--features", choices=["fm2", "none"], default=None, help="the FM2 features (default: fm2)")
    p.add_argument("--object", default=None, help="box, cylinder, sphere or random (default: random)")
    p.add_argument("--reward-type", choices=list(REWARDS), default=None, help="the env's reward (default: the id's)")
    p.add_argument(
        "--scene-pool",
        type=int,
        default=None,
        help="train on N fixed scenes, each planned once (the env's scene_pool; default 0: a new scene every "
        "episode); evaluation draws new scenes",
    )
    p.add_argument(
        "--hyperparams",
        type=json.loads,
        default=None,
        help="JSON overrides of the file's settings, checked as they are",
    )
    p.add_argument("--n-timesteps", type=int, default=None, help="override the file's n_timesteps")
    p.add_argument("--n-envs", type=int, default=None, help="override the file's n_envs")
    p.add_argument("--seed", type=int, default=0, help="training seed (the evaluation env: seed + 10000)")
    p.add_argument("--log-dir", type=Path, default=Path("runs/train"), help="where the run folder is made")
    p.add_argument("--name", default=None, help="run name (default: <algo>_<env>_<features>_s<seed>)")
    p.add_argument(
        "--eval-freq",
        type=int,
        default=5000,
        help="evaluate every this many steps, and at the end of a shorter run (0: never)",
    )
    p.add_argument("--eval-episodes", type=int, default=10, help="episodes per periodic evaluation")
    p.add_argument("--checkpoint-freq", type=int, default=10000, help="0: no checkpoints")
    p.add_argument(
        "--resume",
        type=Path,
        default=None,
        help="a checkpoint or model .zip to continue from (with --name: same run). It and the files beside it are "
        "unpickled, which can run any code: only load agents you trust",
    )
    p.add_argument("--overwrite", action="store_true", help="train afresh into a run folder that already holds a run")
    p.add_argument("--demos", type=Path, default=None, help="a Minari dataset directory (fm2gym collect --out)")
    p.add_argument("--vec-env", choices=["dummy", "subproc"], default="dummy", help="SB3's vector env class")
    p.add_argument("--no-progress-bar", action="store_true", help="no tqdm bar (for logs)")
    p.add_argument("--torch-threads", type=int, default=1, help="PyTorch threads (1: runs side by side scale)")
    p.add_argument("--verbose", type=int, default=0, help="SB3's verbosity (0, 1 or 2)")
    return p.parse_args(argv)


@dataclass
class Settings:
    """One run's resolved settings: the algorithm, its hyperparameters and constructor arguments, the step
    budget, the environments' keyword arguments and the run folder."""

    cls: type
    params: dict  # the file's settings with the --hyperparams overrides on top (run.json's "hyperparams")
    kwargs: dict  # the algorithm's constructor arguments, from params
    n_timesteps: int
    n_envs: int
    env_kwargs: dict
    name: str
    run_dir: Path


#: ``main``'s hook: called with the model, its training env, the settings and the run record before learning.
BeforeLearning = Callable[["BaseAlgorithm", "VecEnv", Settings, dict], None]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread as Ctrl-C raises KeyboardInterrupt: training stops and is saved."""


class WorkerDied(RuntimeError):
    """A ``--vec-env subproc`` worker died during training; the agent was saved before this was raised."""


class StopSignals:
    """While entered (in the main thread; elsewhere it does nothing), SIGTERM raises :class:`Terminated` once,
    while ``armed``; a SIGTERM after that (during the final save) is only recorded in ``received``."""

    def __init__(self):
        self.armed, self.received, self._previous = True, None, None

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)

    def _handle(self, signum: int, frame) -> None:
        self.received = signal.Signals(signum).name
        if self.armed:
            self.armed = False
            raise Terminated(self.received)


def main(argv: Sequence[str] | None = None, before_learning: BeforeLearning | None = None) -> Path:
    """Train one agent as the command line ``argv`` asks (see the module docstring); returns its run folder.
    ``before_learning(model, env, settings, run)``, where given, is called once everything is built (after
    DAPG's cloning), before the first step: a diagnosis's hook. Raises :class:`WorkerDied` (after saving the
    agent) when a SubprocVecEnv worker died."""
    args = parse_args(argv)
    settings = resolve_settings(args)  # everything checked: a typo stops the run before an env is built
    open_run_dir(settings.run_dir, args)
    torch.set_num_threads(args.torch_threads)
    with StopSignals() as stop:
        env, eval_env = make_envs(args, settings)
        model = make_model(args, settings, env)
        callbacks = make_callbacks(args, settings, model, env, eval_env)
        run = run_record(args, settings)
        if "dapg" in settings.params:  # the expert's demonstrations: BC first, then a decaying BC term
            dapg, demo_record = make_dapg(args, settings, model)
            callbacks.append(dapg)
            run.update(demo_record)
        if before_learning is not None:
            before_learning(model, env, settings, run)
        start = time.perf_counter()
        run.update(learn(args, settings, model, callbacks, run, stop))  # a SIGTERM after it lets the save finish
        wall = time.perf_counter() - start
        save(settings.run_dir, model, env, run, wall)
        close_envs(env, eval_env, force=run["status"] != "done")
    saved = f"saved {settings.run_dir / 'model.zip'} after {model.num_timesteps} steps in {wall:.0f} s"
    if run["status"] == "failed":
        raise WorkerDied(f"{run['error']}; {saved}")
    print(saved + (f" ({run['status']} by {run['signal']})" if run.get("signal") else ""), file=sys.stderr)
    return settings.run_dir


def resolve_settings(args: argparse.Namespace) -> Settings:
    """The run's settings from the hyperparameter file, its overrides and the command line, every one checked
    (a ValueError names what is wrong); nothing is built or written yet."""
    _check_options(args)  # the command line's own values first: a count of 0 stops before any arithmetic on it
    cls = config.algorithm(args.algo)
    config.check_env_id(args.env)
    params = config.with_overrides(
        args.algo, config.read_hyperparams(args.algo, args.env, args.conf_file), args.hyperparams
    )
    kwargs = config.model_kwargs(params)
    config.check_values(args.algo, params, "hyperparameters")  # gamma in [0, 1], batch sizes, ...
    n_timesteps = int(args.n_timesteps if args.n_timesteps is not None else params["n_timesteps"])
    n_envs = int(args.n_envs if args.n_envs is not None else params.get("n_envs", 1))
    n_timesteps = _whole_rollouts(cls, kwargs, n_timesteps, n_envs)
    env_kwargs = _env_kwargs(args, params, kwargs)
    if "scene_pool" in env_kwargs:  # from --scene-pool or the file's env_kwargs: refused before a folder is made
        check_scene_pool(env_kwargs["scene_pool"])
    if args.resume is not None:
        _check_resume(args, params, env_kwargs)
    name = args.name or f"{args.algo}_{args.env.split('/')[-1]}_{env_kwargs['features']}_s{args.seed}"
    check_out_dir("--log-dir", args.log_dir)
    if (args.log_dir / name).exists() and not (args.log_dir / name).is_dir():
        raise ValueError(f"--name {name!r}: {str(args.log_dir / name)!r} is a file, not a run folder")
    return Settings(cls, params, kwargs, n_timesteps, n_envs, env_kwargs, name, args.log_dir / name)


def _env_kwargs(args: argparse.Namespace, params: dict, kwargs: dict) -> dict:
    """The environments' keyword arguments: the file's ``env_kwargs`` (an fm2gym addition to the zoo's keys),
    then the command line's choices; the fm2 reward's discount is the agent's."""
    env_kwargs = {"features": "fm2", "object": "random", **params.get("env_kwargs", {})}
    chosen = (
        ("features", args.features),
        ("object", args.object),
        ("reward_type", args.reward_type),
        ("scene_pool", args.scene_pool),
    )
    env_kwargs.update({k: v for k, v in chosen if v is not None})
    reward_type = env_kwargs.get("reward_type", gym.spec(args.env).kwargs.get("reward_type"))
    if reward_type == "fm2" and "gamma" not in env_kwargs:
        # Potential-based shaping leaves the optimal policy unchanged only at the agent's own discount.
        env_kwargs["gamma"] = float(kwargs.get("gamma", 0.99))
    return env_kwargs


# The command line's counts and their least values (0: never, for the frequencies).
_LEAST = {"n_timesteps": 1, "n_envs": 1, "eval_episodes": 1, "torch_threads": 1, "eval_freq": 0, "checkpoint_freq": 0}


def _check_options(args: argparse.Namespace) -> None:
    """A ValueError for a command-line count under its least value, or a ``--demos`` or ``--resume`` that cannot
    be used."""
    for name, least in _LEAST.items():
        value = getattr(args, name)
        if value is not None and value < least:
            raise ValueError(f"--{name.replace('_', '-')} must be at least {least}, got {value}")
    if args.demos is not None and args.algo == "ppo":
        raise ValueError(
            "--demos seeds a replay buffer: it needs an off-policy algorithm (sac or tqc); PPO learns from "
            'demonstrations with the dapg hyperparameter (--hyperparams \'{"dapg": {"demos": 25}}\')'
        )
    if args.demos is not None and not args.demos.is_dir():
        raise ValueError(f"--demos {str(args.demos)!r} is not a directory of Minari datasets")
    if args.resume is not None and not args.resume.is_file():
        raise ValueError(f"--resume {str(args.resume)!r} does not exist")


def _check_resume(args: argparse.Namespace, params: dict, env_kwargs: dict) -> None:
    """A ValueError unless the ``--resume`` checkpoint's run trained what this run asks for: the same algorithm,
    env id, reward type, features and normalisation (another would fail inside SB3's loader, or go on silently
    with a replay buffer of the old reward's transitions or a normaliser the agent never saw)."""
    where, record = checkpoint_run(args.resume)
    theirs = {"--algo": record.get("algo"), "--env": record.get("env_id")}
    ours = {"--algo": args.algo, "--env": args.env}
    if theirs == ours:  # the same id: the reward types default alike
        default = gym.spec(args.env).kwargs.get("reward_type")
        their_env = record.get("env_kwargs") or {}
        theirs |= {"--reward-type": their_env.get("reward_type", default), "--features": their_env.get("features")}
        ours |= {"--reward-type": env_kwargs.get("reward_type", default), "--features": env_kwargs["features"]}
        theirs["normalize"], ours["normalize"] = (
            config.wrote_vecnormalize(record),
            config.normalize_kwargs(params) is not None,
        )
        from fm2gym.baselines.dapg import dapg_settings

        theirs["dapg"], ours["dapg"] = (  # with their defaults: {demos: 25} is {demos: 25, noise: 0.0}
            None if d is None else dapg_settings(d)
            for d in ((record.get("hyperparams") or {}).get("dapg"), params.get("dapg"))
        )
    differ = [f"{key} {theirs[key]!r} (this run: {ours[key]!r})" for key in theirs if theirs[key] != ours[key]]
    if differ:
        raise ValueError(
            f"--resume {str(args.resume)!r} was trained with {', '.join(differ)} ({where}): resume it with the "
            "same settings, or train afresh"
        )


def checkpoint_run(checkpoint: Path) -> tuple[Path, dict]:
    """The ``run.json`` of the run that wrote ``checkpoint`` (beside a final model.zip, one folder above a
    checkpoint) and what it holds; a ValueError when there is none or it cannot be read."""
    for folder in (checkpoint.parent, checkpoint.parent.parent):
        path = folder / "run.json"
        if path.is_file():
            try:
                record = json.loads(path.read_text())
            except (OSError, ValueError) as err:
                raise ValueError(f"{path}: not a readable run record ({err})") from None
            if not isinstance(record, dict):
                raise ValueError(f"{path}: not a run record (a {type(record).__name__}, not a mapping)")
            return path, record
    raise ValueError(f"{str(checkpoint)!r}: no run.json beside it (or above its checkpoints) to say how it was trained")


def open_run_dir(run_dir: Path, args: argparse.Namespace) -> None:
    """Make the run folder; one that already holds a run is refused unless ``--resume`` or ``--overwrite``."""
    held = [f for f in ("model.zip", "run.json") if (run_dir / f).exists()]
    if held and args.resume is None and not args.overwrite:
        raise ValueError(
            f"{run_dir} already holds a run ({', '.join(held)}): pass --resume to go on from it, --overwrite to "
            "train afresh over it, or another --name"
        )
    run_dir.mkdir(parents=True, exist_ok=True)


def make_envs(args: argparse.Namespace, settings: Settings) -> tuple[VecEnv, VecEnv]:
    """The vectorised training environments, with Monitor (success logged), and one evaluation environment;
    both wrapped in VecNormalize when the file asks for normalisation (a resumed run's statistics reloaded)."""
    run_dir, n_envs = settings.run_dir, settings.n_envs
    # SubprocVecEnv workers import the id's package from its prefix: "fm2gym:fm2gym/Grasp-v1".
    env_id = f"fm2gym:{args.env}" if args.vec_env == "subproc" else args.env
    vec_cls = SubprocVecEnv if args.vec_env == "subproc" else DummyVecEnv
    monitor = config.monitor_kwargs(settings.params)
    logs = [run_dir / "monitor" / f"{i}.monitor.csv" for i in range(n_envs)]
    if args.resume is not None and all(f.is_file() for f in logs):
        monitor["override_existing"] = False  # a run resumed into its own directory appends to its episode log
    env = make_vec_env(
        env_id,
        n_envs=n_envs,
        seed=args.seed,
        env_kwargs=settings.env_kwargs,
        monitor_dir=str(run_dir / "monitor"),
        monitor_kwargs=monitor,
        vec_env_cls=vec_cls,
    )
    # The evaluation callback's env draws new scenes, as held-out evaluation does: no training scene pool.
    eval_kwargs = {k: v for k, v in settings.env_kwargs.items() if k != "scene_pool"}
    eval_env = make_vec_env(args.env, n_envs=1, seed=args.seed + 10_000, env_kwargs=eval_kwargs)
    norm = config.normalize_kwargs(settings.params)
    if norm is not None:
        saved = _beside(args.resume, "vecnormalize") if args.resume is not None else None
        if saved is not None:  # a resumed run keeps normalising as it did
            env = VecNormalize.load(str(saved), env)
        else:
            env = VecNormalize(env, **{"gamma": settings.kwargs.get("gamma", 0.99), **norm})
        eval_env = VecNormalize(
            eval_env, training=False, norm_obs=norm.get("norm_obs", True), norm_reward=False, gamma=env.gamma
        )
    return env, eval_env


def make_model(args: argparse.Namespace, settings: Settings, env: VecEnv) -> BaseAlgorithm:
    """The agent: new, or resumed from ``--resume`` (with its replay buffer if saved beside it); its replay
    buffer seeded with ``--demos``."""
    tb = str(settings.run_dir / "tb")
    if args.resume is not None:
        model = settings.cls.load(args.resume, env=env, tensorboard_log=tb)
        buffer = _beside(args.resume, "replay_buffer")
        if hasattr(model, "load_replay_buffer"):
            if buffer is not None:
                # A resumed run starts new episodes, so the buffer's last, unfinished one is rightly cut short
                # (truncate_last_traj, the default); SB3's warning about it says nothing to act on here.
                with warnings.catch_warnings():
                    warnings.filterwarnings("ignore", message="The last trajectory in the replay buffer")
                    model.load_replay_buffer(buffer)
            else:  # an empty buffer: collect afresh before learning again
                model.learning_starts = model.num_timesteps + int(settings.params.get("learning_starts", 100))
                print(f"no replay buffer beside {args.resume}: collecting again before learning", file=sys.stderr)
    else:
        model = settings.cls(env=env, seed=args.seed, verbose=args.verbose, tensorboard_log=tb, **settings.kwargs)
    if args.demos is not None:
        added = seed_replay_buffer(model, args.demos, args.env)
        print(f"seeded the replay buffer with {added} expert transitions from {args.demos}", file=sys.stderr)
    return model


def make_dapg(args: argparse.Namespace, settings: Settings, model: BaseAlgorithm) -> tuple[BaseCallback, dict]:
    """PPO with the FM2 expert's demonstrations (``dapg``, :mod:`fm2gym.baselines.dapg`): the episodes collected
    into the run's ``demos/`` (kept there for a resumed run; DART's, with ``noise`` or ``settle``, are arrays
    collected anew on a resume, the same by their seeds), the policy's mean fitted to them (a new run only),
    and the decaying behaviour-cloning callback; with what ``run.json`` records of them."""
    from fm2gym.baselines import dapg, dart
    from fm2gym.baselines.sweep_bc import DEMO_SEED, DEMO_SEED_STRIDE

    from fm2gym.demos import collect

    s = dapg.dapg_settings(settings.params["dapg"])
    folder = settings.run_dir / "demos"
    first = DEMO_SEED + args.seed * DEMO_SEED_STRIDE
    env_kwargs = {k: v for k, v in settings.env_kwargs.items() if k != "scene_pool"}  # the seeds' own scenes
    extras = {}  # what DART's demonstrations add to the record
    if dart.is_dart(s["noise"], s["settle"]):  # DART's arrays, not a dataset: collected again on a resume
        obs, actions, wins = dart.noisy_episodes(args.env, env_kwargs, s["demos"], first, s["noise"], s["settle"])
        dapg.check_keys(obs, model.observation_space)
        extras["demo_success"] = wins / s["demos"]
    else:
        if args.resume is None or _demo_episodes(folder) != s["demos"]:  # a resumed run keeps its own
            shutil.rmtree(folder, ignore_errors=True)
            collect(
                args.env, s["demos"], folder, "fm2gym/dapg/expert-v0", seed=first, env_kwargs=env_kwargs, progress=False
            )
        obs, actions = dapg.demo_arrays(folder, model.observation_space, model.action_space)
    record = {
        "dapg": s,
        "demo_episodes": s["demos"],
        "demo_steps": len(actions),
        "demo_seeds": [first, first + s["demos"] - 1],
        **extras,
    }
    if args.resume is None:
        losses = dapg.bc_pretrain(model, obs, actions, s, args.seed)
        record["bc_pretrain_loss"] = [losses[0], losses[-1]]
    callback = dapg.DecayingBC(obs, actions, s, args.seed)
    callback.rollouts = model.num_timesteps // (model.n_steps * model.n_envs)  # a resumed run's decay goes on
    return callback, record


def _demo_episodes(folder: Path) -> int | None:
    """How many episodes the Minari datasets in ``folder`` hold; None where there is none to read."""
    from fm2gym import demos

    try:
        return sum(d.total_episodes for d in demos.load_all(folder)) if folder.is_dir() else None
    except ValueError:
        return None


def make_callbacks(
    args: argparse.Namespace, settings: Settings, model: BaseAlgorithm, env: VecEnv, eval_env: VecEnv
) -> list[BaseCallback]:
    """Periodic evaluation (the learning curve, continued when resuming into the same folder) and checkpoints
    (for ``--resume``, with the replay buffer and the normaliser)."""
    run_dir, n_envs = settings.run_dir, settings.n_envs
    callbacks = []
    if args.eval_freq > 0:
        callbacks.append(
            EvalCallback(  # it syncs a VecNormalize evaluation env with the training statistics itself
                eval_env,
                n_eval_episodes=args.eval_episodes,
                # A run shorter than --eval-freq is still evaluated once, at its end (its learning curve).
                eval_freq=max(1, min(args.eval_freq, settings.n_timesteps) // n_envs),
                log_path=str(run_dir),
                best_model_save_path=None,
                deterministic=True,
                verbose=args.verbose,
            )
        )
        if args.resume is not None and (run_dir / "evaluations.npz").is_file():
            _continue_evaluations(callbacks[-1], run_dir / "evaluations.npz", model.num_timesteps, args.eval_episodes)
    if args.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, args.checkpoint_freq // n_envs),
                save_path=str(run_dir / "checkpoints"),
                name_prefix="model",
                save_replay_buffer=hasattr(model, "replay_buffer"),
                save_vecnormalize=isinstance(env, VecNormalize),
            )
        )
    return callbacks


def run_record(args: argparse.Namespace, settings: Settings) -> dict:
    """``run.json`` as written at the start: the settings and what the run goes on from, status ``running``."""
    return {
        "algo": args.algo,
        "env_id": args.env,
        "env_kwargs": settings.env_kwargs,
        "seed": args.seed,
        "n_envs": settings.n_envs,
        "n_timesteps": settings.n_timesteps,
        "hyperparams": settings.params,
        "conf_file": str(args.conf_file or config.HYPERPARAMS_DIR / f"{args.algo}.yml"),
        "demos": str(args.demos) if args.demos else None,
        "resumed_from": str(args.resume) if args.resume else None,
        "status": "running",
    }


def learn(
    args: argparse.Namespace,
    settings: Settings,
    model: BaseAlgorithm,
    callbacks: list[BaseCallback],
    run: dict,
    stop: StopSignals,
) -> dict:
    """Write ``run`` as ``run.json`` and train for the run's steps. Returns what ``run.json`` adds: the status
    ``done``; ``interrupted`` (with the ``signal``) when Ctrl-C or SIGTERM stopped it; or ``failed`` (with the
    ``error``) when a SubprocVecEnv worker died, the learner's agent being the last good one."""
    try:
        try:
            _write_json(settings.run_dir / "run.json", run)
            model.learn(
                total_timesteps=settings.n_timesteps,
                callback=callbacks,
                progress_bar=not args.no_progress_bar,
                reset_num_timesteps=args.resume is None,
                tb_log_name=settings.name,
            )
        except (EOFError, ConnectionError):  # a worker's pipe closed: which worker, if one died
            dead = dead_workers(model.get_env())
            if not dead:
                raise
            # Ctrl-C reaches the workers too, which then exit with 0; SIGTERM to the whole group kills them.
            if stop.received is None and any(code != 0 for _, _, code in dead):
                ended = "; ".join(f"worker {i} (pid {pid}) {_ended(code)}" for i, pid, code in dead)
                return {"status": "failed", "error": f"SubprocVecEnv {ended}"}
            return {"status": "interrupted", "signal": stop.received or "SIGINT"}
        finally:
            stop.armed = False  # a SIGTERM from here on is recorded only: the save is not cut short
    except KeyboardInterrupt as err:  # as in the zoo: Ctrl-C (and SIGTERM) stops training and keeps what was learnt
        return {"status": "interrupted", "signal": "SIGTERM" if isinstance(err, Terminated) else "SIGINT"}
    return {"status": "done"}


def dead_workers(env: VecEnv | None) -> list[tuple[int, int, int | None]]:
    """(index, pid, exit code) of each dead worker of a SubprocVecEnv ``env``, waiting up to 2 s for the
    process whose pipe closed to be seen ended; [] for other vector envs."""
    processes = getattr(env.unwrapped, "processes", []) if env is not None else []
    deadline = time.monotonic() + 2.0
    while processes and all(p.is_alive() for p in processes) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [(i, p.pid, p.exitcode) for i, p in enumerate(processes) if not p.is_alive()]


def _ended(exitcode: int | None) -> str:
    """How a process ended, from its exit code (negative: the signal that killed it)."""
    if exitcode is not None and exitcode < 0:
        try:
            return f"was killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"was killed by signal {-exitcode}"
    return f"exited with code {exitcode}"


def close_envs(*envs: VecEnv, force: bool = False) -> None:
    """Close ``envs``; with ``force`` (a run stopped mid-step, or one whose worker died), a SubprocVecEnv's
    workers are ended rather than asked to close, since a step they may still owe would block ``close``."""
    for env in envs:
        venv = env.unwrapped
        if force and isinstance(venv, SubprocVecEnv):
            for process in venv.processes:
                process.terminate()
            for process in venv.processes:
                process.join(timeout=5)
            for remote in venv.remotes:
                remote.close()
            venv.closed = True
        else:
            env.close()


def save(run_dir: Path, model: BaseAlgorithm, env: VecEnv, run: dict, wall: float) -> None:
    """Save the agent (its replay buffer and normaliser too, where it has them) and the final ``run.json``.

    Each file is written beside its place and then moved there: a second Ctrl-C during a save leaves the
    last good file, never a truncated one.
    """
    atomic_write(run_dir / "model.zip", model.save)
    if hasattr(model, "save_replay_buffer"):  # so that --resume model.zip goes on with what it had collected
        atomic_write(run_dir / "model_replay_buffer.pkl", model.save_replay_buffer)
    if isinstance(env, VecNormalize):
        atomic_write(run_dir / "vecnormalize.pkl", lambda p: env.save(str(p)))
    run.update(num_timesteps=int(model.num_timesteps), wall_time_s=wall)
    _write_json(run_dir / "run.json", run)


def _write_json(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` as indented JSON, by :func:`atomic_write`."""
    atomic_write(path, lambda p: p.write_text(json.dumps(data, indent=2, default=str)))


def _whole_rollouts(cls, kwargs: dict, n_timesteps: int, n_envs: int) -> int:
    """An on-policy algorithm learns in whole rollouts of ``n_steps * n_envs`` steps, past ``n_timesteps``
    if need be: the budget is rounded up to them (and said so), so that the run's record and its progress
    bar count the steps it takes."""
    n_steps = kwargs.get("n_steps", inspect.signature(cls).parameters.get("n_steps", inspect.Parameter).default)
    if not isinstance(n_steps, int) or n_timesteps % (n_steps * n_envs) == 0:
        return n_timesteps
    rounded = -(-n_timesteps // (n_steps * n_envs)) * n_steps * n_envs
    print(
        f"{cls.__name__} learns in rollouts of {n_steps} x {n_envs} steps: "
        f"--n-timesteps {n_timesteps} rounded up to {rounded}",
        file=sys.stderr,
    )
    return rounded


def atomic_write(path: Path, save: Callable[[Path], object]) -> None:
    """Write ``path`` by ``save(tmp)`` into a temporary file beside it (same suffix), then ``os.replace`` it
    there: an interrupted or failed save leaves the previous file as it was, and no temporary file."""
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        save(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _beside(checkpoint: Path, kind: str) -> Path | None:
    """The replay buffer or VecNormalize file saved with ``checkpoint``: CheckpointCallback's
    ``model_<kind>_<n>_steps.pkl`` beside ``model_<n>_steps.zip``, or, beside a final ``model.zip``,
    ``vecnormalize.pkl``. None when there is none."""
    names = [checkpoint.stem.replace("model", f"model_{kind}", 1) + ".pkl"]
    if kind == "vecnormalize":
        names += ["vecnormalize.pkl", "../vecnormalize.pkl"]
    for name in names:
        if (checkpoint.parent / name).is_file():
            return checkpoint.parent / name
    return None


def _continue_evaluations(callback: EvalCallback, path: Path, num_timesteps: int, episodes: int) -> None:
    """Resuming into the same run directory: the evaluations up to the checkpoint stay in evaluations.npz."""
    data = np.load(path)
    if "successes" not in data or data["results"].shape[1] != episodes:
        raise ValueError(f"{path}: its evaluations are not of {episodes} episodes with successes; resume with --name")
    keep = data["timesteps"] <= num_timesteps
    callback.evaluations_timesteps = list(data["timesteps"][keep])
    callback.evaluations_results = [list(r) for r in data["results"][keep]]
    callback.evaluations_length = [list(r) for r in data["ep_lengths"][keep]]
    callback.evaluations_successes = [list(r) for r in data["successes"][keep]]


def seed_replay_buffer(model: OffPolicyAlgorithm, dataset_dir: Path, env_id: str | None = None) -> int:
    """Add every transition of the Minari datasets in ``dataset_dir`` to ``model``'s replay buffer, with the
    infos its rewards read; a dataset collected on another id than ``env_id`` is refused.

    The agent must step one environment (``n_envs: 1``); HER's buffer receives whole episodes, so its
    relabelling works on the demonstrations too. Returns the number of transitions added.
    """
    if model.n_envs != 1:
        raise ValueError(f"--demos needs n_envs 1, the agent has {model.n_envs}")
    added = 0
    # What the env's rewards read of each info: HER recomputes them on relabelled goals.
    keys = model.get_env().get_attr("reward_info_keys")[0]

    from fm2gym import demos

    for dataset in demos.load_all(dataset_dir):
        spaces = (dataset.observation_space, dataset.action_space)
        if spaces != (model.observation_space, model.action_space):
            raise ValueError(
                f"--demos: dataset {dataset.spec.dataset_id!r} has observation/action spaces {spaces}, "
                f"the agent {(model.observation_space, model.action_space)} (another task or features setting?)"
            )
        made_by = dataset.spec.env_spec.id if dataset.spec.env_spec is not None else None
        if env_id is not None and made_by is not None and made_by != env_id:
            raise ValueError(
                f"--demos: dataset {dataset.spec.dataset_id!r} was collected on {made_by}, the agent trains on "
                f"{env_id} (their rewards may differ: collect on the agent's id)"
            )
        for episode in dataset.iterate_episodes():
            obs = episode.observations
            missing = [k for k in keys if k not in episode.infos]
            if missing:
                raise ValueError(
                    f"--demos: dataset {dataset.spec.dataset_id!r} lacks the infos {missing} that the rewards read "
                    "(collected before they were kept): collect it again"
                )
            for t in range(len(episode.actions)):
                terminated, truncated = bool(episode.terminations[t]), bool(episode.truncations[t])
                info = {k: episode.infos[k][t + 1] for k in keys}  # what step t returned
                model.replay_buffer.add(
                    {k: v[t][None] for k, v in obs.items()},
                    {k: v[t + 1][None] for k, v in obs.items()},
                    np.asarray(episode.actions[t])[None],
                    np.array([episode.rewards[t]]),
                    np.array([terminated or truncated]),
                    [info | {"TimeLimit.truncated": truncated and not terminated}],
                )
                added += 1
    return added


if __name__ == "__main__":
    try:
        main()
    except (ValueError, WorkerDied) as err:
        sys.exit(f"train.py: {err}")
    except Terminated:  # before training began: nothing to save
        print("train.py: stopped by SIGTERM before training began", file=sys.stderr)
        sys.exit(128 + signal.SIGTERM)
