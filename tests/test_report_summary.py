"""Run reading, the best-design rule, parameter statistics, reductions, tables."""

import numpy as np
import pytest

from report_fixtures import make_run, population_columns

from gripperopt import store  # noqa: E402
from gripperopt import summary, tables  # noqa: E402
from gripperopt import parameters  # noqa: E402


def hand_population():
    cols = population_columns("fixed", 5, 0, np.random.default_rng(1))
    cols["f1"] = np.array([10.0, 12.0, 14.0, 8.5, 8.0])
    cols["f2"] = np.array([10.0, 9.0, 5.0, 10.0, 1.0])
    cols["f3"] = np.array([0.2, 0.1, 0.29, 0.31, 0.1])  # member 3: lower f1+f2 than 0..2 but f3 >= 0.3
    cols["f4"] = np.array([0.1, 0.2, 0.1, 0.1, 0.1])
    cols["feasible"] = np.array([True, True, True, True, False])  # member 4: best sums but infeasible
    return cols


def test_best_rule_skips_high_std_and_infeasible():
    b = summary.best_member(hand_population(), "fixed")
    # sums: 20, 21, 19, 18.5 (f3 too high), 9 (infeasible) -> member 2
    assert b.row == 2 and b.by_rule
    assert b.objectives["f1"] == 14.0
    assert b.design["L0"] == hand_population()["L0"][2]


def test_best_rule_fallback_and_none():
    cols = hand_population()
    cols["f3"][:] = 0.5
    b = summary.best_member(cols, "fixed")
    assert not b.by_rule and b.row == 3  # least f1+f2 among feasible
    cols["feasible"][:] = False
    assert summary.best_member(cols, "fixed") is None


def test_parameter_stats_match_numpy(tmp_path):
    run = store.read_run(make_run(tmp_path, "variable"))
    pop = run.last_population()
    best = summary.best_member(pop, "variable")
    st = summary.parameter_stats(pop, "variable", best)
    for p in parameters("variable"):
        assert st[p.name]["mean"] == pytest.approx(np.mean(pop[p.name]))
        assert st[p.name]["std"] == pytest.approx(np.std(pop[p.name], ddof=0))
        assert st[p.name]["best"] == pop[p.name][best.row]
    tabs = tables.parameter_tables(st, "variable")
    header, rows = tabs["joints"]
    assert header[0] == "statistic" and "SE1 (N·m/rad)" in header and "SP3 (N·m/rad)" in header
    assert [r[0] for r in rows] == ["Average", "StdDev", "Best"]
    j = header.index("R2 (mm)")
    assert float(rows[0][j]) == pytest.approx(np.mean(pop["R2"]), abs=0.005)
    assert float(rows[1][j]) == pytest.approx(np.std(pop["R2"]), abs=0.005)
    csv = tables.to_csv(tabs["lengths"]).splitlines()
    assert csv[0].startswith("statistic,L0 (mm)") and len(csv) == 4
    assert tables.to_markdown(tabs["lengths"]).count("\n") == 5


def test_generation_stats_and_reductions(tmp_path):
    fixed = store.read_run(make_run(tmp_path, "fixed", seed=1))
    var = store.read_run(make_run(tmp_path, "variable", seed=2))
    st = summary.generation_stats(fixed.population)
    assert list(st["generation"]) == [0, 1, 2]
    c = fixed.population[1]
    assert st["cv_mean"][1] == pytest.approx(np.mean(c["cv"]))
    assert st["feasible_share"][1] == pytest.approx(np.mean(c["feasible"]))
    f = np.asarray(c["f2"])[np.asarray(c["feasible"])]
    if len(f):
        assert st["f2_median"][1] == pytest.approx(np.median(f))
    red = summary.reductions(fixed, var)
    m = red["mean f2 of the last population (N)"]
    pf, pv = fixed.last_population(), var.last_population()
    exp_f = np.mean(pf["f2"][pf["feasible"]])
    exp_v = np.mean(pv["f2"][pv["feasible"]])
    assert m["fixed"] == pytest.approx(exp_f) and m["variable"] == pytest.approx(exp_v)
    assert m["reduction_pct"] == pytest.approx(100 * (exp_f - exp_v) / exp_f)


def test_incomplete_run_and_not_a_run(tmp_path):
    run = store.read_run(make_run(tmp_path, "fixed", n_gen=5, done=2))
    assert not run.finished and run.last_generation == 1
    assert "incomplete" in run.progress_text() and "2 of 5" in run.progress_text()
    (tmp_path / "empty").mkdir()
    with pytest.raises(store.RunError, match="not a run folder"):
        store.read_run(tmp_path / "empty")
    with pytest.raises(store.RunError, match="does not exist"):
        store.read_run(tmp_path / "nope")


def test_files_beyond_status_are_ignored(tmp_path):
    p = make_run(tmp_path, "fixed", n_gen=5, done=2)
    import shutil

    shutil.copy(p / "population" / "gen_00001.parquet", p / "population" / "gen_00002.parquet")
    assert store.read_run(p).last_generation == 1
