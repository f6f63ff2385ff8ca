"""Building datasets from config: ``dataset.gt`` gives any loader ground truth from a file (issue 17)."""

import numpy as np
import pytest
from pydantic import ValidationError

from dslam.core.errors import DataError
from dslam.datasets.registry import build_dataset
from dslam.datasets.sources import DatasetConfig
from tests.helpers import straight_trajectory, write_sequence


def _folder(tmp_path, n=5):
    seq = write_sequence(tmp_path / "seq", n=n)
    (seq / "poses.txt").unlink()  # a recording without ground truth
    return seq


def test_a_ground_truth_file_gives_a_folder_without_poses_its_truth(tmp_path):
    seq = _folder(tmp_path)
    truth = straight_trajectory(5, 2.0)
    tum = tmp_path / "gt.tum"  # TUM, associated by timestamp (the folder's times are 0, 0.1, ...)
    np.savetxt(tum, np.c_[np.arange(5) * 0.1, truth[:, :3, 3], np.tile([0, 0, 0, 1.0], (5, 1))])
    ds = build_dataset(DatasetConfig(kind="kitti", kitti={"root": str(seq)}, gt=str(tum)))
    assert np.allclose(ds.gt_poses, truth)


def test_a_ground_truth_file_that_does_not_fit_the_frames_is_named(tmp_path):
    seq = _folder(tmp_path)
    kitti = tmp_path / "gt.txt"
    np.savetxt(kitti, straight_trajectory(4)[:, :3, :4].reshape(-1, 12))
    with pytest.raises(DataError, match=r"gt.txt has 4 poses for the 5 frames"):
        build_dataset(DatasetConfig(kind="kitti", kitti={"root": str(seq)}, gt=str(kitti)))
    tum = tmp_path / "late.tum"  # timestamps of another clock
    np.savetxt(tum, np.c_[100 + np.arange(5) * 0.1, np.zeros((5, 3)), np.tile([0, 0, 0, 1.0], (5, 1))])
    with pytest.raises(DataError, match=r"no pose within 10 ms of 5 of the 5 frames"):
        build_dataset(DatasetConfig(kind="kitti", kitti={"root": str(seq)}, gt=str(tum)))


def test_the_simulator_takes_no_ground_truth_file():
    with pytest.raises(ValidationError, match="dataset.gt"):
        DatasetConfig(kind="sim", gt="poses.txt")
