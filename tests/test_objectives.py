"""The objectives and constraints of an evaluation against their definitions (docs/model.md,
"Objectives and constraints"), recomputed from the grasp results it holds: f1, f2 = F_A(box),
F_A(cylinder); f3, f4 = the population std of (F0, FL1, FL2, FL3); g <= 0 satisfied, with
L_F = finger length - 120 mm (paper eq. 7), a contact constraint 0.4 N - F + 1 N per mm of gap,
the norm constraint ||F| - 2 N| - eps (eps = 0.002 N), bounds = largest excess over Table I as a
share of the range."""

import dataclasses

import numpy as np
import pytest

from gripperopt import bounds, default_config, design_from_dict, evaluate, finger_length_mm, parameters, preset

L_FINGER_MAX_MM = 120.0  # paper eq. (7)
F_MIN_N = 0.4  # paper eqs. (8)-(9)
F_C_N = 2.0  # the target |F|
EPS_N = 0.002  # Numerics.force_tol
GAP_N_PER_M = 1e3  # 1 N per mm of gap
EXACT = 1e-12  # N or mm: the same arithmetic on the same floats
CONTACTS = {"box": ("FL2", "FL3"), "cylinder": ("FL2", "FL3", "F0")}


@pytest.fixture(scope="module")
def fixed_best():
    return evaluate(preset("paper-fixed-best"))


def test_the_tolerance_is_the_documented_one():
    assert default_config().force_tol == EPS_N


def test_objectives_are_F_A_and_the_std_of_the_four_contact_forces(fixed_best):
    ev = fixed_best
    for f, o in (("f1", "box"), ("f2", "cylinder")):
        assert ev.objectives[f] == ev.grasps[o].F_A, (f, ev.objectives[f], ev.grasps[o].F_A)
    for f, o, doc in (("f3", "box", 0.552), ("f4", "cylinder", 0.512)):
        forces = [ev.grasps[o].forces[k] for k in ("F0", "FL1", "FL2", "FL3")]
        want = float(np.std(forces))  # population std (ddof 0)
        assert abs(ev.objectives[f] - want) <= EXACT, f"{f}: expected σ(F) = {want:.6f} N, got {ev.objectives[f]:.6f} N"
        assert abs(ev.objectives[f] - doc) <= 0.001, f"{f}: docs/model.md gives {doc} N, got {ev.objectives[f]:.4f} N"


def test_constraints_are_their_definitions(fixed_best):
    ev, d = fixed_best, preset("paper-fixed-best")
    con = ev.constraints
    want_lf = finger_length_mm(d) - L_FINGER_MAX_MM
    assert abs(con["L_F"] - want_lf) <= EXACT, f"L_F: expected {want_lf:.6f} mm, got {con['L_F']:.6f} mm"
    gaps_seen = 0
    for o, keys in CONTACTS.items():
        g = ev.grasps[o]
        assert g.feasible, g.reason
        for k in keys:
            gap = g.gaps.get(k, 0.0)
            gaps_seen += gap > 0
            want = F_MIN_N - g.forces[k] + GAP_N_PER_M * gap
            assert abs(con[f"{o}.{k}"] - want) <= EXACT, (
                f"{o}.{k}: expected 0.4 N - {g.forces[k]:.4f} N + 1 N/mm x {gap * 1e3:.4f} mm = {want:.6f}, "
                f"got {con[f'{o}.{k}']:.6f}"
            )
        want = abs(g.norm - F_C_N) - EPS_N
        assert abs(con[f"{o}.norm"] - want) <= EXACT, f"{o}.norm: expected {want:.6g} N, got {con[f'{o}.norm']:.6g} N"
        assert con[f"{o}.norm"] <= 0, f"{o}: |F| = {g.norm:.5f} N reached 2 N within eps, so the constraint holds"
    assert gaps_seen >= 1, "expected a surface off the object (the fixed best design leaves FL2 off the box)"
    assert con["bounds"] == 0.0
    fl2 = ev.grasps["box"].forces["FL2"]
    assert not ev.feasible and ev.reason.startswith(
        f"constraint box.FL2: the contact force FL2 is {fl2:.3f} N, below the minimum of {F_MIN_N:g} N"
    ), ev.reason


def test_the_bounds_constraint_is_the_largest_excess_as_a_share_of_the_range():
    d = preset("paper-fixed-best")
    lo, hi = bounds("fixed")
    names = [p.name for p in parameters("fixed")]
    i, j = names.index("L0"), names.index("R1")
    values = {**d.to_dict(), "L0": hi[i] + 0.25 * (hi[i] - lo[i]), "R1": lo[j] - 0.1 * (hi[j] - lo[j])}
    ev = evaluate(design_from_dict(values, check_bounds=False))
    assert abs(ev.constraints["bounds"] - 0.25) <= 1e-9, (
        f"expected bounds = 0.25 (L0 a quarter of its range above), got {ev.constraints['bounds']}"
    )
    assert not ev.feasible


def test_a_failed_grasp_has_no_objectives_and_its_violation_as_norm_constraint():
    ev = evaluate(preset("paper-variable-best"), numerics=dataclasses.replace(default_config(), tension_max=1.0))
    failed = [o for o, g in ev.grasps.items() if not g.feasible]
    assert failed, "expected a grasp that cannot reach 2 N with at most 1 N of tension"
    for o in failed:
        f_a, f_s = {"box": ("f1", "f3"), "cylinder": ("f2", "f4")}[o]
        assert np.isnan(ev.objectives[f_a]) and np.isnan(ev.objectives[f_s])
        assert ev.constraints[f"{o}.norm"] == ev.grasps[o].violation > 0
