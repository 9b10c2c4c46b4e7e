"""Contact friction (the physics option `contact_friction`, docs/model.md "Contact friction") and the
pinch start (`object_start = "pinch"`): known answers, balance, slip, repeatability, and that the
default (frictionless, on the palm) is untouched."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from gripperopt import GraspSimulator, compile_grasp_model, default_config, design_from_dict, preset
from physics_checks import spring_torque, tendon_moment_arms_fd

F_A_REL_TOL = 0.01  # hand calculations: 1 % of F_A
BALANCE_REL_TOL = 0.01  # joint torques and the object's z forces: 1 % of the largest term
Z_HELD_TOL = 0.1e-3  # m: a box held by friction stays where it started (contact softness only)
Z_SLIP_MIN = 1e-3  # m: a box that slips has moved by more than this


def _rigid(L0: float, theta: float):
    """A finger rigid above joint 1 (S2 = S3 = 200 N·m/rad, outside Table I on purpose), S1 = 0,
    K = H = 0 (inner face 7.5 mm inside the joints), R1 = 4 mm: the tendon's arm at joint 1 is R1."""
    return design_from_dict(
        dict(
            mode="fixed",
            L0=L0,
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
            theta=theta,
            W=15,
        ),
        check_bounds=False,
    )


def _rigid_numerics(mu: float, **kw):
    # heavier, damped joints keep the 200 N·m/rad springs from chattering against the friction at
    # the default step (gravity is off: inertia and damping do not enter the settled answer); a
    # 100x tighter settle, since 1e-5 rad of a 200 N·m/rad spring is 2 % of its torque (of a Table I
    # spring, S <= 2 N·m/rad, 2e-5 N·m, ~0.1 % of a joint's tendon torque)
    return dataclasses.replace(
        default_config(),
        joint_armature=1e-2,
        joint_damping=0.2,
        settle_max_time=16.0,
        contact_friction=mu,
        object_start="pinch",
        friction_settle_qvel=1e-5,
        **kw,
    )


def _solved(design, obj, num):
    sim = GraspSimulator(compile_grasp_model(design, obj, numerics=num), numerics=num)
    return sim, sim.solve()


def _contact_world_forces(sim):
    """(contact, force on geom2 in the world (3,)) for every active contact: normal and friction."""
    m, d = sim.m, sim.d
    f6 = np.zeros(6)
    out = []
    for i in range(d.ncon):
        con = d.contact[i]
        if con.efc_address < 0:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        out.append((con, con.frame.reshape(3, 3).T @ f6[:3]))
    return out


def _joint_balance(sim, F_A: float, side: int):
    """Torque terms about each joint (N·m): tendon, spring, contact (normal and friction), limit,
    mirror coupling."""
    m, d, gm = sim.m, sim.d, sim.gm
    arms = tendon_moment_arms_fd(sim, side)
    s = +1 if side == 1 else -1
    axis = np.array([0.0, -s, 0.0])
    jids = [int(np.flatnonzero(m.jnt_qposadr == a)[0]) for a in gm.finger_qadr[side]]
    efc_J = d.efc_J.reshape(d.nefc, m.nv)
    forces = _contact_world_forces(sim)
    out = []
    for i, jid in enumerate(jids):
        anchor = d.xanchor[jid].copy()
        distal = {int(m.jnt_bodyid[j]) for j in jids[i:]}
        tau_c = 0.0
        for con, f in forces:
            for k, sign in ((0, -1.0), (1, +1.0)):
                if int(m.geom_bodyid[con.geom[k]]) in distal:
                    tau_c += float(np.cross(con.pos - anchor, sign * f) @ axis)
        dof = gm.finger_dofs[side, i]
        lim = sum(
            d.efc_force[r] * efc_J[r, dof]
            for r in range(d.nefc)
            if d.efc_type[r] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT and d.efc_id[r] == jid
        )
        eq = sum(
            d.efc_force[r] * efc_J[r, dof]
            for r in range(d.nefc)
            if d.efc_type[r] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        )
        q = d.qpos[gm.finger_qadr[side, i]]
        out.append([F_A * arms[i], spring_torque(gm.stiffness[i], q, math.inf), tau_c, float(lim), float(eq)])
    return out


def _object_z_balance(sim):
    """(net z force on the object, the scale: the largest single contact force on it), N, friction
    included (a box squeezed between vertical faces has no z component to compare with)."""
    m, gm = sim.m, sim.gm
    body = int(m.geom_bodyid[gm.object_geom])
    net, big = 0.0, 0.0
    for con, f in _contact_world_forces(sim):
        for k, sign in ((0, -1.0), (1, +1.0)):
            if int(m.geom_bodyid[con.geom[k]]) == body:
                net += sign * f[2]
                big = max(big, float(np.linalg.norm(f)))
    return net, big


def _assert_balanced(sim, r, label):
    for side in (0, 1):
        for i, terms in enumerate(_joint_balance(sim, r.F_A, side)):
            scale = max(abs(v) for v in terms)
            assert abs(sum(terms)) <= BALANCE_REL_TOL * scale, (
                f"{label}, side {side}, joint {i + 1}: expected the torques to balance within "
                f"{BALANCE_REL_TOL:.0%} of {scale:.4g} N·m, got a residual of {sum(terms):.3g} N·m ({terms})"
            )
    net, big = _object_z_balance(sim)
    assert abs(net) <= BALANCE_REL_TOL * max(big, 1e-9), (
        f"{label}: expected the object's z forces to balance within {BALANCE_REL_TOL:.0%} of {big:.4g} N, "
        f"got {net:.3g} N"
    )


def test_pads_pinching_the_box_sides_without_the_palm_match_the_hand_calculation():
    """Two vertical rigid fingers (theta = 0, L0 = 26.94 mm) close about joint 1 until the inner
    corner of each fingertip (u = L_F = 85 mm, 7.5 mm inside) meets the box's side (x = 15 mm); the
    box starts between the pads (pinch start: centred at phalanx 3's middle, 75 mm, far above the
    palm). By hand: the corner touches at 26.94 - 85 sin q - 7.5 cos q = 15 -> q = 3.005 deg, the
    normal is the box face's (horizontal), at height z_c = 85 cos q - 7.5 sin q = 84.49 mm, so the
    normal force N carries joint 1 alone: F_A R1 = N z_c; the box moves only along z, the pads are
    mirror images and nothing else touches it, so friction carries nothing at rest (2 f_z = 0) and
    |F| = N = 2 N: F_A = 2 z_c / R1 = 42.24 N, with and without friction, F0 = 0."""
    q = 0.0
    for _ in range(50):  # 26.94 - 85 sin q - 7.5 cos q = 15
        g, dg = 26.94 - 85 * math.sin(q) - 7.5 * math.cos(q) - 15, -85 * math.cos(q) + 7.5 * math.sin(q)
        q -= g / dg
    z_c = 85 * math.cos(q) - 7.5 * math.sin(q)
    want = 2 * z_c / 4.0
    for mu in (0.0, 0.5):
        sim, r = _solved(_rigid(26.94, 0), "box", _rigid_numerics(mu))
        assert r.feasible, f"mu = {mu}: {r.reason}"
        assert abs(r.F_A - want) <= F_A_REL_TOL * want, (
            f"mu = {mu}: expected F_A = {want:.3f} N ± {F_A_REL_TOL:.0%} (hand calculation), got {r.F_A:.3f} N"
        )
        assert abs(r.q[1][0] - q) < math.radians(0.1), (
            f"expected q1 = {math.degrees(q):.3f} deg, got {math.degrees(r.q[1][0]):.3f}"
        )
        assert r.forces["F0"] == 0.0 and abs(r.forces["FL3"] - 2.0) < 0.01, r.forces
        assert abs(r.object_z - sim.gm.start_z) < Z_HELD_TOL, (
            f"expected the box to stay at its start, moved {1e3 * (r.object_z - sim.gm.start_z):.3f} mm"
        )
        if mu > 0:
            _assert_balanced(sim, r, f"pads on the sides, mu = {mu}")


# The wedge: fingers tilted outward (theta = 20 deg, L0 = 16 mm) close until the inner face of
# phalanx 2 meets the box's bottom corner; the face then leans outward by phi (7.75 deg), its normal
# pushes the box up by N sin(phi) per finger, and only friction along the face (N tan(phi)) holds it:
# held iff mu >= tan(phi) = 0.136.
WEDGE = dict(L0=16.0, theta=20.0)


def _wedge_phi(z_bottom_mm: float) -> float:
    """phi with (L0 - 15) cos(phi) + z_b sin(phi) = 7.5 (the face, 7.5 mm inside joint 1, through the
    corner (15, z_b) mm)."""
    a, b = WEDGE["L0"] - 15.0, z_bottom_mm
    r = math.hypot(a, b)
    return math.asin(7.5 / r) - math.atan2(a, b)


def test_a_wedge_holds_the_box_by_friction_with_the_hand_calculated_force():
    """Held (mu = 0.3 > tan(phi)): the box stays at its start and, with the friction force f = N tan(phi)
    along the face adding to the normal force's lever s (distance along the face) by a tan(phi),
    F_A R1 = N (s + a tan(phi)) with N = |F| = 2 N."""
    sim, r = _solved(_rigid(**WEDGE), "box", _rigid_numerics(0.3))
    assert r.feasible, r.reason
    z_b = (r.object_z - 0.025) * 1e3
    phi = _wedge_phi(z_b)
    assert abs(math.radians(WEDGE["theta"]) - r.q[1][0] - phi) < math.radians(0.2), (
        f"expected the face at phi = {math.degrees(phi):.3f} deg, got {WEDGE['theta'] - math.degrees(r.q[1][0]):.3f} deg"
    )
    s = (15.0 - WEDGE["L0"]) * math.sin(phi) + z_b * math.cos(phi)
    want = 2 * (s + 7.5 * math.tan(phi)) / 4.0
    assert abs(r.F_A - want) <= F_A_REL_TOL * want, (
        f"expected F_A = {want:.3f} N ± {F_A_REL_TOL:.0%} (hand calculation with friction), got {r.F_A:.3f} N"
    )
    assert abs(r.object_z - sim.gm.start_z) < Z_HELD_TOL, f"the box moved {1e3 * (r.object_z - sim.gm.start_z):.3f} mm"
    assert r.forces["F0"] == 0.0 and r.forces["FL2"] > 1.99, r.forces
    _assert_balanced(sim, r, "wedge held by friction")


@pytest.mark.parametrize("ratio, held", [(0.0, False), (0.5, False), (0.75, False), (1.5, True)])
def test_the_wedge_slips_below_the_friction_limit(ratio, held):
    """mu below tan(phi) = 0.136: the box slides up out of the wedge (until the fingertips catch its
    side); above: it stays where it started."""
    phi = _wedge_phi((_solved(_rigid(**WEDGE), "box", _rigid_numerics(0.0))[0].gm.start_z - 0.025) * 1e3)
    mu = ratio * math.tan(phi)
    sim, r = _solved(_rigid(**WEDGE), "box", _rigid_numerics(mu))
    assert r.feasible, r.reason
    moved = r.object_z - sim.gm.start_z
    if held:
        assert abs(moved) < Z_HELD_TOL, (
            f"mu = {mu:.3f} > tan(phi) = {math.tan(phi):.3f}: expected held, moved {1e3 * moved:.3f} mm"
        )
    else:
        assert moved > Z_SLIP_MIN, (
            f"mu = {mu:.3f} < tan(phi) = {math.tan(phi):.3f}: expected a slip up, moved {1e3 * moved:.3f} mm"
        )


@pytest.mark.parametrize(
    "name, obj", [("paper-fixed-best", "box"), ("paper-fixed-best", "cylinder"), ("paper-variable-best", "cylinder")]
)
def test_balance_and_repeatability_with_friction_on_paper_designs(name, obj):
    """Real designs at mu = 1: the reported state balances (friction forces included) and F_A is
    repeatable over the perturbed loading paths (spread reported, < 2 %)."""
    from gripperopt import PATH_SPREAD_MAX

    num = dataclasses.replace(default_config(), contact_friction=1.0)
    sim, r = _solved(preset(name), obj, num)
    assert r.feasible, r.reason
    assert 0.0 <= r.path_spread <= PATH_SPREAD_MAX, f"expected a spread in [0, 2 %], got {r.path_spread}"
    assert 0.0 <= r.path_force_spread <= 0.04, (
        f"expected the forces within 0.04 N over the paths, got {r.path_force_spread:.4f} N"
    )
    _assert_balanced(sim, r, f"{name} {obj}, mu = 1")
    f = r.forces
    for k in ("1", "2", "3"):
        assert abs(f[f"FL{k}"] - f[f"FR{k}"]) <= 0.01 * max(f[f"FL{k}"], 1e-3) + 1e-4, f


def test_friction_is_recorded_and_off_by_default(tmp_path):
    """Default physics: condim 1 everywhere, pyramidal cones (MuJoCo's default), the palm start; with
    the option, the object's pairs get condim 3 and mu, the mirror pairs stay frictionless."""
    m = compile_grasp_model(preset("paper-fixed-best"), "box").model
    assert set(m.pair_dim.tolist()) == {1} and m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    num = dataclasses.replace(default_config(), contact_friction=0.7)
    m = compile_grasp_model(preset("paper-fixed-best"), "box", numerics=num).model
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_PAIR, i) for i in range(m.npair)]
    for i, n in enumerate(names):
        want = 3 if n.startswith("object_") else 1
        assert m.pair_dim[i] == want, f"pair {n}: expected condim {want}, got {m.pair_dim[i]}"
        if want == 3:
            assert m.pair_friction[i][0] == 0.7 and m.pair_friction[i][1] == 0.7, m.pair_friction[i]
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.impratio == num.friction_impratio


def test_a_slipping_or_unsettled_grasp_is_a_failed_grasp_not_a_crash():
    """A grasp that never settles under friction (the default chattering rigid finger) is a result
    with a reason."""
    num = dataclasses.replace(
        default_config(), joint_armature=1e-2, contact_friction=0.5, object_start="pinch", settle_max_time=0.4
    )
    sim, r = _solved(_rigid(26.94, 0), "box", num)
    assert not r.feasible and r.reason.startswith("no settled state"), r.reason


def test_a_run_records_contact_friction_and_the_report_shows_it(tmp_path):
    import json
    import subprocess
    import sys

    import tomllib

    from gripperopt import SerialRunner, build_report, config_from_run, make_config, run_optimization

    run = tmp_path / "run"
    physics = {"contact_friction": 0.5, "object_start": "pinch"}
    run_optimization(
        make_config(mode="fixed", pop_size=4, n_gen=1, seed=2, physics=physics),
        run,
        runner=SerialRunner(),
        progress=False,
    )
    recorded = tomllib.loads((run / "config.toml").read_text())["physics"]
    assert recorded["contact_friction"] == 0.5 and recorded["object_start"] == "pinch", recorded
    assert config_from_run(run).numerics.contact_friction == 0.5
    md = build_report([run], tmp_path / "r", render=False, robustness_samples=0).md_path.read_text()
    for line in ("| physics: contact_friction | 0.5 |", "| physics: object_start | pinch |"):
        assert line in md, f"the report should show the run's physics: {line}"
    # evaluate --run reports the path spread of a grasp that reaches 2 N under friction
    f = tmp_path / "d.json"
    f.write_text(json.dumps(preset("paper-variable-best").to_dict()))
    p = subprocess.run(
        [sys.executable, "-m", "gripperopt", "evaluate", str(f), "--object", "cylinder", "--run", str(run), "--json"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    g = json.loads(p.stdout)["grasps"]["cylinder"]
    assert g["feasible"] and 0 <= g["path_spread"] < 0.02, g


# The rule's pick of a 60 x 30 fixed study at mu = 0.5 (seed 1) before the forces were part of the
# repeatability check: its box F_A agrees to 0.4 % over the three paths, its forces do not
# (FL2 0.72 to 0.88 N; σ 0.29 to 0.33 N).
PATH_DEPENDENT_SPLIT = {
    "mode": "fixed",
    "L0": 35.360874972,
    "L1": 7.165606768,
    "L2": 8.346773209,
    "L3": 5.848178636,
    "L4": 9.056013854,
    "L5": 5.791846446,
    "L6": 5.034804377,
    "R1": 3.280260475,
    "R2": 4.272735106,
    "R3": 3.614363737,
    "H1": -1.355421332,
    "H2": 1.974380448,
    "H3": 2.159685771,
    "S1": 0.001515738,
    "S2": 0.128515343,
    "S3": 0.073271542,
    "K1": -0.91920172,
    "K2": 0.847822718,
    "K3": 0.134559925,
    "theta": 36.759402244,
    "W": 15.0,
}


def test_forces_that_depend_on_the_loading_path_are_not_repeatable():
    from gripperopt import PATH_FORCE_SPREAD_MAX

    d = design_from_dict(PATH_DEPENDENT_SPLIT)
    num = dataclasses.replace(default_config(), contact_friction=0.5)
    sim, r = _solved(d, "box", num)
    assert not r.feasible and r.reason.startswith("the forces depend on the loading path"), r.reason
    assert r.path_spread < 0.02 and r.path_force_spread > PATH_FORCE_SPREAD_MAX * 2.0, (
        r.path_spread,
        r.path_force_spread,
    )


def test_a_pyramidal_cone_is_refused_by_name():
    """The normal force of a contact is read as its first constraint row, which is the normal force
    only under elliptic cones (a pyramidal cone's first row is one edge of the pyramid): a model
    with contact friction and a pyramidal cone is refused, naming the cone."""
    import mujoco

    import gripperopt

    num = gripperopt.default_config(contact_friction=0.5)
    gm = gripperopt.compile_grasp_model(gripperopt.preset("paper-fixed-best"), "box", numerics=num)
    assert gm.model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    gm.model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    with pytest.raises(ValueError, match="needs elliptic cones.*mjCONE_PYRAMIDAL"):
        gripperopt.GraspSimulator(gm, numerics=num)


def gripperopt_designs():
    """The first 12 shipped feasible designs, then the paper's four."""
    import gripperopt

    return gripperopt.feasible_designs()[:12] + [preset(p) for p in gripperopt.preset_names()]


def _normal_sum(sim) -> float:
    """|F| (force_norm "total") read apart from GraspSimulator.measure: the normal component of
    mj_contactForce over the object's contacts with the palm and the left phalanges (N)."""
    m, d, gm = sim.m, sim.d, sim.gm
    counted = {int(gm.palm_geom), *(int(g) for g in gm.phalanx_geoms[0])}
    f6 = np.zeros(6)
    total = 0.0
    for i in range(d.ncon):
        con = d.contact[i]
        pair = {int(con.geom[0]), int(con.geom[1])}
        if con.efc_address < 0 or int(gm.object_geom) not in pair or not (pair - {int(gm.object_geom)}) & counted:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        total += float(f6[0])
    return total


CREEP_HOLD_S = 1.0  # the hold of the creep check
CREEP_MAX = 5e-3  # |F| may move by 0.5 % of itself over it


@pytest.mark.parametrize("index, obj", [(4, "box"), (12, "box")])
def test_a_creeping_answer_is_not_settled_and_a_still_one_is(index, obj):
    """Shipped feasible design 4's box at mu = 1 reaches |F| = 2 N and then creeps; paper-fixed-best's
    box (the 13th design of this list: the 12 shipped ones, then the presets) does not. The hold is
    done here with mj_step from the answer at rest and |F| read with mj_contactForce; the check
    (check_unique) must refuse exactly the answer whose |F| moves by more than 0.5 % in 1 s."""
    designs = gripperopt_designs()
    num = dataclasses.replace(default_config(), contact_friction=1.0)
    sim, r = _solved(designs[index], obj, dataclasses.replace(num, check_unique=False))
    assert r.feasible, r.reason
    sim.d.qvel[:] = 0.0
    mujoco.mj_forward(sim.m, sim.d)
    before = _normal_sum(sim)
    assert before == pytest.approx(2.0, abs=2e-3), f"expected |F| = 2.000 +- 0.002 N at the answer, got {before:.4f} N"
    mujoco.mj_step(sim.m, sim.d, nstep=int(round(CREEP_HOLD_S / sim.m.opt.timestep)))
    mujoco.mj_forward(sim.m, sim.d)
    drift = abs(_normal_sum(sim) - before) / before
    _, checked = _solved(designs[index], obj, num)
    creeps = checked.reason.startswith("the grasp creeps")
    assert creeps == (drift > CREEP_MAX), f"|F| moved {100 * drift:.2f} % in 1 s; the check said: {checked.reason!r}"
    if creeps:
        assert f"{100 * drift:.2g} %" in checked.reason, checked.reason
    else:
        assert checked.feasible, checked.reason


# docs/model.md, "Contact friction", step 3: the repeatability check
PATH_FIRST_TENSIONS = (7.2, 8.8)  # N: the search again from the open hand, first tension 8 N x 0.9 and x 1.1
F_A_SPREAD_MAX = 0.02  # (max - min) / median of the three F_A
FORCE_SPREAD_MAX_N = 0.04  # N: each of F0, FL1..FL3 over the three paths (2 % of F_C = 2 N)


def test_the_repeatability_check_refuses_what_it_says(monkeypatch):
    """grasp_checks.path_spread against planted searches (fast_close.search replaced by one that
    answers by its first tension): the searches start at 7.2 and 8.8 N; F_A 50, 50, 51 N (a spread
    of exactly 2 %) and forces exactly 0.04 N apart pass (''); 51.01 N or FL2 0.041 N apart fail,
    naming what moved; FR1 (the right finger, not in F) 0.5 N apart does not count; a search that
    fails is named; the simulator's closest state is kept as it was before the searches."""
    import gripperopt

    check = gripperopt.grasp_checks
    num = dataclasses.replace(default_config(), contact_friction=0.5)
    sim = GraspSimulator(compile_grasp_model(preset("paper-fixed-best"), "box", numerics=num), numerics=num)
    sim.reset()
    mujoco.mj_forward(sim.m, sim.d)
    forces = np.array([0.5, 0.0, 1.5, 0.0, 0.0, 1.5, 0.0])
    found = dataclasses.replace(sim.measure(50.0), F_A=50.0, forces=forces, norm=2.0)
    closest = sim._best = dataclasses.replace(found, norm=1.5)
    starts: list[float] = []

    def plant(F_A: tuple[float, float] = (50.0, 50.0), dforce: dict | None = None, fail: str = ""):
        """F_A of the searches from 7.2 and 8.8 N; dforce: slot -> N added to that force from 8.8 N."""
        starts.clear()

        def search(sim_, start):
            starts.append(start)
            sim_._best = None  # a search keeps its own closest state
            if fail and len(starts) == 2:
                raise check._g._Failure(fail)
            f = forces.copy()
            for k, v in (dforce or {}).items():
                f[k] += v if len(starts) == 2 else 0.0
            return dataclasses.replace(found, F_A=F_A[len(starts) - 1], forces=f)

        monkeypatch.setattr(check.fast_close, "search", search)

    plant((50.0, 51.0))
    spread, force_spread, reason = check.path_spread(sim, found)
    assert reason == "" and spread == F_A_SPREAD_MAX and force_spread == 0.0, (spread, force_spread, reason)
    assert starts == pytest.approx(PATH_FIRST_TENSIONS, rel=1e-12), starts
    assert sim._best is closest, "the checks keep the search's closest state"
    plant((51.01, 50.0))
    spread, _, reason = check.path_spread(sim, found)
    assert reason == "F_A depends on the loading path: 50 to 51.01 N over 3 paths (spread 2 % > 2 %)", reason
    assert spread == pytest.approx(1.01 / 50.0, rel=1e-12), spread

    plant(dforce={1: FORCE_SPREAD_MAX_N})  # FL1 0 -> 0.04 N: exactly the limit apart
    assert check.path_spread(sim, found)[2] == "", "forces 0.04 N apart are within the limit"
    plant(dforce={2: 0.041})
    spread, force_spread, reason = check.path_spread(sim, found)
    assert reason.startswith("the forces depend on the loading path: FL2 from 1.5 to 1.54 N over 3 paths"), reason
    assert force_spread == pytest.approx(0.041, abs=1e-12) and spread == 0.0, (force_spread, spread)
    plant(dforce={4: 0.5})  # FR1: the right finger's, not one of F0, FL1..FL3
    assert check.path_spread(sim, found) == (0.0, 0.0, ""), "the right finger's forces are not compared"

    plant(fail="|F| never reaches 2 N: 1.2 N at F_A = 300 N")
    spread, force_spread, reason = check.path_spread(sim, found)
    assert math.isnan(spread) and math.isnan(force_spread), (spread, force_spread)
    assert reason == (
        "more than one outcome along the loading path: F_A = 50 N starting at 8 N, but starting at 8.8 N "
        "|F| never reaches 2 N: 1.2 N at F_A = 300 N"
    ), reason
    assert sim._best is closest, "a failed search leaves the closest state as it was"


def test_the_creep_check_starts_from_the_answer_and_leaves_it_there():
    """grasp_checks.creep on a search's answer (mu = 1): from wherever ``d`` is, the hold starts at the
    answer at rest (the same reason from the open hand as from the answer itself), ``d`` is left at
    the answer, and an answer that does not creep gives exactly ''."""
    import gripperopt

    check = gripperopt.grasp_checks
    num = dataclasses.replace(default_config(), contact_friction=1.0)
    designs = gripperopt_designs()
    got = {}
    for index in (4, 12):  # shipped 4's box creeps, paper-fixed-best's does not
        sim = GraspSimulator(compile_grasp_model(designs[index], "box", numerics=num), numerics=num)
        found = check.fast_close.search(sim, num.tension_start)
        at_answer = check.creep(sim, found)
        assert np.array_equal(sim.d.qpos, found.qpos) and not np.any(sim.d.qvel), "d is left at the answer"
        sim.reset()
        mujoco.mj_forward(sim.m, sim.d)
        assert check.creep(sim, found) == at_answer, "the hold starts at the answer, not where d was"
        got[index] = at_answer
    assert got[4].startswith("the grasp creeps: |F| = "), got[4]
    assert got[12] == "", f"expected exactly '' for a still answer, got {got[12]!r}"
