"""How well the search does at a budget, over seeds, against random sampling at the same budget.

For a mode, a budget (population x generations) and k seeds, each method (an algorithm preset
of ``algorithm.PRESETS``, a preset with settings changed, ``"quick+decision_crowding=1"``
(:func:`parse_method`), or ``"random"``: the same number of designs drawn uniformly within the
bounds) is scored on its evaluations:

* ``first_feasible_gen``: the first generation (batch of ``pop`` designs) with a feasible design;
* ``best_f1f2``: the smallest sum of the F_A objectives (N; the paper's f1 + f2) of any feasible
  evaluation;
* ``best_f1f2_rule``: the same among those that meet the rule's σ limit (``selection.py``: the
  paper's f3, f4 < ``STD_LIMIT_N``);
* ``feasible_share``: the feasible share of the last population (random: of all samples);
* ``hypervolume``: of the feasible evaluations' objectives (the paper's f1, f2, f3, f4, all in N)
  against :func:`reference_point` (the paper's: ``REFERENCE_POINT``), which holds every feasible
  point (N^K; comparable between methods and seeds of one mode).

Every metric is computed for the run's task (the paper's by default).

NaN where a method found no (rule-meeting) feasible design.
"""

from __future__ import annotations

import csv
import math
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from ..sim.design_space import design_to_vector, random_designs
from ..sim.numerics import default_config
from ..sim.task import Task, paper_task
from .selection import feasible_rows, force_sum, meets_rule
from .record import checked_feasible
from .store import open_run, read_evaluations, read_population, table_to_arrays

SIGMA_REFERENCE_N = 1.0  # above every σ: σ <= 0.866 F_C / 2 for four forces >= 0 that sum to F_C = 2 N


def reference_point(task: Task | None = None) -> tuple[float, ...]:
    """The hypervolume's reference point (N), one entry per objective of the task: every feasible
    point lies inside it, F_A <= Numerics.tension_max (the search's limit, 300 N) and σ below
    SIGMA_REFERENCE_N (for target forces up to 2 N)."""
    task = task or paper_task()
    return tuple(default_config().tension_max if kind == "F_A" else SIGMA_REFERENCE_N for _, _, kind in task.objectives)


REFERENCE_POINT = reference_point()  # the paper's: f1, f2 (F_A, box and cylinder), f3, f4 (σ)
METRICS = ("first_feasible_gen", "best_f1f2", "best_f1f2_rule", "feasible_share", "hypervolume")


def score(
    F: np.ndarray, feasible: np.ndarray, generation: np.ndarray, last_feasible_share: float, task: Task | None = None
) -> dict:
    """The metrics of one method's evaluations: objectives ``F`` (n, K: the task's f1..fK; the
    paper's four by default), ``feasible`` (n,), ``generation`` (n,)."""
    from pymoo.indicators.hv import HV

    task = task or paper_task()
    F = np.asarray(F, dtype=float).reshape(-1, len(task.objective_names))
    ok = feasible_rows(F, feasible, task)
    s = force_sum(F, task)
    rule = meets_rule(F, feasible, task=task)
    ref = np.array(reference_point(task))
    inside = F[ok][np.all(F[ok] < ref, axis=1)]
    return {
        "first_feasible_gen": float(np.min(generation[ok])) if ok.any() else math.nan,
        "best_f1f2": float(np.min(s[ok])) if ok.any() else math.nan,
        "best_f1f2_rule": float(np.min(s[rule])) if rule.any() else math.nan,
        "feasible_share": float(last_feasible_share),
        "hypervolume": float(HV(ref_point=ref)(inside)) if len(inside) else 0.0,
    }


def _run_scores(run: Path) -> dict:
    task = open_run(run).task
    ev = table_to_arrays(read_evaluations(run))
    last = table_to_arrays(read_population(run))
    F = np.column_stack([ev[k] for k in task.objective_names])
    # feasible and checked: a child whose deferred check never ran (unique_check = "survivors") is not counted
    return score(F, checked_feasible(ev), ev["generation"], float(np.mean(last["feasible"])), task)


def parse_method(method: str) -> tuple[str, dict]:
    """``"PRESET[+SETTING=VALUE...]"`` -> (preset, the [algorithm] settings it changes). A value is
    read as TOML (``1``, ``0.5``, ``true``, ``"mnn"``), else kept as text (``tournament``). Which
    names and values are allowed is checked by ``make_config``."""
    import tomllib

    preset, *changes = method.split("+")
    settings = {}
    for change in changes:
        key, sep, text = change.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"method '{method}': '{change}' is not SETTING=VALUE")
        try:
            settings[key.strip()] = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            settings[key.strip()] = text.strip()
    return preset, settings


def search_quality(
    mode: str,
    *,
    pop: int,
    gens: int,
    seeds: Sequence[int],
    methods: Sequence[str],
    runner,
    work_dir: str | Path | None = None,
    progress=None,
) -> list[dict]:
    """One row per (method, seed): the method, the seed and the METRICS. Every method is checked
    before the first run starts: an unknown preset or setting raises ``ValueError`` (a malformed
    method) or ``ConfigError`` (one line) at once."""
    from .optimize import make_config, run_optimization

    changes = {m: parse_method(m) for m in methods if m != "random"}
    for preset, settings in changes.values():
        make_config(mode=mode, preset=preset, pop_size=pop, n_gen=gens, algorithm=settings)
    rows = []
    with tempfile.TemporaryDirectory(dir=work_dir) as tmp:
        for method in methods:
            for seed in seeds:
                if method == "random":
                    designs = random_designs(pop * gens, mode, seed=seed)
                    out = runner.evaluate(np.array([design_to_vector(d) for d in designs]), mode)
                    F = np.array([[r[k] for k in paper_task().objective_names] for r in out], dtype=float)
                    feas = np.array([r["feasible"] for r in out], dtype=bool)
                    m = score(F, feas, np.arange(len(out)) // pop, float(np.mean(feas)))
                else:
                    run = Path(tmp) / f"{method}_{seed}"
                    preset, settings = changes[method]
                    cfg = make_config(mode=mode, preset=preset, pop_size=pop, n_gen=gens, seed=seed, algorithm=settings)
                    run_optimization(cfg, run, runner=runner, progress=False)
                    m = _run_scores(run)
                rows.append({"mode": mode, "method": method, "seed": seed, "pop": pop, "gens": gens, **m})
                if progress is not None:
                    progress(rows[-1])
    return rows


def with_medians(rows: list[dict]) -> list[dict]:
    """``rows`` plus, per method, a "median" row and a "range" row (min..max as text) of each metric."""
    out = list(rows)
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        med = {**{k: mine[0][k] for k in ("mode", "method", "pop", "gens")}, "seed": "median"}
        rng = {**{k: mine[0][k] for k in ("mode", "method", "pop", "gens")}, "seed": "range"}
        for k in METRICS:
            v = np.array([r[k] for r in mine], dtype=float)
            fin = v[np.isfinite(v)]
            med[k] = float(np.median(fin)) if fin.size else math.nan
            rng[k] = f"{fin.min():.4g}..{fin.max():.4g}" if fin.size else "-"
            if fin.size < v.size:
                rng[k] += f" ({v.size - fin.size} of {v.size} none)"
        out += [med, rng]
    return out


def write_csv(rows: list[dict], path: str | Path) -> Path:
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["mode", "method", "seed", "pop", "gens", *METRICS])
        w.writeheader()
        w.writerows(rows)
    return path


def format_table(rows: list[dict]) -> str:
    w = max([8, *(len(str(r["method"])) for r in rows)])
    head = (
        f"{'method':{w}s} {'seed':>7s} {'1st feas. gen':>13s} {'best f1+f2':>10s} {'rule f1+f2':>10s} "
        f"{'feasible':>8s} {'hypervolume':>18s}"
    )
    lines = [head]
    for r in rows:

        def f(k, fmt):
            v = r[k]
            return v if isinstance(v, str) else ("-" if not math.isfinite(v) else format(v, fmt))

        lines.append(
            f"{r['method']:{w}s} {str(r['seed']):>7s} {f('first_feasible_gen', '.0f'):>13s} "
            f"{f('best_f1f2', '.2f'):>10s} {f('best_f1f2_rule', '.2f'):>10s} "
            f"{f('feasible_share', '.2f'):>8s} {f('hypervolume', '.4g'):>18s}"
        )
    return "\n".join(lines)


__all__ = [
    "METRICS",
    "REFERENCE_POINT",
    "reference_point",
    "format_table",
    "parse_method",
    "score",
    "search_quality",
    "with_medians",
    "write_csv",
]
