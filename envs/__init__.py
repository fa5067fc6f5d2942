"""The fm2gym Gymnasium environments, installed as the subpackage ``fm2gym.envs``.

The PyBullet environments (``fm2gym/Approach-v0``, ``fm2gym/Grasp-v0``, ``fm2gym/ApproachGrasp-v0`` and their
``Dense`` variants) are built on the hand and planner modules and registered here when they exist; this
release ships the planning core only, so no id is registered yet.
"""
