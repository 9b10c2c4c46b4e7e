"""The polish's parts on planted answers (issue 34): CMA-ES's legs start again at the best design so
far exactly where polish_restarts puts them, the polish finds a planted optimum and never reports a
worse best, and keep_best puts the rule's pick back in place of the last survivor."""

from __future__ import annotations

import dataclasses

import numpy as np
from pymoo.core.population import Population

import gripperopt as g

polish = g.optimize.polish  # opt/polish.py, as optimize.py holds it
PAPER = g.paper_task()
OPTIMUM_TOL = 0.02  # the planted optimum found to within this in the unit box (5 dimensions)


def _row(f12: float, *, sigma: float = 0.1, feasible: bool = True, cv: float = 0.0) -> dict:
    return {"f1": f12, "f2": 0.0, "f3": sigma, "f4": sigma, "feasible": feasible, "cv": cv}


def _polisher(restarts: int, n_steps: int, x0, seed: int = 7):
    settings = dataclasses.replace(
        g.optimize.PRESETS["standard"], polish_restarts=restarts, polish_sigma=0.2, polish_popsize=8
    )
    n = len(x0)
    return polish.CmaPolish(
        x0=np.asarray(x0, float),
        row0=_row(float(np.sum((np.asarray(x0) - 0.7) ** 2))),
        xl=np.zeros(n),
        xu=np.ones(n),
        settings=settings,
        seed=seed,
        n_steps=n_steps,
        task=PAPER,
        by_rule=True,
    )


def test_the_legs_start_where_the_restarts_put_them_at_the_best_so_far():
    p = _polisher(restarts=2, n_steps=9, x0=[0.2] * 5)
    legs, starts = [], []
    for step in range(9):
        before = p.es
        X = p.ask()
        if p.es is not before or step == 0:
            starts.append((step, np.array(p.es.mean, dtype=float), p.best_z.copy()))
        legs.append(p.leg)
        p.tell([_row(float(np.sum((x - 0.7) ** 2))) for x in X])
    assert legs == [0, 0, 0, 1, 1, 1, 2, 2, 2], legs  # (restarts + 1) equal legs of the 9 steps
    assert [s for s, _, _ in starts] == [0, 3, 6], [s for s, _, _ in starts]
    for step, mean, best in starts:
        assert np.allclose(mean, best, atol=1e-12), (step, mean, best)  # each leg starts at the best so far


def test_the_polish_finds_a_planted_optimum_and_its_best_never_worsens():
    p = _polisher(restarts=1, n_steps=40, x0=[0.1, 0.9, 0.3, 0.5, 0.0])
    best = []
    for _ in range(40):
        X = p.ask()
        rows = [_row(float(np.sum((x - 0.7) ** 2))) if x[0] < 0.95 else _row(0.0, feasible=False, cv=1.0) for x in X]
        p.tell(rows)
        best.append(p.best_fitness)
    assert all(b2 <= b1 for b1, b2 in zip(best, best[1:])), best
    err = float(np.max(np.abs(p.best_x - 0.7)))
    assert err < OPTIMUM_TOL, f"expected the optimum at 0.7 within {OPTIMUM_TOL}, got {p.best_x} ({err:.3f} off)"
    # an infeasible design scores below every choosable one, however small its f1 + f2
    assert p.fitness([_row(0.0, feasible=False, cv=0.5)])[0] > p.fitness([_row(50.0)])[0]
    assert p.fitness([_row(1.0, sigma=0.5)])[0] >= polish.INFEASIBLE  # the start met the rule: so must the rest


def _pop(rows):
    pop = Population.new(X=np.arange(len(rows), dtype=float)[:, None])
    for ind, r in zip(pop, rows):
        ind.set("row", r)
    return pop


def test_keep_best_puts_the_rules_pick_in_place_of_the_last_survivor():
    rows = [_row(5.0), _row(4.0), _row(3.0), _row(1.0, sigma=0.5), _row(2.0)]  # the rule's pick: row 4 (2.0 N)
    merged = _pop(rows)
    survivors = merged[[0, 1, 2]]  # the survival dropped it
    kept = polish.keep_best(survivors, merged, PAPER)
    assert [int(ind.X[0]) for ind in kept] == [0, 1, 4], [int(ind.X[0]) for ind in kept]
    already = merged[[4, 0, 1]]
    assert polish.keep_best(already, merged, PAPER) is already
    none = _pop([_row(1.0, feasible=False, cv=2.0)] * 3)
    assert polish.keep_best(none[[0, 1]], none, PAPER) is not None


def test_the_step_size_is_cmas_own_default_and_the_budget_rounds_up_to_whole_steps():
    """popsize: polish_popsize, or what cma itself takes for n variables (4 + floor(3 ln n)); steps:
    the evaluations rounded up to whole batches, none when off."""
    import cma

    base = g.optimize.PRESETS["standard"]
    for n in (2, 5, 13, 21):
        cmas = cma.CMAEvolutionStrategy([0.5] * n, 0.1, {"verbose": -9}).popsize
        got = polish.popsize(dataclasses.replace(base, polish_popsize=0), n)
        assert got == cmas, f"n_var {n}: got {got} designs per step, cma's default is {cmas}"
    assert polish.popsize(dataclasses.replace(base, polish_popsize=6), 13) == 6
    eleven = dataclasses.replace(base, polish_popsize=11)
    for evaluations, n_steps in ((0, 0), (1, 1), (11, 1), (12, 2), (25, 3)):
        got = polish.steps(dataclasses.replace(eleven, polish_evaluations=evaluations), 13)
        assert got == n_steps, f"{evaluations} evaluations of 11 per step: got {got} steps, expected {n_steps}"


def test_every_leg_of_every_run_seed_has_its_own_cma_seed_in_cmas_range():
    """cma reads seed 0 as "from the clock" and takes seeds below 2^32: every (run seed, leg) of
    1,000 small and 1,000 large run seeds (from 2^40) and 4 legs gets a different seed in 1..2^31 - 1."""
    runs = [*range(1000), *range(2**40, 2**40 + 1000 * 7919, 7919)]
    seeds = {(s, leg): polish._cma_seed(s, leg) for s in runs for leg in range(4)}
    assert all(isinstance(v, int) and 1 <= v <= 2**31 - 1 for v in seeds.values()), min(seeds.values())
    assert len(set(seeds.values())) == len(seeds), f"{len(seeds) - len(set(seeds.values()))} seeds shared"


def test_the_polish_searches_the_problems_own_box_through_the_unit_box():
    """Bounds xl = (-1, 2, 0), xu = (3, 10, 0.5): the start is x0 itself, every asked design lies in
    the bounds and the steps are polish_sigma of each range (the unit box's sigma 0.2: a spread of
    the first batch about 0.2 x (4, 8, 0.5)), and a planted optimum at 0.7 of each range is found."""
    xl, xu = np.array([-1.0, 2.0, 0.0]), np.array([3.0, 10.0, 0.5])
    target = xl + 0.7 * (xu - xl)
    x0 = np.array([0.0, 4.0, 0.25])
    settings = dataclasses.replace(
        g.optimize.PRESETS["standard"], polish_restarts=0, polish_sigma=0.2, polish_popsize=12
    )
    unit_err = lambda x: float(np.sum(((x - target) / (xu - xl)) ** 2))  # noqa: E731
    p = polish.CmaPolish(
        x0=x0, row0=_row(unit_err(x0)), xl=xl, xu=xu, settings=settings, seed=3, n_steps=40, task=PAPER, by_rule=True
    )
    assert np.allclose(p.best_x, x0, atol=1e-12), f"the start: got {p.best_x}, expected {x0}"
    first = p.ask()
    assert np.all(first >= xl) and np.all(first <= xu), first
    spread = first.std(axis=0) / (xu - xl)
    assert np.all((spread > 0.05) & (spread < 0.5)), f"the first batch's spread per range: {spread}"
    p.tell([_row(unit_err(x)) for x in first])
    for _ in range(39):
        X = p.ask()
        assert np.all(X >= xl) and np.all(X <= xu), X
        p.tell([_row(unit_err(x)) for x in X])
    err = np.abs(p.best_x - target) / (xu - xl)
    assert np.all(err < OPTIMUM_TOL), f"expected {target} within {OPTIMUM_TOL} of each range, got {p.best_x}"


def test_the_polish_leaves_numpys_global_state_and_the_working_folder_as_they_were(tmp_path, monkeypatch):
    """cma draws from numpy's global generator: the polish swaps in its own state for each call
    and puts the process's back; and it writes no files (cma's logs are off)."""
    monkeypatch.chdir(tmp_path)
    np.random.seed(5)
    np.random.random(3)
    before = np.random.get_state()
    p = _polisher(restarts=1, n_steps=4, x0=[0.2] * 5)
    for _ in range(4):
        X = p.ask()
        p.tell([_row(float(np.sum((x - 0.7) ** 2))) for x in X])
    after = np.random.get_state()
    assert np.array_equal(after[1], before[1]) and after[2:] == before[2:], "numpy's global state moved"
    assert list(tmp_path.iterdir()) == [], f"the polish wrote {sorted(p.name for p in tmp_path.iterdir())}"


def test_cma_searches_the_unit_box_even_when_the_optimum_lies_beyond_a_bound():
    """With the planted optimum at 1.3 of the first range (beyond xu), every point cma proposes is in
    the unit box [0, 1] (cma's own bound handling, not a clip afterwards)."""
    p = _polisher(restarts=0, n_steps=15, x0=[0.8, 0.5, 0.5, 0.5, 0.5])
    target = np.array([1.3, 0.7, 0.7, 0.7, 0.7])
    for _ in range(15):
        X = p.ask()
        z = np.array(p._asked)
        assert z.min() >= 0.0 and z.max() <= 1.0, f"cma proposed points outside the unit box: {z.min()}..{z.max()}"
        p.tell([_row(float(np.sum((x - target) ** 2))) for x in X])
    assert p.best_x[0] > 0.95, p.best_x


def test_a_flat_fitness_does_not_end_a_leg_early():
    """Designs that all score alike (a plateau: every one infeasible with the same violation, say)
    for 95 steps (more than 90) keep the one leg of polish_restarts = 0 (cma's flat-fitness stop is off; it
    stops after 10^9 flat iterations)."""
    p = _polisher(restarts=0, n_steps=95, x0=[0.2] * 5)
    for step in range(95):
        X = p.ask()
        p.tell([_row(1.0) for _ in X])
        assert p.leg == 0, f"a new leg at step {step} on a flat fitness"


def test_the_fitness_ranks_by_the_sum_then_by_the_violation_and_keeps_the_first_of_equals():
    """A design the rule may choose scores its f1 + f2; any other scores after every such one, the
    larger its violation the later; without the rule's σ limit (the start was the fallback) an
    infeasible design still may not be chosen; a later design no better than the best leaves it."""
    p = _polisher(restarts=0, n_steps=2, x0=[0.2] * 5)
    f = p.fitness([_row(3.5), _row(1.0, feasible=False, cv=1.0), _row(1.0, feasible=False, cv=2.0)])
    assert f[0] == 3.5 and f[0] < f[1] < f[2], f"got {f}"
    fallback = polish.CmaPolish(
        x0=np.full(5, 0.2),
        row0=_row(2.0, sigma=0.5),
        xl=np.zeros(5),
        xu=np.ones(5),
        settings=p.settings,
        seed=7,
        n_steps=2,
        task=PAPER,
        by_rule=False,
    )
    f = fallback.fitness([_row(2.0, sigma=0.5), _row(1.0, feasible=False, cv=0.5)])
    assert f[0] == 2.0 and f[1] >= polish.INFEASIBLE, f"without the σ limit: got {f}"
    start = fallback.best_x.copy()
    X = fallback.ask()
    fallback.tell([_row(2.0, sigma=0.5) for _ in X])  # as good as the start, no better
    assert np.array_equal(fallback.best_x, start), "a design only as good as the best replaced it"


def test_a_leg_whose_cma_stops_early_starts_again_at_the_best_but_not_after_the_last_step():
    """cma's own stop (convergence: stood in for by its stop() answering) before the last step starts
    a fresh leg at the best design so far with polish_sigma; at the last step nothing follows."""
    p = _polisher(restarts=0, n_steps=3, x0=[0.2] * 5)
    assert p.sigma == 0.2, f"the first leg's step: got {p.sigma}, polish_sigma is 0.2"
    for step in range(3):
        X = p.ask()
        es = p.es
        es.stop = lambda: {"tolx": 1e-11}  # noqa: B023  (this leg's cma says it has converged)
        p.tell([_row(float(np.sum((x - 0.7) ** 2))) for x in X])
        if step < 2:
            assert p.es is not es and p.leg == step + 1, f"step {step}: no fresh leg after cma stopped"
            assert np.allclose(p.es.mean, p.best_z, atol=1e-12) and p.sigma == 0.2, (p.es.mean, p.best_z, p.sigma)
        else:
            assert p.es is es and p.leg == 2, "a fresh leg after the last step"
