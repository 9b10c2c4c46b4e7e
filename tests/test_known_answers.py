"""Behaviour tests with answers computed apart from the code under test (issue 34): the tendon's
turning at each joint from MuJoCo's own wrap points, the pinch start from the pads' geometry, the
coil under wind-up, both fingers' tendon lengths from MuJoCo's ``ten_length``, a checkpoint with each
stored item removed, a survival whose put-off check fails."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

import gripperopt as g

ANGLE_TOL_RAD = 1e-9  # the tendon's turning: the same path, two ways of adding it up
HEIGHT_TOL_M = 1e-12  # the pinch start: the same corners, by hand
LENGTH_TOL_MM = 1e-9
BOX_HALF_HEIGHT_M = 0.025  # the paper's box is 50 mm high (docs/model.md)
PALM_CLEARANCE_M = 1e-3  # docs/model.md: the pinch start's bottom at least 1 mm above the palm


def _posed(design, q, obj="box"):
    gm = g.compile_grasp_model(design, obj)
    sim = g.GraspSimulator(gm)
    for rows in gm.finger_qadr:
        sim.d.qpos[rows] = q
    mujoco.mj_forward(gm.model, sim.d)
    return gm, sim


def _turnings_by_arcs(m, d, tendon: int) -> np.ndarray:
    """Phi_1..3 (rad) of one tendon, actuator to fingertip: at each site the angle between the straight
    parts in and out; on each wrapped circle the arc between its two tangent points seen from its
    centre (geom_xpos), which is the turning of a string wrapped on it."""
    adr, num = int(d.ten_wrapadr[tendon]), int(d.ten_wrapnum[tendon])
    pts = d.wrap_xpos.reshape(-1, 3)[adr : adr + num][::-1][:, [0, 2]]
    obj = d.wrap_obj.reshape(-1)[adr : adr + num][::-1]
    # the straight parts' headings, the actuator's (straight up into the exit) first
    heading = [math.pi / 2]
    turn_at = {}  # index of a point -> turning there
    k = 0
    while k < len(pts) - 1:
        if obj[k] >= 0 and obj[k + 1] == obj[k]:  # an arc on circle obj[k]
            c = d.geom_xpos[obj[k]][[0, 2]]
            a0, a1 = (math.atan2(*(pts[j] - c)[::-1]) for j in (k, k + 1))
            turn_at[k + 0.5] = abs((a1 - a0 + math.pi) % (2 * math.pi) - math.pi)
            k += 1
            continue
        v = pts[k + 1] - pts[k]
        h = math.atan2(v[1], v[0])
        if obj[k] < 0:  # a site: the tendon turns there from the last heading to this one
            turn_at[k] = abs((h - heading[-1] + math.pi) % (2 * math.pi) - math.pi)
        heading.append(h)
        k += 1
    sites = [i for i in range(len(pts)) if obj[i] < 0]  # exit, p1a, p1b, p2a, p2b, p3a, p3b
    cum = lambda upto: sum(t for i, t in turn_at.items() if i <= upto)  # noqa: E731
    # the part crossing joint 1 leaves circle 1 (just before p1a); joint 2's leaves p1b; joint 3's leaves p2b
    return np.array([cum(sites[1] - 0.5), cum(sites[2]), cum(sites[4])])


@pytest.mark.parametrize("name", ["paper-fixed-best", "paper-variable-best"])
def test_tendon_turning_at_each_joint_from_the_wrap_points(name):
    design = g.preset(name)
    layout = g.geometry.finger_layout(g.to_si(design, None))
    for frac in (0.0, 0.3, 0.7):
        q = [frac * qm for qm in layout.q_max]
        gm, sim = _posed(design, q)
        for side in (0, 1):
            want = _turnings_by_arcs(gm.model, sim.d, int(gm.tendons[side]))
            got = sim.tendon_turns(side)
            assert np.all(np.abs(got - want) <= ANGLE_TOL_RAD), (
                f"{name} at {frac} q_max, side {side}: expected Phi = {want} rad, got {got} rad"
            )
        if frac > 0:
            assert np.all(np.diff(want) > 0), f"the turning grows toward the fingertip at {frac} q_max: {want}"
            # the capstan law on each part: tension F_A e^(-mu Phi_j)
            num = dataclasses.replace(g.default_config(), tendon_friction=0.2)
            sim_f = g.GraspSimulator(gm, numerics=num, data=sim.d)
            t = sim_f.segment_tensions(10.0)
            assert np.allclose(t[1], 10.0 * np.exp(-0.2 * want), rtol=1e-12, atol=0), (t[1], want)


def test_each_fingers_tendon_turns_and_tensions_are_its_own():
    """The two fingers posed apart (left at 0.2 q_max, right at 0.8 q_max): each side's Phi_j from
    its own tendon's wrap points, and each row of segment_tensions F_A e^(-mu Phi_j) with its own
    side's Phi (the turnings differ between the sides by more than the tolerance)."""
    design = g.preset("paper-variable-best")
    layout = g.geometry.finger_layout(g.to_si(design, None))
    gm = g.compile_grasp_model(design, "box")
    num = dataclasses.replace(g.default_config(), tendon_friction=0.2)
    sim = g.GraspSimulator(gm, numerics=num)
    for rows, frac in zip(gm.finger_qadr, (0.2, 0.8)):
        sim.d.qpos[rows] = [frac * qm for qm in layout.q_max]
    mujoco.mj_forward(gm.model, sim.d)
    want = [_turnings_by_arcs(gm.model, sim.d, int(gm.tendons[side])) for side in (0, 1)]
    assert np.all(np.abs(want[1] - want[0]) > 1e3 * ANGLE_TOL_RAD), f"the poses should differ: {want}"
    t = sim.segment_tensions(10.0)
    for side in (0, 1):
        got = sim.tendon_turns(side)
        assert np.all(np.abs(got - want[side]) <= ANGLE_TOL_RAD), f"side {side}: expected Phi = {want[side]}, got {got}"
        assert np.allclose(t[side], 10.0 * np.exp(-0.2 * want[side]), rtol=1e-12, atol=0), (side, t, want)


def test_the_pinch_start_is_phalanx_3s_inner_face_for_the_pinch_grasp_only():
    """object_start = "pinch": the box starts with its centre at the middle of phalanx 3's inner face
    in the open hand (by hand: joint 1 at (L0, 0), each joint L_{2i-1} + 2 L_{2i} + L_{2i+1} along the
    finger and H_i - H_{i+1} across it, the finger tilted theta outward; the face at n = H3 + W/2,
    its middle at u = L5 + L6); the cylinder (enveloping) starts where it does with the palm start."""
    design = g.preset("paper-fixed-best")
    v = {k: design[k] * 1e-3 for k in ("L0", "L1", "L2", "L3", "L4", "L5", "L6", "H1", "H2", "H3", "W")}
    th = math.radians(design["theta"])
    u_dir, n_dir = (math.sin(th), math.cos(th)), (-math.cos(th), math.sin(th))
    along = (v["L1"] + 2 * v["L2"] + v["L3"]) + (v["L3"] + 2 * v["L4"] + v["L5"])
    across = (v["H1"] - v["H2"]) + (v["H2"] - v["H3"])
    u, n = along + v["L5"] + v["L6"], across + v["H3"] + v["W"] / 2
    pad_z = u * u_dir[1] + n * n_dir[1]
    pinch = dataclasses.replace(g.default_config(), object_start="pinch")
    box = g.compile_grasp_model(design, "box", numerics=pinch)
    expected = max(pad_z, BOX_HALF_HEIGHT_M + PALM_CLEARANCE_M)
    assert abs(box.start_z - expected) <= HEIGHT_TOL_M, (
        f"expected the box at {expected * 1e3:.4f} mm, got {box.start_z * 1e3:.4f} mm"
    )
    cyl_pinch = g.compile_grasp_model(design, "cylinder", numerics=pinch).start_z
    cyl_palm = g.compile_grasp_model(design, "cylinder").start_z
    assert cyl_pinch == cyl_palm, f"the pinch start moved the enveloping grasp: {cyl_pinch} vs {cyl_palm} m"
    assert g.compile_grasp_model(design, "box").start_z < box.start_z  # and the palm start is lower


def test_a_chosen_spring_keeps_its_bore_under_wind_up():
    """A torsion spring winding up by theta has n + theta / 2 pi turns round the same wire length, so
    its mean diameter shrinks to D n / (n + theta / 2 pi) (Shigley, eq. 10-47); the chosen spring's
    inside diameter then still clears the pin's bore. At the same stiffness a larger angle needs a
    spring with more room (a larger coil or fewer turns)."""
    bore = 2.3
    chosen = 0
    for S in np.geomspace(1e-4, 1.0, 25):
        for theta in (0.5, 1.5, 2.5):
            for R in (2.6, 3.0, 3.5, 4.0, 5.0):
                sp, flags, _ = g.choose_spring(float(S), theta, R, bore, 10.0)
                if sp is None:
                    continue
                chosen += 1
                inside = sp.coil_mm * sp.coils / (sp.coils + theta / (2 * math.pi)) - sp.wire_mm
                assert inside >= bore - 1e-9, (
                    f"S = {S:.4g}, theta = {theta}, R = {R}: wound-up inside diameter {inside:.3f} mm < bore {bore} mm"
                )
                assert sp.outer_mm <= 2 * R + 1e-9
                k = g.torsion_rate(sp.wire_mm * 1e-3, sp.coil_mm * 1e-3, sp.coils)
                assert abs(k - sp.rate) <= 1e-12 * k
    assert chosen > 100, chosen


def test_both_fingers_tendon_lengths_are_mujocos_at_the_settled_grasp():
    design = g.preset("paper-fixed-best")
    grasps = {o: g.grasp(design, o) for o in ("box", "cylinder")}
    lengths = g.fab_bom.tendon_lengths(design, grasps)
    for o, res in grasps.items():
        gm, sim = _posed(design, res.q[1], o)
        for side, q in enumerate(res.q):  # each finger at its own settled angles
            for i, row in enumerate(gm.finger_qadr[side]):
                sim.d.qpos[row] = q[i]
        mujoco.mj_forward(gm.model, sim.d)
        left, right = (float(sim.d.ten_length[t]) * 1e3 for t in gm.tendons)
        assert abs(right - lengths[o]) <= LENGTH_TOL_MM, (
            f"{o}: expected the right tendon {right:.6f} mm, BOM {lengths[o]:.6f}"
        )
        assert abs(left - right) <= 1e-6, f"{o}: the fingers' tendons differ, {left:.6f} vs {right:.6f} mm"
    gm, sim = _posed(design, (0.0, 0.0, 0.0))
    assert abs(float(sim.d.ten_length[gm.tendons[1]]) * 1e3 - lengths["rest"]) <= LENGTH_TOL_MM


def test_a_checkpoint_lacking_any_item_it_was_written_with_is_refused(tmp_path):
    """Every array and every meta entry a checkpoint is written with, removed in turn: the run
    refuses it in one line naming what is missing (none of them is optional)."""
    import io
    import json

    run = g.run_optimization(
        g.make_config(mode="fixed", pop_size=6, n_gen=1, seed=2),
        tmp_path / "r",
        runner=g.SerialRunner(),
        progress=False,
    )
    path = run / g.store.CHECKPOINT
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("meta")))
    assert g.store.read_checkpoint(run) is not None
    names = [("array", k) for k in arrays] + [("meta", k) for k in meta]
    assert len(names) >= 20, names
    for kind, key in names:
        a = {k: v for k, v in arrays.items() if not (kind == "array" and k == key)}
        m = {k: v for k, v in meta.items() if not (kind == "meta" and k == key)}
        buf = io.BytesIO()
        np.savez(buf, meta=np.array(json.dumps(m)), **a)
        path.write_bytes(buf.getvalue())
        with pytest.raises(g.RunError) as e:
            g.store.read_checkpoint(run)
        msg = str(e.value)
        assert "\n" not in msg and key in msg and "lacks" in msg, (kind, key, msg)


def test_a_survivor_whose_put_off_check_fails_is_chosen_again():
    """CheckSurvivors: the inner survival keeps the 2 best by f; a pending survivor's check makes it
    infeasible (the problem's check_members changes its F); the survival then chooses again, from the
    corrected population, and keeps the next best instead."""
    from pymoo.core.population import Population

    class Inner:
        def do(self, problem, pop, *args, n_survive=2, **kwargs):
            order = np.argsort([ind.get("F")[0] for ind in pop], kind="stable")
            return pop[order[:n_survive]]

    class Problem:
        calls = 0

        def check_members(self, members, generation=-1):
            Problem.calls += 1
            changed = 0
            for ind in members:
                row = ind.get("row")
                row.pop(g.problem.PENDING)
                if row["fails"]:
                    ind.set("F", np.array([1e4]))
                    changed += 1
            return changed

    pop = Population.new(X=np.zeros((4, 1)), F=np.array([[1.0], [2.0], [3.0], [4.0]]))
    for i, ind in enumerate(pop):
        ind.set("row", {g.problem.PENDING: ("fixed", {}), "fails": i == 0, "i": i})
    survivors = g.deferred_checks.CheckSurvivors(Inner()).do(Problem(), pop, n_survive=2)
    kept = sorted(ind.get("row")["i"] for ind in survivors)
    assert kept == [1, 2], f"expected members 1 and 2 after member 0's check failed, kept {kept}"
    assert Problem.calls == 2, Problem.calls  # once for 0 and 1, once for 2 (1 was checked already)
    assert all(g.problem.PENDING not in ind.get("row") for ind in survivors)


def test_the_drift_warnings_compare_the_facts_that_move_the_bits():
    """machine_drift: another architecture, SIMD class or C library is a line naming it; another CPU
    model of the same class is not (the same bits). version_drift: every watched package (mujoco, pymoo,
    numpy) that differs is named, gripperopt itself is not watched; nothing recorded: no line."""
    v = g.versions
    here = v.machine_info()
    assert v.machine_drift(dict(here)) == ""
    assert v.machine_drift({**here, "cpu": "Some Other CPU"}) == ""
    for key, other in (("arch", "aarch64"), ("simd", "sse" if here["simd"] != "sse" else "avx2"), ("libc", "musl 1.2")):
        line = v.machine_drift({**here, key: other})
        assert f"{key} {other}" in line and f"{key} {here[key]}" in line and "\n" not in line, (key, line)
    assert v.machine_drift(None) == "" and v.machine_drift({}) == ""
    now = v.package_versions()
    assert v.version_drift(dict(now)) == ""
    for pkg in ("mujoco", "pymoo", "numpy"):
        line = v.version_drift({**now, pkg: "0.0.1"})
        assert f"{pkg} 0.0.1" in line and f"{pkg} {now[pkg]}" in line, (pkg, line)
    assert v.version_drift({**now, "gripperopt": "0.0.0"}) == ""  # the package's own version moves no bits by itself
    both = v.version_drift({**now, "mujoco": "1", "numpy": "2"})
    assert "mujoco 1" in both and "numpy 2" in both


def test_an_extended_run_reads_back_every_setting_but_its_length(tmp_path):
    """extend rewrites config.toml with the new n_gen; every other setting a run has (its algorithm,
    physics, the robust and buildable options, its task) reads back as before."""
    cfg = g.make_config(
        mode="fixed",
        preset="quick",
        pop_size=6,
        n_gen=1,
        seed=4,
        physics={"tendon_friction": 0.05},
        robustness={"samples": 2},
        fabrication={"buildable": True, "min_wall_mm": 1.0},
    )
    run = g.run_optimization(cfg, tmp_path / "r", runner=g.SerialRunner(), progress=False)
    before = g.optimize.config_from_run(run)
    g.extend(run, 3)
    after = g.optimize.config_from_run(run)
    assert after.n_gen == 3 and before.n_gen == 1
    assert dataclasses.replace(after.algorithm, n_gen=1) == before.algorithm
    assert (after.physics, after.robust, after.task, after.seed, after.preset) == (
        before.physics,
        before.robust,
        before.task,
        before.seed,
        before.preset,
    )
    assert after.task.build == g.BuildRule(g.FabSettings(min_wall_mm=1.0))
    assert g.open_run(run).n_gen == 3 and not g.open_run(run).finished


def test_the_friction_repeatability_limits_decide_as_they_say():
    """With contact friction (mu = 0.5) a grasp is repeated from perturbed first tensions: it holds
    iff F_A spreads by at most 2 % over the paths and each contact force by at most 2 % of F_C; the
    reason names the first limit passed. Shipped designs 14 (cylinder holds, 0.4 %), 38 (box: F_A
    2.09 %, just over) and 27 (box: F_A 0.08 %, forces 0.044 N apart, just over 0.04) straddle them
    (24's box and 48's cylinder did until their answers were found to creep by 0.58 and 0.54 % in 1 s)."""
    num = dataclasses.replace(g.default_config(), contact_friction=0.5)
    designs = g.feasible_designs()
    seen = set()
    for i, o in ((14, "cylinder"), (38, "box"), (27, "box")):
        r = g.grasp(designs[i], o, numerics=num)
        assert math.isfinite(r.path_spread), (i, o, r.reason)
        fa_ok, f_ok = r.path_spread <= 0.02, r.path_force_spread <= 0.02 * 2.0
        assert r.feasible == (fa_ok and f_ok), (i, o, r.path_spread, r.path_force_spread, r.reason)
        if not fa_ok:
            assert r.reason.startswith("F_A depends on the loading path"), r.reason
        elif not f_ok:
            assert r.reason.startswith("the forces depend on the loading path"), r.reason
        seen.add((fa_ok, f_ok))
    assert seen == {(True, True), (False, False), (True, False)}, seen
