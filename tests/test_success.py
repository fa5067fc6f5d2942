"""Success is what the env's docstring says it is: states that break one of its conditions are rejected.

Each case starts from a state the FM2 expert reached in physics and counted as a success, and breaks one
condition: force closure, fingertips only, the contact error, the palm's pose.
"""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from fm2gym.envs.tasks import precision_grasp

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.expert import FM2Expert


def _until_success(env_id: str, seed: int = 0):
    env = gym.make(env_id, object="box")
    expert = FM2Expert(env)
    obs, info = env.reset(seed=seed)
    for _ in range(env.spec.max_episode_steps):
        if info["is_success"]:
            return env, obs
        obs, _, _, _, info = env.step(expert.predict(obs)[0])
    raise AssertionError(f"the expert did not succeed on {env_id} seed {seed}")


@pytest.fixture(scope="module")
def grasp():
    """Grasp-v0 at the expert's successful step: the env, its fingertips' names and the contacts on the object."""
    env, _ = _until_success("fm2gym/Grasp-v0")
    u = env.unwrapped
    tips = [f"{f.name}_tip" for f in u.hand.fingers]
    yield u, tips, [c for c in u.contacts if c.other == "object"]
    env.close()


def test_the_expert_grasp_is_a_precision_grasp(grasp):
    u, tips, on_object = grasp
    grasped, error, epsilon = precision_grasp(u.task_context(), on_object)
    assert grasped and error <= u.contact_tolerance and epsilon > 1e-6


def test_fingertips_all_pushing_one_way_are_no_grasp(grasp):
    u, tips, on_object = grasp
    same = [dataclasses.replace(c, normal=on_object[0].normal.copy()) for c in on_object]
    grasped, _, epsilon = precision_grasp(u.task_context(), same)
    assert epsilon == pytest.approx(0.0, abs=1e-9) and not grasped  # no force closure


def test_another_link_on_the_object_is_no_precision_grasp(grasp):
    u, tips, on_object = grasp
    distal = next(name for name in u.world.link_names.values() if name.endswith("_distal"))
    extra = dataclasses.replace(on_object[0], link=distal, force=0.1)
    assert not precision_grasp(u.task_context(), [*on_object, extra])[0]


def test_a_contact_off_its_target_is_no_grasp(grasp):
    u, tips, on_object = grasp
    moved = [
        dataclasses.replace(c, position=c.position + (2 * u.contact_tolerance, 0.0, 0.0)) if c.link == tips[0] else c
        for c in on_object
    ]
    grasped, error, _ = precision_grasp(u.task_context(), moved)
    assert error > u.contact_tolerance and not grasped


def test_a_fingertip_off_the_object_is_no_grasp(grasp):
    u, tips, on_object = grasp
    grasped, error, epsilon = precision_grasp(u.task_context(), [c for c in on_object if c.link != tips[-1]])
    assert not grasped and error == float("inf") and epsilon == 0.0


def test_the_approach_palm_off_its_pose_is_no_success():
    env, obs = _until_success("fm2gym/Approach-v0")
    try:
        u = env.unwrapped
        assert u._info(obs)["is_success"]
        off = {k: v.copy() for k, v in obs.items()}
        off["achieved_goal"] = off["achieved_goal"] + np.array([0.0, 0.0, 1.5 * u.palm_tolerance], np.float32)
        assert not u._info(off)["is_success"]
    finally:
        env.close()
