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

from .problem import PENDING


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
            if not todo or not problem.check_members(todo):
                return survivors  # all checked, or every check passed: the same choice stands
