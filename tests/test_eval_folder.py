"""``dslam eval RESULTS --gt r0=FILE``: ground truth that comes after the run (issue 17, point 2)."""

import functools
import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from dslam.cli.main import app
from dslam.datasets import kitti_format as kf
from tests.conftest import NO_TRUTH_ROBOTS
from tests.helpers import tiny_sim

runner = CliRunner()


@pytest.fixture()
def folder(no_truth_run, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(no_truth_run[0], out)
    return out


@functools.cache
def _route() -> np.ndarray:
    return tiny_sim().gt_poses


def _truth(name: str) -> np.ndarray:
    r = next(r for r in NO_TRUTH_ROBOTS if r["name"] == name)
    return _route()[r["start"]:r["stop"]]  # one world for both robots: the route's


def _write_tum(path, times, poses):
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(poses[:, :3, :3]).as_quat()
    np.savetxt(path, np.c_[times, poses[:, :3, 3], q], fmt="%.9f")


def test_ground_truth_files_after_the_run_give_the_metrics(folder, tmp_path):
    r0 = tmp_path / "r0.txt"  # KITTI rows with rotations to 6 decimals: not exactly orthonormal
    np.savetxt(r0, _truth("r0")[:, :3, :4].reshape(-1, 12), fmt="%.6f")
    times = np.loadtxt(folder / "trajectories" / "r1_est.tum")[:, 0]
    _write_tum(tmp_path / "r1.tum", times, _truth("r1"))
    r = runner.invoke(app, ["eval", str(folder), "--gt", f"r0={r0}", "--gt", f"r1={tmp_path / 'r1.tum'}"])
    assert r.exit_code == 0, r.output
    s = json.loads((folder / "summary.json").read_text())
    for name in ("r0", "r1"):
        assert s["robots"][name]["ate_rmse_m"] < 1.0 and s["robots"][name]["ate_joint_rmse_m"] < 1.5
        assert (folder / "trajectories" / f"{name}_shared_gt.tum").exists()
    assert s["loops"]["accepted"] == s["loops"]["true_positive"] + s["loops"]["false_positive"] > 0
    assert s["dataset"]["kind"] == "kitti"  # the run's own sections stay
    assert "ATE RMSE" in r.output


@pytest.mark.parametrize("case, expected", [
    ("short", "has 69 poses for the 70 frames of robot r0"),
    ("nan", "line 3: expected 12 finite numbers"),
    ("text", "line 2: could not convert"),
    ("no_equals", "expected ROBOT=FILE"),
    ("unknown_robot", "--gt names r7, not in the results"),
])
def test_bad_ground_truth_is_one_clear_line(folder, tmp_path, case, expected):
    rows = _truth("r0")[:, :3, :4].reshape(-1, 12)
    f = tmp_path / "gt.txt"
    lines = [" ".join(f"{v:.9f}" for v in row) for row in rows]
    if case == "short":
        lines = lines[:-1]
    elif case == "nan":
        lines[2] = lines[2].replace(lines[2].split()[3], "nan", 1)
    elif case == "text":
        lines[1] = "0 1 two"
    f.write_text("\n".join(lines) + "\n")
    arg = {"no_equals": f"r0{f}", "unknown_robot": f"r7={f}"}.get(case, f"r0={f}")
    before = (folder / "summary.json").read_text()
    r = runner.invoke(app, ["eval", str(folder), "--gt", arg])
    assert r.exit_code == 2 and expected in r.output and "Traceback" not in r.output, r.output
    assert (folder / "summary.json").read_text() == before  # nothing already written is lost


def test_a_poses_file_is_made_orthonormal_and_a_degenerate_one_refused(tmp_path, caplog):
    from dslam.core.errors import DataError
    from dslam.core.geometry import make_T, rot_z

    P = make_T(rot_z(0.3))[None] @ _truth("r0")  # headings off the axes, so rounding bends the rotations
    f = tmp_path / "p.txt"
    np.savetxt(f, P[:, :3, :4].reshape(-1, 12), fmt="%.2f")  # 2 decimals: rotations off by up to 1e-2
    back = kf.read_poses(f)
    R = back[:, :3, :3]
    assert np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max() < 1e-9
    assert np.abs(back[:, :3, 3] - P[:, :3, 3]).max() <= 0.005 + 1e-9
    assert "made orthonormal" in caplog.text
    rows = P[:, :3, :4].reshape(-1, 12).copy()
    rows[4, :3] = 0.0  # a zero row: no rotation near it
    np.savetxt(f, rows, fmt="%.9f")
    with pytest.raises(DataError, match="line 5: not a rotation"):
        kf.read_poses(f)
