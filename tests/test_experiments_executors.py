"""Issue 19: an experiment's conditions as Ray tasks, on a local Ray of two workers, with the same cache
and the same summaries as the process pool."""

import json
import sys
from pathlib import Path

import pytest
import yaml

from tests.test_cli import _tiny_config

ray = pytest.importorskip("ray")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))

from common import Condition, cached, run_conditions  # noqa: E402
from executors import PoolExecutor, RayExecutor  # noqa: E402


def _square(x):
    return x * x


def test_both_executors_give_the_results_in_the_jobs_order():
    try:
        # a lambda travels by value (a worker cannot import the tests)
        assert list(RayExecutor("auto", 2).map(lambda x: x * x, [3, 1, 2])) == [9, 1, 4]
    finally:
        ray.shutdown()
    assert list(PoolExecutor(2).map(_square, [3, 1, 2])) == [9, 1, 4]


def test_a_tiny_experiment_runs_on_a_local_ray_and_its_runs_are_the_cache(tmp_path):
    cfg = _tiny_config(tmp_path)
    tree = yaml.safe_load(cfg.read_text())
    tree["robots"] = [{"name": "r0", "start": 0, "stop": 40}, {"name": "r1", "start": 30, "stop": 70}]
    tree["mapping"] = {"enabled": False}
    cfg.write_text(yaml.safe_dump(tree))
    conds = [Condition("a", cfg, ["loops.enabled=false"]), Condition("b", cfg, ["backend.kind=global"])]
    root = tmp_path / "runs"
    try:
        on_ray = run_conditions(conds, root, RayExecutor("auto", 2))
    finally:
        ray.shutdown()
    assert set(on_ray) == {"a", "b"}
    for c in conds:  # each run wrote its folder where the pool's would be, and is the cache now
        assert (root / c.name / "summary.json").exists() and cached(c, root) is not None
        assert json.loads((root / c.name / "summary.json").read_text()) == on_ray[c.name]
    assert on_ray["a"]["robots"]["r0"]["keyframes"] > 3
    # the same conditions again, on the pool: read back, not run
    assert run_conditions(conds, root, PoolExecutor(1)) == on_ray
