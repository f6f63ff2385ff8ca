import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402

from tests.helpers import KITTI_GT  # noqa: E402


def pytest_collection_modifyitems(config, items):
    if (KITTI_GT / "08.txt").exists():
        return
    skip = pytest.mark.skip(reason=f"needs ../shared (KITTI ground truth at {KITTI_GT}), "
                                   "absent on this machine")
    for item in items:
        if "shared" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def tiny_sim():
    from tests.helpers import tiny_sim as make

    return make()


@pytest.fixture(scope="session")
def tiny_sim_static():
    from tests.helpers import tiny_sim as make

    return make(traffic=False)


NO_TRUTH_ROBOTS = [{"name": "r0", "start": 0, "stop": 70}, {"name": "r1", "start": 35, "stop": 105}]


@pytest.fixture(scope="session")
def no_truth_run(tmp_path_factory):
    """Two robots sharing a stretch of street, run on a KITTI-layout folder of the tiny route with no poses
    file (a recording, as a real robot's is): (results folder, what the CLI printed). Read-only: copy the
    folder to change it."""
    import yaml
    from typer.testing import CliRunner

    from dslam.cli.main import app
    from dslam.datasets.export import export_kitti
    from tests.helpers import tiny_sim

    tmp = tmp_path_factory.mktemp("no_truth")
    seq = export_kitti(tiny_sim(), tmp / "seq", 0, 105)
    (seq / "poses.txt").unlink()
    cfg = tmp / "real.yaml"
    cfg.write_text(yaml.safe_dump({"name": "real", "dataset": {"kind": "kitti", "kitti": {"root": str(seq)}},
                                   "robots": NO_TRUTH_ROBOTS}))
    out = tmp / "out"
    r = CliRunner().invoke(app, ["run", str(cfg), "--out", str(out)])
    assert r.exit_code == 0, r.output
    return out, r.output
