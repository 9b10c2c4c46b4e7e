"""Torsion springs that realise a design's joint stiffnesses (the spring sheet).

A helical torsion spring of wire diameter d, mean coil diameter D and n active coils has the
rate k = E d^4 / (64 D n) per radian (the ideal formula: bending of the wire alone, no coil
friction; Shigley's eq. 10-51 with 64 in place of its empirical 10.8 x 2 pi for a rate per
turn). Its bending stress at a moment M is sigma = K_i 32 M / (pi d^3) with Wahl's inner-fibre
factor K_i = (4 C^2 - C - 1) / (4 C (C - 1)), C = D / d. Music wire (ASTM A228): E = 207 GPa,
tensile strength S_ut = 2211 MPa mm^0.145 / d^0.145 (Shigley Table 10-4), and a torsion spring
may take 78 % of it in bending (Table 10-6, no residual stress).

A spring sits on its joint's pin (wound round it, beside the part), so it must fit:
- outside diameter D + d <= 2 R_i (the joint's radius: it stays inside the joint circle);
- inside diameter under the largest deflection D n / (n + theta/2pi) - d >= pin + clearance;
- body length (n + 1) d <= SPRING_BODY_MAX (the pin is that much longer than the finger is deep);
- n >= N_MIN active coils and a spring index 4 <= C <= 20 (what a spring maker winds).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

E_MUSIC_WIRE = 207e9  # Pa
SUT_A = 2211e6  # Pa mm^m (music wire, Shigley Table 10-4)
SUT_M = 0.145
BENDING_SHARE = 0.78  # allowed bending stress of a torsion spring / S_ut (Shigley Table 10-6)
# Music wire sizes a hobbyist can buy (mm)
WIRE_MM = (0.10, 0.12, 0.15, 0.18, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50, 0.55, 0.60, 0.70, 0.80, 0.90, 1.00,
           1.20)
N_MIN = 1.5  # active coils
N_STEP = 0.25  # coils are wound to a quarter turn
INDEX_RANGE = (4.0, 20.0)
SPRING_BODY_MAX = 7.5  # mm, (n + 1) d
LEG_EXTRA = 3.0  # mm past the phalanx's near end: where the leg bears on it
RATE_TOLERANCE = 0.02  # a spring within 2 % of the stiffness counts as realising it


def torsion_rate(d: float, D: float, n: float, E: float = E_MUSIC_WIRE) -> float:
    """k = E d^4 / (64 D n), N·m/rad, for d, D in m."""
    return E * d ** 4 / (64.0 * D * n)


def wahl_inner(C: float) -> float:
    return (4 * C * C - C - 1) / (4 * C * (C - 1))


def bending_stress(M: float, d: float, D: float) -> float:
    """Pa at the inner fibre, M in N·m, d and D in m."""
    return wahl_inner(D / d) * 32.0 * M / (math.pi * d ** 3)


def stress_limit(d: float) -> float:
    """Allowed bending stress (Pa) of music wire of diameter d (m)."""
    return BENDING_SHARE * SUT_A / (d * 1e3) ** SUT_M


@dataclasses.dataclass(frozen=True)
class Spring:
    wire_mm: float
    coil_mm: float  # mean coil diameter
    coils: float  # active
    leg_mm: float
    rate: float  # N·m/rad, what this spring gives
    rate_error: float  # (rate - S) / S
    stress_mpa: float  # at the largest deflection
    limit_mpa: float
    outer_mm: float
    body_mm: float


@dataclasses.dataclass(frozen=True)
class SpringRow:
    joint: int
    stiffness_set: str  # "S" (fixed) or the set's prefix ("SE", "SP", ...)
    grasp: str  # the grasp that uses this set (the largest angle's, for a fixed design)
    S: float  # N·m/rad
    angle_deg: float  # largest angle the simulation reached in the grasp(s) using this set
    torque: float  # N·m at that angle
    radius_mm: float  # R_i
    spring: Spring | None
    flags: tuple[str, ...]
    note: str


def _candidates(S: float, theta: float, R_mm: float, bore_mm: float, leg_mm: float):
    for d in WIRE_MM:
        D_lo, D_hi = bore_mm + d, 2 * R_mm - d
        if D_hi < D_lo:
            continue
        for D in np.linspace(D_lo, D_hi, 25):
            C = D / d
            if not INDEX_RANGE[0] <= C <= INDEX_RANGE[1]:
                continue
            n_exact = torsion_rate(d * 1e-3, D * 1e-3, 1.0) / S
            n = max(N_STEP, round(n_exact / N_STEP) * N_STEP)
            if n < N_MIN or (n + 1) * d > SPRING_BODY_MAX:
                continue
            loaded_inner = D * n / (n + theta / (2 * math.pi)) - d
            if loaded_inner < bore_mm:
                continue
            k = torsion_rate(d * 1e-3, D * 1e-3, n)
            M = k * theta
            yield Spring(wire_mm=d, coil_mm=float(D), coils=float(n), leg_mm=leg_mm, rate=k, rate_error=(k - S) / S,
                         stress_mpa=bending_stress(M, d * 1e-3, D * 1e-3) / 1e6,
                         limit_mpa=stress_limit(d * 1e-3) / 1e6, outer_mm=float(D + d), body_mm=(n + 1) * d)


def rate_range(R_mm: float, bore_mm: float) -> tuple[float, float] | None:
    """(softest, stiffest) rate of any music-wire spring in the catalogue that fits a joint of
    radius R_mm on a bore of bore_mm (N·m/rad), or None when none fits."""
    lo, hi = math.inf, 0.0
    for d in WIRE_MM:
        D_lo, D_hi = bore_mm + d, 2 * R_mm - d
        D_lo, D_hi = max(D_lo, INDEX_RANGE[0] * d), min(D_hi, INDEX_RANGE[1] * d)
        if D_hi < D_lo:
            continue
        n_max = math.floor((SPRING_BODY_MAX / d - 1) / N_STEP) * N_STEP
        if n_max < N_MIN:
            continue
        lo = min(lo, torsion_rate(d * 1e-3, D_hi * 1e-3, n_max))
        hi = max(hi, torsion_rate(d * 1e-3, D_lo * 1e-3, N_MIN))
    return None if hi == 0.0 else (lo, hi)


def choose_spring(S: float, theta: float, R_mm: float, bore_mm: float, leg_mm: float) -> tuple[Spring | None, tuple[str, ...], str]:
    """The spring for stiffness S (N·m/rad) deflected to theta (rad) on a joint of radius R_mm:
    (spring or None, flags, note). Flags: 'no-fit' (no catalogue spring fits the joint at all),
    'too-soft' (S below the softest spring that fits), 'too-stiff' (above the stiffest),
    'stress' (the best spring is over the stress limit at theta), 'rate' (no spring within
    RATE_TOLERANCE of S)."""
    if S <= 0:
        return None, (), "S = 0: no spring (a free joint)"
    rng = rate_range(R_mm, bore_mm)
    if rng is None:
        return None, ("no-fit",), f"no music-wire spring fits R = {R_mm:.1f} mm around a {bore_mm:.1f} mm bore"
    if S < rng[0] * (1 - RATE_TOLERANCE):
        return None, ("too-soft",), (f"S is below the softest spring that fits ({rng[0]:.3g} N·m/rad): "
                                     "use a longer spring outside the joint, or an elastic band")
    if S > rng[1] * (1 + RATE_TOLERANCE):
        return None, ("too-stiff",), f"S is above the stiffest spring that fits ({rng[1]:.3g} N·m/rad)"
    best, key = None, None
    for sp in _candidates(S, theta, R_mm, bore_mm, leg_mm):
        k = (abs(sp.rate_error) > RATE_TOLERANCE, sp.stress_mpa / sp.limit_mpa, abs(sp.rate_error))
        if key is None or k < key:
            best, key = sp, k
    if best is None:
        return None, ("no-fit",), "no spring of the catalogue meets the coil, index and body-length limits here"
    flags = []
    if abs(best.rate_error) > RATE_TOLERANCE:
        flags.append("rate")
    if best.stress_mpa > best.limit_mpa:
        flags.append("stress")
    note = "" if not flags else "; ".join(
        {"rate": f"nearest rate is {100 * best.rate_error:+.1f} %",
         "stress": f"stress {best.stress_mpa:.0f} MPa over the limit {best.limit_mpa:.0f} MPa"}[f] for f in flags)
    return best, tuple(flags), note


def spring_rows(design, task, grasps: dict, radii_mm, leg_mm, bore_mm: float) -> list[SpringRow]:
    """One row per joint and stiffness set. ``grasps``: grasp name -> GraspResult (its settled
    right-finger angles; NaN-free angles of a failed grasp still count)."""
    rows = []
    sets = {}
    order = ("S",) if design.mode == "fixed" else tuple(design.stiffness_sets)
    for key in order:
        sets[key] = []
    for g in task.grasps:
        key = "S" if design.mode == "fixed" else g.object.stiffness
        sets.setdefault(key, []).append(g.name)
    for j in range(3):
        for key, names in sets.items():
            S = design.stiffness(None if key == "S" else key)[j]
            angles = [(abs(float(grasps[n].q[1][j])), n) for n in names if n in grasps and
                      math.isfinite(float(grasps[n].q[1][j]))]
            angle, name = max(angles) if angles else (0.0, names[0] if names else "-")
            spring, flags, note = choose_spring(S, angle, radii_mm[j], bore_mm, leg_mm[j])
            rows.append(SpringRow(joint=j + 1, stiffness_set=key, grasp=name, S=S, angle_deg=math.degrees(angle),
                                  torque=S * angle, radius_mm=radii_mm[j], spring=spring, flags=flags, note=note))
    return rows


SHEET_FIELDS = ("joint", "set", "grasp", "S_Nm_per_rad", "angle_deg", "torque_Nmm", "R_mm", "wire_d_mm", "coil_D_mm",
                "active_coils", "leg_mm", "rate_Nm_per_rad", "rate_error_pct", "outer_mm", "body_mm", "stress_MPa",
                "limit_MPa", "flags", "note")


def sheet_records(rows: list[SpringRow]) -> list[dict]:
    out = []
    for r in rows:
        sp = r.spring
        f = lambda v, nd: "" if sp is None else round(v, nd)  # noqa: E731
        out.append({"joint": r.joint, "set": r.stiffness_set, "grasp": r.grasp, "S_Nm_per_rad": r.S,
                    "angle_deg": round(r.angle_deg, 2), "torque_Nmm": round(r.torque * 1e3, 3), "R_mm": round(r.radius_mm, 2),
                    "wire_d_mm": f(sp and sp.wire_mm, 2), "coil_D_mm": f(sp and sp.coil_mm, 2),
                    "active_coils": f(sp and sp.coils, 2), "leg_mm": f(sp and sp.leg_mm, 1),
                    "rate_Nm_per_rad": "" if sp is None else float(f"{sp.rate:.4g}"),
                    "rate_error_pct": f(sp and 100 * sp.rate_error, 2), "outer_mm": f(sp and sp.outer_mm, 2),
                    "body_mm": f(sp and sp.body_mm, 2), "stress_MPa": f(sp and sp.stress_mpa, 0),
                    "limit_MPa": f(sp and sp.limit_mpa, 0), "flags": " ".join(r.flags), "note": r.note})
    return out
