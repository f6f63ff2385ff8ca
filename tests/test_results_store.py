"""A robot's results survive the results folder exactly, and a damaged folder is a clear error."""

import dataclasses

import numpy as np
import pytest

from dslam.config.loader import validate
from dslam.core.errors import DataError
from dslam.datasets.split import RobotRange, split
from dslam.results import Truth, read_run, write_messages, write_robot, write_run_info, write_truth
from dslam.team import Team

CFG = validate({"robots": [{"name": "r0", "start": 0, "stop": 45}, {"name": "r1", "start": 30, "stop": 75}]})


@pytest.fixture(scope="module")
def team(tiny_sim):
    views = split(tiny_sim, [RobotRange(r.name, r.start, r.stop) for r in CFG.robots])
    team = Team(CFG, views)
    team.run()
    return team


def _same(a, b, path=""):
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            # not kept: the map's range mask and transformed-point cache (rebuilt), a grid's local ground
            if f.name not in ("kept", "world", "ground"):
                _same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.shape == b.shape and a.dtype == b.dtype, path
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), path
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            _same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for k, (u, v) in enumerate(zip(a, b)):
            _same(u, v, f"{path}[{k}]")
    elif hasattr(a, "model_dump"):
        assert a.model_dump() == b.model_dump(), path
    else:
        assert a == b, path


def test_a_robot_result_reads_back_exactly(team, tmp_path):
    results = [r.result() for r in team.robots]
    assert results[1].loops.candidates and results[1].backend.events and results[1].map.anchors
    for r in results:
        write_robot(tmp_path, r)
    for v in team.views:
        write_truth(tmp_path, v.spec.name, Truth.of_view(v))
    write_messages(tmp_path / "messages.csv", team.bus.stats.records)
    write_run_info(tmp_path, {"robots": ["r0", "r1"]})
    run = read_run(tmp_path)
    assert list(run.robots) == ["r0", "r1"] and len(run.messages) == len(team.bus.stats.records)
    for r in results:
        _same(r, run.robots[r.name], r.name)
    assert np.array_equal(run.truth["r1"].gt_world, team.views[1].gt_world)
    m = run.robots["r1"].map
    assert np.array_equal(m.points().cloud(), team.robots[1].map.points.cloud())  # the same map


def test_a_damaged_results_folder_is_a_clear_error(team, tmp_path):
    write_robot(tmp_path, team.robots[0].result())
    with pytest.raises(DataError, match="no robot results"):
        read_run(tmp_path / "robots" / "r0")
    (tmp_path / "robots" / "r0" / "map.npz").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(DataError, match=r"map\.npz: cannot read"):
        read_run(tmp_path)
    (tmp_path / "robots" / "r0" / "result.json").write_text("{")
    with pytest.raises(DataError, match=r"result\.json: cannot read"):
        read_run(tmp_path)


def test_a_team_folder_reads_only_the_configs_robots_and_skips_a_damaged_one(team, tmp_path):
    from dslam.comm.bus import Record, Status

    for r in team.robots:
        write_robot(tmp_path / r.name, r.result())  # one folder per robot, as robot processes write them
    write_robot(tmp_path / "ghost", team.robots[0].result())  # an earlier run's robot, not in the config
    (tmp_path / "ghost" / "robots" / "r0").rename(tmp_path / "ghost" / "robots" / "ghost")
    sent = Record(0, "submap/2.5d", "r0", "*", 100, 1.0)
    got = Record(0, "submap/2.5d", "r0", "r1", 100, 1.0, 1.1, Status.DELIVERED)
    write_messages(tmp_path / "r0" / "messages.csv", [sent])
    write_messages(tmp_path / "r1" / "messages.csv", [got])
    run = read_run(tmp_path, ["r1", "r0"])
    assert list(run.robots) == ["r1", "r0"]  # the config's order, the ghost left out
    assert [(m.sender, m.receiver) for m in run.messages] == [("r0", "r1")]  # each delivery once
    (tmp_path / "r1" / "robots" / "r1" / "grids.npz").write_bytes(b"PK\x03\x04" + bytes(64))
    run = read_run(tmp_path, ["r0", "r1"])
    assert list(run.robots) == ["r0"] and "grids.npz" in run.info["unreadable"]["r1"]


def test_a_malformed_result_is_a_data_error_naming_the_folder(team, tmp_path):
    from dslam.results import read_robot

    d = write_robot(tmp_path, team.robots[0].result())
    (d / "result.json").write_text("{}")
    with pytest.raises(DataError, match=r"robots/r0: malformed result \(KeyError"):
        read_robot(d)
    from dslam.results.store import _load

    data = bytearray((d / "map.npz").read_bytes())  # a compressed archive damaged in the middle
    data[len(data) // 2 : len(data) // 2 + 64] = bytes(64)
    (d / "map.npz").write_bytes(bytes(data))
    with pytest.raises(DataError, match="map.npz: cannot read"):
        _load(d / "map.npz")


def test_the_joint_frame_needs_only_the_references_truth_not_its_result(team, tmp_path):
    from dslam.eval.joint import joint_ate

    r1 = team.robots[1].result()
    assert r1.T_reference_own is not None  # r1 joined r0's frame in this run
    write_robot(tmp_path / "r1", r1)  # r0's process failed: only r1's folder, with both truths in it
    for v in team.views:
        write_truth(tmp_path / "r1", v.spec.name, Truth.of_view(v))
    joint = joint_ate(read_run(tmp_path, ["r0", "r1"]))
    assert joint["robots_in_shared_frame"] == ["r1"] and joint["backend"]["r1"] < 1.0


def test_a_result_written_before_loops_were_shared_still_reads(team, tmp_path):
    """Issue 19 changed the online queries' record (both ways, with the database robot and id range) and
    added the loops peers sent; an older folder's loops read as the robot's queries against its own."""
    import json

    from dslam.results import read_robot

    d = write_robot(tmp_path, team.robots[0].result())
    loops = json.loads((d / "loops.json").read_text())
    loops.pop("received")
    for q in loops["queries"]:  # the old form: a peer's submap against our keyframes below db_size
        q.update(peer=q.pop("robot"), peer_kf=q.pop("kf"), top_own_kf=q.pop("top"), db_size=q.pop("db_hi"))
        del q["db"], q["db_lo"]
    (d / "loops.json").write_text(json.dumps(loops))
    old = read_robot(d).loops
    assert old.received == [] and old.queries
    assert all(q.db == "r0" and q.db_lo == 0 for q in old.queries)
    new = team.robots[0].result().loops.queries
    assert [(q.robot, q.kf, q.top, q.score, q.db_hi) for q in old.queries] == [
        (q.robot, q.kf, q.top, q.score, q.db_hi) for q in new]  # the fields went where they belong
