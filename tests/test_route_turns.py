"""The bound on the palm route's turns (``PlannerConfig.route_max_turn``, ``fm2gym.planning.route_turns``)."""

import math

import numpy as np
import pytest

from fm2gym.grid import VoxelGrid
from fm2gym.metrics import path_metrics
from fm2gym.planner import PlannerConfig, plan_pregrasp
from fm2gym.planning.route_turns import bound_turns, bound_turns_onto, piece_turns
from fm2gym.scene import sample_scene

BOUND = math.radians(25)


def open_grid(n: int = 40, spacing: float = 0.005) -> tuple[VoxelGrid, np.ndarray]:
    grid = VoxelGrid.from_bounds(np.zeros(3), np.full(3, (n - 1) * spacing), spacing)
    return grid, np.zeros(grid.shape, dtype=bool)


def free(grid: VoxelGrid, blocked: np.ndarray, pts: np.ndarray) -> bool:
    return not blocked[tuple(grid.nearest_index(pts).T)].any()


@pytest.mark.parametrize("turn", [0, -1.0, math.pi, 4.0, float("nan"), True, "25", np.bool_(True)])
def test_a_bad_bound_is_refused_naming_the_option(turn):
    with pytest.raises(ValueError, match=r"route_max_turn must be an angle in \(0, pi\) rad"):
        PlannerConfig(route_max_turn=turn)


def test_the_default_is_no_bound():
    assert PlannerConfig().route_max_turn is None
    assert PlannerConfig(route_max_turn=np.float32(0.5)).route_max_turn == pytest.approx(0.5)


def test_a_path_within_the_bound_is_returned_as_it_is():
    grid, blocked = open_grid()
    pts = np.array([[0.02, 0.02, 0.02], [0.05, 0.03, 0.02], [0.09, 0.05, 0.03], [0.12, 0.08, 0.03]])
    assert piece_turns(pts).max() < BOUND
    np.testing.assert_array_equal(bound_turns(pts, grid, blocked, BOUND, 0.004), pts)


def test_a_reversal_is_relaxed_within_the_bound_its_ends_kept():
    grid, blocked = open_grid()
    # Across, a V that goes back 4 mm, then down: the turns of the sleeve's mouth (docs/planner-notes.md).
    pts = np.array(
        [[0.02, 0.10, 0.15], [0.09, 0.10, 0.15], [0.095, 0.10, 0.15], [0.091, 0.10, 0.15], [0.095, 0.10, 0.02]]
    )
    assert piece_turns(pts).max() > math.radians(150)
    out = bound_turns(pts, grid, blocked, BOUND, 0.004)
    assert piece_turns(out).max() <= BOUND + 1e-9
    np.testing.assert_array_equal(out[0], pts[0])
    np.testing.assert_array_equal(out[-1], pts[-1])
    assert np.linalg.norm(np.diff(out, axis=0), axis=1).max() <= 0.004 + 1e-12


def along(out: np.ndarray) -> np.ndarray:
    """Points along each piece of the polyline ``out`` (nine a piece)."""
    return np.concatenate([a + np.linspace(0, 1, 9)[:, None] * (b - a) for a, b in zip(out[:-1], out[1:], strict=True)])


@pytest.mark.parametrize("bound_deg", [25, 5, 2])
def test_relaxation_never_enters_a_blocked_cell(bound_deg):
    # Tight bounds take many sweeps, each resampling the path: its corner-cutting pieces must stay free too.
    grid, blocked = open_grid()
    # A corner hugging a block on its inner side: cutting the corner would run through the block.
    idx = grid.nearest_index(np.array([[0.08, 0.08, 0.1]]))[0]
    blocked[idx[0] - 3 : idx[0] + 1, idx[1] - 3 : idx[1] + 1, :] = True
    pts = np.array([[0.02, 0.095, 0.1], [0.095, 0.095, 0.1], [0.095, 0.02, 0.1]])  # turns 90 deg round the block
    assert free(grid, blocked, pts)
    out = bound_turns(pts, grid, blocked, math.radians(bound_deg), 0.004)
    # Sampled as the relaxation checks its pieces, every quarter cell: a piece may clip a blocked cell's corner by
    # less than that (the configuration space's obstacles are grown by a cell's margin).
    quarter = [
        a + np.linspace(0, 1, int(np.ceil(np.linalg.norm(b - a) / 0.00125)) + 1)[:, None] * (b - a)
        for a, b in zip(out[:-1], out[1:], strict=True)
    ]
    assert free(grid, blocked, np.concatenate(quarter))
    assert piece_turns(out).max() < math.radians(90)  # it rounds what it can


def test_the_planner_bounds_a_sharp_route_and_keeps_it_free():
    # Seed 40015's box with three near boxes turns about 160 deg at the sleeve's mouth without the bound.
    scene = sample_scene(40015, "box", layout="clutter_near")
    sharp = plan_pregrasp(scene, PlannerConfig())
    bounded = plan_pregrasp(scene, PlannerConfig(route_max_turn=BOUND))
    turn = lambda pre: math.degrees(path_metrics(pre.approach.palm_positions)["max_turning_angle"])  # noqa: E731
    assert turn(sharp) > 90 and turn(bounded) <= 45
    path, goal = bounded.approach.palm_path, sharp.approach.palm_path.points[-1]
    np.testing.assert_allclose(path.points[0], sharp.approach.palm_path.points[0])
    axis = bounded.pregrasp - goal  # the path ends on the final straight stretch, from the goal to the pose
    t = (path.points[-1] - goal) @ axis / (axis @ axis)
    assert 0 <= t < 1 and np.linalg.norm(path.points[-1] - goal - t * axis) < 1e-4
    occupancy = bounded.waves.occupancy
    assert not occupancy[tuple(bounded.grid.nearest_index(along(path.points)).T)].any()
    assert bounded.timings["approach_turns"] > 0 and "approach_turns" not in sharp.timings
    np.testing.assert_array_equal(bounded.pregrasp, sharp.pregrasp)


def test_the_corner_onto_the_final_stretch_is_rounded_on_free_cells():
    grid, blocked = open_grid()
    # Level to the goal, then straight down through blocked cells onto the pose: the shelf's right angle.
    goal, end = np.array([0.10, 0.10, 0.12]), np.array([0.10, 0.10, 0.02])
    blocked[tuple(grid.nearest_index(np.array([[0.10, 0.10, z] for z in np.arange(0.02, 0.09, 0.005)])).T)] = True
    pts = np.array([[0.02, 0.10, 0.12], [0.06, 0.10, 0.12], goal])
    out = bound_turns_onto(pts, end, grid, blocked, BOUND, 0.004)
    route = np.vstack([out, end])
    assert piece_turns(route).max() <= BOUND + 1e-9  # the corner's turn is spread over pieces within the bound
    np.testing.assert_array_equal(out[0], pts[0])
    assert abs(out[-1][0] - 0.10) < 1e-9 and abs(out[-1][1] - 0.10) < 1e-9 and out[-1][2] < goal[2]  # on the stretch
    assert free(grid, blocked, along(out))
    straight = np.array([[0.10, 0.02, 0.12], [0.10, 0.06, 0.12], [0.10, 0.10, 0.12]])
    np.testing.assert_array_equal(
        bound_turns_onto(straight, np.array([0.10, 0.14, 0.12]), grid, blocked, BOUND, 0.004), straight
    )


def test_the_paper_route_rounds_the_shelfs_level_entry_onto_the_stretch():
    # Seed 40000's box in the shelf: the palm comes in level under the top and turned 120 deg onto the final
    # stretch before the junction was relaxed with the route.
    pre = plan_pregrasp(sample_scene(40000, "box", layout="shelf"), PlannerConfig.paper_route())
    assert math.degrees(path_metrics(pre.approach.palm_positions)["max_turning_angle"]) <= 45
    route = np.vstack([pre.approach.palm_path.points, pre.pregrasp])
    assert math.degrees(piece_turns(route).max()) <= 25 + 1e-6
    assert not pre.waves.occupancy[tuple(pre.grid.nearest_index(along(pre.approach.palm_path.points)).T)].any()


def test_a_corner_with_no_room_keeps_the_goal_and_the_stretch():
    grid, blocked = open_grid()
    # Blocked from just under the goal: nothing below it may move, so the path ends at the goal as before.
    goal, end = np.array([0.10, 0.10, 0.10]), np.array([0.10, 0.10, 0.02])
    blocked[
        tuple(
            grid.nearest_index(
                np.array([[0.10, y, z] for y in np.arange(0.02, 0.20, 0.005) for z in np.arange(0.02, 0.096, 0.005)])
            ).T
        )
    ] = True
    pts = np.array([[0.10, 0.02, 0.10], [0.10, 0.06, 0.10], goal])
    out = bound_turns_onto(pts, end, grid, blocked, BOUND, 0.004)
    np.testing.assert_array_equal(out[-1], goal)
    assert free(grid, blocked, along(out))
