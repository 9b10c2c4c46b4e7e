"""Known-answer and balance checks of the grasp simulation, with named tolerances."""

from __future__ import annotations

import dataclasses
import functools

import mujoco
import numpy as np
import pytest

import gripperopt

from gripperopt import compile_grasp_model
from gripperopt import design_from_dict, random_designs
from gripperopt import GraspSimulator
from gripperopt import default_config, tight_config
from gripperopt import preset
from physics_checks import joint_balance, object_z_balance

BALANCE_REL_TOL = 0.01  # joint torque and object force balance: 1 % of the largest term
COUPLING_REL_TOL = 0.01  # the mirror coupling's torque: 1 % of the largest other torque at the joint
PRESET_F_A_TOL = 0.01  # N: docs/model.md's F_A of the paper's designs (2 decimals, and the search's tolerance)
PRESET_F_A = {
    ("paper-fixed-best", "box"): 4.35,
    ("paper-fixed-best", "cylinder"): 6.52,
    ("paper-variable-best", "box"): 6.53,
    ("paper-variable-best", "cylinder"): 15.09,
}
CONVERGENCE_REL_TOL = 0.005  # F_A under a halved time step and 10x tighter tolerances: 0.5 %
PENETRATION_MAX = 0.2e-3  # m, at |F| = 2 N
FORCE_TARGET_TOL = 0.02  # N, ||F| - 2 N| <= eps (the configured eps is 0.002 N)


@functools.lru_cache(maxsize=None)
def feasible_grasps(n: int, seed: int = 11) -> tuple:
    """The first n grasps (design, object) that reach |F| = 2 N among seeded random designs."""
    out = []
    for d in random_designs(400, "variable", seed=seed):
        for obj in ("box", "cylinder"):
            sim = GraspSimulator(compile_grasp_model(d, obj))
            r = sim.solve()
            if r.feasible:
                out.append((d, obj))
                if len(out) == n:
                    return tuple(out)
    return tuple(out)


def _solved(design, obj, numerics=None):
    sim = GraspSimulator(compile_grasp_model(design, obj, numerics=numerics), numerics=numerics)
    return sim, sim.solve()


def _cases():
    cases = [
        (preset("paper-fixed-best"), "box"),
        (preset("paper-fixed-best"), "cylinder"),
        (preset("paper-variable-best"), "box"),
    ]
    return cases + list(feasible_grasps(12))


def test_random_feasible_sample_is_large_enough():
    got = len(feasible_grasps(30))
    assert got == 30, f"expected 30 feasible grasps among 400 random designs, got {got}"


@pytest.mark.parametrize("case", range(15))
def test_joint_torque_balance(case):
    design, obj = _cases()[case]
    sim, r = _solved(design, obj)
    assert r.feasible, r.reason
    for side in (0, 1):
        for i, t in enumerate(joint_balance(sim, r.F_A, side=side)):
            terms = [t["tendon"], t["spring"], t["contact"], t["limit"], t["coupling"]]
            scale = max(abs(v) for v in terms)
            resid = sum(terms)
            assert abs(resid) <= BALANCE_REL_TOL * scale, (
                f"{obj} side {side} joint {i + 1}: expected tendon + spring + contact + limit = 0 "
                f"within {BALANCE_REL_TOL:.0%} of {scale:.4g} N·m, got residual {resid:.3g} N·m ({t})"
            )
            # the mirror coupling must not carry load at a symmetric equilibrium: the left and right
            # fingers then balance on their own (their forces are equal by the coupling's construction,
            # so FL = FR says nothing; a coupling torque would)
            own = max(abs(v) for v in terms[:4])
            assert abs(t["coupling"]) <= COUPLING_REL_TOL * own, (
                f"{obj} side {side} joint {i + 1}: expected the coupling torque within {COUPLING_REL_TOL:.0%} of "
                f"{own:.4g} N·m, got {t['coupling']:.3g} N·m"
            )


@pytest.mark.parametrize("case", range(15))
def test_object_force_balance(case):
    design, obj = _cases()[case]
    sim, r = _solved(design, obj)
    net, biggest = object_z_balance(sim)
    assert abs(net) <= BALANCE_REL_TOL * max(biggest, 1e-9), (
        f"object z-force: expected 0 within {BALANCE_REL_TOL:.0%} of {biggest:.4g} N, got {net:.3g} N"
    )
    assert abs(r.norm - 2.0) <= FORCE_TARGET_TOL, f"expected |F| = 2.00 ± {FORCE_TARGET_TOL} N, got {r.norm:.4f} N"
    assert r.penetration < PENETRATION_MAX, (
        f"expected penetration < {PENETRATION_MAX * 1e3:.1f} mm, got {r.penetration * 1e3:.4f} mm"
    )


def test_convergence_under_halved_timestep_and_tight_tolerances():
    tight = tight_config()
    worst, worst_case = 0.0, None
    for design, obj in feasible_grasps(30):
        _, a = _solved(design, obj)
        _, b = _solved(design, obj, numerics=tight)
        assert b.feasible, f"{obj}: feasible at default settings but not tight: {b.reason}"
        rel = abs(a.F_A - b.F_A) / b.F_A
        if rel > worst:
            worst, worst_case = rel, (obj, a.F_A, b.F_A)
    print(f"worst F_A change over 30 grasps: {worst:.3%} {worst_case}")
    assert worst <= CONVERGENCE_REL_TOL, (
        f"expected F_A within {CONVERGENCE_REL_TOL:.1%} under dt/2 and 10x tighter tolerances, "
        f"worst {worst:.3%} ({worst_case})"
    )


def _hand_check_design(**changes):
    base = dict(
        mode="fixed",
        L0=25,
        L1=8,
        L2=10,
        L3=8,
        L4=10,
        L5=8,
        L6=10,
        R1=4,
        R2=3.5,
        R3=3,
        H1=0,
        H2=0,
        H3=0,
        K1=0,
        K2=0,
        K3=0,
        S1=0.5,
        S2=0.8,
        S3=1.2,
        theta=20,
        W=15,
    )
    base.update(changes)
    return design_from_dict(base)


def test_hand_check_tendon_wraps_every_circle():
    """K = H = 0: the tendon runs along the centre line through every joint, so it wraps
    each joint circle on its inner side and the moment arm is exactly R_i. With no
    object, each joint then rests where F_A R_i = S_i q_i, i.e. q_i = F_A R_i / S_i."""
    design = _hand_check_design()
    gm = compile_grasp_model(design, "box")
    sim = GraspSimulator(gm)
    F_A = 10.0  # N: q = 10 * 0.004 / 0.5 = 0.08 rad, 10 * 0.0035 / 0.8 = 0.04375 rad, 10 * 0.003 / 1.2 = 0.025 rad
    expected = np.array([F_A * 0.004 / 0.5, F_A * 0.0035 / 0.8, F_A * 0.003 / 1.2])
    sim.reset()
    # keep the box out of the way: this check is about the free finger
    sim.d.qpos[gm.object_qadr] = 0.5
    sim.d.ctrl[:] = F_A
    mujoco.mj_step(sim.m, sim.d, nstep=1000)
    assert sim.static_solve()
    q = sim.d.qpos[gm.finger_qadr[1]]
    from physics_checks import tendon_moment_arms_fd

    arms = tendon_moment_arms_fd(sim, side=1)
    ANGLE_TOL = 1e-3  # rad
    ARM_TOL = 1e-6  # m
    assert np.allclose(arms, [0.004, 0.0035, 0.003], atol=ARM_TOL), (
        f"expected arms R = 4, 3.5, 3 mm, got {arms * 1e3} mm"
    )
    assert np.allclose(q, expected, atol=ANGLE_TOL), f"expected q = {expected} rad (F_A R / S), got {q} rad"


def test_hand_check_straight_tendon_moment_arm():
    """H2 + K2 = 5 mm > R2 = 3 mm: phalanx 2's pulleys sit 5 mm inside joint 2's rotation point,
    and phalanx 1's distal pulley too (H1 + K1 = 2.5 mm from joint 1, whose centre line is
    H2 - H1 = 2.5 mm outside joint 2's). At rest the tendon passes joint 2 in a straight
    line 5 mm inside its centre, without wrapping, so the moment arm is 5 mm."""
    design = _hand_check_design(K1=2.5, K2=2.5, H2=2.5, R2=3.0, S2=1.0)
    gm = compile_grasp_model(design, "box")
    sim = GraspSimulator(gm)
    sim.reset()
    sim.d.qpos[gm.object_qadr] = 0.5
    mujoco.mj_forward(sim.m, sim.d)
    from physics_checks import tendon_moment_arms_fd

    arm = tendon_moment_arms_fd(sim, side=1)[1]
    ARM_TOL = 1e-6  # m
    assert abs(arm - 0.005) < ARM_TOL, f"expected joint-2 moment arm 5.000 mm, got {arm * 1e3:.4f} mm"


def test_paper_presets_reach_the_target_at_their_known_F_A():
    for (name, obj), want in PRESET_F_A.items():
        _, r = _solved(preset(name), obj)
        assert r.feasible, f"{name} {obj}: {r.reason}"
        assert abs(r.norm - 2.0) <= FORCE_TARGET_TOL, f"expected |F| = 2.00 ± {FORCE_TARGET_TOL} N, got {r.norm:.4f} N"
        assert abs(r.F_A - want) <= PRESET_F_A_TOL, (
            f"{name} {obj}: expected F_A = {want:.2f} ± {PRESET_F_A_TOL} N (docs/model.md), got {r.F_A:.4f} N"
        )


def test_no_mujoco_warnings_under_noise():
    """Menagerie-style: every model steps under a noisy actuator without any MuJoCo warning."""
    rng = np.random.default_rng(3)
    for design in random_designs(12, "variable", seed=5):
        for obj in ("box", "cylinder"):
            gm = compile_grasp_model(design, obj)
            m = gm.model
            d = mujoco.MjData(m)
            for _ in range(200):
                d.ctrl[:] = rng.uniform(0, 40)
                mujoco.mj_step(m, d)
            counts = {
                mujoco.mjtWarning(i).name: int(d.warning[i].number)
                for i in range(len(d.warning))
                if d.warning[i].number
            }
            assert not counts, f"MuJoCo warnings for {obj}: {counts}"
            assert np.all(np.isfinite(d.qpos))


@pytest.mark.parametrize("force_norm", ["total", "euclidean"])
def test_hand_check_rigid_finger_pinching_the_box_corner(force_norm):
    """A finger that is rigid above joint 1 (S2 = S3 = 200 N·m/rad, outside Table I on
    purpose), with S1 = 0 and K = H = 0, closes about joint 1 until its inner face (7.5 mm
    inside joint 1) meets the box's top corner C = (15, 50) mm. By hand, with J1 = (30, 0) mm
    and theta = 0:
      the face touches C when 15 cos q - 50 sin q = 7.5      -> q = 8.44 deg,
      the contact's lever along the face is 15 sin q + 50 cos q = 51.66 mm (on phalanx 2),
      the normal force F_n is along the face normal, so the palm carries F0 = 2 F_n sin q,
      |F| = F0 + F_L2 = F_n (1 + 2 sin q) = 2 N (the total contact force),
      joint 1: F_A R1 = F_n * lever (the tendon wraps joint 1's circle: moment arm R1 = 4 mm),
    so F_A = 2 * 51.66 / (4 (1 + 2 sin q)) = 19.97 N. With the Euclidean norm (the option
    force_norm = "euclidean"), |F| = F_n sqrt(1 + 4 sin^2 q) = 2 N and F_A = 24.78 N."""
    import math

    design = design_from_dict(
        dict(
            mode="fixed",
            L0=30,
            L1=5,
            L2=10,
            L3=5,
            L4=10,
            L5=5,
            L6=10,
            R1=4,
            R2=4,
            R3=4,
            H1=0,
            H2=0,
            H3=0,
            K1=0,
            K2=0,
            K3=0,
            S1=0.0,
            S2=200.0,
            S3=200.0,
            theta=0,
            W=15,
        ),
        check_bounds=False,
    )
    # heavier joints keep the 200 N·m/rad springs stable at the default step; gravity is off,
    # so inertia does not enter the static answer
    num = dataclasses.replace(default_config(), joint_armature=1e-2, settle_max_time=16.0, force_norm=force_norm)
    c = (15.0, 50.0)
    a = 7.5
    r = math.hypot(*c)
    q = math.acos(a / r) - math.atan2(c[1], c[0])
    lever = c[0] * math.sin(q) + c[1] * math.cos(q)
    norm_per_Fn = 1 + 2 * math.sin(q) if force_norm == "total" else math.sqrt(1 + 4 * math.sin(q) ** 2)
    expected = 2 * lever / (4.0 * norm_per_Fn)
    sim, res = _solved(design, "box", numerics=num)
    assert res.feasible, res.reason
    F_A_REL_TOL = 0.01
    assert abs(res.F_A - expected) <= F_A_REL_TOL * expected, (
        f"expected F_A = {expected:.3f} N ± {F_A_REL_TOL:.0%} (hand calculation), got {res.F_A:.3f} N"
    )
    ANGLE_TOL = math.radians(0.1)
    assert abs(res.q[1][0] - q) < ANGLE_TOL, (
        f"expected q1 = {math.degrees(q):.3f} deg, got {math.degrees(res.q[1][0]):.3f} deg"
    )
    assert res.forces["FL2"] > 0 and res.forces["FL1"] == 0 and res.forces["FL3"] == 0, res.forces


@pytest.mark.parametrize("case", range(15))
def test_model_force_sensors_agree_with_contact_sums(case):
    """The model's contact sensors (net force object-palm and object-phalanx, shown in the
    viewer) agree with the normal forces the simulation sums from the contact list."""
    design, obj = _cases()[case]
    sim, r = _solved(design, obj)
    m, d = sim.m, sim.d
    m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    try:
        mujoco.mj_forward(m, d)
        SENSOR_REL_TOL = 0.01
        for k in ("F0", "FL1", "FL2", "FL3", "FR1", "FR2", "FR3"):
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, k)
            got = float(np.linalg.norm(d.sensordata[m.sensor_adr[sid] : m.sensor_adr[sid] + 3]))
            want = r.forces[k]
            assert abs(got - want) <= max(1e-6, SENSOR_REL_TOL * want), (
                f"{obj} sensor {k}: expected {want:.4f} N ± {SENSOR_REL_TOL:.0%}, got {got:.4f} N"
            )
    finally:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def test_an_unstable_simulation_is_a_failed_grasp_not_a_crash():
    """A 50 ms step with stiff springs and almost no joint inertia diverges; MuJoCo resets the
    state and counts a warning, and the grasp must report that, not a settled open hand."""
    design = preset("paper-variable-best").with_values(SP1=2.0, SP2=2.0, SP3=2.0)
    num = dataclasses.replace(
        default_config(), timestep=0.05, joint_armature=1e-6, contact_solref=(0.1, 1.0), limit_solref=(0.1, 1.0)
    )
    _, r = _solved(design, "box", numerics=num)
    assert not r.feasible and "unstable" in r.reason, r.reason
    assert r.violation > 0


# Two seeded random designs: random_designs(200, "variable", seed=11)[163] and
# random_designs(150, "variable", seed=11)[9].
_TWO_HEIGHTS = dict(
    mode="variable",
    L0=27.776356431946446,
    L1=5.101221105523875,
    L2=5.04670781933865,
    L3=9.689907612009044,
    L4=15.352118531469392,
    L5=5.918238617040287,
    L6=15.39812301261215,
    R1=4.851720193955726,
    R2=4.6738425498982235,
    R3=4.283204818246788,
    H1=0.2255056319059081,
    H2=1.103033209515492,
    H3=-2.85867282787208,
    SE1=0.8921847670374012,
    SE2=1.7516172315931637,
    SE3=0.726102644601355,
    SP1=0.5353438249982132,
    SP2=1.0414231250006927,
    SP3=1.625415193755424,
    K1=4.201591057765269,
    K2=5.4856077149276175,
    K3=5.107147649053834,
    theta=4.855954333878659,
    W=15.0,
)
_NEUTRAL_BOX = dict(
    mode="variable",
    L0=12.026958902898132,
    L1=7.298978515675504,
    L2=19.61678080537396,
    L3=5.221184494937614,
    L4=19.863942701092174,
    L5=7.680265411217066,
    L6=6.802104079151404,
    R1=3.837078750035462,
    R2=3.414720140888554,
    R3=4.428302936189587,
    H1=0.37362321419032885,
    H2=-1.9083604304607342,
    H3=-2.2011962696690297,
    SE1=1.7339537460733248,
    SE2=1.532484048089864,
    SE3=0.8723700841496815,
    SP1=0.8110224668056367,
    SP2=1.4749458127312753,
    SP3=1.9414692579115818,
    K1=-4.624481052105819,
    K2=-3.7500802192504197,
    K3=-1.5144063019390446,
    theta=22.847165718382787,
    W=15.0,
)


def test_an_equilibrium_at_another_object_height_is_found():
    """The box rests on the palm (z = 25 mm, F = (0.50, 0, 1.50, 0) N) at the answer's tension,
    28.3 N; moved up 0.6 mm at the same tension it settles 25 mm higher with |F| = 1.42 N.
    Loading at once from the open hand lands on the first state again, so only the height
    probe sees it."""
    design = design_from_dict(_TWO_HEIGHTS)
    no_probe = dataclasses.replace(default_config(), check_unique=False)
    sim, r = _solved(design, "box", numerics=no_probe)
    assert r.feasible and abs(r.object_z - 0.025) < 1e-5, (r.reason, r.object_z)
    _, r = _solved(design, "box")
    assert not r.feasible, "expected a second equilibrium at another height to make the grasp infeasible"
    assert "more than one settled state" in r.reason and "object moved +0.6 mm" in r.reason, r.reason


def test_a_box_in_neutral_equilibrium_along_z_is_one_answer():
    """Squeezed between parallel faces of phalanx 2, the box has the same forces at any height:
    the height probe finds no dependence and the grasp stays feasible."""
    sim, r = _solved(design_from_dict(_NEUTRAL_BOX), "box")
    assert r.feasible, r.reason
    assert r.forces["FL2"] > 1.99 and r.forces["F0"] == 0.0, r.forces
    st = sim.measure(r.F_A)
    assert not gripperopt.grasp_checks.forces_depend_on_height(sim, st)


def test_the_settle_budget_is_simulated_time():
    """At a 1 ms step the settle gets the same 2.4 s of simulated time as at 4 ms (4x the steps),
    so the fixed best design's grasps reach the same answer, within 0.5 %."""
    fine = dataclasses.replace(default_config(), timestep=1e-3)
    for obj in ("box", "cylinder"):
        sim, r = _solved(preset("paper-fixed-best"), obj, numerics=fine)
        assert sim._settle_limit == 2400, sim._settle_limit
        _, ref = _solved(preset("paper-fixed-best"), obj)
        assert r.feasible and ref.feasible, (r.reason, ref.reason)
        assert abs(r.F_A - ref.F_A) <= CONVERGENCE_REL_TOL * ref.F_A, (
            f"{obj}: expected F_A = {ref.F_A:.4f} N ± {CONVERGENCE_REL_TOL:.1%} at 1 ms, got {r.F_A:.4f} N"
        )


SPRING_TORQUE_MAX = 0.037  # N·m, between the tendon torques F_A R2 = 0.035 and F_A R3 = 0.040 N·m


def test_hand_check_a_saturated_spring_lets_its_joint_close_to_the_limit():
    """K = H = 0 and R = (3, 3.5, 4) mm: the tendon wraps every circle, so at F_A = 10 N the
    tendon torques are F_A R = 0.030, 0.035, 0.040 N·m. With springs saturating at 0.037 N·m,
    joints 1 and 2 rest where S q = F_A R (q = 0.06 and 0.04375 rad), while joint 3's spring
    gives at most 0.037 N·m: the joint closes to its flexion limit, q3 = 2 atan(L5 / a3) =
    2 atan(8 / 7.5) = 93.7 deg. There the pulleys on both sides of joint 3, on the centre line
    L5 = 8 mm from it, are joined by a straight line at 8 sin(q3 / 2) = 5.84 mm > R3 from the
    joint (the tendon no longer wraps the circle), so the tendon torque is F_A * 5.84 mm and the
    limit carries the rest, 0.0584 - 0.037 = 0.0214 N·m."""
    import math

    design = _hand_check_design(R1=3.0, R2=3.5, R3=4.0)
    num = dataclasses.replace(default_config(), spring_torque_max=SPRING_TORQUE_MAX)
    gm = compile_grasp_model(design, "box", numerics=num)
    sim = GraspSimulator(gm, numerics=num)
    sim.reset()
    sim.d.qpos[gm.object_qadr] = 0.5  # the box out of the way: this is about the free finger
    F_A = 10.0
    sim.d.ctrl[gm.actuators] = F_A
    mujoco.mj_step(sim.m, sim.d, nstep=2000)
    assert sim.static_solve()
    q = sim.d.qpos[gm.finger_qadr[1]]
    ANGLE_TOL = 1e-3  # rad
    want = [F_A * 0.003 / 0.5, F_A * 0.0035 / 0.8, 2 * math.atan2(8.0, 7.5)]
    assert np.allclose(q, want, atol=ANGLE_TOL), f"expected q = {want} rad, got {q} rad"
    t = joint_balance(sim, F_A, side=1)[2]
    TORQUE_REL_TOL = 0.01
    assert abs(t["spring"] + SPRING_TORQUE_MAX) < 1e-12
    want_limit = F_A * 0.008 * math.sin(want[2] / 2) - SPRING_TORQUE_MAX
    assert abs(-t["limit"] - want_limit) <= TORQUE_REL_TOL * want_limit, (
        f"expected the joint-3 limit to carry {want_limit:.4f} N·m ± 1 %, got {-t['limit']:.4f} N·m"
    )
    # the model's spring actuators say the same: joint 3's is at its force limit, the others not
    forces = {
        mujoco.mj_id2name(sim.m, mujoco.mjtObj.mjOBJ_ACTUATOR, a): sim.d.actuator_force[a] for a in range(sim.m.nu)
    }
    assert abs(forces["R_spring3"] + SPRING_TORQUE_MAX) < 1e-12 and abs(forces["R_spring1"]) < SPRING_TORQUE_MAX, forces


def _assert_balance_on_the_cases(num) -> list:
    """Joint-torque balance within 1 % at the reported state of every balance case that reaches
    2 N under ``num`` (at least 8 of the 15); returns the balance terms of every joint checked."""
    checked, terms_seen = 0, []
    for design, obj in _cases():
        sim, r = _solved(design, obj, numerics=num)
        if not r.feasible:
            continue
        checked += 1
        for side in (0, 1):
            for i, t in enumerate(joint_balance(sim, r.F_A, side=side)):
                terms_seen.append((sim, t))
                terms = [t["tendon"], t["spring"], t["contact"], t["limit"], t["coupling"]]
                scale = max(abs(v) for v in terms)
                assert abs(sum(terms)) <= BALANCE_REL_TOL * scale, (
                    f"{obj} side {side} joint {i + 1}: residual {sum(terms):.3g} N·m of {scale:.4g} N·m ({t})"
                )
    assert checked >= 8, f"expected at least 8 of the 15 balance cases to reach 2 N, got {checked}"
    return terms_seen


def test_joint_torque_balance_with_saturating_springs():
    """Balance within 1 % with every spring limited to 0.02 N·m, some spring at its limit."""
    seen = _assert_balance_on_the_cases(dataclasses.replace(default_config(), spring_torque_max=0.02))
    assert any(abs(t["spring"]) >= 0.02 - 1e-12 for _, t in seen), "expected some spring at its torque limit"


CAPSTAN_REL_TOL = 1e-3


def test_hand_check_capstan_law_over_the_first_circles():
    """theta = 0, K = H = 0, R1 = 4 mm, L1 = L3 = 8 mm, no object in reach. The tendon rises
    vertically from the palm exit (directly below the inner side of joint 1's circle), wraps
    the circle and leaves it tangent toward phalanx 1's first pulley, L1 away on the centre
    line: it turns by asin(R1 / L1) - q1 = 30 deg - q1 before the part that pulls phalanx 1, so
    T1 = F_A e^(-mu (pi/6 - q1)). At that pulley it turns back onto the centre line (another
    asin(R1 / L1)), and at phalanx 1's last pulley toward joint 2's circle by asin(R2 / L3), so
    T2 = F_A e^(-mu (pi/3 - q1 + asin(3.5 / 8))). The free finger rests where S_i q_i = T_i R_i
    (the tendon wraps both circles), which gives T_i from q_i."""
    import math

    mu = 0.3
    design = _hand_check_design(theta=0)
    num = dataclasses.replace(default_config(), tendon_friction=mu)
    gm = compile_grasp_model(design, "box", numerics=num)
    sim = GraspSimulator(gm, numerics=num)
    # the box out of reach: its lowest point 0.5 mm above anything the finger can reach
    out_of_reach = gm.obj.bottom_offset + gm.layout.reach + 0.5e-3 - gm.start_z
    sim.reset()
    sim.d.qpos[gm.object_qadr] = out_of_reach
    F_A = 10.0
    sim.equilibrium_at(F_A)
    q = sim.d.qpos[gm.finger_qadr[1]]
    S, R = (0.5, 0.8), (0.004, 0.0035)
    got = [S[i] * q[i] / R[i] / F_A for i in (0, 1)]
    want = [math.exp(-mu * (math.pi / 6 - q[0])), math.exp(-mu * (math.pi / 3 - q[0] + math.asin(3.5 / 8)))]
    for i in (0, 1):
        assert abs(got[i] - want[i]) <= CAPSTAN_REL_TOL * want[i], (
            f"joint {i + 1}: expected T/F_A = {want[i]:.5f} (capstan, by hand), got {got[i]:.5f}"
        )
    # and without friction the same finger carries F_A at every joint
    sim0 = GraspSimulator(compile_grasp_model(design, "box"))
    sim0.reset()
    sim0.d.qpos[sim0.gm.object_qadr] = out_of_reach
    sim0.equilibrium_at(F_A)
    q0 = sim0.d.qpos[sim0.gm.finger_qadr[1]]
    assert abs(S[0] * q0[0] / R[0] / F_A - 1) <= CAPSTAN_REL_TOL


def test_joint_torque_balance_with_tendon_friction():
    """Balance within 1 % with tendon friction mu = 0.1, each joint's tendon term being the
    tension of the part crossing it; the tensions fall toward the fingertip."""
    seen = _assert_balance_on_the_cases(dataclasses.replace(default_config(), tendon_friction=0.1))
    for sim, _ in seen:
        assert np.all(np.diff(sim.d.ctrl[sim.gm.actuators[1]]) < 0), "tension must fall toward the fingertip"


# docs/model.md, "The grasp protocol", step 5: the uniqueness check's limits
SAME_ANGLES_TOL = 1e-4  # rad: every restart lands on the same finger angles within this
HEIGHT_STEP = 0.6e-3  # m: the object moved down and up by this


def _planted_answer():
    """A simulator of the fixed best box and a planted answer: the fingers at 0 rad, the object
    4 mm below its start (so not the open hand), F = (0.5, 0, 1.5, 0, 0, 1.5, 0) N at 8 N."""
    sim = GraspSimulator(compile_grasp_model(preset("paper-fixed-best"), "box"))
    sim.reset()
    mujoco.mj_forward(sim.m, sim.d)
    q = sim.m.qpos0.copy()
    q[sim.gm.finger_qadr.ravel()] = 0.0
    q[sim.gm.object_qadr] -= 4e-3
    forces = np.array([0.5, 0.0, 1.5, 0.0, 0.0, 1.5, 0.0])
    found = dataclasses.replace(sim.measure(8.0), F_A=8.0, qpos=q, forces=forces, norm=2.0)
    return sim, found


def _start_of(sim, found) -> str:
    """Where a restart begins: 'open hand' or the object's move from the answer (mm, 1 decimal)."""
    q = sim.d.qpos
    if np.array_equal(q, sim.m.qpos0):
        return "open hand"
    oq = sim.gm.object_qadr
    assert np.array_equal(np.delete(q, oq), np.delete(found.qpos, oq)), "a probe moves the object only"
    return f"{(q[oq] - found.qpos[oq]) * 1e3:+.1f} mm"


def test_the_uniqueness_check_refuses_what_it_says(monkeypatch):
    """grasp_checks.second_equilibrium against planted restarts (the simulator's equilibrium_at
    replaced by one that lands where the case says, by where it starts): the restarts are the
    open hand, then -0.6 mm and +0.6 mm where the forces depend on the height (only the open hand
    where not); all landing on the answer gives ''; forces 0.021 N apart (over 10 eps = 0.02 N)
    or angles 2e-4 rad apart (over 1e-4 rad) fail naming the restart; exactly 0.02 N or exactly
    1e-4 rad apart (within) pass; a restart that fails is named with its reason."""
    check = gripperopt.grasp_checks
    sim, found = _planted_answer()
    fq = sim.gm.finger_qadr.ravel()
    tol = 10 * sim.num.force_tol  # N, "10 eps"
    starts: list[str] = []

    def plant(lands: dict | None = None, height_matters: bool = True, fail: str = "", fail_at: str = ""):
        """lands: start -> (dq added to the first finger angle (rad), dF added to FL1 (N))."""
        starts.clear()

        def equilibrium_at(F_A):
            assert F_A == found.F_A, "every restart is solved at the answer's tension"
            where = _start_of(sim, found)
            starts.append(where)
            if fail and where == fail_at:
                raise check._g._Failure(fail)
            dq, dF = (lands or {}).get(where, (0.0, 0.0))
            q, f = found.qpos.copy(), found.forces.copy()
            q[fq[0]] += dq
            f[1] += dF
            return dataclasses.replace(found, qpos=q, forces=f, norm=float(f[:4].sum()))

        monkeypatch.setattr(sim, "equilibrium_at", equilibrium_at)
        monkeypatch.setattr(check, "forces_depend_on_height", lambda sim_, found_: height_matters)

    plant()
    assert check.second_equilibrium(sim, found) == "", "every restart lands on the answer: one answer"
    assert starts == ["open hand", "-0.6 mm", "+0.6 mm"], starts
    plant(height_matters=False)
    assert check.second_equilibrium(sim, found) == "" and starts == ["open hand"], starts

    plant({"open hand": (0.0, 0.021)})
    got = check.second_equilibrium(sim, found)
    assert got.startswith("more than one settled state at F_A = 8 N") and got.endswith(
        "2.021 N at z = 21.00 mm from loading at once from the open hand"
    ), f"expected FL1 0.021 N apart (over 10 eps) to fail at the open hand, got {got!r}"
    plant({"open hand": (0.0, 0.019)})
    assert check.second_equilibrium(sim, found) == "", "forces 0.019 N apart are within 10 eps"
    found.forces[1] = 0.0  # FL1 0 N at the answer from here on: a planted 10 eps is then exactly 10 eps apart
    plant({"-0.6 mm": (0.0, tol)})
    assert check.second_equilibrium(sim, found) == "", "forces exactly 10 eps apart are within it"

    plant({"-0.6 mm": (2 * SAME_ANGLES_TOL, 0.0)})
    got = check.second_equilibrium(sim, found)
    assert got.startswith("more than one settled state") and got.endswith("from object moved -0.6 mm"), (
        f"expected angles 2e-4 rad apart after the object moved down to fail, got {got!r}"
    )
    plant({"+0.6 mm": (0.5 * SAME_ANGLES_TOL, 0.0)})
    assert check.second_equilibrium(sim, found) == "", "angles 0.5e-4 rad apart are the same answer"
    plant({"+0.6 mm": (SAME_ANGLES_TOL, 0.0)})  # the answer's finger angles are 0 rad: exactly 1e-4 apart
    assert check.second_equilibrium(sim, found) == "", "angles exactly 1e-4 rad apart are within it"

    plant(fail="no settled state at F_A = 8 N (the grasp keeps moving)", fail_at="+0.6 mm")
    got = check.second_equilibrium(sim, found)
    assert got == (
        "more than one outcome at F_A = 8 N: from object moved +0.6 mm, "
        "no settled state at F_A = 8 N (the grasp keeps moving)"
    ), got


def test_the_height_probe_says_what_it_finds(monkeypatch):
    """grasp_checks.forces_depend_on_height against planted measurements (|F| at the object moved
    by -0.6 and +0.6 mm at the answer's angles): False (the bool) where both equal the answer's or
    differ by 0.019 N or exactly 10 eps = 0.02 N (docs/model.md: "more than 10 eps"), True where
    either differs by 0.021 N; the state is the answer's again afterwards."""
    check = gripperopt.grasp_checks
    sim, found = _planted_answer()
    tol = 10 * sim.num.force_tol  # N
    probes: list[str] = []

    def plant(change: dict[str, float], norm: float = 2.0):
        """change: probe ('-0.6 mm' / '+0.6 mm') -> |F| there minus the answer's (N)."""
        probes.clear()
        at = dataclasses.replace(found, norm=norm)

        def measure(F_A):
            assert F_A == found.F_A, "measured at the answer's tension"
            where = _start_of(sim, found)
            probes.append(where)
            return dataclasses.replace(at, qpos=sim.d.qpos.copy(), norm=norm + change.get(where, 0.0))

        monkeypatch.setattr(sim, "measure", measure)
        return at

    for change, norm, want in [
        ({}, 2.0, False),
        ({"-0.6 mm": 0.019, "+0.6 mm": -0.019}, 2.0, False),
        ({"-0.6 mm": tol}, 0.0, False),  # exactly 10 eps (from 0 N)
        ({"-0.6 mm": 0.021}, 2.0, True),
        ({"+0.6 mm": -0.021}, 2.0, True),
    ]:
        at = plant(change, norm)
        got = check.forces_depend_on_height(sim, at)
        assert got is want, f"{change} from {norm} N: expected {want}, got {got!r}"
        assert probes == (["-0.6 mm"] if want and "-0.6 mm" in change else ["-0.6 mm", "+0.6 mm"]), probes
        assert np.array_equal(sim.d.qpos, found.qpos), "the probe leaves the state at the answer"
