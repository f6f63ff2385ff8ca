"""PCM against injected outliers over many draws: the summary's ``pcm_outlier_test`` is one draw (seed 0)
of wrong loops, 30 % of the true ones; this repeats it with seeds 0 .. N-1 on a finished run and adds up
what PCM let in, between robots and along the robots' own paths.

    python experiments/pcm_draws.py --run DIR [--draws 20] [--ratio 0.3] [--drift 0.01,0.005]

``--drift`` repeats the draws at each drift a metre of PCM's noise model (``loops.pcm.drift_per_m``; the
run's own first): a curve of outliers let in against true loops kept. Beside it, the model is set against
the measured residuals: the cycles that pairs of the run's true loops close (:mod:`dslam.eval.pcm_fit`).
Own wrong loops are drawn and gated as the detector meets them (:func:`dslam.eval.recall.pcm_outlier_test`).
Writes ``pcm_draws.md`` and ``pcm_draws.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import command_line, publish, run_parser, scored_run  # noqa: E402

from dslam.eval.pcm_fit import fit_drift, percentiles_by_distance, true_pair_cycles  # noqa: E402
from dslam.eval.recall import pcm_outlier_test  # noqa: E402

KEYS = ("injected", "outliers_accepted", "true_loops")


def tally(cfg, run, draws: int, ratio: float, pcm=None) -> dict:
    """Sums over the draws of each kind's injected outliers, outliers accepted and true loops; the lowest
    share of true loops kept; per draw, the outliers accepted; own outliers the odometry gate stopped.
    ``pcm``: PCM's parameters (the run's by default)."""
    out = {k: {"per_draw": [], "lowest_true_kept": None, "accepted_outliers": [], **dict.fromkeys(KEYS, 0)}
           for k in ("between", "own")}
    out["own"]["stopped_by_odometry"] = 0
    for seed in range(draws):
        r = pcm_outlier_test(run, cfg.loops.pcm if pcm is None else pcm, ratio=ratio, seed=seed,
                             intra_min_travel_m=cfg.loops.intra.min_travel_m)
        for kind, part in (("between", r), ("own", r["intra"])):
            t = out[kind]
            for k in KEYS:
                t[k] += part[k]
            t["per_draw"].append(part["outliers_accepted"])
            t["accepted_outliers"] += [{**o, "draw": seed} for o in part["accepted_outliers"]]
            kept, low = part["true_kept_share"], t["lowest_true_kept"]
            if kept is not None:
                t["lowest_true_kept"] = kept if low is None else min(low, kept)
        out["own"]["stopped_by_odometry"] += r["intra"]["stopped_by_odometry"]
    return out


def table(rows: list[tuple[float, dict]], draws: int, ratio: float, command: str) -> str:
    """``rows``: (drift a metre, :func:`tally`) each, the run's own first."""
    lines = [f"# PCM against injected outliers, {draws} draws\n\n`{command}`\n",
             f"Each draw adds {ratio:.0%} wrong loops (3-20 m and any yaw off the truth) to the true ones "
             "and runs PCM again. The share is of all injected, those the odometry gate stopped "
             "included.\n",
             "| drift a metre (`loops.pcm.drift_per_m`) | loops | injected | accepted | share "
             "| draws with any accepted | true loops kept, lowest share "
             "| own: stopped by the odometry gate |",
             "|---|---|---|---|---|---|---|---|"]
    for k, (drift, t) in enumerate(rows):
        for kind, name in (("between", "between robots"), ("own", "own paths")):
            r = t[kind]
            share = f"{100 * r['outliers_accepted'] / r['injected']:.1f} %" if r["injected"] else "n/a"
            low = "n/a" if r["lowest_true_kept"] is None else f"{100 * r['lowest_true_kept']:.1f} %"
            head = f"{100 * drift:.2f} %" + (" (the run's)" if k == 0 else "") if kind == "between" else ""
            gate = str(r["stopped_by_odometry"]) if kind == "own" else ""
            lines.append(f"| {head} | {name} | {r['injected']} | {r['outliers_accepted']} | {share} | "
                         f"{sum(1 for v in r['per_draw'] if v)} | {low} | {gate} |")
    lines.append("")
    for kind, name in (("between", "between robots"), ("own", "along own paths")):
        got = rows[0][1][kind]["accepted_outliers"]
        if got:
            off = [o["off_m"] for o in got]
            cyc = [o["cycle_to_nearest_true_m"] for o in got if o["cycle_to_nearest_true_m"] is not None]
            path = [o["path_to_nearest_true_m"] for o in got if o["path_to_nearest_true_m"] is not None]
            where = "" if not cyc else (
                f"; from the nearest true loop, their cycles cover {_span(cyc, '.0f')} m (the distance PCM "
                f"weighs the drift by), the paths {_span(path, '.0f')} m")
            lines.append(f"At the run's drift, {len(got)} let in {name}: {_span(off, '.1f')} m off the "
                         f"truth{where}.")
    return "\n".join(lines) + "\n"


def _rate(rad_per_m: float) -> str:
    """A yaw drift a metre; below 1e-9 rad (the fit's resolution) it is none."""
    return "none" if rad_per_m < 1e-9 else f"{rad_per_m:.1e} rad"


def _span(values: list[float], fmt: str) -> str:
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return lo if lo == hi else f"{lo}-{hi}"


def residuals(run, pcm) -> tuple[dict, str]:
    """The model beside the measured cycles of pairs of true loops between robots, as data and text."""
    cycles = true_pair_cycles(run)
    fit, bands = fit_drift(cycles), percentiles_by_distance(cycles)
    data = {"pairs": len(cycles), "fit": None if fit is None else vars(fit), "p95_by_distance": bands}
    if fit is None:
        return data, f"\nToo few pairs of true loops between robots ({len(cycles)}) to fit the drift.\n"
    text = ["\n## The model against the measured cycles\n",
            f"The {fit.pairs} pairs of true loops between robots, each cycle's error per axis fitted as "
            "Gaussian with variance s0^2 + (k d)^2 (maximum likelihood; pairs share loops):\n",
            "| | s0 (both loops) | k, a metre of the cycle's distance |", "|---|---|---|",
            f"| x, y: fitted | {fit.cycle_sigma_m:.3f} m | {100 * fit.drift_per_m:.3f} % |",
            f"| x, y: the model (the run's) | {2 ** 0.5 * pcm.loop_sigma_m:.3f} m "
            f"| {100 * pcm.drift_per_m:.3f} % |",
            f"| yaw: fitted | {fit.cycle_sigma_rad:.4f} rad | {_rate(fit.drift_rad_per_m)} |",
            f"| yaw: the model (the run's) | {2 ** 0.5 * pcm.loop_sigma_rad:.4f} rad | "
            f"{pcm.drift_rad_per_m:.1e} rad |",
            "\n| cycle's distance | pairs | translation error, 95th percentile | yaw, 95th percentile |",
            "|---|---|---|---|"]
    for b in bands:
        lo = f"{b['from_m']:.0f}"
        reach = f"{lo} m and more" if b["to_m"] is None else f"{lo}-{b['to_m']:.0f} m"
        text.append(f"| {reach} | {b['pairs']} | {b['trans_m']:.2f} m | {b['yaw_deg']:.2f} deg |")
    return data, "\n".join(text) + "\n"


def main(argv=None) -> None:
    ap = run_parser(__doc__)
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--ratio", type=float, default=0.3)
    ap.add_argument("--drift", default="", help="comma-separated drifts a metre to repeat the draws at")
    a = ap.parse_args(argv)
    if a.draws < 1 or a.ratio <= 0:
        raise SystemExit("--draws must be at least 1 and --ratio positive")
    try:
        drifts = [float(v) for v in a.drift.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"--drift: not a comma-separated list of numbers: {a.drift!r}") from None
    if any(not v >= 0 for v in drifts):
        raise SystemExit(f"--drift: a drift a metre is never negative: {a.drift!r}")
    cfg, run = scored_run(a.run, "loops are")
    own = cfg.loops.pcm
    rows = [(own.drift_per_m, tally(cfg, run, a.draws, a.ratio))]
    rows += [(v, tally(cfg, run, a.draws, a.ratio, own.model_copy(update={"drift_per_m": v})))
             for v in drifts if v != own.drift_per_m]
    data, text = residuals(run, own)
    publish(a.out, "pcm_draws", table(rows, a.draws, a.ratio, command_line()) + text)
    (a.out / "pcm_draws.json").write_text(json.dumps(
        {"run": str(a.run), "draws": a.draws, "ratio": a.ratio, "drift_per_m": own.drift_per_m, **rows[0][1],
         "sweep": [{"drift_per_m": v, **t} for v, t in rows], "residuals": data}, indent=1))


if __name__ == "__main__":
    main()
