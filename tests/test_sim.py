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


def test_the_links_are_hulls_or_exact_cylinders_as_the_hand_says():
    import pybullet

    from fm2gym.hand import HandSpec

    for hand, geometry in (
        (HandSpec.three_finger(), pybullet.GEOM_MESH),
        (HandSpec.five_finger(), pybullet.GEOM_CYLINDER),
    ):
        w = sim.World(hand)
        try:
            distal = next(j for j, name in w.link_names.items() if name == "index_distal")
            assert w.client.getCollisionShapeData(w.body, distal)[0][2] == geometry, hand.name
        finally:
            w.close()


@pytest.mark.parametrize("kind", ["box", "cylinder"])
def test_the_planners_closed_hand_is_no_nearer_the_object_than_bullets(kind):
    """The clearance the planner picks a five-finger grasp by (its model of the links: fm2gym.planner) is a
    lower bound of Bullet's at the plan's last pose: the physics touches no sooner than the planner thinks.
    Bullet's hull of a cylinder carries its collision margin (about 1 mm) around it, allowed for."""
    from fm2gym import planner
    from fm2gym.hand import HandSpec

    hand = HandSpec.five_finger()
    margin = 0.0011 if kind == "cylinder" else 0.0
    w = sim.World(hand)
    try:
        for seed in (0, 6):
            plan = planner.plan_grasp(sample_scene(seed, kind, hand=hand))
            q = plan.angles[-1]
            w.build(plan.scene, plan.palm_rotation, plan.pregrasp, q)
            closed = planner._closed_hand(hand, plan.pregrasp[None], plan.palm_rotation, q[None])
            planned = float(planner._final_clearance(hand, plan.scene, closed)[0])
            links = [j for j, name in w.link_names.items() if j >= 0 and not name.endswith("_tip")]
            bullet = min(p[8] for j in links for p in w.client.getClosestPoints(w.body, w.object, 0.02, linkIndexA=j))
            assert planned > 0.0005  # the plan keeps the links clear
            assert bullet >= planned - margin - 1e-4, (seed, planned, bullet)
    finally:
        w.close()
