import numpy as np

from dslam.grids.heightgrid import GridParams, build_height_grid

P = GridParams(cell_m=1.0, size_x=60, size_y=60, max_rays=20000)
GROUND_Z = -1.73


def _scene():
    """Ground points on a 0.25 m lattice within 25 m, and a 2 x 2 x 2.5 m box at x 10-12, y -3..-1."""
    g = np.arange(-25, 25, 0.25) + 0.125
    X, Y = np.meshgrid(g, g)
    ground = np.c_[X.ravel(), Y.ravel(), np.full(X.size, GROUND_Z)]
    in_box = (ground[:, 0] >= 10) & (ground[:, 0] < 12) & (ground[:, 1] >= -3) & (ground[:, 1] < -1)
    bearing = np.arctan2(ground[:, 1], ground[:, 0])
    shadow = (ground[:, 0] >= 12) & (np.abs(bearing - np.arctan2(-2, 11)) < 0.09)
    ground = ground[~in_box & ~shadow]
    b = np.arange(0, 2, 0.2) + 0.1
    h = np.arange(0, 2.5, 0.2) + 0.1
    Bx, Bh = np.meshgrid(b, h)
    face = np.c_[10.0 + 0 * Bx.ravel(), -3 + Bx.ravel(), GROUND_Z + Bh.ravel()]  # the face towards the sensor
    Tx, Ty = np.meshgrid(b, b)
    top = np.c_[10 + Tx.ravel(), -3 + Ty.ravel(), np.full(Tx.size, GROUND_Z + 2.5)]
    return np.vstack([ground, face, top])


def test_a_box_lands_in_its_cells_with_its_height():
    grid = build_height_grid(_scene(), np.zeros(3), P)
    ix, iy, _ = grid.cell_of(np.array([[10.5, -2.5], [11.5, -1.5]]))
    assert np.allclose(grid.heights[iy, ix], 2.5, atol=0.05)
    assert not grid.free[iy, ix].any()
    # plain ground around it: height about zero and seen free
    gx, gy, _ = grid.cell_of(np.array([[5.5, 5.5], [-8.5, 3.5]]))
    assert np.all(grid.heights[gy, gx] < 0.05) and grid.free[gy, gx].all()
    # beyond the data: unknown
    ux, uy, _ = grid.cell_of(np.array([[28.5, 28.5]]))
    assert np.isnan(grid.heights[uy, ux]).all() and not grid.free[uy, ux].any()


def test_cell_geometry_is_centred_on_the_keyframe():
    grid = build_height_grid(_scene(), np.zeros(3), P)
    assert grid.shape == (60, 60)
    ix, iy, inside = grid.cell_of(np.array([[0.5, 0.5], [-0.5, -0.5], [30.5, 0.0]]))
    assert list(ix[:2]) == [30, 29] and list(iy[:2]) == [30, 29] and list(inside) == [True, True, False]
    assert np.allclose(grid.centres()[30, 30], [0.5, 0.5])


def test_rays_mark_free_only_where_nothing_stands():
    pts = _scene()
    no_ground_near = pts[np.linalg.norm(pts[:, :2] - [6.0, -1.2], axis=1) > 1.5]  # a gap in the ground data
    grid = build_height_grid(no_ground_near, np.zeros(3), P)
    ix, iy, _ = grid.cell_of(np.array([[6.5, -1.5]]))
    # crossed low on the way to the box
    assert np.isnan(grid.heights[iy, ix]).all() and grid.free[iy, ix].all()
    bx, by, _ = grid.cell_of(np.array([[10.5, -2.5]]))
    assert not grid.free[by, bx].any()


def test_empty_input_gives_an_unknown_grid():
    grid = build_height_grid(np.zeros((0, 3)), np.zeros(3), P)
    assert np.isnan(grid.heights).all() and not grid.free.any()


def _free_by_rows(grid, points, origin, ground, p):
    """Free cells as the rays' samples were marked before issue 19's rewrite: each sample's (x, y, z)
    gathered as a row, then ``HeightGrid.cell_of`` (written out)."""
    ends = points[:: max(1, len(points) // p.max_rays)]
    c = grid.cell_m
    cells = np.floor((ends[:, :2] - origin[:2]) / c).astype(np.int64)
    order = np.lexsort((ends[:, 2], cells[:, 1], cells[:, 0]))
    cells, ends = cells[order], ends[order]
    first = np.r_[True, np.any(cells[1:] != cells[:-1], axis=1)]
    ends = ends[first]
    length = np.linalg.norm(ends[:, :2] - origin[:2], axis=1)
    n_steps = int(np.ceil(min(length.max(), 0.5 * c * np.hypot(*grid.shape) + c) / c))
    s = np.arange(1, n_steps, dtype=np.float32)[None, :] * c / np.maximum(length[:, None], 1e-6)
    s = s.astype(np.float32)
    r, k = np.nonzero(s < 1.0 - c / np.maximum(length[:, None], 1e-6))
    pts = origin[None, :].astype(np.float32) + s[r, k][:, None] * (ends[r] - origin).astype(np.float32)
    ix, iy, inside = grid.cell_of(pts[:, :2])
    ix, iy, z = ix[inside], iy[inside], pts[inside, 2]
    low = z - ground[iy, ix] < p.ray_free_below_m
    free = np.zeros(grid.shape, bool)
    free[iy[low], ix[low]] = True
    return free


def test_the_rays_mark_the_cells_their_samples_fall_in_as_before():
    from dslam.grids.heightgrid import HeightGrid, _trace_free

    rng = np.random.default_rng(3)
    p = GridParams(size_x=41, size_y=29, cell_m=0.3, max_rays=500)  # odd sides, a cell not a power of 2
    pts = np.c_[rng.uniform(-9, 9, (3000, 2)), rng.uniform(-2, 3, 3000)]  # some beyond the grid
    for origin in (np.zeros(3), np.array([0.37, -1.21, 0.4])):
        ground = rng.uniform(-1.9, -1.5, (29, 41)).astype(np.float32)
        grid = HeightGrid(np.full((29, 41), np.nan, np.float32), np.zeros((29, 41), bool), 0.3, ground)
        _trace_free(grid, pts, origin, ground, p)
        expected = _free_by_rows(grid, pts, origin, ground, p)
        assert expected.any() and not expected.all()
        np.testing.assert_array_equal(grid.free, expected)
