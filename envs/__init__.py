"""The fm2gym Gymnasium environments, installed as the subpackage ``fm2gym.envs``.

Registered when ``fm2gym`` is imported (the entry points are strings, so PyBullet loads only on
``gym.make``): ``fm2gym/Approach-v0``, ``fm2gym/Grasp-v0``, ``fm2gym/ApproachGrasp-v0`` with sparse rewards,
and ``fm2gym/ApproachDense-v0``, ``fm2gym/GraspDense-v0``, ``fm2gym/ApproachGraspDense-v0`` with dense ones.
Every option of :class:`fm2gym.envs.grasp_env.FM2GraspEnv` passes through ``gym.make(id, **options)``.
"""

from gymnasium.envs.registration import register, registry

ENTRY_POINT = "fm2gym.envs.grasp_env:FM2GraspEnv"
TASK_IDS = {"Approach": ("approach", 150), "Grasp": ("grasp", 100), "ApproachGrasp": ("approach_grasp", 400)}


def register_envs() -> list[str]:
    """Register every fm2gym id (idempotent); returns them."""
    ids = []
    for name, (task, steps) in TASK_IDS.items():
        for suffix, reward in (("", "sparse"), ("Dense", "dense")):
            env_id = f"fm2gym/{name}{suffix}-v0"
            if env_id not in registry:
                register(
                    env_id,
                    entry_point=ENTRY_POINT,
                    max_episode_steps=steps,
                    kwargs={"task": task, "reward_type": reward},
                )
            ids.append(env_id)
    return ids


ENV_IDS = register_envs()
