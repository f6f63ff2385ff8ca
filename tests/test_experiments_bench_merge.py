"""The grid-merging benchmark runs end to end on a tiny synthetic map (no ../shared needed)."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))

import bench_merge  # noqa: E402

from tests.helpers import room_grid  # noqa: E402


def test_bench_merge_on_a_synthetic_map(tmp_path, monkeypatch):
    g = room_grid(240, 320, seed=4, rooms=14)
    code = {0: 127, 1: 255, 2: 0}
    data = tmp_path / "rooms.txt"
    data.write_text("\n".join(" ".join(str(code[int(v)]) for v in row) for row in g.cells))
    import merge_trials

    orig = merge_trials.make_trial
    monkeypatch.setattr(bench_merge, "make_trial", lambda full, rng: orig(full, rng, size=(120, 160)))
    rows = bench_merge.run_trial((0, data, ["smm", "smm+hill", "brute(near truth)"], [5]))
    assert {r["method"] for r in rows} == {"smm", "smm+hill", "brute(near truth)", "smm@5", "smm+aco@5"}
    text = bench_merge.report(rows, [], 1, "test", [5])
    assert "| smm+hill |" in text and "Lee's accuracy index" in text
    bench_merge.plot(rows, [5], tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 1000
    assert all(np.isfinite(r["seconds"]) for r in rows if "seconds" in r)
