"""Seeded scenes: the object on the table, the clutter clear of it, the hand's start within limits, bad input named."""

import dataclasses

import numpy as np
import pytest

from fm2gym.hand import HandSpec
from fm2gym.scene import MAX_CLUTTER, OBJECT_KINDS, GraspObject, Scene, sample_scene


@pytest.mark.parametrize("kind", OBJECT_KINDS)
def test_the_object_stands_on_the_table_and_the_palm_starts_above_it(kind):
    for seed in range(10):
        scene = sample_scene(seed, kind)
        obj = scene.object
        assert obj.kind == kind and scene.seed == seed
        assert obj.position[2] - obj.half_height == pytest.approx(scene.table_height)  # resting on the top
        assert scene.palm_start[2] > obj.position[2] + obj.half_height
        assert scene.hand.within_limits(np.asarray(scene.start_angles))
        centre = np.asarray(obj.position)
        assert scene.signed_distance(centre[None])[0] < 0  # inside the object
        assert scene.signed_distance(np.asarray(scene.palm_start)[None])[0] > 0.05


def test_the_same_seed_gives_the_same_scene_and_a_generator_goes_on():
    assert sample_scene(5, "random", clutter=3) == sample_scene(5, "random", clutter=3)
    rng = np.random.default_rng(5)
    a, b = sample_scene(rng, "box"), sample_scene(rng, "box")
    assert a.object != b.object and a.seed is None
    assert dataclasses.replace(sample_scene(np.random.default_rng(5), "box"), seed=5) == sample_scene(5, "box")


def test_clutter_stands_clear_of_the_object():
    for seed in range(5):
        scene = sample_scene(seed, "cylinder", clutter=MAX_CLUTTER)
        assert len(scene.obstacles) == MAX_CLUTTER
        centre = np.asarray(scene.object.position)
        clear = np.min([p.signed_distance(centre[None])[0] for p in scene.obstacles])
        assert clear > scene.object.size[0]


def test_a_five_finger_scene_starts_five_fingers():
    scene = sample_scene(0, "box", hand=HandSpec.five_finger())
    assert np.shape(scene.start_angles) == (5, 3)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: sample_scene(0, "teapot"), "object must be one of"),
        (lambda: sample_scene(0, "box", clutter=MAX_CLUTTER + 1), "clutter must be a whole number"),
        (lambda: sample_scene(0, "box", clutter=True), "clutter must be a whole number"),
        (lambda: sample_scene("0", "box"), "rng must be a numpy.random.Generator"),
        (lambda: GraspObject("box", (0.01, 0.01), (0.0, 0.0, 0.01)), "size"),
        (lambda: GraspObject("sphere", (-0.01,), (0.0, 0.0, 0.01)), "size"),
        (lambda: GraspObject("cone", (0.01,), (0.0, 0.0, 0.01)), "object kind must be one of"),
    ],
)
def test_bad_scene_input_is_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_a_scene_checks_its_start_angles_and_approach():
    scene = sample_scene(0, "box")
    with pytest.raises(ValueError, match="start_angles must have shape"):
        dataclasses.replace(scene, start_angles=((0.0, 0.0, 0.0),))
    with pytest.raises(ValueError, match="outside the hand's limits"):
        dataclasses.replace(scene, start_angles=((0.0, 3.0, 0.0),) * 3)
    with pytest.raises(ValueError, match="approach must be a non-zero 3-vector"):
        Scene(scene.object, scene.palm_start, scene.start_angles, approach=(0.0, 0.0, 0.0))
