"""unique_check = "survivors": the uniqueness check put off and run only for the survivors.

Known answers: a check run later, in another order or another process, gives exactly what the
check run at once gives (every field of the grasp, its step and forward counts, the row); a run
with the setting has only checked members in its populations and its best design evaluates to
the same numbers with `evaluate`; it resumes, with or without its checkpoint, to the same end.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import gripperopt
from gripperopt import SerialRunner, make_config, read_run, resume, run_optimization, store
from gripperopt import check_grasp, evaluate, grasp, grasp_to_dict
from gripperopt import problem

PENDING, check_rows, evaluate_rows = problem.PENDING, problem.check_rows, problem.evaluate_rows

from test_optimize_runs import CountingRunner, _full_and_stopped, assert_same, contents  # noqa: E402

# random_designs(60, "variable", seed=3): designs 17 (box) and 25 (cylinder) fail the check, 0-2 pass
DESIGNS = gripperopt.random_designs(60, "variable", seed=3)
FAILING = {17: "box", 25: "cylinder"}


def _fields(g):
    return grasp_to_dict(g), g.steps, g.forwards


@pytest.mark.parametrize("index", [0, 1, 2, 17, 25])
def test_a_deferred_check_gives_the_result_of_the_check_at_once(index):
    """Both grasps: the search's answer with the check put off, then the check run after other
    designs have been through the same compiled scene, equals solve() with the check at once in
    every field (F_A, forces, reason, violation, steps and forwards), passing or failing."""
    d = DESIGNS[index]
    deferred = {o: grasp(d, o, defer_unique=True) for o in ("box", "cylinder")}
    for other in DESIGNS[3:6]:  # the scenes' MjData now hold other designs' states
        evaluate(other)
    for o in ("box", "cylinder"):
        now = grasp(d, o)
        assert deferred[o].unchecked == (now.feasible or now.reason.startswith("more than one")), o
        later = check_grasp(d, o, deferred[o])
        assert not later.unchecked
        assert _fields(later) == _fields(now), (o, _fields(later), _fields(now))
    if index in FAILING:  # found by the search, then refused by the check
        o = FAILING[index]
        assert deferred[o].feasible
        assert check_grasp(d, o, deferred[o]).reason.startswith("more than one settled state")


def test_rows_checked_later_are_the_rows_evaluated_at_once():
    """evaluate_rows with the checks put off, then check_rows (in reverse order), equals
    evaluate_rows at once row for row but eval_time_s; pending rows say checked = False and
    carry their grasps only until checked."""
    X = np.array([gripperopt.design_to_vector(DESIGNS[i]) for i in (0, 1, 17, 25)])
    now = evaluate_rows(X, "variable")
    pending = evaluate_rows(X, "variable", defer_unique=True)
    assert [r["checked"] for r in pending] == [PENDING not in r for r in pending]
    assert sum(PENDING in r for r in pending) >= 3
    later = check_rows(pending[::-1])[::-1]
    for a, b in zip(now, later):
        assert PENDING not in b and b["checked"]
        for k in a:
            if k == "eval_time_s":
                continue
            same = a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
            assert same, (k, a[k], b[k])
    # a failed check changes the row: the grasp found by the search (17: box, 25: cylinder) is then infeasible
    assert (pending[2]["box_feasible"], now[2]["box_feasible"]) == (True, False)
    assert (pending[3]["cylinder_feasible"], now[3]["cylinder_feasible"]) == (True, False)
    assert pending[3]["f2"] == now[3]["cylinder_F_A"] and math.isnan(now[3]["f2"])


def _cfg(**kw):
    return make_config(
        mode="fixed",
        pop_size=8,
        n_gen=4,
        seed=5,
        algorithm={"initial_population": "feasible-designs", "unique_check": "survivors", **kw},
    )


def test_a_run_checks_every_member_it_keeps(tmp_path):
    """Every population member of every generation is checked, some evaluated children are not
    (they did not survive), and the best design's objectives are those evaluate() gives it."""
    run = run_optimization(_cfg(), tmp_path / "run", runner=SerialRunner(), progress=False)
    r = read_run(run)
    assert all(all(p["checked"]) for p in r.population.values())
    unchecked = sum(int((~e["checked"]).sum()) for e in r.evaluations.values())
    assert unchecked > 0, "expected children that never survived and were never checked"
    rows = store.population_rows(run, 3)
    best = min((x for x in rows if x["feasible"]), key=lambda x: x["f1"] + x["f2"])
    names = [p.name for p in gripperopt.parameters("fixed")]
    ev = evaluate(gripperopt.design_from_dict({"mode": "fixed", **{n: best[n] for n in names}}))
    assert (ev.objectives["f1"], ev.objectives["f2"]) == (best["f1"], best["f2"])


def test_a_run_with_deferred_checks_resumes_identical_with_and_without_its_checkpoint(tmp_path, monkeypatch):
    """Stopped after generation 2 of 4: resumed from the checkpoint, and from the Parquet files
    alone (the stored rows give back what the survival first saw and what each check gave), both
    end identical to the uninterrupted run and simulate only generations 2 and 3."""
    import shutil

    full, run = _full_and_stopped(tmp_path, monkeypatch, _cfg(), stop_after=1)
    bare = tmp_path / "bare"
    shutil.copytree(run, bare)
    resume(run, runner=SerialRunner(), progress=False)
    assert_same(contents(full), contents(run))
    (bare / store.CHECKPOINT).unlink()
    counting = CountingRunner()
    counting.check = SerialRunner().check
    resume(bare, runner=counting, progress=False)
    assert counting.generations == [2, 3]
    assert "its state rebuilt from the Parquet files" in (bare / "log.txt").read_text()
    assert_same(contents(full), contents(bare))


def test_an_unknown_unique_check_is_one_line():
    with pytest.raises(gripperopt.ConfigError) as e:
        make_config(mode="fixed", algorithm={"unique_check": "some"})
    assert str(e.value) == "unique_check = 'some' is not known; allowed: all, survivors"


def test_with_the_polish_every_kept_member_is_checked_and_a_stopped_run_resumes_identical(tmp_path, monkeypatch):
    """The polish's steps with deferred checks: every population row checked (the survivors and the
    rule's pick the polish keeps), and a run stopped after polish step 1 resumes, from its
    checkpoint and from the Parquet files alone, to the uninterrupted run's files."""
    import shutil

    import test_polish as tp

    cfg = tp.config(unique_check="survivors")
    full = run_optimization(cfg, tmp_path / "full", runner=SerialRunner(), progress=False)
    r = read_run(full)
    assert all(all(p["checked"]) for p in r.population.values())
    run = tmp_path / "run"
    tp.stop_after(monkeypatch, tp.GENS, cfg, run)
    lost = tmp_path / "lost"
    shutil.copytree(run, lost)
    (lost / store.CHECKPOINT).unlink()
    for folder in (run, lost):
        resume(folder, runner=SerialRunner(), progress=False)
        tp.assert_same(tp.contents(full), tp.contents(folder))
