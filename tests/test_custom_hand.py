"""A hand other than the stock ones: its own URDF and workspaces, the physics' fingertips at the planner's, and the
FM2 expert grasping with it.

Every test here caches into a temporary folder (``FM2GYM_CACHE``), so the workspaces of a changed spec are
computed afresh: about 13 s for a renamed three-finger hand and 26 s for one with 1.2 times longer fingers, on
a two-core machine. Those runs are marked slow; the default run builds the longer-fingered hand in physics
without planning and lets a renamed hand grasp once with the stock masks copied under its key.
"""

import dataclasses
import shutil

import gymnasium as gym
import numpy as np
import pytest

import fm2gym  # noqa: F401 - registers the ids
from fm2gym import sim, workspace
from fm2gym.expert import FM2Expert, run_episode
from fm2gym.hand import DEG, HandSpec
from fm2gym.planner import PlannerConfig
from fm2gym.scene import sample_scene
from fm2gym.urdf import asset_path, hand_urdf, urdf_path

STOCK = HandSpec.three_finger()
#: Every phalanx of the three-finger hand 1.2 times longer, the rest as it is (name included).
LONGER = dataclasses.replace(
    STOCK, fingers=tuple(dataclasses.replace(f, lengths=tuple(1.2 * v for v in f.lengths)) for f in STOCK.fingers)
)
#: The three-finger hand under a name of its own (no committed URDF of that name).
RENAMED = dataclasses.replace(STOCK, name="my_hand")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FM2GYM_CACHE", str(tmp_path))
    workspace._cached.cache_clear()  # masks of an earlier test's cache folder stay out of this one
    yield tmp_path
    workspace._cached.cache_clear()


def _tip_error(world: sim.World, spec: HandSpec, scene, palm, angles) -> np.ndarray:
    """Per finger, the distance (m) between the physics' fingertip centre and the planner's, the joints reset to
    ``angles`` (so no dynamics lag) with the palm at ``palm``."""
    world.build(scene, scene.palm_rotation, palm, angles)
    pos, quat = world.palm_pose()
    return np.linalg.norm(world.fingertips() - spec.fingertips(angles, pos, quat), axis=1)


def _successes(spec: HandSpec, seeds) -> int:
    env = gym.make("fm2gym/Grasp-v1", hand=spec)
    expert = FM2Expert(env)
    try:
        return sum(bool(run_episode(env, expert, seed)[0]["is_success"]) for seed in seeds)
    finally:
        env.close()


def test_a_stock_hand_loads_its_committed_urdf_and_any_other_a_generated_one(cache):
    assert urdf_path(STOCK) == asset_path(STOCK)
    assert urdf_path(HandSpec.five_finger()) == asset_path(HandSpec.five_finger())
    path = urdf_path(LONGER)
    assert path.parent == cache / "urdf" and path.read_text() == hand_urdf(LONGER)
    written = path.stat().st_mtime_ns
    assert urdf_path(LONGER) == path and path.stat().st_mtime_ns == written  # reused, not rewritten
    # Keyed by content: a renamed hand, or one simulated with exact cylinders, has a file of its own or shares
    # one with the same text; a damaged file is written again.
    assert urdf_path(RENAMED) not in (path, asset_path(STOCK)) and 'name="my_hand"' in urdf_path(RENAMED).read_text()
    exact = dataclasses.replace(STOCK, link_hulls=False)
    assert urdf_path(exact).read_text() == asset_path(STOCK).read_text()
    path.write_text("broken")
    assert urdf_path(LONGER).read_text() == hand_urdf(LONGER)
    assert sorted(p.name for p in (cache / "urdf").iterdir() if p.suffix == ".tmp") == []
    with pytest.raises(ValueError, match="no committed URDF for HandSpec 'three_finger_hand'"):
        asset_path(LONGER)


def test_a_changed_hand_has_workspaces_of_its_own():
    spacing = PlannerConfig().grasp_spacing
    names = {workspace.file_name(s, 0, spacing) for s in (STOCK, LONGER, RENAMED)}
    assert len(names) == 3
    assert not any((workspace.shipped_dir() / workspace.file_name(s, 0, spacing)).is_file() for s in (LONGER, RENAMED))


def test_the_physics_fingertips_are_the_planners_with_longer_fingers(cache, monkeypatch):
    scene = sample_scene(0, "box", hand=LONGER)
    palm = np.asarray(scene.palm_start)
    closing = LONGER.open_angles()
    closing[:, 1], closing[:, 2] = 55 * DEG, 80 * DEG  # every finger curled most of the way in
    poses = [LONGER.open_angles(), closing, *LONGER.sample_angles(np.random.default_rng(0), 10)]
    world = sim.World(LONGER)
    try:
        worst = max(float(_tip_error(world, LONGER, scene, palm, q).max()) for q in poses)
        assert worst < 5e-4, f"fingertips {worst * 1000:.3f} mm apart"
    finally:
        world.close()
    # The test's own check: with the stock hand's URDF (as when the file was picked by name) they are far apart.
    monkeypatch.setattr(sim, "urdf_path", lambda spec: asset_path(STOCK))
    world = sim.World(LONGER)
    try:
        assert _tip_error(world, LONGER, scene, palm, LONGER.open_angles()).min() > 0.015
    finally:
        world.close()


def test_a_renamed_hand_builds_and_the_expert_grasps_once(cache):
    # The stock hand's masks under the renamed hand's key (the same kinematics), so that none is computed here;
    # the slow test below computes them.
    spacing = PlannerConfig().grasp_spacing
    (cache / "workspaces").mkdir()
    for f in range(STOCK.n_fingers):
        shipped = workspace.shipped_dir() / workspace.file_name(STOCK, f, spacing)
        with (
            shipped.open("rb") as src,
            (cache / "workspaces" / workspace.file_name(RENAMED, f, spacing)).open("wb") as dst,
        ):
            shutil.copyfileobj(src, dst)
    assert _successes(RENAMED, [0]) == 1


@pytest.mark.slow
def test_the_expert_grasps_with_longer_fingers_and_the_plans_last_pose_matches(cache):
    from fm2gym.planner import plan_grasp

    scene = sample_scene(0, "box", hand=LONGER)
    plan = plan_grasp(scene)
    assert plan.metrics["success"]
    world = sim.World(LONGER)
    try:
        assert _tip_error(world, LONGER, plan.scene, plan.pregrasp, plan.angles[-1]).max() < 5e-4
    finally:
        world.close()
    assert _successes(LONGER, range(6)) >= 5  # measured: 20 of seeds 0-19


@pytest.mark.slow
def test_a_renamed_hand_computes_its_workspaces_and_the_expert_grasps(cache):
    assert _successes(RENAMED, range(6)) >= 5  # measured: 20 of seeds 0-19
    assert len(list((cache / "workspaces").glob(f"{RENAMED.key()}_*.npz"))) == RENAMED.n_fingers
