"""What a checkpoint holds of the NSGA-II state, as data: :func:`capture` and :func:`restore`.

A checkpoint is numbers and JSON, never objects (store.py writes it as ``checkpoint.npz``,
read with ``allow_pickle=False``): on resume the algorithm is made again from the run's
config.toml (``make_algorithm`` and ``setup`` with the problem), and only its state is put
back. Opening a run folder from anyone therefore runs none of their code.

The state that decides the rest of a pymoo 0.6.2 NSGA-II run, after generation g:

- the population, member by member: the optimiser's vector ``X``, ``F``, ``G``, ``H`` (empty:
  no equality constraints), ``CV``, the survival's ``rank`` and ``crowding`` (the binary
  tournament reads them), the generation it was born in (``n_gen``, ``n_iter``), which values
  were evaluated, and its result row (not in the checkpoint: the same rows, in the same order,
  are ``population/gen_g.parquet``, which is written before the checkpoint);
- ``algorithm.random_state``, the Generator every operator draws from
  (``bit_generator.state``, a JSON-able dict), and numpy's global state (unused by pymoo 0.6.2;
  kept as before);
- pymoo's generation counter ``n_iter`` and the evaluator's ``n_eval``;
- the epsilon survival's ``eps0`` (the mean CV of the initial population) and the length
  ``n_gen`` of its schedule (fixed by the run's first n_gen, so that an extended run keeps it).

Everything else (operators, termination, the optimum, which is made from the population) is
made from the config or is recomputed. :func:`capture` refuses a state it does not know
(a member datum or an ``algorithm.data`` entry besides those above), so a pymoo upgrade that
adds some shows up at the first checkpoint instead of as a resume that differs.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

FORMAT = 1  # the checkpoint's format (meta "format")
MEMBER_ARRAYS = ("X", "F", "G", "H", "CV")  # pymoo's values of each member
MEMBER_DATA = ("rank", "crowding", "n_gen", "n_iter")  # pymoo's data of each member
ROW = "row"  # each member's result row (population/gen_g.parquet)
SURVIVAL_STATE = ("eps0", "n_gen")  # EpsilonRankAndCrowding's state between generations


class CheckpointError(RuntimeError):
    """An algorithm state that :func:`capture` cannot store, or a stored one that does not fit."""


def capture(
    algorithm, *, generation: int, elapsed_s: float, evaluations: int, np_random_state: tuple | None = None
) -> dict[str, Any]:
    """The algorithm's state after ``generation`` as a checkpoint dict: JSON-able values and, under
    ``"members"``, one numpy array per member field (store.write_checkpoint writes it)."""
    pop = algorithm.pop
    extra = sorted({k for ind in pop for k in ind.data} - set(MEMBER_DATA) - {ROW})
    if extra:
        raise CheckpointError(f"the population carries data a checkpoint does not store: {', '.join(extra)}")
    if algorithm.data:
        raise CheckpointError(
            f"the algorithm carries data a checkpoint does not store: {', '.join(map(str, algorithm.data))}"
        )
    members = {k: np.asarray(pop.get(k)) for k in MEMBER_ARRAYS}
    for k in MEMBER_DATA:  # a member the survival added past eps by CV alone may have no rank yet
        has = np.array([k in ind.data for ind in pop], dtype=bool)
        fill = 0.0 if k == "crowding" else 0
        members[k] = np.array([ind.data.get(k, fill) for ind in pop], dtype=float if k == "crowding" else np.int64)
        members[f"has_{k}"] = has
    survival = {k: getattr(algorithm.survival, k) for k in SURVIVAL_STATE if hasattr(algorithm.survival, k)}
    if "eps0" in survival and survival["eps0"] is not None:
        survival["eps0"] = float(survival["eps0"])
    rs: Any = np.random.get_state() if np_random_state is None else np_random_state
    return {
        "format": FORMAT,
        "generation": int(generation),
        "elapsed_s": float(elapsed_s),
        "evaluations": int(evaluations),
        "n_iter": int(algorithm.n_iter),
        "n_eval": int(algorithm.evaluator.n_eval),
        "random_state": _jsonable(algorithm.random_state.bit_generator.state),
        "np_random_state": {"name": rs[0], "pos": int(rs[2]), "has_gauss": int(rs[3]), "cached_gaussian": float(rs[4])},
        "survival": survival,
        "evaluated": sorted({k for ind in pop for k in ind.evaluated}),
        "members": {**members, "np_random_key": np.asarray(rs[1], dtype=np.uint32)},
    }


def restore(algorithm, state: dict[str, Any], rows: list[dict]) -> None:
    """Puts ``state`` (from :func:`capture`) and the members' result ``rows`` back into ``algorithm``,
    made by ``make_algorithm`` and set up with the run's problem, and numpy's global state.
    Raises :class:`CheckpointError` when they do not fit the algorithm."""
    from pymoo.core.population import Population

    m = state["members"]
    n, n_var = len(m["X"]), algorithm.problem.n_var
    if m["X"].ndim != 2 or m["X"].shape[1] != n_var:
        got = m["X"].shape[1] if m["X"].ndim == 2 else "no"  # (not the shape's tuple, "(3,)")
        raise CheckpointError(f"its population has {got} variables; the run's problem has {n_var}")
    if len(rows) != n:
        raise CheckpointError(f"its population has {n} members; the population file has {len(rows)} rows")
    pop = Population.new(**{k: m[k] for k in MEMBER_ARRAYS})
    for i, ind in enumerate(pop):
        for k in MEMBER_DATA:
            if m[f"has_{k}"][i]:
                ind.data[k] = m[k][i].item() if k != "crowding" else m[k][i]
        ind.data[ROW] = rows[i]
        ind.evaluated = set(state["evaluated"])
    algorithm.pop = pop
    algorithm.is_initialized = True
    algorithm.start_time = time.time()  # pymoo's result() reads it; nothing depends on it
    algorithm.n_iter = int(state["n_iter"])
    algorithm.evaluator.n_eval = int(state["n_eval"])
    algorithm.random_state.bit_generator.state = state["random_state"]
    for k, v in state["survival"].items():
        if not hasattr(algorithm.survival, k):
            raise CheckpointError(f"it holds the survival's {k}, which the run's survival does not have")
        setattr(algorithm.survival, k, v)
    algorithm._set_optimum()
    r = state["np_random_state"]
    np.random.set_state((r["name"], m["np_random_key"], r["pos"], r["has_gauss"], r["cached_gaussian"]))


def from_pickled(state: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint dict from the pickled state an older gripperopt wrote ({"algorithm",
    "np_random_state", "generation", "elapsed_s", "evaluations"})."""
    return capture(
        state["algorithm"],
        generation=state["generation"],
        elapsed_s=state["elapsed_s"],
        evaluations=state["evaluations"],
        np_random_state=state["np_random_state"],
    )


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (np.integer,)):
        return int(v)
    return v
