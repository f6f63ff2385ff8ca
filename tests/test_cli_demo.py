import pytest

from dslam.cli.demo import KITTI08, PROCEDURAL, demo_config
from dslam.config import load_config
from dslam.core.errors import ConfigError
from dslam.datasets import kitti_format as kf
from tests.helpers import KITTI_GT, straight_trajectory, write_sequence


def test_default_is_kitti08_when_shared_exists_else_procedural():
    config, overrides = demo_config(None)
    assert overrides == []
    assert config == (KITTI08 if (KITTI_GT / "08.txt").exists() else PROCEDURAL)


def test_a_poses_file_is_simulated_and_split_in_two(tmp_path):
    poses = tmp_path / "07.txt"
    kf.write_poses(poses, straight_trajectory(200, 0.8))
    (tmp_path / "07_calib.txt").write_text("Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n")
    config, overrides = demo_config(poses)
    cfg = load_config(config, overrides)
    assert cfg.dataset.sim.trajectory == str(poses.resolve())
    assert cfg.dataset.sim.calib == str((tmp_path / "07_calib.txt").resolve())
    assert cfg.dataset.sim.times is None
    assert [(r.start, r.stop) for r in cfg.robots] == [(0, 90), (100, 200)]


def test_a_kitti_folder_runs_on_real_scans(tmp_path):
    write_sequence(tmp_path / "seq", n=60)
    config, overrides = demo_config(tmp_path / "seq")
    cfg = load_config(config, overrides)
    assert cfg.dataset.kind.value == "kitti" and cfg.dataset.kitti.root == str((tmp_path / "seq").resolve())
    assert cfg.robots[1].stop == 60 and cfg.odometry.data.deskew


def test_missing_or_tiny_data_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="no such file or folder"):
        demo_config(tmp_path / "nothing")
    poses = tmp_path / "p.txt"
    kf.write_poses(poses, straight_trajectory(10))
    with pytest.raises(ConfigError, match="only 10 frames"):
        demo_config(poses)


def test_dslam_demo_runs_end_to_end_on_a_folder_it_is_given(tmp_path):
    """The command itself (make demo calls it), on a tiny KITTI folder: a results folder with its summary."""
    from typer.testing import CliRunner

    from dslam.cli.main import app

    write_sequence(tmp_path / "seq", n=60, points=400)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["demo", "--data", str(tmp_path / "seq"), "--out", str(out),
                                 "--set", "eval.plot=false", "--set", "mapping.enabled=false"])
    assert r.exit_code == 0, r.output
    assert (out / "summary.json").exists() and (out / "config.yaml").exists()
