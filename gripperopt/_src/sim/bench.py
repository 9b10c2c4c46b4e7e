"""`gripperopt bench`: wall time per design evaluation on one core."""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from .design_space import random_designs
from .evaluate import evaluate


def run_bench(n: int, *, seed: int = 0, mode: str = "variable", progress: bool = True) -> dict:
    """Evaluates ``n`` random designs (both grasps) in this process; returns the statistics."""
    designs = random_designs(n, mode, seed=seed)
    evaluate(designs[0])  # warm-up: imports, first compile
    times, steps, feasible, grasp_ok = [], [], 0, {"box": 0, "cylinder": 0}
    t_start = time.perf_counter()
    for i, d in enumerate(designs):
        t0 = time.perf_counter()
        ev = evaluate(d)
        times.append(time.perf_counter() - t0)
        feasible += ev.feasible
        for name, g in ev.grasps.items():
            steps.append(g.steps)
            grasp_ok[name] += g.feasible
        if progress and (i + 1) % max(1, n // 10) == 0:
            print(f"  {i + 1}/{n} designs, {time.perf_counter() - t_start:.1f} s", flush=True)
    t = np.array(times) * 1e3
    return {
        "designs": n,
        "seed": seed,
        "mode": mode,
        "median_ms": float(np.median(t)),
        "p90_ms": float(np.percentile(t, 90)),
        "mean_ms": float(np.mean(t)),
        "median_steps_per_grasp": float(np.median(steps)),
        "p90_steps_per_grasp": float(np.percentile(steps, 90)),
        "feasible_share": feasible / n,
        "grasp_reached_target_share": {k: v / n for k, v in grasp_ok.items()},
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
    }


def format_bench(r: dict) -> str:
    return "\n".join([
        f"{r['designs']} random {r['mode']} designs (seed {r['seed']}), both grasps each, one core:",
        f"  wall time per design: median {r['median_ms']:.2f} ms, 90th percentile {r['p90_ms']:.2f} ms",
        f"  steps per grasp: median {r['median_steps_per_grasp']:.0f}, 90th percentile {r['p90_steps_per_grasp']:.0f}",
        f"  feasible designs: {100 * r['feasible_share']:.1f} %; grasps reaching |F| = 2 N: "
        + ", ".join(f"{k} {100 * v:.0f} %" for k, v in r["grasp_reached_target_share"].items()),
    ])
