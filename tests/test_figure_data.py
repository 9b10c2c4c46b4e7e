"""The report's figures tested on what they plot: the arrays of the matplotlib artists against
the stored records, recomputed here with numpy (not through summary.py)."""

import itertools

import numpy as np
import pytest
from matplotlib.collections import PathCollection, PolyCollection

from report_fixtures import make_run

from gripperopt import figures, read_run

SAME = 1e-12  # the plotted value is the stored float64 (relative)


@pytest.fixture
def captured(monkeypatch):
    """The figure itself instead of its PNG bytes."""
    monkeypatch.setattr(figures, "png", lambda fig: fig)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("figs")
    return [
        read_run(make_run(root, "fixed", n_gen=4, pop=14, seed=3)),
        read_run(make_run(root, "variable", n_gen=4, pop=14, seed=4)),
    ]


def feasible_values(cols, f):
    v = np.asarray(cols[f], dtype=float)[np.asarray(cols["feasible"], dtype=bool)]
    return v[np.isfinite(v)]


def close(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.allclose(a, b, rtol=SAME, atol=0.0, equal_nan=True)


def test_the_fixture_has_infeasible_members_in_some_generation(runs):
    """Otherwise a statistic over every member and one over the feasible ones would agree."""
    share = [np.mean(c["feasible"]) for r in runs for c in r.population.values()]
    assert min(share) < 1.0 and max(share) > 0.0, share


def test_objectives_figure_plots_min_median_and_quartiles_of_the_feasible_members(runs, captured):
    run = runs[0]
    fig = figures.objectives_figure(run)
    gens = sorted(run.population)
    for f in run.task.objective_names:
        ax = next(a for a in fig.axes if a.get_ylabel().startswith(f"{f} ="))
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        want = {
            s: [q(feasible_values(run.population[g], f)) for g in gens]
            for s, q in (
                ("min", np.min),
                ("median", np.median),
                ("q25", lambda v: np.percentile(v, 25)),
                ("q75", lambda v: np.percentile(v, 75)),
            )
        }
        for label in ("min", "median"):
            x, y = lines[label].get_data()
            assert list(x) == gens, (f, label, x)
            assert close(y, want[label]), (
                f"{f}: the '{label}' line plots {np.round(y, 4)}, expected {np.round(want[label], 4)}"
            )
        band = [c for c in ax.collections if isinstance(c, PolyCollection)]
        assert len(band) == 1, f"{f}: expected one IQR band, got {len(band)}"
        verts = band[0].get_paths()[0].vertices
        for g, lo, hi in zip(gens, want["q25"], want["q75"]):
            ys = verts[np.isclose(verts[:, 0], g), 1]
            assert np.isclose(ys.min(), lo, rtol=SAME) and np.isclose(ys.max(), hi, rtol=SAME), (
                f"{f} generation {g}: IQR band spans {ys.min():.4f}..{ys.max():.4f}, expected {lo:.4f}..{hi:.4f}"
            )


def _best(cols):
    """The paper's rule, written out: feasible, finite, f3 and f4 < 0.3 N, least f1 + f2; else the
    feasible row with the least f1 + f2."""
    F = np.column_stack([np.asarray(cols[f], dtype=float) for f in ("f1", "f2", "f3", "f4")])
    ok = np.asarray(cols["feasible"], dtype=bool) & np.isfinite(F).all(axis=1)
    rule = ok & (F[:, 2] < 0.3) & (F[:, 3] < 0.3)
    pool = rule if rule.any() else ok
    return int(np.argmin(np.where(pool, F[:, 0] + F[:, 1], np.inf))) if pool.any() else None


def test_pareto_figure_plots_each_objective_pair_and_the_best_design(runs, captured):
    fig = figures.pareto_figure(runs)
    names = runs[0].task.objective_names
    for a, b in itertools.combinations(names, 2):
        ax = next(x for x in fig.axes if x.get_xlabel().startswith(f"{a} =") and x.get_ylabel().startswith(f"{b} ="))
        scat = {c.get_label(): c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)}
        for run in runs:
            pop = run.last_population()
            feas = np.asarray(pop["feasible"], dtype=bool)
            x, y = np.asarray(pop[a], dtype=float), np.asarray(pop[b], dtype=float)
            got = scat[run.label]
            assert close(got[:, 0], x[feas]) and close(got[:, 1], y[feas]), (
                f"({a}, {b}) {run.label}: plotted points are not the feasible members' ({a}, {b})"
            )
            if (~feas).any():
                got = scat[f"{run.label}, infeasible"]
                assert close(got[:, 0], x[~feas]) and close(got[:, 1], y[~feas]), (a, b, run.label, "infeasible")
            row = _best(pop)
            assert row is not None
            assert close(scat[f"best {run.mode}"], [[x[row], y[row]]]), (
                f"({a}, {b}) best {run.mode}: marker at {scat[f'best {run.mode}']}, expected row {row} ({x[row]}, {y[row]})"
            )


def test_constraint_figure_plots_the_cv_and_the_feasible_share(runs, captured):
    fig = figures.constraint_figure(runs)
    by_label = {}
    for ax in fig.axes:
        for ln in ax.get_lines():
            by_label.setdefault(ln.get_label(), []).append(ln)
    for k, run in enumerate(runs):
        gens = sorted(run.population)
        pop = [run.population[g] for g in gens]
        ev = [run.evaluations[g] for g in gens]
        want = {
            "population mean cv": [np.mean(c["cv"]) for c in pop],
            "population max cv": [np.max(c["cv"]) for c in pop],
            "feasible share (%)": [100 * np.mean(c["feasible"]) for c in pop],
            "offspring mean cv": [np.mean(c["cv"]) if np.mean(c["cv"]) > 0 else np.nan for c in ev],
            "offspring max cv": [np.max(c["cv"]) if np.max(c["cv"]) > 0 else np.nan for c in ev],
        }
        for label, y in want.items():
            x, got = by_label[label][k].get_data()
            assert list(x) == gens and close(got, y), (
                f"{run.label} '{label}': plots {np.round(got, 4)}, expected {np.round(y, 4)}"
            )
