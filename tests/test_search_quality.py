"""The search-quality benchmark: its statistics against numpy on planted points, and a tiny run."""

import math
from pathlib import Path

import numpy as np

from gripperopt import SerialRunner, search_quality


def test_scores_on_planted_points():
    F = np.array(
        [
            [10.0, 5.0, 0.20, 0.25],  # feasible, meets the rule: f1 + f2 = 15
            [4.0, 6.0, 0.50, 0.10],  # feasible, f3 too high: best f1 + f2 = 10
            [1.0, 1.0, 0.10, 0.10],  # infeasible: must not count
            [np.nan, 3.0, 0.1, 0.1],
        ]
    )  # a failed grasp
    feasible = np.array([True, True, False, True])
    gen = np.array([3, 5, 0, 1])
    s = search_quality.score(F, feasible, gen, 0.75)
    assert s["first_feasible_gen"] == 3  # generation 1's feasible row has a NaN objective
    assert s["best_f1f2"] == 10.0 and s["best_f1f2_rule"] == 15.0 and s["feasible_share"] == 0.75
    ref = np.array(search_quality.REFERENCE_POINT)
    # two boxes against the reference point; their overlap counted once (inclusion-exclusion)
    a, b = np.prod(ref - F[0]), np.prod(ref - F[1])
    overlap = np.prod(ref - np.maximum(F[0], F[1]))
    assert math.isclose(s["hypervolume"], a + b - overlap, rel_tol=1e-9), (s["hypervolume"], a + b - overlap)
    none = search_quality.score(F, np.zeros(4, bool), gen, 0.0)
    assert math.isnan(none["best_f1f2"]) and none["hypervolume"] == 0.0


def test_scores_follow_the_selection_rule_for_any_task():
    """For a task of three grasps (f1..f3 F_A, f4..f6 σ) the score reads the task's columns and the
    rule of gripperopt.selection: the same row as best_row, the same σ limit."""
    import gripperopt as g

    task = g.load_task(Path(__file__).resolve().parent.parent / "examples" / "tasks" / "three_grasps.toml")
    lim = g.STD_LIMIT_N
    F = np.array(
        [
            [1.0, 1.0, 1.0, lim, 0.1, 0.1],  # sum 3, f4 at the limit: not by the rule
            [2.0, 2.0, 2.0, 0.1, 0.1, lim - 1e-3],  # sum 6, meets the rule
            [0.5, 0.5, 0.5, 0.1, 0.1, 0.1],
        ]
    )  # infeasible
    feasible = np.array([True, True, False])
    s = search_quality.score(F, feasible, np.array([0, 1, 0]), 0.5, task)
    assert s["best_f1f2"] == 3.0 and s["best_f1f2_rule"] == 6.0 and s["first_feasible_gen"] == 0
    assert g.best_row(F, feasible, task=task) == (1, True)
    assert search_quality.reference_point(task) == (300.0,) * 3 + (1.0,) * 3
    assert search_quality.REFERENCE_POINT == (300.0, 300.0, 1.0, 1.0)


def test_a_tiny_comparison_with_random_sampling(tmp_path):
    rows = search_quality.search_quality(
        "fixed", pop=6, gens=2, seeds=[1], methods=["quick", "random"], runner=SerialRunner(), work_dir=tmp_path
    )
    assert [r["method"] for r in rows] == ["quick", "random"]
    table = search_quality.with_medians(rows)
    assert len(table) == 6 and table[2]["seed"] == "median"
    path = search_quality.write_csv(table, tmp_path / "q.csv")
    assert path.read_text().splitlines()[0].startswith("mode,method,seed,pop,gens,first_feasible_gen")
    assert "hypervolume" in search_quality.format_table(table)


def test_a_method_may_change_a_presets_settings():
    import pytest

    from gripperopt import ConfigError, make_config

    assert search_quality.parse_method("quick") == ("quick", {})
    preset, settings = search_quality.parse_method("quick+decision_crowding=1+selection=tournament+pm_eta=10.5")
    assert preset == "quick" and settings == {"decision_crowding": 1, "selection": "tournament", "pm_eta": 10.5}
    cfg = make_config(mode="fixed", preset=preset, algorithm=settings)
    assert cfg.algorithm.decision_crowding == 1.0 and cfg.algorithm.selection == "tournament"
    assert cfg.algorithm.stiffness_base == 1000.0  # the rest is the preset's
    with pytest.raises(ValueError, match="is not SETTING=VALUE"):
        search_quality.parse_method("quick+decision_crowding")
    with pytest.raises(ConfigError, match="decision_crowding = -2 is not allowed"):
        make_config(
            mode="fixed", preset="quick", algorithm=search_quality.parse_method("quick+decision_crowding=-2")[1]
        )


def test_a_bad_method_is_refused_before_any_run(tmp_path):
    import pytest

    from gripperopt import ConfigError

    class _NoRuns:
        def evaluate(self, *a, **k):
            raise AssertionError("no design may be evaluated before every method is checked")

    with pytest.raises(ConfigError, match="algorithm.x is not a known setting"):
        search_quality.search_quality(
            "fixed", pop=6, gens=1, seeds=[1], methods=["random", "quick+x=1"], runner=_NoRuns(), work_dir=tmp_path
        )
