"""Expert demonstrations as local Minari datasets: collect them, load them back, replay them.

``collect(env_id, episodes, out_dir)`` runs :class:`fm2gym.expert.FM2Expert` on episodes reset with seeds
``seed, seed + 1, ...`` and writes a Minari dataset under ``out_dir`` (never the hub). Each episode holds
``observations`` (a Dict of float32 arrays, one row per step plus the reset one), ``actions``, ``rewards``,
``terminations``, ``truncations`` and ``infos`` (reset plus every step): ``is_success`` and what the rewards
read (``env.reward_info_keys``, so that HER can recompute them on relabelled goals); its
reset seed is in its episode metadata (:func:`episode_seeds`). The environment travels in the dataset's env
spec, keyword arguments included, so ``dataset.recover_environment()`` rebuilds it (``import fm2gym`` is not
even needed: the spec names the entry point). How the data was collected is in the dataset metadata
(:func:`collection_info`).

The episodes are assembled here and written with ``minari.create_dataset_from_buffers`` rather than through
``minari.DataCollector``: in Minari 0.5.4 the collector needs JAX (``minari[create]``) for its step buffers, and it
writes every finished episode to its storage, with no way to drop a failed one, which ``successful_only`` needs.
The files are the same: the collector writes its buffers with the same storage call.

Minari itself is imported inside the functions, since it is an optional extra (``pip install fm2gym[demos]``).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
import threading
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import gymnasium as gym
    from minari import MinariDataset

__all__ = [
    "collect",
    "collection_info",
    "dataset_path",
    "default_dataset_id",
    "episode_seeds",
    "is_fm2gym_env",
    "load",
    "load_all",
    "remove_stale_folders",
    "replay",
]

ALGORITHM = "FM2Expert"
MAX_ATTEMPTS_PER_EPISODE = 5  # successful_only gives up after this many attempts per wanted episode
_METADATA_KEY = "fm2gym"  # the dataset metadata entry that collect writes
_TMP_PREFIX = ".collect-"  # the hidden folders that collections write in (Minari does not list them)
_LOCK = ".lock"  # held (flock) by the collecting process for as long as its folder lives
_UNLOCKED_GRACE_S = 60.0  # a folder without a lock file is a dead collection's once it is this old
# What collect records in the dataset metadata's _METADATA_KEY entry (collection_info checks them).
_INFO_KEYS = ("env_id", "env_kwargs", "seed", "episodes", "attempts", "successes", "success_rate", "successful_only")


def default_dataset_id(env_id: str) -> str:
    """The dataset id that :func:`collect` uses for ``env_id``, its version the env's:
    ``fm2gym/Grasp-v0`` -> ``fm2gym/grasp/expert-v0``, ``fm2gym/Grasp-v1`` -> ``fm2gym/grasp/expert-v1``."""
    namespace, _, name = env_id.rpartition("/")
    name, _, version = name.rpartition("-v")
    if not (name and version.isdigit()):
        name, version = env_id.rpartition("/")[2], "0"
    return f"{namespace or 'fm2gym'}/{name.lower()}/expert-v{version}"


def is_fm2gym_env(env_id: str) -> bool:
    """Whether ``env_id`` is a registered Gymnasium id of an fm2gym environment (its entry point is in fm2gym,
    or is :class:`fm2gym.envs.grasp_env.FM2GraspEnv` or a subclass): the environments the FM2 expert drives."""
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    if not isinstance(env_id, str) or env_id not in gym.registry:
        return False
    entry = gym.spec(env_id).entry_point
    if isinstance(entry, str):
        if entry.partition(":")[0].split(".")[0] == "fm2gym":
            return True
        try:
            entry = load_env_creator(entry)
        except Exception:  # a module that does not import: not one of ours
            return False
    from fm2gym.envs.grasp_env import FM2GraspEnv

    return isinstance(entry, type) and issubclass(entry, FM2GraspEnv)


def dataset_path(dataset_id: str, out_dir: str | Path) -> Path:
    """Where the dataset ``dataset_id`` lives under ``out_dir``; ValueError if the id is not Minari's
    ``namespace/name-vN``."""
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # Minari 0.5.4 fails with a TypeError on an id without "-vN"
        raise ValueError(
            f"dataset_id {dataset_id!r} is not a Minari dataset id: expected 'namespace/name-vN', "
            "e.g. 'fm2gym/grasp/expert-v0'"
        ) from None
    return Path(out_dir).resolve() / dataset_id


@contextlib.contextmanager
def _datasets_path(path: Path):
    """Point Minari's storage root (the env var ``MINARI_DATASETS_PATH``) at ``path`` for the block."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(path)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _episode(env, expert, seed: int):
    """One expert episode from ``seed`` as a Minari ``EpisodeBuffer``, and whether it succeeded."""
    from minari.data_collector.episode_buffer import EpisodeBuffer

    obs, info = env.reset(seed=seed)
    observations = {key: [np.array(value)] for key, value in obs.items()}
    actions, rewards, terminations, truncations = [], [], [], []
    success = [bool(info["is_success"])]
    keys = env.unwrapped.reward_info_keys
    reward_infos = {key: [np.array(info[key])] for key in keys}
    done = False
    while not done:
        action, _ = expert.predict(obs, deterministic=True)
        action = np.array(action, dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        for key, value in obs.items():
            observations[key].append(np.array(value))
        actions.append(action)
        rewards.append(float(reward))
        terminations.append(bool(terminated))
        truncations.append(bool(truncated))
        success.append(bool(info["is_success"]))
        for key in keys:
            reward_infos[key].append(np.array(info[key]))
        done = terminated or truncated
    buffer = EpisodeBuffer(
        seed=seed,
        observations=observations,
        actions=actions,
        rewards=rewards,
        terminations=terminations,
        truncations=truncations,
        infos={"is_success": np.array(success)} | {k: np.stack(v) for k, v in reward_infos.items()},
    )
    return buffer, success[-1]


def collect(
    env_id: str,
    episodes: int,
    out_dir: str | Path,
    dataset_id: str | None = None,
    seed: int = 0,
    successful_only: bool = False,
    env_kwargs: dict | None = None,
    progress: bool = True,
) -> Path:
    """Write a Minari dataset of ``episodes`` FM2-expert episodes of ``env_id`` under ``out_dir``; returns its folder.

    Attempt ``i`` is reset with seed ``seed + i``. With ``successful_only`` failed attempts are dropped and
    collection goes on until ``episodes`` have succeeded, giving up (RuntimeError) after
    ``MAX_ATTEMPTS_PER_EPISODE * episodes`` attempts. ``env_kwargs`` go to ``gym.make`` (e.g. ``{"object": "box"}``)
    and must be JSON values, since they travel in the dataset's env spec. ``dataset_id`` defaults to
    :func:`default_dataset_id`. The dataset is written in a hidden temporary folder inside ``out_dir`` and moved to
    ``out_dir/dataset_id`` only when complete. Ctrl-C and SIGTERM remove that folder on their way out; a
    collection killed outright (SIGKILL, a power cut) leaves it, and the next collection into ``out_dir``
    removes it (each folder is locked by its living collector; :func:`remove_stale_folders`).
    """
    import gymnasium as gym
    import minari

    import fm2gym
    from fm2gym.expert import FM2Expert

    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive whole number of episodes, got {episodes!r}")
    known = ", ".join(i for i in gym.registry if i.startswith("fm2gym/"))
    if env_id not in gym.registry:
        raise ValueError(f"env_id {env_id!r} is not a registered Gymnasium id; expected one of: {known}")
    if not is_fm2gym_env(env_id):
        raise ValueError(
            f"env_id {env_id!r} is not an fm2gym environment (its entry point is {gym.spec(env_id).entry_point!r}), "
            f"and the FM2 expert drives fm2gym's only; expected one of: {known}"
        )
    env_kwargs = dict(env_kwargs or {})
    try:
        json.dumps(env_kwargs)
    except TypeError as err:
        raise ValueError(
            f"env_kwargs must be JSON values (they are stored in the dataset), got {env_kwargs!r}"
        ) from err
    if Path(out_dir).exists() and not Path(out_dir).is_dir():
        raise ValueError(f"out_dir {str(out_dir)!r} is an existing file, not a folder (a Minari storage root)")
    dataset_id = dataset_id or default_dataset_id(env_id)
    final = dataset_path(dataset_id, out_dir)
    if final.exists():
        raise ValueError(f"a dataset already exists at {final}; pass another dataset_id or out_dir")

    out_dir = Path(out_dir).resolve()  # Minari joins a relative storage root onto itself
    out_dir.mkdir(parents=True, exist_ok=True)
    remove_stale_folders(out_dir)
    tmp = Path(tempfile.mkdtemp(prefix=_TMP_PREFIX, dir=out_dir))
    lock = _hold_lock(tmp, create=True)
    previous_handler = _exit_on_sigterm()
    env = None
    try:
        with _datasets_path(tmp):
            env = gym.make(env_id, **env_kwargs)
            expert = FM2Expert(env)
            with warnings.catch_warnings():  # no author, e-mail or code link to give
                warnings.filterwarnings("ignore", message=r"`(author|author_email|code_permalink)` is set to None")
                dataset = minari.create_dataset_from_buffers(
                    dataset_id,
                    [],
                    env=env,
                    eval_env=env.spec,
                    algorithm_name=ALGORITHM,
                    description="(being collected)",
                    requirements=[f"fm2gym=={fm2gym.__version__}"],
                )
            kept, attempts, successes = 0, 0, 0
            max_attempts = MAX_ATTEMPTS_PER_EPISODE * episodes if successful_only else episodes
            bar = _progress(episodes, f"collecting {env_id}", progress)
            try:
                while kept < episodes:
                    if attempts == max_attempts:
                        raise RuntimeError(
                            f"only {successes} of {attempts} expert episodes of {env_id} {env_kwargs} succeeded, "
                            f"wanted {episodes} successful ones; collect fewer episodes or without successful_only"
                        )
                    buffer, success = _episode(env, expert, seed + attempts)
                    attempts, successes = attempts + 1, successes + success
                    bar.set_postfix(attempts=attempts, success=f"{successes / attempts:.0%}", refresh=False)
                    if success or not successful_only:
                        dataset.update_dataset_from_buffer([buffer])
                        kept += 1
                        bar.update(1)
                    else:
                        bar.refresh()
            finally:
                bar.close()
            info = {
                "env_id": env_id,
                "env_kwargs": env_kwargs,
                "algorithm_name": ALGORITHM,
                "seed": seed,
                "episodes": kept,
                "attempts": attempts,
                "successes": successes,
                "success_rate": successes / attempts,
                "successful_only": bool(successful_only),
            }
            rule = "kept only the successful ones" if successful_only else "kept all"
            description = (
                f"FM2 expert (fm2gym.expert.FM2Expert) demonstrations on {env_id} with env kwargs {env_kwargs}: "
                f"{attempts} attempts reset with seeds {seed}..{seed + attempts - 1}, {successes} successful "
                f"({successes / attempts:.0%}), {rule} ({kept} episodes). Each episode's reset seed is in its "
                f"metadata; dataset.recover_environment() rebuilds the environment with these kwargs."
            )
            dataset.storage.update_metadata({"description": description, _METADATA_KEY: info})
        env.close()
        env = None
        final.parent.mkdir(parents=True, exist_ok=True)
        if final.exists():
            raise FileExistsError(f"a dataset appeared at {final} during the collection; it was left as it was")
        _copy_namespace_metadata(tmp, out_dir, dataset_id)
        shutil.move(str(tmp / dataset_id), str(final))
    finally:
        if env is not None:
            env.close()
        shutil.rmtree(tmp, ignore_errors=True)
        lock.close()
        if previous_handler is not None:
            signal.signal(signal.SIGTERM, previous_handler)
    return final


def remove_stale_folders(out_dir: str | Path) -> list[Path]:
    """Remove the temporary folders that dead collections left in ``out_dir`` (killed by SIGKILL, say);
    returns them. A folder is a dead collection's when no process holds its lock, or, without a lock file,
    when it is older than a minute (the instant between creating a folder and locking it)."""
    removed = []
    for folder in Path(out_dir).glob(f"{_TMP_PREFIX}*"):
        if not folder.is_dir():
            continue
        lock_file = folder / _LOCK
        if lock_file.exists():
            try:
                probe = _hold_lock(folder)
            except BlockingIOError:
                continue  # a living collection
            probe.close()
        elif time.time() - folder.stat().st_mtime < _UNLOCKED_GRACE_S:
            continue
        shutil.rmtree(folder, ignore_errors=True)
        removed.append(folder)
    return removed


def _hold_lock(folder: Path, create: bool = False):
    """An exclusive, non-blocking lock on ``folder``'s lock file, held until the returned file is closed (or
    its process dies). Raises BlockingIOError when another process holds it. With ``create`` the lock file is
    locked under another name and then renamed, so that no other process ever sees it unlocked."""
    import fcntl

    path = folder / (f"{_LOCK}.new" if create else _LOCK)
    f = open(path, "a")  # noqa: SIM115 - held open for the collection's lifetime
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        raise
    if create:
        os.replace(path, folder / _LOCK)
    return f


def _exit_on_sigterm():
    """Make SIGTERM raise SystemExit in the main thread, so that a collection cleans up on its way out as on
    Ctrl-C; returns the handler to restore (None off the main thread, where no handler can be set)."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def _exit(signum, frame):
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, _exit)
    return signal.SIG_DFL if previous is None else previous


def _progress(total: int, desc: str, enabled: bool):
    """A tqdm bar over ``total`` episodes (disabled when not ``enabled``)."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="episode", disable=not enabled)


def _copy_namespace_metadata(src: Path, dst: Path, dataset_id: str) -> None:
    """Give each namespace folder of ``dataset_id`` under ``dst`` the ``namespace_metadata.json`` that Minari wrote
    under ``src``, where it has none, so that ``minari`` lists the datasets of ``dst``."""
    parts = dataset_id.split("/")[:-1]
    for depth in range(1, len(parts) + 1):
        folder = Path(*parts[:depth])
        meta = src / folder / "namespace_metadata.json"
        if meta.exists() and not (dst / folder / meta.name).exists():
            (dst / folder).mkdir(parents=True, exist_ok=True)
            shutil.copyfile(meta, dst / folder / meta.name)


def load(dataset_id: str, out_dir: str | Path) -> MinariDataset:
    """The Minari dataset ``dataset_id`` stored under ``out_dir`` (``minari.load_dataset`` with that storage root).

    A missing dataset is a FileNotFoundError; one whose files cannot be read (a ``metadata.json`` that is not
    JSON or not Minari's, a truncated or foreign ``main_data.hdf5``) a ValueError naming the file and what is
    wrong, in place of json's, h5py's or Minari's own error. Its first episode is read as a check, since Minari
    opens the episodes' file only when they are read."""
    import minari

    path = dataset_path(dataset_id, out_dir)
    if not (path / "data").is_dir():
        raise FileNotFoundError(f"no Minari dataset {dataset_id!r} under {out_dir} (looked for {path / 'data'})")
    metadata = _read_metadata(dataset_id, path / "data")
    if metadata.get("data_format", "hdf5") == "hdf5":
        _check_hdf5(dataset_id, path / "data" / "main_data.hdf5")
    with _datasets_path(Path(out_dir).resolve()):
        try:
            dataset = minari.load_dataset(dataset_id)
            if dataset.total_episodes:
                list(dataset.storage.get_episodes(dataset.episode_indices[:1]))
        except Exception as err:  # Minari's KeyError, TypeError, AttributeError, ... on metadata it cannot use
            name = "main_data.hdf5" if isinstance(err, OSError) else "metadata.json"
            raise _unreadable(dataset_id, path / "data" / name, _first_line(err)) from None
    return dataset


def _unreadable(dataset_id: str, file: Path, why: str) -> ValueError:
    return ValueError(f"dataset {dataset_id!r}: {file} cannot be read: {why}; collect the dataset again")


def _first_line(err: BaseException) -> str:
    """``err``'s type and the first line of its message."""
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0]}" if text else type(err).__name__


def _read_metadata(dataset_id: str, data: Path) -> dict:
    """A dataset's ``metadata.json``, checked to be a JSON object (ValueError naming the file otherwise)."""
    file = data / "metadata.json"
    try:
        metadata = json.loads(file.read_text())
    except FileNotFoundError:
        raise _unreadable(dataset_id, file, "the file is missing") from None
    except (OSError, UnicodeDecodeError) as err:
        raise _unreadable(dataset_id, file, _first_line(err)) from None
    except json.JSONDecodeError as err:
        raise _unreadable(dataset_id, file, f"not JSON ({err})") from None
    if not isinstance(metadata, dict):
        raise _unreadable(dataset_id, file, f"it holds a JSON {type(metadata).__name__}, not Minari's metadata object")
    return metadata


def _check_hdf5(dataset_id: str, file: Path) -> None:
    """That ``file`` is an HDF5 file that opens (h5py checks its signature and its length); ValueError if not."""
    import h5py

    if not file.is_file():
        raise _unreadable(dataset_id, file, "the file is missing")
    try:
        with h5py.File(file, "r"):
            pass
    except OSError as err:  # h5py: "file signature not found", "truncated file: eof = ..."
        raise _unreadable(dataset_id, file, f"not a whole HDF5 file ({_first_line(err)})") from None


def _dataset_ids(root: Path) -> list[str]:
    """The ids of the datasets under the storage root ``root``: the non-hidden folders holding a ``data`` folder,
    as Minari finds them (``minari.list_local_datasets`` skips a dataset it cannot read, with a warning)."""
    ids = []

    def walk(folder: Path, parts: tuple[str, ...]):
        if (folder / "data").is_dir():
            ids.append("/".join(parts))
            return
        for child in sorted(folder.iterdir()):
            if child.is_dir() and not child.name.startswith("."):
                walk(child, (*parts, child.name))

    walk(root, ())
    return sorted(i for i in ids if i)


def load_all(out_dir: str | Path) -> list:
    """Every Minari dataset stored under ``out_dir`` (a storage root), in the order of their ids; a dataset that
    cannot be read is a ValueError naming its file (see :func:`load`), not left out."""
    if not Path(out_dir).is_dir():
        raise ValueError(f"{str(out_dir)!r} is not a directory of Minari datasets")
    ids = _dataset_ids(Path(out_dir).resolve())
    if not ids:
        raise ValueError(f"{str(out_dir)!r} holds no Minari dataset")
    return [load(i, out_dir) for i in ids]


def episode_seeds(dataset: MinariDataset) -> list[int | None]:
    """The reset seed of each episode of a Minari ``dataset``, in its order (None where none was recorded)."""
    metadata = dataset.storage.get_episode_metadata(dataset.episode_indices)
    return [None if m.get("seed") is None else int(m["seed"]) for m in metadata]


def collection_info(dataset: MinariDataset) -> dict:
    """How :func:`collect` made ``dataset``: env id and kwargs, seed, attempts, successes, success rate, ..."""
    info = dataset.storage.metadata.get(_METADATA_KEY)
    if info is None:
        raise ValueError(
            f"dataset {dataset.spec.dataset_id!r} was not made by fm2gym.demos.collect: no {_METADATA_KEY!r}"
        )
    missing = sorted(set(_INFO_KEYS) - set(info)) if isinstance(info, dict) else None
    if missing is None or missing:
        file = Path(dataset.storage.data_path) / "metadata.json"
        why = f"missing {missing}" if missing else f"a {type(info).__name__}, not a JSON object"
        raise _unreadable(dataset.spec.dataset_id, file, f"its {_METADATA_KEY!r} entry is {why}")
    return info


def replay(dataset: MinariDataset, episode_index: int, env: gym.Env | None = None) -> float:
    """Replay episode ``episode_index`` of ``dataset``: the largest absolute difference between its recorded
    observations and those of the environment reset with its recorded seed and stepped with its recorded actions.

    0 means the episode is reproduced exactly. ``inf`` when the replay ends (terminates or is truncated) at another
    step than the recording. ``env`` defaults to ``dataset.recover_environment()`` (closed afterwards).
    """
    if not -len(dataset) <= episode_index < len(dataset):
        raise ValueError(f"episode_index must be in [0, {len(dataset)}) for this dataset, got {episode_index}")
    episode = dataset[episode_index]
    seed = episode_seeds(dataset)[episode_index]
    if seed is None:
        raise ValueError(f"episode {episode_index} of {dataset.spec.dataset_id!r} has no recorded seed to replay")
    own = env is None
    env = dataset.recover_environment() if own else env
    try:
        obs, _ = env.reset(seed=seed)
        worst = _max_diff(obs, episode.observations, 0)
        n = len(episode.actions)
        for t in range(n):
            obs, _, terminated, truncated, _ = env.step(episode.actions[t])
            worst = max(worst, _max_diff(obs, episode.observations, t + 1))
            if (terminated or truncated) != (t == n - 1):
                return float("inf")
    finally:
        if own:
            env.close()
    return worst


def _max_diff(obs: dict, recorded: dict, t: int) -> float:
    """Largest absolute difference between the Dict observation ``obs`` and row ``t`` of ``recorded``."""
    if set(obs) != set(recorded):
        raise ValueError(f"observation keys {sorted(obs)} differ from the recorded {sorted(recorded)}")
    return max(float(np.max(np.abs(np.asarray(obs[k], np.float64) - recorded[k][t]), initial=0.0)) for k in obs)
