"""The spring sheet's catalogue search (fab/springs.py) against answers computed here from the
handbook rules docs/fabrication.md states: a plain search of the catalogue, one spring at a time."""

from __future__ import annotations

import math

import numpy as np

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
