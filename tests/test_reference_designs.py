"""Golden results: the best designs of the long reference run (docs/results/reference-1000x200/),
of the paper-scale study (docs/results/paper-scale/) and the best found since
(docs/results/best-found/) re-evaluate to the objectives recorded in
their summary.json."""

import json
from pathlib import Path

import pytest

import gripperopt as g

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
# Relative, on each objective (N). Evaluation is deterministic, but the recorded objectives predate
# the tension search's Newton steps (issue 23, docs/notebook/2026-12-17-newton-steps.md), which land on another point inside the
# search's band ||F| - F_C| < force_tol: the objectives moved by up to 1.6e-3 relative (f3 of the
# paper-scale variable design). The bound is keep_answers.py's on F_A (0.5 %).
REL_TOL = 5e-3


@pytest.mark.parametrize(
    "folder, mode",
    [
        ("reference-1000x200", "fixed"),
        ("reference-1000x200", "variable"),
        ("best-found", "fixed"),
        ("paper-scale", "fixed"),
        ("paper-scale", "variable"),
    ],
)
def test_reference_best_designs_reproduce(folder, mode):
    want = json.loads((RESULTS / folder / "summary.json").read_text())[mode]
    ev = g.evaluate(g.load_design(RESULTS / folder / f"best_{mode}.json"))
    assert ev.feasible, ev.reason
    for k in ("f1", "f2", "f3", "f4"):
        got, exp = ev.objectives[k], want[f"{k}_N"]
        assert abs(got - exp) <= REL_TOL * abs(exp), (
            f"{mode} {k}: expected {exp:.9g} N ± {REL_TOL:g} rel, got {got:.9g} N"
        )
    s = ev.objectives["f1"] + ev.objectives["f2"]
    assert abs(s - want["best_f1_plus_f2_N"]) <= REL_TOL * s
