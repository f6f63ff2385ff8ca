import numpy as np

from dslam.merge.grid import Cell, MapTransform, OccupancyGrid
from dslam.merge.tbm import CONFLICT, FREE, OCC, UNKNOWN, BeliefGrid, merge_maps
from tests.helpers import room_grid


def _grid(values):
    return OccupancyGrid(np.array(values, np.int8), 0.05)


def test_conjunction_keeps_agreement_and_shows_conflict():
    a = _grid([[Cell.FREE, Cell.OCCUPIED, Cell.FREE, Cell.UNKNOWN]] * 2)
    b = _grid([[Cell.FREE, Cell.OCCUPIED, Cell.OCCUPIED, Cell.OCCUPIED]] * 2)
    m = BeliefGrid.from_occupancy(a).combine(BeliefGrid.from_occupancy(b))
    assert np.allclose(m.masses.sum(axis=0), 1.0)
    decided = m.decide()[0]
    assert decided.tolist() == [FREE, OCC, CONFLICT, OCC]
    assert m.masses[FREE, 0, 0] > 0.95 and m.masses[CONFLICT, 0, 2] > 0.8  # 0.99 agreeing; 0.81 conflicting
    assert m.masses[UNKNOWN, 0, 3] < 0.2


def test_merging_a_map_with_itself_has_no_conflict_and_an_offset_copy_does():
    g = room_grid()
    same = merge_maps(g, g, MapTransform())
    assert (same.decide() == CONFLICT).sum() == 0
    off = merge_maps(g, g, MapTransform(3.0, 0.0, 0.0))
    assert (off.decide() == CONFLICT).sum() > 50
    assert off.rgb().shape == g.shape + (3,)
