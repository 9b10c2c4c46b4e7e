"""The result record: one row per evaluated design, as the optimiser builds it and the run
store keeps it (one definition of its fields, for both).

A row holds, in this order: ``generation`` int32, ``index`` int32, ``mode`` string (these
three are set when rows become a table), one float64 per parameter of the mode (paper units,
``W`` included), the task's objectives ``f1..fK``, ``g_<constraint>`` (dots -> ``_``), ``cv``,
``feasible`` bool, ``reason`` string, for every grasp o of the task (the paper's: box,
cylinder): ``{o}_F_A``, ``{o}_norm``, ``{o}_std``, ``{o}_feasible``, ``{o}_reason``,
``{o}_steps`` (int32), ``{o}_F0``, ``{o}_FL1..3``, ``{o}_FR1..3``; with the robust-design option
on (``robust.py``) ``robust_share`` and ``f_robust`` or ``g_robust``; and ``eval_time_s``.
Objective values are as evaluated (NaN kept). Every function takes the run's ``task``
(``sim/task.py``; None: the paper's) and, where the option matters, its ``robust`` setting
(None: off; then nothing differs from a run without it).

The best-design rule of the paper (Section III-A) is here too, since it reads the record's
objectives: :func:`best_row`.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ..sim.design_space import parameters
from ..sim.evaluate import CONSTRAINT_NAMES, OBJECT_NAMES, OBJECTIVE_NAMES
from ..sim.grasp import FORCE_KEYS
from ..sim.task import Task, paper_task
from .robust import SHARE, RobustSetting

# the paper task's names; a run's own come from its task (Task.names, .objective_names, .constraint_names)
OBJECTS = OBJECT_NAMES  # ("box", "cylinder")
OBJECTIVES = OBJECTIVE_NAMES  # ("f1", "f2", "f3", "f4")
CONSTRAINTS = CONSTRAINT_NAMES
STD_LIMIT_N = 0.3  # paper Section III-A: f3 and f4 below 0.3 N

__all__ = ["OBJECTS", "OBJECTIVES", "CONSTRAINTS", "FORCE_KEYS", "STD_LIMIT_N", "constraint_column", "schema",
           "evaluation_fields", "failed_row_fields", "robust_fields", "objective_columns", "constraint_names",
           "rows_to_table", "best_row", "force_sum", "rule_text"]


def constraint_column(name: str) -> str:
    """The Parquet column of a constraint: ``g_`` + name with dots replaced by ``_``."""
    return "g_" + name.replace(".", "_")


def _task(task: Task | None) -> Task:
    return task if task is not None else _PAPER


_PAPER = paper_task()
_OFF = RobustSetting()


def objective_columns(task: Task | None = None, robust: RobustSetting | None = None) -> tuple[str, ...]:
    """The run's objectives: the task's f1..fK, then the robust option's (``f_robust``, if on)."""
    return _task(task).objective_names + (robust or _OFF).objective_names


def constraint_names(task: Task | None = None, robust: RobustSetting | None = None) -> tuple[str, ...]:
    """The run's constraints: the task's, then the robust option's (``robust``, if on)."""
    return _task(task).constraint_names + (robust or _OFF).constraint_names


def schema(mode: str, task: Task | None = None, robust: RobustSetting | None = None):
    """The pyarrow schema of ``mode``'s rows (evaluations, populations, the Pareto set)."""
    import pyarrow as pa

    task, robust = _task(task), robust or _OFF
    f = [pa.field("generation", pa.int32()), pa.field("index", pa.int32()), pa.field("mode", pa.string())]
    f += [pa.field(p.name, pa.float64()) for p in parameters(mode, task)]
    f += [pa.field(o, pa.float64()) for o in task.objective_names]
    f += [pa.field(constraint_column(c), pa.float64()) for c in task.constraint_names]
    f += [pa.field("cv", pa.float64()), pa.field("feasible", pa.bool_()), pa.field("reason", pa.string())]
    for o in task.names:
        f += [pa.field(f"{o}_F_A", pa.float64()), pa.field(f"{o}_norm", pa.float64()), pa.field(f"{o}_std", pa.float64()),
              pa.field(f"{o}_feasible", pa.bool_()), pa.field(f"{o}_reason", pa.string()), pa.field(f"{o}_steps", pa.int32())]
        f += [pa.field(f"{o}_{k}", pa.float64()) for k in FORCE_KEYS]
    if robust.on:
        f += [pa.field(SHARE, pa.float64())] + [pa.field(o, pa.float64()) for o in robust.objective_names]
        f += [pa.field(constraint_column(c), pa.float64()) for c in robust.constraint_names]
    f += [pa.field("eval_time_s", pa.float64())]
    return pa.schema(f)


def _f(v: Any) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v


def evaluation_fields(ev, task: Task | None = None) -> dict[str, Any]:
    """The non-parameter fields (all but ``eval_time_s``) of an :class:`Evaluation`."""
    task = _task(task)
    row: dict[str, Any] = {o: _f(ev.objectives[o]) for o in task.objective_names}
    row.update({constraint_column(c): _f(ev.constraints[c]) for c in task.constraint_names})
    row["cv"] = float(ev.violation)
    row["feasible"] = bool(ev.feasible)
    row["reason"] = str(ev.reason)
    for o in task.names:
        g = ev.grasps[o]
        row[f"{o}_F_A"] = _f(g.F_A)
        row[f"{o}_norm"] = _f(g.norm)
        row[f"{o}_std"] = _f(g.std)
        row[f"{o}_feasible"] = bool(g.feasible)
        row[f"{o}_reason"] = str(g.reason)
        row[f"{o}_steps"] = int(g.steps)
        forces = g.forces
        for fk in FORCE_KEYS:
            row[f"{o}_{fk}"] = _f(forces[fk])
    return row


def failed_row_fields(reason: str, task: Task | None = None) -> dict[str, Any]:
    """The non-parameter fields of a design whose evaluation failed."""
    task = _task(task)
    row: dict[str, Any] = {o: math.nan for o in task.objective_names}
    row.update({constraint_column(c): math.nan for c in task.constraint_names})
    row["cv"] = math.inf
    row["feasible"] = False
    row["reason"] = reason
    for o in task.names:
        row.update({f"{o}_F_A": math.nan, f"{o}_norm": math.nan, f"{o}_std": math.nan,
                    f"{o}_feasible": False, f"{o}_reason": reason, f"{o}_steps": -1})
        row.update({f"{o}_{fk}": math.nan for fk in FORCE_KEYS})
    return row


def robust_fields(row: dict[str, Any], share: float, robust: RobustSetting) -> dict[str, Any]:
    """What the robust option adds to (or changes in) an evaluated ``row``, given its feasible
    ``share`` (NaN: not perturbed, counted as 0; see ``robust.py``): ``robust_share`` and
    ``f_robust`` or ``g_robust``; with the constraint also ``cv`` and, for a nominally feasible
    design below ``min_share``, ``feasible`` (false) and ``reason``."""
    value = robust.share_value(share)
    out: dict[str, Any] = {SHARE: float(share)}
    out.update({o: value for o in robust.objective_names})
    for c in robust.constraint_names:
        out[constraint_column(c)] = value
        out["cv"] = float(row["cv"]) + max(0.0, value)
        if row["feasible"] and value > 0:
            out["feasible"] = False
            out["reason"] = f"{c}: feasible share {share:g} < min_share {robust.min_share:g}"
    return out


def rows_to_table(rows: Sequence[dict], mode: str, generation: int, task: Task | None = None,
                  robust: RobustSetting | None = None):
    """Result rows (dicts) -> a pyarrow Table with :func:`schema` (``index`` = position in ``rows``)."""
    import pyarrow as pa

    sch = schema(mode, task, robust)
    cols: dict[str, list] = {}
    for name in sch.names:
        if name == "generation":
            cols[name] = [generation] * len(rows)
        elif name == "index":
            cols[name] = list(range(len(rows)))
        elif name == "mode":
            cols[name] = [mode] * len(rows)
        else:
            cols[name] = [r[name] for r in rows]
    return pa.Table.from_pydict(cols, schema=sch)


def best_row(F: np.ndarray, feasible: np.ndarray, *, std_limit: float = STD_LIMIT_N,
             fallback: bool = True, task: Task | None = None,
             weights: Sequence[float] | None = None) -> tuple[int, bool] | None:
    """The paper's best design (Section III-A): among feasible rows with finite objectives and
    every σ objective (the paper: f3, f4) < ``std_limit`` (N), the one with the smallest sum of
    the F_A objectives (the paper: f1 + f2; with ``weights``, one per F_A objective in order, the
    smallest weighted sum, see :func:`force_sum`).

    ``F`` has shape (n, K) (the task's f1..fK), ``feasible`` (n,). Returns ``(row, by_rule)``:
    when no row meets the std limits and ``fallback`` is true, the feasible row with the
    smallest sum with ``by_rule=False``; None when there is no such row. Of equal sums the
    first row wins. (The explorer page runs this rule in JavaScript, ``report/explorer.py``
    ``RULE_JS``, step for step; a test holds the two to the same answers.)
    """
    task = _task(task)
    names = task.objective_names
    F = np.asarray(F, dtype=float).reshape(-1, len(names))
    feas = np.asarray(feasible, dtype=bool) & np.all(np.isfinite(F), axis=1)
    ok = feas.copy()
    for f in task.objectives_of("sigma"):
        ok &= F[:, names.index(f)] < std_limit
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
    F = np.asarray(F, dtype=float).reshape(-1, len(names))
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
    """The rule's words for the task: ("f3 < 0.3 N and f4 < 0.3 N", "f1 + f2")."""
    task = _task(task)
    limits = " and ".join(f"{f} < {std_limit:g} N" for f in task.objectives_of("sigma")) or "no σ limit"
    return limits, " + ".join(task.objectives_of("F_A")) or "0"
