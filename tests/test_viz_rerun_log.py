"""The viewer (issue 17, point 4): ``dslam view RESULTS`` and ``dslam run --rerun FILE``, headless: the
recording is written, read back with rerun, and holds what it should."""

import shutil
from collections import Counter

from typer.testing import CliRunner

from dslam.cli.main import app


def entities(path) -> Counter:
    """Rows logged per entity path in a .rrd file."""
    from rerun.chunk import RrdReader

    rows = Counter()
    for chunk in RrdReader(path).stream():
        rows[str(chunk.entity_path)] += chunk.num_rows
    return rows


def test_view_writes_a_recording_of_the_run(no_truth_run, tmp_path):
    folder = tmp_path / "out"
    shutil.copytree(no_truth_run[0], folder)
    r = CliRunner().invoke(app, ["view", str(folder), "--no-spawn", "--submap-every", "2"])
    assert r.exit_code == 0, r.output
    e = entities(folder / "view.rrd")
    for robot in ("r0", "r1"):  # both joined: drawn in the shared frame
        assert e[f"/world/{robot}/path"] >= 1 and e[f"/world/{robot}/pose"] >= 5
        assert e[f"/world/{robot}/submap"] >= 2 and e[f"/world/map/{robot}"] >= 1
    rows = (folder / "loops.csv").read_text().splitlines()[1:]
    inter = sum(",inter," in row for row in rows)
    assert inter and sum(p.startswith("/world/loops/inter/") for p in e) == inter  # a line per loop


def test_run_records_while_running(tmp_path):
    from tests.test_cli import _tiny_config

    rrd = tmp_path / "live.rrd"
    r = CliRunner().invoke(app, ["run", str(_tiny_config(tmp_path)), "--out", str(tmp_path / "out"),
                                 "--rerun", str(rrd)])
    assert r.exit_code == 0, r.output
    e = entities(rrd)
    assert e["/world/r0/pose"] >= 2 * 5  # live poses, then the whole run again at the end
    assert e["/world/r0/path"] >= 1
