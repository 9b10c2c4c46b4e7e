"""The report's figures (paper Figs 3-6) from stored runs, as PNG bytes (matplotlib Agg)."""

from __future__ import annotations

import io
import itertools
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .summary import OBJECTIVES, Run, best_member, generation_stats  # noqa: E402

OBJECTIVE_LABELS = {
    "f1": "f1 = F_A(box) (N)",
    "f2": "f2 = F_A(cylinder) (N)",
    "f3": "f3 = σ(F, box) (N)",
    "f4": "f4 = σ(F, cylinder) (N)",
}
# Fig. 6: variable magenta, fixed cyan; best: red star (fixed), blue square (variable)
MODE_COLOUR = {"fixed": "c", "variable": "m"}
BEST_MARKER = {"fixed": dict(marker="*", color="r", s=160), "variable": dict(marker="s", color="b", s=70)}


def png(fig) -> bytes:
    """The figure as PNG bytes; closes it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def constraint_figure(runs: Sequence[Run]) -> bytes:
    """Fig. 3: mean and max constraint violation and feasible share per generation, one panel per run."""
    fig, axes = plt.subplots(1, len(runs), figsize=(5.2 * len(runs), 3.6), squeeze=False)
    for ax, run, letter in zip(axes[0], runs, "abcdefgh"):
        pop = generation_stats(run.population)
        ev = generation_stats(run.evaluations) if run.evaluations else None
        g = pop["generation"]
        ax.plot(g, pop["cv_mean"], "b-", label="population mean cv")
        ax.plot(g, pop["cv_max"], "b:", label="population max cv")
        if ev is not None and len(ev["generation"]):
            ax.plot(ev["generation"], ev["cv_max"], "k--", lw=0.8, label="offspring max cv")
        ax.set_xlabel("generation")
        ax.set_ylabel("constraint violation cv")
        ax.set_title(f"({letter}) {run.label}", fontsize=9)
        ax2 = ax.twinx()
        ax2.plot(g, 100 * pop["feasible_share"], "g-", alpha=0.6, label="feasible share (%)")
        ax2.set_ylim(-5, 105)
        ax2.set_ylabel("feasible members (%)", color="g")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
    fig.tight_layout()
    return png(fig)


def objectives_figure(run: Run) -> bytes:
    """Figs 4/5: min, median and inter-quartile band of f1..f4 over the feasible population per generation."""
    st = generation_stats(run.population)
    g = st["generation"]
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for ax, f in zip(axes.ravel(), OBJECTIVES):
        ax.fill_between(g, st[f"{f}_q25"], st[f"{f}_q75"], color="0.75", label="IQR")
        ax.plot(g, st[f"{f}_median"], "k-", label="median")
        ax.plot(g, st[f"{f}_min"], "b-", label="min")
        ax.set_ylabel(OBJECTIVE_LABELS[f], fontsize=8)
        ax.grid(True, lw=0.3)
    for ax in axes[1]:
        ax.set_xlabel("generation")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"objectives over generations, {run.label} (feasible members)", fontsize=10)
    fig.tight_layout()
    return png(fig)


def pareto_figure(runs: Sequence[Run]) -> bytes:
    """Fig. 6: pairwise scatter of f1..f4 of the last population of each run, best designs marked."""
    pairs = list(itertools.combinations(OBJECTIVES, 2))
    fig, axes = plt.subplots(2, 3, figsize=(12, 7.2))
    for run in runs:
        pop = run.last_population()
        if pop is None:
            continue
        feas = np.asarray(pop["feasible"], dtype=bool)
        best = best_member(pop, run.mode)
        for ax, (a, b) in zip(axes.ravel(), pairs):
            x, y = np.asarray(pop[a], dtype=float), np.asarray(pop[b], dtype=float)
            ax.scatter(x[feas], y[feas], s=9, c=MODE_COLOUR.get(run.mode, "k"), alpha=0.7, label=f"{run.label}")
            if (~feas).any():
                ax.scatter(x[~feas], y[~feas], s=9, facecolors="none", edgecolors=MODE_COLOUR.get(run.mode, "k"),
                           alpha=0.5, label=f"{run.label}, infeasible")
            if best is not None:
                ax.scatter([best.objectives[a]], [best.objectives[b]], zorder=5, edgecolors="k", linewidths=0.5,
                           label=f"best {run.mode}", **BEST_MARKER.get(run.mode, dict(marker="D", color="k", s=60)))
            ax.set_xlabel(OBJECTIVE_LABELS[a], fontsize=8)
            ax.set_ylabel(OBJECTIVE_LABELS[b], fontsize=8)
            ax.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("objectives of the last population", fontsize=10)
    fig.tight_layout()
    return png(fig)


__all__ = ["constraint_figure", "objectives_figure", "pareto_figure", "png"]
