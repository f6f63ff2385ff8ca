"""Precision-recall of RING and Scan Context on the inter-robot queries (every submap a robot received,
answered as the detector answers, top-k by descriptor score then alignment, against all the robot's
keyframes; a true answer lies within 5 m; the curve sweeps the score threshold).

    python experiments/pr_curves.py [--config configs/kitti08_2robots.yaml]

Writes ``pr_curves.md`` (area under each curve, best F1 and the score it lies at, precision and recall at
the detector's threshold: where the thresholds come from) and ``pr_curves.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import Condition, command_line, executor, extra, parser, publish, run_conditions  # noqa: E402

from dslam.eval.recall import pr_curve  # noqa: E402
from dslam.loops.detector import DEFAULT_MIN_SCORE, PlaceDescriptor  # noqa: E402


def curves(summary: dict) -> dict:
    return {k: pr_curve(rows) for k, rows in summary["loops"]["pr"].items()}


def operating_point(curve: dict, threshold: float) -> tuple[float, float]:
    """(precision, recall) of the curve at score ``threshold`` (the lowest swept threshold at or above it;
    (1, 0) when every answer scores below it)."""
    at = [i for i, t in enumerate(curve["threshold"]) if t >= threshold]
    return (curve["precision"][at[-1]], curve["recall"][at[-1]]) if at else (1.0, 0.0)


def table(summary: dict, command: str) -> str:
    rows = [f"# Place recognition: precision-recall\n\n`{command}`\n",
            "| descriptor | queries | with a revisit | area under PR | best F1 (precision, recall) at score "
            "| detector's threshold: precision, recall |", "|---|---|---|---|---|---|"]
    for k, c in curves(summary).items():
        data = summary["loops"]["pr"][k]
        p, r = np.array(c["precision"]), np.array(c["recall"])
        if not len(p):
            rows.append(f"| {k} | 0 | 0 | n/a | n/a | n/a |")
            continue
        auc = float(np.trapezoid(p, r)) if len(r) > 1 else 0.0
        f1 = 2 * p * r / np.maximum(p + r, 1e-12)
        i = int(np.argmax(f1))
        thr = DEFAULT_MIN_SCORE[PlaceDescriptor(k)]
        op = operating_point(c, thr)
        rows.append(f"| {k} | {len(data['score'])} | {sum(data['revisit'])} | {auc:.3f} | "
                    f"{f1[i]:.3f} ({p[i]:.3f}, {r[i]:.3f}) at {c['threshold'][i]:.3f} | "
                    f"{thr}: {op[0]:.3f}, {op[1]:.3f} |")
    return "\n".join(rows) + "\n\n![](pr_curves.png)\n"


def plot(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 5))
    for k, c in curves(summary).items():
        ax.plot(c["recall"], c["precision"], label=k)
    ax.set(xlabel="recall", ylabel="precision", xlim=(0, 1), ylim=(0, 1.02), title="inter-robot queries")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    a = parser(__doc__, "pr").parse_args(argv)
    summary = run_conditions([Condition("pr", a.config, ["eval.pr_data=true"] + extra(a))], a.runs,
                             executor(a))["pr"]
    publish(a.out, "pr_curves", table(summary, command_line()))
    plot(summary, a.out / "pr_curves.png")

if __name__ == "__main__":
    main()
