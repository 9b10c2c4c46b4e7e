"""The keep-answers benchmark (issue 9): a few of its designs give the stored reference's answers."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "keep_answers.py"


def test_a_few_designs_keep_the_reference_answers():
    """The first 3 designs of each part (6 seeded, 3 shipped feasible; 18 grasps), in a shuffled
    order, against benchmarks/keep_answers_reference.json: F_A within 0.5 %, no feasibility flip."""
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--only", "3", "--shuffle", "1", "--json"], capture_output=True, text=True
    )
    assert r.returncode in (0, 1), r.stderr
    rep = json.loads(r.stdout)
    assert rep["sets"]["paper"] == {"ok": True, "skipped": "not in the reference"}  # it predates issue 33
    for name, s in rep["sets"].items():
        if name == "paper":
            continue
        assert s["max_rel_F_A_diff"] <= 5e-3, (name, s["worst"])
        assert not s["flips"], (name, s["flips"])
    assert rep["ok"] and r.returncode == 0
