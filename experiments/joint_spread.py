"""How far a finished run's joint ATE moves when its loops change: each draw drops a share (rounded down)
of every robot's inter-robot loops that PCM kept to the end at random and replays the rest of its
back-end inputs into the run's back end (the config it ran with), then scores the shared frame as
``summary.json``'s ``joint`` does. A draw that leaves a robot out of the shared frame is not counted (the
table says how many).

    python experiments/joint_spread.py --run DIR [--run DIR2 ...] [--draws 40] [--drop 0.2]

Two runs whose figures differ by less than this spread differ by which loops they happened to hold, not by
how well they place the robots. Rows per run: the run's own figures (its inputs replayed, no drop), then
the 10th, 50th and 90th percentiles over the draws, per robot and for the whole team (``joint.team``).
Writes ``joint_spread.md``. Needs the truth of every robot in the folder (``truth/``).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from backend_timing import read_replayable, replayed  # noqa: E402
from common import RESULTS, command_line, publish  # noqa: E402

from dslam.backend.events import LoopAdded, LoopRemoved  # noqa: E402
from dslam.backend.factory import make_backend  # noqa: E402
from dslam.config import load_config  # noqa: E402
from dslam.eval.joint import joint_ate  # noqa: E402
from dslam.results.records import Run  # noqa: E402

PERCENTILES = (10, 50, 90)


def kept_loops(events: list) -> list[int]:
    """Indices in ``events`` of the inter-robot loops never removed later (those PCM kept to the end)."""
    removed = {e.loop_id for e in events if isinstance(e, LoopRemoved)}
    return [i for i, e in enumerate(events)
            if isinstance(e, LoopAdded) and (e.loop_id is None or e.loop_id not in removed)]


def scored(run: Run, cfg, drop: float, rng: np.random.Generator | None) -> dict[str, float] | None:
    """Joint ATE (m) per robot and ``team`` of ``run`` with ``drop`` of each robot's kept inter-robot loops
    left out at random (none without ``rng``), the rest of its inputs replayed into a fresh back end; None
    when a robot with ground truth then stays out of the shared frame."""
    robots = {}
    for name, r in run.robots.items():
        events = list(r.backend.events)
        loops = kept_loops(events)
        left_out = set() if rng is None else set(rng.choice(loops, int(drop * len(loops)), replace=False))
        kept = [e for i, e in enumerate(events) if i not in left_out]
        with_kept = dataclasses.replace(r, backend=dataclasses.replace(r.backend, events=kept))
        robots[name], _ = replayed(with_kept, make_backend(cfg.backend), run.reference)
    joint = joint_ate(dataclasses.replace(run, robots=robots))
    if set(joint.get("backend", {})) != set(run.truth) & set(run.robots):
        return None
    return {**joint["backend"], "team": joint["team"]["backend"]}


def spread(folder: Path, draws: int, drop: float, seed: int = 0) -> tuple[dict, dict, int]:
    """(the run replayed whole, {name: percentiles over the counted draws}, draws not counted) for the run
    in ``folder``."""
    run = read_replayable(folder)
    cfg = load_config(folder / "config.yaml")
    rng = np.random.default_rng(seed)
    whole = scored(run, cfg, 0.0, None)
    if whole is None:
        raise SystemExit(f"{folder}: a robot with ground truth is not in the shared frame")
    drawn = [scored(run, cfg, drop, rng) for _ in range(draws)]
    samples = [s for s in drawn if s is not None]
    pct = {n: np.percentile([s[n] for s in samples], PERCENTILES) for n in whole} if samples else {}
    return whole, pct, len(drawn) - len(samples)


def table(results: dict, draws: int, drop: float, command: str) -> str:
    rows = ["| run | robot | replayed whole [m] | " + " | ".join(f"p{p} [m]" for p in PERCENTILES) + " |",
            "|---|---|---|" + "---|" * len(PERCENTILES)]
    lost = []
    for folder, (whole, pct, skipped) in results.items():
        for name in whole:
            values = pct.get(name, [None] * len(PERCENTILES))
            cells = " | ".join("n/a" if v is None else f"{v:.3f}" for v in values)
            rows.append(f"| {folder} | {name} | {whole[name]:.3f} | {cells} |")
        lost.append(f"{folder} {skipped}")
    return (f"# Spread of the joint ATE over a run's loops\n\n`{command}`\n\n" + "\n".join(rows) +
            f"\n\n{draws} draws, each leaving out {drop:.0%} of every robot's kept inter-robot loops at "
            "random;\n`team` is the RMSE over every pose of every robot in the shared frame under the one "
            f"alignment.\nDraws not counted (a robot left out of the shared frame): {', '.join(lost)}.\n")


def main(argv=None) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, action="append", required=True,
                    help="a finished run's folder, with truth/ (repeat to set runs side by side)")
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--drop", type=float, default=0.2, help="share of the loops left out in each draw")
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    if not 0 <= a.drop < 1 or a.draws < 1:
        raise SystemExit(f"--drop must be in [0, 1) and --draws at least 1 (got {a.drop}, {a.draws})")
    results = {str(f): spread(f, a.draws, a.drop) for f in a.run}
    publish(a.out, "joint_spread", table(results, a.draws, a.drop, command_line()))


if __name__ == "__main__":
    main()
