"""Property-based tests (hypothesis; issue 34), bounded so that CI stays fast: the best-design
rule's invariants, design JSON and task TOML parsing of any input, to_si and back, the run file's
[fabrication] table, the outline check's depth against a single disc computed by hand, and a
checkpoint's round trip through its file."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from pymoo.core.problem import Problem

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

import gripperopt as g  # noqa: E402
from gripperopt import checkpoint, store  # noqa: E402

# derandomize: the same examples on every run, so that CI's verdict does not depend on a draw (for a wider
# search, set derandomize=False and max_examples higher locally: a random draw found the newline bug below)
FAST = settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
PAPER = g.paper_task()
LIMIT = g.STD_LIMIT_N

# populations of the paper's task: f1..f4 (F_A, F_A, sigma, sigma) from a small grid, so ties happen
force = st.sampled_from([1.0, 2.5, 4.0, 4.0, 7.5, 10.0, float("nan")])
sigma = st.sampled_from([0.1, 0.25, 0.29, 0.3, 0.31, 0.5])
member = st.tuples(force, force, sigma, sigma, st.booleans())
population = st.lists(member, min_size=1, max_size=30)


def _arrays(pop):
    F = np.array([m[:4] for m in pop], dtype=float)
    feas = np.array([m[4] for m in pop], dtype=bool)
    return F, feas


@FAST
@given(population, st.sampled_from([None, (1.0, 1.0), (2.0, 0.5), (0.0, 1.0)]))
def test_the_rules_pick_meets_it_or_is_the_marked_fallback(pop, weights):
    F, feas = _arrays(pop)
    found = g.best_row(F, feas, task=PAPER, weights=weights)
    usable = feas & np.all(np.isfinite(F), axis=1)
    meets = usable & (F[:, 2] < LIMIT) & (F[:, 3] < LIMIT)
    w = (1.0, 1.0) if weights is None else weights
    total = w[0] * F[:, 0] + w[1] * F[:, 1]
    if not usable.any():
        assert found is None
        return
    row, by_rule = found
    assert usable[row]
    pool = meets if meets.any() else usable
    assert by_rule == bool(meets.any())
    assert pool[row] and total[row] == total[pool].min(), (row, total[pool].min())
    assert row == int(np.flatnonzero(pool & (total == total[pool].min()))[0])  # of equal sums, the first


@FAST
@given(population, st.randoms(use_true_random=False))
def test_permuting_the_population_does_not_change_the_picked_design(pop, rnd):
    """The pick's sum and whether it is the rule's do not depend on the order; nor does the design
    picked, unless another member has the same sum (then the first of them wins: the rule is "the
    smallest f1 + f2" and says nothing of ties, which real populations of distinct designs do not have)."""
    F, feas = _arrays(pop)
    order = list(range(len(pop)))
    rnd.shuffle(order)
    a, b = g.best_row(F, feas, task=PAPER), g.best_row(F[order], feas[order], task=PAPER)
    assert (a is None) == (b is None)
    if a is None:
        return
    assert a[1] == b[1]
    total = F[:, 0] + F[:, 1]
    assert total[a[0]] == total[order][b[0]]
    usable = feas & np.all(np.isfinite(F), axis=1)
    if np.count_nonzero(usable & (total == total[a[0]])) == 1:
        assert np.array_equal(F[a[0]], F[order][b[0]]), (F[a[0]], F[order][b[0]])


_names = [p.name for p in g.parameters("fixed")]
json_value = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**6), 10**6) | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
    max_leaves=6,
)
design_like = st.dictionaries(
    st.sampled_from(_names + ["mode", "SE1", "SP1", "x"]), json_value | st.floats(0, 200), max_size=len(_names) + 2
)


@FAST
@given(design_like | json_value)
def test_any_design_json_is_a_design_or_one_line(data):
    try:
        d = g.design_from_dict(data)
    except g.DesignError as e:
        assert "\n" not in str(e) and str(e), repr(e)
        return
    except (TypeError, AttributeError) as e:  # a non-mapping: refused, but not as a traceback-worthy bug
        pytest.fail(f"design_from_dict({data!r}) raised {type(e).__name__}: {e}")
    assert isinstance(d, g.Design)


task_like = st.fixed_dictionaries(
    {},
    optional={
        "name": json_value,
        "description": json_value,
        "grasp": st.lists(
            st.dictionaries(
                st.sampled_from(
                    [
                        "name",
                        "object",
                        "radius_mm",
                        "width_mm",
                        "height_mm",
                        "type",
                        "target_force_n",
                        "min_contact_force_n",
                        "objectives",
                        "stiffness",
                        "extra",
                    ]
                ),
                json_value
                | st.sampled_from(["cylinder", "box", "sphere", "pinch", "enveloping", "c1", 40.0, 2.0, 0.4]),
                max_size=9,
            ),
            max_size=3,
        )
        | json_value,
    },
)


@FAST
@given(task_like)
def test_any_task_table_is_a_task_or_one_line(data):
    try:
        t = g.task_from_dict(data)
    except g.TaskError as e:
        assert "\n" not in str(e) and str(e), repr(e)
        return
    assert isinstance(t, g.Task) and 1 <= len(t.grasps)
    assert g.task_from_dict(t.to_dict()) == t  # and it writes out as what it read


@FAST
@given(st.sampled_from(["fixed", "variable"]), st.data())
def test_to_si_and_back(mode, data):
    params = g.parameters(mode)
    values = {p.name: data.draw(st.floats(p.lower, p.upper, allow_nan=False)) for p in params}
    d = g.design_from_dict({"mode": mode, **values})
    for obj in ("box", "cylinder"):
        si = g.to_si(d, obj)
        back = {
            **{f"L{i}": si.L[i] * 1e3 for i in range(7)},
            **{f"{k}{i + 1}": getattr(si, k)[i] * 1e3 for k in "RHK" for i in range(3)},
            "theta": math.degrees(si.theta),
            "W": si.W * 1e3,
        }
        for k, v in back.items():
            assert math.isclose(v, values[k], rel_tol=1e-12, abs_tol=1e-12), (k, v, values[k])
        S = d.stiffness(obj)
        assert tuple(si.S) == tuple(float(s) for s in S)


@FAST
@given(
    st.dictionaries(
        st.sampled_from(
            [
                "buildable",
                "pin_diameter_mm",
                "pin_clearance_mm",
                "min_wall_mm",
                "tendon_diameter_mm",
                "tendon_clearance_mm",
                "pin",
            ]
        ),
        st.booleans() | st.floats(-1, 10) | st.text(max_size=3),
        max_size=4,
    )
)
def test_any_fabrication_table_is_a_rule_or_one_line(table):
    try:
        cfg = g.make_config(mode="fixed", fabrication=table)
    except g.ConfigError as e:
        assert "\n" not in str(e) and str(e), repr(e)
        return
    assert (cfg.task.build is not None) == (table.get("buildable") is True)


@FAST
@given(
    st.floats(-30, 30), st.floats(-10, 80), st.floats(0.5, 6), st.sampled_from(["box", "cylinder"]), st.floats(10, 60)
)
def test_the_outline_depth_of_one_disc_is_its_radius_less_its_distance(x, z, r, shape, z_obj):
    """A single disc (the palm's frame is the world's) against the box (30 x 50 mm) or the cylinder
    (r = 40 mm) centred at (0, z_obj): depth = r - signed distance of its centre, by hand."""
    discs = g.fab_outline.Discs(centres=np.array([[x, z]]), radii=np.array([r]), part=np.array([0]))
    layout = g.geometry.finger_layout(g.to_si(g.preset("paper-fixed-best"), None))
    if shape == "box":
        dx, dz = abs(x) - 15.0, abs(z - z_obj) - 25.0
        sd = math.hypot(max(dx, 0), max(dz, 0)) + min(max(dx, dz), 0.0)
        section = (False, 0.015, 0.025)
    else:
        sd = math.hypot(x, z - z_obj) - 40.0
        section = (True, 0.040, 0.040)
    got = g.fab_outline.depths(discs, layout, (0.0, 0.0, 0.0), section, z_obj)["palm"]
    assert math.isclose(got, r - sd, rel_tol=1e-9, abs_tol=1e-9), (got, r - sd)


@SLOW
@given(st.binary(max_size=200) | st.text(max_size=200).map(str.encode))
def test_any_design_file_is_one_line_and_exit_2_on_the_command_line(tmp_path_factory, blob):
    p = tmp_path_factory.mktemp("d") / "design.json"
    p.write_bytes(blob)
    r = subprocess.run(
        [sys.executable, "-m", "gripperopt", "evaluate", str(p)], capture_output=True, text=True, timeout=120
    )
    if r.returncode == 0:  # valid JSON of a valid design: nothing to check here
        json.loads(blob)
        return
    assert r.returncode == 2, (blob, r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr


class _Toy(Problem):
    """Two objectives and one constraint on n variables in [0, 1], no simulation: the checkpoint's
    state is the same kind of data whatever the problem."""

    def __init__(self, n_var: int):
        super().__init__(n_var=n_var, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X.sum(axis=1), ((1 - X) ** 2).sum(axis=1)])
        out["G"] = (0.99 - X[:, 0])[:, None]  # most of the first members infeasible: the epsilon level matters


def _toy_algorithm(settings_, n_var: int, seed: int, generations: int):
    alg = g.algorithm.make_algorithm(settings_)
    alg.setup(_Toy(n_var), termination=("n_gen", settings_.n_gen), seed=seed)
    for _ in range(generations):
        alg.next()
    return alg


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(1, 2**31 - 1),
    st.integers(4, 12),
    st.integers(1, 5),
    st.integers(0, 3),
    st.sampled_from(g.algorithm.CONSTRAINT_HANDLINGS),
)
def test_a_checkpoint_through_its_file_continues_as_the_run_it_was_taken_from(
    tmp_path_factory, seed, pop_size, n_var, generations, handling
):
    """capture -> store.write_checkpoint -> read_checkpoint -> restore into an algorithm made fresh with
    another seed: its next generation is the uninterrupted run's, member for member, bit for bit."""
    s = g.algorithm.AlgorithmSettings(pop_size=pop_size, n_gen=generations + 10, constraint_handling=handling)
    run = _toy_algorithm(s, n_var, seed, generations + 1)
    folder = tmp_path_factory.mktemp("ckpt")
    store.write_checkpoint(folder, checkpoint.capture(run, generation=generations, elapsed_s=1.0, evaluations=0))
    back = store.read_checkpoint(folder)
    assert back is not None
    resumed = _toy_algorithm(s, n_var, seed + 1, 0)
    checkpoint.restore(resumed, back, [{"i": i} for i in range(len(run.pop))])
    run.next()
    resumed.next()
    for k in ("X", "F", "G", "CV"):
        a, b = run.pop.get(k), resumed.pop.get(k)
        assert a.shape == b.shape and np.array_equal(a, b), f"{k} after the resumed generation: got {b}, expected {a}"
