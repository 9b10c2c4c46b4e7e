"""The object's weight (numerics.object_weight, docs/model.md "The object's weight"): off by
default (model-conventions.md: gravity off), a [physics] setting a run may choose, carried by
the contacts in both closes."""

import math

import pytest

import gripperopt

# N: the force search's tolerance on |F| (numerics.force_tol is 2 mN); the palm's share of a
# weight is read at the reported state, so it is known to about that.
BALANCE_TOL = 2e-3
WEIGHT = 0.1  # N, about half the paper's 20 g objects
HOLD_DOWN = 1e-4  # N: docs/model.md's hold-down of the weightless slow close (loading_path.HOLD_DOWN)


def test_no_weight_is_the_default():
    assert gripperopt.default_config().object_weight == 0.0
    assert gripperopt.run_numerics(None).object_weight == 0.0


@pytest.mark.parametrize("closing", ["fast", "slow"])
def test_the_palm_carries_a_boxs_weight_in_a_pinch(closing):
    """paper-variable-best pinches the box between the second phalanges, whose faces are vertical:
    their normal forces are horizontal, so the palm carries the whole weight (F0 = W), known apart
    from the simulator by the box's vertical balance; without a weight F0 = 0."""
    d = gripperopt.preset("paper-variable-best")
    for weight in (0.0, WEIGHT):
        num = gripperopt.default_config(closing=closing, object_weight=weight)
        g = gripperopt.evaluate(d, numerics=num).grasps["box"]
        assert g.feasible, g.reason
        F0 = g.force_vector[0]
        assert math.isclose(F0, weight, abs_tol=BALANCE_TOL), (
            f"{closing} close, weight {weight:g} N: expected F0 = {weight:g} ± {BALANCE_TOL:g} N, got {F0:.4g} N"
        )
        assert abs(sum(g.force_vector) - 2.0) < num.force_tol, f"|F| = {sum(g.force_vector):.4f} N, expected 2 N"


@pytest.mark.parametrize("bad", [-0.1, 2.0, math.nan])
def test_a_weight_out_of_range_is_refused_in_one_line(bad):
    with pytest.raises(ValueError) as e:
        gripperopt.default_config(object_weight=bad)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"object_weight = {bad!r} is not allowed"), msg
    assert "[0, 1] N" in msg, msg


def test_the_exported_mjcf_carries_the_weight_on_the_object_alone(tmp_path):
    """export-mjcf writes the weight as the model's gravity with every other body compensated, so
    the viewer simulates what the run did: the object's gravity force is W, the hand's none."""
    import mujoco
    import numpy as np

    d = gripperopt.preset("paper-fixed-best")
    path = gripperopt.export_mjcf(
        d, "box", tmp_path / "box.xml", numerics=gripperopt.default_config(object_weight=WEIGHT)
    )
    m = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object_z")
    dof = m.jnt_dofadr[obj]
    weight = float(data.qfrc_bias[dof] - data.qfrc_passive[dof])
    assert math.isclose(weight, WEIGHT, rel_tol=1e-9), f"expected the object's weight {WEIGHT} N, got {weight:.6g} N"
    hand = np.delete(data.qfrc_bias - data.qfrc_passive, dof)
    assert np.max(np.abs(hand)) < 1e-12, (
        f"the hand must stay weightless: gravity torques up to {np.max(np.abs(hand)):.3g} N·m"
    )
    plain = mujoco.MjModel.from_xml_path(str(gripperopt.export_mjcf(d, "box", tmp_path / "plain.xml")))
    assert not np.any(plain.opt.gravity), f"no weight: gravity off, got {plain.opt.gravity}"


def test_a_weight_as_small_as_the_hold_down_is_the_weightless_slow_close():
    """Without a weight the slow close holds the object down by 0.1 mN (docs/model.md); a weight of
    that size, carried by the model's gravity instead, must give the same close: shipped feasible
    designs 2 (its cylinder rides on the fingertips before the palm takes it) and 3 (its cylinder
    is never held), F_A within 0.5 % or the same failure."""
    designs = gripperopt.feasible_designs()[2:4]
    for i, d in enumerate(designs, start=2):
        plain, heavy = (
            gripperopt.evaluate(d, numerics=gripperopt.default_config(closing="slow", object_weight=w)).grasps
            for w in (0.0, HOLD_DOWN)
        )
        for name, g in plain.items():
            h = heavy[name]
            assert g.feasible == h.feasible, f"shipped {i} {name}: {g.reason!r} without a weight, {h.reason!r} with it"
            if g.feasible:
                assert math.isclose(g.F_A, h.F_A, rel_tol=5e-3), (
                    f"shipped {i} {name}: expected F_A = {g.F_A:.4g} N ± 0.5 %, got {h.F_A:.4g} N"
                )
            else:
                assert g.reason.split(":")[0] == h.reason.split(":")[0], (g.reason, h.reason)


def test_a_study_takes_its_physics_from_the_command_line(tmp_path):
    """study --physics KEY=VALUE: recorded in each run's config.toml and named in the report; a bad
    key, value or form is one line naming --physics (exit 2), and a resume that asks for another
    weight is refused."""
    import subprocess
    import sys
    import tomllib

    cli = [sys.executable, "-m", "gripperopt", "study", "--out", str(tmp_path / "s"), "--pop", "4", "--gens", "1"]
    r = subprocess.run(
        cli + ["--physics", "object_weight=0.196", "--no-render", "--quiet"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    for mode in ("fixed", "variable"):
        physics = tomllib.loads((tmp_path / "s" / mode / "config.toml").read_text())["physics"]
        assert physics["object_weight"] == 0.196 and physics["closing"] == "fast", physics
    assert (
        "| physics: object_weight | 0.196 N on the object along -z |"
        in (tmp_path / "s" / "report" / "report.md").read_text()
    )
    for args, msg in (
        (["object_weight=5"], "--physics (object_weight) = 5 is not allowed; it must be a weight in [0, 1] N"),
        (["weight=5"], "--physics: physics.weight is not a known setting; allowed: force_norm,"),
        (["weight"], "--physics 'weight' is not KEY=VALUE"),
    ):
        bad = [sys.executable, "-m", "gripperopt", "study", "--out", str(tmp_path / "b"), "--physics", *args]
        r = subprocess.run(bad, capture_output=True, text=True)
        assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    r = subprocess.run(cli + ["--physics", "object_weight=0.1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 2 and "--physics object_weight=0.1 differs from the run" in r.stderr, r.stderr
    assert "which has object_weight=0.196;" in r.stderr, r.stderr
