"""deferred_checks without a simulation (issue 34: the mutation score's survivors): a stored row
put back as its evaluation first gave it (``as_evaluated``) on hand-made rows of the paper task,
each number written out by hand from docs/model.md's definitions; CheckSurvivors' settings
written through to the survival it wraps and the generation it tells the checks."""

from __future__ import annotations

import math

import pytest

import gripperopt as g

deferred_checks, PENDING, NOT_UNIQUE = g.deferred_checks, g.problem.PENDING, g.deferred_checks.NOT_UNIQUE
Numerics, paper_task = g.Numerics, g.paper_task

TASK = paper_task()  # grasps box, cylinder; f1, f2 their F_A, f3, f4 their sigma; target |F| 2 N
NUMERICS = Numerics()  # force_tol 0.002 N
CONSTRAINTS = ("L_F", "box_FL2", "box_FL3", "cylinder_FL2", "cylinder_FL3", "cylinder_F0", "box_norm")
CONSTRAINTS += ("cylinder_norm", "bounds")


def _row(**over) -> dict:
    """A stored row: the cylinder found and feasible; the box failed its uniqueness check (its
    objectives and norm constraint then NaN, as a failed grasp's are), every other constraint met."""
    row = {
        "cylinder_feasible": True,
        "cylinder_reason": "",
        "cylinder_norm": 2.001,
        "cylinder_F_A": 7.25,
        "cylinder_std": 0.11,
        "box_feasible": False,
        "box_reason": f"{NOT_UNIQUE} settled state (dq 0.3 rad)",
        "box_norm": 2.5,
        "box_F_A": 12.5,
        "box_std": 0.2,
        "f1": math.nan,
        "f2": 7.25,
        "f3": math.nan,
        "f4": 0.11,
        "feasible": False,
        "cv": math.nan,
        **{f"g_{c}": -1.0 for c in CONSTRAINTS},
        "g_box_norm": math.nan,
        "g_cylinder_norm": -0.001,
    }
    row.update(over)
    return row


def test_a_failed_uniqueness_check_is_put_back_as_found():
    row = _row()
    before = dict(row)
    r = deferred_checks.as_evaluated(row, numerics=NUMERICS, task=TASK)
    assert row.keys() == before.keys() and all(row[k] is before[k] for k in row), "the stored row is not changed"
    assert (r["box_feasible"], r["box_reason"]) == (True, ""), (r["box_feasible"], r["box_reason"])
    # the norm constraint ||F| - 2 N| - 0.002 N of the stored |F| = 2.5 N: 0.498 N
    assert r["g_box_norm"] == pytest.approx(0.498, abs=1e-12), f"g_box_norm: got {r['g_box_norm']}, expected 0.498 N"
    assert (r["f1"], r["f3"]) == (12.5, 0.2), f"the box's F_A and sigma as found: got f1 {r['f1']}, f3 {r['f3']}"
    assert (r["f2"], r["f4"]) == (7.25, 0.11), "the cylinder's objectives are kept"
    # feasible: every grasp found and every constraint but the norms met (the norms are the search's to meet)
    assert r["feasible"] is True, r["feasible"]
    assert r["cv"] == pytest.approx(0.498, abs=1e-12), f"cv: got {r['cv']}, expected the box's norm excess 0.498"
    assert r[PENDING] == ("stored", row) and r[PENDING][1] is row


def test_a_met_constraint_at_exactly_zero_keeps_it_feasible_and_a_violated_one_does_not():
    at_zero = deferred_checks.as_evaluated(_row(g_L_F=0.0), numerics=NUMERICS, task=TASK)
    assert at_zero["feasible"] is True and at_zero["cv"] == pytest.approx(0.498, abs=1e-12), (at_zero["cv"],)
    over = deferred_checks.as_evaluated(_row(g_L_F=0.25, g_bounds=0.5), numerics=NUMERICS, task=TASK)
    assert over["feasible"] is False, "a design 0.25 over the finger-length limit is infeasible"
    assert over["cv"] == pytest.approx(0.498 + 0.25 + 0.5, abs=1e-12), f"cv: got {over['cv']}, expected 1.248"


def test_a_row_whose_other_grasp_failed_otherwise_is_found_but_not_feasible():
    r = deferred_checks.as_evaluated(
        _row(cylinder_feasible=False, cylinder_reason="object ejected", f2=math.nan, f4=math.nan),
        numerics=NUMERICS,
        task=TASK,
    )
    assert r["box_feasible"] is True and r["f1"] == 12.5, "the box's failed check is undone"
    assert r["cylinder_feasible"] is False and r["cylinder_reason"] == "object ejected", "the cylinder's failure stays"
    assert math.isnan(r["f2"]) and math.isnan(r["f4"]), (r["f2"], r["f4"])
    assert r["feasible"] is False and PENDING in r


def test_rows_that_never_reached_the_check_come_back_as_they_are_and_checked_rows_are_pending():
    never = _row(box_reason="object ejected", cylinder_feasible=False, cylinder_reason="simulation unstable")
    assert deferred_checks.as_evaluated(never, numerics=NUMERICS, task=TASK) is never and PENDING not in never
    ok = _row(box_feasible=True, box_reason="", f1=12.5, f3=0.2, g_box_norm=-0.001, feasible=True, cv=0.0)
    r = deferred_checks.as_evaluated(ok, numerics=NUMERICS, task=TASK)
    assert {k: v for k, v in r.items() if k != PENDING} == ok and r[PENDING] == ("stored", ok)


def test_check_survivors_writes_settings_through_and_tells_the_checks_the_generation():
    class Inner:
        eps0 = None

        def do(self, problem, pop, *args, **kwargs):
            return pop

    class Member:
        def get(self, key):
            return {PENDING: ("fixed", {})}

    class Problem:
        def __init__(self):
            self.generations = []

        def check_members(self, members, *, generation):
            self.generations.append(generation)
            return 0  # every check passed

    inner = Inner()
    wrapped = deferred_checks.CheckSurvivors(inner)
    wrapped.eps0 = 0.25  # a checkpoint's restore sets the survival's state on the wrapper
    assert inner.eps0 == 0.25 and wrapped.eps0 == 0.25, f"inner eps0 {inner.eps0}"

    class Algorithm:
        n_iter = 3  # pymoo's count while generation 2 is made (1 for the initial population)

    p = Problem()
    for algorithm in (Algorithm(), None):
        kwargs = {} if algorithm is None else {"algorithm": algorithm}
        members = [Member()]
        assert wrapped.do(p, members, **kwargs) is members, "every check passed: the same choice stands"
    assert p.generations == [2, -1], f"generations told to the checks: got {p.generations}, expected [2, -1]"
