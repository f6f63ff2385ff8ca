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
