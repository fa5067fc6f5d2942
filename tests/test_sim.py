"""The physics world alone: the planner's scene built in PyBullet, the hand following its commands."""

import numpy as np
import pytest

from fm2gym import sim
from fm2gym.scene import OBJECT_KINDS, sample_scene


@pytest.fixture(scope="module")
def world():
    w = sim.World()
    yield w
    w.close()


@pytest.mark.parametrize("kind", OBJECT_KINDS)
def test_the_scene_is_built_where_the_planner_put_it(world, kind):
    scene = sample_scene(2, kind, clutter=2)
    world.build(scene, scene.palm_rotation)
    pos, quat = world.object_pose()
    np.testing.assert_allclose(pos, scene.object.position, atol=1e-9)
    if kind != "sphere":  # a box and a cylinder keep their yaw; a ball is built unturned, its yaw immaterial
        np.testing.assert_allclose(np.abs(quat @ np.array(scene.object.quaternion)), 1.0, atol=1e-9)
    else:
        up = world.client.getMatrixFromQuaternion(quat)[6:9]  # the body's z axis in the world
        np.testing.assert_allclose(up, (0.0, 0.0, 1.0), atol=1e-9)
    np.testing.assert_allclose(world.palm_pose()[0], scene.palm_start, atol=1e-9)
    np.testing.assert_allclose(world.joint_state()[0], scene.start_angles, atol=1e-9)
    assert len(world.obstacles) == 2 and world.contacts() == []  # the hand starts in the air
    lo, hi = world.client.getAABB(world.object)
    half = (np.array(hi) - np.array(lo)) / 2
    if kind == "cylinder":  # the 48-sided hull, scaled to the cylinder (plus Bullet's collision margin)
        radius, half_height = scene.object.size
        assert half[2] == pytest.approx(half_height, abs=0.0025)
        assert radius <= half[0] <= np.sqrt(2) * radius + 0.0025  # Bullet's box around the turned hull's box


def test_the_hand_follows_its_commands_and_stays_still_without_them(world):
    scene = sample_scene(4, "box")
    world.build(scene, scene.palm_rotation)
    goal = np.asarray(scene.palm_start) + (0.0, 0.0, 0.02)
    angles = scene.hand.open_angles()
    world.command(goal, angles)
    for _ in range(int(1.0 / world.dt)):
        world.step()
    np.testing.assert_allclose(world.palm_pose()[0], goal, atol=2e-3)
    np.testing.assert_allclose(world.joint_state()[0], angles, atol=np.radians(2))
    rest = world.object_pose()[0]
    for _ in range(int(0.5 / world.dt)):
        world.step()
    np.testing.assert_allclose(world.object_pose()[0], rest, atol=1e-4)  # nothing touches it, it stays


def test_fingertips_lie_at_the_hands_forward_kinematics(world):
    scene = sample_scene(6, "sphere")
    world.build(scene, scene.palm_rotation)
    fk = scene.hand.forward(np.asarray(scene.start_angles), scene.palm_start, scene.palm_rotation)
    np.testing.assert_allclose(world.fingertips(), fk.points[:, -1], atol=1e-6)


def test_save_and_restore_give_the_same_steps(world):
    scene = sample_scene(8, "cylinder")
    world.build(scene, scene.palm_rotation)
    world.command(np.asarray(scene.palm_start) - (0.0, 0.0, 0.05), scene.hand.open_angles())
    state = world.save()
    runs = []
    for _ in range(2):
        world.restore(state)
        for _ in range(20):
            world.step()
        runs.append(np.concatenate([world.palm_pose()[0], world.joint_state()[0].ravel()]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_close_twice_is_safe():
    w = sim.World()
    w.close()
    w.close()
