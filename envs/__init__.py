"""The fm2gym Gymnasium environments, installed as the subpackage ``fm2gym.envs``.

Registered when ``fm2gym`` is imported, or, when Gymnasium is not loaded yet, as soon as it is (so that
``import fm2gym.grid`` and the other planning modules load neither Gymnasium nor PyBullet; the entry
points are strings, so PyBullet loads only on ``gym.make``): ``fm2gym/Approach-v0``, ``fm2gym/Grasp-v0``,
``fm2gym/ApproachGrasp-v0`` with sparse rewards, and ``fm2gym/ApproachDense-v0``, ``fm2gym/GraspDense-v0``,
``fm2gym/ApproachGraspDense-v0`` with dense ones, and each of the six with the five-finger hand
(``hand="five_finger"``) as ``fm2gym/FiveFinger<name>-v0`` (``fm2gym/FiveFingerGrasp-v0``,
``fm2gym/FiveFingerGraspDense-v0``, ...). Each id has a v1 (:data:`V1_IDS`: the rewards' version 1, see the
env's Versions), which is what ``FM2GraspEnv`` builds by default; the ids whose palm moves (Approach and
ApproachGrasp, :data:`V2_IDS`) have a v2 as well, whose palm feature leads to the pre-grasp pose. Every option of
:class:`fm2gym.envs.grasp_env.FM2GraspEnv` passes through ``gym.make(id, **options)``.
"""

ENTRY_POINT = "fm2gym.envs.grasp_env:FM2GraspEnv"
TASK_IDS = {"Approach": ("approach", 150), "Grasp": ("grasp", 100), "ApproachGrasp": ("approach_grasp", 400)}


REWARDS = (("", "sparse"), ("Dense", "dense"))
HAND_PREFIXES = (("", "three_finger"), ("FiveFinger", "five_finger"))
ENV_IDS = [f"fm2gym/{name}{suffix}-v0" for name in TASK_IDS for suffix, _ in REWARDS]
FIVE_FINGER_IDS = [f"fm2gym/FiveFinger{name}{suffix}-v0" for name in TASK_IDS for suffix, _ in REWARDS]
#: Every id's version 1, both hands (rewards that agree with success): the latest of the grasp ids.
V1_IDS = [i.replace("-v0", "-v1") for i in ENV_IDS + FIVE_FINGER_IDS]
#: Version 2 of the ids whose palm moves (the palm's arrival time reaches the pre-grasp pose): their latest.
V2_IDS = [i.replace("-v1", "-v2") for i in V1_IDS if "Approach" in i]


def register_envs() -> list[str]:
    """Register every fm2gym id with Gymnasium (idempotent); returns them."""
    from gymnasium.envs.registration import register, registry

    for prefix, hand in HAND_PREFIXES:
        for name, (task, steps) in TASK_IDS.items():
            for suffix, reward in REWARDS:
                for version in (0, 1, 2) if name.startswith("Approach") else (0, 1):
                    env_id = f"fm2gym/{prefix}{name}{suffix}-v{version}"
                    if env_id not in registry:
                        kwargs = {"task": task, "reward_type": reward, "version": version}
                        kwargs |= {"hand": hand} if prefix else {}
                        register(env_id, entry_point=ENTRY_POINT, max_episode_steps=steps, kwargs=kwargs)
    return ENV_IDS + FIVE_FINGER_IDS + V1_IDS + V2_IDS
