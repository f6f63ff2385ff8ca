"""Evaluate a finished results folder with ground truth that came later or from elsewhere
(``dslam eval RESULTS --gt r0=FILE --gt r1=FILE``), the way evo evaluates trajectory files.

A ground-truth file per robot holds one pose per frame of that robot (:mod:`dslam.io.trajectory_files`:
KITTI, or TUM on the robot's clock as in ``trajectories/<r>_est.tum``), ``T_world_lidar`` in one world
frame shared by all the files given (the joint figures compare the robots in it). The files become the
folder's ``truth/<r>.npz`` (replacing what a run wrote), and the evaluation, tables and plots are written
again from the folder alone, as a run writes them.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from dslam.config import load_config
from dslam.core.errors import DataError
from dslam.core.geometry import inv
from dslam.eval.evaluate import evaluate
from dslam.eval.outputs import write_exports, write_reports
from dslam.eval.summary import write_summary
from dslam.io.trajectory_files import read_trajectory
from dslam.results import Truth, read_run, write_truth
from dslam.results.records import Run

log = logging.getLogger(__name__)

#: what ``summary.json`` gets from an evaluation (the rest, such as ``dataset``, is the run's)
EVALUATED = ("robots", "joint", "loops", "map", "bandwidth")


def truth_from_files(run: Run, files: dict[str, Path]) -> dict[str, Truth]:
    """Each named robot's :class:`Truth` from its file (a :class:`DataError` for a robot not in the run, or
    a file that does not fit the robot's frames)."""
    unknown = sorted(set(files) - set(run.robots))
    if unknown:
        raise DataError(f"--gt names {', '.join(unknown)}, not in the results (robots: "
                        f"{', '.join(run.robots)})")
    out = {}
    for name, path in files.items():
        poses = read_trajectory(path).for_frames(run.robots[name].times, f"robot {name}")
        out[name] = Truth(poses[0], inv(poses[0])[None] @ poses, base="gt")
    return out


def parse_gt(items: list[str]) -> dict[str, Path]:
    """``ROBOT=FILE`` items to a dict (a :class:`DataError` naming a malformed one)."""
    out = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise DataError(f"--gt {item!r}: expected ROBOT=FILE, e.g. r0=poses.txt")
        out[name.strip()] = Path(path.strip())
    return out


def evaluate_folder(out: str | Path, files: dict[str, Path], plots: bool = True) -> dict:
    """Evaluate the results folder ``out`` again with the ground truth in ``files`` (robot -> file); writes
    ``truth/``, the shared-frame ground-truth trajectories, ``summary.json``, ``summary.md`` and plots.
    Returns the summary."""
    out = Path(out)
    if not (out / "config.yaml").exists():
        raise DataError(f"{out} is not a results folder (no config.yaml)")
    cfg = load_config(out / "config.yaml")
    run = read_run(out, [r.name for r in cfg.robots])
    for name, truth in truth_from_files(run, files).items():
        write_truth(out, name, truth)
        run.truth[name] = truth  # as read_run would now read it back
    write_exports(out, run, maps=False)  # the ground-truth trajectories beside the estimates
    summary_file = out / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    evaluated = evaluate(run, cfg)
    for key in EVALUATED:
        summary.pop(key, None)
    summary.setdefault("timing", {}).update(evaluated.pop("timing"))
    summary.update(evaluated)
    summary["ground_truth"] = {name: str(Path(p).resolve()) for name, p in files.items()}
    write_summary(summary_file, summary)
    write_reports(out, run, summary, f"{cfg.name} (ground truth from files)", plots=plots)
    log.info("evaluated %s against %d ground-truth files", out, len(files))
    return summary
