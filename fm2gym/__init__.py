"""fm2gym: a Gymnasium benchmark for precision grasping planned by Fast Marching Square (FM2).

The planning core is importable on its own, without PyBullet::

    from fm2gym import fm2
    path = fm2.plan(occupancy, start, goal, spacing=0.01)
"""

from fm2gym.fm2 import NoPathError, Path, arrival_time, descend, plan, velocity_map

__version__ = "0.1.0"

__all__ = ["NoPathError", "Path", "arrival_time", "descend", "plan", "velocity_map", "__version__"]
