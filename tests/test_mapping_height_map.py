import numpy as np

from dslam.core.geometry import make_T
from dslam.grids.heightgrid import HeightGrid
from dslam.mapping.height_map import GlobalHeightMap, cleared_by_others


def _grid(obstacles: dict, free: list, n=20):
    """A 20 x 20 grid of 1 m cells: heights at given cells (row, col), free cells listed."""
    h = np.full((n, n), np.nan, np.float32)
    f = np.zeros((n, n), bool)
    for rc in free:
        h[rc], f[rc] = 0.0, True
    for rc, v in obstacles.items():
        h[rc] = v
    return HeightGrid(h, f, 1.0)


def test_a_place_one_robot_saw_free_clears_what_another_saw_there():
    """r0 recorded a car at cell (10, 15) and a wall along column 5; r1, later, saw the car's cell free
    and the wall still there."""
    car, wall = (10, 15), {(r, 5): 3.0 for r in range(20)}
    r0 = _grid({car: 1.5, **wall}, [])
    free_r1 = [(r, c) for r in range(20) for c in range(8, 20)]
    r1 = _grid(dict(wall), free_r1)
    hm = GlobalHeightMap()
    hm.add(("r0", 0), r0, np.eye(4))
    hm.add(("r1", 0), r1, np.eye(4))
    raster = hm.raster()
    # r0's points: on the car and on the wall (grid frame: x along columns, y along rows, centred)
    centre = lambda rc: np.array([rc[1] - 10 + 0.5, rc[0] - 10 + 0.5, 0.5])  # noqa: E731
    pts = np.array([centre(car), centre((4, 5)), centre((12, 5))])
    cleared = cleared_by_others(raster, "r0", pts, np.ones(3, bool))
    assert cleared.tolist() == [True, False, False]
    # a robot's own free cells never clear its own points, and ground points are never cleared
    assert not cleared_by_others(raster, "r1", pts, np.ones(3, bool)).any()
    assert not cleared_by_others(raster, "r0", pts, np.zeros(3, bool)).any()


def test_cells_beside_an_obstacle_do_not_count_as_seen_free():
    wall = {(r, 5): 3.0 for r in range(20)}
    free = [(r, c) for r in range(20) for c in range(0, 20) if c != 5]
    hm = GlobalHeightMap(wall_margin_cells=1)
    hm.add(("r1", 0), _grid(wall, free), make_T(np.eye(3), np.array([100.0, 50.0, 0.0])))
    raster = hm.raster()
    r1_free = raster.free_by["r1"]
    row, col, inside = raster.cells(np.array([[100.0 - 10 + 4.5, 50.5, 0], [100.0 - 10 + 9.5, 50.5, 0]]))
    assert inside.all() and not r1_free[row[0], col[0]] and r1_free[row[1], col[1]]
    assert np.nanmax(raster.heights) == 3.0


def test_a_wider_margin_keeps_a_peers_free_cells_farther_from_its_obstacles():
    """r1 saw a wall along column 5 and everything else free; r0's point two cells from that wall is
    cleared with a margin of one cell, kept with two (the robot map's default, for the frame transform's
    error), and a point four cells away is cleared by both."""
    from dslam.mapping.robot_map import MapConfig, RobotMap

    wall = {(r, 5): 3.0 for r in range(20)}
    free = [(r, c) for r in range(20) for c in range(0, 20) if c != 5]
    pts = np.array([[7 - 10 + 0.5, 0.5, 0.5], [9 - 10 + 0.5, 0.5, 0.5]])  # columns 7 and 9
    cleared = {}
    for margin in (1, 2):
        hm = GlobalHeightMap(wall_margin_cells=margin)
        hm.add(("r1", 0), _grid(wall, free), np.eye(4))
        cleared[margin] = cleared_by_others(hm.raster(), "r0", pts, np.ones(2, bool)).tolist()
    assert cleared == {1: [True, True], 2: [False, True]}
    assert RobotMap("r0", MapConfig()).heights.margin == MapConfig().free_margin_cells == 2


def test_a_peers_empty_cell_counts_only_where_its_rays_went_on_past_it():
    """r1 saw the ground up to a glass front along column 14 that returned nothing, and nothing behind it
    (unknown), while at rows 0-4 a gap let its rays on to a wall at column 18. r0 saw a wall standing in
    column 13 (its glass front, a metre off in r0's frame). Seen through, only the cells whose next cell
    outward r1 saw count: the wall at row 10 stays, the one in the gap and the near cells are cleared."""
    from dslam.mapping.robot_map import MapConfig, RobotMap

    free = [(r, c) for r in range(20) for c in range(10, 14)]
    free += [(r, c) for r in range(5) for c in range(14, 18)]
    g = _grid({(r, 18): 3.0 for r in range(5)}, free)
    pts = np.array([[13 - 10 + 0.5, 10 - 10 + 0.5, 1.0],  # at the glass front, row 10
                    [13 - 10 + 0.5, 2 - 10 + 0.5, 1.0],  # the same column in the gap
                    [11 - 10 + 0.5, 10 - 10 + 0.5, 1.0]])  # nearer the observer
    cleared = {}
    for through in (False, True):
        hm = GlobalHeightMap(wall_margin_cells=0, seen_through=through)
        hm.add(("r1", 0), g, np.eye(4))
        cleared[through] = cleared_by_others(hm.raster(), "r0", pts, np.ones(3, bool)).tolist()
    assert cleared == {False: [True, True, True], True: [False, True, True]}
    assert RobotMap("r0", MapConfig()).heights.seen_through and MapConfig().free_seen_through
    assert not RobotMap("r0", MapConfig(free_seen_through=False)).heights.seen_through


def test_the_next_cell_outward_is_the_first_one_the_line_from_the_origin_enters():
    """Off the diagonals the line leaves a cell into the neighbour along the axis it runs closer to, not
    into the diagonal one; a cell only crossed by a ray (free, no height) counts as seen, the grid's
    outer ring has no next cell inside it, and the origin's own cell (an odd grid) counts."""
    from dslam.mapping.height_map import seen_beyond

    def all_seen():
        return _grid({}, [(r, c) for r in range(20) for c in range(20)])  # the origin at (10, 10)

    ring = np.ones((20, 20), bool)
    ring[1:19, 1:19] = False
    assert (seen_beyond(all_seen()) == ~ring).all()
    g = all_seen()  # (13, 14)'s centre is at (4.5, 3.5): the line runs closer to x, so (13, 15) is next
    g.heights[13, 15], g.free[13, 15] = np.nan, False
    assert not seen_beyond(g)[13, 14] and seen_beyond(g)[14, 15]
    g.free[13, 15] = True  # crossed by a ray, no height: seen
    assert seen_beyond(g)[13, 14]
    g = all_seen()
    g.heights[14, 15], g.free[14, 15] = np.nan, False  # the diagonal neighbour is not the next cell
    assert seen_beyond(g)[13, 14]
    odd = HeightGrid(np.full((5, 5), np.nan, np.float32), np.zeros((5, 5), bool), 1.0)
    odd.heights[2, 2] = 0.0
    assert seen_beyond(odd)[2, 2] and seen_beyond(odd).sum() == 1
