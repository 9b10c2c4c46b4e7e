"""The slow close: F_A on the quasi-static loading path (docs/model.md, "The loading path").

The tension rises monotonically from (nearly) the open hand, and each state is the stable
equilibrium reached continuously from the one before; no tension is ever started from a state
above the target or from the open hand once the hand has left it.

- **A step** from the last state ``lo`` to a higher tension is first a static solve from the
  branch's secant predictor (no dynamics); where that does not land near ``lo``, a short settle of
  the dynamics from ``lo`` and the static solve. It is *continuous* when no finger joint moved more
  than ``dq_max`` (FREE_DQ x that while no phalanx touches the object and the object has not
  moved) and the object not more than ``dq_max`` x DZ_PER_RAD; or, where the branch is smooth,
  when the finger joints land within PRED_TOL x ``dq_max`` of the secant predictor, the step up to
  PRED_DQ x ``dq_max`` (the object's limit the same; where the object has a weight, its height
  follows the predictor by the same rule in metres, so that a hand carrying it up is not held to
  DZ_PER_RAD x ``dq_max`` a step).
- **A step that is not continuous** is retried from ``lo`` at half the tension step; where the step
  is already below STEP_MIN (relative) the jump is the path's own (a fold of the equilibrium
  branch, a contact that opens, a finger that collapses, an ejection): the dynamics runs from
  ``lo`` until the hand is at rest again (a snap), and the path goes on from there.
- **The first state** (``first_state``) is the hand at rest at ``closing_start`` from the open
  hand; it does not depend on the step, so the convergence check's closes start from the close's
  own, MuJoCo's integration state and all (the same bits as making it again, without its snap).
- **The target:** once a state above F_C is found, it is bracketed and refined (Illinois), every
  trial again from the last state below it. The answer is the first state within ``force_tol``.
  A snap from below to above F_C is a snap-through: no settled state has |F| = F_C.

Two things make the quasi-static limit well posed in a model without gravity or friction
(docs/model.md): the object is held down by HOLD_DOWN (0.1 mN, 0.05 % of its weight), so that it
rests on whatever supports it instead of floating in neutral equilibrium, and lowered onto that
support where it touches nothing (``_drop``, each move the root of its distance's tangent: a free
object has no stiffness along z for Newton). Each step's static solve starts from the Newton
operator of the last state's (``static_solve(warm=...)``). The static solve's finite-difference
step is ``closing_fd_eps`` (1e-8), below the depth of a contact that carries that hold-down;
where Newton still stalls at a constraint's onset (a kink), a state whose net generalized force is
within KINK_TOL is at rest. An object that bears nothing but the hold-down (it rides on the
fingertips, each contact at its onset) is placed onto the fingers' own static solution
(``_light``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable

import mujoco
import numpy as np

if TYPE_CHECKING:  # pragma: no cover - types only
    from .grasp import GraspSimulator, _State
    from .numerics import Numerics

    # first_state's: the path's first state and MuJoCo's integration state there (slow_search's start)
    PathStart = tuple[_State, np.ndarray]

# The tension step, relative to the last tension: at most STEP_MAX (x1.5 a step), and a jump that
# persists at STEP_MIN is a snap of the path itself. A step that doubled the tension (STEP_MAX = 1
# before 2026-12-24) could land on another branch within the joints' limits: random variable 56's
# box (keep_answers' seeded set) went 7 -> 14 N onto a branch 0.3 mm lower with phalanx 2 bearing
# 0.27 N, and gave 19.22 N where the staircase gives 24.05 N.
STEP_MAX = 0.5
STEP_MIN = 1e-4
FREE_DQ = 5.0  # the hand alone (no phalanx touches the object) may move FREE_DQ x dq_max a step
# ... or, for the joints that move no phalanx touching the object before or after the step, as far
# as conservative advancement allows (``_swing_ratio``): no phalanx that touches nothing may sweep
# more than FREE_GAP x its distance from the object before the step, so no contact can have closed
FREE_GAP = 0.5
DZ_PER_RAD = 25e-3  # m: the object may move dq_max x this in one continuous step (a finger's lever)
HOLD_DOWN = 1e-4  # N, on the object along -z (the slow close only)
DROP_ITER = 50  # conservative-advancement moves of _drop
DROP_TOL = 1e-8  # m: resting
DROP_REACH = 0.05  # m: no part of the hand within this below the object: it is left where it is
# N·m (N for the object): a static solve stalled at a constraint's onset with every net generalized
# force within this is at rest. 1e-5 N·m over a 20 mm phalanx is 5e-4 N, a quarter of force_tol;
# 1e-5 N on the object is a tenth of its hold-down.
KINK_TOL = 1e-5
# N: an object whose contact forces sum to at most this bears nothing but HOLD_DOWN (``_light``;
# or a weight of at most HOLD_DOWN: a heavier object left unbalanced is not at rest);
# LIGHT_LIFT (m) takes it out of the fingers' reach for their own static solve.
LIGHT = 10 * HOLD_DOWN
LIGHT_LIFT = 0.5
CALM_STEPS = 3
_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)
# Steps (trials) per close at closing_dq a step, and as many times more at a finer step (the
# convergence check's); the close gives up beyond.
LEVELS_MAX = 5000
# A step's dynamics, where the static solve alone does not continue the branch: a continuous step
# settles in a few checks; one still moving after SHORT_SETTLE s has begun a snap.
SHORT_SETTLE = 0.2  # s
# A snap's dynamics: settle_max_time at a time, each at a 10x finer rest than the last (down to
# 1/1000 of settle_qvel), at most SNAP_SETTLES times; a finger whose spring is (nearly) zero folds
# over the object at the speed its damping allows, ~25 s at 0.05 N.
SNAP_SETTLES = 32
# A step whose static solve lands within PRED_TOL x dq_max of the branch's secant predictor (the
# finger joints) continues the branch even where it moves more than dq_max: up to PRED_DQ x dq_max
# (the object's limit unchanged). The predictor is first order, so its error shrinks as the step
# squared where the branch is smooth, and grows at what ends it (a contact that closes or opens, a
# fold, a jump to another branch), where the step falls back to dq_max.
PRED_TOL = 0.25
PRED_DQ = 5.0


def _moved(a: "_State", b: "_State", fq: np.ndarray, zq: int) -> tuple[float, float]:
    """The largest finger-joint change (rad) and the object's change (m) from ``a`` to ``b``."""
    return float(np.abs(b.qpos[fq] - a.qpos[fq]).max()), abs(float(b.qpos[zq] - a.qpos[zq]))


def _step_ratio(a: "_State", b: "_State", dq: float, dz: float, dq_max: float) -> float:
    """How large the step from ``a`` to ``b``, which moved the finger joints ``dq`` (rad, the
    largest) and the object ``dz`` (m), is against its limits (<= 1: continuous): the finger joints
    against ``dq_max`` (FREE_DQ x that where no phalanx touches the object in either state and it
    has not moved: the hand alone), the object against dq_max x DZ_PER_RAD."""
    free = dz == 0.0 and not a.forces[1:].any() and not b.forces[1:].any()
    return max(dq / (dq_max * (FREE_DQ if free else 1.0)), dz / (dq_max * DZ_PER_RAD))


def _branch_ratio(
    a: "_State", b: "_State", guess: np.ndarray | None, fq: np.ndarray, zq: int, dq_max: float, carry: bool
) -> float:
    """How large the step from ``a`` to ``b`` is against the limits of a continuous step (<= 1:
    continuous): the smaller of ``_step_ratio`` and, where the step had the secant predictor
    ``guess``, its distance from the predictor against PRED_TOL x dq_max with the step itself
    within PRED_DQ x dq_max. The object's limit is ``_step_ratio``'s, or where it is ``carry``-ied
    (it has a weight: the hand lifts it along a branch of its own) the fingers' rule in m: within
    PRED_TOL x dq_max x DZ_PER_RAD of its predicted height, the step within PRED_DQ x that."""
    dq, dz = _moved(a, b, fq, zq)
    ratio = _step_ratio(a, b, dq, dz, dq_max)
    if guess is None:
        return ratio
    err = float(np.abs(b.qpos[fq] - guess[fq]).max())
    zmax = dq_max * DZ_PER_RAD
    if not carry:
        return min(ratio, max(err / (PRED_TOL * dq_max), dq / (PRED_DQ * dq_max), dz / zmax))
    ez = abs(float(b.qpos[zq] - guess[zq]))
    pred = max(err / (PRED_TOL * dq_max), ez / (PRED_TOL * zmax), dq / (PRED_DQ * dq_max), dz / (PRED_DQ * zmax))
    return min(ratio, pred)


def _weighted(num: "Numerics") -> bool:
    """True where the object weighs more than HOLD_DOWN: the hand carries it along a branch of its
    own (``_branch_ratio``'s ``carry``), and ``_light``'s solve does not apply."""
    return num.object_weight > HOLD_DOWN


def _phalanx_gaps(sim: "GraspSimulator") -> np.ndarray:
    """(2, 3), rows L, R: the object's distance (m) from each phalanx where ``d`` is, at most
    DROP_REACH."""
    m, d, obj = sim.m, sim.d, sim._object_geom
    return np.array(
        [
            [float(mujoco.mj_geomDistance(m, d, obj, int(g), DROP_REACH, None)) for g in row]
            for row in sim.gm.phalanx_geoms
        ]
    )


def _swing_ratio(
    a: "_State",
    b: "_State",
    guess: np.ndarray | None,
    fq2: np.ndarray,
    zq: int,
    dq_max: float,
    carry: bool,
    reach: np.ndarray,
    gaps: np.ndarray,
) -> float:
    """How large the step from ``a`` to ``b`` is where part of the hand swings free (<= 1:
    continuous): a joint none of whose phalanges touches the object at ``a`` or ``b`` is held only by
    conservative advancement (no phalanx that touches nothing may sweep more than FREE_GAP x its
    distance ``gaps`` from the object at ``a``: each joint's turn times its ``reach``, summed from the
    base, plus the object's move), so no contact can have closed on the way; the others, and the
    object, by ``_branch_ratio``'s limits over them alone."""
    touch = (a.forces[1:] > 0.0).reshape(2, 3) | (b.forces[1:] > 0.0).reshape(2, 3)
    free = ~np.logical_or.accumulate(touch[:, ::-1], axis=1)[:, ::-1]  # nothing it moves touches
    if not free.any():
        return math.inf
    turn = np.abs(b.qpos[fq2] - a.qpos[fq2])
    dz = abs(float(b.qpos[zq] - a.qpos[zq]))
    sweep = np.cumsum(turn * reach, axis=1) + dz
    room = FREE_GAP * gaps
    # a phalanx at (or inside) the object's surface that carries nothing may not move at all
    over = np.divide(sweep, room, out=np.where(sweep > 0.0, np.inf, 0.0), where=room > 0.0)
    ratio = float(np.where(touch, 0.0, over).max())
    held = ~free
    if not held.any():
        return max(ratio, dz / (dq_max * DZ_PER_RAD))
    # a phalanx touches, so _branch_ratio's hand-alone allowance does not apply to the held joints
    return max(ratio, _branch_ratio(a, b, guess, fq2[held], zq, dq_max, carry))


def object_parts(m: mujoco.MjModel, obj: int) -> tuple[int, ...]:
    """The geoms the object geom ``obj`` can touch (its contact pairs, else by contype and
    conaffinity): what ``_drop`` lowers it onto. The scene's structure only, so a simulator
    computes it once (``GraspSimulator._object_parts``)."""
    pairs = {int(b) for a, b in zip(m.pair_geom1, m.pair_geom2) if a == obj}
    pairs |= {int(a) for a, b in zip(m.pair_geom1, m.pair_geom2) if b == obj}
    return tuple(sorted(pairs)) or tuple(
        g
        for g in range(m.ngeom)
        if g != obj and (m.geom_contype[g] & m.geom_conaffinity[obj] or m.geom_contype[obj] & m.geom_conaffinity[g])
    )


def _gap(sim: "GraspSimulator") -> float:
    """The distance (m; < 0: depth) from the object to the nearest part it can touch, DROP_REACH at most."""
    m, d, obj = sim.m, sim.d, sim._object_geom
    return min(float(mujoco.mj_geomDistance(m, d, obj, g, DROP_REACH, None)) for g in sim._object_parts)


def _drop_move(sim: "GraspSimulator") -> tuple[float, float]:
    """The object's distance (m) from the nearest part it can touch (DROP_REACH at most), and how far
    it may be lowered without passing into any: for each part below it, the root of the distance's
    tangent along -z (its gap over the descent's rate, the segment's z over its length). A convex
    part's distance is a convex function of the object's descent, so its tangent lies below it and
    its root is never past contact; the move is the least root over the parts, at most DROP_REACH
    (which no part out of reach can close), and never less than the gap (the conservative
    advancement it replaces: a part straight below gives the gap itself)."""
    m, d, obj = sim.m, sim.d, sim._object_geom
    seg = sim._drop_fromto
    gap, move = DROP_REACH, DROP_REACH
    for g in sim._object_parts:
        dist = float(mujoco.mj_geomDistance(m, d, obj, g, DROP_REACH, seg))
        if dist <= 0.0:  # touching: it rests (the caller stops)
            return dist, 0.0
        gap = min(gap, dist)
        fall = float(seg[2] - seg[5])  # the object's nearest point above the part's: the rate x dist
        if dist < DROP_REACH and fall > 0.0:  # a part beside or above it never comes closer
            move = min(move, dist * dist / fall)
    return gap, max(move, gap)


def _drop(sim: "GraspSimulator") -> None:
    """Lowers the object, at rest and touching nothing, onto the first part of the hand below it
    (where HOLD_DOWN would take it, which the static solve cannot: a free object has no stiffness
    along z). Each move is ``_drop_move``'s, so nothing is passed through; ``d`` is left
    forwarded."""
    d = sim.d
    zq = int(sim.gm.object_qadr)
    for _ in range(DROP_ITER):
        sim._forward()
        gap, move = _drop_move(sim)
        if gap <= DROP_TOL or gap >= DROP_REACH:  # resting (or nothing below within reach)
            return
        d.qpos[zq] -= move
    sim._forward()


def _touches(sim: "GraspSimulator") -> bool:
    """True if a constraint row of the current contacts involves the object."""
    d = sim.d
    n = d.ncon
    if not n:
        return False
    obj = sim._object_geom
    geom = d.contact.geom[:n]
    adr = d.contact.efc_address[:n]
    return bool(np.any(((geom[:, 0] == obj) | (geom[:, 1] == obj)) & (adr >= 0)))


def _solved(sim: "GraspSimulator", F: float, warm: np.ndarray | None = None) -> "_State | None":
    """The static solve from where ``d`` is (the object first lowered onto its support where it
    touches nothing); its state where it converged, or where it stalled at a constraint's onset (a
    contact or a limit that starts to carry load is a kink Newton does not cross) with the net
    generalized force within KINK_TOL. None otherwise."""
    sim.d.qvel[:] = 0.0
    sim._forward()
    if not _touches(sim):
        _drop(sim)
    if sim.static_solve(warm):
        return sim.measure(F)
    r_hand, r_obj = _net_forces(sim)
    if r_hand <= KINK_TOL and r_obj <= KINK_TOL:
        return sim.measure(F)
    if not _weighted(sim.num) and float(np.sum(sim.measure(F).forces)) <= LIGHT:
        st = _light(sim, F)
        sim._J_pinv = None  # the fingers' alone, the object out of reach: not this state's
        return st
    return None


def _net_forces(sim: "GraspSimulator") -> tuple[float, float]:
    """The largest net generalized force on the hand's joints (N·m) and the object's (N), at rest
    where ``d`` is."""
    r = sim.residual(sim.d.qpos.copy())
    zd = sim._object_dof
    r_obj = abs(float(r[zd]))
    r[zd] = 0.0
    return float(np.max(np.abs(r))), r_obj


def _light(sim: "GraspSimulator", F: float) -> "_State | None":
    """The state where the object bears nothing but HOLD_DOWN (it rides on the fingertips, each
    contact at its onset, where Newton crosses the kink at every step): the fingers' static solve
    with the object out of their reach, then the object lowered (or raised) onto them. Its forces
    are within HOLD_DOWN of the exact state's. None where the fingers have no equilibrium or the
    object has nothing under it."""
    d = sim.d
    zq = int(sim.gm.object_qadr)
    z = float(d.qpos[zq])
    d.qpos[zq] = z + LIGHT_LIFT
    # out of reach and weightless: the hold-down off, or the model's weight (object_weight) cancelled
    d.qfrc_applied[sim._object_dof] = sim.num.object_weight
    try:
        ok = sim.static_solve()
    finally:
        d.qfrc_applied[sim._object_dof] = 0.0
        sim._set_tension(F)
    if not ok:
        return None
    d.qpos[zq] = z
    sim._forward()
    depth = _gap(sim)
    if depth < 0.0:  # the fingers moved up into it: onto them
        d.qpos[zq] = z - depth
        sim._forward()
    _drop(sim)
    if _gap(sim) > DROP_TOL:  # nothing under it
        return None
    if _net_forces(sim)[0] <= KINK_TOL:  # the object at its support's onset: HOLD_DOWN unbalanced, by design
        return sim.measure(F)
    return None


def _trial(
    sim: "GraspSimulator",
    lo: "_State",
    F: float,
    ratio_of: "Callable[[_State], float]",
    guess: np.ndarray | None,
    warm: np.ndarray | None = None,
) -> "tuple[_State | None, float]":
    """One step of the close from ``lo`` to the tension ``F``: the static solve from ``guess`` (the
    branch's predictor; lo where None; its Newton operator ``warm``, lo's, where it has one: the
    branch's slope changes little in a step, and a stale one is rebuilt), no dynamics, where it
    lands within the step's limits (``ratio_of`` its state <= 1); else a short settle from ``lo``
    (SHORT_SETTLE s) and the static solve. Returns the state and its ``ratio_of`` (None and inf
    where the hand is still moving after the short settle, or has no equilibrium near where it
    stopped: a snap has begun)."""
    d = sim.d
    d.qpos[:] = lo.qpos if guess is None else guess  # _solved forwards it
    d.qvel[:] = 0.0
    sim._set_tension(F)
    st = _solved(sim, F, warm)
    if st is not None:
        ratio = ratio_of(st)
        if ratio <= 1.0:
            return st, ratio
    sim._restore(lo)
    limit = sim._settle_limit
    sim._settle_limit = sim._short_settle_steps
    try:
        settled = sim.settle(F)
    finally:
        sim._settle_limit = limit
    if not settled:
        return None, math.inf
    st = _solved(sim, F)
    return (None, math.inf) if st is None else (st, ratio_of(st))


def _snap(sim: "GraspSimulator", lo: "_State", F: float) -> "_State":
    """Where the branch ends: the dynamics from ``lo`` at ``F`` until the hand is at rest again
    (settle_max_time at a time, at most SNAP_SETTLES times, each followed by the static solve).
    Raises _Failure (an ejection is raised by the dynamics itself)."""
    from .grasp import _Failure

    sim._restore(lo)
    for k in range(SNAP_SETTLES):
        sim.settle(F, sim.num.settle_qvel / 10 ** min(k, 3))
        q, v = sim.d.qpos.copy(), sim.d.qvel.copy()
        st = _solved(sim, F)
        if st is not None:
            return st
        sim.d.qpos[:] = q  # go on moving from where the dynamics was
        sim.d.qvel[:] = v
    raise _Failure(f"no settled state at F_A = {F:.4g} N on the loading path (the grasp keeps moving)")


def first_state(sim: "GraspSimulator") -> "PathStart":
    """The path's first state: the hand at rest at ``closing_start`` from the open hand (a snap: a
    finger softer than its tendon falls at once), and MuJoCo's whole integration state there
    (``mjSTATE_INTEGRATION``). It does not depend on the step control, so the convergence check's
    closes start from the close's own (``slow_search``'s ``start``), bit for bit where they would
    have made it again. Raises grasp._Failure (an ejection, a hand that never stops)."""
    sim.reset()
    sim._set_tension(0.0)
    lo = _snap(sim, sim.measure(0.0), sim.num.closing_start)
    state = np.empty(mujoco.mj_stateSize(sim.m, _INTEGRATION))
    mujoco.mj_getState(sim.m, sim.d, state, _INTEGRATION)
    return lo, state


def slow_search(sim: "GraspSimulator", *, dq_max: float, start: "PathStart | None" = None) -> "_State":
    """The slow close of ``sim``'s design and object: the first state on the loading path within
    ``force_tol`` of F_C, from ``start`` (``first_state``'s; made here where None). Raises
    grasp._Failure with the reason where the path never gets there."""
    from .grasp import _Failure

    num = sim.num
    target, tol = num.force_target, num.force_tol
    fq = sim.gm.finger_qadr.ravel()
    fq2 = sim.gm.finger_qadr  # (2, 3): rows L, R
    reach = np.array([sim.gm.layout.reach_from(i) for i in range(3)])
    zq = int(sim.gm.object_qadr)
    if start is None:
        lo = first_state(sim)[0]
    else:  # d exactly as first_state left it: the same integration state, forwarded
        lo = start[0]
        mujoco.mj_setState(sim.m, sim.d, start[1], _INTEGRATION)
        sim._set_tension(lo.F_A)
        sim._forward()
    lo_gaps = _phalanx_gaps(sim)  # d is at lo
    lo_J = None
    sim._note_best(lo)
    glo = sim._search_value(lo)
    if abs(glo) < tol:
        return lo
    if glo > 0:
        raise _Failure(f"|F| = {lo.norm:.3g} N > {target:g} N already at the close's first tension {lo.F_A:.3g} N")
    prev: "_State | None" = None
    gprev = 0.0
    hi: "_State | None" = None
    ghi = 0.0
    side = ""  # Illinois: which end moved last
    h = STEP_MAX
    smooth = False  # prev -> lo was a continuous step (the secant predictor applies)
    calm = 0  # continuous steps since the last rejected one: the step grows x2 only after CALM_STEPS
    carry = _weighted(num)
    levels = LEVELS_MAX * max(1, round(num.closing_dq / dq_max))
    for _ in range(levels):
        F_lo = lo.F_A
        F_cap = F_lo * (1.0 + h)
        if hi is not None:  # refine inside the bracket (lo, hi), never beyond lo's continuous step
            F = min((F_lo * ghi - hi.F_A * glo) / (ghi - glo), F_cap)
        else:
            F = F_cap
            if prev is not None and glo > gprev and lo.norm > 0.0:  # the secant's crossing, +2 %
                F_cross = F_lo + (F_lo - prev.F_A) * (-glo) / (glo - gprev)
                if F_cross > F_lo:
                    F = min(F, F_lo + 1.02 * (F_cross - F_lo))
            if F > num.tension_max:
                if F_lo >= num.tension_max:
                    raise _Failure(f"|F| never reaches {target:g} N: {lo.norm:.3g} N at F_A = {F_lo:.4g} N")
                F = num.tension_max
        small = F - F_lo <= STEP_MIN * F_lo
        guess = None
        if prev is not None and smooth and F_lo > prev.F_A:
            guess = lo.qpos + (lo.qpos - prev.qpos) * ((F - F_lo) / (F_lo - prev.F_A))
        # the static solve starts from the predictor, the object's height included: from lo's height
        # (before 2026-12-24) a weightless object pressed into its support left the solve 0.3 mm from
        # its answer, where a contact at its onset sent Newton off (3 in 4 predicted trials failed)
        base, pred, base_gaps = lo, guess, lo_gaps

        def ratio_of(s: "_State") -> float:
            swing = _swing_ratio(base, s, pred, fq2, zq, dq_max, carry, reach, base_gaps)
            return min(_branch_ratio(base, s, pred, fq, zq, dq_max, carry), swing)

        st, ratio = _trial(sim, lo, F, ratio_of, guess, lo_J)
        continuous = ratio <= 1.0
        if not continuous:
            if not small:
                h = max(0.5 * (F - F_lo) / F_lo, 0.5 * STEP_MIN)
                calm = 0
                continue
            st = _snap(sim, lo, F)  # the path's own jump (raises on an ejection, a hand that never stops)
        assert st is not None
        st_J = sim._J_pinv
        st_gaps = _phalanx_gaps(sim)  # d is at st, as the trial or the snap left it
        sim._check_escape()  # a carry by static solves alone can take the object out of the hand too
        sim._note_best(st)
        g = sim._search_value(st)
        if abs(g) < tol:
            return st
        if g < 0:
            prev, gprev = lo, glo
            lo, glo, lo_gaps, lo_J = st, g, st_gaps, st_J
            if side == "lo" and hi is not None:
                ghi *= 0.5
            side = "lo"
            smooth = continuous
            if continuous:  # the next step aims at half the limit
                calm += 1
                grow = 2.0 if ratio <= 0.25 else max(0.5, min(2.0, 0.5 / ratio))
                h = min(STEP_MAX, max(STEP_MIN, h * min(grow, 2.0 if calm >= CALM_STEPS else 1.25)))
            else:
                h = STEP_MIN * 4.0
            if hi is not None and hi.F_A <= lo.F_A:  # pragma: no cover - a snap below lands past hi
                hi = None
        else:
            # a jump of the path over the target, or a bracket shrunk onto one: a snap-through
            if not continuous or st.F_A - lo.F_A <= 1e-9 * st.F_A:
                raise _Failure(
                    f"|F| jumps from {lo.norm:.3g} to {st.norm:.3g} N at F_A = {st.F_A:.4g} N "
                    f"(snap-through on the loading path): no settled state has |F| = {target:g} N"
                )
            hi, ghi = st, g
            if side == "hi":
                glo *= 0.5
            side = "hi"
    raise _Failure(f"the slow close did not reach |F| = {target:g} N in {levels} settled states")
