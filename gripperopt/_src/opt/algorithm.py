"""NSGA-II as the paper describes it (Section II-D / III), built from pymoo 0.6.2 parts.

See ``docs/optimisation.md`` for how each of the paper's words maps onto a pymoo
setting and why. In short:

===========================  ==========================================================
paper                        pymoo
===========================  ==========================================================
population 1000              ``pop_size=1000``, ``n_offsprings=1000``
500 generations              500 batches of evaluations, the initial population first
random initial population    ``FloatRandomSampling()`` (uniform within the bounds)
random mating selection      ``RandomSelection()``
crossover probability 0.5    ``SBX(prob=0.5, prob_var=0.5, eta=15)``: 0.5 per parent pair
at least one PM per child    ``AtLeastOnePM(prob=1.0, prob_var=1/n_var, eta=20)``
Kukkonen & Deb survival      ``RankAndCrowding(crowding_func="mnn")``
===========================  ==========================================================
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.operators.selection.rnd import RandomSelection
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

CROWDING_FUNCS = ("mnn", "2nn", "pcd", "cd", "ce")


@dataclasses.dataclass(frozen=True)
class AlgorithmSettings:
    """The genetic algorithm's settings. ``pm_prob_var=None`` means 1/n_var."""

    pop_size: int = 1000
    n_gen: int = 500
    sbx_prob: float = 0.5
    sbx_prob_var: float = 0.5
    sbx_eta: float = 15.0
    pm_eta: float = 20.0
    pm_prob_var: float | None = None
    crowding_func: str = "mnn"
    eliminate_duplicates: bool = True

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        if d["pm_prob_var"] is None:
            d["pm_prob_var"] = "1/n_var"
        return d


PRESETS: dict[str, AlgorithmSettings] = {
    # the paper: 1000 x 500
    "paper": AlgorithmSettings(),
    # the README's main job: 200 x 100 = 20 000 evaluations per mode. At ~10 ms per
    # evaluation (feasible populations, measured) and ~180 designs/s on 2 workers, both
    # modes take ~4 minutes on 2 cores, well inside the 15-minute budget with the report.
    # A 100 x 40 run was all-feasible only from generation ~35 and had not yet spread its
    # front; 100 generations give the search time past that.
    "quick": AlgorithmSettings(pop_size=200, n_gen=100),
}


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


def make_algorithm(settings: AlgorithmSettings) -> NSGA2:
    """The configured NSGA-II (not yet set up with a problem)."""
    if settings.crowding_func not in CROWDING_FUNCS:
        raise ValueError(f"crowding_func '{settings.crowding_func}' is not known; available: {', '.join(CROWDING_FUNCS)}")
    return NSGA2(
        pop_size=settings.pop_size,
        n_offsprings=settings.pop_size,
        sampling=FloatRandomSampling(),
        selection=RandomSelection(),
        crossover=SBX(prob=settings.sbx_prob, prob_var=settings.sbx_prob_var, eta=settings.sbx_eta),
        mutation=AtLeastOnePM(eta=settings.pm_eta, prob_var=settings.pm_prob_var),
        survival=RankAndCrowding(crowding_func=settings.crowding_func),
        eliminate_duplicates=settings.eliminate_duplicates,
    )
