"""The best-design rule of the paper (Section III-A), defined once, for any task.

Among the feasible designs with finite objectives whose every σ objective (the paper: f3, f4) is
below the σ limit ``std_limit`` (a setting, default :data:`STD_LIMIT_N` = the paper's value), the
one with the least sum of the F_A objectives (the paper: f1 + f2; with weights, the least weighted
sum). Its fallback: when no design meets the σ limit, the feasible design with the least sum,
marked as not chosen by the rule.

Everything that selects asks this module: the record (``record.best_row`` is this
:func:`best_row`), the progress line (``optimize.progress_state``), the report's best members
(``report/summary.py``), the explorer's ``pick`` and its page (``RULE_JS`` does the same steps in
JavaScript; a test holds the two to the same answers) and ``search_quality.score``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..sim.task import Task, paper_task

STD_LIMIT_N = 0.3  # N, paper Section III-A: every σ objective (f3, f4) below it; the rule's default setting

_PAPER = paper_task()


def _task(task: Task | None) -> Task:
    return task if task is not None else _PAPER


def _objectives(F: np.ndarray, task: Task) -> np.ndarray:
    return np.asarray(F, dtype=float).reshape(-1, len(task.objective_names))


def feasible_rows(F: np.ndarray, feasible: np.ndarray, task: Task | None = None) -> np.ndarray:
    """The rows the rule may choose from, shape (n,): feasible, with every objective finite."""
    F = _objectives(F, _task(task))
    return np.asarray(feasible, dtype=bool) & np.all(np.isfinite(F), axis=1)


def meets_rule(
    F: np.ndarray, feasible: np.ndarray, *, std_limit: float = STD_LIMIT_N, task: Task | None = None
) -> np.ndarray:
    """The rows that meet the rule's σ limit, shape (n,): feasible, finite, and every σ objective of
    the task < ``std_limit`` (N)."""
    task = _task(task)
    F = _objectives(F, task)
    ok = feasible_rows(F, feasible, task)
    for f in task.objectives_of("sigma"):
        ok &= F[:, task.objective_names.index(f)] < std_limit
    return ok


def best_row(
    F: np.ndarray,
    feasible: np.ndarray,
    *,
    std_limit: float = STD_LIMIT_N,
    fallback: bool = True,
    task: Task | None = None,
    weights: Sequence[float] | None = None,
) -> tuple[int, bool] | None:
    """The paper's best design (Section III-A): among the rows of :func:`meets_rule` the one with the
    smallest sum of the F_A objectives (the paper: f1 + f2; with ``weights``, one per F_A objective
    in order, the smallest weighted sum, see :func:`force_sum`).

    ``F`` has shape (n, K) (the task's f1..fK), ``feasible`` (n,). Returns ``(row, by_rule)``:
    when no row meets the σ limits and ``fallback`` is true, the feasible row with the
    smallest sum with ``by_rule=False``; None when there is no such row. Of equal sums the
    first row wins. (The explorer page runs this rule in JavaScript, ``report/explorer.py``
    ``RULE_JS``, step for step; a test holds the two to the same answers.)
    """
    task = _task(task)
    F = _objectives(F, task)
    feas = feasible_rows(F, feasible, task)
    ok = meets_rule(F, feasible, std_limit=std_limit, task=task)
    by_rule = bool(ok.any())
    pool = ok if by_rule else (feas if fallback else ok)
    if not pool.any():
        return None
    total = np.where(pool, force_sum(F, task, weights), np.inf)
    return int(np.argmin(total)), by_rule


def force_sum(F: np.ndarray, task: Task | None = None, weights: Sequence[float] | None = None) -> np.ndarray:
    """The sum of the F_A objectives (the paper's f1 + f2) of every row of ``F`` (n, K), shape (n,).
    With ``weights`` (one per F_A objective, in order): w1 * f1 + w2 * f2 + ..., added left to
    right (so that the explorer's JavaScript gets the same floating-point numbers)."""
    task = _task(task)
    names = task.objective_names
    cols = [names.index(f) for f in task.objectives_of("F_A")]
    F = _objectives(F, task)
    if weights is None:
        return F[:, cols].sum(axis=1) if cols else np.zeros(len(F))
    w = [float(v) for v in weights]
    if len(w) != len(cols):
        raise ValueError(f"{len(w)} weights for {len(cols)} F_A objectives ({', '.join(task.objectives_of('F_A'))})")
    total = np.zeros(len(F))
    for c, wc in zip(cols, w):
        total = total + wc * F[:, c]
    return total


def rule_text(task: Task | None = None, std_limit: float = STD_LIMIT_N) -> tuple[str, str]:
    """The rule's words for the task: ("f3 < L N and f4 < L N", "f1 + f2") with L = ``std_limit``."""
    task = _task(task)
    limits = " and ".join(f"{f} < {std_limit:g} N" for f in task.objectives_of("sigma")) or "no σ limit"
    return limits, " + ".join(task.objectives_of("F_A")) or "0"


__all__ = ["STD_LIMIT_N", "best_row", "feasible_rows", "force_sum", "meets_rule", "rule_text"]
