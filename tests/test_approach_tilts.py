"""Approach axes other than vertical (``PlannerConfig.approach_tilts``): the planner tries the scene's approach
tilted toward the palm start's side, in order, and takes the first that plans."""

import math
import re

import numpy as np
import pytest

from fm2gym import contacts, fm2
from fm2gym.hand import HandSpec
from fm2gym.layouts import APPROACH_TILTS
from fm2gym.objects import kind
from fm2gym.planning.pipeline import approach_axes, approach_tilts, plan_pregrasp
from fm2gym.planning.types import GraspPlanningError, PlannerConfig
from fm2gym.scene import sample_scene


def test_the_layouts_own_tilts_are_the_default():
    cfg = PlannerConfig()
    assert cfg.approach_tilts is None
    assert approach_tilts(sample_scene(0), cfg) == (0.0,) == APPROACH_TILTS["table"]
    assert approach_tilts(sample_scene(0, layout="shelf"), cfg) == APPROACH_TILTS["shelf"]
    assert approach_tilts(sample_scene(0, layout="shelf"), PlannerConfig(approach_tilts=(0.0,))) == (0.0,)


def test_an_untilted_axis_plans_as_the_vertical_approach_always_has():
    scene = sample_scene(3, "cylinder")
    a, b = plan_pregrasp(scene), plan_pregrasp(scene, PlannerConfig(approach_tilts=(0.0, 0.3)))
    assert np.array_equal(a.palm_rotation, b.palm_rotation)
    assert np.array_equal(a.approach.palm_positions, b.approach.palm_positions)


@pytest.mark.parametrize("seed", range(6))
def test_axes_lean_toward_the_palm_start_along_an_axis_of_the_object(seed):
    scene = sample_scene(seed)
    tilts = (0.0, math.radians(20), math.radians(45))
    axes = approach_axes(scene, tilts)
    start = np.asarray(scene.palm_start) - np.asarray(scene.object.position)
    x, y = scene.object.rotation[:, 0], scene.object.rotation[:, 1]
    for t, axis in zip(tilts, axes, strict=True):
        assert np.linalg.norm(axis) == pytest.approx(1.0)
        assert math.degrees(math.acos(-axis[2])) == pytest.approx(math.degrees(t))
        lean = axis * (1, 1, 0)
        if t == 0:
            assert np.allclose(lean, 0)
            continue
        lean /= np.linalg.norm(lean)
        assert lean[:2] @ start[:2] < 0  # the palm comes from the start's side ...
        assert min(abs(lean @ x), abs(lean @ y)) < 1e-12  # ... along one of the object's axes ...
        bearing = start * (1, 1, 0) / np.linalg.norm(start[:2])
        assert -lean @ bearing >= math.cos(math.radians(45)) - 1e-12  # ... the one nearest the start's bearing


def test_on_a_tilted_axis_the_palms_x_axis_is_level_first():
    # The two fingers opposite the thumb close square onto the box's sides; the thumb's slants.
    for seed in (2, 11):
        pre = plan_pregrasp(sample_scene(seed, "box"), PlannerConfig(approach_tilts=(math.radians(15),)))
        assert abs(pre.palm_rotation[2, 0]) < 1e-9 and abs(pre.palm_rotation[2, 1]) > 0.2
    # Where that orientation does not grasp (a cylinder 30 deg tilted, seed 0), the quarter turn: y level.
    pre = plan_pregrasp(sample_scene(0, "cylinder"), PlannerConfig(approach_tilts=(math.radians(30),)))
    assert abs(pre.palm_rotation[2, 1]) < 1e-9


def test_a_tilted_axis_is_planned_with_the_palm_facing_along_it():
    scene = sample_scene(2, "box")
    pre = plan_pregrasp(scene, PlannerConfig(approach_tilts=(math.radians(15),)))
    axis = approach_axes(scene, (math.radians(15),))[0]
    assert np.allclose(pre.palm_rotation[:, 2], axis)
    centre = np.asarray(scene.object.position)
    assert np.allclose(pre.pregrasp, centre - pre.standoff * axis)


def test_when_no_axis_plans_each_reason_is_given():
    scene = sample_scene(0, "box", layout="shelf")  # the open hand has no room on any of the shelf's axes
    with pytest.raises(fm2.NoPathError) as err:
        plan_pregrasp(scene)
    assert re.findall(r"tilted (\d+) deg: ", str(err.value)) == ["0", "15", "30"]
    assert isinstance(err.value, fm2.NoPathError)  # the vertical axis's kind of refusal: it has no FM2 goal
    assert [type(e) for e in err.value.axis_errors][0] is fm2.NoPathError and len(err.value.axis_errors) == 3
    assert err.value.__cause__ is err.value.axis_errors[-1]
    with pytest.raises(fm2.NoPathError, match="^goal"):  # a single axis: the planner's own refusal, unchanged
        plan_pregrasp(scene, PlannerConfig(approach_tilts=(0.0,)))


@pytest.mark.parametrize(
    "tilts", [(), (-0.1,), (math.pi / 2,), ("0",), (True,), (float("nan"),), 0.2, tuple([0.1] * 9)]
)
def test_bad_tilts_are_named(tilts):
    with pytest.raises(ValueError, match="PlannerConfig.approach_tilts must be None"):
        PlannerConfig(approach_tilts=tilts)


def test_a_list_of_tilts_is_kept_as_a_tuple():
    cfg = PlannerConfig(approach_tilts=[0.0, 0.2])
    assert cfg.approach_tilts == (0.0, 0.2) and hash(cfg) == hash(PlannerConfig(approach_tilts=(0.0, 0.2)))


@pytest.mark.parametrize("name", ["box", "cylinder", "sphere"])
@pytest.mark.parametrize("tilt", [math.radians(15), math.radians(30)])
def test_a_tilted_palms_contacts_lie_on_the_object_equally_deep(name, tilt):
    spec = HandSpec.three_finger()
    obj = kind(name)
    size = obj.sample_size(np.random.default_rng(0))
    c, s = math.cos(tilt), math.sin(tilt)
    lean = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # the object's axes in a tilted palm's
    surface = obj.primitive(np.zeros(3), size, lean)  # the object, in palm axes
    found = list(obj.contact_candidates(size, lean, spec))
    assert found
    for cand in found:
        assert np.abs(surface.signed_distance(cand.points)).max() < 1e-9  # on the object
        assert np.allclose(cand.barycentre, 0.0, atol=1e-12) or name == "sphere"  # a ball is cradled below
        if name != "sphere":
            assert np.ptp(cand.points[:, 2]) < 1e-12  # all as deep along the approach


def test_a_square_palms_contacts_are_as_they_always_were():
    spec = HandSpec.three_finger()
    for name in ("box", "cylinder", "sphere"):
        obj = kind(name)
        size = obj.sample_size(np.random.default_rng(1))
        quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        for rot in (np.eye(3), quarter):
            a = list(obj.contact_candidates(size, rot, spec))
            b = list(contacts.centred(obj.three_finger_candidates(size, rot)))
            assert len(a) == len(b) and all(np.array_equal(x.points, y.points) for x, y in zip(a, b, strict=True))


def test_a_tilted_palm_gets_no_spread_search_nor_sets_off_the_object():
    five = HandSpec.five_finger()
    lean = np.array([[math.cos(0.5), 0.0, math.sin(0.5)], [0.0, 1.0, 0.0], [-math.sin(0.5), 0.0, math.cos(0.5)]])
    for name in ("box", "cylinder"):
        size = kind(name).sample_size(np.random.default_rng(0))
        assert list(kind(name).contact_candidates(size, lean, five)) == []  # its rays assume square sides
        assert list(kind(name).contact_candidates(size, np.eye(3), five))  # a square palm: as always
    # A palm whose approach is level across the object's sides (90 deg from its vertical): no sets to slide.
    level = np.array([[0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [-0.8, 0.6, 0.0]])
    assert list(kind("box").contact_candidates((0.015, 0.017, 0.03), level, HandSpec.three_finger())) == []
    with pytest.raises(GraspPlanningError, match="no feasible precision grasp"):
        plan_pregrasp(sample_scene(7, "box", layout="shelf", hand=five), PlannerConfig(approach_tilts=(0.5,)))
