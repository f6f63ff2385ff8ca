"""The map-steps benchmark on a tiny simulated input, this tree against itself."""

import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))

import bench_map_steps  # noqa: E402
import common  # noqa: E402

from tests.test_cli import _tiny_config  # noqa: E402


def test_two_trees_side_by_side_give_a_row_a_step_with_their_ratio_and_sameness(tmp_path):
    cfg = _tiny_config(tmp_path)
    root = Path(bench_map_steps.__file__).resolve().parents[1]
    bench_map_steps.main(["--config", str(cfg), "--start", "0", "--frames", "40", "--repeat", "1",
                          "--against", str(root), "--cache", str(tmp_path / "cache"), "--out", str(tmp_path),
                          "--set", "dataset.sim.traffic_enabled=false"])
    text = (tmp_path / "bench_map_steps.md").read_text()
    for step in bench_map_steps.STEPS:
        row = next(line for line in text.splitlines() if line.startswith(f"| {step} |"))
        assert row.endswith("| yes |")  # the same tree computes the same
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 1


def test_the_digests_tell_different_results_apart(tmp_path):
    import numpy as np

    assert bench_map_steps._digest(np.zeros(3)) == bench_map_steps._digest(np.zeros(3))
    assert bench_map_steps._digest(np.zeros(3)) != bench_map_steps._digest(np.r_[0.0, 0.0, 1e-9])


def test_a_path_that_is_no_checkout_is_refused_in_one_line(tmp_path):
    import pytest

    cache = tmp_path / "cache"
    cache.mkdir()
    np_cache = cache / "tiny_0_1.npz"
    np_cache.write_bytes(b"")  # the frames are not needed before the tree is checked
    with pytest.raises(SystemExit, match="not a checkout of dslam"):
        bench_map_steps.main(["--config", "tiny.yaml", "--start", "0", "--frames", "1", "--cache", str(cache),
                              "--against", str(tmp_path / "nowhere"), "--out", str(tmp_path)])


@pytest.mark.skipif(subprocess.run(["git", "-C", str(common.ROOT), "rev-parse", "HEAD"],
                                   capture_output=True).returncode != 0, reason="needs a git checkout")
def test_a_baseline_revision_is_checked_out_for_the_block_only(tmp_path):
    with common.worktree("HEAD", tmp_path / "base") as base:
        assert base == tmp_path / "base" and (base / "dslam" / "__init__.py").is_file()
    assert not (tmp_path / "base").exists()  # removed after the block
    with common.worktree(None, tmp_path / "none") as base:
        assert base is None
    with pytest.raises(SystemExit, match="--baseline no-such-rev: git worktree add failed"):
        with common.worktree("no-such-rev", tmp_path / "bad"):
            pass
