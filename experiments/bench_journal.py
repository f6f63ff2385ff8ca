"""What a networked robot's journal costs at each keyframe: ``Journal.mark`` (the journal fsynced, then the
state written, fsynced and renamed) against the same calls with ``os.fsync`` a no-op, side by side in one
run, alternating, on this machine's disk.

    python experiments/bench_journal.py [--marks 200]

A keyframe record (its cloud, float64) and a peer's 2.5D submap message of 20 KB are appended before
each mark; the state holds every frame's pose so far (5 frames a keyframe, as on KITTI-08, so it grows
as in a run). Medians and p95 in milliseconds, and the ratio of the medians. Writes ``bench_journal.md``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import RESULTS, command_line, publish  # noqa: E402

from dslam.frontend.keyframes import Keyframe  # noqa: E402
from dslam.robot.journal import Journal  # noqa: E402


def _keyframe(k: int, points: int, rng) -> Keyframe:
    return Keyframe(id=k, frame_index=2 * k, t=0.2 * k, T_odom_lidar=np.eye(4),
                    cloud=rng.normal(0, 20, (points, 3)))


def marks_ms(folder: Path, marks: int, points: int, synced: bool) -> np.ndarray:
    """Milliseconds of each ``mark`` of a journal in ``folder``."""
    rng, journal, out = np.random.default_rng(0), Journal(folder), []
    payload = rng.bytes(20_000)
    with mock.patch("os.fsync", os.fsync if synced else (lambda fd: None)):
        for k in range(marks):
            journal.keyframe(_keyframe(k, points, rng))
            journal.message("r1", payload, 0.2 * k)
            poses = [np.eye(4)] * (5 * k + 5)
            t0 = time.perf_counter()
            journal.mark(5 * k + 5, poses, {"r1": {"first": 1, "floor": k}})
            out.append(1000 * (time.perf_counter() - t0))
    journal.close()
    return np.array(out)


def table(marks: int, points: int, command: str) -> str:
    runs = {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(4):  # alternate, so that both see the same disk and load
            for synced in (True, False):
                runs[synced].append(marks_ms(Path(tmp) / f"{rep}_{synced}", marks // 4, points, synced))
    a, b = np.concatenate(runs[True]), np.concatenate(runs[False])
    rows = [f"# The journal's cost per keyframe\n\n`{command}`\n",
            f"{len(a)} marks each, a keyframe of {points} points (float64) and a 20 KB message journaled "
            "before each.\n",
            "| mark | median [ms] | p95 [ms] |", "|---|---|---|",
            f"| with fsync (dslam) | {np.median(a):.2f} | {np.percentile(a, 95):.2f} |",
            f"| fsync a no-op | {np.median(b):.2f} | {np.percentile(b, 95):.2f} |",
            f"\nRatio of the medians: {np.median(a) / max(np.median(b), 1e-9):.1f}x; the fsyncs cost "
            f"{np.median(a) - np.median(b):.2f} ms a keyframe (a keyframe comes every 0.5-1 s of driving).\n"]
    return "\n".join(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--marks", type=int, default=200)
    ap.add_argument("--points", type=int, default=30_000)
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    publish(a.out, "bench_journal", table(a.marks, a.points, command_line()))


if __name__ == "__main__":
    main()
