"""Designs that can be built as simulated (issue 32): the printed parts' material against the
grasped objects at the settled grasps, the springs against the catalogue, as the optimiser's
constraints (--buildable) and as `fabricate --check`."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

import gripperopt as g

CLI = [sys.executable, "-m", "gripperopt"]
DEPTH_TOL_MM = 0.05  # the sampled outline's depth vs a hand computation (outline.py: <= ~0.03 mm short)
RATE_REL = 1e-4  # a catalogue rate vs the handbook formula computed here


def buildable_task():
    return dataclasses.replace(g.paper_task(), build=g.BuildRule())


def test_a_joint_boss_in_the_box_fails_with_its_depth_computed_apart():
    """paper-variable-best's box rests on the palm over joint 1 (L0 = the box's half width, 15 mm):
    the palm's wrap disc (radius R1 - half the tendon, centred on joint 1) sits on the box's bottom
    corner. Its depth into the box, by hand: the disc's radius less the signed distance from its
    centre to the box's section."""
    design = g.preset("paper-variable-best")
    task = buildable_task()
    ev = g.evaluate(design, task=task)
    box = ev.grasps["box"]
    st = g.FabSettings()
    r = design["R1"] - st.tendon_diameter_mm / 2
    hx, hz = 15.0, 25.0  # the 30 x 50 mm box
    cx, cz = design["L0"], 0.0 - box.object_z * 1e3  # joint 1 in the box's frame
    dx, dz = abs(cx) - hx, abs(cz) - hz
    sd = math.hypot(max(dx, 0), max(dz, 0)) + min(max(dx, dz), 0.0)
    expected = r - sd
    got = g.buildable.intrusions(design, task, ev.grasps, st)["box"]["palm"]
    assert abs(got - expected) <= DEPTH_TOL_MM, (
        f"expected the palm's disc {expected:.3f} ± {DEPTH_TOL_MM} mm deep, got {got:.3f} mm"
    )
    assert ev.constraints["build.parts"] >= expected - g.buildable.OBJECT_SHRINK - DEPTH_TOL_MM
    assert not ev.feasible
    texts = [p.text for p in g.buildable_problems(design, task, ev.grasps, st)]
    assert any(t.startswith("box: palm reaches") for t in texts), texts


def test_the_2d_outline_agrees_with_the_cad_parts():
    """The optimiser's check (the outline's discs, no CAD) and the CAD parts' common volume with the
    object (shrunk by the same 0.2 mm) find the same parts inside, at the settled grasps."""
    pytest.importorskip("build123d", reason="the fab extra (build123d) is not installed")
    task = g.paper_task()
    st = g.FabSettings()
    for name in ("paper-variable-best", "paper-fixed-best"):
        design = g.preset(name)
        grasps = {gr.name: g.grasp(design, gr) for gr in task.grasps}
        parts = g.build_parts(design, st)
        flat = g.buildable.intrusions(design, task, grasps, st)
        for gr in task.grasps:
            res = grasps[gr.name]
            if not res.feasible:
                continue
            cad = g.fab_parts.object_interference(parts, gr.object, res.q[1], res.object_z)
            assert {k.removeprefix("R_") for k in cad} == set(flat.get(gr.name, {})), (name, gr.name, cad, flat)


def test_a_stiffness_no_spring_can_give_fails_and_the_limit_is_the_handbook_one():
    """The stiffest catalogue spring on R = 4.9 mm around the 2.3 mm bore, by hand: wire 1.2 mm
    (the thickest), mean coil D = max(bore + d, 4 d) = 4.8 mm, 1.5 coils: k = E d^4 / (64 D n)."""
    E, d, D, n = 207e9, 1.2e-3, 4.8e-3, 1.5
    k_max = E * d**4 / (64 * D * n)
    lo, hi = g.springs.rate_range(4.9, 2.3)
    assert abs(hi - k_max) / k_max < RATE_REL, f"expected the stiffest {k_max:.5f} N·m/rad, got {hi:.5f}"
    fixed = g.preset("paper-fixed-best")
    stiff = fixed.with_values(R3=4.9, S3=1.2 * k_max)
    task = buildable_task()
    ev = g.evaluate(stiff, task=task)
    assert ev.constraints["build.springs"] > 0.15, ev.constraints
    rows = g.buildable.spring_rows(stiff, task, ev.grasps, g.FabSettings())
    assert [r.flags for r in rows if r.joint == 3] == [("too-stiff",)]
    # half as stiff is inside the range, but joint 3 turns ~73 degrees in the cylinder: the spring that
    # gives it is over its stress limit there (the moment S q over the wire's section)
    half = fixed.with_values(R3=4.9, S3=0.5 * k_max)
    ev_half = g.evaluate(half, task=task)
    row = next(r for r in g.buildable.spring_rows(half, task, ev_half.grasps, g.FabSettings()) if r.joint == 3)
    assert row.flags == ("stress",) and row.angle_deg > 60, row
    assert ev_half.constraints["build.springs"] > 0
    assert g.evaluate(fixed, task=task).constraints["build.springs"] <= 0  # the paper's fixed best has its springs


def test_a_variable_joint_is_a_base_spring_and_a_lock_spring():
    design = g.preset("paper-variable-best").with_values(SE1=0.1, SE2=0.2, SE3=0.3, SP1=0.3, SP2=0.2, SP3=0.1)
    task = g.paper_task()
    grasps = {gr.name: g.grasp(design, gr) for gr in task.grasps}
    rows = g.buildable.spring_rows(design, task, grasps, g.FabSettings())
    got = [(r.joint, r.stiffness_set, round(r.S, 12)) for r in rows]
    assert got == [(1, "base", 0.1), (1, "lock SP", 0.2), (2, "base", 0.2), (3, "base", 0.1), (3, "lock SE", 0.2)], got
    # base + lock is each set's stiffness; the lock spring deflects only in its set's grasps
    lock = next(r for r in rows if r.joint == 1 and r.stiffness_set == "lock SP")
    assert lock.grasp == "box" and math.isclose(lock.angle_deg, math.degrees(abs(grasps["box"].q[1][0])))
    base = next(r for r in rows if r.joint == 1 and r.stiffness_set == "base")
    assert math.isclose(base.angle_deg, max(math.degrees(abs(grasps[n].q[1][0])) for n in task.names))


def test_an_optimisation_with_buildable_keeps_it_and_its_feasible_rows_meet_it(tmp_path):
    cfg = g.make_config(mode="fixed", pop_size=8, n_gen=2, seed=3, fabrication={"buildable": True, "min_wall_mm": 1.0})
    run = g.run_optimization(cfg, tmp_path / "run", runner=g.SerialRunner(), progress=False)
    text = (run / "config.toml").read_text()
    assert "[fabrication]" in text and "buildable = true" in text and "min_wall_mm = 1.0" in text
    again = g.optimize.config_from_run(run)
    assert again.task.build == g.BuildRule(g.FabSettings(min_wall_mm=1.0))
    r = g.read_run(run)
    pop = r.last_population()
    for c in ("g_build_parts", "g_build_springs"):
        assert c in pop
        assert np.all(np.asarray(pop[c])[np.asarray(pop["feasible"], bool)] <= 0)
    # without it, config.toml and the record are as before the option
    plain = g.run_optimization(
        g.make_config(mode="fixed", pop_size=8, n_gen=1, seed=3),
        tmp_path / "plain",
        runner=g.SerialRunner(),
        progress=False,
    )
    assert "fabrication" not in (plain / "config.toml").read_text()
    assert "g_build_parts" not in g.read_run(plain).last_population()


@pytest.mark.parametrize(
    "table, words",
    [
        ({"buildable": "yes"}, ["buildable = 'yes'", "true or false"]),
        ({"buildable": True, "pin_diameter": 2.0}, ["pin_diameter is not a setting", "allowed: buildable"]),
        ({"buildable": True, "min_wall_mm": 9.0}, ["min_wall_mm = 9.0", "[0.4, 4]"]),
    ],
)
def test_a_bad_fabrication_table_is_one_line(table, words):
    with pytest.raises(g.ConfigError) as e:
        g.make_config(mode="fixed", fabrication=table)
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def run_cli(*args):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=300)


def test_fabricate_check_exits_1_with_a_line_per_problem_and_0_when_buildable(tmp_path):
    pytest.importorskip("build123d", reason="the fab extra (build123d) is not installed")
    bad = run_cli("fabricate", "--design-name", "paper-variable-best", "--check")
    lines = bad.stdout.strip().splitlines()
    assert bad.returncode == 1, bad
    assert any(ln.startswith("box: palm reaches") for ln in lines) and any("too-stiff" in ln for ln in lines), lines
    good = run_cli("fabricate", "--design-name", "paper-fixed-best", "--check")
    assert good.returncode == 0 and good.stdout.startswith("buildable"), good
    both = run_cli("fabricate", "--design-name", "paper-fixed-best", "--check", "-o", str(tmp_path / "x"))
    assert both.returncode == 2 and "--check" in both.stderr and not (tmp_path / "x").exists(), both
    assert "Traceback" not in bad.stderr + good.stderr + both.stderr
