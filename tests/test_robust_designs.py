"""The robust-design study option: the feasible share under perturbation as a constraint or
objective of a run ([robustness] table, --robust-samples)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import gripperopt as g

POP, GENS, SEED = 8, 2, 3


def cli(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as e:
        g.cli.main(list(args))
    out = capsys.readouterr()
    return e.value.code, out.out, out.err


def contents(run: Path) -> dict:
    """Every Parquet file of a run without the timing column."""
    return {
        str(f.relative_to(run)): repr(pq.read_table(f).drop_columns(["eval_time_s"]).to_pydict())
        for f in sorted(run.rglob("*.parquet"))
    }


def config_toml(run: Path) -> dict:
    d = tomllib.loads((run / "config.toml").read_text())
    d.pop("created")
    return d


def tiny(tmp_path: Path, name: str, robustness=None, n_gen: int = GENS) -> Path:
    cfg = g.make_config(mode="fixed", pop_size=POP, n_gen=n_gen, seed=SEED, robustness=robustness)
    return g.run_optimization(cfg, tmp_path / name, runner=g.SerialRunner(), progress=False)


def test_the_option_off_leaves_a_run_identical_to_one_without_it(tmp_path):
    plain = tiny(tmp_path, "plain")
    off = tiny(tmp_path, "off", {"samples": 0, "use": "objective", "min_share": 0.9})
    assert contents(off) == contents(plain)
    assert config_toml(off) == config_toml(plain) and "robustness" not in config_toml(off)
    assert "robust_share" not in pq.read_table(off / "evaluations" / "gen_00000.parquet").column_names


def test_a_tiny_robust_run_records_the_share_and_constraint_and_a_seed_twice_is_identical(tmp_path):
    run = tiny(tmp_path, "a", {"samples": 2})
    table = config_toml(run)["robustness"]
    assert table == {
        "samples": 2,
        "use": "constraint",
        "min_share": 0.5,
        "stiffness_rel": 0.1,
        "size_mm": 1.0,
        "force_n": 0.1,
    }
    assert g.config_from_run(run).robust.samples == 2
    ev = g.read_evaluations(run).to_pydict()
    assert len(ev["robust_share"]) == POP * GENS and "f_robust" not in ev
    for share, gr, feas, cv in zip(ev["robust_share"], ev["g_robust"], ev["feasible"], ev["cv"]):
        if math.isnan(share):  # not perturbed: counted as share 0, so infeasible by min_share
            assert gr == 0.5 and not feas and cv >= 0.5
        else:
            assert gr == pytest.approx(0.5 - share) and feas == (share >= 0.5)
    assert contents(tiny(tmp_path, "b", {"samples": 2})) == contents(run)
    # interrupted after generation 1 and resumed: identical to the uninterrupted run
    short = tiny(tmp_path, "c", {"samples": 2}, n_gen=1)
    g.extend(short, GENS)
    g.resume(short, runner=g.SerialRunner(), progress=False)
    assert contents(short) == contents(run)
    obj = tiny(tmp_path, "d", {"samples": 2, "use": "objective"})
    assert config_toml(obj)["robustness"]["use"] == "objective"
    ev = g.read_evaluations(obj).to_pydict()
    assert "g_robust" not in ev and all(f == 1.0 for f, s in zip(ev["f_robust"], ev["robust_share"]) if math.isnan(s))
    md = g.build_report([obj], tmp_path / "report", render=False).md_path.read_text()
    assert "| robust designs | objective f_robust = 1 - feasible share, 2 perturbations" in md
    prepared = g.optimize.prepare_run(
        g.make_config(mode="fixed", robustness={"samples": 2}), tmp_path / "p", runner_name="serial"
    )
    assert {"robust_share", "g_robust"} <= set(g.read_evaluations(prepared).column_names)  # none yet: the schema


def test_a_nominally_feasible_design_is_perturbed_seeded_by_its_vector_in_any_order():
    designs = [d for d in g.feasible_designs() if d.mode == "fixed"][:2] + g.random_designs(1, "fixed", seed=11)
    X = np.array([g.design_to_vector(d) for d in designs])
    robust = g.make_config(mode="fixed", seed=SEED, robustness={"samples": 3}).robust
    rows = g.problem.evaluate_rows(X, "fixed", robust=robust)
    nominal = g.problem.evaluate_rows(X, "fixed")
    assert [r["feasible"] for r in nominal] == [True, True, False]
    for d, x, r, n in zip(designs[:2], X, rows, nominal):
        # the share is the robustness command's, at the design's own seed
        res = g.robustness(d, samples=3, seed=g.robust.design_seed(x, SEED), perturbation=robust.perturbation)
        assert r["robust_share"] == res.feasible_share
        assert r["g_robust"] == pytest.approx(0.5 - res.feasible_share)
        assert r["feasible"] == (res.feasible_share >= 0.5)
        assert r["cv"] == pytest.approx(n["cv"] + max(0.0, 0.5 - res.feasible_share))
    assert math.isnan(rows[2]["robust_share"]) and rows[2]["g_robust"] == 0.5
    strip = lambda rs: [repr({k: v for k, v in r.items() if k != "eval_time_s"}) for r in rs]  # noqa: E731
    assert strip(g.problem.evaluate_rows(X[::-1], "fixed", robust=robust)) == strip(rows)[::-1]
    assert g.robust.design_seed(X[0], SEED) != g.robust.design_seed(X[0], SEED + 1)
    with g.LocalPoolRunner(2) as pool:  # another process, another chunking: the same rows
        assert strip(pool.evaluate(X, "fixed", robust=robust)) == strip(rows)
    F, G = g.problem.rows_to_FG(rows, None, robust)
    assert F.shape == (3, 4) and G.shape == (3, len(g.CONSTRAINTS) + 1) and G[2, -1] == 0.5
    obj = g.make_config(mode="fixed", seed=SEED, robustness={"samples": 3, "use": "objective"}).robust
    F, G = g.problem.rows_to_FG(g.problem.evaluate_rows(X[:1], "fixed", robust=obj), None, obj)
    assert (
        F.shape == (1, 5)
        and G.shape == (1, len(g.CONSTRAINTS))
        and F[0, -1] == pytest.approx(1 - rows[0]["robust_share"])
    )


@pytest.mark.parametrize(
    "args, expected",
    [
        (
            ["optimize", "--mode", "fixed", "--robust-samples", "-1"],
            "--robust-samples (robustness.samples) = -1 is not allowed",
        ),
        (["study", "--robust-samples", "1001"], "--robust-samples (robustness.samples) = 1001 is not allowed"),
        (["optimize", "--config", "{f}"], "robustness.use = 'both' is not known; allowed: constraint, objective"),
    ],
)
def test_bad_values_get_one_line_and_exit_2(capsys, tmp_path, args, expected):
    f = tmp_path / "run.toml"
    f.write_text('mode = "fixed"\n[robustness]\nsamples = 2\nuse = "both"\n')
    rc, _, err = cli(capsys, *[a.format(f=f) for a in args], "--out", str(tmp_path / "o"))
    assert rc == 2 and expected in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "table, expected",
    [
        ({"min_share": 1.5}, "robustness.min_share = 1.5 is not allowed; it must be a number in [0, 1]"),
        ({"size_mm": 11}, "robustness.size_mm = 11 is not allowed; it must be a number in [0, 10]"),
        ({"samples": 2.5}, "robustness.samples = 2.5 is not allowed"),
        ({"sample": 2}, "robustness.sample is not a known setting; allowed: samples, use, min_share"),
    ],
)
def test_a_bad_robustness_table_is_a_config_error_naming_the_field(table, expected):
    with pytest.raises(g.ConfigError) as e:
        g.make_config(mode="fixed", robustness=table)
    assert expected in str(e.value) and "\n" not in str(e.value)
