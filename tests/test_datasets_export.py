import numpy as np
import open3d as o3d
import pytest

from dslam.core.geometry import inv
from dslam.datasets import kitti_format as kf
from dslam.datasets.export import Layout, export_kitti
from dslam.datasets.kitti import KittiDataset


def test_export_reads_back_through_the_kitti_loader(tiny_sim, tmp_path):
    out = export_kitti(tiny_sim, tmp_path / "seq", 10, 14)
    back = KittiDataset(out)
    assert len(back) == 4
    for k in range(4):
        a, b = tiny_sim.frame(10 + k), back.frame(k)
        assert np.allclose(a.points, b.points, atol=1e-4)
        assert np.array_equal(a.labels, b.labels)
    rel = inv(tiny_sim.gt_poses[10])[None] @ tiny_sim.gt_poses[10:14]
    assert np.allclose(back.gt_poses, rel, atol=1e-6)
    assert np.isclose(back.times[0], 0.0)
    mesh = o3d.io.read_triangle_mesh(str(out / "world.ply"))
    assert len(mesh.triangles) == len(tiny_sim.world.triangles)


@pytest.fixture(scope="module")
def kitti_error_sim():
    from dslam.sim.realism import KITTI_VERTICAL_ERROR_DEG
    from dslam.sim.sensor_model import Calibration, SensorEffects
    from tests.helpers import TINY_SENSOR, tiny_sim

    effects = SensorEffects(calibration=Calibration(vertical_error_deg=KITTI_VERTICAL_ERROR_DEG))
    return tiny_sim(traffic=False, sensor=TINY_SENSOR.model_copy(update={"effects": effects}))


def test_official_layout_holds_raw_scans_that_the_kitti_loader_corrects(kitti_error_sim, tmp_path):
    ds = kitti_error_sim
    assert ds.correct_scan
    out = export_kitti(ds, tmp_path / "kitti", 5, 7, layout=Layout.OFFICIAL, sequence="8")
    seq = out / "sequences" / "08"
    assert (out / "poses" / "08.txt").exists() and (seq / "world.ply").exists()
    assert not (out / "velodyne").exists() and not (seq / "poses.txt").exists()
    back = KittiDataset(out, "08")
    assert len(back) == 2 and back.correct_scan
    for k in range(2):
        a, raw = ds.frame(5 + k), kf.read_bin(seq / "velodyne" / f"{k:06d}.bin")
        assert np.allclose(back.frame(k).points, a.points, atol=1e-5)
        assert np.allclose(raw, ds.recorded(5 + k).points, atol=1e-5)
        assert raw.shape == a.points.shape and (raw[:, 2] < a.points[:, 2]).mean() > 0.9  # raw lies lower
        assert np.array_equal(back.frame(k).labels, a.labels)
    rel = inv(ds.gt_poses[5])[None] @ ds.gt_poses[5:7]
    assert np.allclose(back.gt_poses, rel, atol=1e-6)


def test_folder_layout_holds_corrected_scans(kitti_error_sim, tmp_path):
    out = export_kitti(kitti_error_sim, tmp_path / "seq", 5, 6, layout="folder")
    back = KittiDataset(out)
    assert not back.correct_scan
    assert np.allclose(back.frame(0).points, kitti_error_sim.frame(5).points, atol=1e-5)


def test_recorded_is_the_frame_without_a_correction(tiny_sim):
    assert not tiny_sim.correct_scan
    a, b = tiny_sim.recorded(3), tiny_sim.frame(3)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.labels, b.labels)


def test_bad_layout_or_sequence_is_a_clear_error(tiny_sim, tmp_path):
    with pytest.raises(ValueError, match="layout must be one of folder, official"):
        export_kitti(tiny_sim, tmp_path, 0, 1, layout="raw")
    with pytest.raises(ValueError, match="KITTI sequence is a number"):
        export_kitti(tiny_sim, tmp_path, 0, 1, layout="official", sequence="eight")
    # raw official scans must carry KITTI's error, or the loader's correction would tilt them
    with pytest.raises(ValueError, match="vertical-angle error"):
        export_kitti(tiny_sim, tmp_path / "o", 0, 1, layout="official", sequence="08")
    assert not (tmp_path / "o").exists()


def test_a_robot_view_records_as_its_base(kitti_error_sim):
    from dslam.datasets.split import RobotRange, split

    view = split(kitti_error_sim, [RobotRange(name="a", start=1, stop=3)])[0]
    assert np.array_equal(view.recorded(0).points, kitti_error_sim.recorded(1).points)
    assert np.array_equal(view.frame(0).points, kitti_error_sim.frame(1).points)
