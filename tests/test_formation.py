"""The formation laws (eqs. 4-7) alone, and the planner's use of them: tests that fail if the laws are bypassed."""

import numpy as np
import pytest

from fm2gym import formation
from fm2gym.hand import DEG, HandSpec
from fm2gym.planner import NoSwitchError, PlannerConfig, plan_pregrasp
from fm2gym.scene import sample_scene

SPEC = HandSpec.three_finger()


def test_opening_follows_eqs_4_and_5():
    q0 = np.array([[2 * DEG, 60 * DEG, 40 * DEG]] * 3)
    for w in (0.0, 0.3, 0.7, 1.0):
        q = formation.opening_step(SPEC, q0, w)
        assert np.all(q[:, 2] <= (1 - w) * SPEC.upper()[:, 2] + 1e-12)  # (4)
        assert np.all(q[:, 2] <= q0[:, 2])
        np.testing.assert_allclose(q[:, 1], np.maximum(q0[:, 1], w * 90 * DEG))  # (5)
        g_open, lo, hi = SPEC.open_angles()[:, 0], SPEC.lower()[:, 0], SPEC.upper()[:, 0]
        room = (1 - w) * np.maximum(hi - g_open, g_open - lo)  # gamma's like law: nearer its open value as W grows
        assert np.all(np.abs(q[:, 0] - g_open) <= room + 1e-12)
        np.testing.assert_allclose(q[:, 0], g_open + np.clip(q0[:, 0] - g_open, -room, room))
    np.testing.assert_allclose(formation.opening_step(SPEC, q0, 1.0), SPEC.open_angles(), atol=1e-12)


def test_closing_follows_eqs_6_and_7_with_the_sign_conventions():
    q0 = SPEC.open_angles()
    active = np.array([True, False, True])
    q = formation.closing_step(SPEC, q0, -0.1, 0.5, 0.25, active)
    np.testing.assert_allclose(q[active, 2], q0[active, 2] + 0.05)  # alpha rises when W falls
    np.testing.assert_allclose(q[active, 1], q0[active, 1] - 0.025)  # beta falls
    np.testing.assert_array_equal(q[~active], q0[~active])  # a finger past its maximum holds
    assert formation.tip_past_maximum([0.0, -0.01, 0.02]).tolist() == [False, True, False]


def test_plans_switch_by_the_grey_gradient_and_stay_in_the_papers_limits():
    for seed, kind in ((20000, "box"), (20001, "cylinder"), (20002, "sphere")):
        app = plan_pregrasp(sample_scene(seed, kind)).approach
        assert app.phase[app.switch_step] == "close" and app.phase[app.switch_step - 1] == "open"
        assert app.leader_grey_gradient[app.switch_step] < 0
        assert np.all(app.leader_grey_gradient[1 : app.switch_step] >= -1e-9)  # opening: positive or null
        assert app.leader_grey[-1] == pytest.approx(app.stop_grey)
        assert np.all(app.angles[:, :, 1] <= 90 * DEG + 1e-9)
        assert np.all(np.abs(app.angles[:, :, 0]) <= 10 * DEG + 1e-9)
        close = app.angles[app.switch_step - 1 :]
        assert np.all(np.diff(close[:, :, 2], axis=0) >= -1e-12)  # alpha never decreases
        assert np.all(np.diff(close[:, :, 1], axis=0) <= 1e-12)  # beta never increases


def test_scaling_the_laws_map_changes_the_opening():
    scene = sample_scene(20000, "box")
    a = plan_pregrasp(scene).approach
    b = plan_pregrasp(scene, PlannerConfig(laws_saturation=0.25)).approach
    assert a.leader_grey[0] != pytest.approx(b.leader_grey[0])
    assert not np.allclose(a.angles[1], b.angles[1])


def test_a_map_with_no_negative_gradient_raises_the_planners_error(monkeypatch):
    monkeypatch.setattr(formation, "laws_map", lambda *a, **k: lambda p: np.ones(np.shape(p)[:-1]))
    with pytest.raises(NoSwitchError, match="never fell"):
        plan_pregrasp(sample_scene(20000, "box"))


def test_the_sleeve_brings_the_fm2_path_onto_the_final_stretch():
    """With the approach sleeve the palm's FM2 path meets the straight stretch to the pre-grasp pose within
    10 deg; without it, at the angle from wherever the palm starts."""
    from fm2gym.planner import plan_grasp

    scene = sample_scene(20001, "box")
    sleeved = plan_grasp(scene)
    bare = plan_grasp(scene, PlannerConfig(sleeve_length=0.0))
    assert sleeved.metrics["sleeve"] and not bare.metrics["sleeve"]
    assert sleeved.metrics["final_segment_turn_deg"] <= 10.0 < bare.metrics["final_segment_turn_deg"]
    assert sleeved.metrics["success"] == 1.0
