"""The spring sheet's catalogue search, fits and rows (fab/springs.py) against answers computed here
from the handbook rules docs/fabrication.md states (issue 34: the mutation score's survivors): a
plain search of the catalogue, one spring at a time, the violations and the sheet's columns by hand.
No simulation: the grasps' angles are given."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import gripperopt as g

springs = g.springs

# the handbook's numbers (docs/fabrication.md, "The spring sheet"), written here apart from the module's
E_PA = 207e9  # music wire, ASTM A228
SUT_A_MPA, SUT_M = 2211.0, 0.145  # S_ut = 2211 MPa mm^0.145 / d^0.145 (Shigley Table 10-4)
BENDING_SHARE = 0.78  # of S_ut, a torsion spring in bending (Shigley Table 10-6)
N_MIN, N_STEP = 1.5, 0.25  # active coils, to a quarter turn
C_MIN, C_MAX = 4.0, 20.0  # spring index D / d
BODY_MAX_MM = 7.5  # (n + 1) d
RATE_TOL = 0.02  # a spring within 2 % of S realises it
COILS_PER_WIRE = 25  # coil diameters tried per wire, evenly from the bore's to the joint circle's
LEG_EXTRA_MM = 3.0  # the legs reach 3 mm past the next part's near end
REL = 1e-12  # the same formula, evaluated here and in the module


def wahl(C: float) -> float:
    return (4 * C * C - C - 1) / (4 * C * (C - 1))


def limit_mpa(d_mm: float) -> float:
    return BENDING_SHARE * SUT_A_MPA / d_mm**SUT_M


def rate(d_mm: float, D_mm: float, n: float) -> float:
    return E_PA * (d_mm * 1e-3) ** 4 / (64 * (D_mm * 1e-3) * n)


def search(S: float, theta: float, R: float, bore: float):
    """The catalogue spring for S (N·m/rad) at theta (rad) on a joint of radius R (mm), one candidate
    at a time: (d, D, n, key) of the least key (rate off by more than 2 %, then stress / limit and
    the rate's error; when every spring is off, the error first: the nearest rate), the first of
    equals in catalogue order; None when none fits."""
    best = None
    for d in springs.WIRE_MM:
        for D in np.linspace(bore + d, 2 * R - d, COILS_PER_WIRE).tolist():
            if 2 * R - d < bore + d or not C_MIN <= D / d <= C_MAX:
                continue
            n = max(N_STEP, round(rate(d, D, 1.0) / S / N_STEP) * N_STEP)  # the quarter turn nearest S
            if n < N_MIN or (n + 1) * d > BODY_MAX_MM:
                continue
            if D * n / (n + theta / (2 * math.pi)) - d < bore:  # wound up by theta: the bore must still fit
                continue
            k = rate(d, D, n)
            err = abs(k - S) / S
            stress = wahl(D / d) * 32 * k * theta / (math.pi * (d * 1e-3) ** 3) / 1e6
            off, ratio = err > RATE_TOL, stress / limit_mpa(d)
            key = (off, err, ratio) if off else (off, ratio, err)
            if best is None or key < best[3]:
                best = (d, D, n, key)
    return best


def cases():
    """(S, theta, R, bore) over the range the optimiser explores, and past it on both sides."""
    rng = np.random.default_rng(34)
    out = []
    for _ in range(300):
        S = float(10 ** rng.uniform(-5.5, 0.5))
        out.append((S, float(rng.uniform(0.05, 2.6)), float(rng.uniform(1.6, 6.5)), float(rng.choice([1.0, 2.3, 3.2]))))
    return out


def test_the_sheet_picks_the_spring_a_plain_search_of_the_catalogue_picks():
    """fit_springs (all rows in one batch) against the search above, row by row: the same wire, coil
    and coils; the spring's columns from their formulas; flags and violation from the key."""
    rows = cases()
    S, theta, R, bore = (list(v) for v in zip(*rows))
    picked = 0
    for b in sorted(set(bore)):
        idx = [i for i, v in enumerate(bore) if v == b]
        fits = springs.fit_springs(
            [S[i] for i in idx], [theta[i] for i in idx], [R[i] for i in idx], b, [7.0] * len(idx)
        )
        for i, f in zip(idx, fits):
            want = search(S[i], theta[i], R[i], b)
            where = f"S = {S[i]:.6g} N·m/rad, theta = {theta[i]:.4f} rad, R = {R[i]:.4f} mm, bore = {b} mm"
            lo_hi = springs.rate_range(R[i], b)
            in_range = lo_hi is not None and lo_hi[0] * (1 - RATE_TOL) <= S[i] <= lo_hi[1] * (1 + RATE_TOL)
            if not in_range:
                assert f.spring is None and f.flags in (("too-soft",), ("too-stiff",), ("no-fit",)), (where, f)
                continue
            if want is None:
                assert f.spring is None and f.flags == ("no-fit",) and f.violation == 1.0, (where, f)
                continue
            picked += 1
            d, D, n, (off, *rest) = want
            err, ratio = rest if off else rest[::-1]
            sp = f.spring
            assert sp is not None, f"{where}: expected wire {d} mm, coil {D:.4f} mm, {n} coils; got none ({f})"
            assert (sp.wire_mm, sp.coil_mm, sp.coils) == (d, D, n), (
                f"{where}: expected wire {d} mm, coil {D!r} mm, {n} coils; "
                f"got {sp.wire_mm} mm, {sp.coil_mm!r} mm, {sp.coils} coils"
            )
            k = rate(d, D, n)
            assert math.isclose(sp.rate, k, rel_tol=REL), f"{where}: rate {sp.rate} N·m/rad, expected {k}"
            assert math.isclose(sp.rate_error, (k - S[i]) / S[i], rel_tol=1e-9, abs_tol=1e-15), (where, sp)
            assert math.isclose(sp.limit_mpa, limit_mpa(d), rel_tol=REL), (where, sp.limit_mpa, limit_mpa(d))
            assert math.isclose(sp.stress_mpa / sp.limit_mpa, ratio, rel_tol=1e-9), (where, sp, ratio)
            assert sp.outer_mm == D + d and math.isclose(sp.body_mm, (n + 1) * d, rel_tol=REL), (where, sp)
            assert sp.leg_mm == 7.0
            flags = (("rate",) if off else ()) + (("stress",) if ratio > 1 else ())
            violation = (err - RATE_TOL if off else 0.0) + (ratio - 1 if ratio > 1 else 0.0)
            assert f.flags == flags and math.isclose(f.violation, violation, rel_tol=1e-9, abs_tol=1e-12), (
                f"{where}: expected flags {flags} and violation {violation:.6g}; got {f.flags}, {f.violation:.6g}"
            )
    assert picked > 150, f"only {picked} of {len(rows)} cases reached the catalogue search"


def test_the_top_of_the_range_is_flagged_by_its_rate_error_on_the_coil_grid():
    """rate_range's stiffest spring on R = 4.9 mm around the 2.3 mm bore is the 1.2 mm wire at the
    index's least D = 4 d = 4.8 mm, 1.5 coils (test_buildable.py); the search tries that wire's coils
    from bore + d = 3.5 to 2 R - d = 8.6 mm in 24 steps of 0.2125 mm, the first of index >= 4 at
    D = 3.5 + 7 x 0.2125 = 4.9875 mm: at 1.5 coils its rate is 4.8 / 4.9875 of S, 3.76 % soft, and
    every thinner wire is far softer (1.0 mm at D = 4 mm, 1.5 coils: 0.54 N·m/rad). So S at the top
    is flagged 'rate', its violation the error less 2 % (docs/fabrication.md), the note the nearest
    rate's error: not the next coil's (5.2 mm, 7.7 % soft), though less stressed."""
    bore, R, theta = 2.3, 4.9, 0.05
    S = rate(1.2, 4.8, 1.5)
    err = 1 - 4.8 / 4.9875
    d, D, n, _ = search(S, theta, R, bore)
    assert (d, n) == (1.2, 1.5) and math.isclose(D, 4.9875, rel_tol=REL), (d, D, n)
    f = springs.fit_spring(S, theta, R, bore, 5.0)
    sp = f.spring
    assert sp is not None and (sp.wire_mm, sp.coils) == (1.2, 1.5) and math.isclose(sp.coil_mm, 4.9875, rel_tol=REL), f
    assert math.isclose(sp.rate_error, -err, rel_tol=1e-9), f"expected the rate {100 * err:.3f} % soft, got {sp}"
    assert f.flags == ("rate",) and math.isclose(f.violation, err - RATE_TOL, rel_tol=1e-9), (
        f"expected the flag 'rate' and the violation {err - RATE_TOL:.5f} (its error {100 * err:.2f} % less 2 %); "
        f"got {f.flags}, {f.violation:.5f}"
    )
    assert f.note == "nearest rate is -3.8 %", f.note


def test_outside_the_range_that_fits_the_violation_is_the_distance_to_it():
    """R = 4.9 mm on a 2.3 mm bore, by hand: the stiffest spring is 1.2 mm wire, D = 4.8 mm, 1.5 coils
    (test_buildable.py); the softest is the thinnest wire whose index can reach the bore (2.3 / 0.15
    + 1 <= 20), 0.15 mm at D = 20 d = 3.0 mm with the most coils its body allows, (7.5 / 0.15 - 1) =
    49. Past either end by a factor, the violation is the relative distance to the end widened by
    2 %; S = 0 needs no spring; a joint no wire fits is 1. One batch, rows in their order."""
    springs.rate_range.cache_clear()  # it keeps its answers: computed here, not in an earlier test
    bore, R = 2.3, 4.9
    soft, stiff = rate(0.15, 3.0, 49.0), rate(1.2, 4.8, 1.5)
    lo, hi = springs.rate_range(R, bore)
    assert math.isclose(lo, soft, rel_tol=REL) and math.isclose(hi, stiff, rel_tol=REL), (lo, hi, soft, stiff)
    # a small joint, R = 1.52 mm: the softest is the 0.15 mm wire at the joint circle's D = 2 R - d =
    # 2.89 mm (under 20 d), 49 coils; the stiffest the thickest wire whose coil fits round the bore,
    # 0.35 mm (bore + 2 d = 3.0 <= 2 R = 3.04 mm; 0.4 mm needs 3.1), at D = bore + d = 2.65 mm, 1.5 coils
    small = springs.rate_range(1.52, bore)
    want = (rate(0.15, 2.89, 49.0), rate(0.35, 2.65, 1.5))
    assert small is not None and all(math.isclose(a, b, rel_tol=1e-9) for a, b in zip(small, want)), (small, want)
    S = [0.5 * soft, 0.0, 3.0 * stiff, 0.05, 0.05, -0.1]
    R_mm = [R, R, R, R, 1.2, R]  # R = 1.2 mm: no outside diameter D + d <= 2.4 mm has D - d >= the 2.3 mm bore
    fits = springs.fit_springs(S, [1.0] * 6, R_mm, bore, [6.0] * 6)
    want = [
        (("too-soft",), (soft * 0.98 - 0.5 * soft) / (soft * 0.98)),
        ((), 0.0),
        (("too-stiff",), 3.0 * stiff / (stiff * 1.02) - 1.0),
        ((), 0.0),
        (("no-fit",), 1.0),
        ((), 0.0),  # a negative stiffness (never asked) is a free joint too
    ]
    for k, (f, (flags, violation)) in enumerate(zip(fits, want)):
        assert f.flags == flags and math.isclose(f.violation, violation, rel_tol=1e-12), (
            f"row {k} (S = {S[k]:.4g} N·m/rad, R = {R_mm[k]} mm): expected {flags} and violation {violation:.6f}, "
            f"got {f.flags} and {f.violation:.6f}"
        )
    assert fits[3].spring is not None and fits[3].spring == springs.fit_spring(0.05, 1.0, R, bore, 6.0).spring
    assert all(fits[k].spring is None for k in (0, 1, 2, 4, 5))
    assert fits[1].note == "S = 0: no spring (a free joint)", fits[1].note
    assert "0.931 N·m/rad" in fits[2].note and "1.11e-05 N·m/rad" in fits[0].note, (fits[0].note, fits[2].note)


def test_the_catalogue_runs_from_0_1_to_1_2_mm_in_increasing_sizes():
    """docs/fabrication.md: music wire of 0.10-1.20 mm; listed thinnest first, the order the search
    breaks ties in (the thinner wire)."""
    w = springs.WIRE_MM
    assert w[0] == 0.10 and w[-1] == 1.20, w
    assert all(a < b for a, b in zip(w, w[1:])), f"the sizes are not increasing: {w}"


def _angles(**q):
    """GraspResult stand-ins: name -> settled angles (left finger, right finger)."""
    return {name: SimpleNamespace(q=((0.0, 0.0, 0.0), tuple(v))) for name, v in q.items()}


RADII, LEGS, BORE = (4.0, 3.5, 3.0), (13.0, 10.5, 12.5), 2.3


def _expect(row, joint, label, grasp, S, angle, note=""):
    f = springs.fit_spring(S, angle, RADII[joint - 1], BORE, LEGS[joint - 1])
    where = f"joint {joint} {label}"
    assert (row.joint, row.stiffness_set, row.grasp) == (joint, label, grasp), (where, row)
    assert math.isclose(row.S, S, rel_tol=1e-12) and row.radius_mm == RADII[joint - 1], (where, row)
    assert math.isclose(row.angle_deg, math.degrees(angle), rel_tol=1e-12), (
        f"{where}: expected the largest angle {math.degrees(angle):.4f} deg, got {row.angle_deg:.4f}"
    )
    assert math.isclose(row.torque, S * angle, rel_tol=1e-12), f"{where}: torque {row.torque} N·m, expected {S * angle}"
    assert row.spring == f.spring and row.flags == f.flags and row.violation == f.violation, (where, row, f)
    assert row.note == "; ".join(t for t in (note, f.note) if t), (where, row.note)


def test_a_variable_joint_gets_a_base_spring_and_a_lock_spring_at_its_largest_angles():
    """paper-variable-best's sets at SE = (0.1, 0.2, 0.3), SP = (0.3, 0.2 x 1.01, 0.1) N·m/rad, the box
    (SP) settled at (0.4, -0.9, NaN) rad, the cylinder (SE) at (0.7, 0.5, 1.1): the base spring is the
    softer set's S, at the largest |angle| of every grasp (NaN left out); a lock spring is the
    difference, at its own set's grasps, unless within 2 % of the set's S (joint 2)."""
    design = g.preset("paper-variable-best").with_values(SE1=0.1, SE2=0.2, SE3=0.3, SP1=0.3, SP2=0.202, SP3=0.1)
    grasps = _angles(box=(0.4, -0.9, math.nan), cylinder=(0.7, 0.5, 1.1))
    rows = springs.spring_rows(design, g.paper_task(), grasps, RADII, LEGS, BORE)
    assert [(r.joint, r.stiffness_set) for r in rows] == [
        (1, "base"),
        (1, "lock SP"),
        (2, "base"),
        (3, "base"),
        (3, "lock SE"),
    ]
    _expect(rows[0], 1, "base", "cylinder", 0.1, 0.7)
    _expect(rows[1], 1, "lock SP", "box", 0.3 - 0.1, 0.4, note="engaged for SP = 0.3")
    _expect(rows[2], 2, "base", "box", 0.2, 0.9)
    _expect(rows[3], 3, "base", "cylinder", 0.1, 1.1)
    _expect(rows[4], 3, "lock SE", "cylinder", 0.3 - 0.1, 1.1, note="engaged for SE = 0.3")
    # a free joint in both sets (S = 0): one base row and no spring, no lock spring of 0
    free = springs.spring_rows(design.with_values(SE2=0.0, SP2=0.0), g.paper_task(), grasps, RADII, LEGS, BORE)
    assert [(r.joint, r.stiffness_set, r.S, r.spring) for r in free if r.joint == 2] == [(2, "base", 0.0, None)], free


def test_a_fixed_design_has_one_spring_per_joint_and_a_third_set_no_seat():
    """A fixed design: one spring per joint (set "S") at the largest angle of all grasps; a grasp
    without a result, or a set without a grasp, counts 0 rad. Three stiffness sets on a joint with
    two seats: the third spring is flagged `no-seat`, 1 more violation, and says why."""
    fixed = g.preset("paper-fixed-best").with_values(S1=0.02, S2=0.05, S3=0.0)
    paper = g.paper_task()
    rows = springs.spring_rows(fixed, paper, _angles(box=(0.2, 0.3, 0.1), cylinder=(0.6, 0.1, 0.4)), RADII, LEGS, BORE)
    assert [(r.joint, r.stiffness_set) for r in rows] == [(1, "S"), (2, "S"), (3, "S")]
    _expect(rows[0], 1, "S", "cylinder", 0.02, 0.6)
    _expect(rows[1], 2, "S", "box", 0.05, 0.3)
    _expect(rows[2], 3, "S", "cylinder", 0.0, 0.4)
    assert rows[2].spring is None and rows[2].note == "S = 0: no spring (a free joint)"
    # no grasp's result: 0 rad, named after the set's first grasp
    none = springs.spring_rows(fixed, paper, {}, RADII, LEGS, BORE)
    assert [(r.grasp, r.angle_deg) for r in none] == [("box", 0.0)] * 3, none

    three = g.Design(
        "variable",
        {
            f"{s}{j}": v
            for s, vs in (("SA", (0.01,) * 3), ("SB", (0.02,) * 3), ("SC", (0.03,) * 3))
            for j, v in zip((1, 2, 3), vs)
        },
        stiffness_sets=("SA", "SB", "SC"),
    )
    task = SimpleNamespace(
        grasps=[
            SimpleNamespace(name="a", object=SimpleNamespace(stiffness="SA")),
            SimpleNamespace(name="b", object=SimpleNamespace(stiffness="SB")),
        ]
    )
    rows = springs.spring_rows(three, task, _angles(a=(0.5, 0.5, 0.5), b=(0.8, 0.8, 0.8)), RADII, LEGS, BORE)
    assert [(r.joint, r.stiffness_set, r.grasp) for r in rows] == [
        (j, s, n) for j in (1, 2, 3) for s, n in (("base", "b"), ("lock SB", "b"), ("lock SC", "-"))
    ], rows
    for r in rows:
        f = springs.fit_spring(r.S, math.radians(r.angle_deg), RADII[r.joint - 1], BORE, LEGS[r.joint - 1])
        if r.stiffness_set == "lock SC":  # no grasp uses SC: 0 rad, and no seat
            assert r.angle_deg == 0.0 and r.flags == (*f.flags, "no-seat") and r.violation == f.violation + 1.0, r
            assert r.note == "; ".join(t for t in ("engaged for SC = 0.03", f.note, "a joint has 2 spring seats") if t)
        else:
            assert "no-seat" not in r.flags and r.violation == f.violation, r


def test_the_sheets_columns_are_the_rows_in_their_units_and_roundings():
    sp = springs.Spring(
        wire_mm=0.45,
        coil_mm=3.456789,
        coils=7.25,
        leg_mm=12.345,
        rate=0.0123456789,
        rate_error=-0.0123456,
        stress_mpa=1234.5678,
        limit_mpa=1567.89,
        outer_mm=3.906789,
        body_mm=3.7125,
    )
    rows = [
        springs.SpringRow(2, "lock SP", "box", 0.0125, 41.23456, 0.00899876, 3.456, sp, ("stress", "rate"), "over"),
        springs.SpringRow(3, "S", "cylinder", 0.0, 12.0, 0.0, 3.0, None, (), "S = 0"),
    ]
    got = springs.sheet_records(rows)
    assert list(got[0]) == list(springs.SHEET_FIELDS)
    assert got[0] == {
        "joint": 2,
        "set": "lock SP",
        "grasp": "box",
        "S_Nm_per_rad": 0.0125,
        "angle_deg": 41.23,
        "torque_Nmm": 8.999,
        "R_mm": 3.46,
        "wire_d_mm": 0.45,
        "coil_D_mm": 3.46,
        "active_coils": 7.25,
        "leg_mm": 12.3,
        "rate_Nm_per_rad": 0.01235,
        "rate_error_pct": -1.23,
        "outer_mm": 3.91,
        "body_mm": 3.71,
        "stress_MPa": 1235.0,
        "limit_MPa": 1568.0,
        "flags": "stress rate",
        "note": "over",
    }, got[0]
    empty = {
        k: ""
        for k in (
            "wire_d_mm",
            "coil_D_mm",
            "active_coils",
            "leg_mm",
            "rate_Nm_per_rad",
            "rate_error_pct",
            "outer_mm",
            "body_mm",
            "stress_MPa",
            "limit_MPa",
        )
    }
    assert got[1] == {
        "joint": 3,
        "set": "S",
        "grasp": "cylinder",
        "S_Nm_per_rad": 0.0,
        "angle_deg": 12.0,
        "torque_Nmm": 0.0,
        "R_mm": 3.0,
        **empty,
        "flags": "",
        "note": "S = 0",
    }, got[1]


def test_a_springs_legs_reach_3_mm_past_the_next_parts_near_end():
    """docs/fabrication.md: the legs reach 3 mm past the next part's near end, L1, L3, L5 from the joint."""
    design = g.preset("paper-fixed-best")
    rows = g.buildable.spring_rows(
        design, g.paper_task(), _angles(box=(0.3,) * 3, cylinder=(0.5,) * 3), g.FabSettings()
    )
    legs = [r.spring.leg_mm for r in rows]
    want = [design[k] + LEG_EXTRA_MM for k in ("L1", "L3", "L5")]
    assert legs == pytest.approx(want, abs=1e-12), f"expected legs {want} mm, got {legs}"
