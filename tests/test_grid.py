"""VoxelGrid: transforms, n-linear sampling, gradients and rasterisation of primitives."""

import numpy as np
import pytest

from fm2gym.grid import Box, Cylinder, HalfSpace, PointSampler, Sphere, VoxelGrid


@pytest.fixture
def grid3():
    return VoxelGrid((-0.2, 0.1, 0.0), (0.01, 0.02, 0.015), (30, 20, 25))


def test_world_index_round_trip(grid3):
    rng = np.random.default_rng(0)
    idx = rng.uniform(0, np.array(grid3.shape) - 1, size=(100, 3))
    world = grid3.index_to_world(idx)
    np.testing.assert_allclose(grid3.world_to_index(world), idx, atol=1e-12)
    np.testing.assert_allclose(grid3.index_to_world([0, 0, 0]), grid3.origin)
    assert grid3.contains(grid3.upper) and not grid3.contains(grid3.upper + 0.01)
    np.testing.assert_array_equal(grid3.nearest_index(grid3.index_to_world([[3.4, 7.6, 0.2]])), [[3, 8, 0]])


def test_from_bounds_covers_the_box():
    grid = VoxelGrid.from_bounds((0, 0), (1.0, 0.5), 0.05)
    assert grid.shape == (21, 11)
    np.testing.assert_allclose(grid.upper, (1.0, 0.5))


def test_sampling_is_exact_on_linear_fields(grid3):
    coeff = np.array([2.0, -3.0, 0.5])
    field = grid3.cell_centres() @ coeff + 1.0
    rng = np.random.default_rng(1)
    pts = grid3.index_to_world(rng.uniform(0, np.array(grid3.shape) - 1, size=(200, 3)))
    np.testing.assert_allclose(grid3.sample(field, pts), pts @ coeff + 1.0, atol=1e-10)
    np.testing.assert_allclose(grid3.sample_gradient(field, pts), np.tile(coeff, (200, 1)), atol=1e-9)
    assert isinstance(grid3.sample(field, pts[0]), float)


def test_point_sampler_matches_vectorised_sampling_inside(grid3):
    rng = np.random.default_rng(2)
    field = rng.random(grid3.shape)
    sampler = PointSampler(grid3, field)
    pts = grid3.index_to_world(rng.uniform(1, np.array(grid3.shape) - 2, size=(100, 3)))
    np.testing.assert_allclose([sampler.value(p) for p in pts], grid3.sample(field, pts), atol=1e-12)
    np.testing.assert_allclose([sampler.gradient(p) for p in pts], grid3.sample_gradient(field, pts), atol=1e-9)


def test_sample_point_matches_sample_with_channels(grid3):
    rng = np.random.default_rng(5)
    stack = rng.random((*grid3.shape, 4))
    pts = grid3.index_to_world(rng.uniform(0, np.array(grid3.shape) - 1, size=(50, 3)))
    np.testing.assert_allclose([grid3.sample_point(stack, p) for p in pts], grid3.sample(stack, pts), atol=1e-12)
    assert grid3.sample(stack, pts[0]).shape == (4,)


def _inside_box(points, centre, half, rot):
    local = (points - centre) @ rot
    return np.all(np.abs(local) <= half, axis=1)


def test_rotated_box_rasterises_like_a_point_test(grid3):
    q = np.array([0.2, -0.1, 0.3, 0.9])
    q /= np.linalg.norm(q)
    box = Box((-0.05, 0.3, 0.2), (0.06, 0.1, 0.05), rotation=q)
    occ = grid3.rasterize([box])
    centres = grid3.cell_centres().reshape(-1, 3)
    expected = _inside_box(centres, np.array(box.centre), np.array(box.half_extents), box._rot)
    np.testing.assert_array_equal(occ.ravel(), expected)
    assert occ.sum() > 50


def test_sphere_cylinder_halfspace_and_inflation():
    grid = VoxelGrid.from_bounds((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5), 0.02)
    cell = np.prod(grid.spacing)
    ball = grid.rasterize([Sphere((0, 0, 0), 0.3)])
    assert ball.sum() * cell == pytest.approx(4 / 3 * np.pi * 0.3**3, rel=0.03)
    cyl = grid.rasterize([Cylinder((0, 0, 0), 0.2, 0.25)])
    assert cyl.sum() * cell == pytest.approx(np.pi * 0.2**2 * 0.5, rel=0.05)
    tilted = grid.rasterize([Cylinder((0, 0, 0), 0.2, 0.25, rotation=(np.sin(0.4), 0, 0, np.cos(0.4)))])
    assert tilted.sum() == pytest.approx(cyl.sum(), rel=0.05) and not np.array_equal(tilted, cyl)
    table = grid.rasterize([HalfSpace((0, 0, 1), -0.1)])
    z = grid.cell_centres()[..., 2]
    np.testing.assert_array_equal(table, z <= -0.1)
    inflated = grid.rasterize([Sphere((0, 0, 0), 0.3)], inflate=0.05)
    assert inflated.sum() * cell == pytest.approx(4 / 3 * np.pi * 0.35**3, rel=0.03)
    assert np.all(inflated[ball])


def test_border_and_2d_primitives():
    grid = VoxelGrid.from_bounds((0, 0), (1, 1), 0.1)
    occ = grid.rasterize([Box((0.5, 0.5), (0.1, 0.1), rotation=np.pi / 4)], border=1)
    assert occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all()
    assert occ[5, 5] and not occ[3, 3]


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: VoxelGrid((0, 0), (0.1, -0.1), (5, 5)), "spacing"),
        (lambda: VoxelGrid((0, 0), (0.1, 0.1), (5, 1)), "shape"),
        (lambda: VoxelGrid((0, np.nan), 0.1, (5, 5)), "origin"),
        (lambda: Box((0, 0, 0), (0.1, 0.0, 0.1)), "half_extents"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), rotation=(0, 0, 0, 2)), "quaternion"),
        (lambda: Sphere((0, 0, 0), -1.0), "radius"),
        (lambda: Cylinder((0, 0), 0.1, 0.1), "3-D"),
        (lambda: HalfSpace((0, 0, 0), 0.0), "normal"),
        (lambda: VoxelGrid((0, 0), 0.1, (5, 5)).rasterize([], inflate=-1), "inflate"),
        (lambda: VoxelGrid((0, 0), 0.1, (5, 5)).rasterize([Sphere((0, 0, 0), 1)]), "3-D but the grid is 2-D"),
        (lambda: VoxelGrid((0, 0), 0.1, (5, 5)).sample(np.zeros((4, 4)), (0, 0)), "shape"),
        (lambda: VoxelGrid((0, 0), 0.1, (5, 5)).world_to_index([0, 0, 0]), "shape"),
    ],
)
def test_bad_input_names_the_value(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_field_sampler_gives_sample_exactly():
    from fm2gym.grid import FieldSampler

    grid = VoxelGrid.from_bounds((-0.1, 0.0, 0.2), (0.1, 0.15, 0.3), 0.01)
    rng = np.random.default_rng(5)
    values = rng.random((*grid.shape, 2, 3))
    pts = rng.uniform(grid.lower - 0.02, grid.upper + 0.02, (50, 3))  # some outside: clamped alike
    np.testing.assert_array_equal(FieldSampler(grid, values)(pts), grid.sample(values, pts))
    with pytest.raises(ValueError, match="grid's shape"):
        FieldSampler(grid, values[:-1])


def test_window_is_the_cells_between_its_bounds_as_a_grid_of_their_own(grid3):
    lo, hi = (1, 2, 0), (4, 3, 3)
    sub, cut = grid3.window(lo, hi)
    assert sub.shape == (4, 2, 4) and sub.spacing == grid3.spacing
    np.testing.assert_allclose(sub.origin, grid3.index_to_world(np.array(lo, dtype=float)))
    np.testing.assert_allclose(sub.cell_centres(), grid3.cell_centres()[cut])  # the same cells, in order
    field = np.random.default_rng(0).random(grid3.shape)
    inside = sub.index_to_world(np.array([1.5, 0.5, 2.25]))
    assert sub.sample(field[cut], inside) == pytest.approx(grid3.sample(field, inside))
    whole, every = grid3.window((0, 0, 0), np.array(grid3.shape) - 1)
    assert whole.shape == grid3.shape and field[every].shape == field.shape


@pytest.mark.parametrize(
    "lower, upper",
    [((0, 0, 0), (0, 0, 99)), ((-1, 0, 0), (2, 2, 2)), ((3, 3, 3), (2, 3, 3)), ((0, 0), (1, 1))],
)
def test_a_window_outside_the_grid_is_refused(grid3, lower, upper):
    with pytest.raises(ValueError, match="window"):
        grid3.window(lower, upper)


def test_point_sampler_names_a_bad_point():
    grid = VoxelGrid((0.0, 0.0), (0.1, 0.1), (4, 5))
    sampler = PointSampler(grid, np.arange(20.0).reshape(4, 5))
    for bad in ((0.1,), (0.1, 0.2, 0.3), (np.nan, 0.1), (0.1, np.inf)):
        with pytest.raises(ValueError, match="point must be 2 finite coordinates"):
            sampler.value(bad)
        with pytest.raises(ValueError, match="point must be 2 finite coordinates"):
            sampler.gradient(bad)
    assert sampler.value((0.1, 0.2)) == pytest.approx(7.0)  # cell (1, 2)


def test_primitives_take_points_with_leading_axes():
    # (N, 1, 3) points: one product per point, as the laws' map reads them; the same distances as (N, 3).
    rng = np.random.default_rng(2)
    pts = rng.normal(0, 0.1, (50, 3))
    for prim in (
        Box((0.01, 0.0, 0.02), (0.02, 0.03, 0.01), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])),
        Sphere((0.0, 0.01, 0.0), 0.03),
        Cylinder((0.0, 0.0, 0.01), 0.02, 0.04),
        HalfSpace((0.0, 0.0, 1.0), 0.01),
    ):
        stacked = prim.signed_distance(pts[:, None, :])
        assert stacked.shape == (50, 1)
        np.testing.assert_allclose(stacked[:, 0], prim.signed_distance(pts), rtol=0, atol=1e-15)
