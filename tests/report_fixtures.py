"""A small synthetic run store (pyarrow only) for the report tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from gripperopt import record
from gripperopt import bounds, parameters


def population_columns(mode: str, n: int, generation: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Plausible random columns of one generation, each of shape (n,)."""
    lo, hi = bounds(mode)
    x = lo + rng.random((n, len(lo))) * (hi - lo)
    cols: dict[str, np.ndarray] = {
        "generation": np.full(n, generation, dtype=np.int32),
        "index": np.arange(n, dtype=np.int32),
        "mode": np.array([mode] * n, dtype=object),
    }
    for j, p in enumerate(parameters(mode)):
        cols[p.name] = x[:, j]
    scale = 1.0 if mode == "fixed" else 0.85
    cols["f1"] = scale * rng.uniform(15, 30, n)
    cols["f2"] = scale * rng.uniform(8, 20, n)
    cols["f3"] = rng.uniform(0.05, 0.6, n)
    cols["f4"] = rng.uniform(0.05, 0.6, n)
    g = rng.normal(-0.5, 0.5, (n, len(record.CONSTRAINTS))) - 0.3 * generation
    for j, c in enumerate(record.CONSTRAINTS):
        cols[record.constraint_column(c)] = g[:, j]
    cols["cv"] = np.maximum(g, 0).sum(axis=1)
    cols["feasible"] = cols["cv"] == 0
    cols["reason"] = np.array(["" if f else "constraint violated" for f in cols["feasible"]], dtype=object)
    for o in record.OBJECTS:
        cols[f"{o}_F_A"] = cols["f1" if o == "box" else "f2"]
        cols[f"{o}_norm"] = rng.uniform(1.9, 2.1, n)
        cols[f"{o}_std"] = cols["f3" if o == "box" else "f4"]
        cols[f"{o}_feasible"] = np.ones(n, dtype=bool)
        cols[f"{o}_reason"] = np.array([""] * n, dtype=object)
        cols[f"{o}_steps"] = rng.integers(100, 1000, n).astype(np.int32)
        for k in record.FORCE_KEYS:
            cols[f"{o}_{k}"] = rng.uniform(0, 1.5, n)
    cols["eval_time_s"] = rng.uniform(0.1, 0.5, n)
    return cols


def write_gen(run: Path, kind: str, generation: int, cols: dict[str, np.ndarray]) -> None:
    """Writes the columns as the store does: rows of the result record, through its schema."""
    (run / kind).mkdir(parents=True, exist_ok=True)
    n = len(cols["generation"])
    rows = [{k: v[i].item() if hasattr(v[i], "item") else v[i] for k, v in cols.items()} for i in range(n)]
    mode = str(cols["mode"][0])
    pq.write_table(record.rows_to_table(rows, mode, generation), run / kind / f"gen_{generation:05d}.parquet")


def make_run(root: Path, mode: str, *, n_gen: int = 3, pop: int = 12, seed: int = 0, done: int | None = None) -> Path:
    """A run folder with ``done`` (default n_gen) complete generations; returns its path."""
    rng = np.random.default_rng(seed)
    run = root / f"run_{mode}"
    run.mkdir(parents=True)
    done = n_gen if done is None else done
    (run / "config.toml").write_text(
        f'mode = "{mode}"\npreset = "tiny"\npop_size = {pop}\nn_gen = {n_gen}\nseed = {seed}\n'
        f'created = "2024-01-01T00:00:00"\n\n[versions]\ngripperopt = "0.1.0"\nmujoco = "4.0.1"\n'
    )
    for g in range(done):
        write_gen(run, "evaluations", g, population_columns(mode, pop, g, rng))
        write_gen(run, "population", g, population_columns(mode, pop, g, rng))
    (run / "status.json").write_text(
        json.dumps(
            {
                "mode": mode,
                "generations_done": done,
                "n_gen": n_gen,
                "pop_size": pop,
                "finished": done == n_gen,
                "elapsed_s": 12.5 * done,
                "evaluations": pop * done,
                "updated": "2024-01-01T00:01:00",
            }
        )
    )
    return run
