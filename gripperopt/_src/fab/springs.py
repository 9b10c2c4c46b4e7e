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
import functools
import math
from typing import Any, Mapping

import numpy as np

E_MUSIC_WIRE = 207e9  # Pa
SUT_A = 2211e6  # Pa mm^m (music wire, Shigley Table 10-4)
SUT_M = 0.145
BENDING_SHARE = 0.78  # allowed bending stress of a torsion spring / S_ut (Shigley Table 10-6)
# Music wire sizes a hobbyist can buy (mm)
WIRE_MM = (0.10, 0.12, 0.15, 0.18, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50, 0.55, 0.60, 0.70, 0.80, 0.90, 1.00, 1.20)
N_MIN = 1.5  # active coils
N_STEP = 0.25  # coils are wound to a quarter turn
INDEX_RANGE = (4.0, 20.0)
SPRING_BODY_MAX = 7.5  # mm, (n + 1) d
LEG_EXTRA = 3.0  # mm past the phalanx's near end: where the leg bears on it
RATE_TOLERANCE = 0.02  # a spring within 2 % of the stiffness counts as realising it


def torsion_rate(d: float, D: float, n: float, E: float = E_MUSIC_WIRE) -> float:
    """k = E d^4 / (64 D n), N·m/rad, for d, D in m."""
    return E * d**4 / (64.0 * D * n)


def wahl_inner(C: float) -> float:
    return (4 * C * C - C - 1) / (4 * C * (C - 1))


def bending_stress(M: float, d: float, D: float) -> float:
    """Pa at the inner fibre, M in N·m, d and D in m."""
    return wahl_inner(D / d) * 32.0 * M / (math.pi * d**3)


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
    violation: float = 0.0  # how far from buildable (Fit.violation; a seat too many adds 1)


_WIRE = np.array(WIRE_MM)
_W4 = (_WIRE * 1e-3) ** 4  # per wire: d^4 (m), d^3 (m) and the stress limit / pi (Pa), each wire once
_W3 = (_WIRE * 1e-3) ** 3
_LIMIT = BENDING_SHARE * SUT_A / _WIRE**SUT_M
_GRID = np.arange(25.0)  # coil diameters per wire: np.linspace(D_lo, D_hi, 25), its arithmetic


def _best_many(S, theta, R_mm, bore_mm: float, leg_mm) -> list[Spring | None]:
    """For each row (S, theta, R_mm, leg_mm), the catalogue spring that fits and gives S to a
    quarter turn with the least key: within RATE_TOLERANCE first, then stress / limit, then the
    rate's error; when none is within RATE_TOLERANCE, the nearest rate (the least error), then
    stress / limit; the first of equals in catalogue order (wire, then coil diameter); None if
    none fits. All rows x 18 wires x 25 coil diameters in one batch of array operations."""
    S, theta, R = (np.asarray(v, float)[:, None, None] for v in (S, theta, R_mm))
    d = _WIRE[None, :, None]
    D_lo, D_hi = bore_mm + d, 2 * R - d
    D = _GRID[None, None, :] * ((D_hi - D_lo) / 24) + D_lo
    D[..., -1:] = D_hi  # as linspace, which ends on its stop exactly
    w4, w3, limit = _W4[None, :, None], _W3[None, :, None], _LIMIT[None, :, None]
    d = np.broadcast_to(d, D.shape)
    C = D / d
    n = np.maximum(N_STEP, np.round(E_MUSIC_WIRE * w4 / (64.0 * (D * 1e-3)) / S / N_STEP) * N_STEP)
    loaded_inner = D * n / (n + theta / (2 * math.pi)) - d
    ok = (
        (D_hi >= D_lo)
        & (C >= INDEX_RANGE[0])
        & (C <= INDEX_RANGE[1])
        & (n >= N_MIN)
        & ((n + 1) * d <= SPRING_BODY_MAX)
        & (loaded_inner >= bore_mm)
    )
    k = E_MUSIC_WIRE * w4 / (64.0 * (D * 1e-3) * n)
    err = np.abs((k - S) / S)
    wahl = (4 * C * C - C - 1) / (4 * C * (C - 1))
    ratio = (wahl * 32.0 * k * theta / (math.pi * w3)) / limit
    # the least key, the first of equals: narrowed one key at a time, as a sort would
    flag = err > RATE_TOLERANCE
    inf = np.inf
    shape = (len(ok), -1)
    ok, flag, ratio, err = ok.reshape(shape), flag.reshape(shape), ratio.reshape(shape), err.reshape(shape)
    best_flag = np.where(ok, flag, True).min(axis=1, keepdims=True)
    keep = ok & (flag == best_flag)
    # a row's kept springs share its flag: past RATE_TOLERANCE the nearest rate comes before the stress
    key2, key3 = np.where(flag, err, ratio), np.where(flag, ratio, err)
    k2 = np.where(keep, key2, inf)
    keep &= k2 == k2.min(axis=1, keepdims=True)
    k3 = np.where(keep, key3, inf)
    keep &= k3 == k3.min(axis=1, keepdims=True)
    first = keep.argmax(axis=1)
    d, D, n = d.reshape(shape), D.reshape(shape), n.reshape(shape)
    out: list[Spring | None] = []
    for r, i in enumerate(first):
        if not ok[r].any():
            out.append(None)
            continue
        dd, DD, nn = float(d[r, i]), float(D[r, i]), float(n[r, i])
        Sr, th = float(S[r, 0, 0]), float(theta[r, 0, 0])
        kk = torsion_rate(dd * 1e-3, DD * 1e-3, nn)
        out.append(
            Spring(
                wire_mm=dd,
                coil_mm=DD,
                coils=nn,
                leg_mm=float(leg_mm[r]),
                rate=kk,
                rate_error=(kk - Sr) / Sr,
                stress_mpa=bending_stress(kk * th, dd * 1e-3, DD * 1e-3) / 1e6,
                limit_mpa=stress_limit(dd * 1e-3) / 1e6,
                outer_mm=DD + dd,
                body_mm=(nn + 1) * dd,
            )
        )
    return out


@functools.lru_cache(maxsize=64)  # a design asks for each of its joints' range once per spring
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


@dataclasses.dataclass(frozen=True)
class Fit:
    """What the catalogue offers for one joint spring: the spring (None: none, or none needed),
    flags and a note (see :func:`choose_spring`), and ``violation`` >= 0, 0 when a spring realises
    S within RATE_TOLERANCE under its stress limit (the optimiser's constraint, buildable.py)."""

    spring: Spring | None
    flags: tuple[str, ...]
    note: str
    violation: float


def fit_springs(S, theta, R_mm, bore_mm: float, leg_mm) -> list[Fit]:
    """For each row (S N·m/rad, deflected to theta rad, on a joint of radius R_mm, legs leg_mm) the
    spring of :func:`choose_spring` with how far it is from buildable (``Fit.violation``):
    ``too-soft`` and ``too-stiff`` by the relative distance to the range that fits, ``rate`` by the
    nearest rate's error past RATE_TOLERANCE, ``stress`` by stress / limit - 1, ``no-fit`` 1."""
    out: list[Fit | None] = []
    todo = []
    for r, (Sr, Rr) in enumerate(zip(S, R_mm)):
        if Sr <= 0:
            out.append(Fit(None, (), "S = 0: no spring (a free joint)", 0.0))
            continue
        rng = rate_range(Rr, bore_mm)
        if rng is None:
            out.append(
                Fit(None, ("no-fit",), f"no music-wire spring fits R = {Rr:.1f} mm around a {bore_mm:.1f} mm bore", 1.0)
            )
            continue
        soft, stiff = rng[0] * (1 - RATE_TOLERANCE), rng[1] * (1 + RATE_TOLERANCE)
        if Sr < soft:
            out.append(
                Fit(
                    None,
                    ("too-soft",),
                    (
                        f"S is below the softest spring that fits ({rng[0]:.3g} N·m/rad): "
                        "use a longer spring outside the joint, or an elastic band"
                    ),
                    (soft - Sr) / soft,
                )
            )
        elif Sr > stiff:
            out.append(
                Fit(
                    None,
                    ("too-stiff",),
                    f"S is above the stiffest spring that fits ({rng[1]:.3g} N·m/rad)",
                    Sr / stiff - 1.0,
                )
            )
        else:
            out.append(None)
            todo.append(r)
    if todo:
        pick = lambda v: [v[r] for r in todo]  # noqa: E731
        for r, best in zip(todo, _best_many(pick(S), pick(theta), pick(R_mm), bore_mm, pick(leg_mm))):
            out[r] = _fit_of(best)
    return out  # type: ignore[return-value]


def _fit_of(best: Spring | None) -> Fit:
    if best is None:
        return Fit(
            None, ("no-fit",), "no spring of the catalogue meets the coil, index and body-length limits here", 1.0
        )
    flags, violation = [], 0.0
    if abs(best.rate_error) > RATE_TOLERANCE:
        flags.append("rate")
        violation += abs(best.rate_error) - RATE_TOLERANCE
    if best.stress_mpa > best.limit_mpa:
        flags.append("stress")
        violation += best.stress_mpa / best.limit_mpa - 1.0
    note = (
        ""
        if not flags
        else "; ".join(
            {
                "rate": f"nearest rate is {100 * best.rate_error:+.1f} %",
                "stress": f"stress {best.stress_mpa:.0f} MPa over the limit {best.limit_mpa:.0f} MPa",
            }[f]
            for f in flags
        )
    )
    return Fit(best, tuple(flags), note, violation)


def fit_spring(S: float, theta: float, R_mm: float, bore_mm: float, leg_mm: float) -> Fit:
    """:func:`fit_springs` for one spring."""
    return fit_springs([S], [theta], [R_mm], bore_mm, [leg_mm])[0]


def choose_spring(
    S: float, theta: float, R_mm: float, bore_mm: float, leg_mm: float
) -> tuple[Spring | None, tuple[str, ...], str]:
    """The spring for stiffness S (N·m/rad) deflected to theta (rad) on a joint of radius R_mm:
    (spring or None, flags, note). Flags: 'no-fit' (no catalogue spring fits the joint at all),
    'too-soft' (S below the softest spring that fits), 'too-stiff' (above the stiffest),
    'stress' (the best spring is over the stress limit at theta), 'rate' (no spring within
    RATE_TOLERANCE of S)."""
    f = fit_spring(S, theta, R_mm, bore_mm, leg_mm)
    return f.spring, f.flags, f.note


# Variable stiffness as hardware (docs/fabrication.md): each joint has two spring seats, one on
# each side of the finger on its pin. A base spring of the softest set's stiffness is engaged in
# every grasp; a lock spring of (the stiffer set's S - the base's) sits in the other seat, its
# leg held by a lock (a pawl, engaged with the finger open) in that set's grasps only. A set
# within RATE_TOLERANCE of the base needs no lock spring.
SEATS = 2


def spring_rows(design, task, grasps: Mapping[str, Any], radii_mm, leg_mm, bore_mm: float) -> list[SpringRow]:
    """One row per joint and spring: a fixed design's one spring per joint (set "S"); a variable
    design's base spring ("base") and lock springs ("lock SP": engaged for that set's grasps).
    ``grasps``: grasp name -> GraspResult (its settled right-finger angles; the finite angles of a
    failed grasp still count)."""
    sets: dict[str, list[str]] = {}
    order = ("S",) if design.mode == "fixed" else tuple(design.stiffness_sets)
    for key in order:
        sets[key] = []
    for g in task.grasps:
        sets.setdefault("S" if design.mode == "fixed" else g.object.stiffness, []).append(g.name)

    def largest(names, j):
        angles = [
            (abs(float(grasps[n].q[1][j])), n) for n in names if n in grasps and math.isfinite(float(grasps[n].q[1][j]))
        ]
        return max(angles) if angles else (0.0, names[0] if names else "-")

    plan = []  # (joint, label, S, grasp names, note, seat)
    for j in range(3):
        S_of = {key: design.stiffness(None if key == "S" else key)[j] for key in sets}
        base = min(S_of.values())
        springs_j = [
            ("S" if design.mode == "fixed" else "base", base, [n for names in sets.values() for n in names], "")
        ]
        if design.mode == "variable":
            for key, names in sets.items():
                extra = S_of[key] - base
                if extra > RATE_TOLERANCE * S_of[key]:
                    springs_j.append((f"lock {key}", extra, names, f"engaged for {key} = {S_of[key]:g}"))
        plan += [(j, *row, seat) for seat, row in enumerate(springs_j)]
    angles = [largest(names, j) for j, _, _, names, _, _ in plan]
    fits = fit_springs(
        [p[2] for p in plan],
        [a for a, _ in angles],
        [radii_mm[p[0]] for p in plan],
        bore_mm,
        [leg_mm[p[0]] for p in plan],
    )
    rows = []
    for (j, label, S, _, note, seat), (angle, name), f in zip(plan, angles, fits):
        flags, text, violation = f.flags, "; ".join(t for t in (note, f.note) if t), f.violation
        if seat >= SEATS:
            flags, violation = flags + ("no-seat",), violation + 1.0
            text = "; ".join(t for t in (text, f"a joint has {SEATS} spring seats") if t)
        rows.append(
            SpringRow(
                joint=j + 1,
                stiffness_set=label,
                grasp=name,
                S=S,
                angle_deg=math.degrees(angle),
                torque=S * angle,
                radius_mm=radii_mm[j],
                spring=f.spring,
                flags=flags,
                note=text,
                violation=violation,
            )
        )
    return rows


SHEET_FIELDS = (
    "joint",
    "set",
    "grasp",
    "S_Nm_per_rad",
    "angle_deg",
    "torque_Nmm",
    "R_mm",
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
    "flags",
    "note",
)


def sheet_records(rows: list[SpringRow]) -> list[dict]:
    out = []
    for r in rows:
        sp = r.spring
        f = lambda v, nd: "" if sp is None else round(v, nd)  # noqa: E731
        out.append(
            {
                "joint": r.joint,
                "set": r.stiffness_set,
                "grasp": r.grasp,
                "S_Nm_per_rad": r.S,
                "angle_deg": round(r.angle_deg, 2),
                "torque_Nmm": round(r.torque * 1e3, 3),
                "R_mm": round(r.radius_mm, 2),
                "wire_d_mm": f(sp and sp.wire_mm, 2),
                "coil_D_mm": f(sp and sp.coil_mm, 2),
                "active_coils": f(sp and sp.coils, 2),
                "leg_mm": f(sp and sp.leg_mm, 1),
                "rate_Nm_per_rad": "" if sp is None else float(f"{sp.rate:.4g}"),
                "rate_error_pct": f(sp and 100 * sp.rate_error, 2),
                "outer_mm": f(sp and sp.outer_mm, 2),
                "body_mm": f(sp and sp.body_mm, 2),
                "stress_MPa": f(sp and sp.stress_mpa, 0),
                "limit_MPa": f(sp and sp.limit_mpa, 0),
                "flags": " ".join(r.flags),
                "note": r.note,
            }
        )
    return out
