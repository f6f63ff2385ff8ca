"""``dslam``: run experiments, export simulated data, inspect configs.

Every subcommand has ``--help``. Errors of input (config, data) are printed as one clear message and
exit with status 2; nothing already written to the output folder is removed.
"""

from __future__ import annotations

import os

# KISS-ICP and the ray caster run their own thread pools; OpenBLAS workers spinning between numpy calls
# would compete with them for the cores. Must be set before numpy is imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import logging  # noqa: E402
from pathlib import Path  # noqa: E402

import typer  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.logging import RichHandler  # noqa: E402

from dslam.core.errors import DslamError  # noqa: E402

app = typer.Typer(help="dslam: distributed multi-robot LiDAR SLAM on GTSAM factor graphs.",
                  no_args_is_help=True, pretty_exceptions_enable=False)
sim_app = typer.Typer(help="The LiDAR simulator: export frames, benchmark rendering.", no_args_is_help=True)
app.add_typer(sim_app, name="sim")
console = Console()

SetOpt = typer.Option(None, "--set", "-s", help="override a config key: dotted.key=value (repeatable)")


def _logging(verbose: bool) -> None:
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO, format="%(message)s",
                        handlers=[RichHandler(console=console, show_path=False)], force=True)


def _fail(e: Exception) -> None:
    console.print(f"[bold red]error:[/] {e}", soft_wrap=True, markup=True, highlight=False)  # one line
    raise typer.Exit(2)


@app.command()
def run(
    config: Path = typer.Argument(..., help="YAML config, e.g. configs/kitti08_2robots.yaml"),
    out: Path = typer.Option(Path("results"), "--out", "-o", help="results folder"),
    set_: list[str] | None = SetOpt,
    verbose: bool = typer.Option(False, "--verbose", "-v"),
    rerun: Path | None = typer.Option(None, "--rerun", help="record the run for rerun into this .rrd file "
                                      "(needs the viewer extra)"),
) -> None:
    """Run a config end to end and write the results folder (config.yaml, summary.json, plots)."""
    _logging(verbose)
    from dslam.cli.rich_progress import RichProgress
    from dslam.config import load_config
    from dslam.eval.summary import robots_table, team_table
    from dslam.pipeline import Pipeline
    from dslam.viz.live import LiveRecorder, NullObserver

    try:
        cfg = load_config(config, set_ or [])
        if rerun is not None:
            from dslam.viz.rerun_log import recording

            observer = LiveRecorder(recording(rerun))
        else:
            observer = NullObserver()
        summary = Pipeline(cfg, out, RichProgress(), observer).run()
    except DslamError as e:
        _fail(e)
    console.print(robots_table(summary), soft_wrap=True)  # Markdown tables: never re-wrapped
    console.print(team_table(summary), soft_wrap=True)
    console.print(f"results written to [bold]{out.resolve()}[/] "
                  "(summary.json, summary.md, plots/, trajectories/)")


@app.command("eval")
def eval_cmd(
    results: Path = typer.Argument(..., help="a results folder of dslam run or dslam robot"),
    gt: list[str] = typer.Option(..., "--gt", help="ROBOT=FILE: a robot's ground truth, KITTI or TUM, one "
                                 "pose per frame, all files in one world frame (repeatable)"),
    plots: bool = typer.Option(True, help="redraw the plots"),
) -> None:
    """Evaluate a finished results folder against ground truth that came later or from elsewhere."""
    _logging(False)
    from dslam.eval.folder import evaluate_folder, parse_gt
    from dslam.eval.summary import robots_table, team_table

    try:
        summary = evaluate_folder(results, parse_gt(gt), plots)
    except DslamError as e:
        _fail(e)
    console.print(robots_table(summary), soft_wrap=True)
    console.print(team_table(summary), soft_wrap=True)
    console.print(f"evaluation written to [bold]{results.resolve()}[/] (summary.json, summary.md, plots/)")


@app.command("view")
def view_cmd(
    results: Path = typer.Argument(..., help="a results folder"),
    out: Path | None = typer.Option(None, "--out", "-o", help="save the recording here (.rrd); default "
                                    "RESULTS/view.rrd"),
    spawn: bool = typer.Option(True, help="open the rerun viewer on it"),
    submap_every: int = typer.Option(5, min=1, help="draw every n-th keyframe's submap"),
) -> None:
    """Show a results folder in rerun: trajectories in the shared frame, map, loops, submaps, over time."""
    _logging(False)
    from dslam.results import read_run
    from dslam.viz.rerun_log import finish, log_run, read_maps, recording

    try:
        run = read_run(results)
        path = out or results / "view.rrd"
        rec = recording(path, spawn=spawn)
        log_run(rec, run, read_maps(results), submap_every)
        finish(rec)
    except DslamError as e:
        _fail(e)
    console.print(f"recording written to [bold]{path.resolve()}[/]")


@app.command()
def demo(
    data: Path | None = typer.Option(None, help="a KITTI poses file or a KITTI odometry folder; default: "
                                     "KITTI-08 ground truth if ../shared has it, else a procedural route"),
    sequence: str = typer.Option("08", help="sequence number, when --data is a KITTI folder"),
    out: Path = typer.Option(Path("results"), "--out", "-o"),
    set_: list[str] | None = SetOpt,
) -> None:
    """The main job: two robots on simulated (or your real) KITTI data, evaluation table at the end."""
    from dslam.cli.demo import demo_config

    try:
        config, overrides = demo_config(data, sequence)
    except DslamError as e:
        _fail(e)
    console.print(f"config: [bold]{config}[/] {' '.join(overrides)}")
    run(config, out, overrides + list(set_ or []), verbose=False, rerun=None)


@app.command("config")
def show_config(config: Path, set_: list[str] | None = SetOpt) -> None:
    """Print the resolved config (all defaults filled in) as YAML."""
    import yaml

    from dslam.config import load_config

    try:
        cfg = load_config(config, set_ or [])
    except DslamError as e:
        _fail(e)
    console.print(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))


def _frames(spec: str, n: int) -> tuple[int, int]:
    a, sep, b = spec.partition(":")
    try:
        start, stop = int(a or 0), int(b) if (sep and b) else n
    except ValueError as e:
        raise typer.BadParameter(f"frames must look like START:STOP, got {spec!r}") from e
    return start, stop


@sim_app.command("export")
def sim_export(
    config: Path,
    out: Path = typer.Option(..., "--out", "-o", help="folder for the KITTI layout"),
    frames: str = typer.Option("0:100", help="START:STOP frame range of the sequence"),
    layout: str = typer.Option("folder", help="folder: OUT is one sequence folder, scans as dslam reads "
                                              "them; official: OUT/sequences/NN + OUT/poses/NN.txt, raw "
                                              "scans as KITTI's download (the KITTI loader corrects them)"),
    sequence: str = typer.Option("00", help="sequence number NN of the official layout"),
    set_: list[str] | None = SetOpt,
) -> None:
    """Write frames of the config's dataset in the KITTI odometry layout, plus world.ply."""
    _logging(False)
    from dslam.cli.rich_progress import RichProgress
    from dslam.config import load_config
    from dslam.datasets import build_dataset
    from dslam.datasets.export import export_kitti, layout_paths

    try:
        layout_paths(out, layout, sequence)  # bad values fail before the dataset is built
        ds = build_dataset(load_config(config, set_ or []).dataset)
        start, stop = _frames(frames, len(ds))
        with RichProgress().task("export", stop - start) as bar:
            export_kitti(ds, out, start, stop, progress=lambda k: bar.advance(), layout=layout,
                         sequence=sequence)
    except (DslamError, ValueError) as e:
        _fail(e)
    console.print(f"exported frames {start}:{stop} to [bold]{out.resolve()}[/]")


@sim_app.command("bench")
def sim_bench(
    config: Path,
    frames: int = typer.Option(200, help="number of frames, spread over the sequence"),
    set_: list[str] | None = SetOpt,
) -> None:
    """Render frames and report scans per second (median and mean) and points per scan."""
    _logging(False)
    from dslam.config import load_config
    from dslam.datasets import build_dataset
    from dslam.sim.bench import bench_render

    try:
        ds = build_dataset(load_config(config, set_ or []).dataset)
    except DslamError as e:
        _fail(e)
    console.print(bench_render(ds, frames).as_text())


@app.command("robot")
def robot_cmd(
    config: Path = typer.Argument(..., help="YAML config; the robot's part of the data and its peers"),
    name: str = typer.Option(..., "--name", help="which robot of the config this process is"),
    out: Path = typer.Option(None, "--out", "-o", help="results folder (default results/<name>)"),
    resume: bool = typer.Option(False, "--resume", help="rebuild from the folder's checkpoint and carry on"),
    set_: list[str] | None = SetOpt,
) -> None:
    """Run one robot as its own process, talking to its peers over Zenoh (team key: $DSLAM_TEAM_KEY)."""
    _logging(False)
    from dslam.cli.rich_progress import RichProgress
    from dslam.config import load_config
    from dslam.net.robot_process import run_robot

    try:
        s = run_robot(load_config(config, set_ or []), name, out or Path("results") / name, RichProgress(),
                      resume)
    except DslamError as e:
        _fail(e)
    r = s["robots"][name]
    console.print(f"{name}: {r['keyframes']} keyframes, "
                  f"{sum(r['submaps_received'].values())} submaps received, "
                  f"{r['loops_in_backend']} loops in the graph, "
                  f"ATE {r.get('ate_rmse_m', float('nan')):.3f} m")


@app.command("team")
def team_cmd(
    config: Path = typer.Argument(..., help="YAML config; every robot in it becomes a process"),
    out: Path = typer.Option(Path("results/team"), "--out", "-o"),
    set_: list[str] | None = SetOpt,
) -> None:
    """Start every robot of a config as a process on this machine (Zenoh on loopback); one summary."""
    _logging(False)
    from dslam.net.launcher import run_team

    try:
        summary = run_team(config, out, set_ or [])
    except DslamError as e:
        _fail(e)
    console.print((out / "summary.md").read_text(), soft_wrap=True)
    if any(c != 0 for c in summary["exit_codes"].values()):
        raise typer.Exit(1)


@app.command("merge-grids")
def merge_grids(
    a: Path = typer.Argument(..., help="first map: a map_server .yaml or a text grid "
                                       "(0 occ, 127 unknown, 255 free)"),
    b: Path = typer.Argument(..., help="second map, placed into the first's frame"),
    method: str = typer.Option("smm+hill", help="smm, smm+aco|pso|hill|annealing|random_walk|brute, "
                                                "or a search alone"),
    out: Path = typer.Option(Path("merged.png"), "--out", "-o",
                             help="merged map: a .png (the transform goes beside it as .json) or a "
                                  "folder (merged.png and merged.json in it)"),
    resolution: float = typer.Option(0.05, help="metres per cell of text grids"),
) -> None:
    """Estimate the transform between two occupancy grids and write the merged map (TBM conjunction)."""
    _logging(False)
    from dslam.cli.merge import run_merge

    try:
        report = run_merge(a, b, method, out, resolution)
    except DslamError as e:
        _fail(e)
    console.print(report)


def main() -> None:
    """The ``dslam`` entry point: every error is one line and exit status 2, never a traceback (an input
    problem names itself; anything else says what it was; ``DSLAM_DEBUG=1`` shows the traceback)."""
    try:
        app(standalone_mode=True)
    except (DslamError, OSError) as e:
        console.print(f"[bold red]error:[/] {e}", soft_wrap=True, highlight=False)
        raise SystemExit(2) from None
    except Exception as e:  # a bug: still one line, with the way to see more
        if os.environ.get("DSLAM_DEBUG"):
            raise
        console.print(f"[bold red]error:[/] unexpected {type(e).__name__}: {e} (DSLAM_DEBUG=1 shows the "
                      "traceback)", soft_wrap=True, highlight=False)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
