from pathlib import Path

import pytest
import yaml

from dslam.config import load_config, write_config
from dslam.core.errors import ConfigError
from tests.helpers import ROOT

MINIMAL = {"name": "t", "dataset": {"kind": "sim", "sim": {"trajectory": "procedural"}},
           "robots": [{"name": "r0", "start": 0, "stop": 10}]}


def _write(tmp_path, tree) -> Path:
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(tree))
    return p


def test_every_shipped_config_validates():
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        cfg = load_config(path)
        assert cfg.robots, path


def test_unknown_key_is_named(tmp_path):
    tree = dict(MINIMAL, odometry={"mapping": {"voxel_sise": 1.0}})
    with pytest.raises(ConfigError, match=r"odometry\.mapping\.voxel_sise: unknown key"):
        load_config(_write(tmp_path, tree))


def test_a_bad_ground_for_the_map_is_named(tmp_path):
    for ground, key in (({"method": "lowest"}, "method"), ({"flat_m": -0.1}, "flat_m")):
        with pytest.raises(ConfigError, match=rf"mapping\.ground\.{key}"):
            load_config(_write(tmp_path, dict(MINIMAL, mapping={"ground": ground})))


def test_wrong_type_is_named(tmp_path):
    tree = dict(MINIMAL, robots=[{"name": "r0", "start": "zero", "stop": 10}])
    with pytest.raises(ConfigError, match=r"robots\.0\.start"):
        load_config(_write(tmp_path, tree))
    with pytest.raises(ConfigError, match="stop \\(3\\) must be greater than start \\(5\\)"):
        load_config(_write(tmp_path, dict(MINIMAL, robots=[{"name": "r0", "start": 5, "stop": 3}])))


def test_malformed_yaml_and_missing_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("robots: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(p)
    p.write_text("- a list\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_config(p)
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "none.yaml")


def test_overrides_and_path_resolution(tmp_path, monkeypatch):
    tree = dict(MINIMAL, dataset={"kind": "sim", "sim": {"trajectory": "gt/08.txt"}})
    cfg = load_config(_write(tmp_path, tree), ["robots.0.stop=42", "dataset.sim.world.seed=5",
                                               "odometry.data.deskew=true"])
    assert cfg.robots[0].stop == 42 and cfg.dataset.sim.world.seed == 5 and cfg.odometry.data.deskew
    assert cfg.dataset.sim.trajectory == str((tmp_path / "gt" / "08.txt").resolve())
    monkeypatch.chdir(tmp_path)
    cfg = load_config(_write(tmp_path, MINIMAL), ["dataset.sim.trajectory=other.txt"])
    assert cfg.dataset.sim.trajectory == str(tmp_path.resolve() / "other.txt")
    # a robot's own dataset: its paths resolve like the top-level ones, from the file and from an override
    tree = dict(MINIMAL, robots=[{"name": "r0", "start": 0, "stop": 10,
                                  "dataset": {"kind": "sim", "sim": {"trajectory": "gt/00.txt"}}}])
    cfg = load_config(_write(tmp_path, tree), ["robots.0.dataset.sim.times=t.txt"])
    assert cfg.robots[0].dataset.sim.trajectory == str((tmp_path / "gt" / "00.txt").resolve())
    assert cfg.robots[0].dataset.sim.times == str(tmp_path.resolve() / "t.txt")
    with pytest.raises(ConfigError, match="no list item '3'"):
        load_config(_write(tmp_path, MINIMAL), ["robots.3.stop=1"])
    with pytest.raises(ConfigError, match="expected dotted.key=value"):
        load_config(_write(tmp_path, MINIMAL), ["robots.0.stop"])


def test_missing_source_section(tmp_path):
    with pytest.raises(ConfigError, match="dataset.kitti section is missing"):
        load_config(_write(tmp_path, dict(MINIMAL, dataset={"kind": "kitti"})))


def test_resolved_config_round_trips(tmp_path):
    cfg = load_config(_write(tmp_path, MINIMAL))
    write_config(cfg, tmp_path / "resolved.yaml")
    again = load_config(tmp_path / "resolved.yaml")
    assert again.model_dump() == cfg.model_dump()
    assert again.odometry.mapping.max_points_per_voxel == 20  # defaults were written out


def test_the_team_key_never_appears_in_a_written_or_printed_config(tmp_path):
    """Issue 18: ``comm.auth.key`` was written in plain text into every results folder."""
    from typer.testing import CliRunner

    from dslam.cli.main import app
    from dslam.comm.envelope import team_key
    from dslam.config.loader import load_config, write_config

    secret = "9f1c2b7e5a3d4c6b8e0f1a2b3c4d5e6f"
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(f"robots: [{{name: r0, start: 0, stop: 5}}]\ncomm: {{auth: {{key: '{secret}'}}}}\n")
    cfg = load_config(cfg_file)
    assert team_key(cfg.comm.auth.key, None) == secret.encode()  # the robot still has it
    write_config(cfg, tmp_path / "resolved.yaml")
    assert secret not in (tmp_path / "resolved.yaml").read_text() and secret not in repr(cfg)
    r = CliRunner().invoke(app, ["config", str(cfg_file)])
    assert r.exit_code == 0 and secret not in r.output and "**********" in r.output
