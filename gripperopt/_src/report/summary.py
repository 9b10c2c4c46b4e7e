"""Reading a run folder and summarising it: per-generation statistics, the best
design by the paper's rule, parameter statistics and the fixed-vs-variable
reductions. No simulation happens here.

A run folder holds ``config.toml``, ``status.json``,
``evaluations/gen_NNNNN.parquet`` (every design evaluated in generation g) and
``population/gen_NNNNN.parquet`` (the survivors after generation g). All
parquet access goes through :func:`_load_generations`, the one place to adapt
when the store's format changes.
"""

from __future__ import annotations

import dataclasses
import json
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..sim.design_space import Design, design_from_dict, parameters
from ..opt.store import generations_done

OBJECTIVES = ("f1", "f2", "f3", "f4")
STD_LIMIT_N = 0.3  # paper Section III-A: f3 and f4 below 0.3 N
_GEN_FILE = re.compile(r"^gen_(\d+)\.parquet$")

Columns = dict[str, np.ndarray]  # column name -> array of shape (n_members,)


class RunError(ValueError):
    """A folder that is not a readable run. The message is one line."""


def _load_generations(run_dir: Path, kind: str) -> dict[int, Columns]:
    """``{generation: columns}`` of ``run_dir/kind/gen_*.parquet`` (kind: 'population'|'evaluations')."""
    import pyarrow.parquet as pq

    folder = run_dir / kind
    out: dict[int, Columns] = {}
    if not folder.is_dir():
        return out
    for f in sorted(folder.iterdir()):
        m = _GEN_FILE.match(f.name)
        if not m:
            continue
        try:
            table = pq.read_table(f)
        except Exception as e:  # truncated file of a killed run, etc.
            raise RunError(f"cannot read '{f}': {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
        out[int(m.group(1))] = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    return out


@dataclasses.dataclass
class Run:
    """One stored optimisation run, read into memory."""

    path: Path
    mode: str
    config: dict[str, Any]
    status: dict[str, Any]
    population: dict[int, Columns]  # generation -> survivors
    evaluations: dict[int, Columns]  # generation -> every evaluated design

    @property
    def label(self) -> str:
        """The mode, and the folder's name when that is not the mode's ("fixed", "variable (v2)")."""
        return self.mode if self.path.name == self.mode else f"{self.mode} ({self.path.name})"

    @property
    def finished(self) -> bool:
        return bool(self.status.get("finished", False))

    @property
    def generations(self) -> list[int]:
        return sorted(self.population)

    @property
    def last_generation(self) -> int | None:
        return max(self.population) if self.population else None

    def last_population(self) -> Columns | None:
        g = self.last_generation
        return None if g is None else self.population[g]

    def progress_text(self) -> str:
        """One line: how far the run got."""
        n_gen = self.status.get("n_gen", self.config.get("n_gen"))
        done = generations_done(self.status)
        state = "finished" if self.finished else "incomplete (not finished)"
        total = f" of {n_gen}" if n_gen is not None else ""
        pct = f" ({100.0 * done / n_gen:.0f} %)" if n_gen else ""
        return f"{state}: {done}{total} generations complete{pct}, {self.status.get('evaluations', '?')} evaluations"


def load_run(path: str | Path) -> Run:
    """Reads a run folder; raises :class:`RunError` (one line) when ``path`` is not a run."""
    path = Path(path)
    if not path.is_dir():
        raise RunError(f"run folder '{path}' does not exist or is not a folder")
    cfg_file, status_file = path / "config.toml", path / "status.json"
    if not cfg_file.is_file():
        raise RunError(f"'{path}' is not a run folder: config.toml missing "
                       "(a run folder holds config.toml, status.json, population/, evaluations/)")
    try:
        config = tomllib.loads(cfg_file.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise RunError(f"'{cfg_file}' is not valid TOML: {e}") from None
    try:
        # a run that has not finished its first generation may have no status yet
        status = json.loads(status_file.read_text()) if status_file.is_file() else {"generations_done": 0, "finished": False}
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RunError(f"'{status_file}' is not valid JSON: {e}") from None
    if not isinstance(status, dict):
        raise RunError(f"'{status_file}' must hold a JSON object")
    mode = status.get("mode", config.get("mode"))
    if mode not in ("fixed", "variable"):
        raise RunError(f"run '{path}' has mode {mode!r}; allowed: fixed, variable")
    # files of a generation later than the status (killed between the writes) are ignored:
    # the store writes them again on resume
    last = generations_done(status) - 1
    pop = {g: c for g, c in _load_generations(path, "population").items() if g <= last}
    ev = {g: c for g, c in _load_generations(path, "evaluations").items() if g <= last}
    return Run(path=path, mode=mode, config=config, status=status, population=pop, evaluations=ev)


# ---------------------------------------------------------------- statistics


def generation_stats(gens: dict[int, Columns]) -> dict[str, np.ndarray]:
    """Per-generation statistics, each array of shape (n_generations,) in generation order.

    Keys: ``generation``, ``n``, ``cv_mean``, ``cv_max``, ``feasible_share``
    and, per objective fk over the feasible members (NaN when none):
    ``fk_min``, ``fk_q25``, ``fk_median``, ``fk_q75``.
    """
    keys = sorted(gens)
    out: dict[str, list] = {"generation": keys, "n": [], "cv_mean": [], "cv_max": [], "feasible_share": []}
    for f in OBJECTIVES:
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
        for f in OBJECTIVES:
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


def best_member(pop: Columns, mode: str, *, std_limit: float = STD_LIMIT_N) -> Best | None:
    """The paper's best design: among feasible members with f3 < ``std_limit`` and
    f4 < ``std_limit`` (N), the one with the smallest f1 + f2.

    When no member meets the std limits, the feasible member with the smallest
    f1 + f2 is returned with ``by_rule=False``; None when no member is feasible.
    """
    f = {k: np.asarray(pop[k], dtype=float) for k in OBJECTIVES}
    feas = np.asarray(pop["feasible"], dtype=bool) & np.all([np.isfinite(v) for v in f.values()], axis=0)
    ok = feas & (f["f3"] < std_limit) & (f["f4"] < std_limit)
    by_rule = bool(ok.any())
    pool = ok if by_rule else feas
    if not pool.any():
        return None
    total = np.where(pool, f["f1"] + f["f2"], np.inf)
    row = int(np.argmin(total))
    design = design_from_dict({"mode": mode, **{p.name: float(pop[p.name][row]) for p in parameters(mode)}},
                              check_bounds=False)
    return Best(row=row, design=design, objectives={k: float(v[row]) for k, v in f.items()}, by_rule=by_rule)


def parameter_stats(pop: Columns, mode: str, best: Best | None) -> dict[str, dict[str, float]]:
    """``{parameter: {'mean', 'std', 'best'}}`` over the population (std: population std, ddof=0)."""
    out = {}
    for p in parameters(mode):
        v = np.asarray(pop[p.name], dtype=float)
        out[p.name] = {
            "mean": float(np.mean(v)),
            "std": float(np.std(v, ddof=0)),
            "best": float(best.design[p.name]) if best is not None else float("nan"),
        }
    return out


def reductions(fixed: Run, variable: Run) -> dict[str, dict[str, Any]] | None:
    """Variable vs fixed on the last populations: best f1, best f2 and the mean f2 (feasible members).

    ``{key: {'fixed', 'variable', 'reduction_pct', 'fixed_source', 'variable_source'}}`` with
    reduction = (fixed - variable) / fixed * 100. A source says where a value comes from:
    'rule' (the best design by the paper's rule), 'fallback' (no member meets the rule's std
    limits: the feasible member with the least f1 + f2), 'none' (no feasible member) or
    'population' (the mean over the feasible members). None when either run has no population.
    """
    pf, pv = fixed.last_population(), variable.last_population()
    if pf is None or pv is None:
        return None
    bf, bv = best_member(pf, "fixed"), best_member(pv, "variable")
    out = {}

    def add(key, a, b, sa, sb):
        out[key] = {"fixed": a, "variable": b,
                    "reduction_pct": 100.0 * (a - b) / a if np.isfinite(a) and np.isfinite(b) and a != 0 else float("nan"),
                    "fixed_source": sa, "variable_source": sb}

    def source(b):
        return "none" if b is None else ("rule" if b.by_rule else "fallback")

    nan = float("nan")
    for f in ("f1", "f2"):
        add(f"best {f} (N)", bf.objectives[f] if bf else nan, bv.objectives[f] if bv else nan, source(bf), source(bv))

    def mean_f2(pop):
        feas = np.asarray(pop["feasible"], dtype=bool)
        v = np.asarray(pop["f2"], dtype=float)[feas]
        return float(np.mean(v)) if len(v) else nan

    add("mean f2 of the last population (N)", mean_f2(pf), mean_f2(pv), "population", "population")
    return out


def best_grasps(pop: Columns, best: Best) -> dict[str, dict[str, float | bool | str]]:
    """The stored grasps of the best design: ``{object: {'F_A', 'F0', 'FL1', 'FL2', 'FL3', 'FR1'..,
    'norm', 'std', 'feasible', 'reason'}}`` from the population columns (no simulation)."""
    out = {}
    for o in ("box", "cylinder"):
        g = {k: float(pop[f"{o}_{k}"][best.row]) for k in ("F_A", "F0", "FL1", "FL2", "FL3", "FR1", "FR2", "FR3",
                                                           "norm", "std")}
        g["feasible"] = bool(pop[f"{o}_feasible"][best.row])
        g["reason"] = str(pop[f"{o}_reason"][best.row])
        out[o] = g
    return out


__all__ = ["Run", "RunError", "load_run", "generation_stats", "best_member", "Best", "parameter_stats",
           "reductions", "best_grasps", "OBJECTIVES", "STD_LIMIT_N"]
