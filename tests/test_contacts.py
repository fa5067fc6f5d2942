"""Contact sets and their quality: barycentre at the centre of mass, force closure, the Ferrari-Canny epsilon."""

import numpy as np
import pytest

from fm2gym.contacts import SPHERE_CRADLE, force_closure, grasp_quality
from fm2gym.objects import contact_candidates


def _equator(n: int = 3, radius: float = 0.02):
    """``n`` contacts evenly round a ball's equator, normals inward."""
    theta = 2 * np.pi * np.arange(n) / n
    points = radius * np.stack([np.cos(theta), np.sin(theta), np.zeros(n)], axis=1)
    return points, -points / radius


def test_three_fingers_round_a_ball_are_in_force_closure():
    points, normals = _equator()
    assert force_closure(points, normals, friction=0.8)
    assert grasp_quality(points, normals, friction=0.8) > 0.05


def test_fingertips_pushing_one_way_or_without_friction_are_not():
    points, normals = _equator()
    assert grasp_quality(points, np.repeat(normals[:1], 3, axis=0), friction=0.8) == pytest.approx(0.0, abs=1e-12)
    assert not force_closure(points, np.repeat(normals[:1], 3, axis=0), friction=0.8)
    # Frictionless point contacts on an equator cannot resist a twist about the vertical.
    assert not force_closure(points, normals, friction=0.0)


def test_epsilon_grows_with_friction_and_does_not_depend_on_where_the_object_is():
    points, normals = _equator()
    low, high = (grasp_quality(points, normals, friction=mu) for mu in (0.3, 0.8))
    assert 0 < low < high
    shifted = grasp_quality(points + (0.1, -0.2, 0.3), normals, centre=(0.1, -0.2, 0.3), friction=0.8)
    assert shifted == pytest.approx(high)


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


FIVE_FINGER_OBJECTS = [("box", (0.0125, 0.0168, 0.0348)), ("cylinder", (0.02, 0.03)), ("sphere", (0.022,))]


@pytest.mark.parametrize("kind,size", FIVE_FINGER_OBJECTS)
def test_five_finger_contact_sets_are_centred_reachable_apart_and_in_force_closure(kind, size):
    from fm2gym.hand import HandSpec
    from fm2gym.objects import EDGE_MARGIN
    from fm2gym.objects import kind as kind_of
    from fm2gym.workspace import standoff_range

    hand = HandSpec.five_finger()
    radii = np.array([f.radius for f in hand.fingers])
    cands = contact_candidates(kind, size, hand)
    assert len(cands) >= 3
    for c in cands:
        assert c.points.shape == (5, 3)
        np.testing.assert_allclose(c.barycentre, 0.0, atol=1e-9)  # at the centre of mass, height included
        assert grasp_quality(c.points, c.normals) > 0.05
        # On the surface: each point is where the kind's surface puts it at its own angle and height.
        theta = np.arctan2(c.points[:, 1], c.points[:, 0])
        on, normals = kind_of(kind).surface(size, np.eye(3), theta, c.points[:, 2])
        np.testing.assert_allclose(on, c.points, atol=1e-9)
        np.testing.assert_allclose(normals, c.normals, atol=1e-9)
        tips = c.points - radii[:, None] * c.normals
        gaps = np.linalg.norm(tips[:, None] - tips[None], axis=-1) - (radii[:, None] + radii[None])
        assert gaps[np.triu_indices(5, 1)].min() >= 0.001  # the fingertips do not touch each other
        assert standoff_range(hand, tips, step=0.0005) is not None  # one palm stand-off reaches all five
    if kind == "box":  # every contact on a face, clear of its edges
        half = np.asarray(size)
        on_x = cands[0].normals[:, 0] != 0
        assert np.all(np.abs(cands[0].points[on_x, 1]) <= half[1] - EDGE_MARGIN + 1e-12)
        assert np.all(np.abs(cands[0].points[~on_x, 0]) <= half[0] - EDGE_MARGIN + 1e-12)
