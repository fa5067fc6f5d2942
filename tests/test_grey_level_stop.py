"""The approach's stop read on the grey level (``PlannerConfig(stop="grey_level")``): the leader's route runs on
past the pre-grasp pose toward the object, and the approach stops where the laws' grey level reaches the stop
value."""

import numpy as np
import pytest

from fm2gym.planner import GraspPlanningError, PlannerConfig, plan_grasp
from fm2gym.planning.laws import Rows, check_stop
from fm2gym.scene import sample_scene


@pytest.mark.parametrize("stop", ["grey", "", None, "pregrasp "])
def test_a_bad_stop_is_refused_naming_the_option(stop):
    with pytest.raises(ValueError, match=r"PlannerConfig.stop must be one of \('pregrasp', 'grey_level'\)"):
        PlannerConfig(stop=stop)


@pytest.mark.parametrize(("seed", "kind", "layout"), [(40000, "box", "table"), (40001, "sphere", "bin")])
def test_the_grey_level_stops_the_approach_at_the_pregrasp_pose(seed, kind, layout):
    scene = sample_scene(seed, kind, layout=layout)
    ended = plan_grasp(scene, PlannerConfig())
    read = plan_grasp(scene, PlannerConfig(stop="grey_level"))
    assert ended.metrics["stop"] == "pregrasp" and ended.metrics["stop_error_mm"] == 0.0
    assert read.metrics["stop"] == "grey_level"
    assert abs(read.metrics["stop_error_mm"]) < 1e-3  # within a micrometre of the workspace analysis's pose
    app = read.first_stage.approach
    # The route ran on past the pose (toward the object), and the stop row is where W reached the stop value.
    assert app.leader_grey[-1] == pytest.approx(app.stop_grey, abs=1e-7)  # W within 1e-9 m of its crossing
    assert (app.leader_grey[:-1] > app.stop_grey).all()
    np.testing.assert_allclose(app.palm_positions[-1], read.pregrasp, atol=1e-8)
    np.testing.assert_allclose(read.angles, ended.angles, atol=1e-6)
    assert len(read.angles) == len(ended.angles)


def test_a_stop_away_from_the_pose_is_refused():
    pregrasp, axis = np.zeros(3), np.array([0.0, 0.0, -1.0])
    rows = Rows(p=[np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, -0.003])], q=[], stage=[], w=[0.9, 0.3], grad=[])
    with pytest.raises(GraspPlanningError, match=r"fired 3.0 mm past the pre-grasp pose"):
        check_stop(rows, 1, 0.3, pregrasp, axis, PlannerConfig(stop="grey_level"))
    rows.p[-1] = np.array([0.0, 0.0, -0.0015])  # within one close_step (2 mm): the stop's error
    assert check_stop(rows, 1, 0.3, pregrasp, axis, PlannerConfig(stop="grey_level")) == pytest.approx(0.0015)
    with pytest.raises(GraspPlanningError, match=r"1.5 mm before"):  # a route that ends at the pose stops short
        check_stop(rows, 1, 0.3, pregrasp, axis, PlannerConfig())


def test_the_env_plans_with_the_paper_route_when_asked():
    import gymnasium as gym

    import fm2gym  # noqa: F401 - registers the ids

    assert gym.make("fm2gym/Grasp-v2").unwrapped.planner_config == PlannerConfig()
    env = gym.make("fm2gym/ApproachGrasp-v3", planner="paper_route", layout="bin", object="box")
    env.reset(seed=200000)
    u = env.unwrapped
    assert u.planner_config == PlannerConfig.paper_route() and u.pregrasp.config.stop == "grey_level"
    assert abs(u.pregrasp.approach.stop_error) < 1e-6
    as_dict = gym.make("fm2gym/Grasp-v2", planner={"stop": "grey_level"}).unwrapped
    assert as_dict.planner_config == PlannerConfig(stop="grey_level")
    env.close()


@pytest.mark.parametrize(
    ("planner", "message"),
    [
        ("paper", r"planner must be None, 'paper_route', a fm2gym.planner.PlannerConfig or a dict"),
        (3, r"planner must be None, 'paper_route'"),
        ({"stopp": "grey_level"}, r"planner has no setting 'stopp'"),
        ({"stop": "x"}, r"planner: PlannerConfig.stop must be one of"),
        ({"route_max_turn": -1}, r"planner: PlannerConfig.route_max_turn must be an angle"),
    ],
)
def test_a_bad_planner_option_is_refused(planner, message):
    import gymnasium as gym

    import fm2gym  # noqa: F401 - registers the ids

    with pytest.raises(ValueError, match=message):
        gym.make("fm2gym/Grasp-v2", planner=planner)


@pytest.mark.parametrize("walls", ["Box", "walls", None])
def test_a_bad_laws_walls_is_refused(walls):
    with pytest.raises(ValueError, match=r"PlannerConfig.laws_walls must be one of \('box', 'scene'\)"):
        PlannerConfig(laws_walls=walls)


def test_the_laws_map_of_the_scenes_own_solids_leaves_the_switch_where_it_was():
    # Without the box's walls the grey level stays at 1 while the hand opens far from every solid; it first
    # falls near the object, where the box's walls are too far to count, so the switch and the pre-shape hold.
    scene = sample_scene(40002, "cylinder", layout="clutter_near")
    boxed = plan_grasp(scene, PlannerConfig.paper_route(laws_walls="box")).first_stage.approach
    own = plan_grasp(scene, PlannerConfig.paper_route()).first_stage.approach
    assert PlannerConfig.paper_route().laws_walls == "scene"
    opening = own.phase == "open"
    assert np.ptp(own.leader_grey[opening]) == 0.0 and np.ptp(boxed.leader_grey[boxed.phase == "open"]) > 0.01
    assert own.switch_step == boxed.switch_step
    np.testing.assert_array_equal(own.palm_positions, boxed.palm_positions)
    np.testing.assert_allclose(own.angles[-1], boxed.angles[-1], atol=1e-9)


def test_no_switch_before_the_pose_is_no_switch_whichever_the_stop():
    # W saturated at the pose (a saturation of 5 mm): it first falls past the pose, on the grey-level route's
    # run-on toward the object; that is no switch before the stop, as with the route that ends at the pose.
    from fm2gym.planner import NoSwitchError, plan_pregrasp

    scene = sample_scene(40000, "box")
    for stop in ("pregrasp", "grey_level"):
        with pytest.raises(NoSwitchError, match="no switch from opening to closing"):
            plan_pregrasp(scene, PlannerConfig(laws_saturation=0.005, stop=stop))
