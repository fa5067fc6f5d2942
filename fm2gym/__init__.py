"""fm2gym: a Gymnasium benchmark for precision grasping planned by Fast Marching Square (FM2).

The planning core is importable on its own, without PyBullet::

    from fm2gym import fm2
    path = fm2.plan(occupancy, start, goal, spacing=0.01)

and the environments through Gymnasium::

    import gymnasium as gym
    import fm2gym  # noqa: F401 - registers the ids: fm2gym/Grasp-v1, GraspDense-v1, ... and their v0
    env = gym.make("fm2gym/Grasp-v1", object="box", render_mode="rgb_array")
"""

import importlib.abc
import importlib.util
import sys

from fm2gym.envs import ENV_IDS, FIVE_FINGER_IDS, V1_IDS, V2_IDS, V3_IDS, register_envs
from fm2gym.fm2 import NoPathError, PlannedPath, arrival_time, descend, plan, velocity_map

__version__ = "0.1.0"


class _RegisterOnImport(importlib.abc.MetaPathFinder):
    """Registers the environments right after Gymnasium is first imported: ``import fm2gym`` then costs the
    planning modules alone, and ``gym.make("fm2gym/...")`` still works whichever of the two came first."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_register(module):
            exec_module(module)
            register_envs()

        spec.loader.exec_module = exec_then_register
        return spec


if "gymnasium" in sys.modules:
    register_envs()
elif not any(isinstance(f, _RegisterOnImport) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterOnImport())

__all__ = [
    "V1_IDS",
    "V2_IDS",
    "V3_IDS",
    "ENV_IDS",
    "FIVE_FINGER_IDS",
    "NoPathError",
    "PlannedPath",
    "arrival_time",
    "descend",
    "plan",
    "velocity_map",
    "__version__",
]
