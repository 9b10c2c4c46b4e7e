"""A local polish of the f1 + f2 end: CMA-ES after the NSGA-II generations (optional; off by default).

Why. NSGA-II spreads its budget over the whole front, while the study's answer is one point of it:
the best feasible f1 + f2 (the selection rule's pick, selection.py; today its fallback). Offline,
CMA-ES started at that pick of a quick run's last population and run for a few thousand
evaluations took 12.74 N to 10.60 N (fixed) and 8.94 N to 7.23 N (variable), where the same
evaluations spent on more NSGA-II generations gain much less (docs/notebook/
2026-12-17-cmaes-polish.md).

What. :class:`CmaPolish` is the search only (no files): CMA-ES (the ``cma`` package) in the
optimiser's unit box (the problem's own vector, normalised by ``xl``/``xu``; bounds [0, 1]),
started at the rule's pick with step ``polish_sigma``. Its fitness is the rule's sum (f1 + f2)
for a design the rule may choose (feasible, finite; every σ objective below the limit too when
the start itself met the rule), else :data:`INFEASIBLE` + the constraint violation: every such
design ranks after every choosable one ("feasible first"; a penalty or the augmented Lagrangian
did worse, measured). ``polish_restarts`` splits the budget into equal legs; each leg, and a leg
whose CMA-ES stops early, starts a fresh CMA-ES at the best design so far with ``polish_sigma``.

Determinism. Every random number CMA-ES draws comes from numpy's global generator (cma 4.5), so
each call into it runs with the global state swapped for the polish's own (seeded from the run's
seed and the leg): the run's global state is left as it was and the polish's draws do not depend
on anything else in the process (a serial runner evaluating in it, say). Given the NSGA-II state
after the last generation and the same evaluations, the polish asks for the same designs, which
is how a resume rebuilds it (optimize.py): the stored evaluations told to a freshly seeded CMA-ES,
each batch checked to be the designs asked for. No CMA-ES state is stored.
"""

from __future__ import annotations

import contextlib
import math
from typing import Any, Sequence

import numpy as np

from ..sim.task import Task
from .algorithm_settings import AlgorithmSettings
from .selection import best_row, force_sum, meets_rule

INFEASIBLE = 1.0e3  # fitness floor of a design the rule may not choose (N; above any f1 + f2 the search sees)
CV_CAP = 1.0e4  # a non-finite constraint violation counts as this


def popsize(settings: AlgorithmSettings, n_var: int) -> int:
    """Designs per polish step: ``polish_popsize``, or CMA-ES's default 4 + floor(3 ln n_var)."""
    return int(settings.polish_popsize) if settings.polish_popsize else 4 + int(3 * math.log(n_var))


def steps(settings: AlgorithmSettings, n_var: int) -> int:
    """Polish steps (batches, stored as generations after the NSGA-II ones): ``polish_evaluations``
    rounded up to whole CMA-ES iterations; 0 when off."""
    if settings.polish_evaluations <= 0:
        return 0
    return -(-int(settings.polish_evaluations) // popsize(settings, n_var))


def _cma_seed(run_seed: int, leg: int) -> int:
    """cma's seed of a leg (1..2^31-1: cma reads 0 as "from the clock")."""
    return 1 + (int(run_seed) * 1009 + int(leg)) % (2**31 - 2)


class CmaPolish:
    """The polish's search over ``n_steps`` steps: :meth:`ask` a batch of optimiser vectors,
    :meth:`tell` their result rows; :attr:`best_x` is the best design it has seen (the start
    included)."""

    def __init__(
        self,
        *,
        x0: np.ndarray,
        row0: dict,
        xl: np.ndarray,
        xu: np.ndarray,
        settings: AlgorithmSettings,
        seed: int,
        n_steps: int,
        task: Task,
        by_rule: bool,
    ):
        self.xl, self.xu = np.asarray(xl, dtype=float), np.asarray(xu, dtype=float)
        self.settings, self.seed, self.n_steps, self.task, self.by_rule = (
            settings,
            int(seed),
            int(n_steps),
            task,
            by_rule,
        )
        self.popsize = popsize(settings, len(self.xl))
        self.best_z = self._unit(np.asarray(x0, dtype=float))
        self.best_fitness = float(self.fitness([row0])[0])
        self.step = 0
        self.leg = -1  # legs made so far - 1: the planned ones and those after an early stop
        self._planned = 0  # the planned leg (_leg_of) of the current step
        self.es: Any = None  # the leg's cma.CMAEvolutionStrategy (_new_leg)
        self._global_state = None
        self._new_leg()

    # -- the unit box -------------------------------------------------------------------
    def _unit(self, x: np.ndarray) -> np.ndarray:
        return np.clip((x - self.xl) / (self.xu - self.xl), 0.0, 1.0)

    def _vector(self, z: np.ndarray) -> np.ndarray:
        return self.xl + np.clip(np.asarray(z, dtype=float), 0.0, 1.0) * (self.xu - self.xl)

    @property
    def best_x(self) -> np.ndarray:
        return self._vector(self.best_z)

    # -- cma's randomness, kept apart from the process's ----------------------------------
    @contextlib.contextmanager
    def _own_rng(self):
        saved = np.random.get_state()
        try:
            if self._global_state is not None:
                np.random.set_state(self._global_state)
            yield
        finally:
            self._global_state = np.random.get_state()
            np.random.set_state(saved)

    def _new_leg(self) -> None:
        import cma

        self.leg += 1
        self._global_state = None
        with self._own_rng():
            self.es = cma.CMAEvolutionStrategy(
                self.best_z.tolist(),
                float(self.settings.polish_sigma),
                {
                    "bounds": [0.0, 1.0],
                    "popsize": self.popsize,
                    "seed": _cma_seed(self.seed, self.leg),
                    "verbose": -9,
                    "verb_log": 0,
                    "verb_disp": 0,
                    "tolfun": 0.0,
                    "tolfunhist": 0.0,
                    "tolflatfitness": 10**9,
                    "maxiter": 10**9,
                    "maxfevals": 10**12,
                },
            )

    def _leg_of(self, step: int) -> int:
        legs = int(self.settings.polish_restarts) + 1
        return min(legs - 1, step * legs // max(self.n_steps, 1))

    # -- the search ---------------------------------------------------------------------
    def fitness(self, rows: Sequence[dict]) -> np.ndarray:
        """Each row's fitness (smaller is better): the rule's sum if the rule may choose it, else
        :data:`INFEASIBLE` + its constraint violation (see the module docstring)."""
        names = self.task.objective_names
        F = np.array([[float(r[o]) for o in names] for r in rows], dtype=float).reshape(len(rows), len(names))
        feas = np.array([bool(r["feasible"]) for r in rows], dtype=bool)
        ok = meets_rule(F, feas, task=self.task) if self.by_rule else (feas & np.all(np.isfinite(F), axis=1))
        total = force_sum(F, self.task)
        cv = np.array([float(r["cv"]) if math.isfinite(float(r["cv"])) else CV_CAP for r in rows], dtype=float)
        return np.where(ok & np.isfinite(total), total, INFEASIBLE + np.minimum(cv, CV_CAP))

    def ask(self) -> np.ndarray:
        """The next batch: (popsize, n_var) optimiser vectors in the problem's bounds."""
        planned = self._leg_of(self.step)
        if planned != self._planned:  # (not self.leg, which an early stop's fresh leg moves on)
            self._planned = planned
            self._new_leg()
        with self._own_rng():
            self._asked = [np.asarray(z, dtype=float) for z in self.es.ask()]
        return np.array([self._vector(z) for z in self._asked])

    def tell(self, rows: Sequence[dict]) -> None:
        """The asked batch's result rows, in order."""
        fit = self.fitness(rows)
        with self._own_rng():
            self.es.tell(self._asked, fit.tolist())
            stopped = bool(self.es.stop())
        k = int(np.argmin(fit))
        if fit[k] < self.best_fitness:
            self.best_fitness, self.best_z = float(fit[k]), np.clip(self._asked[k], 0.0, 1.0)
        self.step += 1
        if stopped and self.step < self.n_steps:  # converged or degenerate: a fresh leg from the best
            self._new_leg()

    @property
    def sigma(self) -> float:
        return float(self.es.sigma)


def start_row(rows: Sequence[dict], task: Task) -> tuple[int, bool] | None:
    """Where the polish starts in the last population's ``rows``: the rule's pick (its fallback when
    no row meets the σ limit); None when no row is feasible (then there is nothing to polish)."""
    names = task.objective_names
    F = np.array([[float(r[o]) for o in names] for r in rows], dtype=float).reshape(len(rows), len(names))
    feas = np.array([bool(r["feasible"]) for r in rows], dtype=bool)
    return best_row(F, feas, fallback=True, task=task)


def keep_best(survivors, merged, task: Task):
    """The survivors with the rule's pick of ``merged`` (the population and the step's designs) in
    them: NSGA-II's crowding may drop the point of the front with the least f1 + f2, which is the
    one the polish is for; then it takes the place of the last survivor (the survival's least
    wanted). pymoo Populations; returns the survivors."""
    rows = [ind.get("row") for ind in merged]
    found = start_row(rows, task)
    if found is None:
        return survivors
    best = merged[found[0]]
    if any(ind is best for ind in survivors):
        return survivors
    from pymoo.core.population import Population

    return Population.merge(survivors[:-1], Population.create(best))


__all__ = ["INFEASIBLE", "CmaPolish", "keep_best", "popsize", "start_row", "steps"]
