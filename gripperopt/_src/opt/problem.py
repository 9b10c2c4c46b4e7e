"""The gripper design problem as a pymoo ``Problem``, evaluated a population at a time.

The optimiser's vector leaves out every parameter whose bounds are equal (today only
``W``, fixed at 15 mm by Table I): pymoo's SBX and PM divide by ``xu - xl`` and would
produce NaN for such a variable. :func:`full_vector` puts the fixed values back before a
:class:`~gripperopt._src.sim.design_space.Design` is made, so a stored design always has all
21 (fixed) or 24 (variable, the paper's task; 18 + 3 per grasp of another) parameters.

Stiffness on a log-like scale (``stiffness_base`` b > 1, the ``quick`` preset's 1000). The
optimiser may search every joint stiffness (unit N·m/rad, Table I's [0, 2]) as u in [0, 1] with
``S = lo + (hi - lo) (b^u - 1) / (b - 1)`` (:func:`stiffness_from_u`): the same bounds, 0 and 2
reachable, but half of u maps onto [0, 0.061] for b = 1000, where the good designs' stiffnesses
lie (docs/notebook/2026-12-15-log-stiffness.md). b = 1 (the paper, and every run from before the setting) searches
S itself. Only the problem knows: what it evaluates and records is always S.

How a population is evaluated is passed in: a *runner* (see ``runners.py``) maps a
``(n, n_full)`` array of full design vectors to ``n`` result rows (plain dicts, see
:func:`evaluate_rows`) in order. The problem turns rows into pymoo's ``F`` (n, K: the task's
objectives, 4 for the paper's) and ``G`` (n, the task's constraints); the robust-design option
(``robust.py``), when on, adds one objective or one constraint after them.

Penalties. A grasp that fails has NaN objectives (for example no ``F_A`` when the
object is ejected). NSGA-II's non-dominated sorting cannot order NaN, so every
non-finite objective is replaced by :data:`PENALTY` (1e4 N, far above any actuation
force the grasp search tries, 300 N). Such designs are always infeasible, and pymoo
ranks infeasible designs by their constraint violation first, so the penalty only
breaks ties between designs that are equally infeasible. A non-finite constraint value
is replaced by :data:`PENALTY` too. A design whose evaluation raised (which
``evaluate`` promises not to do, but a worker may still hit a bug) is infeasible with
every objective and constraint at :data:`PENALTY` and ``reason`` holding the error; the
run goes on.
"""

from __future__ import annotations

import os
import time
from typing import Any, Protocol, Sequence

import numpy as np
from pymoo.core.problem import Problem

from ..sim.design_space import bounds, design_from_vector, parameters
from ..sim.numerics import Numerics
from ..sim.task import Task, paper_task
from .record import (
    constraint_column,
    constraint_names,
    evaluation_fields,
    failed_row_fields,
    objective_columns,
    robust_fields,
)
from .robust import RobustSetting, feasible_share

PENALTY = 1.0e4  # N (objectives) and constraint units; see the module docstring


def free_mask(mode: str, task: Task | None = None) -> np.ndarray:
    """Boolean mask of shape (n_full,): True for parameters the optimiser varies."""
    lo, hi = bounds(mode, task)
    return hi > lo


def optimiser_bounds(mode: str, task: Task | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the optimiser's vector, each of shape (n_var,) (W and other fixed ones left out)."""
    lo, hi = bounds(mode, task)
    m = hi > lo
    return lo[m], hi[m]


def full_vector(X: np.ndarray, mode: str, task: Task | None = None) -> np.ndarray:
    """Optimiser vectors (n, n_var) -> full design vectors (n, n_full) with fixed values put back."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    lo, _ = bounds(mode, task)
    m = free_mask(mode, task)
    out = np.tile(lo, (X.shape[0], 1))
    out[:, m] = X
    return out


def stiffness_columns(mode: str, task: Task | None = None) -> np.ndarray:
    """Positions in the optimiser's vector (n_var,) of the joint stiffnesses (unit N·m/rad)."""
    free = [p for p, m in zip(parameters(mode, task), free_mask(mode, task)) if m]
    return np.array([i for i, p in enumerate(free) if p.unit == "N·m/rad"], dtype=int)


def stiffness_from_u(u: np.ndarray, lo: np.ndarray, hi: np.ndarray, base: float) -> np.ndarray:
    """u in [0, 1] -> stiffness ``lo + (hi - lo) (base^u - 1) / (base - 1)`` (base > 1)."""
    return lo + (hi - lo) * np.expm1(np.asarray(u, dtype=float) * np.log(base)) / np.expm1(np.log(base))


def u_from_stiffness(S: np.ndarray, lo: np.ndarray, hi: np.ndarray, base: float) -> np.ndarray:
    """The inverse of :func:`stiffness_from_u`."""
    return np.log1p((np.asarray(S, dtype=float) - lo) / (hi - lo) * np.expm1(np.log(base))) / np.log(base)


class Runner(Protocol):
    """Evaluates full design vectors; results in input order. See ``runners.py``."""

    def evaluate(
        self,
        vectors: np.ndarray,
        mode: str,
        *,
        generation: int = -1,
        numerics: Numerics | None = None,
        task: Task | None = None,
        robust: RobustSetting | None = None,
    ) -> list[dict]: ...

    def check(
        self, rows: list[dict], *, generation: int = -1, numerics: Numerics | None = None, task: Task | None = None
    ) -> list[dict]: ...


# --------------------------------------------------------------------------------------
# What a worker runs
# --------------------------------------------------------------------------------------


def _test_hook(generation: int, index: int) -> None:
    """Test only: ``GRIPPEROPT_TEST_WORKER_EXIT=FLAG:GEN:INDEX`` makes the worker process
    evaluating design INDEX of generation GEN exit hard, once (FLAG is created first)."""
    spec = os.environ.get("GRIPPEROPT_TEST_WORKER_EXIT")
    if not spec:
        return
    flag, gen, idx = spec.rsplit(":", 2)
    if int(gen) != generation or int(idx) != index:
        return
    try:
        fd = os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(fd)
    os._exit(17)


PENDING = "_evaluation"  # a row's unfinished Evaluation while its uniqueness checks are deferred (not stored)


def evaluate_rows(
    vectors: np.ndarray,
    mode: str,
    *,
    generation: int = -1,
    start: int = 0,
    numerics: Numerics | None = None,
    task: Task | None = None,
    robust: RobustSetting | None = None,
    defer_unique: bool = False,
) -> list[dict]:
    """Evaluates full design vectors (k, n_full) of ``mode`` on ``task`` (None: the paper's);
    one row dict per design. With the robust option on (``robust``), a nominally feasible design
    is evaluated again under ``robust.samples`` perturbations seeded by its vector
    (``robust.py``); ``eval_time_s`` includes them.

    A row holds the parameters, the task's ``f1..fK``, ``g_<constraint>``, ``cv``, ``feasible``,
    ``reason``, the per-object grasp fields and ``eval_time_s`` (see ``record.py`` for the
    field list). Never raises: a failure becomes an infeasible row. ``start`` is the
    index of the first vector within its generation (used only by the test hook).

    ``defer_unique`` (not with the robust option): the grasps' uniqueness checks are put off; a
    row whose checks are pending has ``checked`` False and carries its unfinished evaluation under
    :data:`PENDING` (never stored) for :func:`check_rows`.
    """
    from ..sim.evaluate import evaluate

    names = [p.name for p in parameters(mode, task)]
    rows = []
    for k, x in enumerate(np.asarray(vectors, dtype=float)):
        _test_hook(generation, start + k)
        t0 = time.perf_counter()
        row: dict[str, Any] = {n: float(v) for n, v in zip(names, x)}
        try:
            design = design_from_vector(x, mode, task=task)
            robust_on = robust is not None and robust.on
            ev = evaluate(design, numerics=numerics, task=task, defer_unique=defer_unique and not robust_on)
            row.update(evaluation_fields(ev, task))
            if ev.unchecked:  # the grasps as left (a Design does not pickle; the row has its values)
                row[PENDING] = (mode, ev.grasps)
            if robust is not None and robust.on:
                share = feasible_share(design, x, robust, numerics=numerics, task=task) if row["feasible"] else np.nan
                row.update(robust_fields(row, share, robust))
        except Exception as e:  # noqa: BLE001 - a failed evaluation is an infeasible design
            row.update(failed_row_fields(f"evaluation failed: {type(e).__name__}: {e}".splitlines()[0], task))
            if robust is not None and robust.on:
                row.update(robust_fields(row, np.nan, robust))
        row["eval_time_s"] = time.perf_counter() - t0
        rows.append(row)
    return rows


def check_rows(rows: Sequence[dict], *, numerics: Numerics | None = None, task: Task | None = None) -> list[dict]:
    """Rows of :func:`evaluate_rows` with ``defer_unique`` -> the same rows with their deferred
    uniqueness checks run: each as :func:`evaluate_rows` without ``defer_unique`` makes it, but
    for ``eval_time_s`` (the check's time added). Rows with nothing pending come back as they are."""
    from ..sim.design_space import design_from_dict
    from ..sim.evaluate import checked_evaluation

    out = []
    for row in rows:
        pending = row.get(PENDING)
        if pending is None:
            out.append(row)
            continue
        t0 = time.perf_counter()
        mode, grasps = pending
        row = {k: v for k, v in row.items() if k != PENDING}
        try:
            design = design_from_dict(
                {"mode": mode, **{p.name: row[p.name] for p in parameters(mode, task)}}, task=task
            )
            row.update(evaluation_fields(checked_evaluation(design, grasps, numerics=numerics, task=task), task))
        except Exception as e:  # noqa: BLE001 - as evaluate_rows: a failed evaluation is an infeasible design
            row.update(failed_row_fields(f"evaluation failed: {type(e).__name__}: {e}".splitlines()[0], task))
        row["eval_time_s"] = row["eval_time_s"] + time.perf_counter() - t0
        out.append(row)
    return out


def rows_to_FG(
    rows: Sequence[dict], task: Task | None = None, robust: RobustSetting | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Rows -> (F (n, K), G (n, n_constr)) for pymoo, penalties applied (module docstring)."""
    task = task or paper_task()
    cons = constraint_names(task, robust)
    objectives = objective_columns(task, robust)
    n = len(rows)
    F = np.empty((n, len(objectives)))
    G = np.empty((n, len(cons)))
    for i, r in enumerate(rows):
        F[i] = [r[o] for o in objectives]
        G[i] = [r[constraint_column(c)] for c in cons]
        bad = not np.all(np.isfinite(F[i])) or not np.all(np.isfinite(G[i]))
        if not r["feasible"] and np.all(np.isfinite(G[i])) and np.all(G[i] <= 0):
            # infeasible for a reason no constraint carries (e.g. a grasp with violation 0):
            # put one unit on the norm constraint of the failing grasp so pymoo sees it
            j = next(
                (
                    cons.index(f"{o}.norm")
                    for o in task.names
                    if not r.get(f"{o}_feasible", True) and f"{o}.norm" in cons
                ),
                0,
            )
            G[i, j] = 1.0
        if r["feasible"] and bad:
            G[i, 0] = max(G[i, 0], 1.0) if np.isfinite(G[i, 0]) else PENALTY  # no numbers: not usable
    F[~np.isfinite(F)] = PENALTY
    G[~np.isfinite(G)] = PENALTY
    return F, G


class GripperProblem(Problem):
    """NSGA-II's view of one mode and task: ``n_var`` free parameters, the task's objectives
    (4 for the paper's) and constraints.

    ``_evaluate`` gets ``X`` of shape (n, n_var), evaluates all n through ``runner`` as
    one batch and hands each design's result row to pymoo with F and G (``out["row"]``: the
    members carry it). A checkpoint holds no problem (checkpoint.py): a resume makes it again from the
    run's config.
    """

    def __init__(
        self,
        mode: str,
        *,
        runner: Runner | None,
        numerics: Numerics | None = None,
        task: Task | None = None,
        robust: RobustSetting | None = None,
        stiffness_base: float = 1.0,
        defer_unique: bool = False,
    ):
        task = task or paper_task()
        xl, xu = optimiser_bounds(mode, task)
        self.stiffness_base = float(stiffness_base)
        self.stiffness_cols = stiffness_columns(mode, task) if self.stiffness_base > 1 else np.empty(0, dtype=int)
        self.stiffness_bounds = (xl[self.stiffness_cols].copy(), xu[self.stiffness_cols].copy())
        xl, xu = xl.copy(), xu.copy()
        xl[self.stiffness_cols], xu[self.stiffness_cols] = 0.0, 1.0
        super().__init__(
            n_var=len(xl),
            n_obj=len(objective_columns(task, robust)),
            n_ieq_constr=len(constraint_names(task, robust)),
            xl=xl,
            xu=xu,
            requires_kwargs=True,
        )  # evaluator.eval(..., generation=g) reaches _evaluate
        self.mode = mode
        self.task = task
        self.robust = robust if robust is not None and robust.on else None  # None: off
        self.runner = runner
        self.numerics = numerics  # None: default_config()
        # unique_check = "survivors": evaluate with the uniqueness checks put off (rows pending,
        # PENDING), and run them for the members the survival keeps (check_members)
        self.defer_unique = bool(defer_unique) and self.robust is None

    def design_vector(self, X: np.ndarray) -> np.ndarray:
        """The optimiser's vectors (n, n_var) -> the parameters they stand for (stiffness decoded)."""
        cols = self.stiffness_cols
        if len(cols) == 0:
            return X
        X = np.array(X, dtype=float, copy=True)
        X[:, cols] = stiffness_from_u(X[:, cols], *self.stiffness_bounds, self.stiffness_base)
        return X

    def optimiser_vector(self, P: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`design_vector`: parameters (n, n_var) -> the optimiser's vectors."""
        cols = self.stiffness_cols
        if len(cols) == 0:
            return np.asarray(P, dtype=float)
        X = np.array(P, dtype=float, copy=True)
        X[:, cols] = u_from_stiffness(X[:, cols], *self.stiffness_bounds, self.stiffness_base)
        return X

    def _evaluate(self, X, out, *args, generation: int = -1, **kwargs):
        """Evaluates the batch through the runner. Besides ``F`` and ``G``, ``out["row"]`` holds each
        design's result row, which pymoo's evaluator puts on the members (``ind.get("row")``), so the
        loop reads them there; ``generation`` (``evaluator.eval(problem, pop, generation=g)``) goes
        to the runner (its log and the tests' worker-exit hook)."""
        if self.runner is None:
            raise RuntimeError("GripperProblem has no runner; set problem.runner first")
        task, robust = self.task, self.robust
        vectors, mode, kw = self._runner_args(X, generation)
        rows = self.runner.evaluate(vectors, mode, **kw)
        if len(rows) != len(X):
            raise RuntimeError(f"runner returned {len(rows)} rows for {len(X)} designs")
        out["F"], out["G"] = rows_to_FG(rows, task, robust)
        row_array = np.empty(len(rows), dtype=object)
        row_array[:] = list(rows)
        out["row"] = row_array

    def _runner_args(self, X, generation: int) -> tuple:
        """The arguments of the runner's evaluate (and prefetch) for the optimiser's batch X."""
        kw: dict[str, Any] = {"generation": generation, "numerics": self.numerics, "task": self.task}
        if self.robust is not None:  # off: the runner is called as before
            kw["robust"] = self.robust
        if self.defer_unique:
            kw["defer_unique"] = True
        return full_vector(self.design_vector(X), self.mode, self.task), self.mode, kw

    def prefetch(self, X, *, generation: int = -1) -> None:
        """Starts the runner on the batch X that the next evaluation asks for (runners.py), where
        it can (a runner without ``prefetch``: nothing)."""
        fn = getattr(self.runner, "prefetch", None)
        if fn is not None:
            vectors, mode, kw = self._runner_args(X, generation)
            fn(vectors, mode, **kw)

    def check_members(self, members, *, generation: int = -1) -> int:
        """Runs the deferred uniqueness checks of the population members ``members`` (each with a
        pending ``row``) through the runner and puts their checked rows, ``F``, ``G`` and CV back;
        returns how many changed (a check failed)."""
        rows = [ind.get("row") for ind in members]
        if self.runner is None:
            raise RuntimeError("GripperProblem has no runner; set problem.runner first")
        checked = self.runner.check(rows, generation=generation, numerics=self.numerics, task=self.task)
        if len(checked) != len(rows):
            raise RuntimeError(f"runner returned {len(checked)} rows for {len(rows)} checks")
        F, G = rows_to_FG(checked, self.task, self.robust)
        changed = 0
        for k, (ind, row) in enumerate(zip(members, checked)):
            if not (np.array_equal(ind.get("F"), F[k]) and np.array_equal(ind.get("G"), G[k])):
                changed += 1
            ind.set("row", row)
            ind.set("F", F[k])
            ind.set("G", G[k])
            ind.CV = None  # pymoo caches CV: computed again from G
        return changed
