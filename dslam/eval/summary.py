"""``summary.json`` and the result table (Markdown) of a run."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def _clean(x: Any) -> Any:
    if isinstance(x, float):
        return None if math.isnan(x) or math.isinf(x) else x
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def write_summary(path: str | Path, summary: dict) -> Path:
    """Write JSON (NaN and infinity become null)."""
    path = Path(path)
    path.write_text(json.dumps(_clean(summary), indent=2))
    return path


def fmt(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def robots_table(summary: dict) -> str:
    """Markdown table: one row per robot with frames, ATE, RPE and timing."""
    head = ("| robot | frames | length [m] | ATE RMSE [m] | ATE joint [m] | odometry ATE joint [m] "
            "| RPE trans [%] | RPE rot [deg/100 m] | wall [s] | odometry [s] | scans [s] |")
    rows = [head, "|" + "---|" * 11]
    for name, r in summary["robots"].items():
        if "error" in r:
            continue
        t = r.get("timing", {})
        st = t.get("stages_s", {})
        rows.append(
            f"| {name} | {r['frames']} | {fmt(r.get('length_m'), 1)} | {fmt(r.get('ate_rmse_m'))} | "
            f"{fmt(r.get('ate_joint_rmse_m'))} | {fmt(r.get('odometry_ate_joint_rmse_m'))} | "
            f"{fmt(r.get('rpe_trans_percent'))} | {fmt(r.get('rpe_rot_deg_per_100m'))} | "
            f"{fmt(t.get('wall_s'), 1)} | {fmt(st.get('odometry'), 1)} | {fmt(st.get('scans'), 1)} |"
        )
    team = summary.get("joint", {}).get("team")
    if team:  # one alignment for all: the figure that compares runs (dslam.eval.joint)
        rows.append(f"| all, one alignment | | | | {fmt(team.get('backend'))} | {fmt(team.get('odometry'))} "
                    "| | | | | |")
    return "\n".join(rows)


INTRA = ("candidates", "accepted", "false_positive")


def team_table(summary: dict) -> str:
    """Markdown table: loops, back end, bytes and compute per robot, against odometry and real time."""
    loops = summary.get("loops", {})
    steps = summary.get("timing", {}).get("backend_step_ms", {})
    head = ("| robot | loops found | accepted | false | own loops found / accepted / false | back end "
            "| step mean [ms] | step p99 [ms] | bytes sent | compute [s] | x odometry | x real time |")
    rows = [head, "|" + "---|" * 12]
    by_robot = summary.get("bandwidth", {}).get("by_robot", {})
    for name, r in summary["robots"].items():
        t, lp, st = r.get("timing", {}), loops.get("per_robot", {}).get(name, {}), steps.get(name, {})
        sent = by_robot.get(name, {}).get("sent_bytes")
        rows.append(
            f"| {name} | {fmt(lp.get('candidates'))} | "
            f"{fmt(lp.get('accepted'))} | {fmt(lp.get('false_positive'))} | "
            f"{' / '.join(fmt(lp.get('intra', {}).get(k)) for k in INTRA)} | {steps.get('kind', 'n/a')} | "
            f"{fmt(st.get('mean'), 2)} | {fmt(st.get('p99'), 2)} | {fmt(sent)} | "
            f"{fmt(t.get('compute_s'), 1)} | "
            f"{fmt(t.get('vs_odometry'), 2)} | {fmt(t.get('real_time_factor'), 2)} |"
        )
    wall = summary.get("timing", {}).get("team_s")
    rows.append(f"\nLoops over the team: {fmt(loops.get('candidates'))} found, "
                f"{fmt(loops.get('accepted'))} accepted, {fmt(loops.get('false_positive'))} false; "
                f"own loops {fmt(loops.get('intra', {}).get('candidates'))} found, "
                f"{fmt(loops.get('intra', {}).get('accepted'))} accepted, "
                f"{fmt(loops.get('intra', {}).get('false_positive'))} false. "
                f"Wall time of the robots: {fmt(wall, 1)} s "
                "(all robots in one process, scan simulation included; compute excludes it). "
                "'x odometry' is compute over KISS-ICP's own "
                "time on the same scans in this run; 'x real time' is data duration over compute.")
    return "\n".join(rows)


def network_table(summary: dict) -> str:
    """Markdown table of a team of robot processes: exit status, submaps, loops, ATE, delivery and bus
    counts."""
    rows = ["| robot | exit | frames | keyframes | submaps received | loops in graph | ATE own [m] "
            "| ATE joint [m] | latency median [ms] | scan to pose p99 [ms] | bytes on the wire | resent "
            "| CPU share "
            "| dropped: bad signature / duplicate / malformed |", "|" + "---|" * 14]
    for name, r in summary["robots"].items():
        code = summary.get("exit_codes", {}).get(name)
        if "error" in r:
            rows.append(f"| {name} | {code} | {r['error']} |" + " |" * 11)
            continue
        net = r.get("net", {})
        b = net.get("bus", {})
        rows.append(f"| {name} | {code} | {r['frames']} | {r['keyframes']} | "
                    f"{sum(r['submaps_received'].values())} | {r['loops_in_backend']} | "
                    f"{fmt(r.get('ate_rmse_m'))} | "
                    f"{fmt(r.get('ate_joint_rmse_m'))} | {fmt(net.get('latency_ms', {}).get('median'), 1)} | "
                    f"{fmt(((net.get('scan_latency_ms') or {}).get('pose') or {}).get('p99'), 1)} | "
                    f"{b.get('wire_bytes', 0)} | {b.get('resent', 0)} | {fmt(net.get('cpu_share'), 2)} | "
                    f"{b.get('BadSignature', 0)} / {b.get('duplicate', 0)} / {b.get('Malformed', 0)} |")
    return "\n".join(rows) + f"\n\nWall time of the team: {fmt(summary.get('wall_s'), 1)} s.\n"
