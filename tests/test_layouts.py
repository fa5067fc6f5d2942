"""Scene layouts (``fm2gym.layouts``): seeded solids around the object within their documented ranges."""

import math

import gymnasium as gym
import numpy as np
import pytest

import fm2gym  # noqa: F401 - registers the ids
from fm2gym import fm2
from fm2gym.layouts import (
    BIN_GAP,
    BIN_RIM,
    LAYOUTS,
    NEAR_GAP,
    NEAR_OBSTACLES,
    SHELF_BACK,
    SHELF_FRONT,
    SHELF_SIDE,
    SHELF_START,
    SHELF_START_HEIGHT,
    SHELF_TOP,
    bounding_radius,
    opening_bearing,
)
from fm2gym.planner import GraspPlanningError, plan_grasp
from fm2gym.planning.pipeline import plan_pregrasp
from fm2gym.scene import sample_scene


def horizontal_gap(box, obj) -> float:
    """The horizontal distance (m) from the object's bounding cylinder to the nearest point of an axis-aligned box."""
    centre, half = np.asarray(box.centre[:2]), np.asarray(box.half_extents[:2])
    nearest = np.clip(np.asarray(obj.position[:2]), centre - half, centre + half)
    return float(np.linalg.norm(nearest - np.asarray(obj.position[:2]))) - bounding_radius(obj)


def test_the_table_layout_is_the_scenes_as_before():
    for seed in range(5):
        assert sample_scene(seed, "random", clutter=3) == sample_scene(seed, "random", clutter=3, layout="table")
        assert sample_scene(seed, "random").obstacles == ()


@pytest.mark.parametrize("seed", range(12))
def test_near_obstacles_lie_3_to_8_cm_away_one_toward_the_start(seed):
    scene = sample_scene(seed, "random", layout="clutter_near", clutter=2)
    obj, near = scene.object, scene.obstacles[:NEAR_OBSTACLES]
    assert len(scene.obstacles) == NEAR_OBSTACLES + 2 and scene.layout == "clutter_near"
    for box in near:
        assert NEAR_GAP[0] - 1e-9 <= horizontal_gap(box, obj) <= NEAR_GAP[1] + 1e-9
        assert box.centre[2] - box.half_extents[2] == pytest.approx(scene.table_height)
    to_start = math.atan2(scene.palm_start[1] - obj.position[1], scene.palm_start[0] - obj.position[0])
    to_first = math.atan2(near[0].centre[1] - obj.position[1], near[0].centre[0] - obj.position[0])
    assert abs((to_first - to_start + math.pi) % (2 * math.pi) - math.pi) <= math.radians(20) + 1e-9


@pytest.mark.parametrize("seed", range(12))
def test_bin_walls_surround_the_object_open_above(seed):
    scene = sample_scene(seed, "random", layout="bin")
    obj, walls = scene.object, scene.obstacles
    assert len(walls) == 4
    gaps = [horizontal_gap(w, obj) for w in walls]
    assert all(BIN_GAP[0] - 1e-9 <= g <= BIN_GAP[1] + 1e-9 for g in gaps) and max(gaps) - min(gaps) < 1e-9
    rims = {round(w.centre[2] + w.half_extents[2], 9) for w in walls}
    assert len(rims) == 1 and BIN_RIM[0] <= rims.pop() <= BIN_RIM[1]
    # Every horizontal way out of the object meets a wall: the segment to a far point crosses one.
    far = np.asarray(obj.position) + np.array([[0.5, 0, 0], [-0.5, 0, 0], [0, 0.5, 0], [0, -0.5, 0]])
    line = np.linspace(obj.position, far, 200, axis=1)  # (4, 200, 3)
    low = line.copy()
    low[..., 2] = scene.table_height + 0.01
    assert all(min(w.signed_distance(seg).min() for w in walls) < 0 for seg in low)


@pytest.mark.parametrize("seed", range(12))
def test_the_shelf_opens_toward_the_start_under_its_top(seed):
    scene = sample_scene(seed, "random", layout="shelf")
    obj, walls = scene.object, scene.obstacles
    assert len(walls) == 4 and scene.layout == "shelf"
    centre, start = np.asarray(obj.position), np.asarray(scene.palm_start)
    front = (start - centre) * (1, 1, 0)
    assert SHELF_START[0] - 1e-9 <= np.linalg.norm(front) <= SHELF_START[1] + 1e-9
    assert SHELF_START_HEIGHT[0] <= start[2] - scene.table_height <= SHELF_START_HEIGHT[1]
    u = front / np.linalg.norm(front)
    v = np.array([-u[1], u[0], 0.0])
    r = bounding_radius(obj)

    def first_hit(direction, height):  # the distance (m) from the object's axis to the first wall that way
        p = centre * (1, 1, 0) + (0, 0, scene.table_height + height)
        d = np.linspace(0.0, 0.5, 5001)
        inside = np.min([w.signed_distance(p + np.outer(d, direction)) for w in walls], axis=0) < 0
        return float(d[np.argmax(inside)]) if inside.any() else math.inf

    # The sides and the back stand their documented gaps from the object; the front is open, under the top.
    assert SHELF_SIDE[0] - 0.002 <= first_hit(v, 0.05) - r <= SHELF_SIDE[1] + 0.002
    assert SHELF_SIDE[0] - 0.002 <= first_hit(-v, 0.05) - r <= SHELF_SIDE[1] + 0.002
    assert SHELF_BACK[0] - 0.002 <= first_hit(-u, 0.05) - r <= SHELF_BACK[1] + 0.002
    assert first_hit(u, 0.05) == math.inf and first_hit(u, start[2] - scene.table_height) == math.inf
    top = first_hit(np.array([0.0, 0.0, 1.0]), 0.0)
    assert SHELF_TOP[0] - 0.002 <= top <= SHELF_TOP[1] + 0.002 and top > start[2] - scene.table_height
    # The front edge: the sides and the top end 2-5 cm in front of the object's bounding cylinder.
    for wall in walls[1:]:
        front = float((np.asarray(wall.centre) - centre) @ u) + wall.half_extents[0]
        assert SHELF_FRONT[0] - 1e-9 <= front - r <= SHELF_FRONT[1] + 1e-9


def test_the_shelf_tilts_the_approach_where_its_top_leaves_no_room_above():
    tilted = planned = 0
    for seed in range(20):
        try:
            pre = plan_pregrasp(sample_scene(seed, "cylinder", layout="shelf"))
        except (fm2.NoPathError, GraspPlanningError) as err:  # no axis plans
            assert str(err).count("tilted") == 3
            continue
        planned += 1
        axis = pre.palm_rotation[:, 2]
        tilt = math.degrees(math.acos(-axis[2]))
        assert min(abs(tilt - t) for t in (0, 15, 30)) < 1e-6
        if tilt > 0:
            tilted += 1  # leaning toward the front, where the palm starts
            start = np.asarray(pre.scene.palm_start) - np.asarray(pre.scene.object.position)
            assert float(axis[:2] @ start[:2]) < 0
    assert tilted >= 3 and planned >= 15


@pytest.mark.parametrize("layout", LAYOUTS)
def test_each_layout_is_planned_and_seeded(layout):
    scene = sample_scene(7, "random", layout=layout)
    assert scene == sample_scene(7, "random", layout=layout)
    assert plan_grasp(scene).metrics["success"] == 1.0


def test_a_bad_layout_is_named():
    with pytest.raises(ValueError, match="layout must be one of"):
        sample_scene(0, layout="shelf_")
    with pytest.raises(ValueError, match="needs table=True"):
        sample_scene(0, layout="bin", table=False)
    with pytest.raises(ValueError, match="layout must be one of"):
        gym.make("fm2gym/Grasp-v2", layout="kitchen")


def test_the_env_builds_the_layouts_solids():
    env = gym.make("fm2gym/ApproachGrasp-v3", layout="bin", features="none")
    env.reset(seed=3)
    u = env.unwrapped
    assert u.scene.layout == "bin" and len(u.world.obstacles) == 4
    env.close()


def test_the_camera_looks_into_the_shelf():
    env = gym.make("fm2gym/Approach-v2", layout="shelf", render_mode="rgb_array", render_width=64, render_height=48)
    env.reset(seed=1)
    u = env.unwrapped
    opening = math.degrees(opening_bearing(u.scene))
    target = u.object_start + np.array([0.0, 0.0, 0.05])
    straight_in = u.world.render(64, 48, target, 0.45, opening + 90.0, -30.0)
    assert np.array_equal(env.render(), straight_in)  # the default yaw looks straight into the opening
    assert opening_bearing(sample_scene(1, layout="bin")) is None  # open above: the yaw is the world's
    env.close()
