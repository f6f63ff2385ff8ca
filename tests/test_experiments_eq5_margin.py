import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))

import eq5_margin  # noqa: E402

from dslam.cli.main import app  # noqa: E402
from dslam.core.frame import PointLabel  # noqa: E402
from dslam.grids.heightgrid import HeightGrid  # noqa: E402
from dslam.mapping.global_map import Anchor  # noqa: E402
from dslam.mapping.robot_map import CROSS_ROBOT, MOTION  # noqa: E402
from dslam.results.store import read_run  # noqa: E402
from tests.test_cli import _tiny_config  # noqa: E402


def _robot(unknown_columns=()):
    """r0's one keyframe: a point 2 cells from r1's wall (column 5) and one 4 cells away, both static and
    both cleared by eq. 5 at a margin of one cell, as a run would have flagged them; and a third, 6 cells
    away, that the run kept (say it lay under the clearing's height band)."""
    h = np.zeros((20, 20), np.float32)
    h[:, 5] = 3.0
    free = np.ones((20, 20), bool)
    free[:, 5] = False
    for c in unknown_columns:  # cells the peer never saw
        h[:, c], free[:, c] = np.nan, False
    peer = HeightGrid(h, free, 1.0)
    columns = np.array([7, 9, 11])
    a = Anchor.of_points(np.c_[columns - 10 + 0.5, np.full(3, 0.5), [1.0, 1.0, 0.1]],
                         np.full(3, PointLabel.STATIC))
    a.place(np.eye(4))
    a.reasons = {MOTION: np.zeros(3, bool), CROSS_ROBOT: np.array([True, True, False])}
    b = Anchor.of_points(np.zeros((1, 3)))
    b.place(np.eye(4))
    return SimpleNamespace(name="r0", map=SimpleNamespace(anchors={("r0", 0): a, ("r1", 0): b}),
                           loops=SimpleNamespace(own_grids={}, peer_grids={"r1": {0: peer}}))


def test_a_wider_margin_keeps_the_flags_only_of_points_still_in_a_peers_free_cell():
    r = _robot()
    by = {m: eq5_margin.with_margin(r, m)["with_multi_robot"]["static_removed"] for m in (1, 2, 4)}
    assert by == pytest.approx({1: 2 / 3, 2: 1 / 3, 4: 0.0})  # the kept point never joins
    assert r.map.anchors[("r0", 0)].reasons[CROSS_ROBOT].tolist() == [True, True, False]  # run's untouched


def test_seen_through_keeps_the_flag_of_a_point_whose_peer_cell_its_rays_did_not_pass():
    """r1 never saw column 6, the next cell outward of the point at column 7 (the grid's origin is at its
    centre, to the point's right): seen through, that point keeps its place; the one at column 9, whose
    next cell outward r1 saw, is still cleared."""
    r = _robot(unknown_columns=(6,))
    by = {t: eq5_margin.with_margin(r, 1, seen_through=t)["with_multi_robot"]["static_removed"]
          for t in (False, True)}
    assert by == pytest.approx({False: 2 / 3, True: 1 / 3})
    assert not eq5_margin.run_seen_through({}) and eq5_margin.run_seen_through({"free_seen_through": True})


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eq5")
    out = tmp / "out"
    r = CliRunner().invoke(app, ["run", str(_tiny_config(tmp)), "--out", str(out),
                                 "--set", "mapping.free_margin_cells=1"])
    assert r.exit_code == 0, r.output
    return out


def test_the_runs_own_margin_gives_the_runs_own_figures(tiny_run, tmp_path):
    """The plumbing on a finished run: its margin read back, its figures replayed, the table written. (The
    tiny run's eq. 5 clears nothing; the replay's rule is the synthetic test's above.)"""
    run = read_run(tiny_run)
    summary = json.loads((tiny_run / "summary.json").read_text())["map"]
    assert eq5_margin.run_margin(eq5_margin.run_mapping(tiny_run)) == 1
    for r in run.robots.values():
        assert eq5_margin.with_margin(r, 1, seen_through=True) == summary[r.name]["dynamic"]
    eq5_margin.main(["--run", str(tiny_run), "--margins", "2", "--out", str(tmp_path)])
    text = (tmp_path / "eq5_margin.md").read_text()
    assert eq5_margin.run_seen_through(eq5_margin.run_mapping(tiny_run))  # the default
    assert "| r0 | 2 | yes | with eq. 5 |" in text and "that eq. 5 alone removed (margin 1)" in text
    with pytest.raises(SystemExit, match="only wider margins"):
        eq5_margin.main(["--run", str(tiny_run), "--margins", "0", "--out", str(tmp_path)])


def test_a_run_without_seen_through_gets_a_row_with_it():
    """The table of a run that counted every empty cell says so and lists the seen-through replay beside
    its own margin."""
    r = _robot(unknown_columns=(6,))
    rows = {"r0": {(1, t): eq5_margin.with_margin(r, 1, seen_through=t) for t in (False, True)}}
    text = eq5_margin.table(rows, {}, 1, "cmd", through=False)
    assert "counted its peers' empty cells whether seen through or not" in text
    assert "| r0 | 1 | no | with eq. 5 | 66.67 % |" in text
    assert "| r0 | 1 | yes | with eq. 5 | 33.33 % |" in text
    assert "only where seen through" in eq5_margin.table(rows, {}, 1, "cmd", through=True)


def test_main_replays_seen_through_for_a_run_made_without_it(tmp_path):
    """A run from before the rule (or with it off) gets the seen-through row at its own margin, and only
    there: the wider margins stay as the run counted its cells."""
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", str(_tiny_config(tmp_path)), "--out", str(out),
                                 "--set", "mapping.free_seen_through=false"])
    assert r.exit_code == 0, r.output
    assert not eq5_margin.run_seen_through(eq5_margin.run_mapping(out))
    eq5_margin.main(["--run", str(out), "--margins", "3", "--out", str(tmp_path)])
    text = (tmp_path / "eq5_margin.md").read_text()
    assert "whether seen through or not" in text
    assert "| r0 | 2 | no | with eq. 5 |" in text and "| r0 | 3 | no | with eq. 5 |" in text
    assert "| r0 | 2 | yes | with eq. 5 |" in text and "| r0 | 3 | yes |" not in text
