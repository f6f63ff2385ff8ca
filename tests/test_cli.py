import json

import pytest
import yaml
from typer.testing import CliRunner

from dslam.cli.main import app
from tests.helpers import TINY_ROUTE, TINY_SENSOR, TINY_WORLD

runner = CliRunner()


def _tiny_config(tmp_path):
    tree = {
        "name": "tiny",
        "dataset": {"kind": "sim", "sim": {"trajectory": "procedural",
                                           "route": TINY_ROUTE.model_dump(mode="json"),
                                           # only what they set: a realism preset fills the rest
                                           "sensor": TINY_SENSOR.model_dump(mode="json", exclude_unset=True),
                                           "world": TINY_WORLD.model_dump(mode="json", exclude_unset=True)}},
        "robots": [{"name": "r0", "start": 0, "stop": 60},
                   {"name": "r1", "start": 70, "stop": 120, "reverse": True}],
    }
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump(tree))
    return p


@pytest.mark.parametrize("args", [[], ["run"], ["demo"], ["config"], ["sim"], ["sim", "export"],
                                  ["sim", "bench"], ["merge-grids"], ["robot"], ["team"]])
def test_every_command_has_help(args):
    r = runner.invoke(app, args + ["--help"])
    assert r.exit_code == 0 and "Usage" in r.output


@pytest.mark.parametrize("backend", ["sliding_window", "global"])
def test_run_writes_the_results_folder(tmp_path, backend):
    out = tmp_path / "out"
    r = runner.invoke(app, ["run", str(_tiny_config(tmp_path)), "--out", str(out),
                            "--set", f"backend={backend}"])
    assert r.exit_code == 0, r.output
    assert "x real time" in r.output and "loops found" in r.output  # both tables printed
    s = json.loads((out / "summary.json").read_text())
    for name in ("r0", "r1"):
        robot = s["robots"][name]
        for key in ("frames", "ate_rmse_m", "rpe_trans_percent", "timing"):
            assert key in robot, key
        assert robot["ate_rmse_m"] < 0.5
        assert {"wall_s", "stages_s"} <= set(robot["timing"])
    assert s["robots"]["r1"]["frames"] == 50
    assert (out / "config.yaml").exists() and (out / "plots" / "trajectories.png").stat().st_size > 1000
    for f in ("r0_est.tum", "r0_est.kitti", "r0_gt.tum", "r1_gt.kitti"):
        assert (out / "trajectories" / f).exists(), f
    assert yaml.safe_load((out / "config.yaml").read_text())["robots"][1]["reverse"] is True
    b = s["bandwidth"]
    assert b["messages"] == b["by_status"]["delivered"] > 0 and b["bytes_total"] > 0
    assert set(b["submap_bytes_mean"]) == {"2.5d", "2d", "3d"}
    assert b["submap_bytes_mean"]["3d"] > b["submap_bytes_mean"]["2.5d"]
    assert s["robots"]["r0"]["keyframes"] > 3 and s["robots"]["r1"]["submaps_received"]["r0"] > 3
    assert s["joint"]["reference"] == "r0" and "r0" in s["joint"]["robots_in_shared_frame"]
    team = s["joint"]["team"]["backend"]  # the team's figure, the last row of the first table
    assert min(s["joint"]["backend"].values()) <= team <= max(s["joint"]["backend"].values())
    assert f"| all, one alignment | | | | {team:.3f} |" in (out / "summary.md").read_text()
    assert s["timing"]["backend_step_ms"]["kind"] == backend
    steps = s["timing"]["backend_step_ms"]["r0"]
    assert (steps["mean"] > 0
            and len(steps["series"]) == len(steps["keyframes"]) >= s["robots"]["r0"]["keyframes"])
    assert (out / "plots" / "backend_step_ms.png").stat().st_size > 1000
    budget = s["robots"]["r1"]["timing"]
    assert budget["vs_odometry"] >= 1.0 and budget["real_time_factor"] > 0 and budget["data_s"] > 4.0
    assert {"candidates", "accepted", "false_positive"} <= set(s["loops"])
    intra = s["loops"]["intra"]  # the robots' own loops, scored like the others
    assert {"candidates", "accepted", "true_positive", "false_positive", "recall_at_1"} <= set(intra)
    assert intra["false_positive"] == 0 and "intra" in s["loops"]["per_robot"]["r0"]
    assert "x odometry" in (out / "summary.md").read_text()
    m = s["map"]["r0"]  # the reference: its map is in the shared frame (r1 here never meets r0)
    assert m["frame"] == "shared" and m["map_points"] > 1000 and m["memory_mb"] > 0 and len(m["growth"]) >= 2
    assert 0 <= m["dynamic"]["frame_to_frame"]["static_removed"] < 0.05
    assert m["accuracy_own_points"]["median_m"] < 0.5 and "pairs" in m["landmarks"]
    for f in ("r0_map.ply", "r0_map.pcd", "r0_height.png", "r0_occupancy.pgm", "r0_occupancy.yaml"):
        assert (out / "maps" / f).stat().st_size > 100, f
    log = (out / "messages.csv").read_text().splitlines()
    assert log[0].startswith("seq,topic,sender") and len(log) == b["messages"] + 1


def test_bad_config_exits_2_with_the_key(tmp_path):
    p = _tiny_config(tmp_path)
    r = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "o"), "--set", "robots.0.colour=red"])
    assert r.exit_code == 2 and "robots.0.colour: unknown key" in r.output
    r = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "o"), "--set", "robots.0.stop=100000"])
    assert r.exit_code == 2 and "outside the sequence" in r.output


def test_sim_export_and_bench(tmp_path):
    p = _tiny_config(tmp_path)
    r = runner.invoke(app, ["sim", "export", str(p), "--out", str(tmp_path / "k"), "--frames", "0:3"])
    assert r.exit_code == 0, r.output
    assert len(list((tmp_path / "k" / "velodyne").glob("*.bin"))) == 3
    r = runner.invoke(app, ["sim", "bench", str(p), "--frames", "5"])
    assert r.exit_code == 0 and "scans/s" in r.output


def test_merge_grids_writes_the_merged_map_and_the_transform(tmp_path):
    from dslam.merge.grid import MapTransform
    from tests.helpers import moved_grid, room_grid

    g = room_grid(seed=2)
    b = moved_grid(g, MapTransform(4.0, 3.0, 1.0))
    code = {0: 127, 1: 255, 2: 0}
    for name, grid in (("a.txt", g), ("b.txt", b)):
        (tmp_path / name).write_text("\n".join(" ".join(str(code[int(v)]) for v in row)
                                               for row in grid.cells))
    out = tmp_path / "merged.png"
    r = runner.invoke(app, ["merge-grids", str(tmp_path / "a.txt"), str(tmp_path / "b.txt"),
                            "--method", "smm+hill", "--out", str(out)])
    assert r.exit_code == 0, r.output
    t = json.loads(out.with_suffix(".json").read_text())["transform"]
    assert abs(t["dx_cells"] - 4.0) < 2 and abs(t["dy_cells"] - 3.0) < 2 and abs(t["theta_rad"] - 1.0) < 0.02
    assert out.stat().st_size > 1000
    (tmp_path / "c.txt").write_text("0 0\n0\n")
    r = runner.invoke(app, ["merge-grids", str(tmp_path / "a.txt"), str(tmp_path / "c.txt")])
    assert r.exit_code == 2 and "different lengths" in r.output


def test_merge_grids_out_takes_a_folder_and_refuses_other_files(tmp_path):
    from tests.helpers import room_grid

    code = {0: 127, 1: 255, 2: 0}
    a = tmp_path / "a.txt"
    a.write_text("\n".join(" ".join(str(code[int(v)]) for v in row) for row in room_grid(seed=3).cells))
    for folder in (tmp_path / "existing", tmp_path / "new"):
        if folder.name == "existing":
            folder.mkdir()
        r = runner.invoke(app, ["merge-grids", str(a), str(a), "--method", "smm", "--out", str(folder)])
        assert r.exit_code == 0, r.output
        assert (folder / "merged.png").stat().st_size > 500 and (folder / "merged.json").exists()
    r = runner.invoke(app, ["merge-grids", str(a), str(a), "--out", str(tmp_path / "m.jpg")])
    assert r.exit_code == 2 and "a .png, or give a folder" in r.output and "Traceback" not in r.output


@pytest.mark.parametrize("argv, expected", [
    (["run", "/nonexistent/c.yaml"], "cannot read config /nonexistent/c.yaml"),
    (["eval", "/", "--gt", "r0=x"], "is not a results folder"),
])
def test_the_entry_point_turns_every_error_into_one_line_and_status_2(argv, expected, monkeypatch, capsys):
    import dslam.cli.main as cli

    monkeypatch.setattr("sys.argv", ["dslam", *argv])
    with pytest.raises(SystemExit) as e:
        cli.main()
    out = capsys.readouterr().out
    assert e.value.code == 2 and expected in out and len(out.strip().splitlines()) == 1, out

    def bug(**_):
        raise KeyError("oops")

    monkeypatch.setattr(cli, "app", bug)
    monkeypatch.delenv("DSLAM_DEBUG", raising=False)
    with pytest.raises(SystemExit) as e:
        cli.main()
    out = capsys.readouterr().out
    assert e.value.code == 2 and "unexpected KeyError" in out and "Traceback" not in out
