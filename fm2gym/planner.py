"""The paper's two-phase FM2 grasp planner, kinematic: scene -> :class:`Plan`; the public import path of
:mod:`fm2gym.planning`, which holds it one module per stage (lengths in metres, angles in radians).

1. Contacts and pre-grasp: a contact set centred on the object and a palm stand-off at which every contact
   is reachable and the closed hand touches nothing else (:mod:`fm2gym.planning.grasp_choice`).
2. Approach (section III-B): the leader's (the palm centre's) FM2 path to above the pre-grasp pose, then
   straight down onto it (:mod:`fm2gym.planning.palm_path`), the fingers driven by the formation laws,
   eqs. (4)-(7): open, switch at the first fall of the grey level at the leader, close, stop
   (:mod:`fm2gym.planning.laws`).
3. Grasp (section III-C): the palm fixed, each fingertip's FM2 path inside its finger's workspace to its
   contact, followed by inverse kinematics (:mod:`fm2gym.planning.grasp_phase`).

:func:`plan_pregrasp` makes stages 1 and 2 (a :class:`Pregrasp`), which is what an environment needs at
reset; :func:`plan_grasp` goes on from there to the whole :class:`Plan`.
"""

from __future__ import annotations

# The helpers under their former names here (private: for the tests and scripts that reach into the planner).
from fm2gym.planning.grasp_choice import RANKED_CLEARANCE, SPREAD_CLEARANCE  # noqa: F401
from fm2gym.planning.grasp_choice import choose_grasp as _choose_grasp  # noqa: F401
from fm2gym.planning.grasp_choice import half_extents as _half_extents  # noqa: F401
from fm2gym.planning.grasp_phase import resample_n as _resample_n  # noqa: F401
from fm2gym.planning.hand_clearance import closed_hand as _closed_hand  # noqa: F401
from fm2gym.planning.hand_clearance import final_clearance as _final_clearance  # noqa: F401
from fm2gym.planning.hand_clearance import finger_gaps as _finger_gaps  # noqa: F401
from fm2gym.planning.hand_clearance import hand_clearance as _hand_clearance  # noqa: F401
from fm2gym.planning.hand_clearance import hand_points
from fm2gym.planning.hand_clearance import points_per_link as _points_per_link  # noqa: F401
from fm2gym.planning.laws import approach_laws as _approach_laws  # noqa: F401
from fm2gym.planning.palm_path import approach_grid as _approach_grid  # noqa: F401
from fm2gym.planning.palm_path import hand_extent as _hand_extent  # noqa: F401
from fm2gym.planning.palm_path import sleeve_walls as _sleeve  # noqa: F401
from fm2gym.planning.pipeline import plan_grasp, plan_pregrasp
from fm2gym.planning.plan_metrics import law_metrics as _law_metrics  # noqa: F401
from fm2gym.planning.plan_metrics import plan_metrics as _metrics  # noqa: F401
from fm2gym.planning.types import (
    PHASES,
    Approach,
    GraspPlanningError,
    NoSwitchError,
    Plan,
    PlannerConfig,
    Pregrasp,
)

__all__ = [
    "PlannerConfig",
    "Plan",
    "Pregrasp",
    "GraspPlanningError",
    "NoSwitchError",
    "Approach",
    "plan_grasp",
    "plan_pregrasp",
    "hand_points",
    "PHASES",
]
