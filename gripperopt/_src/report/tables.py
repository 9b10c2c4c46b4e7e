"""Tables II-V (mean, population std and best value of every parameter) as Markdown, CSV and HTML."""

from __future__ import annotations

import csv
import html
import io
import math
from typing import Sequence

from ..sim.design_space import PAPER_STIFFNESS_SETS, parameters

Table = tuple[list[str], list[list[str]]]  # (header, rows), all cells already formatted


def _joint_names(mode: str, task=None) -> list[str]:
    sets = ("S",) if mode == "fixed" else (task.stiffness_sets if task is not None else PAPER_STIFFNESS_SETS)
    return [n for i in (1, 2, 3) for n in (f"R{i}", f"H{i}", *(f"{s}{i}" for s in sets), f"K{i}")]


def _length_names(mode: str) -> list[str]:
    return [f"L{i}" for i in range(7)] + ["W", "theta"]


def _fmt(v: float, unit: str) -> str:
    if not math.isfinite(v):
        return "n/a"
    # stiffnesses span decades (searched on a log scale): 3 significant digits, never '0.000'
    return f"{v:.3g}" if unit == "N·m/rad" else f"{v:.2f}"


BOUND_SHARE = 0.01  # a best value within 1 % of its range from a bound is flagged


def at_bound(value: float, lower: float, upper: float) -> str:
    """'lower' or 'upper' when ``value`` lies within BOUND_SHARE of the range from that bound, else ''."""
    if not math.isfinite(value):
        return ""
    span = upper - lower
    if value - lower <= BOUND_SHARE * span:
        return "lower"
    if upper - value <= BOUND_SHARE * span:
        return "upper"
    return ""


def parameter_tables(stats: dict[str, dict[str, float]], mode: str, task=None) -> dict[str, Table]:
    """Two tables like the paper's: 'joints' (Table II / IV) and 'lengths' (Table III / V).

    Header: 'statistic' then 'name (unit)' per parameter; rows Average, StdDev, Best.
    The Best row marks a value within 1 % of its range from a Table I bound with "(at lower
    bound)" / "(at upper bound)".
    """
    params = {p.name: p for p in parameters(mode, task)}
    out = {}
    for key, names in (("joints", _joint_names(mode, task)), ("lengths", _length_names(mode))):
        header = ["statistic"] + [f"{n} ({params[n].unit})" for n in names]
        rows = []
        for label, k in (("Average", "mean"), ("StdDev", "std"), ("Best", "best")):
            cells = []
            for n in names:
                cell = _fmt(stats[n][k], params[n].unit)
                side = at_bound(stats[n][k], params[n].lower, params[n].upper) if k == "best" else ""
                cells.append(f"{cell} (at {side} bound)" if side else cell)
            rows.append([label] + cells)
        out[key] = (header, rows)
    return out


def to_markdown(table: Table) -> str:
    header, rows = table
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def to_csv(table: Table) -> str:
    header, rows = table
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def to_html(table: Table) -> str:
    header, rows = table
    h = "".join(f"<th>{html.escape(c)}</th>" for c in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def simple_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> Table:
    """A table of arbitrary cells, formatted with str() (floats with 4 significant digits)."""

    def cell(v):
        if isinstance(v, float):
            return "n/a" if not math.isfinite(v) else f"{v:.4g}"
        return str(v)

    return list(header), [[cell(v) for v in r] for r in rows]


__all__ = ["parameter_tables", "at_bound", "to_markdown", "to_csv", "to_html", "simple_table"]
