"""NSGA-II as the paper describes it (Section II-D / III), built from pymoo 0.6.2 parts.

See ``docs/optimisation.md`` for how each of the paper's words maps onto a pymoo
setting and why. In short:

===========================  ==========================================================
paper                        pymoo
===========================  ==========================================================
population 1000              ``pop_size=1000``, ``n_offsprings=1000``
500 generations              500 batches of evaluations, the initial population first
random initial population    ``FloatRandomSampling()`` (uniform within the bounds)
                             (``initial_population = "feasible-designs"``: the shipped
                             feasible designs instead, :class:`FeasibleDesignsSampling`)
random mating selection      ``RandomSelection()``
crossover probability 0.5    ``SBX(prob=0.5, prob_var=0.5, eta=15)``: 0.5 per parent pair
at least one PM per child    ``AtLeastOnePM(prob=1.0, prob_var=1/n_var, eta=20)``
Kukkonen & Deb survival      ``RankAndCrowding(crowding_func="mnn")``
===========================  ==========================================================
"""

from __future__ import annotations

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2, binary_tournament
from pymoo.core.population import Population
from pymoo.core.sampling import Sampling
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.operators.selection.rnd import RandomSelection
from pymoo.operators.selection.tournament import TournamentSelection
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

from ..sim.task import paper_task
from .problem import PENALTY, free_mask
from .selection import force_sum

# the settings and the presets are data, without pymoo (the CLI's help reads them): algorithm_settings.py
from .algorithm_settings import (  # re-exported: the names optimize.py and the CLI import from here
    CONSTRAINT_HANDLINGS,  # noqa: F401
    CROWDING_FUNCS,  # noqa: F401
    DEFAULT_PRESET,  # noqa: F401
    INITIAL_POPULATIONS,  # noqa: F401
    MODE_BUDGETS,  # noqa: F401
    PRESETS,  # noqa: F401
    SELECTIONS,  # noqa: F401
    STANDARD,  # noqa: F401
    UNIQUE_CHECKS,  # noqa: F401
    AlgorithmSettings,
    BOOLS,  # noqa: F401
    CHOICES,  # noqa: F401
    FLOAT_RANGE,  # noqa: F401
    INT_MIN,  # noqa: F401
    SettingsError,  # noqa: F401
)
from .deferred_checks import CheckSurvivors


class AtLeastOnePM(PM):
    """Polynomial mutation that changes at least one variable of every offspring.

    pymoo's ``PM`` mutates each variable with ``prob_var`` (default ``1/n_var``: *on
    average* one per offspring, none for ~36 % of them) and applies itself to an
    offspring only with ``prob`` (default 0.9). Here ``prob`` is 1 and pymoo's own
    ``at_least_once`` switch is on: ``mut_binomial(..., at_least_once=True)`` calls
    ``row_at_least_once_true``, which sets one uniformly chosen variable in every row
    where the binomial draw chose none. Variables with ``xl == xu`` are never
    mutated, which is one more reason the optimiser's vector leaves ``W`` out (it
    would be the variable chosen for some rows and then cleared).
    """

    def __init__(self, *, eta: float = 20.0, prob_var: float | None = None):
        super().__init__(prob=1.0, eta=eta, prob_var=prob_var, at_least_once=True)


def prune_by_crowding(F: np.ndarray, U: np.ndarray, n_remove: int, *, weight: float, k: int = 2) -> np.ndarray:
    """The rows of one front to keep when ``n_remove`` of them must go, removed one at a time.

    Each member's crowding is the product of its squared distances to its ``k`` nearest
    neighbours in a joint space: the objectives ``F`` (n, M), each scaled to [0, 1] over the
    front, beside the design vectors ``U`` (n, D), already scaled to [0, 1] by the bounds, times
    ``sqrt(weight * M / D)``, so that with ``weight`` 1 both blocks count alike. The most crowded
    member goes first and its neighbours' crowding is recomputed (Kukkonen and Deb's pruning, in
    objective and decision space as Deb and Tiwari's omni-optimizer measures it). The members at
    the minimum or maximum of any objective are never removed. Ties go to the lowest index, so the
    result is deterministic. Returns the kept row indices, increasing.
    """
    F = np.asarray(F, dtype=float)
    U = np.asarray(U, dtype=float)
    n = len(F)
    span = F.max(axis=0) - F.min(axis=0)
    span[span == 0] = 1.0
    Z = np.hstack([(F - F.min(axis=0)) / span, U * np.sqrt(weight * F.shape[1] / max(U.shape[1], 1))])
    D = np.zeros((n, n))
    for z in Z.T:  # column by column: n x n memory, not n x n x (M + D)
        D += (z[:, None] - z[None, :]) ** 2
    np.fill_diagonal(D, np.inf)
    kk = max(min(k, n - 1), 1)
    protected = np.zeros(n, dtype=bool)
    protected[np.concatenate([np.argmin(F, axis=0), np.argmax(F, axis=0)])] = True
    alive = np.ones(n, dtype=bool)
    nbr = np.argsort(D, axis=1, kind="stable")[:, :kk]
    crowd = np.prod(np.take_along_axis(D, nbr, axis=1), axis=1)
    for _ in range(min(n_remove, n)):
        j = int(np.argmin(np.where(alive & ~protected, crowd, np.inf)))
        if not alive[j] or protected[j]:  # only protected members are left
            j = int(np.flatnonzero(alive)[-1])
        alive[j] = False
        D[:, j] = np.inf
        hit = np.flatnonzero(alive & (nbr == j).any(axis=1))
        if len(hit):
            nb = np.argsort(D[hit], axis=1, kind="stable")[:, :kk]
            nbr[hit] = nb
            crowd[hit] = np.prod(np.take_along_axis(D[hit], nb, axis=1), axis=1)
    return np.flatnonzero(alive)


class EpsilonRankAndCrowding(RankAndCrowding):
    """Rank and crowding with an epsilon level on the constraint violation (Takahama & Sakai).

    pymoo's survival puts every feasible design (CV = 0) before every infeasible one. Here a
    design counts as feasible while its CV is at most eps, and eps falls from the mean CV of
    the initial population to 0 at generation ``eps_until * n_gen`` of the run it was made for,
    as ``eps0 (1 - t / eps_until)^eps_power`` (t = generation / n_gen; Takahama and Sakai's
    control with ``cp = eps_power``; 1 is linear, larger powers spend longer at small eps); once
    eps is 0 this is pymoo's survival itself (``RankAndCrowding.do``). Early on,
    designs that are nearly feasible compete on the objectives instead of on CV alone, so the
    first lineage to reach CV = 0 does not take the whole population. The designs beyond eps
    are added by increasing CV, as in pymoo.

    The schedule's length ``n_gen`` is fixed when the survival is made (and kept with ``eps0`` in
    a checkpoint, checkpoint.py): a resumed run follows the same schedule, and a run extended past its
    ``n_gen`` goes on with eps = 0. ``algorithm.n_gen`` at survival time is pymoo's count, 1 for
    the initial population.
    """

    def __init__(
        self,
        *,
        crowding_func: str,
        eps_until: float,
        n_gen: int,
        eps_power: float = 1.0,
        elite_share: float = 0.0,
        decision_crowding: float = 0.0,
    ):
        super().__init__(crowding_func=crowding_func)
        self.eps_until = float(eps_until)
        self.eps_power = float(eps_power)
        self.elite_share = float(elite_share)
        self.decision_crowding = float(decision_crowding)
        self.n_gen = int(n_gen)
        self.eps0: float | None = None

    def eps(self, algorithm) -> float:
        if self.eps0 is None or algorithm is None or self.eps_until <= 0:
            return 0.0
        t = (algorithm.n_gen or 1) / max(self.n_gen, 1)
        return self.eps0 * max(0.0, 1.0 - t / self.eps_until) ** self.eps_power

    def do(self, problem, pop, *args, n_survive=None, algorithm=None, random_state=None, **kwargs):
        if len(pop) == 0:
            return pop
        cv = pop.get("CV")[:, 0]
        if self.eps0 is None:  # the first call: the initial population
            self.eps0 = float(np.mean(cv[np.isfinite(cv)])) if np.isfinite(cv).any() else 0.0
        eps = self.eps(algorithm)
        n_survive = min(len(pop) if n_survive is None else n_survive, len(pop))
        elite = self._elite(problem, pop, cv, eps, n_survive)
        if len(elite) == 0:
            return self._survive(
                problem, pop, cv, eps, n_survive, *args, algorithm=algorithm, random_state=random_state, **kwargs
            )
        rest = np.setdiff1d(np.arange(len(pop)), elite)
        kept = pop[elite]
        kept.set(rank=0, crowding=np.inf)
        if n_survive - len(elite) <= 0 or len(rest) == 0:
            return kept
        others = self._survive(
            problem,
            pop[rest],
            cv[rest],
            eps,
            n_survive - len(elite),
            *args,
            algorithm=algorithm,
            random_state=random_state,
            **kwargs,
        )
        return Population.merge(kept, others)

    def _elite(self, problem, pop, cv, eps, n_survive) -> np.ndarray:
        """The ``elite_share`` of ``n_survive`` with the smallest sum of the F_A objectives among
        designs within eps (feasible once eps is 0), by increasing sum; empty when off."""
        k = int(round(self.elite_share * n_survive))
        if k <= 0:
            return np.empty(0, dtype=int)
        task = getattr(problem, "task", None) or paper_task()  # a plain pymoo Problem: the paper's task
        F = pop.get("F")
        total = force_sum(F[:, : len(task.objective_names)], task)
        total = np.where((cv <= eps) & np.isfinite(total) & (total < PENALTY), total, np.inf)
        order = np.argsort(total, kind="stable")
        return order[: min(k, int(np.isfinite(total).sum()))]

    def _do(self, problem, pop, *args, random_state=None, n_survive=None, **kwargs):
        weight = self.decision_crowding
        if weight <= 0:
            return super()._do(problem, pop, *args, random_state=random_state, n_survive=n_survive, **kwargs)
        F = pop.get("F").astype(float, copy=False)
        U = (pop.get("X") - problem.xl) / (problem.xu - problem.xl)
        survivors: list[int] = []
        for rank, front in enumerate(self.nds.do(F, n_stop_if_ranked=n_survive)):
            n_remove = len(survivors) + len(front) - n_survive
            if n_remove > 0:
                front = front[prune_by_crowding(F[front], U[front], n_remove, weight=weight)]
            for i in front:  # no crowding value is kept: a binary tournament breaks such ties at random
                pop[i].set("rank", rank)
                pop[i].set("crowding", 0.0)
            survivors.extend(front)
            if len(survivors) >= n_survive:
                break
        return pop[survivors]

    def _survive(self, problem, pop, cv, eps, n_survive, *args, algorithm=None, random_state=None, **kwargs):
        if eps <= 0.0:
            return super().do(
                problem, pop, *args, n_survive=n_survive, algorithm=algorithm, random_state=random_state, **kwargs
            )
        ok = np.flatnonzero(cv <= eps)
        rest = np.setdiff1d(np.arange(len(pop)), ok)
        rest = rest[np.argsort(cv[rest], kind="stable")]
        survivors = Population()
        if len(ok):
            survivors = self._do(
                problem,
                pop[ok],
                *args,
                n_survive=min(len(ok), n_survive),
                random_state=random_state,
                algorithm=algorithm,
                **kwargs,
            )
        n_left = n_survive - len(survivors)
        if n_left > 0:
            survivors = Population.merge(survivors, pop[rest[:n_left]])
        return survivors


class FeasibleDesignsSampling(Sampling):
    """The initial population drawn from the shipped feasible designs of the problem's mode
    (``sim/feasible_designs.json``: 50 per mode, every 8th member of the converged last
    populations of a 400 x 150 run, feasible in the paper's task), so that a run is in the
    feasible region from generation 0 (``initial_population = "feasible-designs"``; the tests'
    tiny runs use it to compare feasible rows, Pareto sets and best designs).

    With ``n_samples`` up to 50, a seeded choice of that many of them without repetition (the
    algorithm's ``random_state``: the run's seed decides which); with more, all 50 in a seeded
    order and the rest uniform within the bounds, as ``FloatRandomSampling``. The designs are in
    the paper's parameters: a run of another task with other parameters cannot use them
    (``make_config`` refuses it).
    """

    def _do(self, problem, n_samples, *args, random_state=None, **kwargs):
        from ..sim.bench import feasible_designs
        from ..sim.design_space import design_to_vector

        task = problem.task
        full = np.array([design_to_vector(d) for d in feasible_designs() if d.mode == problem.mode])
        X = problem.optimiser_vector(full[:, free_mask(problem.mode, task)])
        X = np.clip(X, problem.xl, problem.xu)
        pick = random_state.permutation(len(X))[:n_samples]
        X = X[pick]
        if n_samples > len(X):
            rest = random_state.random((n_samples - len(X), problem.n_var))
            X = np.vstack([X, problem.xl + (problem.xu - problem.xl) * rest])
        return X


def make_algorithm(settings: AlgorithmSettings) -> NSGA2:
    """The configured NSGA-II (not yet set up with a problem)."""
    # (the settings are valid: AlgorithmSettings checks itself when made)
    if settings.constraint_handling == "epsilon" or settings.elite_share > 0 or settings.decision_crowding > 0:
        eps_until = settings.eps_until if settings.constraint_handling == "epsilon" else 0.0
        survival = EpsilonRankAndCrowding(
            crowding_func=settings.crowding_func,
            eps_until=eps_until,
            n_gen=settings.n_gen,
            eps_power=settings.eps_power,
            elite_share=settings.elite_share,
            decision_crowding=settings.decision_crowding,
        )
    else:
        survival = RankAndCrowding(crowding_func=settings.crowding_func)
    if settings.unique_check == "survivors":
        survival = CheckSurvivors(survival)  # type: ignore[assignment]  # a survival that wraps the chosen one
    selection = (
        RandomSelection() if settings.selection == "random" else TournamentSelection(func_comp=binary_tournament)
    )
    return NSGA2(
        pop_size=settings.pop_size,
        n_offsprings=settings.pop_size,
        sampling=FloatRandomSampling() if settings.initial_population == "random" else FeasibleDesignsSampling(),
        selection=selection,
        crossover=SBX(prob=settings.sbx_prob, prob_var=settings.sbx_prob_var, eta=settings.sbx_eta),
        mutation=AtLeastOnePM(eta=settings.pm_eta, prob_var=settings.pm_prob_var),
        survival=survival,
        eliminate_duplicates=settings.eliminate_duplicates,
    )
