"""The search-variants benchmark (benchmarks/search_variants.py) at a tiny budget: each variant
spends the budget it says, `quick` is the preset as a run makes it, and bad names are refused."""

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

import gripperopt
from gripperopt import SerialRunner

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "search_variants.py"
POP, GENS = 8, 4


@pytest.fixture(scope="module")
def sv():
    spec = importlib.util.spec_from_file_location("search_variants", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize(
    "variant, expected",
    [
        ("quick", POP * GENS),
        ("islands=2@0.5", POP * GENS),
        ("preselect=3", POP * GENS),
        ("mirror=0.5", POP * GENS),
        ("lpsr=12:4", 12 + 9 + 7 + 4),
    ],
)
def test_each_variant_spends_its_budget(sv, variant, expected):
    row = sv.score_variant(variant, "fixed", pop=POP, gens=GENS, seed=1, runner=SerialRunner())
    assert row["evaluations"] == expected, f"{variant}: expected {expected} evaluations, got {row['evaluations']}"
    assert set(gripperopt.search_quality.METRICS) <= set(row)


def test_lpsr_sizes_are_linear_and_keep_the_budget(sv):
    sizes = sv.lpsr_sizes(256, 64, 100)
    assert sizes[0] == 256 and sizes[-1] == 64
    assert np.all(np.diff(sizes) <= 0)
    assert abs(sum(sizes) - 160 * 100) <= 50, f"expected about 16,000 evaluations, got {sum(sizes)}"


def test_quick_is_the_preset_as_a_run_makes_it(sv, tmp_path):
    """The benchmark's own loop over the problem gives the evaluations of `gripperopt optimize`."""
    prob = sv.LoggedProblem(
        "fixed", runner=SerialRunner(), stiffness_base=gripperopt.algorithm.PRESETS["quick"].stiffness_base
    )
    settings = dataclasses.replace(gripperopt.algorithm.PRESETS["quick"], pop_size=POP, n_gen=GENS)
    sv.run_quick(settings, prob, 3)
    cfg = gripperopt.make_config(mode="fixed", preset="quick", pop_size=POP, n_gen=GENS, seed=3)
    run = gripperopt.run_optimization(cfg, tmp_path / "run", runner=SerialRunner(), progress=False)
    ev = gripperopt.store.table_to_arrays(gripperopt.read_evaluations(run))
    mine = np.array([r[1:5] for r in prob.log], dtype=float)
    theirs = np.column_stack([ev[k] for k in gripperopt.OBJECTIVES]).astype(float)
    assert mine.shape == theirs.shape
    np.testing.assert_array_equal(np.nan_to_num(mine, nan=-1.0), np.nan_to_num(theirs, nan=-1.0))


def test_mirror_negates_only_symmetric_variables(sv):
    class Same:
        def _do(self, prob, X, random_state=None, **kwargs):
            return X

    prob = gripperopt.problem.GripperProblem("fixed", runner=SerialRunner())
    X = np.random.default_rng(0).uniform(prob.xl, prob.xu, size=(200, prob.n_var))
    Y = sv.MirrorMutation(Same(), 1.0)._do(prob, X.copy(), random_state=np.random.default_rng(1))
    changed = np.argwhere(Y != X)
    names = [p.name for p in gripperopt.parameters("fixed") if p.lower < p.upper]
    assert len(changed) == 200, f"expected one variable changed per child, got {len(changed)} changes"
    assert {names[j] for j in changed[:, 1]} <= {"H1", "H2", "H3", "K1", "K2", "K3"}
    np.testing.assert_array_equal(Y[changed[:, 0], changed[:, 1]], -X[changed[:, 0], changed[:, 1]])


def test_an_unknown_variant_names_the_allowed_ones(sv):
    with pytest.raises(ValueError, match="variant 'islnds=4' is not known; available: quick, islands"):
        sv.parse_variant("islnds=4")
    with pytest.raises(ValueError, match="variant 'islands=four' is not known"):
        sv.parse_variant("islands=four")
