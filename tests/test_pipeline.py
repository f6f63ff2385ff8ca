import json

import yaml

from dslam.config.loader import load_config
from dslam.pipeline import Pipeline
from dslam.results import read_run
from tests.helpers import TINY_ROUTE, TINY_SENSOR, TINY_WORLD


def _config(tmp_path):
    sim = {"trajectory": "procedural", "route": TINY_ROUTE.model_dump(mode="json"),
           "sensor": TINY_SENSOR.model_dump(mode="json"), "world": TINY_WORLD.model_dump(mode="json"),
           "traffic_enabled": False}
    tree = {"name": "tiny1", "robots": [{"name": "solo", "start": 0, "stop": 25}],
            "dataset": {"kind": "sim", "sim": sim},
            "mapping": {"enabled": False}, "loops": {"enabled": False}, "eval": {"plot": False}}
    p = tmp_path / "tiny1.yaml"
    p.write_text(yaml.safe_dump(tree))
    return p


def test_the_run_is_evaluated_from_its_results_folder_and_an_old_run_is_not_read(tmp_path):
    out = tmp_path / "out"
    (out / "robots" / "ghost").mkdir(parents=True)  # an earlier run's robot
    (out / "robots" / "ghost" / "result.json").write_text("{}")
    summary = Pipeline(load_config(_config(tmp_path)), out).run()
    assert list(summary["robots"]) == ["solo"] and not (out / "robots" / "ghost").exists()
    run = read_run(out)
    solo = run.robots["solo"]
    assert list(run.robots) == ["solo"] and solo.loops is None and solo.map is None
    assert json.loads((out / "summary.json").read_text())["robots"]["solo"]["frames"] == 25
    steps = list(summary["timing"]["steps_s"])
    assert steps.index("write_results") < steps.index("evaluate")  # outputs first, then evaluation


def test_a_failing_evaluation_loses_nothing_already_written(tmp_path, monkeypatch):
    import pytest

    import dslam.pipeline as pipeline

    def broken(*_, **__):
        raise RuntimeError("evaluation broke")

    monkeypatch.setattr(pipeline, "evaluate", broken)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="evaluation broke"):
        Pipeline(load_config(_config(tmp_path)), out).run()
    for f in ("config.yaml", "robots/solo/result.json", "trajectories/solo_est.tum", "frames.json",
              "loops.csv", "truth/solo.npz"):
        assert (out / f).exists(), f
    assert read_run(out).robots["solo"].corrected.shape == (25, 4, 4)


def test_a_part_failing_at_the_end_is_reported_and_the_outputs_are_still_written(tmp_path, monkeypatch):
    """Issue 18: an absurd peer pose made the map's last refresh allocate 41 GiB in robot.finish(), before
    the summary and trajectories were written."""
    import dslam.eval.outputs as outputs
    from dslam.robot.robot import Robot

    def out_of_memory(self):
        raise MemoryError("Unable to allocate 41.0 GiB")

    def exports_fail(*_):
        raise OSError("No space left on device")

    monkeypatch.setattr(Robot, "finish", out_of_memory)
    monkeypatch.setattr(outputs, "write_map_exports", exports_fail)
    tree = yaml.safe_load(_config(tmp_path).read_text())
    tree["mapping"] = {"enabled": True}
    cfg = tmp_path / "with_map.yaml"
    cfg.write_text(yaml.safe_dump(tree))
    out = tmp_path / "out"
    summary = Pipeline(load_config(cfg), out).run()
    assert summary["robots"]["solo"]["failures"] == ["finish: MemoryError: Unable to allocate 41.0 GiB"]
    assert summary["failures"] == ["map exports: OSError: No space left on device"]
    assert (out / "trajectories" / "solo_est.tum").exists() and (out / "summary.json").exists()


def test_the_team_s_steps_may_use_every_core_and_the_caller_s_setting_is_restored(tmp_path, monkeypatch):
    import os

    from dslam.core.parallel import current_threads
    from dslam.team import Team

    seen = []
    original = Team.run
    monkeypatch.setattr(Team, "run", lambda self, *a: seen.append(current_threads()) or original(self, *a))
    Pipeline(load_config(_config(tmp_path)), tmp_path / "out").run()
    assert seen == [len(os.sched_getaffinity(0))] and current_threads() == 1


def test_the_settings_of_a_part_switched_off_change_nothing_of_the_run(tmp_path):
    """What experiments/common.UNREAD_WHEN_OFF lets the cache rely on: with loops and mapping off, their
    other settings are never read, on a team of two that exchange submaps. Two runs of one config agree to
    about 1e-15 m, not bit for bit."""
    import numpy as np

    from tests.test_cli import _tiny_config

    off = ["loops.enabled=false", "mapping.enabled=false", "eval.plot=false"]
    other = ["loops.pcm.drift_per_m=0.03", "loops.intra.min_travel_m=5", "loops.ring.n_angles=60",
             "loops.tilt_from_ground=false", "loops.verify=both", "mapping.points.voxel_m=1.0",
             "mapping.motion_filter.window_frames=4", "mapping.motion_filter.occupied_min_gap_frames=2",
             "mapping.motion_filter.far_m=null",
             "mapping.cross_robot=false", "mapping.points.peer_columns=false"]
    assert load_config(_tiny_config(tmp_path), off + other).loops.pcm.drift_per_m == 0.03  # they take

    def rounded(v):  # the summary without its timings, its numbers to 1e-9
        if isinstance(v, dict):
            return {k: rounded(x) for k, x in v.items() if not k.endswith(("_ms", "_s")) and k != "timing"}
        if isinstance(v, list):
            return [rounded(x) for x in v]
        return round(v, 9) if isinstance(v, float) else v

    runs = []
    for k, overrides in enumerate((off, off + other)):
        summary = Pipeline(load_config(_tiny_config(tmp_path), overrides), tmp_path / f"out{k}").run()
        runs.append((rounded(summary), read_run(tmp_path / f"out{k}").robots))
    (a, ra), (b, rb) = runs
    assert sorted(ra) == ["r0", "r1"] and a["bandwidth"] == b["bandwidth"] and a == b
    for robot in ra:
        for name in ("odometry", "corrected"):
            assert np.allclose(getattr(ra[robot], name), getattr(rb[robot], name), rtol=0, atol=1e-9), name
