"""Uniqueness checks for the survivors only (``unique_check = "survivors"``).

A grasp's uniqueness check (grasp.py, step 4: the answer settled again from the open hand and
from the object moved down and up) is ~38 % of an evaluation in a run's generations, and ~70 %
of the children a generation makes never enter the population (measured, docs/optimisation.md).
With this setting the children are evaluated with the check put off (``evaluate(...,
defer_unique=True)``: their rows are pending), and :class:`CheckSurvivors` wraps the survival:
it chooses the survivors, runs the checks of the pending ones among them (through the run's
runner, like any evaluation), and, when a check fails (the member is then infeasible, as it
would have been at once), chooses again from the corrected population, until every survivor is
checked. So every member of every population, every best design and every Pareto design has the
same numbers as with the checks run at once (bit for bit: ``GraspSimulator.check_deferred``);
the children that never survived are recorded with ``checked`` false. The search itself is not
the same as with ``unique_check = "all"``: an unchecked child that would have failed its check
still took part in the ranking it lost.
"""

from __future__ import annotations

import math

from ..sim.grasp import NOT_UNIQUE
from ..sim.numerics import Numerics
from ..sim.task import Task
from .problem import PENDING
from .record import constraint_column


def pending(member) -> bool:
    """True if a population member's row still has deferred checks."""
    row = member.get("row")
    return isinstance(row, dict) and PENDING in row


class CheckSurvivors:
    """A survival that checks what it keeps: wraps the run's survival (its settings and state,
    e.g. the epsilon schedule's ``eps0``, are read and written through to it)."""

    def __init__(self, inner):
        object.__setattr__(self, "inner", inner)

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def __setattr__(self, name, value):
        setattr(self.inner, name, value)

    def do(self, problem, pop, *args, **kwargs):
        while True:
            survivors = self.inner.do(problem, pop, *args, **kwargs)
            todo = [ind for ind in survivors if pending(ind)]
            algorithm = kwargs.get("algorithm")
            generation = algorithm.n_iter - 1 if algorithm is not None and algorithm.n_iter else -1
            if not todo or not problem.check_members(todo, generation=generation):
                return survivors  # all checked, or every check passed: the same choice stands


def as_evaluated(row: dict, *, numerics: Numerics, task: Task) -> dict:
    """A stored row of a run with deferred checks as its evaluation first gave it, before any
    check (for rebuilding the run's state from its Parquet files): a grasp whose stored reason is a
    failed uniqueness check (``NOT_UNIQUE``) was found, so it is put back as found (its objective,
    its ``norm`` constraint, the row's ``feasible``); every row whose grasps reached the check is
    pending, with the stored row as what its check gives (``_StoredRows.check``)."""
    failed = [o for o in task.names if not row[f"{o}_feasible"] and str(row[f"{o}_reason"]).startswith(NOT_UNIQUE)]
    reached = failed or [o for o in task.names if row[f"{o}_feasible"]]
    if not reached:
        return row
    r = dict(row)
    for o in failed:
        spec = task.grasp(o)
        r[f"{o}_feasible"], r[f"{o}_reason"] = True, ""
        r[constraint_column(f"{o}.norm")] = abs(row[f"{o}_norm"] - spec.force_target) - numerics.force_tol
    for f, name, kind in task.objectives:
        if name in failed:
            r[f] = row[f"{name}_F_A"] if kind == "F_A" else row[f"{name}_std"]
    if failed:
        others = [c for c in task.constraint_names if not c.endswith(".norm")]
        r["feasible"] = all(r[f"{o}_feasible"] for o in task.names) and all(
            not (r[constraint_column(c)] > 0) for c in others
        )
        r["cv"] = float(
            sum(
                max(0.0, r[constraint_column(c)])
                for c in task.constraint_names
                if math.isfinite(r[constraint_column(c)])
            )
        )
    r[PENDING] = ("stored", row)
    return r
