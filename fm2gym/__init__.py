"""fm2gym: a Gymnasium benchmark for precision grasping planned by Fast Marching Square (FM2).

The planning core is importable on its own, without PyBullet::

    from fm2gym import fm2
    path = fm2.plan(occupancy, start, goal, spacing=0.01)

and the environments through Gymnasium::

    import gymnasium as gym
    import fm2gym  # noqa: F401 - registers fm2gym/Approach-v0, Grasp-v0, ApproachGrasp-v0 and Dense variants
    env = gym.make("fm2gym/Grasp-v0", object="box", render_mode="rgb_array")
"""

from fm2gym.envs import ENV_IDS  # registers the environments (PyBullet loads only on gym.make)
from fm2gym.fm2 import NoPathError, Path, arrival_time, descend, plan, velocity_map

__version__ = "0.1.0"

__all__ = ["ENV_IDS", "NoPathError", "Path", "arrival_time", "descend", "plan", "velocity_map", "__version__"]
