"""What the robust-design option costs per design (docs/tasks.md, "Robust designs (study option)").

Evaluates N nominally feasible designs (the shipped converged set) and N seeded random ones
(nearly all infeasible) through the optimiser's row function, with the option off and with K
perturbations, in this process; prints the evaluations and the median wall time per design.

    python benchmarks/robust_cost.py [N] [K ...]      (default: 6 designs of each, K = 5 20)
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

import gripperopt as g


def main(n: int = 6, ks: tuple[int, ...] = (5, 20)) -> None:
    feasible = [d for d in g.feasible_designs() if d.mode == "fixed"][:n]
    random = g.random_designs(n, "fixed", seed=11)
    groups = {
        "feasible": np.array([g.design_to_vector(d) for d in feasible]),
        "random": np.array([g.design_to_vector(d) for d in random]),
    }
    g.problem.evaluate_rows(groups["feasible"][:1], "fixed")  # warm: imports, first scenes
    print(f"{'K':>3} {'designs':>9} {'nominally feasible':>19} {'evaluations/design':>19} {'median ms/design':>17}")
    for k in (0, *ks):
        robust = g.make_config(mode="fixed", robustness={"samples": k}).robust
        for name, X in groups.items():
            rows = []
            for x in X:  # one at a time, for the time of each
                t0 = time.perf_counter()
                rows += g.problem.evaluate_rows(x[None], "fixed", robust=robust)
                rows[-1]["wall"] = time.perf_counter() - t0
            nominal = sum(1 for r in rows if not k or math.isfinite(r["robust_share"]))
            evals = sum(1 + (k if k and math.isfinite(r["robust_share"]) else 0) for r in rows) / len(rows)
            ms = statistics.median(r["wall"] for r in rows) * 1e3
            shares = [round(r["robust_share"], 2) for r in rows if k and math.isfinite(r["robust_share"])]
            print(
                f"{k:>3} {name:>9} {nominal if k else '-':>19} {evals:>19.1f} {ms:>17.1f}"
                + (f"   shares {shares}" if shares else "")
            )


if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:]]
    main(*(args[:1] or [6]), *([tuple(args[1:])] if len(args) > 1 else []))
