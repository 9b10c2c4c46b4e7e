"""The closing speed (issue 33): ``closing = "slow"``, the quasi-static loading path, against a
staircase computed here apart from loading_path.py; ``closing = "fast"`` the default, unchanged."""

import dataclasses
import math

import pytest

import gripperopt
from gripperopt import ConfigError, make_config

FA_TOL = 5e-3  # relative: model-conventions.md's bound on the loading schedule (0.5 %)
STAIR_RATIO = 1.004  # x per level
STAIR_F0 = 0.05  # N


def staircase_F_A(design: gripperopt.Design, obj: str, *, weight: float = 0.0) -> float:
    """The first crossing of |F| = 2 N on a staircase of tensions x STAIR_RATIO from STAIR_F0 N,
    each level the dynamics from the last state until every velocity is below 1e-3 rad/s, then the
    static solve (the dynamic rest state kept where it does not converge); the crossing linearly
    interpolated between the last level below and the first above. Only the settle, the static
    solve and the contact sums are the simulator's; no step control, no search. ``weight``: the
    object's (N, object_weight)."""
    num = gripperopt.default_config(closing="slow", object_weight=weight)
    sim = gripperopt.GraspSimulator(gripperopt.compile_grasp_model(design, obj, numerics=num), numerics=num)
    sim.reset()
    F, prev = STAIR_F0, None
    while F < 300.0:
        for _ in range(32):
            if sim.settle(F, 1e-3):
                break
        q = sim.d.qpos.copy()
        if not sim.static_solve():
            sim.d.qpos[:] = q
        sim.d.qvel[:] = 0.0
        sim._forward()
        st = sim.measure(F)
        if st.norm >= num.force_target:
            assert prev is not None, f"|F| = {st.norm:.3g} N already at {F:.3g} N"
            return prev.F_A + (F - prev.F_A) * (num.force_target - prev.norm) / (st.norm - prev.norm)
        prev, F = st, F * STAIR_RATIO
    return math.nan


def test_fast_is_the_default_and_slow_is_named():
    assert gripperopt.default_config().closing == "fast"
    assert gripperopt.default_config(closing="slow").closing == "slow"
    with pytest.raises(ValueError, match=r"closing = 'slwo' is not known; allowed: fast, slow"):
        gripperopt.default_config(closing="slwo")


@pytest.mark.parametrize("name", ["paper-variable-average", "paper-fixed-best"])
def test_the_slow_close_of_a_box_is_the_staircase(name):
    """The box on the loading path. paper-variable-average: 22.31 N at e7d0a87 (issue 33), where
    today's fast search reports a snap-through; paper-fixed-best: the same on every path."""
    d = gripperopt.preset(name)
    want = staircase_F_A(d, "box")
    got = gripperopt.grasp(d, "box", numerics=gripperopt.default_config(closing="slow"))
    assert got.feasible, got.reason
    assert abs(got.F_A - want) <= FA_TOL * want, (
        f"{name} box: expected F_A = {want:.4f} N +- {100 * FA_TOL:g} % (staircase x{STAIR_RATIO}), "
        f"got {got.F_A:.4f} N from the slow close"
    )
    assert abs(got.norm - 2.0) < 2e-3, f"|F| = {got.norm:.5f} N at the answer"


def test_the_fast_close_of_paper_variable_average_box_is_the_old_snap_through():
    """The reviewer's case (issue 33): loaded at once from the open hand the fast search lands
    between two states that no slow close visits; the slow close finds 22.3 N."""
    d = gripperopt.preset("paper-variable-average")
    fast = gripperopt.grasp(d, "box", numerics=gripperopt.default_config(closing="fast"))
    assert not fast.feasible and "snap-through" in fast.reason, fast.reason
    slow = gripperopt.grasp(d, "box", numerics=gripperopt.default_config(closing="slow"))
    assert slow.feasible and abs(slow.F_A - 22.31) <= 0.05, f"expected F_A = 22.31 +- 0.05 N, got {slow.F_A:.4f} N"


def test_the_slow_close_is_checked_at_half_its_step_now_or_later():
    """check_unique for the slow close is the close again at half closing_dq (F_A within 0.5 %);
    deferred (the optimiser's way) and run later it gives what it gives at once, bit for bit."""
    d = gripperopt.preset("paper-fixed-best")
    num = gripperopt.default_config(closing="slow")
    now = gripperopt.grasp(d, "cylinder", numerics=num)
    assert now.feasible, now.reason
    half = gripperopt.grasp(
        d, "cylinder", numerics=dataclasses.replace(num, closing_dq=num.closing_dq / 2, check_unique=False)
    )
    assert abs(half.F_A - now.F_A) <= FA_TOL * now.F_A, (
        f"F_A {now.F_A:.4f} N at {num.closing_dq} rad, {half.F_A:.4f} N at half"
    )
    deferred = gripperopt.grasp(d, "cylinder", numerics=num, defer_unique=True)
    assert deferred.unchecked and deferred.F_A == now.F_A and deferred.steps < now.steps
    later = gripperopt.check_grasp(d, "cylinder", deferred, numerics=num)
    assert (later.feasible, later.reason, later.F_A, later.steps, later.forwards) == (
        now.feasible,
        now.reason,
        now.F_A,
        now.steps,
        now.forwards,
    )


def test_a_run_names_its_closing_and_a_wrong_one_is_one_line():
    cfg = make_config(mode="fixed", pop_size=8, n_gen=1, physics={"closing": "slow"})
    assert cfg.physics["closing"] == "slow" and cfg.numerics.closing == "slow"
    assert make_config(mode="fixed", pop_size=8, n_gen=1).physics["closing"] == "fast"
    with pytest.raises(ConfigError) as e:
        make_config(mode="fixed", pop_size=8, n_gen=1, physics={"closing": "quick"})
    assert str(e.value) == "closing = 'quick' is not known; allowed: fast, slow"


def test_evaluate_closing_both_says_where_the_closes_disagree():
    """`evaluate --closing both`: paper-variable-average's box is held only by the slow close
    (22.3 N; the fast close's snap-through), so it depends on the closing speed."""
    import json
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "gripperopt", "evaluate", "--design-name", "paper-variable-average", "--object", "box"]
        + ["--closing", "both", "--json"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    a = out["closing_agreement"]["box"]
    assert a["agree"] is False and a["why"] == "held by the slow close only", a
    assert a["fast_F_A"] is None and abs(a["slow_F_A"] - 22.31) <= 0.05, a
    assert out["slow"]["grasps"]["box"]["feasible"] and not out["fast"]["grasps"]["box"]["feasible"]


def test_the_half_step_check_refuses_what_it_says(monkeypatch):
    """grasp_checks.closing_converged against planted half-step answers (the close at half its
    step replaced): F_A 0.4 % apart and the same forces pass (''), F_A 0.6 % apart fails, forces
    0.03 N apart (more than 10 eps = 0.02 N) fail with F_A equal, exact ties (F_A 0.25 N apart
    at 50 N, forces exactly 10 eps apart) pass, a failing half-step close is named."""
    import numpy as np

    d = gripperopt.preset("paper-fixed-best")
    num = gripperopt.default_config(closing="slow", check_unique=False)
    sim = gripperopt.GraspSimulator(gripperopt.compile_grasp_model(d, "box", numerics=num), numerics=num)
    found = gripperopt.loading_path.slow_search(sim, dq_max=num.closing_dq)
    check = gripperopt.grasp_checks.closing_converged

    def planted(dF_rel: float = 0.0, dforce: float = 0.0, fail: str = "", F_A: float | None = None):
        def fake(sim_, *, dq_max, start=None):
            assert dq_max == num.closing_dq / 2, "the check runs the close at half its step"
            if fail:
                raise gripperopt.grasp_checks._g._Failure(fail)  # the simulator's failure
            forces = found.forces.copy()
            forces[2] += dforce
            F = found.F_A * (1 + dF_rel) if F_A is None else F_A
            return dataclasses.replace(found, F_A=F, forces=np.array(forces))

        monkeypatch.setattr(gripperopt.loading_path, "slow_search", fake)

    planted(0.004)
    assert check(sim, found) == ""
    planted(0.006)
    assert "not converged in its step" in check(sim, found)
    planted(0.0, 0.03)
    assert "not converged in its step" in check(sim, found) and "0.03 N apart" in check(sim, found)
    planted(0.0, 0.01)
    assert check(sim, found) == ""
    planted(0.0, 0.021)  # just over 10 eps
    assert "not converged in its step" in check(sim, found)
    # exact ties are within (docs/model.md: F_A "within 0.5 %", forces "within 10 eps"): at 50 N,
    # 0.5 % is 0.25 N to the last bit; with FL2 at 0 N a planted 10 eps is exactly 10 eps apart
    at_50 = dataclasses.replace(found, F_A=50.0)
    planted(F_A=50.25)
    assert check(sim, at_50) == "", "F_A exactly 0.5 % apart is within"
    planted(F_A=50.2501)
    assert "not converged in its step" in check(sim, at_50)
    found = dataclasses.replace(found, forces=np.where(np.arange(7) == 2, 0.0, found.forces))
    planted(0.0, 10 * num.force_tol)
    assert check(sim, found) == "", "forces exactly 10 eps apart are within"
    planted(fail="object ejected: the fingers push it out of the hand")
    got = check(sim, found)
    assert got.startswith("more than one outcome of the slow close") and got.endswith(
        "object ejected: the fingers push it out of the hand"
    ), got


def test_an_object_riding_on_the_fingertips_does_not_stall_the_close():
    """Random fixed design 54 (seed 3301): the fingertips carry the box up at |F| ~ 0.1 mN (the
    hold-down) all the way to the tension limit; the staircase of benchmarks/loading_path_reference.py
    says "|F| never reaches 2 N" (x1.004 and x1.002 alike). Before the light-object solve the slow close
    ran out of its 1,000 steps there (66,801 forwards); now it reaches the tension limit with that answer."""
    d = gripperopt.random_designs(100, "fixed", seed=3301)[54]
    g = gripperopt.grasp(d, "box", numerics=gripperopt.default_config(closing="slow"), defer_unique=True)
    assert g.reason.startswith("|F| never reaches 2 N"), g.reason
    assert g.forwards < 10_000, f"expected under 10,000 forwards (66,801 when it stalled), got {g.forwards}"


def test_a_close_that_its_first_half_step_disagrees_with_is_refined_to_the_staircase():
    """Shipped feasible design 33's cylinder: the slow close at closing_dq (0.02 rad) and at half
    of it disagree (15.99 N at 0.02 rad a step, 12.04 N at 0.01 rad), so the check used to refuse the
    grasp; the closes at 0.01 and 0.005 rad agree, and that pair's answer is the staircase's (12.04 N
    on benchmarks/loading_path_reference.py's x1.004 and x1.002 alike)."""
    d = gripperopt.feasible_designs()[33]
    num = gripperopt.default_config(closing="slow")
    got = gripperopt.grasp(d, "cylinder", numerics=num)
    assert got.feasible, got.reason
    want = staircase_F_A(d, "cylinder")
    assert abs(got.F_A - want) <= FA_TOL * want, (
        f"shipped 33 cylinder: expected F_A = {want:.4f} N +- {100 * FA_TOL:g} % (staircase x{STAIR_RATIO}), "
        f"got {got.F_A:.4f} N from the refined slow close"
    )
    sim = gripperopt.GraspSimulator(gripperopt.compile_grasp_model(d, "cylinder", numerics=num), numerics=num)
    first = gripperopt.loading_path.slow_search(sim, dq_max=num.closing_dq)
    assert gripperopt.grasp_checks.closing_converged(sim, first) != "", "the first half step agreed: nothing refined"


def test_a_close_refined_to_its_third_half_step_is_the_staircase():
    """Shipped feasible design 24's cylinder: 15.55 N at 0.01 rad a step, 10.69 N at 0.005 and 0.0025
    rad, so only the third halving (CLOSING_HALVINGS = 3, closing_dq / 8) finds two closes that
    agree; their answer is this file's staircase's (10.69 N; benchmarks/loading_path_reference.py's
    10.69 N at x1.004 down to x1.0005)."""
    d = gripperopt.feasible_designs()[24]
    got = gripperopt.grasp(d, "cylinder", numerics=gripperopt.default_config(closing="slow"))
    assert got.feasible, f"shipped 24 cylinder: expected a held grasp at the staircase's F_A, got {got.reason}"
    want = staircase_F_A(d, "cylinder")
    assert abs(got.F_A - want) <= FA_TOL * want, (
        f"shipped 24 cylinder: expected F_A = {want:.4f} N +- {100 * FA_TOL:g} % (staircase x{STAIR_RATIO}), "
        f"got {got.F_A:.4f} N from the refined slow close"
    )


def test_the_refinement_halves_while_two_closes_disagree(monkeypatch):
    """grasp_checks.closing_refined against planted closes (F_A by step): the first pair that
    agrees gives its coarser answer; a finer close that fails, or CLOSING_HALVINGS pairs that all
    disagree, leave the first answer refused with the last pair's reason."""
    import numpy as np

    d = gripperopt.preset("paper-fixed-best")
    num = gripperopt.default_config(closing="slow", check_unique=False)
    sim = gripperopt.GraspSimulator(gripperopt.compile_grasp_model(d, "box", numerics=num), numerics=num)
    found = gripperopt.loading_path.slow_search(sim, dq_max=num.closing_dq)
    dq = num.closing_dq
    asked: list[float] = []

    def planted(by_step: dict):
        def fake(sim_, *, dq_max, start=None):
            asked.append(dq_max)
            F = by_step[dq_max]
            if isinstance(F, str):
                raise gripperopt.grasp_checks._g._Failure(F)
            return dataclasses.replace(found, F_A=F, forces=np.array(found.forces))

        asked.clear()
        monkeypatch.setattr(gripperopt.loading_path, "slow_search", fake)

    refine = gripperopt.grasp_checks.closing_refined
    F0 = found.F_A
    planted({dq / 2: F0 * 1.001})
    answer, why = refine(sim, found)
    assert answer is found and why == "" and asked == [dq / 2]
    planted({dq / 2: F0 * 1.10, dq / 4: F0 * 1.102})
    answer, why = refine(sim, found)
    assert why == "" and answer.F_A == F0 * 1.10 and asked == [dq / 2, dq / 4], (answer.F_A, why, asked)
    planted({dq / 2: F0 * 1.10, dq / 4: F0 * 1.20, dq / 8: F0 * 1.201})
    answer, why = refine(sim, found)
    assert why == "" and answer.F_A == F0 * 1.20 and asked == [dq / 2, dq / 4, dq / 8], (answer.F_A, why, asked)
    planted({dq / 2: F0 * 1.10, dq / 4: F0 * 1.20, dq / 8: F0 * 1.10})
    answer, why = refine(sim, found)
    assert gripperopt.grasp_checks._g.CLOSING_HALVINGS == 3 and asked == [dq / 2, dq / 4, dq / 8]
    assert answer is found and "not converged in its step" in why and f"at {dq / 4:g} rad a step" in why, why
    planted({dq / 2: "object ejected: the fingers push it out of the hand"})
    answer, why = refine(sim, found)
    assert answer is found and why.startswith("more than one outcome of the slow close"), why
    assert asked == [dq / 2], f"a finer close that fails ends the refinement: asked {asked}"
    planted({dq / 2: F0 * 1.10, dq / 4: "object ejected: the fingers push it out of the hand"})
    answer, why = refine(sim, found)
    assert answer is found and why.startswith("more than one outcome of the slow close"), why
    assert why.endswith("object ejected: the fingers push it out of the hand"), why


def test_a_cylinder_the_fingertips_carry_up_is_the_staircase_in_longer_steps():
    """paper-fixed-average's cylinder with the paper's 20 g (0.196 N): the fingertips lift it off
    the palm and carry it up, where the object's height follows the branch's predictor as the
    fingers' angles do; the close takes the object more than 0.5 mm a step there (25 of its steps;
    before, 0.5 mm at most: 13,249 forwards for the close alone) and still lands on the staircase."""
    d = gripperopt.preset("paper-fixed-average")
    num = gripperopt.default_config(closing="slow", object_weight=0.196)
    want = staircase_F_A(d, "cylinder", weight=0.196)
    got = gripperopt.grasp(d, "cylinder", numerics=num)
    assert got.feasible, got.reason
    assert abs(got.F_A - want) <= FA_TOL * want, (
        f"paper-fixed-average cylinder at 0.196 N: expected F_A = {want:.4f} N +- {100 * FA_TOL:g} % "
        f"(staircase x{STAIR_RATIO}), got {got.F_A:.4f} N from the slow close"
    )
    alone = gripperopt.grasp(d, "cylinder", numerics=num, defer_unique=True)
    assert alone.forwards < 12_000, f"expected under 12,000 forwards (13,249 a step of 0.5 mm), got {alone.forwards}"


def test_the_checks_closes_start_from_the_closes_own_first_state_bit_for_bit():
    """The path's first state does not depend on the step control: the convergence check's closes
    start from the close's own (its integration state restored), and give the same answer, bit for
    bit, as closes that make it again from the open hand, in fewer steps."""
    import numpy as np

    d = gripperopt.preset("paper-variable-average")
    num = gripperopt.default_config(closing="slow", check_unique=False)
    sim = gripperopt.GraspSimulator(gripperopt.compile_grasp_model(d, "box", numerics=num), numerics=num)
    start = gripperopt.loading_path.first_state(sim)
    found = gripperopt.loading_path.slow_search(sim, dq_max=num.closing_dq, start=start)
    half = num.closing_dq / 2
    runs = {}
    for label, s in (("made again", None), ("the close's", start)):
        sim.steps = 0
        st = gripperopt.loading_path.slow_search(sim, dq_max=half, start=s)
        runs[label] = (st, sim.steps)
    (a, steps_a), (b, steps_b) = runs["made again"], runs["the close's"]
    assert a.F_A == b.F_A and np.array_equal(a.qpos, b.qpos) and np.array_equal(a.forces, b.forces), (
        f"F_A {a.F_A!r} made again, {b.F_A!r} from the close's first state"
    )
    assert steps_b < steps_a, f"the shared start saves the first snap's steps: {steps_b} against {steps_a}"
    assert abs(found.F_A - a.F_A) <= FA_TOL * found.F_A


def test_a_joint_that_moves_nothing_touching_is_held_by_conservative_advancement():
    """loading_path._swing_ratio on planted states (numbers worked by hand): phalanx 1 of each
    finger touches the object, joint 3 curls 0.3 rad and joint 1 (left) turns 0.01 rad. Joints 2
    and 3 move nothing that touches, so only their phalanges' sweep counts, against half their
    distance from the object: the left phalanx 3 sweeps 0.01 x 80 + 0.3 x 20 = 6.8 mm of 0.5 x 20 mm
    (0.68); joint 1 is held to closing_dq (0.01 of 0.02 rad: 0.5). The old rule refuses the step
    (0.3 rad, 15 x closing_dq); 5 mm from the object it is refused (2.72); a phalanx at the surface
    that carries nothing may not move (inf); with every joint behind a contact the rule does not apply."""
    import numpy as np

    lp = gripperopt.loading_path
    num = gripperopt.default_config(closing="slow")
    sim = gripperopt.GraspSimulator(
        gripperopt.compile_grasp_model(gripperopt.preset("paper-fixed-best"), "box", numerics=num), numerics=num
    )
    lo = lp.first_state(sim)[0]
    fq2, zq, dq = sim.gm.finger_qadr, int(sim.gm.object_qadr), num.closing_dq
    a = dataclasses.replace(lo, forces=np.array([0.1, 0.5, 0.0, 0.0, 0.5, 0.0, 0.0]))
    qb = a.qpos.copy()
    qb[fq2[:, 2]] += 0.3
    qb[fq2[0, 0]] += 0.01
    b = dataclasses.replace(a, qpos=qb)
    reach = np.array([0.08, 0.04, 0.02])
    gaps = np.array([[0.0, 0.02, 0.02], [0.0, 0.02, 0.02]])

    def swing(gaps_, a_=a, b_=b):
        return lp._swing_ratio(a_, b_, None, fq2, zq, dq, False, reach, gaps_)

    assert swing(gaps) == pytest.approx(0.68, rel=1e-9), swing(gaps)
    assert lp._branch_ratio(a, b, None, fq2.ravel(), zq, dq, False) == pytest.approx(15.0, rel=1e-9)
    assert swing(gaps / 4) == pytest.approx(2.72, rel=1e-9)
    assert swing(np.where(np.arange(3) == 2, 0.0, gaps)) == math.inf
    every = dataclasses.replace(a, forces=np.array([0.1, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]))
    assert swing(gaps, every, dataclasses.replace(every, qpos=qb)) == math.inf


def test_a_step_of_the_close_stays_on_the_staircases_branch():
    """Random variable design 56 of keep_answers' seeded set (seed 9102), box: between 7 and 14 N a
    step that doubled the tension (STEP_MAX = 1 before 2026-12-24) landed, within the joints' limits,
    on another branch (the box 0.3 mm lower, phalanx 2 bearing 0.27 N instead of 0.002 N) and the
    close alone gave 19.22 N; the staircase stays on its branch up to 24.05 N. The close without its
    convergence check must follow the staircase."""
    d = gripperopt.random_designs(100, "variable", seed=9102)[56]
    want = staircase_F_A(d, "box")
    got = gripperopt.grasp(d, "box", numerics=gripperopt.default_config(closing="slow", check_unique=False))
    assert got.feasible, got.reason
    assert abs(got.F_A - want) <= FA_TOL * want, (
        f"random variable 56 box: expected F_A = {want:.4f} N +- {100 * FA_TOL:g} % (staircase x{STAIR_RATIO}), "
        f"got {got.F_A:.4f} N from the slow close alone"
    )


def test_the_first_state_is_the_same_at_a_quarter_of_the_damping_in_under_a_third_of_the_steps():
    """The slow close's dynamics only finds the next state (closing_joint_damping, 1e-3 N·m·s/rad):
    shipped design 3's fingers fold onto the box at 0.05 N at the speed their damping allows, 5,220
    steps at joint_damping's 4e-3 and 1,480 at a quarter of it; the state they land in is the same
    (joint angles within Q_TOL, contact forces within F_TOL)."""
    import numpy as np

    Q_TOL = 1e-6  # rad (and m for the object)
    F_TOL = 1e-6  # N
    d = gripperopt.feasible_designs()[3]
    runs = {}
    for jd in (4e-3, 1e-3):
        num = gripperopt.default_config(closing="slow", closing_joint_damping=jd)
        sim = gripperopt.GraspSimulator(gripperopt.compile_grasp_model(d, "box", numerics=num), numerics=num)
        fd = sim.gm.finger_dofs.ravel()
        assert np.all(sim.m.dof_damping[fd] == jd), f"finger joints damped at {sim.m.dof_damping[fd]}, not {jd}"
        sim.steps = 0
        runs[jd] = (gripperopt.loading_path.first_state(sim)[0], sim.steps)
    (a, steps_a), (b, steps_b) = runs[4e-3], runs[1e-3]
    dq, df = float(np.abs(a.qpos - b.qpos).max()), float(np.abs(a.forces - b.forces).max())
    assert dq <= Q_TOL and df <= F_TOL, f"first states {dq:.3g} rad and {df:.3g} N apart (allowed {Q_TOL}, {F_TOL})"
    assert steps_b * 3 < steps_a, (
        f"expected under a third of {steps_a} steps at a quarter of the damping, got {steps_b}"
    )
    fast = gripperopt.GraspSimulator(gripperopt.compile_grasp_model(d, "box"))
    assert np.all(fast.m.dof_damping[fast.gm.finger_dofs.ravel()] == gripperopt.default_config().joint_damping)


@pytest.mark.parametrize("design,fingers", [(0, (0.3, 0.3, 0.3)), (15, (0.5, 0.2, 0.1))])
def test_the_drop_lands_the_object_where_bisection_finds_its_support(design, fingers):
    """loading_path._drop of the cylinder from 80 mm above its start height onto fingers closed to
    ``fingers`` (rad; shipped design ``design``): it comes to rest where a bisection on its height
    (the least distance to the parts it can touch, mj_geomDistance, computed here) puts the first
    contact, within Z_TOL, passing into no part, in at most MOVES moves. Each move is the root of the
    distance's tangent, which meets a slanted phalanx at once; the conservative advancement it
    replaced (each move the distance itself) took 7-8 moves here and stopped up to 8.5e-9 m above it."""
    import mujoco

    Z_TOL = 1e-9  # m
    MOVES = 3
    lp = gripperopt.loading_path
    num = gripperopt.default_config(closing="slow")
    sim = gripperopt.GraspSimulator(
        gripperopt.compile_grasp_model(gripperopt.feasible_designs()[design], "cylinder", numerics=num), numerics=num
    )
    sim.reset()
    zq = int(sim.gm.object_qadr)
    m, d, geom = sim.m, sim.d, sim._object_geom
    for row in sim.gm.finger_qadr:
        d.qpos[row] = fingers
    parts = lp.object_parts(m, geom)

    def gap_at(z: float) -> float:
        d.qpos[zq] = z
        mujoco.mj_forward(m, d)
        return min(float(mujoco.mj_geomDistance(m, d, geom, g, 1.0, None)) for g in parts)

    z0 = float(d.qpos[zq]) + 0.08
    hi, lo = z0, z0 - 0.08
    assert 1e-3 < gap_at(hi) < lp.DROP_REACH and gap_at(lo) < 0.0, "the bisection needs a bracket within reach"
    for _ in range(80):
        mid = 0.5 * (hi + lo)
        hi, lo = (mid, lo) if gap_at(mid) > 0.0 else (hi, mid)
    d.qpos[zq] = z0
    d.qvel[:] = 0.0
    before = sim.forwards
    lp._drop(sim)
    z, moves = float(d.qpos[zq]), sim.forwards - before - 1
    assert abs(z - hi) <= Z_TOL, f"expected z = {hi * 1e3:.7f} mm +- {Z_TOL * 1e3:g} mm, got {z * 1e3:.7f} mm"
    assert gap_at(z) >= -Z_TOL, f"the drop went {-gap_at(z):.3g} m into a part"
    assert moves <= MOVES, f"{moves} moves (allowed {MOVES})"
