"""The fm2gym Gymnasium environments, installed as the subpackage ``fm2gym.envs``.

Registered when ``fm2gym`` is imported, or, when Gymnasium is not loaded yet, as soon as it is (so that
``import fm2gym.grid`` and the other planning modules load neither Gymnasium nor PyBullet; the entry
points are strings, so PyBullet loads only on ``gym.make``): ``fm2gym/Approach-v0``, ``fm2gym/Grasp-v0``,
``fm2gym/ApproachGrasp-v0`` with sparse rewards, and ``fm2gym/ApproachDense-v0``, ``fm2gym/GraspDense-v0``,
``fm2gym/ApproachGraspDense-v0`` with dense ones. Every option of
:class:`fm2gym.envs.grasp_env.FM2GraspEnv` passes through ``gym.make(id, **options)``.
"""

ENTRY_POINT = "fm2gym.envs.grasp_env:FM2GraspEnv"
TASK_IDS = {"Approach": ("approach", 150), "Grasp": ("grasp", 100), "ApproachGrasp": ("approach_grasp", 400)}


REWARDS = (("", "sparse"), ("Dense", "dense"))
ENV_IDS = [f"fm2gym/{name}{suffix}-v0" for name in TASK_IDS for suffix, _ in REWARDS]


def register_envs() -> list[str]:
    """Register every fm2gym id with Gymnasium (idempotent); returns them."""
    from gymnasium.envs.registration import register, registry

    for name, (task, steps) in TASK_IDS.items():
        for suffix, reward in REWARDS:
            env_id = f"fm2gym/{name}{suffix}-v0"
            if env_id not in registry:
                register(
                    env_id,
                    entry_point=ENTRY_POINT,
                    max_episode_steps=steps,
                    kwargs={"task": task, "reward_type": reward},
                )
    return list(ENV_IDS)
