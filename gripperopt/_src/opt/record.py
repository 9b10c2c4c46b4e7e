"""The result record: one row per evaluated design, as the optimiser builds it and the run
store keeps it (one definition of its fields, for both).

A row holds, in this order: ``generation`` int32, ``index`` int32, ``mode`` string (these
three are set when rows become a table), one float64 per parameter of the mode (paper units,
``W`` included), ``f1..f4``, ``g_<constraint>`` (dots -> ``_``), ``cv``, ``feasible`` bool,
``reason`` string, for o in (box, cylinder): ``{o}_F_A``, ``{o}_norm``, ``{o}_std``,
``{o}_feasible``, ``{o}_reason``, ``{o}_steps`` (int32), ``{o}_F0``, ``{o}_FL1..3``,
``{o}_FR1..3``; and ``eval_time_s``. Objective values are as evaluated (NaN kept).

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

OBJECTS = OBJECT_NAMES  # ("box", "cylinder")
OBJECTIVES = OBJECTIVE_NAMES  # ("f1", "f2", "f3", "f4")
CONSTRAINTS = CONSTRAINT_NAMES
STD_LIMIT_N = 0.3  # paper Section III-A: f3 and f4 below 0.3 N

__all__ = ["OBJECTS", "OBJECTIVES", "CONSTRAINTS", "FORCE_KEYS", "STD_LIMIT_N", "constraint_column", "schema",
           "evaluation_fields", "failed_row_fields", "rows_to_table", "best_row"]


def constraint_column(name: str) -> str:
    """The Parquet column of a constraint: ``g_`` + name with dots replaced by ``_``."""
    return "g_" + name.replace(".", "_")


def schema(mode: str):
    """The pyarrow schema of ``mode``'s rows (evaluations, populations, the Pareto set)."""
    import pyarrow as pa

    f = [pa.field("generation", pa.int32()), pa.field("index", pa.int32()), pa.field("mode", pa.string())]
    f += [pa.field(p.name, pa.float64()) for p in parameters(mode)]
    f += [pa.field(o, pa.float64()) for o in OBJECTIVES]
    f += [pa.field(constraint_column(c), pa.float64()) for c in CONSTRAINTS]
    f += [pa.field("cv", pa.float64()), pa.field("feasible", pa.bool_()), pa.field("reason", pa.string())]
    for o in OBJECTS:
        f += [pa.field(f"{o}_F_A", pa.float64()), pa.field(f"{o}_norm", pa.float64()), pa.field(f"{o}_std", pa.float64()),
              pa.field(f"{o}_feasible", pa.bool_()), pa.field(f"{o}_reason", pa.string()), pa.field(f"{o}_steps", pa.int32())]
        f += [pa.field(f"{o}_{k}", pa.float64()) for k in FORCE_KEYS]
    f += [pa.field("eval_time_s", pa.float64())]
    return pa.schema(f)


def _f(v: Any) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v


def evaluation_fields(ev) -> dict[str, Any]:
    """The non-parameter fields (all but ``eval_time_s``) of an :class:`Evaluation`."""
    row: dict[str, Any] = {o: _f(ev.objectives[o]) for o in OBJECTIVES}
    row.update({constraint_column(c): _f(ev.constraints[c]) for c in CONSTRAINTS})
    row["cv"] = float(ev.violation)
    row["feasible"] = bool(ev.feasible)
    row["reason"] = str(ev.reason)
    for o in OBJECTS:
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


def failed_row_fields(reason: str) -> dict[str, Any]:
    """The non-parameter fields of a design whose evaluation failed."""
    row: dict[str, Any] = {o: math.nan for o in OBJECTIVES}
    row.update({constraint_column(c): math.nan for c in CONSTRAINTS})
    row["cv"] = math.inf
    row["feasible"] = False
    row["reason"] = reason
    for o in OBJECTS:
        row.update({f"{o}_F_A": math.nan, f"{o}_norm": math.nan, f"{o}_std": math.nan,
                    f"{o}_feasible": False, f"{o}_reason": reason, f"{o}_steps": -1})
        row.update({f"{o}_{fk}": math.nan for fk in FORCE_KEYS})
    return row


def rows_to_table(rows: Sequence[dict], mode: str, generation: int):
    """Result rows (dicts) -> a pyarrow Table with :func:`schema` (``index`` = position in ``rows``)."""
    import pyarrow as pa

    sch = schema(mode)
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
             fallback: bool = True) -> tuple[int, bool] | None:
    """The paper's best design (Section III-A): among feasible rows with finite objectives and
    f3 < ``std_limit`` and f4 < ``std_limit`` (N), the one with the smallest f1 + f2.

    ``F`` has shape (n, 4) (f1..f4), ``feasible`` (n,). Returns ``(row, by_rule)``: when no
    row meets the std limits and ``fallback`` is true, the feasible row with the smallest
    f1 + f2 with ``by_rule=False``; None when there is no such row.
    """
    F = np.asarray(F, dtype=float).reshape(-1, len(OBJECTIVES))
    feas = np.asarray(feasible, dtype=bool) & np.all(np.isfinite(F), axis=1)
    ok = feas & (F[:, 2] < std_limit) & (F[:, 3] < std_limit)
    by_rule = bool(ok.any())
    pool = ok if by_rule else (feas if fallback else ok)
    if not pool.any():
        return None
    total = np.where(pool, F[:, 0] + F[:, 1], np.inf)
    return int(np.argmin(total)), by_rule
