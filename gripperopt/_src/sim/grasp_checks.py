"""The checks of a grasp's answer: is it the only settled state (the fast close), settled for good
and the same over perturbed loading paths (contact friction), converged in its step (the slow close)?

docs/model.md, "The grasp protocol", step 5, "Contact friction" and "The loading path". Each takes
the simulator at the answer and returns '' or the reason the grasp is infeasible.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import fast_close, loading_path
from . import grasp as _g

if TYPE_CHECKING:  # pragma: no cover - types only
    from .grasp import GraspSimulator, _State
    from .loading_path import PathStart


def second_equilibrium(sim: "GraspSimulator", found: "_State") -> str:
    """Looks for another settled state at the answer's tension; '' if none, else the reason.

    Three other starts, each settled and solved at found.F_A: the open hand with the final
    tension applied at once, and (only where the forces depend on the object's height) the
    answer with the object moved down and up by HEIGHT_PROBE. Each must land on the same
    finger angles (within UNIQUE_Q_TOL) and the same forces (each within 10 eps). A state
    at another height with the same forces and angles is the same answer (a box resting on
    the palm with F0 = 0, or squeezed between parallel faces, is neutral along z)."""
    tol = 10 * sim.num.force_tol
    fq = sim.gm.finger_qadr.ravel()
    z_found = sim._height_of(found)
    starts: list[tuple[str, float | None]] = [("loading at once from the open hand", None)]
    height_matters = forces_depend_on_height(sim, found)
    if height_matters:
        starts += [(f"object moved {dz * 1e3:+.1f} mm", dz) for dz in (-_g.HEIGHT_PROBE, _g.HEIGHT_PROBE)]
    for label, dz in starts:
        if dz is None:
            sim.reset()
        else:
            sim._place_object_moved(found, dz)
        try:
            other = sim.equilibrium_at(found.F_A)
        except _g._Failure as e:
            return f"{_g.NOT_UNIQUE} outcome at F_A = {found.F_A:.4g} N: from {label}, {e.reason}"
        dq = float(np.max(np.abs(other.qpos[fq] - found.qpos[fq])))
        df = float(np.max(np.abs(other.forces - found.forces)))
        if dq > _g.UNIQUE_Q_TOL or df > tol:
            return (
                f"{_g.NOT_UNIQUE} settled state at F_A = {found.F_A:.4g} N: |F| = {found.norm:.4g} N "
                f"with the object at z = {z_found * 1e3:.2f} mm loading gradually, {other.norm:.4g} N "
                f"at z = {sim._height_of(other) * 1e3:.2f} mm from {label}"
            )
    return ""


def forces_depend_on_height(sim: "GraspSimulator", found: "_State") -> bool:
    """True if moving the object by +-HEIGHT_PROBE at fixed finger angles changes |F|.

    False for a box squeezed between parallel faces: it is in neutral equilibrium along z
    and any height gives the same forces."""
    d = sim.d
    tol = 10 * sim.num.force_tol
    try:
        for dz in (-_g.HEIGHT_PROBE, _g.HEIGHT_PROBE):
            sim._place_object_moved(found, dz)
            sim._forward()
            if abs(sim.measure(found.F_A).norm - found.norm) > tol:
                return True
        return False
    finally:
        d.qpos[:] = found.qpos


def path_spread(sim: "GraspSimulator", found: "_State") -> tuple[float, float, str]:
    """With contact friction: the search again from the open hand with its first tension scaled
    by each of PATH_STARTS; returns (spread of F_A over the paths, largest spread of F0, FL1..FL3
    (N), '' or the reason the grasp is not repeatable)."""
    states = [found]
    best = sim._best
    for k in _g.PATH_STARTS:
        start = sim.num.tension_start * k
        try:
            states.append(fast_close.search(sim, start))
        except _g._Failure as e:
            return (
                math.nan,
                math.nan,
                (
                    f"more than one outcome along the loading path: F_A = {found.F_A:.4g} N "
                    f"starting at {sim.num.tension_start:g} N, but starting at {start:g} N "
                    f"{e.reason}"
                ),
            )
        finally:
            sim._best = best
    values = [st.F_A for st in states]
    spread = (max(values) - min(values)) / float(np.median(values))
    forces = np.array([st.forces[:4] for st in states])
    df = forces.max(axis=0) - forces.min(axis=0)
    force_spread = float(df.max())
    if spread > _g.PATH_SPREAD_MAX:
        return (
            spread,
            force_spread,
            (
                f"F_A depends on the loading path: {min(values):.4g} to {max(values):.4g} N "
                f"over {len(values)} paths (spread {100 * spread:.2g} % > "
                f"{100 * _g.PATH_SPREAD_MAX:g} %)"
            ),
        )
    limit = _g.PATH_FORCE_SPREAD_MAX * sim.num.force_target
    if force_spread > limit:
        key = ("F0", "FL1", "FL2", "FL3")[int(np.argmax(df))]
        return (
            spread,
            force_spread,
            (
                f"the forces depend on the loading path: {key} from {forces[:, np.argmax(df)].min():.3g} "
                f"to {forces[:, np.argmax(df)].max():.3g} N over {len(values)} paths "
                f"(> {limit:.3g} N apart; F_A within {100 * spread:.2g} %)"
            ),
        )
    return spread, force_spread, ""


def creep(sim: "GraspSimulator", found: "_State") -> str:
    """With contact friction: the answer held CREEP_HOLD s more at its tension (the dynamics from
    it at rest); '' where |F| stays within CREEP_MAX of the answer's, else the reason. ``d`` is
    left at the answer."""
    sim._restore(found)
    sim._advance(_g._steps(_g.CREEP_HOLD, sim.m.opt.timestep))
    sim._forward()
    held = sim.measure(found.F_A)
    sim._restore(found)
    drift = abs(held.norm - found.norm) / found.norm
    if drift <= _g.CREEP_MAX:
        return ""
    return (
        f"the grasp creeps: |F| = {found.norm:.4g} N at F_A = {found.F_A:.4g} N, {held.norm:.4g} N after "
        f"{_g.CREEP_HOLD:g} s more at that tension ({100 * drift:.2g} % > {100 * _g.CREEP_MAX:g} %)"
    )


def closing_converged(sim: "GraspSimulator", found: "_State", start: "PathStart | None" = None) -> str:
    """The slow close again at half the step control; '' where it gives the same answer."""
    return _at_half_step(sim, found, sim.num.closing_dq, start)[0]


def closing_refined(
    sim: "GraspSimulator", found: "_State", *, start: "PathStart | None" = None
) -> "tuple[_State, str]":
    """The slow close's convergence in its step: the close again at half the step and, while the
    last two closes disagree and both held, again at half that, at most CLOSING_HALVINGS times,
    each from ``start`` (the close's first state, ``loading_path.first_state``; made again where
    None). Returns ``(answer, '')`` with the coarser of the first two successive closes that agree
    (``found`` itself where the first half step agrees), else ``(found, reason)`` with the last
    disagreement."""
    dq, coarse = sim.num.closing_dq, found
    reason = ""
    for _ in range(_g.CLOSING_HALVINGS):
        reason, finer = _at_half_step(sim, coarse, dq, start)
        if not reason:
            return coarse, ""
        if finer is None:  # the finer close did not hold: more than one outcome
            break
        coarse, dq = finer, 0.5 * dq
    return found, reason


def _at_half_step(
    sim: "GraspSimulator", found: "_State", dq: float, start: "PathStart | None"
) -> "tuple[str, _State | None]":
    """``found`` (the slow close's answer at ``dq`` rad a step) against the close at ``dq`` / 2: the
    reason they differ ('' where they agree) and the finer close's answer (None where it failed)."""
    best = sim._best
    half = 0.5 * dq
    try:
        other = loading_path.slow_search(sim, dq_max=half, start=start)
    except _g._Failure as e:
        why = f"{_g.NOT_UNIQUE} outcome of the slow close: F_A = {found.F_A:.4g} N, but at half its step {e.reason}"
        return why, None
    finally:
        sim._best = best
    tol = 10 * sim.num.force_tol
    df = float(np.max(np.abs(other.forces - found.forces)))
    if abs(other.F_A - found.F_A) > _g.CLOSING_AGREE * found.F_A or df > tol:
        why = (
            f"{_g.NOT_UNIQUE} answer of the slow close (not converged in its step): F_A = {found.F_A:.4g} N "
            f"at {dq:g} rad a step, {other.F_A:.4g} N at {half:g} rad "
            f"(forces {df:.3g} N apart)"
        )
        return why, other
    return "", other
