"""The configured NSGA-II on synthetic problems (no simulator)."""

import numpy as np
from pymoo.core.problem import Problem

from gripperopt import algorithm, best_row, problem, record

PRESETS, AtLeastOnePM, AlgorithmSettings, make_algorithm = (
    algorithm.PRESETS,
    algorithm.AtLeastOnePM,
    algorithm.AlgorithmSettings,
    algorithm.make_algorithm,
)
full_vector, optimiser_bounds, rows_to_FG, PENALTY = (
    problem.full_vector,
    problem.optimiser_bounds,
    problem.rows_to_FG,
    problem.PENALTY,
)
failed_row_fields = record.failed_row_fields


C = np.array([0.2, 0.7, 0.4, 0.9, 0.55])  # planted optimum inside the feasible region


class Planted(Problem):
    """4 objectives w_i * |x - C|^2 (+ a tiny tilt) with one constraint x0 <= 0.8: the
    Pareto set is the single point C."""

    def __init__(self):
        super().__init__(n_var=5, n_obj=4, n_ieq_constr=1, xl=np.zeros(5), xu=np.ones(5))

    def _evaluate(self, X, out, *args, **kwargs):
        d2 = (X - C) ** 2
        out["F"] = np.stack(
            [d2.sum(1), (2 * d2).sum(1), (d2 * [1, 2, 3, 4, 5]).sum(1), (d2 * [5, 4, 3, 2, 1]).sum(1)], 1
        )
        out["G"] = (X[:, 0] - 0.8)[:, None]


def test_planted_optimum_found():
    problem = Planted()
    alg = make_algorithm(AlgorithmSettings(pop_size=40, n_gen=60))
    alg.setup(problem, termination=("n_gen", 60), seed=7, verbose=False)
    for _ in range(60):  # the same ask / evaluate-as-a-batch / tell path as optimize.py
        pop = alg.ask()
        alg.evaluator.eval(problem, pop)
        alg.tell(infills=pop)
    X = alg.pop.get("X")
    best = X[np.argmin(alg.pop.get("F")[:, 0])]
    assert np.max(np.abs(best - C)) < 0.02, best
    assert np.median(np.max(np.abs(X - C), axis=1)) < 0.05


def test_at_least_one_variable_mutates():
    problem = Planted()
    from pymoo.core.population import Population

    rng = np.random.default_rng(0)
    X = rng.random((2000, 5))
    pop = Population.new(X=X.copy())
    out = AtLeastOnePM(eta=20).do(problem, pop, random_state=np.random.default_rng(1)).get("X")
    changed = np.sum(out != X, axis=1)
    assert changed.min() >= 1
    assert abs(changed.mean() - (5 * 0.2 + 0.8**5)) < 0.1  # E = n p + (1-p)^n ~ 1.33 with p = 1/n


def test_paper_preset_is_the_paper():
    p = PRESETS["paper"]
    assert (p.pop_size, p.n_gen, p.sbx_prob, p.crowding_func) == (1000, 500, 0.5, "mnn")
    assert (p.stiffness_base, p.elite_share) == (1.0, 0.0)  # the paper searches S itself, no elite
    alg = make_algorithm(p)
    assert type(alg.mating.selection).__name__ == "RandomSelection"
    assert type(alg.initialization.sampling).__name__ == "FloatRandomSampling"
    assert alg.mating.mutation.at_least_once and float(alg.mating.mutation.prob.value) == 1.0
    assert float(alg.mating.crossover.prob.value) == 0.5 and type(alg.survival).__name__ == "RankAndCrowding"


def test_w_left_out_and_put_back():
    for mode, n in (("fixed", 20), ("variable", 23)):
        lo, hi = optimiser_bounds(mode)
        assert len(lo) == n and np.all(hi > lo)
        full = full_vector(lo[None, :], mode)
        assert full.shape == (1, n + 1)
        from gripperopt import design_from_vector

        assert design_from_vector(full[0], mode)["W"] == 15.0


def test_stiffness_on_a_log_scale_known_answers():
    """stiffness_base b = 1000: u = 0, 0.5, 1 -> S = 0, 2 (sqrt(1000) - 1) / 999 = 0.06131, 2 N·m/rad;
    the inverse gives u back; the columns are the three (fixed) or six (variable) stiffnesses."""
    lo, hi = np.zeros(3), np.full(3, 2.0)
    S = problem.stiffness_from_u(np.array([0.0, 0.5, 1.0]), lo, hi, 1000.0)
    expect = np.array([0.0, 2 * (1000**0.5 - 1) / 999, 2.0])
    assert np.max(np.abs(S - expect)) < 1e-12, f"expected S = {expect} N·m/rad, got {S}"
    u = np.linspace(0, 1, 11)
    back = problem.u_from_stiffness(problem.stiffness_from_u(u, 0.0, 2.0, 1000.0), 0.0, 2.0, 1000.0)
    assert np.max(np.abs(back - u)) < 1e-12
    from gripperopt import parameters

    for mode, n in (("fixed", 3), ("variable", 6)):
        cols = problem.stiffness_columns(mode)
        free = [q for q in parameters(mode) if q.upper > q.lower]
        assert len(cols) == n and all(free[i].unit == "N·m/rad" for i in cols), (mode, cols)


def test_the_problem_evaluates_the_decoded_stiffness():
    """With stiffness_base 1000 the optimiser's stiffness columns are u in [0, 1]; the runner gets
    S = stiffness_from_u(u) and every other parameter as it was; with base 1 (the paper) it gets X."""
    captured = []

    class Capture:
        def evaluate(self, X_full, mode, **kw):
            captured.append(np.array(X_full))
            return [failed_row_fields("not evaluated") for _ in X_full]

    for base in (1000.0, 1.0):
        pr = problem.GripperProblem("variable", runner=Capture(), stiffness_base=base)
        cols = problem.stiffness_columns("variable")
        lo, hi = optimiser_bounds("variable")
        if base > 1:
            assert np.all(pr.xl[cols] == 0) and np.all(pr.xu[cols] == 1)
        others = np.setdiff1d(np.arange(len(lo)), cols)
        assert np.all(pr.xl[others] == lo[others]) and np.all(pr.xu[others] == hi[others])
        X = pr.xl + np.random.default_rng(3).random((5, pr.n_var)) * (pr.xu - pr.xl)
        pr.evaluate(X)
        got = captured[-1][:, problem.free_mask("variable")]
        want = X.copy()
        if base > 1:
            want[:, cols] = problem.stiffness_from_u(X[:, cols], lo[cols], hi[cols], base)
        assert np.array_equal(got, want), (base, got - want)


def test_penalties_are_finite_and_failures_infeasible():
    row = failed_row_fields("evaluation failed: boom")
    F, G = rows_to_FG([row])
    assert np.all(F == PENALTY) and np.all(G == PENALTY)


def test_best_design_rule():
    F = np.array([[10, 10, 0.1, 0.1], [5, 5, 0.4, 0.1], [8, 9, 0.2, 0.29], [1, 1, 0.1, 0.1]])
    assert best_row(F, np.array([True, True, True, False]), fallback=False) == (2, True)


class _Gen:
    """What EpsilonRankAndCrowding reads of the algorithm: pymoo's generation count."""

    def __init__(self, n_gen, n_max_gen=None):
        self.n_gen = n_gen


def _pop(F, cv):
    from pymoo.core.population import Population

    pop = Population.new(X=np.zeros((len(F), 1)), F=np.asarray(F, float)[:, None], G=np.asarray(cv, float)[:, None])
    pop.set("CV", np.asarray(cv, float)[:, None])
    return pop


class _OneObj(Problem):
    def __init__(self):
        super().__init__(n_var=1, n_obj=1, n_ieq_constr=1, xl=0.0, xu=1.0)


def test_epsilon_survival_known_answer():
    """Four designs: A feasible f=10, B cv=0.5 f=1, C cv=5 f=0.5, D feasible f=20; two survive.
    Feasibility first keeps {A, D}; with eps = 1 (B counts as feasible) it keeps {B, A}; once
    eps has fallen to 0 it is pymoo's survival again."""
    F, cv = [10, 1, 0.5, 20], [0, 0.5, 5, 0]
    surv = algorithm.EpsilonRankAndCrowding(crowding_func="cd", eps_until=0.5, n_gen=100)
    surv.eps0 = 2.0  # eps = 2 (1 - t / 0.5): 1 at a quarter of the run, 0 from half of it
    early, late = _Gen(25), _Gen(50)
    assert surv.eps(early) == 1.0 and surv.eps(late) == 0.0
    assert surv.eps(_Gen(250)) == 0.0  # an extended run goes on with eps = 0

    def pick(alg):
        return sorted(
            float(f)
            for f in surv.do(
                _OneObj(), _pop(F, cv), n_survive=2, algorithm=alg, random_state=np.random.default_rng(0)
            ).get("F")[:, 0]
        )

    assert pick(early) == [1.0, 10.0], pick(early)
    assert pick(late) == [10.0, 20.0], pick(late)
    from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

    plain = RankAndCrowding(crowding_func="cd").do(
        _OneObj(), _pop(F, cv), n_survive=2, random_state=np.random.default_rng(0)
    )
    assert sorted(plain.get("F")[:, 0]) == pick(late)


def test_epsilon_schedule_power():
    """eps = eps0 (1 - t / eps_until)^eps_power: with eps0 = 8, eps_until = 0.5 and power 3,
    a quarter of the run gives 8 * 0.5^3 = 1; power 1 (the default) gives 4."""
    surv = algorithm.EpsilonRankAndCrowding(crowding_func="cd", eps_until=0.5, n_gen=100, eps_power=3.0)
    surv.eps0 = 8.0
    assert surv.eps(_Gen(25)) == 1.0 and surv.eps(_Gen(50)) == 0.0
    surv.eps_power = 1.0
    assert surv.eps(_Gen(25)) == 4.0
    assert algorithm.EpsilonRankAndCrowding(crowding_func="cd", eps_until=0.5, n_gen=100).eps_power == 1.0
    s = AlgorithmSettings(constraint_handling="epsilon", eps_power=2.5)
    assert make_algorithm(s).survival.eps_power == 2.5


def test_epsilon_survival_sets_eps0_from_the_initial_population():
    surv = algorithm.EpsilonRankAndCrowding(crowding_func="cd", eps_until=0.5, n_gen=10)
    surv.do(
        _OneObj(),
        _pop([1, 2, 3, 4], [0, 1, 2, 5]),
        n_survive=4,
        algorithm=_Gen(1),
        random_state=np.random.default_rng(0),
    )
    assert surv.eps0 == 2.0  # the mean CV of the first population it sees


class _FourObj(Problem):
    def __init__(self):
        super().__init__(n_var=1, n_obj=4, n_ieq_constr=1, xl=0.0, xu=1.0)


def test_elite_share_keeps_the_smallest_force_sum_within_eps():
    """Six designs (f1, f2, f3, f4), four survive, elite_share 0.25 -> one elite: the design with the
    smallest f1 + f2 among those within eps (cv <= eps), first; the other three are pymoo's rank and
    crowding of the rest. A design beyond eps with a smaller sum is not an elite; with eps = 0 only
    a feasible design can be one. Off (0) is the survival without an elite."""
    from pymoo.core.population import Population
    from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

    F = np.array(
        [[9, 9, 0.1, 0.1], [3, 4, 0.5, 0.6], [1, 1, 0.2, 0.2], [6, 6, 0.05, 0.3], [8, 2, 0.3, 0.05], [4, 5, 0.4, 0.4]],
        float,
    )
    cv = np.array([0, 0.5, 3.0, 0, 0, 0], float)

    def pop():
        p = Population.new(X=np.arange(6, dtype=float)[:, None], F=F, G=cv[:, None])
        p.set("CV", cv[:, None])
        return p

    def pick(surv, gen):
        out = surv.do(_FourObj(), pop(), n_survive=4, algorithm=_Gen(gen), random_state=np.random.default_rng(0))
        return [int(x) for x in out.get("X")[:, 0]]

    surv = algorithm.EpsilonRankAndCrowding(crowding_func="cd", eps_until=0.5, n_gen=100, elite_share=0.25)
    surv.eps0 = 2.0  # eps 1 at generation 25, 0 from 50
    early, late = pick(surv, 25), pick(surv, 50)
    assert early[0] == 1, early  # 3 + 4 = 7 N within eps = 1; design 2 (2 N) has cv 3 > eps
    assert late[0] == 5, late  # eps = 0: of the feasible 18, 12, 10 and 9 N, design 5's 4 + 5 = 9 N
    rest = [i for i in range(6) if i != late[0]]
    plain = RankAndCrowding(crowding_func="cd").do(
        _FourObj(), pop()[rest], n_survive=3, random_state=np.random.default_rng(0)
    )
    assert late[1:] == [int(x) for x in plain.get("X")[:, 0]], (late, plain.get("X")[:, 0])
    off = algorithm.EpsilonRankAndCrowding(crowding_func="cd", eps_until=0.5, n_gen=100)
    off.eps0 = 2.0
    whole = RankAndCrowding(crowding_func="cd").do(
        _FourObj(), pop(), n_survive=4, random_state=np.random.default_rng(0)
    )
    assert pick(off, 50) == [int(x) for x in whole.get("X")[:, 0]]  # off, eps 0: pymoo's survival of all six
    assert make_algorithm(AlgorithmSettings(elite_share=0.1)).survival.elite_share == 0.1
    assert make_algorithm(AlgorithmSettings(elite_share=0.1)).survival.eps(_Gen(1)) == 0.0  # feasibility first


def test_other_presets_find_the_planted_optimum():
    """Every preset's operators (selection, constraint handling) still solve the planted problem."""
    problem_ = Planted()
    for name, p in PRESETS.items():
        s = AlgorithmSettings(**{**p.to_dict(), "pop_size": 40, "n_gen": 60, "pm_prob_var": p.pm_prob_var})
        alg = make_algorithm(s)
        alg.setup(problem_, termination=("n_gen", 60), seed=7, verbose=False)
        for _ in range(60):
            pop = alg.ask()
            alg.evaluator.eval(problem_, pop)
            alg.tell(infills=pop)
        best = alg.pop.get("X")[np.argmin(alg.pop.get("F")[:, 0])]
        assert np.max(np.abs(best - C)) < 0.02, (name, best)


def test_epsilon_preset_runs_with_any_termination():
    """The schedule's length comes from the settings, not from pymoo's termination object."""
    from pymoo.optimize import minimize

    s = AlgorithmSettings(**{**PRESETS["quick"].to_dict(), "pop_size": 20, "n_gen": 10, "pm_prob_var": None})
    res = minimize(Planted(), make_algorithm(s), ("n_eval", 200), seed=1, verbose=False)
    assert res.algorithm.evaluator.n_eval >= 200


def _prune_from_scratch(F, U, n_remove, weight, k=2):
    """The pruning of ``algorithm.prune_by_crowding`` written the slow way: every crowding value
    recomputed from all pairwise distances after each removal."""
    span = F.max(0) - F.min(0)
    span[span == 0] = 1
    Z = np.hstack([(F - F.min(0)) / span, U * np.sqrt(weight * F.shape[1] / U.shape[1])])
    D = ((Z[:, None, :] - Z[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(D, np.inf)
    alive = np.ones(len(F), bool)
    ends = np.unique(np.concatenate([np.argmin(F, 0), np.argmax(F, 0)]))
    for _ in range(n_remove):
        idx = np.flatnonzero(alive)
        d = np.prod(np.sort(D[np.ix_(idx, idx)], axis=1)[:, :k], axis=1)
        d[np.isin(idx, ends)] = np.inf
        alive[idx[np.argmin(d)]] = False
    return np.flatnonzero(alive)


def test_decision_crowding_prunes_twins_in_design_space():
    """Five designs along a front at t = 0, 0.2, 0.5, 0.75, 1 in objective space; designs 2 and 3
    have the same design vector, the others lie far apart. One must go. Crowded by the objectives
    alone (a weight of 1e-9) design 1, the closest to an end, goes; with the design vector weighed
    in (0.1, 1, 4) one of the twins goes; the two ends of the front are kept either way."""
    t = np.array([0.0, 0.2, 0.5, 0.75, 1.0])
    F = np.column_stack([t, 1 - t])
    U = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5], [0.5, 0.5], [0.0, 1.0]])
    assert list(algorithm.prune_by_crowding(F, U, 1, weight=1e-9)) == [0, 2, 3, 4]
    for w in (0.1, 1.0, 4.0):
        kept = algorithm.prune_by_crowding(F, U, 1, weight=w)
        assert len(kept) == 4 and {0, 1, 4} <= set(kept) and not {2, 3} <= set(kept), (w, kept)


def test_decision_crowding_pruning_equals_the_slow_way():
    """The incremental update of the neighbours' crowding gives what recomputing from scratch
    gives, on random fronts of 4 objectives and 20 design variables."""
    rng = np.random.default_rng(3)
    for n, n_remove, w in [(30, 10, 1.0), (120, 60, 0.3), (200, 99, 4.0)]:
        F, U = rng.random((n, 4)), rng.random((n, 20))
        got = algorithm.prune_by_crowding(F, U, n_remove, weight=w)
        assert np.array_equal(got, _prune_from_scratch(F, U, n_remove, w)), (n, n_remove, w)
        assert len(got) == n - n_remove


def test_decision_crowding_setting_reaches_the_survival_and_off_is_pymoo():
    """decision_crowding > 0 makes the survival crowd in the joint space (with feasibility first
    too); 0 is pymoo's survival."""
    s = make_algorithm(AlgorithmSettings(decision_crowding=1.0)).survival
    assert isinstance(s, algorithm.EpsilonRankAndCrowding) and s.decision_crowding == 1.0
    assert s.eps(_Gen(1)) == 0.0  # feasibility first: eps is 0
    from pymoo.core.population import Population
    from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

    F = np.array([[0.0, 1.0], [0.25, 0.75], [0.5, 0.5], [0.75, 0.25], [1.0, 0.0], [0.1, 0.95]])

    class _P(Problem):
        def __init__(self):
            super().__init__(n_var=2, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def pop():
        X = np.array([[0, 0], [0.5, 0.5], [0.5, 0.5], [1, 0], [0, 1], [0.9, 0.9]], float)
        p = Population.new(X=X, F=F, G=np.zeros((6, 1)))
        p.set("CV", np.zeros((6, 1)))
        return p

    on = s.do(_P(), pop(), n_survive=4, algorithm=_Gen(1), random_state=np.random.default_rng(0))
    assert len(on) == 4
    off = algorithm.EpsilonRankAndCrowding(crowding_func="cd", eps_until=0.0, n_gen=10)
    plain = RankAndCrowding(crowding_func="cd")

    def pick(surv):
        return sorted(
            map(
                tuple,
                surv.do(_P(), pop(), n_survive=4, algorithm=_Gen(1), random_state=np.random.default_rng(0)).get("F"),
            )
        )

    assert pick(off) == pick(plain)


def test_every_setting_is_checked_by_the_settings_themselves():
    """AlgorithmSettings checks itself: every field is in exactly one of its tables of what is
    allowed, a preset is valid, and a bad value of each kind is refused in one line naming the
    field, the value and what is allowed (no run needed: make_config passes the same message on)."""
    import dataclasses

    import pytest

    from gripperopt import algorithm as A

    tables = [set(A.INT_MIN), set(A.FLOAT_RANGE), set(A.CHOICES), set(A.BOOLS), {"polish_popsize"}]
    names = [f.name for f in dataclasses.fields(A.AlgorithmSettings)]
    for n in names:
        assert sum(n in t for t in tables) == 1, n
    assert all(s.first_error() is None for s in A.PRESETS.values())
    for bad, msg in [
        ({"pop_size": 3}, "pop_size = 3 is not allowed; it must be an integer >= 4"),
        ({"eps_power": 30.0}, "eps_power = 30.0 is not allowed; it must be a number in [0.1, 20]"),
        ({"selection": "best"}, "selection = 'best' is not known; allowed: random, tournament"),
        ({"eliminate_duplicates": 1}, "eliminate_duplicates = 1 is not allowed; it must be true or false"),
        (
            {"polish_popsize": 1},
            "polish_popsize = 1 is not allowed; it must be 0 (CMA-ES's default) or an integer >= 2",
        ),
    ]:
        with pytest.raises(A.SettingsError) as e:
            A.AlgorithmSettings(**bad)
        assert str(e.value) == msg and e.value.setting == next(iter(bad))
