"""`gripperopt bench`: wall time per design evaluation on one core."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from .design_space import Design, design_from_dict, random_designs
from .evaluate import evaluate
from . import native
from .numerics import default_config


FEASIBLE_DESIGNS = Path(__file__).with_name("feasible_designs.json")


def feasible_designs() -> list[Design]:
    """The shipped set of designs from a converged, feasible population (both modes)."""
    return [design_from_dict(d) for d in json.loads(FEASIBLE_DESIGNS.read_text())["designs"]]


def run_bench(
    n: int,
    *,
    seed: int = 0,
    mode: str = "variable",
    feasible: bool = False,
    progress: bool = True,
    closing: str = "fast",
) -> dict:
    """Evaluates ``n`` designs (both grasps) in this process; returns the statistics. The designs
    are seeded random ones of ``mode``, or with ``feasible`` the first ``n`` of the shipped set
    from a converged feasible population (at most 100, both modes); ``closing``: the closing speed
    (numerics.CLOSINGS)."""
    num = default_config(closing=closing)
    if feasible:
        pool = feasible_designs()
        n = min(n, len(pool))
        designs, mode = pool[:n], "converged-population"
    else:
        designs = random_designs(n, mode, seed=seed)
    evaluate(designs[0], numerics=num)  # warm-up: imports, first compile
    times, steps, forwards, grasp_ok = [], [], [], {"box": 0, "cylinder": 0}
    n_feasible = 0
    t_start = time.perf_counter()
    for i, d in enumerate(designs):
        t0 = time.perf_counter()
        ev = evaluate(d, numerics=num)
        times.append(time.perf_counter() - t0)
        n_feasible += ev.feasible
        for name, g in ev.grasps.items():
            steps.append(g.steps)
            forwards.append(g.forwards)
            grasp_ok[name] += g.feasible
        if progress and (i + 1) % max(1, n // 10) == 0:
            print(f"  {i + 1}/{n} designs, {time.perf_counter() - t_start:.1f} s", flush=True)
    t = np.array(times) * 1e3
    return {
        "designs": n,
        "seed": seed,
        "mode": mode,
        "closing": closing,
        "median_ms": float(np.median(t)),
        "p90_ms": float(np.percentile(t, 90)),
        "mean_ms": float(np.mean(t)),
        "median_steps_per_grasp": float(np.median(steps)),
        "median_forwards_per_grasp": float(np.median(forwards)),
        "p90_steps_per_grasp": float(np.percentile(steps, 90)),
        "feasible_share": n_feasible / n,
        "grasp_reached_target_share": {k: v / n for k, v in grasp_ok.items()},
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "kernels": native.status(),  # compiled or Python (and why): the timing depends on it
    }


def format_bench(r: dict) -> str:
    return "\n".join(
        [
            (
                f"{r['designs']} designs of a converged feasible population (shipped set), both grasps each, one core:"
                if r["mode"] == "converged-population"
                else f"{r['designs']} random {r['mode']} designs (seed {r['seed']}), both grasps each, one core:"
            )
            + f" the {r.get('closing', 'fast')} close",
            f"  wall time per design: median {r['median_ms']:.2f} ms, 90th percentile {r['p90_ms']:.2f} ms",
            f"  steps per grasp: median {r['median_steps_per_grasp']:.0f}, 90th percentile {r['p90_steps_per_grasp']:.0f}; "
            f"mj_forward per grasp: median {r['median_forwards_per_grasp']:.0f}",
            f"  feasible designs: {100 * r['feasible_share']:.1f} %; grasps reaching |F| = 2 N: "
            + ", ".join(f"{k} {100 * v:.0f} %" for k, v in r["grasp_reached_target_share"].items()),
            f"  {r['kernels']}",
        ]
    )
