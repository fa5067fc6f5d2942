"""The two-phase FM2 grasp planner on seeded scenes: planned, collision-free, precise, deterministic."""

import dataclasses
import time

import numpy as np
import pytest

from fm2gym.contacts import SPHERE_CRADLE, contact_candidates, force_closure, grasp_quality
from fm2gym.fm2 import NoPathError
from fm2gym.grid import Box
from fm2gym.planner import GraspPlanningError, PlannerConfig, hand_points, plan_grasp
from fm2gym.scene import GraspObject, sample_scene


def _check(plan):
    """Every acceptance point of one plan; returns whether the grasp is reported successful."""
    spec, scene = plan.scene.hand, plan.scene
    # No hand point (centre lines every 2 mm, palm faces) inside a solid at any step.
    pts, _, _ = hand_points(spec, plan.followers, plan.palm_positions, plan.palm_rotation, link_step=0.002)
    assert scene.signed_distance(pts.reshape(-1, 3)).min() > 0
    # Each fingertip ends within 2 mm of its contact target.
    assert np.linalg.norm(plan.followers[-1, :, -1] - plan.tip_targets, axis=1).max() <= 0.002
    # The palm stays fixed while the fingers grasp.
    grasp = plan.phase == "grasp"
    assert grasp.any()
    np.testing.assert_array_equal(plan.palm_positions[grasp], np.broadcast_to(plan.pregrasp, (grasp.sum(), 3)))
    # Open (within 5 deg of the open angles) before the closing stage, closed after.
    close = np.nonzero(plan.phase == "close")[0]
    assert len(close), "the approach never reached its closing stage"
    before = plan.angles[close[0] - 1]
    assert np.degrees(np.abs(before - spec.open_angles()).max()) <= 5.0
    assert np.abs(plan.angles[-1] - spec.open_angles()).max() > np.abs(before - spec.open_angles()).max()
    # The phases come in order: open, close, grasp.
    order = {"open": 0, "close": 1, "grasp": 2}
    assert np.all(np.diff([order[p] for p in plan.phase]) >= 0)
    success = bool(plan.metrics["success"])
    if success:
        assert plan.metrics["epsilon"] > 0
        assert force_closure(plan.contacts, plan.normals, scene.object.position, scene.object.friction)
    return success


def _rate(kind, seeds, clutter=0):
    ok = 0
    for seed in seeds:
        try:
            ok += _check(plan_grasp(sample_scene(seed, kind, clutter=clutter)))
        except (NoPathError, GraspPlanningError):
            pass
    return ok / len(seeds)


@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_planner_plans_and_grasps_seeded_scenes(kind):
    assert _rate(kind, range(10)) >= 0.9


def test_planner_with_clutter():
    assert _rate("random", range(5), clutter=3) >= 0.8


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_planner_95_percent_of_50_scenes(kind):
    assert _rate(kind, range(50)) >= 0.95


@pytest.mark.slow
def test_planner_95_percent_of_20_cluttered_scenes():
    assert _rate("random", range(20), clutter=3) >= 0.95


def test_same_seed_same_plan():
    a, b = (plan_grasp(sample_scene(7, "cylinder", clutter=2)) for _ in range(2))
    np.testing.assert_array_equal(a.palm_positions, b.palm_positions)
    np.testing.assert_array_equal(a.angles, b.angles)
    np.testing.assert_array_equal(a.phase, b.phase)
    by_seed, by_rng = sample_scene(7, "box"), sample_scene(np.random.default_rng(7), "box")
    assert by_seed.seed == 7 and by_rng.seed is None
    assert dataclasses.replace(by_rng, seed=7) == by_seed


def test_planning_time_is_reported_by_stage():
    scene = sample_scene(3, "box")
    start = time.perf_counter()
    m = plan_grasp(scene).metrics
    wall = time.perf_counter() - start
    stages = ["contacts", "approach_grid", "approach_waves", "approach_descent", "approach_laws"]
    stages += ["grasp_fm2", "grasp_ik", "metrics"]
    assert sorted(k[5:] for k in m if k.startswith("time_") and k != "time_total") == sorted(stages)
    assert all(m[f"time_{s}"] > 0 for s in stages)
    # Each stage timed once, none twice: the stages' sum is no more than the call's own wall time.
    assert m["time_total"] == pytest.approx(sum(m[f"time_{s}"] for s in stages)) and m["time_total"] <= wall


def test_start_inside_an_obstacle_raises_no_path_error():
    scene = sample_scene(1, "box")
    wall = Box(scene.palm_start, (0.03, 0.03, 0.03))
    with pytest.raises(NoPathError, match="start"):
        plan_grasp(dataclasses.replace(scene, obstacles=(wall,)))


def test_enclosed_object_raises_no_path_error():
    scene = sample_scene(2, "sphere")
    x, y, _ = scene.object.position
    walls = (  # four walls and a roof around the object, 18 cm inside: room for the hand, no way in
        Box((x + 0.1, y, 0.17), (0.01, 0.11, 0.17)),
        Box((x - 0.1, y, 0.17), (0.01, 0.11, 0.17)),
        Box((x, y + 0.1, 0.17), (0.11, 0.01, 0.17)),
        Box((x, y - 0.1, 0.17), (0.11, 0.01, 0.17)),
        Box((x, y, 0.35), (0.11, 0.11, 0.01)),
    )
    outside = (x + 0.3, y, 0.3)
    with pytest.raises(NoPathError, match="goal .* unreachable"):
        plan_grasp(dataclasses.replace(scene, obstacles=walls, palm_start=outside))


def test_fingertips_that_would_touch_each_other_are_no_grasp():
    scene = sample_scene(0, "cylinder")
    thin = dataclasses.replace(scene.object, size=(0.001, scene.object.size[1]))  # 2 mm across
    with pytest.raises(GraspPlanningError, match="the fingertips would touch each other"):
        plan_grasp(dataclasses.replace(scene, object=thin))


def test_too_big_an_object_raises_grasp_planning_error():
    scene = sample_scene(4, "box")
    big = GraspObject("box", (0.06, 0.06, 0.03), (0.0, 0.0, 0.03))
    with pytest.raises(GraspPlanningError, match="no feasible precision grasp"):
        plan_grasp(dataclasses.replace(scene, object=big))


def test_contact_candidates_have_barycentre_at_centre_and_force_closure():
    for kind, size in (("box", (0.015, 0.018, 0.03)), ("cylinder", (0.02, 0.03)), ("sphere", (0.022,))):
        cands = contact_candidates(kind, size)
        assert cands
        for c in cands:
            np.testing.assert_allclose(c.barycentre[:2], 0.0, atol=1e-12)
            if kind != "sphere":
                np.testing.assert_allclose(c.barycentre, 0.0, atol=1e-12)
            np.testing.assert_allclose(np.linalg.norm(c.normals, axis=1), 1.0)
        assert force_closure(cands[0].points, cands[0].normals)
    # A ball is cradled first, the deepest cradle first: every contact beyond its equator along the approach
    # (palm z), on its surface.
    balls = contact_candidates("sphere", (0.022,))
    np.testing.assert_allclose(balls[0].points[:, 2], max(SPHERE_CRADLE) * 0.022)
    for ball in balls[: 3 * len(SPHERE_CRADLE)]:
        assert np.all(ball.points[:, 2] >= min(SPHERE_CRADLE) * 0.022 - 1e-12)
        np.testing.assert_allclose(np.linalg.norm(ball.points, axis=1), 0.022)
    # Three contacts on one face cannot resist a pull away from it.
    assert grasp_quality([[0, -1, 0], [0.1, -1, 0], [0, -1, 0.1]], [[0, 1, 0]] * 3) == 0.0


def test_bad_planner_config_and_scene_input():
    with pytest.raises(ValueError, match="approach_spacing"):
        PlannerConfig(approach_spacing=0.0)
    with pytest.raises(ValueError, match="tip_step"):
        PlannerConfig(tip_step=0.0)
    with pytest.raises(ValueError, match="k1"):
        PlannerConfig(k1=-1.0)
    with pytest.raises(ValueError, match="sleeve_length"):
        PlannerConfig(sleeve_length=float("nan"))
    with pytest.raises(ValueError, match="object must be one of"):
        sample_scene(0, "teapot")
    with pytest.raises(ValueError, match="size"):
        GraspObject("cylinder", (0.02,), (0, 0, 0))
    with pytest.raises(ValueError, match="start_angles"):
        dataclasses.replace(sample_scene(0, "box"), start_angles=((0.0, 3.0, 0.0),) * 3)
    assert PlannerConfig().standoff_step == pytest.approx(0.0005)


def test_pregrasp_is_the_plans_first_stage_and_carries_its_waves():
    from fm2gym.planner import plan_pregrasp

    scene = sample_scene(5, "cylinder", clutter=1)
    pre = plan_pregrasp(scene)
    plan = plan_grasp(scene, pregrasp=pre)
    fresh = plan_grasp(scene)
    for name in ("palm_positions", "angles", "tip_targets", "contacts", "pregrasp", "preshape"):
        np.testing.assert_array_equal(getattr(plan, name), getattr(fresh, name))
    np.testing.assert_array_equal(plan.palm_path.points, pre.waves.path(scene.palm_start).points)
    assert plan.angles[plan.phase != "grasp"][-1] == pytest.approx(pre.preshape)
    start = pre.grid.nearest_index(np.asarray(scene.palm_start))
    assert not pre.waves.arrival.mask[tuple(start)]  # the waves reach the palm's start: a path exists
    with pytest.raises(ValueError, match="another scene"):
        plan_grasp(sample_scene(6, "box"), pregrasp=pre)
    with pytest.raises(ValueError, match="another config"):
        plan_grasp(scene, PlannerConfig(tip_step=0.0016), pregrasp=pre)
    custom = plan_pregrasp(scene, PlannerConfig(tip_step=0.0016))
    n_custom = (plan_grasp(scene, pregrasp=custom).phase == "grasp").sum()
    assert n_custom < (plan.phase == "grasp").sum()  # the pregrasp's config, kept: longer fingertip steps
