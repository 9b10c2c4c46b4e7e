"""Search variants that are not run settings, screened against the quick preset at its budget:
`python benchmarks/search_variants.py --mode variable --seeds 1,2,3 --variants quick,islands=4@0.6`

Each variant changes how pymoo's NSGA-II (the `quick` preset's settings, `--pop` x `--gens`) is
driven over `GripperProblem`, and is scored on its evaluations as `benchmarks/search_quality.py`
scores a method (`gripperopt.search_quality.score`: best feasible f1 + f2 and the rest). The
variants, measured and not adopted (docs/notebook/
2026-12-15-islands-surrogate-mirror-shrinking.md):

* `quick`: the preset itself (as `gripperopt optimize --search quick` runs it);
* `islands=K@T`: K populations of pop/K evolve apart (mating and survival within each) until
  T of the run, then merge into one of `pop` for the rest; the eps schedule is the run's;
* `preselect=M`: each generation M x pop children are made, their objectives and violation
  predicted from every design evaluated so far (5 nearest neighbours in the scaled design
  space, inverse-distance weighted), the survival picks pop of them, only those are evaluated;
* `mirror=P`: after the preset's mutation, a share P of the children get one variable whose
  bounds are symmetric about 0 (H1..H3, K1..K3) negated: the joint or pulley moved to the other
  side of the finger's centre line;
* `lpsr=P0:P1`: the population shrinks linearly from P0 to P1 over the run (linear population
  size reduction); choose P0 + P1 = 2 pop to keep the budget.

Prints a table per seed, then median and range per variant, and writes it as CSV (--csv).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from types import SimpleNamespace

import numpy as np
from pymoo.core.mutation import Mutation
from pymoo.core.population import Population

from gripperopt import LocalPoolRunner, algorithm, problem, search_quality


class LoggedProblem(problem.GripperProblem):
    """The optimiser's problem, keeping every evaluation's objectives, feasibility and generation."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.log: list[tuple] = []
        self.generation = -1  # this benchmark's own count, set by its loops

    def _evaluate(self, X, out, *args, **kwargs):
        super()._evaluate(X, out, *args, generation=self.generation, **kwargs)
        self.log += [(self.generation, r["f1"], r["f2"], r["f3"], r["f4"], bool(r["feasible"])) for r in out["row"]]


def _setup(settings, prob, seed, *, pop_size=None):
    alg = algorithm.make_algorithm(settings if pop_size is None else dataclasses.replace(settings, pop_size=pop_size))
    alg.setup(prob, termination=("n_gen", settings.n_gen), seed=seed, verbose=False)
    return alg


def _generations(alg, prob, n_gen):
    for g in range(n_gen):
        prob.generation = g
        alg.next()
    return alg


def run_quick(settings, prob, seed):
    return _generations(_setup(settings, prob, seed), prob, settings.n_gen)


def run_islands(settings, prob, seed, k: int, until: float):
    """``k`` NSGA-IIs of pop/k (seeds ``100 seed + j``) for ``round(until n_gen)`` generations, then
    one NSGA-II of pop started from their merged populations (not evaluated again), its eps
    schedule shifted to go on where theirs were."""
    n_gen, merge = settings.n_gen, int(round(until * settings.n_gen))
    islands = [_setup(settings, prob, 100 * seed + j, pop_size=settings.pop_size // k) for j in range(k)]
    for g in range(merge):
        prob.generation = g
        for isl in islands:
            isl.next()
    alg = algorithm.make_algorithm(settings)
    alg.initialization.sampling = Population.merge(*[isl.pop for isl in islands])
    surv = alg.survival
    surv.eps0 = float(np.mean([isl.survival.eps0 for isl in islands]))
    run_eps = type(surv).eps  # the schedule of the whole run, at the merged algorithm's count + merge
    surv.eps = lambda alg_now: run_eps(surv, SimpleNamespace(n_gen=(getattr(alg_now, "n_gen", None) or 1) + merge))
    alg.setup(prob, termination=("n_gen", n_gen - merge + 1), seed=seed, verbose=False)
    g = merge - 1  # the first step only takes the merged population in
    while alg.has_next():
        prob.generation = g
        alg.next()
        g += 1
    return alg


def _knn(Xa, Ya, Xc, k=5):
    a2, c2 = (Xa**2).sum(1), (Xc**2).sum(1)
    D = np.maximum(c2[:, None] + a2[None, :] - 2.0 * Xc @ Xa.T, 0.0)
    nb = np.argpartition(D, k, axis=1)[:, :k]
    w = 1.0 / (np.take_along_axis(D, nb, 1) + 1e-12)
    return np.einsum("ij,ijk->ik", w, Ya[nb]) / w.sum(1, keepdims=True)


def run_preselect(settings, prob, seed, m: int):
    alg = _setup(settings, prob, seed)
    span = prob.xu - prob.xl
    seen_x, seen_y = [], []
    for g in range(settings.n_gen):
        prob.generation = g
        if g == 0:
            infills = alg.ask()
        else:
            cand = alg.mating.do(prob, alg.pop, m * settings.pop_size, algorithm=alg, random_state=alg.random_state)
            pred = _knn(np.vstack(seen_x), np.vstack(seen_y), (cand.get("X") - prob.xl) / span)
            cand.set("F", pred[:, :-1])
            cand.set("CV", pred[:, -1:])
            chosen = alg.survival.do(
                prob, cand, n_survive=settings.pop_size, algorithm=alg, random_state=alg.random_state
            )
            infills = Population.new("X", chosen.get("X"))
        alg.evaluator.eval(prob, infills)
        alg.tell(infills=infills)
        seen_x.append((infills.get("X") - prob.xl) / span)
        seen_y.append(np.hstack([np.minimum(infills.get("F"), 1e4), np.minimum(infills.get("CV"), 1e5)]))
    return alg


class MirrorMutation(Mutation):
    """``inner``, then for a share ``p`` of the children one variable with bounds symmetric about 0
    (chosen uniformly) negated."""

    def __init__(self, inner, p: float):
        super().__init__()
        self.inner, self.p = inner, float(p)

    def _do(self, prob, X, random_state=None, **kwargs):
        X = np.array(self.inner._do(prob, X, random_state=random_state, **kwargs), dtype=float)
        cols = np.flatnonzero(np.isclose(prob.xl, -prob.xu))
        hit = random_state.random(len(X)) < self.p
        j = random_state.choice(cols, size=len(X))
        rows = np.flatnonzero(hit)
        X[rows, j[rows]] = -X[rows, j[rows]]
        return X


def run_mirror(settings, prob, seed, p: float):
    alg = _setup(settings, prob, seed)
    alg.mating.mutation = MirrorMutation(alg.mating.mutation, p)
    return _generations(alg, prob, settings.n_gen)


def lpsr_sizes(p0: int, p1: int, n_gen: int) -> list[int]:
    """The population of each generation, linear from ``p0`` to ``p1``."""
    return [int(round(p0 + (p1 - p0) * g / max(n_gen - 1, 1))) for g in range(n_gen)]


def run_lpsr(settings, prob, seed, p0: int, p1: int):
    sizes = lpsr_sizes(p0, p1, settings.n_gen)
    alg = _setup(settings, prob, seed, pop_size=sizes[0])
    for g in range(settings.n_gen):
        prob.generation = g
        if g:
            alg.pop_size = alg.n_offsprings = sizes[g]
        alg.next()
    return alg


def parse_variant(text: str):
    """``"islands=4@0.6"`` -> (runner function, its arguments); raises ValueError naming what is allowed."""
    name, _, arg = text.partition("=")
    try:
        if name == "quick" and not arg:
            return run_quick, ()
        if name == "islands":
            k, _, t = arg.partition("@")
            return run_islands, (int(k), float(t))
        if name == "preselect":
            return run_preselect, (int(arg),)
        if name == "mirror":
            return run_mirror, (float(arg),)
        if name == "lpsr":
            a, _, b = arg.partition(":")
            return run_lpsr, (int(a), int(b))
    except ValueError:
        pass
    raise ValueError(f"variant '{text}' is not known; available: quick, islands=K@T, preselect=M, mirror=P, lpsr=P0:P1")


def score_variant(text: str, mode: str, *, pop: int, gens: int, seed: int, runner) -> dict:
    """The search-quality metrics of one variant and seed (``search_quality.score``)."""
    fn, args = parse_variant(text)
    settings = dataclasses.replace(algorithm.PRESETS["quick"], pop_size=pop, n_gen=gens)
    prob = LoggedProblem(mode, runner=runner, stiffness_base=settings.stiffness_base)
    alg = fn(settings, prob, seed, *args)
    log = np.array(prob.log, dtype=float).reshape(-1, 6)
    last = alg.pop.get("CV")[:, 0] <= 0
    m = search_quality.score(log[:, 1:5], log[:, 5] > 0, log[:, 0], float(np.mean(last)))
    return {"mode": mode, "method": text, "seed": seed, "pop": pop, "gens": gens, **m, "evaluations": len(log)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", default="variable", choices=["fixed", "variable"])
    ap.add_argument("--pop", type=int, default=160)
    ap.add_argument("--gens", type=int, default=100)
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--variants", default="quick,islands=4@0.6")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--csv", default="search_variants.csv")
    a = ap.parse_args()
    variants = a.variants.split(",")
    try:
        for v in variants:
            parse_variant(v)
    except ValueError as e:
        sys.exit(f"search_variants: {e}")
    rows = []
    with LocalPoolRunner(a.workers) as runner:
        for v in variants:
            for seed in (int(s) for s in a.seeds.split(",")):
                rows.append(score_variant(v, a.mode, pop=a.pop, gens=a.gens, seed=seed, runner=runner))
                print(
                    f"  {v} seed {seed}: best f1 + f2 {rows[-1]['best_f1f2']:.2f} N "
                    f"({rows[-1]['evaluations']} evaluations)",
                    flush=True,
                )
    rows = [{k: r[k] for k in r if k != "evaluations"} for r in rows]
    rows = search_quality.with_medians(rows)
    print(f"{a.mode}, {a.pop} x {a.gens} per seed")
    print(search_quality.format_table(rows))
    print(f"wrote {search_quality.write_csv(rows, a.csv)}")
