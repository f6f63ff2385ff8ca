"""A small team end to end: three robots on the tiny route, each sharing a stretch of street with the next
only, so r2 joins r0's frame through r1; and the scaling table read from the run's summary."""

import json
import sys
from pathlib import Path

import yaml
from typer.testing import CliRunner

from dslam.cli.main import app
from tests.test_cli import _tiny_config

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))

import scaling  # noqa: E402

# r0 and r2 30 frames apart: r2's first grid overlapped r0's last ones when they touched (70), and since a
# pair is verified once and both robots hold its loop (loops.verify: newer), r2 then held r0's loops too
CHAIN = [{"name": "r0", "start": 0, "stop": 55}, {"name": "r1", "start": 35, "stop": 105},
         {"name": "r2", "start": 85, "stop": 140}]


def test_a_chain_of_three_robots_shares_one_frame_and_the_scaling_table_reads_it(tmp_path):
    cfg = _tiny_config(tmp_path)
    tree = yaml.safe_load(cfg.read_text())
    tree["robots"] = CHAIN
    tree["mapping"] = {"enabled": False}
    cfg.write_text(yaml.safe_dump(tree))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["joint"]["robots_in_shared_frame"] == ["r0", "r1", "r2"]
    # r2 never met r0: it is in r0's frame through r1
    assert not any(peer == "r0" for peer, _, _ in s["robots"]["r2"]["loops_accepted"])
    assert s["robots"]["r2"]["ate_joint_rmse_m"] < 1.0
    text = scaling.table({"n3": s}, [3], scaling.descriptor_bytes(), "cmd")
    row = next(line for line in text.splitlines() if line.startswith("| 3 |"))
    assert "| 3 of 3 |" in row
    rows = scaling.per_robot(s, 100)
    assert rows["r1"]["db_entries"] == s["robots"]["r1"]["keyframes"] + sum(
        s["robots"]["r1"]["submaps_received"].values())
    # compute per scan is in CPU seconds, which the run kept beside the wall seconds
    t = s["robots"]["r1"]["timing"]
    frames = s["robots"]["r1"]["frames"]
    assert t["compute_cpu_s"] > 0 and rows["r1"]["compute_ms_per_scan"] == 1000 * t["compute_cpu_s"] / frames
