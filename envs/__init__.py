"""The fm2gym Gymnasium environments, installed as the subpackage ``fm2gym.envs``.

Registered when ``fm2gym`` is imported, or, when Gymnasium is not loaded yet, as soon as it is (so that
``import fm2gym.grid`` and the other planning modules load neither Gymnasium nor PyBullet; the entry
points are strings, so PyBullet loads only on ``gym.make``). The ids are made from three registries: each
task of :data:`TASK_IDS` (with its episode limit) and each of its versions (:data:`fm2gym.envs.tasks.TASKS`),
each reward with ids of its own (:data:`fm2gym.envs.rewards.REWARDS`: ``""`` sparse, ``"Dense"`` dense), and
each hand of :data:`fm2gym.hand.HANDS` (the first with no prefix, the others by name: ``FiveFinger``):
``fm2gym/Grasp-v1``, ``fm2gym/GraspDense-v1``, ``fm2gym/FiveFingerApproachGrasp-v2``, ... Every option of
:class:`fm2gym.envs.grasp_env.FM2GraspEnv` passes through ``gym.make(id, **options)``.
"""

from fm2gym.envs.rewards import REWARDS

from fm2gym.hand import HANDS

ENTRY_POINT = "fm2gym.envs.grasp_env:FM2GraspEnv"
#: The registered tasks: id name -> (``task=`` value, max episode steps).
TASK_IDS = {"Approach": ("approach", 150), "Grasp": ("grasp", 100), "ApproachGrasp": ("approach_grasp", 400)}


def _hand_prefix(name: str) -> str:
    """The id prefix of hand ``name``: none for the default hand, else its name in CamelCase."""
    return "" if name == next(iter(HANDS)) else "".join(w.capitalize() for w in name.split("_"))


#: (id suffix, ``reward_type=``) of each reward with ids of its own, and (id prefix, ``hand=``) of each hand.
REWARD_SUFFIXES = tuple((v[max(v)].id_suffix, name) for name, v in REWARDS.items() if v[max(v)].id_suffix is not None)
HAND_PREFIXES = tuple((_hand_prefix(name), name) for name in HANDS)


def _ids(prefix: str) -> list[str]:
    """The version-0 ids of the hand with id ``prefix``: each task with each reward that has ids of its own."""
    return [f"fm2gym/{prefix}{name}{suffix}-v0" for name in TASK_IDS for suffix, _ in REWARD_SUFFIXES]


ENV_IDS = _ids("")
FIVE_FINGER_IDS = [i for p, _ in HAND_PREFIXES if p for i in _ids(p)]
#: Every id's version 1, both hands (rewards that agree with success).
V1_IDS = [i.replace("-v0", "-v1") for i in ENV_IDS + FIVE_FINGER_IDS]
#: Every id's version 2: where the palm moves, its arrival time reaches the pre-grasp pose (Approach's latest);
#: Grasp's start jittered and its contacts within 4 mm (its latest).
V2_IDS = [i.replace("-v1", "-v2") for i in V1_IDS]
#: Version 3 of the ApproachGrasp ids (rewards that pay for the lift, sparse 0 exactly on success): their latest.
V3_IDS = [i.replace("-v2", "-v3") for i in V2_IDS if "ApproachGrasp" in i]


def latest_ids() -> list[str]:
    """Each id's newest version (both hands): what a benchmark should report."""
    newest = {}
    for i in ENV_IDS + FIVE_FINGER_IDS + V1_IDS + V2_IDS + V3_IDS:
        newest[i.rsplit("-v", 1)[0]] = i
    return list(newest.values())


def register_envs() -> list[str]:
    """Register every fm2gym id with Gymnasium (idempotent); returns them."""
    from fm2gym.envs.tasks import TASKS
    from gymnasium.envs.registration import register, registry

    for prefix, hand in HAND_PREFIXES:
        for name, (task, steps) in TASK_IDS.items():
            for suffix, reward in REWARD_SUFFIXES:
                for version in TASKS[task]:
                    env_id = f"fm2gym/{prefix}{name}{suffix}-v{version}"
                    if env_id not in registry:
                        kwargs = {"task": task, "reward_type": reward, "version": version}
                        kwargs |= {"hand": hand} if prefix else {}
                        register(env_id, entry_point=ENTRY_POINT, max_episode_steps=steps, kwargs=kwargs)
    return ENV_IDS + FIVE_FINGER_IDS + V1_IDS + V2_IDS + V3_IDS
