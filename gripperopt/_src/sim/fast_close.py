"""The fast close (``closing = "fast"``, the default): the tension search of every run so far.

From the open hand a first tension (``tension_start``, 8 N) is applied at once; then, from each
settled state, a Newton step in F_A where the linearised equilibrium gives d|F|/dF_A
(:func:`tension_slope`), else extrapolation until settled states bracket the target, then Illinois
regula falsi; each new tension starts from the last settled state (with contact friction, from the
last one below the target). docs/model.md, "The grasp protocol", step 4; the slow close is
loading_path.py.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from . import grasp as _g
from . import linalg

if TYPE_CHECKING:  # pragma: no cover - types only
    from .grasp import GraspSimulator, _State

# The tension search's Newton step (tension_slope): d|F|/dF_A from the linearised equilibrium at
# F_A (1 + SLOPE_STEP).
SLOPE_STEP = 1e-2


def search(sim: "GraspSimulator", F: float) -> "_State":
    """The tension search for |F| = F_C from the open hand, first tension ``F``. Raises _g._Failure.

    Without contact friction each new tension starts from the last settled state. With it,
    from the last settled state below the target (the open hand before any): every state is
    then the end of a rising staircase of tensions from the open hand, a loading path."""
    num = sim.num
    sim.reset()
    target, tol = num.force_target, num.force_tol
    lo: _State | None = None
    hi: _State | None = None
    glo = ghi = 0.0
    last = ""
    found: _State | None = None
    prev: _State | None = None
    prev_g = 0.0
    newton_g = 0.0  # g where the last step was a Newton step (0: it was not)
    for _ in range(num.search_max_iter):
        if lo is not None and hi is None:
            prev, prev_g = lo, glo
        if sim._contact_friction:
            if lo is None:
                sim.reset()
            else:
                sim._place_object_moved(lo, 0.0)
        st = sim.equilibrium_at(F)
        sim._note_best(st)
        g = sim._search_value(st)
        if abs(g) < tol:
            found = st
            break
        # Illinois: when the same end of the bracket moves twice, halve the other's g.
        if g < 0:
            lo, glo = st, g
            if last == "lo" and hi is not None:
                ghi *= 0.5
            last = "lo"
        else:
            hi, ghi = st, g
            if last == "hi" and lo is not None:
                glo *= 0.5
            last = "hi"
        F_newton = None
        # Newton while each of its steps that stays on one side of the target at least halves g;
        # after one that does not (a slope that is off), the next step is the one below
        creeping = g * newton_g > 0.0 and abs(g) > 0.5 * abs(newton_g)
        if not sim._contact_friction and st.norm > 0.0 and not creeping:
            slope = tension_slope(sim, st)
            if slope is not None and slope > 0.0:
                F_newton = F - g / slope
        if lo is not None and hi is not None:
            if abs(hi.F_A - lo.F_A) < 1e-6 * max(hi.F_A, lo.F_A):
                raise _g._Failure(
                    f"|F| jumps from {lo.norm:.3g} to {hi.norm:.3g} N at F_A = {hi.F_A:.4g} N "
                    f"(snap-through): no settled state has |F| = {target:g} N"
                )
            # Newton where it stays inside the bracket and moves at most half its width (else it
            # is jumping across a change of the contacts), Illinois otherwise
            if F_newton is not None and lo.F_A < F_newton < hi.F_A and abs(F_newton - F) <= 0.5 * abs(hi.F_A - lo.F_A):
                F, newton_g = F_newton, g
            else:
                F, newton_g = (lo.F_A * ghi - hi.F_A * glo) / (ghi - glo), 0.0
        elif hi is None:  # still below the target: extrapolate
            if F >= num.tension_max:
                raise _g._Failure(f"|F| never reaches {target:g} N: {st.norm:.3g} N at F_A = {F:.4g} N")
            if F_newton is not None:  # Newton, at most 4x
                F, newton_g = min(num.tension_max, 4.0 * F, F_newton), g
            else:
                newton_g = 0.0
                if prev is not None and g > prev_g:  # secant through the last two states
                    F_new = F + (F - prev.F_A) * (-g) / (g - prev_g)
                elif st.norm > 1e-3:  # through the origin
                    F_new = F * target / st.norm
                else:
                    F_new = 4.0 * F
                F = min(num.tension_max, min(4.0 * F, max(1.25 * F, 1.02 * F_new)))
        else:  # above the target from the first tension: come down
            if F_newton is not None:  # Newton, at most to F / 4
                F, newton_g = max(0.25 * F, F_newton), g
            else:
                newton_g = 0.0
                F = F * max(0.25, min(0.8, target / st.norm * 0.98))
            if F < 1e-3:
                raise _g._Failure("|F| exceeds the target at any tension")
    if found is None:
        raise _g._Failure(f"the tension search did not converge in {num.search_max_iter} settled states")
    return found


def tension_slope(sim: "GraspSimulator", st: "_State") -> float | None:
    """d|F|/dF_A at the settled state ``st`` (``d`` there, forwarded at st.F_A), from the static
    solve's last Jacobian: the residual with the tension raised by SLOPE_STEP x F_A, one Newton
    step from st.qpos, and |F| there. None where there is no Jacobian or no contact. Leaves ``d``
    at ``st``, forwarded (3 forward passes in all)."""
    J_pinv = sim._J_pinv
    if J_pinv is None or st.norm <= 0.0 or st.F_A <= 0.0:
        return None
    d = sim.d
    dF = SLOPE_STEP * st.F_A
    if st.F_A + dF > sim.num.tension_max:  # the actuator's ctrlrange: lower it instead
        dF = -dF
    try:
        sim._set_tension(st.F_A + dF)
        mujoco.mj_forwardSkip(sim.m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
        sim.forwards += 1
        r = d.qfrc_smooth + d.qfrc_constraint
        sim.residual(st.qpos + np.array(linalg.neg_matvec(J_pinv.tolist(), r.tolist())))  # no BLAS
        up = sim.measure(st.F_A + dF)
    finally:
        sim._restore(st)
    slope = (up.norm - st.norm) / dF
    return slope if math.isfinite(slope) else None
