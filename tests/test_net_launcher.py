"""Robots as separate processes over Zenoh on loopback (each test starts real processes)."""

import json
import os

import numpy as np
import pytest
import yaml

pytest.importorskip("zenoh")

from dslam.net.launcher import run_team  # noqa: E402
from tests.helpers import TINY_ROUTE, TINY_SENSOR, TINY_WORLD  # noqa: E402


def _config(tmp_path, robots, port, linger_s=3.0, speed=2.0, **comm):
    tree = {
        "name": "tiny_net",
        "dataset": {"kind": "sim", "sim": {"trajectory": "procedural",
                                           "route": TINY_ROUTE.model_dump(mode="json"),
                                           "sensor": TINY_SENSOR.model_dump(mode="json"),
                                           "world": TINY_WORLD.model_dump(mode="json"),
                                           "traffic_enabled": False}},
        "robots": robots,
        "mapping": {"enabled": False},
        "eval": {"plot": False},
        "comm": {"net": {"pace": "realtime", "speed": speed, "linger_s": linger_s, "base_port": port,
                         "timeout_s": 300},
                 "zenoh": {"team": "tiny", "reliable": {"nack_interval_s": 0.2, "heartbeat_interval_s": 0.2}},
                 **comm},
    }
    p = tmp_path / "tiny_net.yaml"
    p.write_text(yaml.safe_dump(tree))
    return p


@pytest.fixture(autouse=True)
def team_key(monkeypatch):
    monkeypatch.setenv("DSLAM_TEAM_KEY", "a-team-key-for-the-tests")


def test_two_robot_processes_exchange_submaps_and_find_loops(tmp_path):
    robots = [{"name": "r0", "start": 0, "stop": 60}, {"name": "r1", "start": 60, "stop": 120}]
    cfg = _config(tmp_path, robots, 28100)
    s = run_team(cfg, tmp_path / "out")
    assert s["exit_codes"] == {"r0": 0, "r1": 0}, (tmp_path / "out" / "r1.log").read_text()[-2000:]
    r0, r1 = s["robots"]["r0"], s["robots"]["r1"]
    assert r1["submaps_received"]["r0"] == r0["keyframes"] and r0["submaps_received"]["r1"] == r1["keyframes"]
    assert r1["loops_in_backend"] >= 1 and r1["in_shared_frame"] and "ate_joint_rmse_m" in r1
    # every delivery's latency was measured (its size is a benchmark's, experiments/bench_latency.py: a
    # loaded CI machine once took 1.4 s, so no bound on it here)
    lat_net, bus = r1["net"]["latency_ms"], r1["net"]["bus"]
    assert bus.get("BadSignature", 0) == 0 and lat_net["messages"] == bus["delivered"] >= r0["keyframes"]
    assert lat_net["median"] <= lat_net["p95"]
    # loops and the map ran in the worker thread beside the odometry, every scan's latency kept by part
    lat = r1["net"]["scan_latency_ms"]
    assert r1["net"]["back_half"] == "thread" and lat["scans"] == 60
    assert lat["total"]["median"] >= lat["odometry"]["median"] > 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["robots"]["r0"]["frames"] == 60


def test_three_processes_with_loss_recover_every_submap(tmp_path):
    robots = [{"name": "a", "start": 0, "stop": 40}, {"name": "b", "start": 40, "stop": 80},
              {"name": "c", "start": 80, "stop": 120, "reverse": True}]
    cfg = _config(tmp_path, robots, 28200)
    s = run_team(cfg, tmp_path / "out", ["comm.zenoh.link.drop_probability=0.3"])
    assert all(c == 0 for c in s["exit_codes"].values())
    rs = s["robots"]
    for me in "abc":
        for peer in "abc":
            if peer != me:
                assert rs[me]["submaps_received"][peer] == rs[peer]["keyframes"], (me, peer)
    assert sum(r["net"]["bus"].get("resent", 0) for r in rs.values()) > 0
    assert sum(r["net"]["bus"].get("dropped_by_link", 0) for r in rs.values()) > 0
    assert np.isfinite(rs["a"]["ate_rmse_m"])


def test_a_zenoh_run_agrees_with_the_in_process_run(tmp_path):
    from dslam.config import load_config
    from dslam.pipeline import Pipeline

    # real time (not twice as fast): on a loaded machine the robots must keep up with the clock for their
    # messages to arrive at the frames they arrive at in process
    robots = [{"name": "r0", "start": 0, "stop": 60}, {"name": "r1", "start": 60, "stop": 120}]
    cfg_path = _config(tmp_path, robots, 28300, speed=1.0)
    net = run_team(cfg_path, tmp_path / "net")
    local = Pipeline(load_config(cfg_path), tmp_path / "local").run()
    assert {"robots", "joint", "loops", "bandwidth", "timing"} <= set(net) & set(local)  # one evaluation
    for name in ("r0", "r1"):
        a, b = net["robots"][name], local["robots"][name]
        assert set(a) - {"net"} == set(b) and set(a["timing"]) == set(b["timing"])  # the same keys
        assert a["loops_accepted"] == b["loops_accepted"] and a["loops_in_backend"] >= 1, name
        assert abs(a["ate_rmse_m"] - b["ate_rmse_m"]) <= 0.1 * b["ate_rmse_m"] + 1e-3, (
            a["ate_rmse_m"], b["ate_rmse_m"])


def test_a_killed_robot_resumes_from_its_checkpoint_and_rejoins(tmp_path):
    import os
    import subprocess
    import time

    from dslam.config import load_config
    from dslam.net.launcher import collect, robot_command

    # r0 lingers long enough to be there when r1 comes back (a peer that has gone cannot resend)
    robots = [{"name": "r0", "start": 0, "stop": 60}, {"name": "r1", "start": 60, "stop": 120}]
    cfg = _config(tmp_path, robots, 28400, linger_s=12.0)
    out = tmp_path / "out"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    logs = {n: open(tmp_path / f"{n}.log", "w") for n in ("r0", "r1", "r1b")}
    start = lambda name, k, extra=(): subprocess.Popen(  # noqa: E731
        robot_command(cfg, name, out / name, [], k, 28400) + list(extra),
        stdout=logs[name if not extra else "r1b"], stderr=subprocess.STDOUT, env=env)
    r0, r1 = start("r0", 0), start("r1", 1)
    state = out / "r1" / "checkpoint" / "state.json"
    end = time.monotonic() + 60
    while time.monotonic() < end and not (
        state.exists() and json.loads(state.read_text())["next_frame"] > 25
    ):
        time.sleep(0.1)
    r1.kill()  # SIGKILL: no clean-up, no summary
    r1.wait()
    assert not (out / "r1" / "summary.json").exists()
    time.sleep(1.0)  # r0 carries on alone meanwhile
    r1b = start("r1", 1, ["--resume"])
    assert r1b.wait(timeout=120) == 0 and r0.wait(timeout=120) == 0, (
        (tmp_path / "r1b.log").read_text()[-3000:])
    for f in logs.values():
        f.close()
    s = collect(out, load_config(cfg), {"r0": 0, "r1": 0}, 0.0)
    a, b = s["robots"]["r0"], s["robots"]["r1"]
    assert b["frames"] == 60 and b["submaps_received"]["r0"] == a["keyframes"]  # nothing of r0's is missing
    assert a["submaps_received"]["r1"] >= b["keyframes"] - 1
    assert b["loops_in_backend"] >= 1 and b["in_shared_frame"] and b["ate_rmse_m"] < 0.5
    assert "resumed at frame" in (tmp_path / "r1b.log").read_text() or b["keyframes"] > 3


def test_a_missing_team_key_or_robot_is_a_clear_error(tmp_path, monkeypatch):
    from dslam.comm.envelope import team_key
    from dslam.config import load_config
    from dslam.core.errors import ConfigError
    from dslam.net.robot_process import run_robot

    monkeypatch.delenv("DSLAM_TEAM_KEY")
    with pytest.raises(ConfigError, match="no team key"):
        team_key(None, "DSLAM_TEAM_KEY")
    with pytest.raises(ConfigError, match="too weak"):
        team_key("short", None)
    with pytest.raises(ConfigError, match="too weak"):
        team_key(" " * 16, None)  # sixteen characters, no entropy (issue 18)
    cfg = load_config(_config(tmp_path, [{"name": "r0", "start": 0, "stop": 10}], 28500))
    with pytest.raises(ConfigError, match="not in the config"):
        run_robot(cfg, "r9", tmp_path / "x")


def test_a_team_with_no_result_still_writes_its_summary(tmp_path):
    from dslam.config import load_config
    from dslam.net.launcher import collect

    cfg = load_config(_config(tmp_path, [{"name": "r0", "start": 0, "stop": 10},
                                         {"name": "r1", "start": 10, "stop": 20}], 28600))
    (tmp_path / "out").mkdir()
    s = collect(tmp_path / "out", cfg, {"r0": 1, "r1": "killed (timeout)"}, 1.0)
    assert list(s["robots"]) == ["r0", "r1"] and s["robots"]["r1"]["error"].startswith("no result")
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["exit_codes"]["r0"] == 1
    assert "r1" in (tmp_path / "out" / "summary.md").read_text()


def test_a_team_on_one_machine_makes_a_key_when_none_is_set(caplog):
    from dslam.config.schema import AuthConfig
    from dslam.net.launcher import team_environment

    overrides: list[str] = []
    env = team_environment(AuthConfig(), {"PATH": "/bin"}, overrides)
    assert len(env["DSLAM_TEAM_KEY"]) == 32
    assert "made one for this team" in caplog.text and overrides == []
    other = team_environment(AuthConfig(), {"PATH": "/bin"}, [])
    assert other["DSLAM_TEAM_KEY"] != env["DSLAM_TEAM_KEY"]  # made afresh, never a fixed default
    # a key the user set, in the config or the environment, is used as it is
    assert team_environment(AuthConfig(key="k" * 16), {"PATH": "/bin"}, []) == {"PATH": "/bin"}
    assert team_environment(AuthConfig(), {"DSLAM_TEAM_KEY": "x" * 16}, []) == {"DSLAM_TEAM_KEY": "x" * 16}
    named: list[str] = []
    env = team_environment(AuthConfig(key_env=""), {}, named)
    assert named == ["comm.auth.key_env=DSLAM_TEAM_KEY"] and len(env["DSLAM_TEAM_KEY"]) == 32


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="CPU affinity: Linux")
def test_a_pinned_robot_process_runs_on_its_own_core():
    import subprocess
    import sys

    from dslam.net.launcher import _pinned

    cpus = sorted(os.sched_getaffinity(0))
    out = subprocess.run([sys.executable, "-c", "import os; print(sorted(os.sched_getaffinity(0)))"],
                         preexec_fn=_pinned(1), capture_output=True, text=True, check=True).stdout
    assert json.loads(out) == [cpus[1 % len(cpus)]]
