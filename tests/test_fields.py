"""The episode's FM2 fields (fm2gym.fields) as the environments sample them."""

import numpy as np
import pytest

from fm2gym.fields import approach_arrival, episode_fields
from fm2gym.planner import plan_pregrasp
from fm2gym.scene import sample_scene


@pytest.mark.parametrize("hand", ["three_finger", "five_finger"])
@pytest.mark.parametrize("tip_goals", [True, False])
def test_one_gather_gives_what_each_sampler_gives(hand, tip_goals):
    # EpisodeFields.sample reads every grid in one gather, for the observation's features once a step: the
    # values of the palm's, the fingertips' and each finger's own sampler, bit for bit, inside the grids and
    # beyond them (clamped to the border, a finger's wave extended past its window).
    from fm2gym.hand import HandSpec

    spec = getattr(HandSpec, hand)()
    pre = plan_pregrasp(sample_scene(12, "cylinder", hand=spec))
    fields = episode_fields(pre, approach_arrival(pre), tip_goals)
    rng = np.random.default_rng(0)
    centre = np.asarray(pre.scene.object.position)
    for scale in (0.005, 0.03, 0.3):  # near the object, around it, and far off every grid
        palm = centre + rng.normal(0, scale, (28, 3))
        tips = centre + rng.normal(0, scale, (spec.n_fingers, 3))
        got_palm, got_tip, got_own = fields.sample(palm, tips)
        np.testing.assert_array_equal(got_palm, fields.palm(palm))
        np.testing.assert_array_equal(got_tip, fields.tip(tips))
        if not tip_goals:
            assert got_own is None
            with pytest.raises(ValueError, match="no finger waves"):
                fields.tip_arrivals(tips)
            continue
        each = np.vstack([w.arrival(t[None]) for w, t in zip(fields.fingers, tips, strict=True)])
        np.testing.assert_array_equal(got_own, each)
        np.testing.assert_array_equal(fields.tip_arrivals(tips), each)
