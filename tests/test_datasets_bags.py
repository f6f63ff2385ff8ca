"""The inputs users have (issue 17, point 3): ROS 1 / ROS 2 bags and MCAP files, and folders of .bin, .pcd
and .ply scans, each written here from simulated scans and read back through kiss-icp's loaders."""

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dslam.cli.main import app
from dslam.core.errors import DataError
from dslam.datasets.kiss_adapter import KissIcpDataset
from dslam.io.map_files import write_cloud
from tests.helpers import write_bag

KINDS = {"ros2": ("rosbag", ""), "ros1": ("rosbag", ".bag"), "mcap": ("mcap", "")}


@pytest.fixture(scope="module")
def scans(tiny_sim_static):
    return [tiny_sim_static.frame(i).points for i in range(30)], tiny_sim_static.times[:30]


@pytest.mark.parametrize("kind", list(KINDS))
def test_a_bag_is_read_frame_by_frame_in_any_order(kind, scans, tmp_path):
    loader, suffix = KINDS[kind]
    clouds, times = scans
    path = write_bag(tmp_path / f"b{suffix}", clouds[:5], times[:5], kind)
    ds = KissIcpDataset(loader, path)
    assert len(ds) == 5 and np.allclose(ds.times, times[:5])
    for i in (3, 1, 4, 0):  # two robots on one bag read it interleaved
        assert np.allclose(ds.frame(i).points, clouds[i], atol=1e-4)


@pytest.mark.parametrize("kind", list(KINDS))
def test_a_missing_topic_or_an_empty_bag_is_named(kind, scans, tmp_path):
    loader, suffix = KINDS[kind]
    clouds, times = scans
    path = write_bag(tmp_path / f"two{suffix}", clouds[:2], times[:2], kind, extra_topic="/ouster/points")
    with pytest.raises(DataError, match=r"no PointCloud2 topic '/lidar'; PointCloud2 topics: /ouster/points "
                                        r"\(2 messages\), /velodyne_points \(2 messages\)"):
        KissIcpDataset(loader, path, topic="/lidar")
    with pytest.raises(DataError, match="several PointCloud2 topics, choose one"):
        KissIcpDataset(loader, path)
    assert len(KissIcpDataset(loader, path, topic="/ouster/points")) == 2
    empty = write_bag(tmp_path / f"empty{suffix}", [], [], kind)
    with pytest.raises(DataError, match="holds no message"):
        KissIcpDataset(loader, empty)
    with pytest.raises(DataError, match="does not exist"):
        KissIcpDataset(loader, tmp_path / "nothing.bag")


@pytest.mark.parametrize("ext", ["bin", "pcd", "ply"])
def test_a_folder_of_scans_is_read(ext, scans, tmp_path):
    from dslam.datasets import kitti_format as kf

    clouds, _ = scans
    folder = tmp_path / ext
    folder.mkdir()
    for i, pts in enumerate(clouds[:3]):
        f = folder / f"{i:06d}.{ext}"
        kf.write_bin(f, pts) if ext == "bin" else write_cloud(f, pts)
    ds = KissIcpDataset("generic", folder)
    assert len(ds) == 3 and np.allclose(ds.frame(2).points, clouds[2], atol=1e-4)


def test_a_ros2_bag_runs_through_dslam(scans, tmp_path):
    clouds, times = scans
    bag = write_bag(tmp_path / "robot.bag2", clouds, times, "ros2")
    cfg = tmp_path / "bag.yaml"
    cfg.write_text(yaml.safe_dump({"name": "bag", "dataset": {"kind": "kiss_icp", "kiss_icp": {
        "loader": "rosbag", "path": str(bag), "options": {"topic": "/velodyne_points"}}},
        "robots": [{"name": "r0", "start": 0, "stop": 30}]}))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["robots"]["r0"]["frames"] == 30 and s["robots"]["r0"]["keyframes"] >= 2
    est = np.loadtxt(out / "trajectories" / "r0_est.tum")
    assert len(est) == 30 and np.linalg.norm(est[-1, 1:4] - est[0, 1:4]) > 5.0  # it drove
    r = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out), "--set",
                                 "dataset.kiss_icp.options.topic=/points"])
    assert r.exit_code == 2 and "no PointCloud2 topic '/points'" in r.output
