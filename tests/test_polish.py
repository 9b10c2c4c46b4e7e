"""The local polish after the NSGA-II generations (opt/polish.py): CMA-ES from the rule's pick,
its steps stored as the generations after n_gen, deterministic, resumable after a Ctrl-C or a lost
checkpoint, never worse than the generations' best, refused by ``extend`` once started, and run by
``gripperopt study``."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from gripperopt import (
    LocalPoolRunner,
    SerialRunner,
    best_member,
    make_config,
    read_run,
    resume,
    run_optimization,
    store,
)

POP, GENS, SEED, POLISH, POLISH_POP = 8, 2, 5, 18, 6  # 2 generations of 8, then 3 polish steps of 6
STEPS = -(-POLISH // POLISH_POP)
CLI = [sys.executable, "-m", "gripperopt"]


def config(**alg):
    """The tests' run: fixed, POP x GENS from the shipped feasible designs, then the polish."""
    return make_config(
        mode="fixed",
        pop_size=POP,
        n_gen=GENS,
        seed=SEED,
        algorithm={
            "initial_population": "feasible-designs",
            "polish_evaluations": POLISH,
            "polish_popsize": POLISH_POP,
            **alg,
        },
    )


def contents(run: Path) -> dict:
    """Every Parquet file of a run but the timing column, the Pareto designs and the best design."""
    out = {
        str(f.relative_to(run)): pq.read_table(f).drop_columns(["eval_time_s"]).to_pydict()
        for f in sorted(run.rglob("*.parquet"))
    }
    out.update({str(f.relative_to(run)): f.read_text() for f in sorted((run / "pareto").glob("design_*.json"))})
    r = read_run(run)
    b = best_member(r.last_population(), r.mode)
    out["best"] = None if b is None else (b.row, b.by_rule, b.objectives)
    return out


def assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        assert repr(a[k]) == repr(b[k]), k  # repr: NaN == NaN


def best_sum(rows) -> float:
    feas = [r for r in rows if r["feasible"]]
    return min(r["f1"] + r["f2"] for r in feas)


class CountingRunner(SerialRunner):
    def __init__(self):
        super().__init__()
        self.generations: list[int] = []

    def evaluate(self, vectors, mode, *, generation=-1, **kw):
        self.generations.append(generation)
        return super().evaluate(vectors, mode, generation=generation, **kw)


def stop_after(monkeypatch, gen: int, cfg, run: Path) -> None:
    """Runs ``cfg`` into ``run`` and stops it with Ctrl-C once generation ``gen`` is stored."""
    from gripperopt import Interrupted, optimize

    with monkeypatch.context() as m:
        m.setattr(
            optimize, "_progress", lambda g, *a, **k: (_ for _ in ()).throw(KeyboardInterrupt) if g == gen else None
        )
        with pytest.raises(Interrupted) as e:
            run_optimization(cfg, run, runner=SerialRunner())
    assert e.value.done == gen + 1


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    run = tmp_path_factory.mktemp("polish") / "run"
    run_optimization(config(), run, runner=SerialRunner(), progress=False)
    return run


def test_the_polish_steps_are_stored_as_the_generations_after_n_gen(full):
    st = store.read_status(full)
    assert (st.generations_done, st.n_gen, st.finished, st.evaluations) == (
        GENS + STEPS,
        GENS + STEPS,
        True,
        GENS * POP + STEPS * POLISH_POP,
    )
    for g in range(GENS, GENS + STEPS):
        ev = pq.read_table(store.gen_file(full, "evaluations", g))
        assert ev.num_rows == POLISH_POP and set(ev.column("generation").to_pylist()) == {g}
        assert pq.read_table(store.gen_file(full, "population", g)).num_rows == POP
    assert read_run(full).last_generation == GENS + STEPS - 1
    pick = best_member(read_run(full).population[GENS - 1], "fixed").row  # the rule's pick of the last generation
    assert f"polish: CMA-ES from member {pick} of generation {GENS - 1} " in (full / "log.txt").read_text()
    assert "and 3 of 3 polish steps complete (finished)" in store.open_run(full).summary()
    cfg = (full / "config.toml").read_text()
    assert f"polish_evaluations = {POLISH}" in cfg and f"polish_popsize = {POLISH_POP}" in cfg


def test_the_polish_is_deterministic(full, tmp_path):
    """The same run again, on a pool of 2 this time: the same rows but eval_time_s."""
    with LocalPoolRunner(2) as runner:
        run_optimization(config(), tmp_path / "again", runner=runner, progress=False)
    assert_same(contents(full), contents(tmp_path / "again"))


def test_the_polish_never_makes_the_best_worse(full):
    """Known answer: the final population's best f1 + f2 is at most the last generation's, and the
    polish's best evaluation is in it (the survival keeps the rule's pick)."""
    r = read_run(full)
    last_ga = best_sum(store.population_rows(full, GENS - 1))
    final = best_sum(store.population_rows(full, GENS + STEPS - 1))
    polished = [row for g in range(GENS, GENS + STEPS) for row in store.gen_rows(full, "evaluations", g)]
    assert final <= last_ga
    assert final == min(last_ga, best_sum(polished) if any(p["feasible"] for p in polished) else np.inf)
    b = best_member(r.last_population(), r.mode)
    assert b.objectives["f1"] + b.objectives["f2"] == pytest.approx(final)


def test_a_run_stopped_during_the_polish_resumes_to_the_same_result(full, tmp_path, monkeypatch):
    """Ctrl-C after polish step 1 of 3: the resume replays step 1 from its stored evaluations
    (evaluating only steps 2 and 3) and ends identical; so does one whose checkpoint is gone (its
    generations and polish steps rebuilt from the Parquet files)."""
    run = tmp_path / "run"
    stop_after(monkeypatch, GENS, config(), run)
    assert store.read_status(run).generations_done == GENS + 1
    lost = tmp_path / "lost"
    shutil.copytree(run, lost)
    (lost / store.CHECKPOINT).unlink()
    for folder in (run, lost):
        counting = CountingRunner()
        resume(folder, runner=counting, progress=False)
        assert counting.generations == list(range(GENS + 1, GENS + STEPS)), counting.generations
        assert_same(contents(full), contents(folder))
    assert f"resumed after polish step 1 of {STEPS}" in (run / "log.txt").read_text()


def test_a_polish_whose_stored_evaluations_differ_is_refused_in_one_line(tmp_path, monkeypatch):
    run = tmp_path / "run"
    stop_after(monkeypatch, GENS, config(), run)
    f = store.gen_file(run, "evaluations", GENS)
    t = pq.read_table(f)
    col = t.column_names.index("L1")
    pq.write_table(t.set_column(col, "L1", [[v + 1e-3 for v in t.column("L1").to_pylist()]]), f)
    with pytest.raises(store.RunError) as e:
        resume(run, runner=SerialRunner(), progress=False)
    assert "polish" in str(e.value) and "\n" not in str(e.value)


def test_extend_is_refused_once_the_polish_has_started(full, tmp_path):
    from gripperopt import extend

    with pytest.raises(Exception) as e:
        extend(full, GENS + 5)
    assert str(e.value).splitlines() == [
        f"n_gen = {GENS + 5} is not allowed for the run '{full}': its polish has "
        f"started (after generation {GENS - 1}); allowed: extend a run before its "
        f"polish starts"
    ]


@pytest.mark.parametrize(
    "bad, msg",
    [
        ({"polish_evaluations": -1}, "polish_evaluations = -1 is not allowed; it must be an integer >= 0"),
        ({"polish_evaluations": 1.5}, "polish_evaluations = 1.5 is not allowed; it must be an integer >= 0"),
        ({"polish_sigma": 0.0}, "polish_sigma = 0.0 is not allowed; it must be a number in [1e-06, 1]"),
        ({"polish_sigma": "big"}, "polish_sigma = 'big' is not allowed; it must be a number in [1e-06, 1]"),
        (
            {"polish_popsize": 1},
            "polish_popsize = 1 is not allowed; it must be 0 (CMA-ES's default) or an integer >= 2",
        ),
        ({"polish_restarts": -2}, "polish_restarts = -2 is not allowed; it must be an integer >= 0"),
        (
            {"polish_evaluations": 12, "polish_popsize": 6, "polish_restarts": 2},
            "polish_restarts = 2 is not allowed for polish_evaluations = 12; it must leave every leg one step at least",
        ),
    ],
)
def test_a_bad_polish_setting_is_one_line_naming_it(bad, msg):
    from gripperopt import ConfigError

    with pytest.raises(ConfigError) as e:
        make_config(mode="fixed", algorithm=bad)
    assert str(e.value).splitlines() == [msg]


def test_with_the_polish_off_config_toml_has_no_polish_settings():
    """Off (every preset's default): config.toml's [algorithm] table (AlgorithmSettings.to_dict) is
    what it was before the settings existed."""
    for name in ("paper", "epsilon", "epsilon-cp4", "epsilon-cp4-log-stiffness", "quick"):
        cfg = make_config(mode="fixed", preset=name)
        assert cfg.algorithm.polish_evaluations == 0, name
        assert not [k for k in cfg.algorithm.to_dict() if k.startswith("polish")], name
    assert "polish_sigma" in make_config(mode="fixed", algorithm={"polish_evaluations": 5}).algorithm.to_dict()


def test_polish_0_on_a_preset_that_polishes_is_kept_in_the_run_folder(tmp_path):
    """`--search standard --polish 0` (a run file's polish_evaluations = 0): config.toml says 0 and
    reads back as 0. It used to leave the polish settings out, so the run, which reads its config
    back from the folder, polished with the preset's 4,000 evaluations."""
    from gripperopt import config_from_run, optimize

    cfg = make_config(mode="fixed", preset="standard", pop_size=6, n_gen=2, algorithm={"polish_evaluations": 0})
    assert cfg.algorithm.polish_evaluations == 0
    optimize.prepare_run(cfg, tmp_path / "r", runner_name="serial")
    back = config_from_run(tmp_path / "r")
    assert back.algorithm.polish_evaluations == 0, "the run folder reads back with the preset's polish"
    assert back.algorithm == cfg.algorithm
    on = make_config(mode="fixed", preset="standard", pop_size=6, n_gen=2)
    optimize.prepare_run(on, tmp_path / "s", runner_name="serial")
    assert config_from_run(tmp_path / "s").algorithm == on.algorithm and on.algorithm.polish_evaluations == 4000


def test_a_tiny_study_with_the_polish_and_its_report(tmp_path):
    """`gripperopt study --polish N` on a tiny budget: both runs polished, the report written, the
    progress lines name the polish steps; `optimize --resume` on the finished study says so."""
    out = tmp_path / "study"
    r = subprocess.run(
        CLI
        + [
            "study",
            "--out",
            str(out),
            "--pop",
            "6",
            "--gens",
            "2",
            "--polish",
            "8",
            "--seed",
            "3",
            "--workers",
            "1",
            "--no-render",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "polish 1/" in r.stderr and (out / "report" / "report.html").is_file(), r.stderr[-2000:]
    assert "CMA-ES from the rule&#x27;s pick, 8 evaluations after generation 1" in (
        out / "report" / "report.html"
    ).read_text().replace("'", "&#x27;")
    for mode in ("fixed", "variable"):
        st = store.read_status(out / mode)
        assert st.finished and st.generations_done > 2, st
        assert "polish_evaluations = 8" in (out / mode / "config.toml").read_text()
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(out / "fixed"), "--workers", "1", "--quiet"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "already finished" in r.stdout, (r.stdout, r.stderr)
    r = subprocess.run(
        CLI + ["study", "--out", str(out), "--polish", "9", "--workers", "1", "--no-render"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "--polish = 9 differs" in r.stderr, r.stderr
