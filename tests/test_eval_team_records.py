"""A run on data without ground truth (a KITTI-layout folder with no poses file, as a real robot's
recording is) still gives the product of multi-robot SLAM: the robots in one frame, the frame transforms,
the loops and the tables' loop counts (issue 17, point 1)."""

import csv
import json


def test_every_robot_that_joined_is_written_in_the_shared_frame(no_truth_run):
    out, _ = no_truth_run
    frames = json.loads((out / "frames.json").read_text())
    assert frames["reference"] == "r0"
    r1 = frames["robots"]["r1"]
    assert r1["T_r0_r1"] is not None and r1["joined_at_s"] is not None
    assert (r1["hops"], r1["via"]) == (1, "r0")
    assert frames["robots"]["r0"]["hops"] == 0
    for r in ("r0", "r1"):
        assert (out / "trajectories" / f"{r}_shared_est.tum").exists()
        assert not (out / "trajectories" / f"{r}_shared_gt.tum").exists()
    s = json.loads((out / "summary.json").read_text())
    assert s["joint"]["robots_in_shared_frame"] == ["r0", "r1"] and "backend" not in s["joint"]
    assert (out / "plots" / "shared_frame.png").exists()
    assert list((out / "maps").glob("*_map.ply"))


def test_accepted_loops_are_listed_and_counted_without_ground_truth(no_truth_run):
    out, printed = no_truth_run
    with open(out / "loops.csv") as f:
        rows = list(csv.DictReader(f))
    s = json.loads((out / "summary.json").read_text())
    loops = s["loops"]
    inter = [r for r in rows if r["kind"] == "inter"]
    assert inter and len(inter) == loops["accepted"] and len(rows) - len(inter) == loops["intra"]["accepted"]
    # a loop is accepted from our candidates or from those a peer verified for us and sent
    assert loops["candidates"] + loops["received"] >= loops["accepted"] and "true_positive" not in loops
    assert loops["received"] > 0  # loops.verify: newer, the default: each pair verified by one robot
    assert all(r["robot_t_s"] and r["peer_t_s"] and float(r["icp_fitness"]) > 0 for r in inter)
    accepted = {r: len(v["loops_accepted"]) for r, v in s["robots"].items()}
    assert sum(accepted.values()) == len(rows)  # what each robot's back end holds, listed once
    row = next(ln for ln in printed.splitlines() if ln.startswith("| r0 |") and "sliding_window" in ln)
    assert f"| {loops['per_robot']['r0']['accepted']} |" in row  # the table counts them, not "n/a"
