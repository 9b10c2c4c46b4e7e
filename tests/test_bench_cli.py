"""The benchmark command: it runs, and its shipped converged-population designs stay feasible."""

import json
import subprocess
import sys

CLI = [sys.executable, "-m", "gripperopt"]


def test_bench_on_the_shipped_feasible_designs():
    """The shipped set comes from a converged, all-feasible population; if a model change makes
    its designs infeasible, the `--feasible` bench no longer measures what it says."""
    r = subprocess.run(CLI + ["bench", "--feasible", "--designs", "6", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["designs"] == 6 and res["mode"] == "converged-population"
    assert res["feasible_share"] == 1.0, f"expected all 6 shipped designs feasible, got {res['feasible_share']:.0%}"
    assert res["median_forwards_per_grasp"] > 0 and res["median_steps_per_grasp"] > 0
