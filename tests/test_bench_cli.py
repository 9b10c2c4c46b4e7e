"""The benchmark command: it runs, its shipped converged-population designs stay feasible, and
its medians are those of the evaluations it times."""

import json
import subprocess
import sys

import numpy as np

from gripperopt import evaluate, feasible_designs

CLI = [sys.executable, "-m", "gripperopt"]


def test_bench_on_the_shipped_feasible_designs():
    """The shipped set comes from a converged, all-feasible population; if a model change makes
    its designs infeasible, the `--feasible` bench no longer measures what it says."""
    r = subprocess.run(CLI + ["bench", "--feasible", "--designs", "6", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["designs"] == 6 and res["mode"] == "converged-population"
    assert res["feasible_share"] == 1.0, f"expected all 6 shipped designs feasible, got {res['feasible_share']:.0%}"
    # evaluation is deterministic: the same 6 designs here give the same steps and mj_forward calls
    grasps = [g for d in feasible_designs()[:6] for g in evaluate(d).grasps.values()]
    for key, attr in (("median_steps_per_grasp", "steps"), ("median_forwards_per_grasp", "forwards")):
        want = float(np.median([getattr(g, attr) for g in grasps]))
        assert res[key] == want, f"{key}: expected the median over the 12 grasps, {want:g}, got {res[key]:g}"
    assert res["grasp_reached_target_share"] == {"box": 1.0, "cylinder": 1.0}
    assert res["median_ms"] > 0 and res["p90_ms"] >= res["median_ms"]
