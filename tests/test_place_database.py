import numpy as np
import pytest

from dslam.core.geometry import se2_to_T
from dslam.place.database import DescriptorDB, make_recognizer
from tests.helpers import box_scene, grid_seen_from


@pytest.mark.parametrize("name", ["ring", "scan_context"])
def test_query_finds_the_place_among_many(name):
    rec = make_recognizer(name)
    db = DescriptorDB(rec)
    for k in range(20):  # 20 places, grown past the initial capacity of 16
        db.add(100 + k, rec.describe(grid_seen_from(box_scene(k), np.eye(4))))
    q = rec.describe(grid_seen_from(box_scene(7), se2_to_T(0.5, -0.5, 0.8)))
    best = db.query(q, k=3)
    assert best[0].key == 107 and len(best) == 3 and best[0].score >= best[1].score
    assert db.query(q, k=1, exclude_recent=13)[0].key != 107  # the newest 13 entries are skipped
    assert len(db.scores(q)[0]) == 20
    allowed = np.ones(20, bool)
    assert [m.key for m in db.query(q, k=5, allowed=allowed)] == [m.key for m in db.query(q, k=5)]
    allowed[7] = False  # the place itself is not a candidate
    only = db.query(q, k=19, allowed=allowed)
    assert len(only) == 19 and 107 not in [m.key for m in only]
    assert db.query(q, k=3, allowed=np.zeros(20, bool)) == []


def test_empty_database_and_unknown_descriptor():
    rec = make_recognizer("ring")
    assert DescriptorDB(rec).query(rec.describe(grid_seen_from(box_scene(0), np.eye(4)))) == []
    with pytest.raises(ValueError, match="unknown place descriptor"):
        make_recognizer("sift")
