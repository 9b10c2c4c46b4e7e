"""How much of a population depends on the closing speed? `python benchmarks/closing_share.py RUN...`

For each run folder: its last population, every member's grasps simulated with the fast close and
with the slow one (the run's physics and task otherwise; the uniqueness / convergence check of each
close included), and counted as in ``gripperopt evaluate --closing both``
(``sim.evaluate.closing_agreement``: F_A more than 2 % apart, or one holds and the other does not).
Prints per run and grasp the members that agree, the ones that disagree and how, and the mean F_A
of the held grasps under each close; ``--workers`` processes (default 2); ``--only N`` members;
``--weight W`` gives the object a weight of W N in both closes (``object_weight``, docs/model.md,
"The object's weight"; the run's own physics otherwise).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import gripperopt
from gripperopt import closing_agreement, grasp_to_dict, run_numerics, store


def _member(args: tuple[dict, dict, str]) -> dict:
    design_dict, physics, run = args
    info = store.open_run(run)
    task = info.task
    d = gripperopt.design_from_dict(design_dict, check_bounds=False)
    num = run_numerics(physics)
    out = {}
    for g in task.grasps:
        both = {
            c: grasp_to_dict(gripperopt.grasp(d, g, numerics=dataclasses.replace(num, closing=c)))
            for c in ("fast", "slow")
        }
        out[g.name] = {**closing_agreement(both["fast"], both["slow"]), "fast": both["fast"], "slow": both["slow"]}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", type=int, default=None)
    ap.add_argument("--weight", type=float, default=None, help="the object's weight (N) in both closes")
    a = ap.parse_args(argv)
    for run in a.runs:
        info = store.open_run(run)
        pop = store.table_to_arrays(store.read_population(run))
        names = [p.name for p in gripperopt.parameters(info.mode)]
        n = len(pop[names[0]])
        members = [{"mode": info.mode, **{k: float(pop[k][i]) for k in names}} for i in range(n)][: a.only]
        physics = dict(info.config.get("physics") or {})
        if a.weight is not None:
            physics["object_weight"] = a.weight
        t0 = time.perf_counter()
        with ProcessPoolExecutor(a.workers) as ex:
            rows = list(ex.map(_member, [(m, physics, run) for m in members], chunksize=4))
        weight = f", object weight {a.weight:g} N" if a.weight is not None else ""
        print(f"{run}: {len(rows)} members of the last population{weight}, {time.perf_counter() - t0:.0f} s")
        for g in info.task.grasps:
            got = [r[g.name] for r in rows]
            agree = sum(x["agree"] for x in got)
            apart = sum(1 for x in got if not x["agree"] and x["rel"] is not None)
            fast_only = sum(1 for x in got if x["why"] == "held by the fast close only")
            slow_only = sum(1 for x in got if x["why"] == "held by the slow close only")
            fa = [x["fast_F_A"] for x in got if x["fast_F_A"] is not None]
            sa = [x["slow_F_A"] for x in got if x["slow_F_A"] is not None]
            print(
                f"  {g.name}: agree {agree}, F_A > 2 % apart {apart}, held by the fast close only {fast_only}, "
                f"by the slow only {slow_only}; mean F_A of the held grasps fast {np.mean(fa):.2f} N "
                f"({len(fa)}), slow {np.mean(sa):.2f} N ({len(sa)})"
            )
        feasible = np.asarray(pop["feasible"], dtype=bool)[: len(rows)]
        every = [all(r[g.name]["agree"] for g in info.task.grasps) for r in rows]
        print(
            f"  members whose every grasp agrees: {sum(every)} of {len(rows)}; of the run's feasible members "
            f"{sum(e for e, f in zip(every, feasible) if f)} of {int(feasible.sum())}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
