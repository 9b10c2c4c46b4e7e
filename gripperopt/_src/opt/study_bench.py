"""Throughput of a whole optimisation study: designs/s through the real NSGA-II loop.

``run_study_bench()`` runs ``pop`` x ``gens`` (default 1000 x 2) of the fixed mode into
throw-away run folders, once per worker count, and returns a JSON-able dict with
designs/s, the share of wall time spent outside the simulator (NSGA-II, Parquet,
checkpoint, process transfer, idle workers), the parallel efficiency and the projected
wall time of the paper's 1000 x 500 study.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Sequence


def run_study_bench(
    *, pop: int = 1000, gens: int = 2, workers: Sequence[int] = (1, 2), seed: int = 0, mode: str = "fixed"
) -> dict:
    from . import store
    from .optimize import make_config, run_optimization
    from .runners import LocalPoolRunner, SerialRunner

    cfg = make_config(mode=mode, preset="paper", pop_size=pop, n_gen=gens, seed=seed)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for w in workers:
            run = Path(tmp) / f"w{w}"
            runner = SerialRunner() if w == 1 else LocalPoolRunner(w)
            with runner:
                if isinstance(runner, LocalPoolRunner):  # start the pool outside the timing
                    runner.warm_up()
                t0 = time.perf_counter()
                run_optimization(cfg, run, runner=runner, progress=False)
                wall = time.perf_counter() - t0
            ev = store.table_to_arrays(store.read_evaluations(run))
            sim = float(ev["eval_time_s"].sum())
            n = len(ev["eval_time_s"])
            results.append(
                {
                    "workers": w,
                    "designs": n,
                    "wall_s": round(wall, 2),
                    "designs_per_s": round(n / wall, 2),
                    "mean_eval_ms": round(1e3 * sim / n, 2),
                    "share_outside_simulator": round(1.0 - sim / (w * wall), 4),
                    "feasible_share": round(float(ev["feasible"].mean()), 4),
                }
            )
    base = results[0]["designs_per_s"] / results[0]["workers"]
    for r in results:
        r["parallel_efficiency"] = round(r["designs_per_s"] / (base * r["workers"]), 3)
    best = max(results, key=lambda r: r["designs_per_s"])
    total = 1000 * 500
    return {
        "machine_cpus": os.cpu_count(),
        "mode": mode,
        "pop": pop,
        "gens": gens,
        "runs": results,
        "projection_1000x500": {
            "workers": best["workers"],
            "designs": total,
            "wall_h": round(total / best["designs_per_s"] / 3600, 2),
        },
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run_study_bench(), indent=2))
