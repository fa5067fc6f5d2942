"""The bound on the palm route's turns (``PlannerConfig.route_max_turn``, ``fm2gym.planning.route_turns``)."""

import math

import numpy as np
import pytest

from fm2gym.grid import VoxelGrid
from fm2gym.metrics import path_metrics
from fm2gym.planner import PlannerConfig, plan_pregrasp
from fm2gym.planning.route_turns import bound_turns, piece_turns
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


def test_relaxation_never_enters_a_blocked_cell():
    grid, blocked = open_grid()
    # A corner hugging a block on its inner side: cutting the corner would run through the block.
    idx = grid.nearest_index(np.array([[0.08, 0.08, 0.1]]))[0]
    blocked[idx[0] - 3 : idx[0] + 1, idx[1] - 3 : idx[1] + 1, :] = True
    pts = np.array([[0.02, 0.095, 0.1], [0.095, 0.095, 0.1], [0.095, 0.02, 0.1]])  # turns 90 deg round the block
    assert free(grid, blocked, pts)
    out = bound_turns(pts, grid, blocked, BOUND, 0.004)
    samples = np.concatenate(
        [a + np.linspace(0, 1, 9)[:, None] * (b - a) for a, b in zip(out[:-1], out[1:], strict=True)]
    )
    assert free(grid, blocked, samples)
    assert piece_turns(out).max() < math.radians(90)  # it rounds what it can


def test_the_planner_bounds_a_sharp_route_and_keeps_it_free():
    # Seed 40015's box with three near boxes turns about 160 deg at the sleeve's mouth without the bound.
    scene = sample_scene(40015, "box", layout="clutter_near")
    sharp = plan_pregrasp(scene, PlannerConfig())
    bounded = plan_pregrasp(scene, PlannerConfig(route_max_turn=BOUND))
    turn = lambda pre: math.degrees(path_metrics(pre.approach.palm_positions)["max_turning_angle"])  # noqa: E731
    assert turn(sharp) > 90 and turn(bounded) <= 45
    path = bounded.approach.palm_path
    np.testing.assert_allclose(path.points[[0, -1]], sharp.approach.palm_path.points[[0, -1]])
    occupancy = bounded.waves.occupancy
    assert not occupancy[tuple(bounded.grid.nearest_index(path.points).T)].any()
    assert bounded.timings["approach_turns"] > 0 and "approach_turns" not in sharp.timings
    np.testing.assert_array_equal(bounded.pregrasp, sharp.pregrasp)
