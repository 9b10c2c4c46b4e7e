"""Golden results: the best designs of the long reference run (docs/results/reference-1000x200/)
re-evaluate to the objectives recorded in its summary.json."""

import json
from pathlib import Path

import pytest

import gripperopt as g

REF = Path(__file__).resolve().parents[1] / "docs" / "results" / "reference-1000x200"
REL_TOL = 1e-9  # relative, on each objective (N): evaluation is deterministic


@pytest.mark.parametrize("mode", ["fixed", "variable"])
def test_reference_best_designs_reproduce(mode):
    want = json.loads((REF / "summary.json").read_text())[mode]
    ev = g.evaluate(g.load_design(REF / f"best_{mode}.json"))
    assert ev.feasible, ev.reason
    for k in ("f1", "f2", "f3", "f4"):
        got, exp = ev.objectives[k], want[f"{k}_N"]
        assert abs(got - exp) <= REL_TOL * abs(exp), f"{mode} {k}: expected {exp:.9g} N ± {REL_TOL:g} rel, got {got:.9g} N"
    s = ev.objectives["f1"] + ev.objectives["f2"]
    assert abs(s - want["best_f1_plus_f2_N"]) <= REL_TOL * s
