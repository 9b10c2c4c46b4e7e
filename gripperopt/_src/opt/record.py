"""The result record: one row per evaluated design, as the optimiser builds it and the run
store keeps it (one definition of its fields, for both).

A row holds, in this order: ``generation`` int32, ``index`` int32, ``mode`` string (these
three are set when rows become a table), one float64 per parameter of the mode (paper units,
``W`` included), the task's objectives ``f1..fK``, ``g_<constraint>`` (dots -> ``_``), ``cv``,
``feasible`` bool, ``reason`` string, ``checked`` bool (False: a design whose grasps' uniqueness checks
were put off and never run because it did not survive, ``unique_check = "survivors"``; its
``feasible`` then means "feasible as far as checked"), for every grasp o of the task (the paper's: box,
cylinder): ``{o}_F_A``, ``{o}_norm``, ``{o}_std``, ``{o}_feasible``, ``{o}_reason``,
``{o}_steps`` (int32), ``{o}_F0``, ``{o}_FL1..3``, ``{o}_FR1..3``; with the robust-design option
on (``robust.py``) ``robust_share`` and ``f_robust`` or ``g_robust``; and ``eval_time_s``.
Objective values are as evaluated (NaN kept). Every function takes the run's ``task``
(``sim/task.py``; None: the paper's) and, where the option matters, its ``robust`` setting
(None: off; then nothing differs from a run without it).

The best-design rule of the paper (Section III-A) is ``selection.py``'s; :func:`best_row`,
``STD_LIMIT_N``, ``force_sum`` and ``rule_text`` are re-exported here.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

from ..sim.design_space import parameters
from ..sim.evaluate import CONSTRAINT_NAMES, OBJECT_NAMES, OBJECTIVE_NAMES
from ..sim.grasp import FORCE_KEYS
from ..sim.task import Task, paper_task
from .robust import SHARE, RobustSetting
from .selection import STD_LIMIT_N, best_row, force_sum, rule_text  # the rule lives in selection.py

# the paper task's names; a run's own come from its task (Task.names, .objective_names, .constraint_names)
OBJECTS = OBJECT_NAMES  # ("box", "cylinder")
OBJECTIVES = OBJECTIVE_NAMES  # ("f1", "f2", "f3", "f4")
CONSTRAINTS = CONSTRAINT_NAMES

__all__ = [
    "OBJECTS",
    "OBJECTIVES",
    "CONSTRAINTS",
    "FORCE_KEYS",
    "STD_LIMIT_N",
    "CHECKED",
    "checked_feasible",
    "constraint_column",
    "schema",
    "evaluation_fields",
    "failed_row_fields",
    "robust_fields",
    "objective_columns",
    "constraint_names",
    "rows_to_table",
    "best_row",
    "force_sum",
    "rule_text",
]


def constraint_column(name: str) -> str:
    """The Parquet column of a constraint: ``g_`` + name with dots replaced by ``_``."""
    return "g_" + name.replace(".", "_")


def _task(task: Task | None) -> Task:
    return task if task is not None else _PAPER


_PAPER = paper_task()
_OFF = RobustSetting()
CHECKED = "checked"  # the row's field: False while a deferred uniqueness check never ran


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
    f += [
        pa.field("cv", pa.float64()),
        pa.field("feasible", pa.bool_()),
        pa.field("reason", pa.string()),
        pa.field(CHECKED, pa.bool_()),
    ]
    for o in task.names:
        f += [
            pa.field(f"{o}_F_A", pa.float64()),
            pa.field(f"{o}_norm", pa.float64()),
            pa.field(f"{o}_std", pa.float64()),
            pa.field(f"{o}_feasible", pa.bool_()),
            pa.field(f"{o}_reason", pa.string()),
            pa.field(f"{o}_steps", pa.int32()),
        ]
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
    row[CHECKED] = not ev.unchecked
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
    row[CHECKED] = True
    for o in task.names:
        row.update(
            {
                f"{o}_F_A": math.nan,
                f"{o}_norm": math.nan,
                f"{o}_std": math.nan,
                f"{o}_feasible": False,
                f"{o}_reason": reason,
                f"{o}_steps": -1,
            }
        )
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


def rows_to_table(
    rows: Sequence[dict], mode: str, generation: int, task: Task | None = None, robust: RobustSetting | None = None
):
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
        elif name == CHECKED:  # rows read from a run made before the field: every check ran
            cols[name] = [r.get(name, True) for r in rows]
        else:
            cols[name] = [r[name] for r in rows]
    return pa.Table.from_pydict(cols, schema=sch)


def checked_feasible(columns) -> "Any":
    """The rows of a column dict (``store.table_to_arrays``) that are feasible and whose every
    check ran (a run made before ``checked`` existed ran them all), as a boolean array."""
    import numpy as np

    feasible = np.asarray(columns["feasible"], dtype=bool)
    return feasible & np.asarray(columns[CHECKED], dtype=bool) if CHECKED in columns else feasible
