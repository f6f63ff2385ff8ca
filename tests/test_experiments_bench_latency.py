"""The latency benchmark runs its conditions on a tiny networked team (real processes, loopback)."""

import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("zenoh")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))

import bench_latency  # noqa: E402

from tests.helpers import TINY_ROUTE, TINY_SENSOR, TINY_WORLD  # noqa: E402


def test_bench_latency_on_a_tiny_team(tmp_path, monkeypatch):
    monkeypatch.setenv("DSLAM_TEAM_KEY", "a-team-key-for-the-tests")
    tree = {"name": "tiny_latency",
            "dataset": {"kind": "sim", "sim": {"trajectory": "procedural",
                                               "route": TINY_ROUTE.model_dump(mode="json"),
                                               "sensor": TINY_SENSOR.model_dump(mode="json"),
                                               "world": TINY_WORLD.model_dump(mode="json"),
                                               "traffic_enabled": False}},
            "robots": [{"name": "r0", "start": 0, "stop": 30}, {"name": "r1", "start": 30, "stop": 60}],
            "eval": {"plot": False},
            "comm": {"net": {"linger_s": 0.5, "base_port": 28600, "timeout_s": 300}}}
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(tree))
    runs = bench_latency.measure(config, speed=4.0, reps=1)
    assert list(runs) == list(bench_latency.CONDITIONS)
    for label, (run,) in runs.items():
        assert set(run) == {"r0", "r1"}
        assert all(r["latency"]["scans"] == 30 for r in run.values()), label
        assert {r["mode"] for r in run.values()} == {"thread" if "thread" in label else "inline"}, label
        assert all(set(bench_latency.PARTS) <= set(r["latency"]) for r in run.values()), label
    assert runs["KISS-ICP alone"][0]["r0"]["loops"] == 0  # loops off: KISS-ICP and keyframes only
    text = bench_latency.table(runs, "test", 4.0, 1)
    assert "| robot, back half in a thread | r1 |" in text and "KISS-ICP alone" in text
