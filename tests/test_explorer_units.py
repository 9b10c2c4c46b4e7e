"""The explorer's Python without a browser (report/explorer.py): the pool, the rule's settings, pick
and its text, the bound flags, the Pareto rows, the designs that get renderings and what the page's
data holds, against answers worked out here by hand on small populations (issue 34: the mutation
score's survivors; tests/test_explorer.py holds the page in Chromium)."""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pyarrow.parquet as pq
import pytest

from report_fixtures import make_run

import gripperopt as g

ex = g.explorer


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    return [make_run(root, "fixed", pop=6, seed=1), make_run(root, "variable", pop=5, seed=2)]


def last_population(run) -> dict:
    files = sorted((run / "population").glob("gen_*.parquet"))
    return pq.read_table(files[-1]).to_pydict()


def with_rows(run, **columns):
    """``run`` (a read Run) with its last population's columns replaced (name -> values)."""
    last = run.last_generation
    pop = {k: np.array(v, copy=True) for k, v in run.population[last].items()}
    for k, v in columns.items():
        pop[k] = np.asarray(v, dtype=pop[k].dtype if k in pop else None)
    return dataclasses.replace(run, population={**run.population, last: pop})


def hand_pool(F, feasible, base):
    """A one-run pool whose last population has the objectives ``F`` (rows f1..f4) and ``feasible``."""
    F = np.asarray(F, dtype=float)
    n = len(F)
    pop = base.final_population()
    cols = {k: np.resize(np.asarray(v), n) for k, v in pop.items()}
    cols.update({f"f{k + 1}": F[:, k] for k in range(4)}, feasible=np.asarray(feasible, dtype=bool))
    run = dataclasses.replace(base, population={base.last_generation: cols})
    return ex.make_pool([run])


def test_the_pool_is_each_runs_last_population_in_run_order(runs):
    """Rows of the first run, then the second's, each as its Parquet file has them; a one-run pool
    is that run's rows alone."""
    read = ex.read_runs(runs)
    pool = ex.make_pool(read)
    pops = [last_population(r) for r in runs]
    want_F = [[p[f][i] for f in g.OBJECTIVES] for p in pops for i in range(len(p["f1"]))]
    assert pool.F.tolist() == want_F and pool.F.shape == (11, 4)
    assert pool.feasible.tolist() == [bool(v) for p in pops for v in p["feasible"]]
    assert pool.run_of.tolist() == [0] * 6 + [1] * 5 and pool.row_of.tolist() == [*range(6), *range(5)]
    for i in (0, 5, 6, 10):
        p, row = pops[pool.run_of[i]], pool.row_of[i]
        d = pool.design(i)
        assert d.mode == p["mode"][row] and all(d[q.name] == p[q.name][row] for q in d.space), (i, d)
    one = ex.make_pool(read[1:])
    assert one.task == read[1].task and one.F.tolist() == want_F[6:] and one.run_of.tolist() == [0] * 5


def test_a_stored_row_past_todays_bounds_is_still_a_design_of_the_pool(runs):
    """A run written before a bound moved keeps rows outside it: the pool shows them as stored."""
    run = ex.read_runs(runs[:1])[0]
    pool = ex.make_pool([with_rows(run, L1=[12.5, 4.0, 7.0, 7.0, 7.0, 7.0])])  # L1 is 5..10 mm today
    assert pool.design(0)["L1"] == 12.5 and pool.design(1)["L1"] == 4.0


def test_read_runs_wants_one_or_more_runs_of_one_task_each_with_a_generation(runs, tmp_path):
    with pytest.raises(g.RunError, match="^give at least one run folder$"):
        ex.read_runs([])
    other = make_run(tmp_path, "fixed", pop=4, seed=3)
    (other / "task.toml").write_text(dataclasses.replace(g.paper_task(), name="paper2").to_toml())
    for order in ([runs[0], other], [other, runs[1]], [runs[0], runs[1], other]):
        with pytest.raises(
            g.RunError, match="have different tasks \\('paper' and 'paper2'\\)|\\('paper2' and 'paper'\\)"
        ):
            ex.read_runs(order)
    empty = make_run(tmp_path / "e", "fixed", pop=4, done=0)
    with pytest.raises(g.RunError, match="has no complete generation yet"):
        ex.read_runs([runs[0], empty])


def test_the_rules_settings_default_to_one_weight_each_and_refuse_a_zero_limit():
    task = g.paper_task()
    assert ex.check_rule(task, 0.3, None) == (0.3, (1.0, 1.0))
    assert ex.check_rule(task, 1, [2, 0]) == (1.0, (2.0, 0.0))
    for sigma in (0.0, -1.0, math.inf, math.nan, "0.3", None):
        with pytest.raises(g.PickError, match="--max-sigma = .* is not allowed; it must be a number > 0"):
            ex.check_rule(task, sigma, None)
    for w in ((1.0, math.inf), (math.nan, 1.0), (0.0, 0.0), (-0.5, 1.0)):
        with pytest.raises(g.PickError, match="--weights = .* is not allowed; each must be a number >= 0"):
            ex.check_rule(task, 0.3, w)
    with pytest.raises(g.PickError, match="it must be 2 numbers >= 0, one per F_A objective \\(f1, f2\\), e.g. 1,1$"):
        ex.check_rule(task, 0.3, (1.0, 1.0, 1.0))
    assert ex.parse_weights("1, 0.5") == (1.0, 0.5) and ex.parse_weights("3") == (3.0,)


# F rows (f1, f2, f3 = σ box, f4 = σ cylinder) worked by hand; row 0 (the least of all) is
# infeasible. Rows meeting a σ limit (both σ below it): 0.1 N: 1; 0.2 N: 1, 9; 0.3 to 0.5 N: 1, 2,
# 3, 4, 7, 9; 0.6 to 0.9 N: and 6; 1.0 N: and 5; row 8 (σ 1.05 N) none of them.
# f1 + f2: 1: 40, 2: 20, 3: 22, 4: 15, 5: 6, 6: 60, 7: 26, 8: 4, 9: 30.
HAND_F = [
    [1.0, 1.0, 0.05, 0.05],
    [20.0, 20.0, 0.05, 0.05],
    [10.0, 10.0, 0.25, 0.1],
    [4.0, 18.0, 0.2, 0.2],
    [13.0, 2.0, 0.28, 0.1],
    [3.0, 3.0, 0.95, 0.1],
    [30.0, 30.0, 0.5, 0.5],
    [25.0, 1.0, 0.25, 0.25],
    [2.0, 2.0, 1.05, 1.05],
    [15.0, 15.0, 0.15, 0.15],
]
HAND_FEASIBLE = [False] + [True] * 9


def test_pick_takes_the_rules_design_with_its_weighted_sum_and_falls_back_as_the_paper_does(runs):
    pool = hand_pool(HAND_F, HAND_FEASIBLE, ex.read_runs(runs[:1])[0])
    for sigma, w, row, by_rule, total in (
        (0.3, None, 4, True, 15.0),  # the least f1 + f2 with both σ < 0.3 N
        (0.3, (1, 0), 3, True, 4.0),  # the least f1
        (0.3, (1, 20), 7, True, 45.0),  # row 4: 53
        (0.2, None, 9, True, 30.0),
        (0.05, None, 8, False, 4.0),  # none meets 0.05 N: the least f1 + f2 of the feasible rows
    ):
        p = ex.pick(pool, sigma, w)
        assert (p.row, p.index, p.by_rule) == (row, row, by_rule), (sigma, w, p.row, p.by_rule)
        assert p.total == total, f"σ < {sigma} N, weights {w}: expected the weighted sum {total} N, got {p.total}"
        assert p.objectives == dict(zip(g.OBJECTIVES, HAND_F[row])) and p.run is pool.runs[0]
    assert ex.pick(pool).row == 4  # the default: σ < 0.3 N, f1 + f2
    assert ex.pick(hand_pool(HAND_F, [False] * 10, pool.runs[0])) is None


def test_pick_text_says_the_fallback_and_the_bounds_a_design_is_at(runs):
    base = ex.read_runs(runs[:1])[0]
    pool = hand_pool(HAND_F, HAND_FEASIBLE, base)
    lo, hi = g.bounds("fixed")
    names = [p.name for p in g.parameters("fixed")]
    row = {n: (lo[k] + hi[k]) / 2 for k, n in enumerate(names)}
    row.update(L0=lo[names.index("L0")], L2=hi[names.index("L2")])
    run = with_rows(pool.runs[0], **{n: [v] * 10 for n, v in row.items()})
    pool = ex.make_pool([run])
    text = ex.pick_text(pool, ex.pick(pool, 0.05, None), 0.05, (1.0, 1.0))
    first = text.splitlines()[0]
    assert first.startswith(f"picked: fixed, seed 1 row 8 ({run.path}), fallback: no feasible design meets "), first
    assert first.endswith("f3 < 0.05 N and f4 < 0.05 N; the feasible one with the least 1 f1 + 1 f2"), first
    assert "weighted sum 4.0000 N" in text, text
    lines, pop = text.splitlines(), run.final_population()
    assert lines[2] == "parameters:" and len(lines) == 3 + 21 + 2, text  # 21 parameters, 2 grasps
    assert lines[-2].startswith("box: F_A = ") and f"FL2 = {pop['box_FL2'][8]:.3f}" in lines[-2], lines[-2]
    assert lines[-1].startswith("cylinder: F_A = ") and f"σ = {pop['cylinder_std'][8]:.4f} N" in lines[-1], lines[-1]
    flagged = [ln.split()[0] for ln in text.splitlines() if "bound" in ln]
    assert flagged == ["L0", "L2"], text
    assert "  L0 =    10.0000 mm       [10, 40]  at the lower bound" in text and "at the upper bound" in text
    by_rule = ex.pick_text(pool, ex.pick(pool, 0.3, (1, 0)), 0.3, (1.0, 0.0))
    assert "by the rule (f3 < 0.3 N and f4 < 0.3 N; least 1 f1 + 0 f2)" in by_rule.splitlines()[0], by_rule


def test_a_parameter_within_half_a_percent_of_its_range_from_a_bound_is_flagged():
    """L0 is 10..40 mm: within 0.5 % of 30 mm = 0.15 mm of a bound is at it; W (15..15 mm, fixed)
    never is."""
    base = g.preset("paper-fixed-best")
    for L0, want in ((10.0, "lower"), (10.14, "lower"), (10.16, None), (25.0, None), (39.86, "upper"), (40.0, "upper")):
        got = ex.bound_flags(base.with_values(L0=L0))
        assert got.get("L0") == want, f"L0 = {L0} mm: expected {want}, got {got.get('L0')}"
        assert "W" not in got, got
    # a range under one unit: 0.5 % of 0.4 is 0.002
    p = g.Parameter("x", "mm", 0.1, 0.5, "a short range")
    for x, want in ((0.1015, "lower"), (0.104, None), (0.4985, "upper")):
        got = ex.bound_flags(SimpleNamespace(space=(p,), values={"x": x}))
        assert got.get("x") == want, f"x = {x} mm of [0.1, 0.5]: expected {want}, got {got}"


def test_the_pareto_rows_are_the_feasible_finite_non_dominated_ones_duplicates_kept(runs):
    """Row 0 dominates row 1; row 2 is better in f1 only; row 3 is row 0 again; row 4 dominates all
    but is infeasible; row 5 is not finite."""
    F = [[1, 1, 1, 1], [2, 2, 2, 2], [0.5, 3, 1, 1], [1, 1, 1, 1], [0.1, 0.1, 0.1, 0.1], [math.nan, 0, 0, 0]]
    pop = {f"f{k + 1}": np.array([r[k] for r in F], dtype=float) for k in range(4)}
    pop["feasible"] = np.array([True, True, True, True, False, True])
    task = g.paper_task()
    assert ex.pareto_rows(pop, task) == [0, 2, 3]
    assert ex.pareto_rows({**pop, "feasible": np.zeros(6, dtype=bool)}, task) == []


def test_the_designs_with_renderings_are_the_rules_picks_then_the_pareto_sets_by_f1_plus_f2(runs):
    """HAND_F, by hand, σ limits 0.3 (the default), 0.1, 0.2, ..., 1.0 N: weights (1, 1) pick rows 4,
    1 (0.1 N), 9 (0.2 N), 4 (0.3 to 0.9 N), 5 (1.0 N); then (1, 0), the least f1: row 3 (0.3 to 0.9
    N; 1, 9, 5 again); then (0, 1), the least f2: row 7. The feasible Pareto set is every feasible
    row but 6 (row 1 dominates it), by f1 + f2: 8, 5, 4, 2, 3, 7, 9, 1; so 8 and 2 follow the
    picks. With the run twice, its second copy's rows are 10 on, each after the first's equal."""
    base = ex.read_runs(runs[:1])[0]
    pool = hand_pool(HAND_F, HAND_FEASIBLE, base)
    assert ex.precomputed_set(pool, 24) == [4, 1, 9, 5, 3, 7, 8, 2]
    assert ex.precomputed_set(pool, 2) == [4, 1] and ex.precomputed_set(pool, 0) == []
    twice = ex.make_pool(pool.runs * 2)
    assert ex.precomputed_set(twice, 24) == [4, 1, 9, 5, 3, 7, 8, 18, 15, 14, 2, 12, 13, 17, 19, 11]


ROUND_MM = 0.005 * math.sqrt(2) + 1e-9  # the schematic is rounded to 0.01 mm: a point is within this of its x, z


def test_the_schematic_is_the_simulation_models_rest_pose_in_mm():
    """paper-fixed-best's schematic against its compiled MuJoCo model at rest (qpos 0): the palm's
    half width and thickness (its box geom), each joint's centre (xanchor) and radius R_i, each
    phalanx's four corners (its box geom in the x-z plane), and every point of each tendon's path
    (MuJoCo's wrap points) among the polyline's vertices; left finger first."""
    import mujoco

    design = g.preset("paper-fixed-best")
    s = ex.schematic_geometry(design)
    gm = g.compile_grasp_model(design, "box")
    m, d = gm.model, mujoco.MjData(gm.model)
    mujoco.mj_forward(m, d)
    mm = lambda a: np.asarray(a, dtype=float) * 1e3  # noqa: E731
    assert s["palm"] == pytest.approx(
        [mm(m.geom_size[gm.palm_geom][0]), 2 * mm(m.geom_size[gm.palm_geom][2])], abs=ROUND_MM
    )
    assert s["palm"][0] == pytest.approx(design["L0"], abs=ROUND_MM), s["palm"]
    fingers = gm.finger_qadr  # rows: left, right
    names = {int(m.jnt_qposadr[j]): j for j in range(m.njnt)}
    want_joints = [
        [*mm(d.xanchor[names[int(q)]][[0, 2]]), design[f"R{k + 1}"]] for row in fingers for k, q in enumerate(row)
    ]
    assert np.allclose(s["joints"], want_joints, atol=ROUND_MM), f"expected joints {want_joints}, got {s['joints']}"

    def apart(a, b) -> float:  # the farthest point of a from its nearest in b, and of b from a (mm)
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        dist = np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1))
        return float(max(dist.min(axis=1).max(), dist.min(axis=0).max()))

    for got, gid in zip(s["phalanges"], np.ravel(gm.phalanx_geoms)):
        c, R, (hx, _, hz) = mm(d.geom_xpos[gid]), d.geom_xmat[gid].reshape(3, 3), mm(m.geom_size[gid])
        corners = [(c + sx * hx * R[:, 0] + sz * hz * R[:, 2])[[0, 2]] for sx in (-1, 1) for sz in (-1, 1)]
        assert len(got) == 4 and apart(got, corners) <= ROUND_MM, f"geom {gid}: expected corners {corners}, got {got}"
    assert len(s["tendons"]) == len(gm.tendons) == 2, s["tendons"]
    for path, t in zip(s["tendons"], gm.tendons):
        adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
        pts = mm(d.wrap_xpos.reshape(-1, 3)[adr : adr + num][:, [0, 2]])
        far = max(float(np.min(np.hypot(*(np.asarray(path) - p).T))) for p in pts)
        assert far <= ROUND_MM, f"tendon {t}: a wrap point is {far:.4f} mm from the schematic's polyline vertices"
        assert apart(pts[[0, -1]], np.asarray(path)[[0, -1]]) <= ROUND_MM, "the polyline ends where the tendon does"
    flat = [v for ph in s["phalanges"] for c in ph for v in c] + [v for j in s["joints"] for v in j]
    assert all(round(v, 2) == v for v in flat), "the schematic is not rounded to 0.01 mm"


def page_data(path) -> dict:
    text = path.read_text()
    start = text.index('<script id="explorer-data" type="application/json">') + len(
        '<script id="explorer-data" type="application/json">'
    )
    return json.loads(text[start : text.index("</script>", start)].replace("<\\/", "</"))


def test_the_page_holds_each_runs_population_evaluations_scenes_and_build_marks(runs, tmp_path):
    """One page, built here (a shared fixture would tie a mutant of the page's building to the first
    test that used it only): every column of every run's last population (non-finite numbers as
    null), the run's label, generation and parameters with their bounds; the rule's settings; the cap
    (README: 24 by default) and no progress lines without renderings; every feasible evaluation
    rounded to 0.1 mN; the precomputed designs' scenes; each feasible design's build mark."""
    lines: list[str] = []
    res = g.build_explorer(runs, tmp_path / "e.html", render=False, evaluations=True, progress=lines.append)
    data = page_data(tmp_path / "e.html")
    assert data["cap"] == 24 and data["rendered"] is False and lines == []
    assert (res.designs, res.precomputed) == (11, len(data["precomputed"]))
    assert data["rule"] == {
        "objectives": ["f1", "f2", "f3", "f4"],
        "sigma": ["f3", "f4"],
        "force": ["f1", "f2"],
        "std_limit": 0.3,
        "fallback": True,
    }
    assert data["forces"] == ["F0", "FL1", "FL2", "FL3"] and set(data["schematics"]) == {str(i) for i in range(11)}
    for k, (run, seed, mode) in enumerate(zip(runs, (1, 2), ("fixed", "variable"))):
        r, pop = data["runs"][k], last_population(run)
        assert (r["label"], r["mode"], r["seed"], r["path"]) == (f"{mode}, seed {seed}", mode, seed, str(run))
        assert (r["generation"], r["n_gen"], r["finished"], r["n"]) == (2, 3, True, len(pop["f1"])), r
        assert r["params"] == [
            {"name": p.name, "unit": p.unit, "lo": p.lower, "hi": p.upper, "doc": p.doc} for p in g.parameters(mode)
        ]
        for c in ("L1", "f1", "f4", "cv", "box_F_A", "cylinder_std", "box_FL2", "cylinder_F0", "box_norm"):
            assert r["cols"][c] == [v if math.isfinite(v) else None for v in pop[c]], (mode, c)
        assert r["cols"]["feasible"] == pop["feasible"] and r["cols"]["reason"] == pop["reason"]
        assert r["cols"]["box_feasible"] == pop["box_feasible"]
        assert r["cols"]["cylinder_reason"] == pop["cylinder_reason"]

    # the plots' background: every feasible evaluation of every generation, rounded to 0.1 mN
    for run, got in zip(runs, data["evaluations"]):
        want = []
        for f in sorted((run / "evaluations").glob("gen_*.parquet")):
            c = pq.read_table(f).to_pydict()
            want += [
                [round(c[o][i], 4) for o in g.OBJECTIVES]
                for i in range(len(c["f1"]))
                if c["feasible"][i] and all(math.isfinite(c[o][i]) for o in g.OBJECTIVES)
            ]
        assert got == want, f"{run}: {len(got)} evaluations on the page, {len(want)} feasible in its files"

    # the precomputed designs (precomputed_set, tested above): both grasps' MJCF scenes each
    pool = ex.make_pool(ex.read_runs(runs))
    want_pre = ex.precomputed_set(pool, 24)
    assert list(data["precomputed"]) == [str(i) for i in want_pre] and want_pre
    for i in want_pre:
        item = data["precomputed"][str(i)]
        assert item["render"] == {} and sorted(item["mjcf"]) == ["box", "cylinder"], item
        assert all(isinstance(x, str) and x.lstrip().startswith("<mujoco") for x in item["mjcf"].values()), i

    # each feasible precomputed design at the other closing speed: the run's stored F_A (a fast run's)
    # against the F_A of a slow evaluate here, the same where both hold within 2 %; none for the others
    slow_num = g.default_config(closing="slow")
    for i in want_pre:
        item = data["precomputed"][str(i)]
        if not pool.feasible[i]:
            assert "closing" not in item, i
            continue
        pop, row = pool.runs[int(pool.run_of[i])].final_population(), int(pool.row_of[i])
        slow = g.evaluate(pool.design(i), numerics=slow_num, task=pool.task).grasps
        for o in ("box", "cylinder"):
            a, stored = item["closing"][o], float(pop[f"{o}_F_A"][row])
            want_slow = slow[o].F_A if slow[o].feasible else None
            assert a["closing"] == "fast" and a["fast_F_A"] == stored and a["slow_F_A"] == want_slow, (i, o, a)
            same = want_slow is not None and abs(want_slow - stored) <= 0.02 * stored
            assert a["agree"] is same and (a["why"] == "") is same, (i, o, a)

    # a feasible design's mark is what fabricate's check finds at its simulated grasps; infeasible
    # designs (the pool has some before feasible ones) get none
    feasible = [i for i in range(len(pool.F)) if pool.feasible[i]]
    assert sorted(data["buildable"], key=int) == feasible_keys(pool) and not pool.feasible.all()
    for i in feasible:
        design = pool.design(i)
        found = g.buildable_problems(design, pool.task, g.evaluate(design, task=pool.task).grasps)
        want = [not found, found[0].text if found else "", len(found)]
        assert data["buildable"][str(i)] == want, (
            f"design {i}: the page says {data['buildable'][str(i)]}, the check {want}"
        )
    cannot = sum(not v[0] for v in data["buildable"].values())
    note = f"{cannot} of {len(feasible)} feasible designs cannot be built as simulated"
    assert cannot and any(n.startswith(note) for n in data["notes"]), (note, data["notes"])


def feasible_keys(pool) -> list[str]:
    return [str(i) for i in range(len(pool.F)) if pool.feasible[i]]


def test_a_run_made_buildable_has_its_feasible_designs_marked_without_a_simulation(runs, tmp_path):
    """A run made with --buildable had the build check as constraints: its feasible designs are
    marked buildable as they are; and a run's label is its mode, and its seed when it has one."""
    built = make_run(tmp_path, "fixed", pop=5, seed=4)
    with (built / "config.toml").open("a") as f:
        f.write("\n[fabrication]\nbuildable = true\n")
    pool = ex.make_pool(ex.read_runs([built]))
    marks = ex.buildability(pool, {i: pool.design(i) for i in range(5)})
    assert marks == {k: [True, "", 0] for k in feasible_keys(pool)} and len(marks) >= 2, marks
    run = ex.read_runs(runs[:1])[0]
    unseeded = dataclasses.replace(run, info=dataclasses.replace(run.info, config={"mode": "fixed"}))
    assert ex.design_label(unseeded) == "fixed" and ex.design_label(run) == "fixed, seed 1"


def test_a_robust_runs_share_and_the_configs_generations_reach_the_page(tmp_path):
    """A run of the robust option has robust_share (NaN: not perturbed, null on the page); a run
    whose status.json does not say its target (written before it did) gets config.toml's n_gen."""
    import pyarrow as pa

    run = make_run(tmp_path, "fixed", pop=4, seed=1)
    f = sorted((run / "population").glob("gen_*.parquet"))[-1]
    pq.write_table(pq.read_table(f).append_column("robust_share", pa.array([0.5, math.nan, 1.0, 0.25])), f)
    status = json.loads((run / "status.json").read_text())
    del status["n_gen"]
    (run / "status.json").write_text(json.dumps(status))
    g.build_explorer([run], tmp_path / "e.html", render=False, cap=0)
    r = page_data(tmp_path / "e.html")["runs"][0]
    assert r["cols"]["robust_share"] == [0.5, None, 1.0, 0.25] and r["n_gen"] == 3, (
        r["cols"].get("robust_share"),
        r["n_gen"],
    )


def test_without_opengl_the_page_is_written_with_one_note_and_a_line_per_design(runs, tmp_path, monkeypatch):
    """Each rendering that fails (here every one: no OpenGL) is left out; the page says why once,
    by the error's first line (its type when it has none), and ``progress`` still gets a line per
    precomputed design."""
    calls = []

    def no_gl(design, grasp, **kw):
        calls.append((grasp, kw["height"], kw["width"]))
        raise g.render.RenderError("no OpenGL context (MUJOCO_GL=egl)\nmore detail")

    monkeypatch.setattr(g.render, "render_grasp", no_gl)
    lines: list[str] = []
    res = g.build_explorer(runs, tmp_path / "e.html", cap=2, progress=lines.append)
    assert lines == ["explorer: rendered 1/2 designs", "explorer: rendered 2/2 designs"], lines
    assert [n for n in res.notes if n.startswith("rendering")] == [
        "rendering skipped: no OpenGL context (MUJOCO_GL=egl)"
    ]
    assert calls == [(grasp, 240, 320) for _ in range(2) for grasp in ("box", "cylinder")], calls  # 320 x 240 px
    data = page_data(tmp_path / "e.html")
    assert all(item["render"] == {} for item in data["precomputed"].values()) and len(data["precomputed"]) == 2

    monkeypatch.setattr(g.render, "render_grasp", lambda *a, **kw: (_ for _ in ()).throw(ValueError()))
    res = g.build_explorer(runs[:1], tmp_path / "f.html", cap=1)
    assert [n for n in res.notes if n.startswith("rendering")] == ["rendering skipped: ValueError"], res.notes
