"""Scene layouts (``fm2gym.layouts``): seeded solids around the object within their documented ranges."""

import math

import gymnasium as gym
import numpy as np
import pytest

import fm2gym  # noqa: F401 - registers the ids
from fm2gym.layouts import BIN_GAP, BIN_RIM, LAYOUTS, NEAR_GAP, NEAR_OBSTACLES, bounding_radius
from fm2gym.planner import plan_grasp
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
