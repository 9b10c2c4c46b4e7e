"""Summarising a run read by the store (:func:`~gripperopt._src.opt.store.read_run`):
per-generation statistics, the best design by the paper's rule, parameter statistics and
the fixed-vs-variable reductions. No simulation and no file access happen here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ..sim.design_space import Design, design_from_dict, parameters
from ..sim.shapes import shape_of
from ..sim.task import Task, paper_task
from ..opt.record import FORCE_KEYS, OBJECTIVES
from ..opt.selection import STD_LIMIT_N, best_row, rule_text
from ..opt.store import Columns, Run
# ---------------------------------------------------------------- statistics


def generation_stats(gens: dict[int, Columns], task: Task | None = None) -> dict[str, np.ndarray]:
    """Per-generation statistics, each array of shape (n_generations,) in generation order.

    Keys: ``generation``, ``n``, ``cv_mean``, ``cv_max``, ``feasible_share``
    and, per objective fk of the task over the feasible members (NaN when none):
    ``fk_min``, ``fk_q25``, ``fk_median``, ``fk_q75``.
    """
    objectives = (task or paper_task()).objective_names
    keys = sorted(gens)
    out: dict[str, list] = {"generation": keys, "n": [], "cv_mean": [], "cv_max": [], "feasible_share": []}
    for f in objectives:
        for s in ("min", "q25", "median", "q75"):
            out[f"{f}_{s}"] = []
    for g in keys:
        c = gens[g]
        cv = np.asarray(c["cv"], dtype=float)
        feas = np.asarray(c["feasible"], dtype=bool)
        out["n"].append(len(cv))
        out["cv_mean"].append(float(np.mean(cv)) if len(cv) else np.nan)
        out["cv_max"].append(float(np.max(cv)) if len(cv) else np.nan)
        out["feasible_share"].append(float(np.mean(feas)) if len(cv) else np.nan)
        for f in objectives:
            v = np.asarray(c[f], dtype=float)[feas]
            v = v[np.isfinite(v)]
            qs = np.percentile(v, [0, 25, 50, 75]) if len(v) else [np.nan] * 4
            for s, q in zip(("min", "q25", "median", "q75"), qs):
                out[f"{f}_{s}"].append(float(q))
    return {k: np.asarray(v) for k, v in out.items()}


@dataclasses.dataclass(frozen=True)
class Best:
    """The chosen member of a population."""

    row: int  # row in the population columns
    design: Design
    objectives: dict[str, float]
    by_rule: bool  # False: no member met the rule; this is the feasible member with least f1 + f2
    why_not: str = ""  # by_rule False: why the rule selects nothing, in one sentence (rule_empty_reason)


def best_member(pop: Columns, mode: str, *, std_limit: float = STD_LIMIT_N, task: Task | None = None) -> Best | None:
    """The paper's best design: among feasible members with every σ objective (the paper's f3,
    f4) < ``std_limit`` (N), the one with the smallest sum of the F_A objectives (f1 + f2).

    When no member meets the std limits, the feasible member with the smallest
    sum is returned with ``by_rule=False``; None when no member is feasible.
    """
    objectives = (task or paper_task()).objective_names
    f = {k: np.asarray(pop[k], dtype=float) for k in objectives}
    found = best_row(np.column_stack([f[k] for k in objectives]), pop["feasible"], std_limit=std_limit, task=task)
    if found is None:
        return None
    row, by_rule = found
    design = design_from_dict(
        {"mode": mode, **{p.name: float(pop[p.name][row]) for p in parameters(mode, task)}},
        check_bounds=False,
        task=task,
    )
    why = "" if by_rule else rule_empty_reason(pop, task=task, std_limit=std_limit)
    return Best(
        row=row, design=design, objectives={k: float(v[row]) for k, v in f.items()}, by_rule=by_rule, why_not=why
    )


# The box pinch's floor (docs/model.md, "Why the paper's rule selects nothing"): with phalanx 1 free
# and the palm carrying what the fingertips press down (F0 = FL3 + FR3 = 2 FL3), the least
# population std of (F0, 0, FL2, FL3) at F0 + FL2 + FL3 = F_C is F_C sqrt(3/28) / 2, at
# (6/7, 0, 5/7, 3/7) F_C / 2: sqrt(3/28) = 0.3273 N at F_C = 2 N.
PINCH_FLOOR_PER_N = math.sqrt(3.0 / 28.0) / 2.0  # σ floor per newton of F_C
# How closely F0 must equal FL3 + FR3 (relative) and FL1 vanish (N) to count as that balance:
# both are exact in the model (vertical balance of a frictionless box), to the solver's ~1e-8 N.
BALANCE_REL_TOL = 1e-3
FREE_PHALANX_N = 1e-6


def rule_empty_reason(pop: Columns, *, task: Task | None = None, std_limit: float = STD_LIMIT_N) -> str:
    """Why no feasible member of ``pop`` meets every σ limit of the paper's rule, in one sentence
    derived from the population's columns (no simulation).

    For a pinch of a flat-sided object (a box; ``Shape.flat_sides``) whose every feasible grasp
    has phalanx 1 free and F0 = FL3 + FR3 (the box's vertical balance when it moves only along z
    and the palm carries what the fingertips press down) the sentence names that balance and its σ floor F_C sqrt(3/28) / 2; otherwise it names the
    σ objective no feasible member meets and its lowest value, or says that each limit is met by
    some members but none meets all."""
    task = task or paper_task()
    feas = np.asarray(pop["feasible"], dtype=bool)
    names = task.objective_names
    F = np.column_stack([np.asarray(pop[k], dtype=float) for k in names]) if names else np.zeros((len(feas), 0))
    feas &= np.all(np.isfinite(F), axis=1)
    n = int(feas.sum())
    if n == 0:
        return "no member is feasible"
    sigmas = [(f, g) for f, g, kind in task.objectives if kind == "sigma"]
    unmet = []
    for f, g in sigmas:
        v = F[feas, names.index(f)]
        if not (v < std_limit).any():
            unmet.append((f, g, float(v.min())))
    if not unmet:
        counts = ", ".join(
            f"{f} < {std_limit:g} N: {int((F[feas, names.index(f)] < std_limit).sum())}" for f, _ in sigmas
        )
        return f"each σ limit is met by some of the {n} feasible members ({counts}), but none meets all at once"
    parts = []
    for f, g, low in unmet:
        spec = task.grasp(g)
        col = lambda k: np.asarray(pop[f"{g}_{k}"], dtype=float)[feas]  # noqa: E731
        balance = False
        if shape_of(spec.object).flat_sides and spec.grasp_type.balance_floor and f"{g}_F0" in pop:
            f0, fl1, down = col("F0"), col("FL1"), col("FL3") + col("FR3")
            balance = bool(
                np.all(f0 > 0)
                and np.all(np.abs(fl1) < FREE_PHALANX_N)
                and np.all(np.abs(f0 - down) <= BALANCE_REL_TOL * f0)
            )
        if balance:
            floor = PINCH_FLOOR_PER_N * spec.force_target
            parts.append(
                f"every one of the {n} feasible {g} grasps rests on the palm with phalanx 1 free and "
                f"F0 = FL3 + FR3 (the box moves only along z, and the palm carries exactly what the "
                f"fingertips press down), which bounds {f} = σ(F) below by F_C √(3/28) / 2 = {floor:.4f} N "
                f"(lowest here {low:.4f} N), above the {std_limit:g} N limit"
            )
        else:
            parts.append(
                f"no feasible member has {f} = σ(F, {g}) < {std_limit:g} N (lowest {low:.4g} N "
                f"over {n} feasible members)"
            )
    return "; ".join(parts)


def parameter_stats(
    pop: Columns, mode: str, best: Best | None, task: Task | None = None
) -> dict[str, dict[str, float]]:
    """``{parameter: {'mean', 'std', 'best'}}`` over the population (std: population std, ddof=0)."""
    out = {}
    for p in parameters(mode, task):
        v = np.asarray(pop[p.name], dtype=float)
        out[p.name] = {
            "mean": float(np.mean(v)),
            "std": float(np.std(v, ddof=0)),
            "best": float(best.design[p.name]) if best is not None else float("nan"),
        }
    return out


def reduction_pct(a: float, b: float) -> float:
    """The reduction from ``a`` (fixed) to ``b`` (variable), (a - b) / a in %; NaN where it is not defined."""
    return 100.0 * (a - b) / a if np.isfinite(a) and np.isfinite(b) and a != 0 else float("nan")


def reductions(fixed: Run, variable: Run) -> dict[str, dict[str, Any]] | None:
    """Variable vs fixed on the last populations (of one task): the best design's value of every
    F_A objective (the paper: f1, f2) and the mean over the feasible members of every enveloping
    grasp's F_A objective (the paper: f2).

    ``{key: {'fixed', 'variable', 'reduction_pct', 'fixed_source', 'variable_source'}}`` with
    reduction = (fixed - variable) / fixed * 100. A source says where a value comes from:
    'rule' (the best design by the paper's rule), 'fallback' (no member meets the rule's std
    limits: the feasible member with the least f1 + f2), 'none' (no feasible member) or
    'population' (the mean over the feasible members). None when either run has no population.
    """
    pf, pv = fixed.last_population(), variable.last_population()
    if pf is None or pv is None:
        return None
    task = fixed.task
    bf, bv = best_member(pf, "fixed", task=task), best_member(pv, "variable", task=variable.task)
    out = {}

    def add(key, a, b, sa, sb):
        out[key] = {
            "fixed": a,
            "variable": b,
            "reduction_pct": reduction_pct(a, b),
            "fixed_source": sa,
            "variable_source": sb,
        }

    def source(b):
        return "none" if b is None else ("rule" if b.by_rule else "fallback")

    nan = float("nan")
    fa = task.objectives_of("F_A")
    for f in fa:
        add(f"best {f} (N)", bf.objectives[f] if bf else nan, bv.objectives[f] if bv else nan, source(bf), source(bv))

    def mean(pop, f):
        feas = np.asarray(pop["feasible"], dtype=bool)
        v = np.asarray(pop[f], dtype=float)[feas]
        return float(np.mean(v)) if len(v) else nan

    headline = {g.name for g in task.grasps if g.grasp_type.headline}  # the enveloping grasps
    for f, grasp, kind in task.objectives:
        if kind == "F_A" and grasp in headline:
            add(f"mean {f} of the last population (N)", mean(pf, f), mean(pv, f), "population", "population")
    return out


def seed_pairs(runs) -> list[tuple[int, Run, Run]]:
    """(seed, fixed run, variable run) for every seed that has exactly one run of each mode with
    a stored population, in seed order (the runs of a report share one task)."""
    by_seed: dict[int, dict[str, list]] = {}
    for r in runs:
        if r.last_population() is None:
            continue
        by_seed.setdefault(int(r.config.get("seed", -1)), {}).setdefault(r.mode, []).append(r)
    return [
        (seed, m["fixed"][0], m["variable"][0])
        for seed, m in sorted(by_seed.items())
        if len(m.get("fixed", [])) == 1 and len(m.get("variable", [])) == 1
    ]


def seed_comparison(runs) -> dict[str, Any] | None:
    """Variable vs fixed over seeds: each seed's :func:`reductions`, and per quantity the median
    and the range (min, max) over seeds of the fixed value, the variable value and the reduction
    (NaN-free values only; ``n`` says how many seeds had one). None without any seed pair."""
    pairs = seed_pairs(runs)
    if not pairs:
        return None
    computed = [(seed, reductions(f, v)) for seed, f, v in pairs]
    per_seed = [(seed, red) for seed, red in computed if red is not None and red]
    keys = list(per_seed[0][1]) if per_seed else []
    stats: dict[str, dict[str, Any]] = {}
    for k in keys:
        stats[k] = {}
        for col in ("fixed", "variable", "reduction_pct"):
            v = np.array([red[k][col] for _, red in per_seed], dtype=float)
            v = v[np.isfinite(v)]
            stats[k][col] = {
                "median": float(np.median(v)) if v.size else float("nan"),
                "min": float(v.min()) if v.size else float("nan"),
                "max": float(v.max()) if v.size else float("nan"),
                "n": int(v.size),
            }
    return {"seeds": [seed for seed, _ in per_seed], "per_seed": per_seed, "stats": stats}


def best_grasps(pop: Columns, best: Best, task: Task | None = None) -> dict[str, dict[str, float | bool | str]]:
    """The stored grasps of the best design: ``{grasp: {'F_A', 'F0', 'FL1', 'FL2', 'FL3', 'FR1'..,
    'norm', 'std', 'feasible', 'reason'}}`` from the population columns (no simulation)."""
    out = {}
    for o in (task or paper_task()).names:
        g: dict[str, float | bool | str] = {
            k: float(pop[f"{o}_{k}"][best.row]) for k in ("F_A", *FORCE_KEYS, "norm", "std")
        }
        g["feasible"] = bool(pop[f"{o}_feasible"][best.row])
        g["reason"] = str(pop[f"{o}_reason"][best.row])
        out[o] = g
    return out


def grasp_stats(pop: Columns, task: Task | None = None) -> dict[str, dict[str, float]]:
    """Per grasp of the task over a population: ``reached_share`` (its grasp reached F_C as a unique
    settled state) and, over those members, the lowest ``F_A_min`` and ``std_min`` (NaN: none)."""
    out = {}
    for o in (task or paper_task()).names:
        ok = np.asarray(pop[f"{o}_feasible"], dtype=bool)
        fa, sd = (np.asarray(pop[f"{o}_{k}"], dtype=float)[ok] for k in ("F_A", "std"))
        out[o] = {
            "reached_share": float(np.mean(ok)) if ok.size else float("nan"),
            "F_A_min": float(np.nanmin(fa)) if fa.size else float("nan"),
            "std_min": float(np.nanmin(sd)) if sd.size else float("nan"),
        }
    return out


__all__ = [
    "generation_stats",
    "grasp_stats",
    "best_member",
    "Best",
    "parameter_stats",
    "rule_empty_reason",
    "reductions",
    "best_grasps",
    "OBJECTIVES",
    "STD_LIMIT_N",
]


# ---------------------------------------------------------------- the answer, first


QUESTION = "Does variable joint stiffness lower the actuation force F_A the gripper needs?"


def _why_text(rows) -> str:
    """Why the rule selected nothing: the first fallback run's reason in full, the others' as
    'likewise' when they say the same but for their numbers."""
    import re

    whys = [
        (f"{r.mode} (seed {seed})", b.why_not)
        for seed, _, _, _, *pair in rows
        for r, b in pair
        if b and not b.by_rule and b.why_not
    ]
    if not whys:
        return "Why: docs/model.md, 'Why the paper's rule selects nothing'."
    shape = lambda w: re.sub(r"[0-9.]+", "#", w)  # noqa: E731 - the reason with its numbers blanked
    first_label, first = whys[0]
    text = f"Why, in {first_label}: {first[0].upper()}{first[1:].rstrip('.')}."
    same = [label for label, w in whys[1:] if shape(w) == shape(first)]
    other = [(label, w) for label, w in whys[1:] if shape(w) != shape(first)]
    if same:
        text += f" Likewise in {', '.join(same)}."
    text += "".join(f" In {label}: {w.rstrip('.')}." for label, w in other)
    return text


def _answer_rows(runs) -> list[tuple] | None:
    """Per seed (or one run per mode of different seeds, labelled "f/v"): (seed, best sum of the
    F_A objectives fixed, variable, the mean-F_A reductions, (fixed run, its best), (variable run,
    its best)); None without a fixed/variable pair."""
    pairs: list[tuple[Any, Run, Run]] = list(seed_pairs(runs))
    if not pairs:  # one run per mode of different seeds: compare them, saying so
        with_pop = [r for r in runs if r.last_population() is not None]
        f = [r for r in with_pop if r.mode == "fixed"]
        v = [r for r in with_pop if r.mode == "variable"]
        if len(f) != 1 or len(v) != 1:
            return None
        pairs = [(f"{f[0].config.get('seed', '?')}/{v[0].config.get('seed', '?')}", f[0], v[0])]
    task = pairs[0][1].task
    fa = task.objectives_of("F_A")
    rows = []
    for seed, rf, rv in pairs:
        bf = best_member(rf.final_population(), "fixed", task=task)
        bv = best_member(rv.final_population(), "variable", task=task)
        sf = sum(bf.objectives[f] for f in fa) if bf else float("nan")
        sv = sum(bv.objectives[f] for f in fa) if bv else float("nan")
        red = reductions(rf, rv) or {}
        mean_red = [v["reduction_pct"] for k, v in red.items() if k.startswith("mean ")]
        rows.append((seed, sf, sv, mean_red, (rf, bf), (rv, bv)))
    return rows


def answer_summary(
    runs,
    *,
    robust_shares: dict[int, float] | None = None,
    paper_mean_reduction_pct: float | None = None,
    buildable: dict[int, list[str]] | None = None,
) -> list[str] | None:
    """The report's first section as sentences: the answer to :data:`QUESTION` with its numbers
    (the best design's sum of F_A objectives, the paper's f1 + f2, fixed against variable; per
    seed and as a median over seeds), how the mean enveloping-grasp F_A reads beside it, how many
    seeds it rests on, whether the best designs are the rule's or fallbacks, how robust they are
    (``robust_shares``: id(run) -> feasible share under perturbations), whether they can be built as
    simulated (``buildable``: id(run) -> the reasons they cannot, fab/buildable.py; empty: they can),
    and what to read next.
    None when the runs hold no fixed/variable pair of one seed."""
    rows = _answer_rows(runs)
    if rows is None:
        return None
    task = rows[0][4][0].task
    total = " + ".join(task.objectives_of("F_A"))
    best_red = np.array([reduction_pct(sf, sv) for _, sf, sv, *_ in rows], dtype=float)
    n = len(rows)
    ok = best_red[np.isfinite(best_red)]
    out = []
    if not ok.size:
        out.append(f"No answer yet: no seed has a feasible design in both modes ({n} seed(s) run).")
        return out
    lower = int((ok > 0).sum())
    med = float(np.median(ok))
    if n == 1:
        _, sf, sv, *_ = rows[0]
        verdict = "Yes" if med > 0 else "No"
        where = "on this seed" if not isinstance(rows[0][0], str) else f"on these runs (seeds {rows[0][0]})"
        out.append(
            f"{verdict}, {where}: the best design needs {total} = {sv:.2f} N with variable stiffness "
            f"against {sf:.2f} N with fixed stiffness ({abs(med):.1f} % {'lower' if med > 0 else 'higher'})."
        )
    else:
        verdict = "Yes" if lower == ok.size else ("No" if lower == 0 else "Not on every seed")
        fx = np.array([r[1] for r in rows])
        vx = np.array([r[2] for r in rows])
        out.append(
            f"{verdict}: with variable stiffness the best design's {total} is lower on {lower} of {ok.size} "
            f"seeds, by {med:.1f} % (median; range {ok.min():.1f} to {ok.max():.1f} %); median "
            f"{np.nanmedian(vx):.2f} N variable against {np.nanmedian(fx):.2f} N fixed."
        )
    means = [m for r in rows for m in r[3] if np.isfinite(m)]
    if means:
        mm = float(np.median(means))
        paper = f" (the paper: {paper_mean_reduction_pct:g} % lower)" if paper_mean_reduction_pct is not None else ""
        agree = (mm > 0) == (med > 0)
        out.append(
            f"The mean F_A of the enveloping grasp over the feasible members of the last population is "
            f"{abs(mm):.1f} % {'lower' if mm > 0 else 'higher'} with variable stiffness{paper}"
            + (
                "."
                if agree
                else "; it reads the other way because it averages wherever the last population "
                "sits on the front, while the best design is one point at its low-force end."
            )
        )
    if n == 1:
        one = "one seed" if not isinstance(rows[0][0], str) else f"one run per mode (seeds {rows[0][0]})"
        out.append(
            f"This rests on {one}. One seed's best design at a small budget is a draw between basins "
            "(docs/optimisation.md, docs/notebook/); `gripperopt study --seeds 5` gives the spread."
        )
    else:
        out.append(f"This rests on {n} seeds ({', '.join(str(r[0]) for r in rows)}).")
    fallback = [f"{r.mode} (seed {seed})" for seed, _, _, _, *pair in rows for r, b in pair if b and not b.by_rule]
    limits, _ = rule_text(task)
    if fallback:
        out.append(
            f"Fallbacks: no member of {', '.join(fallback)} meets the paper's rule ({limits}), so the best "
            f"design there is the feasible member with the least {total}; the figures and tables marked "
            "'(fallback)' use it. " + _why_text(rows)
        )
    else:
        out.append(f"Every best design is the one the paper's rule selects ({limits}, least {total}).")
    if robust_shares:
        parts = []
        for seed, _, _, _, *pair in rows:
            for r, b in pair:
                if b is not None and id(r) in robust_shares:
                    parts.append(f"{r.mode} (seed {seed}) {100 * robust_shares[id(r)]:.0f} %")
        if parts:
            out.append(
                "How robust the best designs are (feasible share under the report's perturbations of "
                "stiffness, object size and target force): " + ", ".join(parts) + "; a design that rarely "
                "stays feasible is a weak basis for the comparison above."
            )
    if buildable:
        parts = []
        for seed, _, _, _, *pair in rows:
            for r, b in pair:
                if b is not None and id(r) in buildable:
                    why = buildable[id(r)]
                    parts.append(
                        f"{r.mode} (seed {seed}) "
                        + (
                            "yes"
                            if not why
                            else f"no ({why[0]}" + (f"; {len(why) - 1} more" if len(why) > 1 else "") + ")"
                        )
                    )
        if parts:
            made = any(r.task.build is not None for r in runs)
            out.append(
                "Can the best designs be built as simulated (gripperopt fabricate --check: no printed part in "
                "an object at a settled grasp, catalogue springs)? "
                + "; ".join(parts)
                + "."
                + ("" if made else " These runs did not ask for it; --buildable makes it two constraints.")
            )
    out.append(
        "Read next: Fig. 6 (the last populations' trade-offs), 'Best designs' (their forces), "
        "'Robustness of the best designs', and the run settings in the appendix."
    )
    return out
