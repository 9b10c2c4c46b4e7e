"""Why the paper's best-design rule selects nothing in this model (docs/model.md, "Why the
paper's rule selects nothing"): the box's vertical balance F0 = FL3 + FR3 on feasible box grasps,
the σ floor it implies, and the report's one-sentence reason derived from a population."""

import math

import numpy as np

from report_fixtures import population_columns

# The identity is the box's force balance along z, exact in the model up to the constraint
# solver's precision (residuals ~1e-8 N·m, static_tol 1e-8): 1e-6 N is 1000x that and 2e-6 of F_C.
BALANCE_TOL_N = 1e-6
FLOOR = math.sqrt(3.0 / 28.0)  # N, at F_C = 2 N


def _sigma(F):
    return float(np.std(np.asarray(F, dtype=float)))


def test_the_box_pinch_floor_is_sqrt_3_over_28_at_6_0_5_3_sevenths():
    """With FL1 = 0, F0 = 2 FL3 and F0 + FL2 + FL3 = 2 N, σ (population std of the four) is least
    at (6/7, 0, 5/7, 3/7) N, σ = √(3/28) = 0.3273 N; minimised numerically over the one free
    force, also inside the contact constraints FL2, FL3 >= 0.4 N (which do not bind)."""
    from scipy.optimize import minimize_scalar

    def sigma(t):  # t = FL3
        return _sigma((2 * t, 0.0, 2.0 - 3 * t, t))

    for lo, hi in ((0.0, 2.0 / 3.0), (0.4, (2.0 - 0.4) / 3.0)):
        r = minimize_scalar(sigma, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        assert abs(r.fun - FLOOR) < 1e-9, f"expected σ_min = {FLOOR:.6f} N, got {r.fun:.6f} N on [{lo}, {hi:.4f}]"
        assert abs(r.x - 3 / 7) < 1e-6, f"expected FL3 = 3/7 = {3 / 7:.6f} N at the minimum, got {r.x:.6f} N"
    assert abs(sigma(3 / 7) - FLOOR) < 1e-12 and abs(FLOOR - 0.32733) < 1e-5, sigma(3 / 7)
    # σ scales with |F|: at the search's tolerance |F| = 2 - 0.002 N the floor is 0.3270 N
    assert abs(_sigma(np.array([6, 0, 5, 3]) / 7 * 0.999) - 0.999 * FLOOR) < 1e-12
    from gripperopt import summary

    assert abs(summary.PINCH_FLOOR_PER_N * 2.0 - FLOOR) < 1e-15


def test_feasible_box_grasps_rest_on_the_palm_with_F0_equal_to_what_the_fingertips_press():
    """On real feasible box grasps (shipped designs of a converged population): phalanx 1 free,
    F0 = FL3 + FR3 to 1e-6 N, so F0 / FL3 = 2 and σ >= √(3/28) · |F| / 2."""
    from gripperopt import evaluate, feasible_designs

    checked = 0
    for d in feasible_designs()[:12]:
        g = evaluate(d).grasps["box"]
        if not g.feasible or g.forces["FL2"] < 0.4 or g.forces["FL3"] < 0.4:
            continue
        f = g.forces
        got = f["F0"] - (f["FL3"] + f["FR3"])
        assert abs(got) < BALANCE_TOL_N, (
            f"expected F0 = FL3 + FR3 within {BALANCE_TOL_N:g} N, got F0 = {f['F0']:.6f}, "
            f"FL3 + FR3 = {f['FL3'] + f['FR3']:.6f} N"
        )
        assert f["FL1"] == 0.0, f"expected phalanx 1 free, got FL1 = {f['FL1']:.4g} N"
        assert g.std >= FLOOR * g.norm / 2 - 1e-9, f"expected σ >= {FLOOR * g.norm / 2:.5f} N, got {g.std:.5f} N"
        checked += 1
        if checked == 3:
            break
    assert checked == 3, f"expected 3 feasible box grasps among the first 12 shipped designs, got {checked}"


def _pinch_population(n=4, rng=None):
    cols = population_columns("fixed", n, 0, rng or np.random.default_rng(2))
    t = np.linspace(0.43, 0.5, n)
    cols.update({"box_F0": 2 * t, "box_FL1": np.zeros(n), "box_FL2": 2 - 3 * t, "box_FL3": t, "box_FR3": t})
    cols["f3"] = np.array([_sigma((2 * a, 0, 2 - 3 * a, a)) for a in t])
    cols["f4"] = np.full(n, 0.2)
    cols["f1"], cols["f2"] = np.full(n, 10.0), np.full(n, 8.0)
    cols["feasible"] = np.ones(n, dtype=bool)
    return cols


def test_the_report_says_why_the_rule_selects_nothing():
    from gripperopt import summary

    pop = _pinch_population()
    b = summary.best_member(pop, "fixed")
    assert not b.by_rule
    assert "F0 = FL3 + FR3" in b.why_not and "0.3273 N" in b.why_not and "4 feasible box grasps" in b.why_not, b.why_not
    # a box grasp with another balance (phalanx 1 touching): the generic sentence with the lowest σ
    pop["box_FL1"][0] = 0.3
    why = summary.rule_empty_reason(pop)
    assert why.startswith("no feasible member has f3 = σ(F, box) < 0.3 N (lowest 0.3273 N"), why
    # each limit met by someone, never both
    pop["f3"][0], pop["f4"][:] = 0.25, [0.5, 0.2, 0.2, 0.2]
    why = summary.rule_empty_reason(pop)
    assert "f3 < 0.3 N: 1, f4 < 0.3 N: 3" in why and "none meets all" in why, why
    assert summary.best_member(_pinch_population() | {"feasible": np.zeros(4, bool)}, "fixed") is None
    assert summary.rule_empty_reason(_pinch_population() | {"feasible": np.zeros(4, bool)}) == "no member is feasible"


def test_the_report_table_carries_the_reason(tmp_path):
    from report_fixtures import make_run, write_gen

    from gripperopt import build_report

    run = make_run(tmp_path, "fixed", n_gen=1, pop=4)
    write_gen(run, "population", 0, _pinch_population())
    md = build_report([run], tmp_path / "r", render=False, robustness_samples=0).md_path.read_text()
    row = next(line for line in md.splitlines() if line.startswith("| fixed") and "F0 = FL3 + FR3" in line)
    assert "no: every one of the 4 feasible box grasps rests on the palm" in row and "least f1 + f2" in row, row
