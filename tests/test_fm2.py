"""The FM2 core: velocity map, arrival time, descent, plan, errors, in 2-D and 3-D."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from fm2gym import fm2
from fm2gym.figures import demo_scene_2d, demo_scene_3d
from fm2gym.grid import Box, Sphere, VoxelGrid


@pytest.mark.parametrize(
    "shape, goal",
    [
        ((41, 33), (0.203, 0.171)),
        ((41, 33), (0.205, 0.165)),  # on a cell corner, away from every cell centre
        ((25, 21, 23), (0.11, 0.093, 0.12)),
        ((25, 21, 23), (0.105, 0.095, 0.125)),
    ],
)
def test_uniform_speed_arrival_time_is_euclidean_distance(shape, goal):
    spacing = 0.01
    grid = VoxelGrid(np.zeros(len(shape)), spacing, shape)
    occ = np.zeros(shape, bool)
    speed = fm2.velocity_map(occ, spacing)
    assert np.all(speed == 1.0)
    t = fm2.arrival_time(speed, goal, spacing)
    dist = np.linalg.norm(grid.cell_centres() - np.asarray(goal), axis=-1)
    assert not np.ma.getmaskarray(t).any()
    assert np.abs(t - dist).max() < spacing  # within one cell


def test_velocity_map_range_saturation_and_methods():
    grid, occ, _, _ = demo_scene_2d()
    w = fm2.velocity_map(occ, grid.spacing)
    assert w.min() == 0 and w.max() == pytest.approx(1.0) and np.all(w[occ] == 0) and np.all(w[~occ] > 0)
    sat = fm2.velocity_map(occ, grid.spacing, saturation=0.5)
    d = fm2.distance_map(occ, grid.spacing)
    np.testing.assert_allclose(sat, np.minimum(d / 0.5, 1.0))
    np.testing.assert_allclose(fm2.distance_map(occ, grid.spacing, "scipy"), d, atol=1e-6)
    fmm = fm2.distance_map(occ, grid.spacing, "fmm")
    free = d > 2 * grid.spacing[0]
    assert np.abs(fmm - d)[free].max() < 3 * grid.spacing[0]


def test_anisotropic_spacing_distance():
    occ = np.zeros((30, 10), bool)
    occ[0, :] = True
    d = fm2.distance_map(occ, (0.01, 0.05))
    np.testing.assert_allclose(d[:, 5], 0.01 * np.arange(30))


def _free_cell(occ, rng):
    free = np.argwhere(~occ)
    return free[rng.integers(len(free))]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31), ndim=st.sampled_from([2, 3]), method=st.sampled_from(["fm2", "fm"]))
def test_random_scenes_paths_avoid_obstacles_and_end_at_goal(seed, ndim, method):
    rng = np.random.default_rng(seed)
    n = 40 if ndim == 2 else 18
    grid = VoxelGrid(rng.uniform(-1, 1, ndim), rng.uniform(0.01, 0.05), (n,) * ndim)
    prims = []
    for _ in range(rng.integers(1, 6)):
        centre = rng.uniform(grid.lower, grid.upper)
        size = rng.uniform(0.05, 0.25) * (grid.upper - grid.lower)
        if rng.random() < 0.5:
            prims.append(Sphere(tuple(centre), float(size[0])))
        else:
            angle = rng.uniform(0, np.pi) if ndim == 2 else None
            prims.append(Box(tuple(centre), tuple(size), rotation=angle))
    occ = grid.rasterize(prims, border=int(rng.integers(0, 2)))
    if (~occ).sum() < 2:
        return
    start_cell, goal_cell = _free_cell(occ, rng), _free_cell(occ, rng)
    start = grid.index_to_world(start_cell + rng.uniform(-0.3, 0.3, ndim) * (start_cell > 0))
    goal = grid.index_to_world(goal_cell.astype(float))
    labels, _ = ndimage.label(~occ)  # face connectivity, as the Fast Marching front moves
    connected = labels[tuple(start_cell)] == labels[tuple(goal_cell)]
    if not grid.contains(start):
        start = grid.index_to_world(start_cell.astype(float))
    try:
        path = fm2.plan(occ, start, goal, grid.spacing, grid.origin, method=method)
    except fm2.NoPathError as err:
        assert not connected, f"a path exists but plan said: {err}"
        assert "unreachable" in str(err)
        return
    assert connected
    np.testing.assert_allclose(path.points[0], start)
    np.testing.assert_allclose(path.points[-1], goal)
    assert not occ[tuple(grid.nearest_index(path.points).T)].any(), "a path point lies in an obstacle"
    assert np.all(path.clearance > 0)
    steps = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    # no jumps: a discrete fallback step goes at most to a neighbouring cell centre
    assert steps.max() <= 1.5 * np.linalg.norm(grid.spacing) * 1.01


def _gap_metrics(scene):
    grid, occ, start, goal = scene[:4]
    return {m: fm2.plan(occ, start, goal, grid.spacing, grid.origin, method=m).metrics() for m in ("fm", "fm2")}


@pytest.mark.parametrize("scene", [demo_scene_2d, demo_scene_3d], ids=["2d", "3d"])
def test_fm2_keeps_clearer_and_turns_less_sharply_than_fm(scene):
    metrics = _gap_metrics(scene())
    fm, fm2_ = metrics["fm"], metrics["fm2"]
    assert fm2_["min_clearance"] > 2 * fm["min_clearance"]
    assert fm2_["max_turning_per_metre"] < fm["max_turning_per_metre"]
    assert fm2_["length"] >= fm["length"] * 0.99  # FM is the shortest


def test_descent_survives_a_saddle():
    # The start sits right behind a disc on the line to the goal: the descent must go round it, not stall.
    grid = VoxelGrid.from_bounds((0, 0), (2, 1), 0.02)
    occ = grid.rasterize([Sphere((1.0, 0.5), 0.2)], border=1)
    path = fm2.plan(occ, (0.2, 0.5), (1.8, 0.5), grid.spacing, grid.origin)
    np.testing.assert_allclose(path.goal, (1.8, 0.5))
    assert not occ[tuple(grid.nearest_index(path.points).T)].any()
    assert path.length < 2.5


@pytest.mark.parametrize("ndim", [1, 2, 3, 4])
def test_plan_with_obstacles_in_n_dimensions(ndim):
    # The default distance is the edt package's, which transforms 2-D and 3-D grids only: scipy's elsewhere.
    grid = VoxelGrid.from_bounds((0.0,) * ndim, (1.0,) * ndim, 0.1 if ndim < 4 else 0.125)
    occ = np.zeros(grid.shape, bool)
    if ndim == 1:
        occ[-1] = True  # an obstacle at the end of the line
    else:
        occ[(grid.shape[0] // 2,) + (slice(0, -2),) * (ndim - 1)] = True  # a wall with a gap
    start, goal = np.full(ndim, 0.1), np.r_[0.9, np.full(ndim - 1, 0.1)] if ndim > 1 else np.array([0.7])
    path = fm2.plan(occ, start, goal, grid.spacing, grid.origin)
    np.testing.assert_allclose(path.goal, goal)
    assert not occ[tuple(grid.nearest_index(path.points).T)].any()
    np.testing.assert_allclose(
        fm2.distance_map(occ, grid.spacing), fm2.distance_map(occ, grid.spacing, method="scipy"), atol=1e-9
    )


def test_resource_bounds_are_refused_up_front():
    grid = VoxelGrid.from_bounds((0, 0), (1, 1), 0.1)
    occ = np.zeros(grid.shape, bool)
    with pytest.raises(ValueError, match=r"step must be in \[0.01, 1\] cells"):
        fm2.plan(occ, (0.1, 0.1), (0.9, 0.9), grid.spacing, grid.origin, step=1e-9)  # would run for hours
    with pytest.raises(ValueError, match="at most 67,108,864 .MAX_CELLS."):
        fm2.waves(np.zeros((420, 420, 420), bool), (0.5, 0.5, 0.5), 0.01)  # would fill the memory


def test_descent_counts_its_discrete_steps():
    # In free space the continuous descent always lowers T: no discrete step. On a hand-made arrival time
    # with a checkerboard ripple no continuous step lowers T, so every step is discrete, and counted so.
    grid = VoxelGrid.from_bounds((0, 0), (1, 1), 0.02)
    w = fm2.waves(np.zeros(grid.shape, bool), (0.8, 0.8), grid.spacing, grid.origin)
    stats = {}
    fm2.descend(w.arrival, (0.1, 0.2), grid.spacing, grid.origin, goal=w.goal, stats=stats)
    assert stats["steps"] > 10 and stats["fallback_steps"] == 0
    ripple = 0.05 * (np.indices(grid.shape).sum(axis=0) % 2)
    rippled = np.linalg.norm(grid.cell_centres() - 0.5, axis=-1) + ripple
    path = fm2.descend(np.ma.asarray(rippled), (0.1, 0.1), grid.spacing, grid.origin, goal=(0.5, 0.5), stats=stats)
    np.testing.assert_allclose(path[-1], (0.5, 0.5))
    assert stats["fallback_steps"] == stats["steps"] > 10
    assert stats["fallback_points"].shape == (stats["fallback_steps"], 2)


def test_path_fields_and_metrics():
    grid, occ, start, goal = demo_scene_2d()
    path = fm2.plan(occ, start, goal, grid.spacing, grid.origin)
    n = len(path.points)
    assert path.clearance.shape == path.velocity.shape == path.arrival.shape == (n,)
    assert path.arrival[0] > path.arrival[-1] and path.arrival[-1] == pytest.approx(0, abs=0.2)
    assert np.all(np.diff(path.arrival) < 1e-9), "arrival time must fall along the path"
    m = path.metrics()
    for key in (
        "length",
        "min_clearance",
        "mean_clearance",
        "turning_per_metre",
        "max_turning_per_metre",
        "time_velocity_map",
        "time_arrival_time",
        "time_descent",
        "time_total",
    ):
        assert np.isfinite(m[key]), key
    assert m["length"] == pytest.approx(path.length)


def _closed_box(ndim):
    n = 24 if ndim == 2 else 16
    occ = np.zeros((n,) * ndim, bool)
    inner = tuple(slice(6, 14) for _ in range(ndim))
    wall = tuple(slice(4, 16) for _ in range(ndim))
    occ[wall] = True
    occ[inner] = False
    return occ


@pytest.mark.parametrize("ndim", [2, 3])
def test_no_path_errors_say_why(ndim):
    occ = _closed_box(ndim)
    outside, inside, wall = (1.0,) * ndim, (10.0,) * ndim, (5.0,) * ndim
    with pytest.raises(fm2.NoPathError, match="goal .* unreachable"):
        fm2.plan(occ, outside, inside)
    with pytest.raises(fm2.NoPathError, match="start .* lies in an obstacle"):
        fm2.plan(occ, wall, outside)
    with pytest.raises(fm2.NoPathError, match="goal .* lies in an obstacle"):
        fm2.plan(occ, outside, wall)
    with pytest.raises(fm2.NoPathError, match="start .* outside the grid"):
        fm2.plan(occ, (-3.0,) * ndim, outside)
    with pytest.raises(fm2.NoPathError, match="goal .* outside the grid"):
        fm2.plan(occ, outside, (100.0,) * ndim)
    assert issubclass(fm2.NoPathError, ValueError)


def test_goal_in_a_one_cell_pocket_is_unreachable_not_a_crash():
    occ = np.ones((9, 9), bool)
    occ[1:4, 1:4] = False
    occ[6, 6] = False
    with pytest.raises(fm2.NoPathError, match="unreachable"):
        fm2.plan(occ, (2.0, 2.0), (6.0, 6.0))
    t = fm2.arrival_time((~occ).astype(float), (6.0, 6.0))
    assert t[6, 6] == 0 and np.ma.getmaskarray(t).sum() == occ.size - 1


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(occupancy=np.zeros((10, 10))), "occupancy must be a numpy array of dtype bool"),
        (dict(occupancy=[[False] * 10] * 10), "occupancy"),
        (dict(start=(1.0, 1.0, 1.0)), "start must have 2 coordinates"),
        (dict(goal=(5.0,)), "goal must have 2 coordinates"),
        (dict(spacing=0.0), "spacing"),
        (dict(spacing=(1.0, -1.0)), "spacing"),
        (dict(spacing=(1.0, 1.0, 1.0)), "spacing"),
        (dict(saturation=0.0), "saturation"),
        (dict(saturation=-2.0), "saturation"),
        (dict(method="astar"), "method"),
        (dict(start=(np.nan, 1.0)), "start must be finite"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(kwargs, match):
    args = dict(occupancy=np.zeros((10, 10), bool), start=(1.0, 1.0), goal=(8.0, 8.0))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        fm2.plan(**args)


def test_velocity_map_bad_input():
    with pytest.raises(ValueError, match="occupancy"):
        fm2.velocity_map(np.zeros((5, 5), int))
    with pytest.raises(ValueError, match="saturation"):
        fm2.velocity_map(np.zeros((5, 5), bool), saturation=0)
    with pytest.raises(ValueError, match="method"):
        fm2.velocity_map(np.zeros((5, 5), bool), method="manhattan")
    with pytest.raises(ValueError, match="spacing"):
        fm2.velocity_map(np.zeros((5, 5), bool), spacing=-1)


def test_waves_serve_many_starts_as_plan_does():
    occ = _closed_box(2)
    free = np.zeros_like(occ)
    free[8:12, 2:18] = True  # a wall with the goal on one side
    w = fm2.waves(free, (15.0, 15.0))
    for start in ((1.0, 1.0), (18.0, 3.0)):
        np.testing.assert_array_equal(w.path(start).points, fm2.plan(free, start, (15.0, 15.0)).points)
    assert set(w.timings) == {"velocity_map", "arrival_time"} and "descent" in w.path((1.0, 1.0)).timings
    enclosed = fm2.waves(occ, (1.0, 1.0))  # the goal outside the closed box
    with pytest.raises(fm2.NoPathError, match="unreachable from start"):
        enclosed.check_start((10.0, 10.0))
    with pytest.raises(fm2.NoPathError, match="start .* lies in an obstacle"):
        enclosed.path((5.0, 5.0))


def test_an_obstacle_next_to_the_goal_stays_walled_in_four_dimensions():
    """In 4-D the second wave's initial front (half a cell diagonal) reaches the goal's whole-cell neighbours;
    an obstacle among them was given an arrival time and a path ran through it (found by Hypothesis)."""
    rng = np.random.default_rng(2637)
    occupancy = rng.random((6, 6, 6, 6)) < 0.15
    start, goal = (1, 5, 0, 0), (0, 5, 4, 3)
    occupancy[start] = occupancy[goal] = False
    assert occupancy[0, 5, 3, 3]
    path = fm2.plan(occupancy, start, goal, step=0.5)
    assert (path.clearance > 0).all()
    assert not any(occupancy[tuple(np.rint(p).astype(int))] for p in path.points)
    assert fm2.arrival_time(fm2.velocity_map(occupancy), goal).mask[0, 5, 3, 3]
