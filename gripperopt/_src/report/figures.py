"""The report's figures (paper Figs 3-6) from stored runs, as PNG bytes (matplotlib Agg)."""

from __future__ import annotations

import io
import itertools
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..opt.store import Run  # noqa: E402
from ..sim.task import Task, paper_task  # noqa: E402
from .summary import best_member, generation_stats  # noqa: E402


def objective_label(task: Task, f: str) -> str:
    """``f1 = F_A(box) (N)``, ``f3 = σ(F, box) (N)``."""
    return f"{task.objective_label(f)} (N)"


OBJECTIVE_LABELS = {f: objective_label(paper_task(), f) for f in paper_task().objective_names}  # the paper's
MAX_PAIRS = 15  # more objectives than that many pairs: the pairs of each grasp's own objectives
# Fig. 6: variable magenta, fixed cyan; best: red star (fixed), blue square (variable)
MODE_COLOUR = {"fixed": "c", "variable": "m"}
BEST_MARKER = {"fixed": dict(marker="*", color="r", s=160), "variable": dict(marker="s", color="b", s=70)}


def png(fig) -> bytes:
    """The figure as PNG bytes; closes it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


CV_LABEL = "constraint violation cv\n(sum of N and mm terms)"


def _label(run: Run, labels: dict[int, str] | None) -> str:
    return (labels or {}).get(id(run), run.label)


def constraint_figure(runs: Sequence[Run], labels: dict[int, str] | None = None) -> bytes:
    """Fig. 3, one column per run: the population's mean and max constraint violation and its
    feasible share per generation (top), and the max and mean violation of the offspring
    evaluated in each generation on a log scale (bottom, its own panel: it is orders of
    magnitude larger and would flatten the population's curves).

    cv is pymoo's sum of the positive constraint values: N for the force constraints (8)-(10),
    mm for the finger length (7) and a share of the range for the bounds (11)."""
    fig, axes = plt.subplots(
        2, len(runs), figsize=(5.4 * len(runs), 6.4), squeeze=False, sharex="col", gridspec_kw={"height_ratios": [3, 2]}
    )
    for col, (run, letter) in enumerate(zip(runs, "abcdefgh")):
        ax, axo = axes[0, col], axes[1, col]
        pop = generation_stats(run.population, run.task)
        ev = generation_stats(run.evaluations, run.task) if run.evaluations else None
        g = pop["generation"]
        ax.plot(g, pop["cv_mean"], "b-", label="population mean cv")
        ax.plot(g, pop["cv_max"], "b:", label="population max cv")
        ax.set_ylabel(CV_LABEL, fontsize=9)
        ax.set_title(f"({letter}) {_label(run, labels)}", fontsize=10)
        ax.grid(True, lw=0.3)
        ax2 = ax.twinx()
        ax2.plot(g, 100 * pop["feasible_share"], "g-", alpha=0.6, label="feasible share (%)")
        ax2.set_ylim(-5, 105)
        ax2.set_ylabel("feasible members (%)", color="g", fontsize=9)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="best")
        if ev is not None and len(ev["generation"]):
            for key, style, name in (("cv_max", "k--", "offspring max cv"), ("cv_mean", "k-", "offspring mean cv")):
                v = np.asarray(ev[key], dtype=float)
                axo.plot(ev["generation"], np.where(v > 0, v, np.nan), style, lw=0.9, label=name)
            if np.any(np.asarray(ev["cv_max"]) > 0):
                axo.set_yscale("log")
            axo.legend(fontsize=8, loc="upper right")
        else:
            axo.text(0.5, 0.5, "no offspring stored", transform=axo.transAxes, ha="center", va="center")
        axo.set_ylabel("offspring cv (log)\n(zero: not drawn)", fontsize=9)
        axo.set_xlabel("generation")
        axo.grid(True, lw=0.3, which="both")
    fig.tight_layout()
    return png(fig)


def objectives_figure(run: Run, label: str | None = None) -> bytes:
    """Figs 4/5: min, median and inter-quartile band of every objective (the paper's f1..f4) over
    the feasible population per generation, two panels a row."""
    task = run.task
    names = task.objective_names
    st = generation_stats(run.population, task)
    g = st["generation"]
    nrows = (len(names) + 1) // 2
    fig, axes = plt.subplots(nrows, 2, figsize=(9, 3 * nrows), sharex=True, squeeze=False)
    for ax, f in zip(axes.ravel(), names):
        ax.fill_between(g, st[f"{f}_q25"], st[f"{f}_q75"], color="0.75", label="IQR")
        ax.plot(g, st[f"{f}_median"], "k-", label="median")
        ax.plot(g, st[f"{f}_min"], "b-", label="min")
        ax.set_ylabel(objective_label(task, f), fontsize=9)
        ax.grid(True, lw=0.3)
    for ax in axes.ravel()[len(names) :]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("generation")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"Objectives over generations, {label or run.label} (feasible members)", fontsize=11)
    fig.tight_layout()
    return png(fig)


def pareto_figure(runs: Sequence[Run], labels: dict[int, str] | None = None) -> bytes:
    """Fig. 6: pairwise scatter of the objectives (the paper's f1..f4) of the last population of
    each run (of one task), best designs marked. With more than MAX_PAIRS pairs, only the pairs
    of one grasp's F_A and σ."""
    task = runs[0].task if runs else paper_task()
    pairs = list(itertools.combinations(task.objective_names, 2))
    if len(pairs) > MAX_PAIRS:
        by_grasp = {g: [f for f, name, _ in task.objectives if name == g] for g in task.names}
        pairs = [(fs[0], fs[1]) for fs in by_grasp.values() if len(fs) == 2] or pairs[:MAX_PAIRS]
    ncols = min(3, len(pairs))
    nrows = (len(pairs) + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(4 * ncols, 3.6 * nrows), squeeze=False)
    for ax in axes.ravel()[len(pairs) :]:
        ax.axis("off")
    for run in runs:
        pop = run.last_population()
        if pop is None:
            continue
        feas = np.asarray(pop["feasible"], dtype=bool)
        best = best_member(pop, run.mode, task=run.task)
        for ax, (a, b) in zip(axes.ravel(), pairs):
            x, y = np.asarray(pop[a], dtype=float), np.asarray(pop[b], dtype=float)
            ax.scatter(x[feas], y[feas], s=9, c=MODE_COLOUR.get(run.mode, "k"), alpha=0.7, label=_label(run, labels))
            if (~feas).any():
                ax.scatter(
                    x[~feas],
                    y[~feas],
                    s=9,
                    facecolors="none",
                    edgecolors=MODE_COLOUR.get(run.mode, "k"),
                    alpha=0.5,
                    label=f"{_label(run, labels)}, infeasible",
                )
            if best is not None:
                ax.scatter(
                    [best.objectives[a]],
                    [best.objectives[b]],
                    zorder=5,
                    edgecolors="k",
                    linewidths=0.5,
                    label=f"best {run.mode}",
                    **BEST_MARKER.get(run.mode, dict(marker="D", color="k", s=60)),
                )
            ax.set_xlabel(objective_label(task, a), fontsize=8)
            ax.set_ylabel(objective_label(task, b), fontsize=8)
            ax.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("objectives of the last population", fontsize=10)
    fig.tight_layout()
    return png(fig)


__all__ = ["constraint_figure", "objectives_figure", "pareto_figure", "png"]


def robustness_figure(result, *, title: str = "") -> bytes:
    """Histograms of F_A and σ(F) per grasp under the perturbations, the nominal value marked."""
    grasps = list(result.F_A)
    fig, axes = plt.subplots(2, len(grasps), figsize=(4.2 * len(grasps), 6.2), squeeze=False)
    for j, g in enumerate(grasps):
        nominal = result.nominal.grasps[g]
        for i, (key, arr, label) in enumerate((("F_A", result.F_A[g], "F_A (N)"), ("std", result.std[g], "σ(F) (N)"))):
            ax = axes[i, j]
            ok = arr[np.isfinite(arr)]
            if ok.size:
                ax.hist(ok, bins=min(20, max(5, ok.size // 3)), color="0.6")
            if nominal.feasible:
                ax.axvline(nominal.F_A if key == "F_A" else nominal.std, color="r", label="nominal design")
                ax.legend(fontsize=8)
            ax.set_xlabel(f"{g}: {label}")
            ax.set_ylabel("samples")
            ax.set_title(f"{g}: {100 * np.mean(result.reached[g]):.0f} % reach F_C", fontsize=10)
    p = result.perturbation
    fig.suptitle(
        (title + "\n" if title else "")
        + f"{result.samples} samples (seed {result.seed}): stiffness ±{100 * p.stiffness_rel:g} %, "
        f"object sizes ±{p.size_mm:g} mm, F_C ±{p.force_n:g} N; feasible {100 * result.feasible_share:.0f} %",
        fontsize=10,
    )
    fig.tight_layout()
    return png(fig)
