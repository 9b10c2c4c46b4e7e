"""The grasp simulation: a compiled scene -> the tendon tension at |F| = F_C and the forces.

Protocol (reasons in docs/model.md, the measurements in docs/notebook/):

1. The hand starts open, at rest, the object at its start height.
2. For a tension F_A, the dynamics (damped, frictionless) runs until every
   velocity is small, then a static solve (Newton on the net generalized
   force at zero velocity) finds the equilibrium exactly. Only such settled
   states are ever measured.
3. The tension is searched for |F|(F_A) = F_C: from a settled state in contact,
   a Newton step in F_A, d|F|/dF_A from the linearised equilibrium (the static
   solve's last Jacobian, the tension raised by SLOPE_STEP); without a slope, or
   where the Newton step would leave a bracket, extrapolation until the target
   is bracketed by settled states on both sides, then Illinois regula falsi.
   Each new tension starts from the last settled state.
4. At the answer, the grasp is settled again from the open hand with the
   final tension applied at once and, where the forces depend on the object's
   height, from the answer with the object moved down and up; if any of these
   lands on a different equilibrium, the design has more than one settled
   state and is infeasible.

With contact friction (``Numerics.contact_friction``) the loading path is part of
the definition: no static solve and no Newton steps (the settled state of the dynamics, at rest, is
the answer), every tension is loaded from the last settled state below the
target, and step 4 becomes a repeatability check: the search again from two
other first tensions, F_A and the forces compared (docs/model.md, "Contact
friction and the pinch start").
"""

from __future__ import annotations

import ctypes
import dataclasses
import math

import mujoco
import numpy as np

from . import linalg, loading_path, native
from .builder import GraspModel
from .numerics import Numerics, contact_force_norm, contact_friction_on, default_config, slow_closing


@dataclasses.dataclass(frozen=True)
class GraspResult:
    """The outcome of one grasp. Forces in N, angles in rad, lengths in m."""

    object: str
    feasible: bool
    reason: str  # '' when feasible
    violation: float  # N, how far |F| is from reaching F_C (0 when feasible)
    F_A: float  # tension in each tendon at the reported state
    forces: dict[str, float]  # F0, FL1..FL3, FR1..FR3 (normal forces)
    norm: float  # |F| of (F0, FL1, FL2, FL3): their sum by default (Numerics.force_norm)
    std: float  # population standard deviation of (F0, FL1, FL2, FL3)
    q: tuple[tuple[float, ...], tuple[float, ...]]  # settled joint angles, (left, right) x (1, 2, 3)
    object_z: float  # settled object centre height
    penetration: float  # deepest contact penetration at the reported state
    steps: int  # mj_step calls
    forwards: int  # mj_forward calls (static solves, measurement)
    gaps: dict[str, float] = dataclasses.field(
        default_factory=dict
    )  # m, object to palm ('F0') / left phalanx ('FL1'..)
    # With contact friction: (max - min) / median of F_A over the perturbed loading paths
    # (PATH_STARTS); NaN without friction or when the search itself failed.
    path_spread: float = math.nan
    path_force_spread: float = math.nan  # N: the largest max - min of F0, FL1..FL3 over those paths
    # The uniqueness check not yet run (``solve(defer_unique=True)``): what it needs to run later
    # (``GraspSimulator.check_deferred``); None once it has run or when it was not deferred.
    deferred: "DeferredCheck | None" = dataclasses.field(default=None, compare=False, repr=False)

    @property
    def unchecked(self) -> bool:
        """True while the grasp's uniqueness check is deferred and not yet run: its ``feasible``
        then means "found, not yet known to be the only settled state"."""
        return self.deferred is not None

    @property
    def F_total_actuator(self) -> float:
        """The actuator's total force: it pulls two tendons of tension F_A."""
        return 2.0 * self.F_A

    @property
    def force_vector(self) -> np.ndarray:
        """F = (F0, FL1, FL2, FL3), shape (4,)."""
        return np.array([self.forces[k] for k in ("F0", "FL1", "FL2", "FL3")])


@dataclasses.dataclass(frozen=True)
class DeferredCheck:
    """A uniqueness check put off (``GraspSimulator.solve(defer_unique=True)``): the search's
    answer and MuJoCo's whole integration state at its end (``mjSTATE_INTEGRATION``: positions,
    velocities, controls and the constraint solver's warm start), so that the check, run later on
    the same design in any process, does exactly what it would have done at once."""

    F_A: float
    qpos: tuple[float, ...]
    forces: tuple[float, ...]  # (7,) in FORCE_KEYS order
    norm: float
    penetration: float
    state: tuple[float, ...]  # mj_getState(..., mjSTATE_INTEGRATION)


_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)
_BADQPOS = int(mujoco.mjtWarning.mjWARN_BADQPOS)
_BADQVEL = int(mujoco.mjtWarning.mjWARN_BADQVEL)
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
# N/m: 1 N per mm of hand-object gap. The slope of the tension search below contact onset, of a
# failed grasp's violation and of the contact constraints (evaluate.py) where nothing touches.
GAP_SLOPE = 1e3
FORCE_KEYS = ("F0", "FL1", "FL2", "FL3", "FR1", "FR2", "FR3")
# The uniqueness check (GraspSimulator._second_equilibrium). HEIGHT_PROBE: how far the object is
# moved to look for an equilibrium at another height, 3x the deepest contact penetration at 2 N
# (< 0.2 mm) and small against the objects; UNIQUE_Q_TOL: the same finger angles.
HEIGHT_PROBE = 0.6e-3  # m
SETTLE_LEVER = 0.05  # m: 0.1 rad/s of a joint ~ 5 mm/s of the object
UNIQUE_Q_TOL = 1e-4  # rad
# With contact friction the outcome depends on the loading path, which is part of the definition
# of F_A (docs/model.md, "Contact friction"): the search's staircase of tensions from the open
# hand, each reached from the last settled state below it. The repeatability check runs the search
# again with its first tension scaled by these factors (other staircases) and reports the spread of
# F_A; more than PATH_SPREAD_MAX is infeasible.
PATH_STARTS = (0.9, 1.1)
# Every reason the uniqueness check (frictionless) gives begins with this; no reason of the search does.
NOT_UNIQUE = "more than one"
PATH_SPREAD_MAX = 0.02
# ... and each of the forces F0, FL1..FL3 (whose spread sets σ, an objective) may differ over those
# paths by at most 2 % of F_C (0.04 N at 2 N): F_A alone can agree to 1 % while the split between the
# palm and the phalanges, and σ with it, moves by 0.1 N (measured, docs/notebook/2026-12-16-contact-friction.md).
PATH_FORCE_SPREAD_MAX = 0.02  # x F_C
# The static solve's least-squares step drops the singular values of the Jacobian at or below
# PINV_RCOND x the largest (lstsq's rule; numpy's pinv default is 1e-15).
PINV_RCOND = 1e-10
# The tension search's Newton step (GraspSimulator._tension_slope): d|F|/dF_A from the linearised
# equilibrium at F_A (1 + SLOPE_STEP).
SLOPE_STEP = 1e-2
# The slow close's convergence check: at half its step control F_A must agree within this (0.5 %,
# model-conventions.md's bound on the loading schedule).
CLOSING_AGREE = 5e-3


def _steps(duration: float, timestep: float) -> int:
    """The number of steps of ``timestep`` that cover ``duration`` (s), at least one."""
    return max(1, int(round(duration / timestep)))


class _Failure(Exception):
    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclasses.dataclass
class _State:
    F_A: float
    qpos: np.ndarray
    forces: np.ndarray  # (7,) in FORCE_KEYS order
    norm: float
    penetration: float
    gaps: dict[str, float] | None = None  # m, object to palm / left phalanges; computed on demand


class GraspSimulator:
    """Runs the grasp protocol on one compiled scene, reusing its MjData."""

    def __init__(self, gm: GraspModel, *, numerics: Numerics | None = None, data: mujoco.MjData | None = None):
        if gm.obj is None:
            raise ValueError("a grasp needs a scene with an object")
        self.num = numerics or default_config()
        self.m = gm.model
        self.d = data if data is not None else mujoco.MjData(self.m)
        m = self.m
        nv = m.nv
        # geom id -> slot in FORCE_KEYS (-1: not part of F, e.g. finger-finger contact)
        slot = -np.ones(m.ngeom, dtype=int)
        self._slot = slot
        ph = gm.phalanx_geoms
        slot[gm.palm_geom] = 0
        slot[ph[0]] = [1, 2, 3]
        slot[ph[1]] = [4, 5, 6]
        self._slot_list = slot.tolist()
        # a live view of MuJoCo's warning counters (mj_resetData clears them in place)
        self._warnings = self.d.warning.number
        self._nv = nv
        # Budgets are simulated time, not steps, so that a smaller time step gets as long to settle.
        self._dt = float(self.m.opt.timestep)
        self._friction = self.num.tendon_friction > 0.0
        self._contact_friction = contact_friction_on(self.num)
        self._slow = slow_closing(self.num)
        self._object_dof = int(gm.object_dof)
        # the static solve's finite-difference step: the slow close's is finer (its contacts carry
        # from 0 N up, where 1e-7 crosses a contact's onset; docs/model.md, "The loading path")
        self._fd_eps = self.num.closing_fd_eps if self._slow else self.num.fd_eps
        # Directions of the static solve's finite differences, (nv, k): every coordinate, or,
        # with the fingers coupled as mirror images, each joint pair moved together and the
        # object (4 instead of 7 forward passes per Jacobian; the coupled fingers never leave
        # the mirror-symmetric subspace, where the residual's antisymmetric part is zero).
        if m.nq != nv:  # pragma: no cover - the scene has only hinge and slide joints
            raise ValueError("the static solve assumes nq == nv")
        if self.num.enforce_symmetry:
            self._fd_basis = np.zeros((nv, 4))
            for i in range(3):
                self._fd_basis[gm.finger_dofs[:, i], i] = 1.0
            self._fd_basis[gm.object_dof, 3] = 1.0
        else:
            self._fd_basis = np.eye(nv)
        self._fd_basis_rows = self._fd_basis.tolist()
        self._J_pinv: np.ndarray | None = None  # (nv, nv): the last static solve's basis @ pinv(J) (its Newton slope)
        # The compiled static solve where it is built and applies (not with tendon friction, whose
        # residual updates the tensions in Python); the same bits as the Python path.
        lib = native.library()
        self._native = lib if lib is not None and not self._friction and nv <= lib.gripperopt_max_nv() else None
        self._basis_c = np.ascontiguousarray(self._fd_basis, dtype=np.float64)
        self._jp_c = np.zeros((nv, nv))
        dbl = ctypes.POINTER(ctypes.c_double)
        self._native_args = (self._basis_c.ctypes.data_as(dbl), self._jp_c.ctypes.data_as(dbl))
        self._native_have = ctypes.c_int(0)
        self._native_forwards = ctypes.c_longlong(0)
        # the compiled contact sums (measure), with or without tendon friction
        self._lib = lib
        self._object_geom = int(gm.object_geom)
        self._slot_c = np.ascontiguousarray(slot, dtype=np.intc)
        self._forces_c = np.zeros(7)
        self._deepest_c = ctypes.c_double(0.0)
        # The settle test compares joint velocities (rad/s) and the object's velocity over a
        # finger-sized lever (m/s / SETTLE_LEVER) with one threshold.
        self._vel_scale = np.ones(self.m.nv)
        self._vel_scale[gm.object_dof] = 1.0 / SETTLE_LEVER
        self._set_budgets(self._dt)
        self.rebind(gm)

    def rebind(self, gm: GraspModel) -> "GraspSimulator":
        """This simulator on ``gm``, the design just loaded into the same compiled scene (a
        SceneCache's model and data), in the state a new ``GraspSimulator(gm, data=...)`` starts
        in: what depends on the design is set again; what depends only on the scene's structure
        (the force slots, the Jacobian's directions, the compiled solve's buffers, the budgets)
        is kept (~0.1 ms a grasp). Returns itself."""
        if gm.model is not self.m:
            raise ValueError("rebind needs a design loaded into this simulator's own model (SceneCache.load)")
        self.gm = gm
        self.steps = 0
        self.forwards = 0
        self._qrest = self.m.qpos0.copy()
        # The object is out of reach when its lowest point is above every point a finger can
        # reach from joint 1 (which is at z = 0), with 1 mm to spare.
        assert gm.obj is not None, "a grasp needs an object in the scene"
        self._z_escape = gm.obj.bottom_offset + gm.layout.reach + 1e-3
        self._best: _State | None = None  # the settled state closest to F_C so far (solve)
        self._F_A = 0.0
        self._J_pinv = None
        if self._slow:  # the slow close's object damping (numerics.closing_object_damping)
            self.m.dof_damping[self._object_dof] = self.num.closing_object_damping
        self._jp_c[:] = 0.0
        self._native_have.value = 0
        self._native_forwards.value = 0
        return self

    # -- low-level -------------------------------------------------------------------------
    def reset(self) -> None:
        mujoco.mj_resetData(self.m, self.d)

    def _set_tension(self, F_A: float) -> None:
        """Applies the actuator tension F_A; with tendon friction, each segment's tension from the
        path at the current positions (computed here if the caller has not)."""
        self._F_A = F_A
        if self._slow:
            self.d.qfrc_applied[self._object_dof] = -loading_path.HOLD_DOWN
        if self._friction:
            mujoco.mj_fwdPosition(self.m, self.d)
            self.d.ctrl[self.gm.actuators] = self.segment_tensions(F_A)
        else:
            self.d.ctrl[self.gm.actuators] = F_A

    def _update_friction(self) -> None:
        """Segment tensions from the path as it is now (the last kinematics computed)."""
        self.d.ctrl[self.gm.actuators] = self.segment_tensions(self._F_A)

    def tendon_turns(self, side: int) -> np.ndarray:
        """Phi_j (rad), shape (3,): how much the tendon of ``side`` (0 left, 1 right) turns between
        the actuator and the part that crosses joint j (over the palm exit, the joint circles and
        the pulleys before it), from the path MuJoCo computed at the last kinematics.

        The actuator pulls straight down from the palm exit. A wrap around a circle turns the
        tendon by the angle between the straight parts before and after it."""
        d = self.d
        t = int(self.gm.tendons[side])
        adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
        # (the bindings shape these (nwrap, 2 x ...); ten_wrapadr indexes the flat arrays)
        pts = d.wrap_xpos.reshape(-1, 3)[adr : adr + num][::-1][:, [0, 2]]  # actuator -> fingertip, (x, z)
        objs = d.wrap_obj.reshape(-1)[adr : adr + num][::-1]
        # the path's sites, actuator -> fingertip: exit, p1a, p1b, p2a, p2b, p3a, p3b; the
        # others are tangent points on circles (wrap_obj = the geom id)
        site_at = np.flatnonzero(objs == -1)
        a = np.array([0.0, 1.0])  # the last straight part's direction: from the actuator up into the exit
        turn_to = np.zeros(len(pts))  # turning accumulated on arriving at each point and leaving it
        total = 0.0
        for k in range(len(pts) - 1):
            if objs[k] >= 0 and objs[k + 1] == objs[k]:  # an arc on a circle: no straight part
                turn_to[k + 1] = total
                continue
            v = pts[k + 1] - pts[k]
            v = v / np.linalg.norm(v)
            total += math.atan2(abs(a[0] * v[1] - a[1] * v[0]), float(a @ v))
            turn_to[k] = total
            a = v
        # the part crossing joint 1 starts at the point before p1a; joint 2's at p1b, joint 3's at p2b
        p1a, p1b, p2b = site_at[1], site_at[2], site_at[4]
        return np.array([turn_to[p1a - 1], turn_to[p1b], turn_to[p2b]])

    def segment_tensions(self, F_A: float) -> np.ndarray:
        """Tension of each tendon part crossing joint j (N), shape (2, 3): F_A e^(-mu Phi_j)."""
        mu = self.num.tendon_friction
        return np.array([F_A * np.exp(-mu * self.tendon_turns(side)) for side in (0, 1)])

    def _check_finite(self) -> None:
        """MuJoCo resets the state itself when qpos, qvel or qacc go bad and only counts a
        warning, so a diverged simulation would look like the open hand: check the counts."""
        w = self._warnings
        if w[_BADQPOS] or w[_BADQVEL] or w[_BADQACC]:
            raise _Failure("simulation unstable: MuJoCo reset a NaN or huge state")

    def _advance(self, nstep: int) -> None:
        mujoco.mj_step(self.m, self.d, nstep=nstep)
        self.steps += nstep
        self._check_finite()
        self._check_escape()

    def _check_escape(self) -> None:
        if self.gm.start_z + self.d.qpos[self.gm.object_qadr] > self._z_escape:
            raise _Failure("object ejected: the fingers push it out of the hand")

    def settle(self, F_A: float, qvel: float | None = None) -> bool:
        """Runs the dynamics at tension F_A until every |qvel| < ``qvel`` (default settle_qvel),
        for at most settle_max_time of simulated time. True if settled."""
        qvel = self.num.settle_qvel if qvel is None else qvel
        self._set_tension(F_A)
        limit, chunk = self._settle_limit, self._settle_chunk
        v, scale = self.d.qvel, self._vel_scale
        taken = 0
        while taken < limit:
            self._advance(chunk)
            if self._friction:
                self._update_friction()
            taken += chunk
            if (np.abs(v) * scale).max() < qvel:
                return True
        return False

    def residual(self, qpos: np.ndarray) -> np.ndarray:
        """Net generalized force at qpos and zero velocity, shape (nv,): N·m for joints, N for z."""
        d = self.d
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.m, d)
        self.forwards += 1
        if self._friction:  # the tensions at this path, then the forces again
            self._update_friction()
            mujoco.mj_forwardSkip(self.m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
        return d.qfrc_smooth + d.qfrc_constraint

    def static_solve(self) -> bool:
        """The static solve (``_static_solve_python``), compiled where available: True if converged."""
        if self._native is not None:
            return self._static_solve_native()
        return self._static_solve_python()

    def _static_solve_native(self) -> bool:
        """``_static_solve_python`` in C (``_static_native.c``): the same steps, bits and counts."""
        self._J_pinv = None
        num = self.num
        have, fw = self._native_have, self._native_forwards
        fw.value = 0
        basis, jp = self._native_args
        lib = self._native
        assert lib is not None  # only called when the compiled solve is used
        rc = lib.gripperopt_static_solve(
            self.m._address,
            self.d._address,
            basis,
            self._basis_c.shape[1],
            int(num.static_max_iter),
            float(num.static_tol),
            float(self._fd_eps),
            PINV_RCOND,
            jp,
            ctypes.byref(have),
            ctypes.byref(fw),
        )
        self.forwards += fw.value
        if rc == -1:
            raise _Failure("simulation unstable: NaN in the static solve")
        if rc < 0:  # pragma: no cover - __init__ checks the sizes
            raise RuntimeError(
                f"the compiled static solve refused nv = {self._nv}, basis width "
                f"{self._basis_c.shape[1]}: allowed nv <= {lib.gripperopt_max_nv()}"
            )
        if rc == 1 and have.value:
            self._J_pinv = self._jp_c.copy()
        return rc == 1

    def _static_solve_python(self) -> bool:
        """Newton on the net generalized force from the current state. True if converged.

        The finite-difference Jacobian is kept while it keeps the residual falling fast
        (chord steps) and rebuilt when it does not. On success ``d`` is at the solution and
        ``_J_pinv`` is the last least-squares operator used, (nv, nv): basis @ pinv(J), or None
        if none was built. The linear algebra is linalg's, not BLAS: the same bits on every
        machine (docs/model.md, "The BLAS-free static solve").
        """
        self._J_pinv = None
        num = self.num
        q = self.d.qpos.copy()
        r = self.residual(q)
        basis = self._fd_basis
        basis_rows = self._fd_basis_rows
        J = np.empty((self._nv, basis.shape[1]))
        fresh = False
        have_J = False
        J_pinv = None
        converged = False
        for _ in range(num.static_max_iter):
            rn = np.abs(r).max()
            if not math.isfinite(rn):
                raise _Failure("simulation unstable: NaN in the static solve")
            if rn < num.static_tol:
                converged = True
                break
            if not have_J:
                for k in range(basis.shape[1]):
                    J[:, k] = (self.residual(q + self._fd_eps * basis[:, k]) - r) / self._fd_eps
                # the least-squares (minimum-norm) step of lstsq(J, r, rcond=PINV_RCOND), kept as
                # the operator basis @ pinv(J) so that chord steps cost a matrix-vector product
                J_pinv = linalg.matmul_rows(basis_rows, linalg.pinv_rows(J.tolist(), PINV_RCOND))
                have_J = fresh = True
            assert J_pinv is not None  # made above on the first iteration (have_J)
            dq = np.array(linalg.neg_matvec(J_pinv, r.tolist()))
            step = 1.0
            for _ls in range(8):
                q_new = q + step * dq
                r_new = self.residual(q_new)
                rn_new = np.abs(r_new).max()
                if rn_new < rn:
                    break
                step *= 0.5
            else:
                if fresh:
                    self.residual(q)
                    return False
                have_J = False  # a stale Jacobian: rebuild it and try again from q
                self.residual(q)
                continue
            if rn_new > 0.25 * rn:
                have_J = False
            fresh = False
            q, r = q_new, r_new
        else:
            converged = bool(np.abs(r).max() < num.static_tol)
        if converged and J_pinv is not None:
            self._J_pinv = np.array(J_pinv)
        return converged

    def _tension_slope(self, st: _State) -> float | None:
        """d|F|/dF_A at the settled state ``st`` (``d`` there, forwarded at st.F_A), from the static
        solve's last Jacobian: the residual with the tension raised by SLOPE_STEP x F_A, one Newton
        step from st.qpos, and |F| there. None where there is no Jacobian or no contact. Leaves ``d``
        at ``st``, forwarded (3 forward passes in all)."""
        J_pinv = self._J_pinv
        if J_pinv is None or st.norm <= 0.0 or st.F_A <= 0.0:
            return None
        d = self.d
        dF = SLOPE_STEP * st.F_A
        if st.F_A + dF > self.num.tension_max:  # the actuator's ctrlrange: lower it instead
            dF = -dF
        try:
            self._set_tension(st.F_A + dF)
            mujoco.mj_forwardSkip(self.m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
            self.forwards += 1
            r = d.qfrc_smooth + d.qfrc_constraint
            self.residual(st.qpos + np.array(linalg.neg_matvec(J_pinv.tolist(), r.tolist())))  # no BLAS
            up = self.measure(st.F_A + dF)
        finally:
            self._restore(st)
        slope = (up.norm - st.norm) / dF
        return slope if math.isfinite(slope) else None

    def _note_best(self, st: _State) -> None:
        """Keeps ``st`` if it is the settled state closest to F_C so far (a failure reports it)."""
        best = self._best
        if best is None or abs(st.norm - self.num.force_target) < abs(best.norm - self.num.force_target):
            self._best = st

    def _search_value(self, st: _State) -> float:
        """The function whose root the tension search finds, N: |F| - F_C in contact, and below
        contact onset -(F_C + 1 N per mm of hand-object gap), so that it keeps a slope where
        |F| is flat at zero and meets |F| - F_C continuously when the gap closes."""
        target = self.num.force_target
        if st.norm > 0.0:
            return st.norm - target
        return -(target + GAP_SLOPE * self._object_distance(st))

    def _stays_put(self, tol: float = UNIQUE_Q_TOL) -> bool:
        """True if the dynamics leaves the current static solution where it is (a stable one)."""
        d = self.d
        steps = self._stays_put_steps
        q0 = d.qpos.copy()
        mujoco.mj_step(self.m, d, nstep=steps)
        self.steps += steps
        self._check_finite()
        fq = self.gm.finger_qadr.ravel()
        ok = float(np.max(np.abs(d.qpos[fq] - q0[fq]))) < tol
        d.qpos[:] = q0
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.m, d)
        self.forwards += 1
        return ok

    def measure(self, F_A: float) -> _State:
        """Normal forces per sensor at the current (already forwarded) state: the contact sums
        compiled (``_contacts_native.c``) where built, else :meth:`_contact_sums`; the same bits."""
        if self._lib is not None:
            buf, deepest = self._forces_c, self._deepest_c
            self._lib.gripperopt_contact_forces(
                self.d._address, self._object_geom, self._slot_c.ctypes.data, buf.ctypes.data, ctypes.addressof(deepest)
            )
            forces, deep = buf.tolist(), deepest.value
            pen = max(0.0, -deep) if deep < math.inf else 0.0
        else:
            forces, pen = self._contact_sums()
        norm = contact_force_norm(forces[:4], self.num.force_norm)
        return _State(F_A=F_A, qpos=self.d.qpos.copy(), forces=np.array(forces), norm=norm, penetration=pen)

    def _contact_sums(self) -> tuple[list[float], float]:
        """(forces per FORCE_KEYS slot, penetration) from the contact list, in Python."""
        d = self.d
        forces = [0.0] * 7
        pen = 0.0
        n = d.ncon
        if n:  # a plain loop: a grasp has a dozen contacts, where numpy's per-call cost dominates
            con = d.contact
            efc = d.efc_force
            obj = self.gm.object_geom
            slot = self._slot_list
            deepest = math.inf
            for (g0, g1), adr, dist in zip(con.geom[:n].tolist(), con.efc_address[:n].tolist(), con.dist[:n].tolist()):
                if adr < 0:  # beyond its margin: no constraint row, no force
                    continue
                deepest = min(deepest, dist)
                if g0 == obj:
                    k = slot[g1]
                elif g1 == obj:
                    k = slot[g0]
                else:
                    continue
                if k >= 0:
                    forces[k] += float(efc[adr])
            if deepest < math.inf:
                pen = max(0.0, -deepest)
        return forces, pen

    def equilibrium_at(self, F_A: float) -> _State:
        """Settles at F_A from the current state and solves statically. Raises _Failure.

        If the static solve does not converge from where the dynamics stopped (too far from the
        equilibrium, or a limit cycle of a stiff contact at a large step), the dynamics goes on
        at half the step and a 10x smaller velocity threshold, then at a quarter and 100x,
        each with the same budget of simulated time."""
        dt = self._dt  # settle() applies the tension
        try:
            for attempt in range(3):
                self._set_timestep(dt / 2**attempt)
                if self._contact_friction:
                    # No static solve: with friction the static equations leave the tangential forces
                    # undetermined (any within the cones), and Newton on MuJoCo's soft friction walks to
                    # a state that needs none. The settled state of the loading path is the answer:
                    # every velocity below friction_settle_qvel, then at rest 0.16 s of dynamics must
                    # leave it in place (no slip, no creep beyond UNIQUE_Q_TOL), measured at rest.
                    if self.settle(F_A, self.num.friction_settle_qvel):
                        self.d.qvel[:] = 0.0
                        if self._stays_put():
                            return self.measure(F_A)
                    continue
                settled = self.settle(F_A, self.num.settle_qvel / 10**attempt)
                if self.static_solve() and (settled or self._stays_put()):
                    return self.measure(F_A)
        finally:
            self._set_timestep(dt)
        raise _Failure(f"no settled state at F_A = {F_A:.4g} N (the grasp keeps moving)")

    def _set_timestep(self, dt: float) -> None:
        if self.m.opt.timestep != dt:
            self.m.opt.timestep = dt
            self._set_budgets(dt)

    def _set_budgets(self, dt: float) -> None:
        """The step counts of the time budgets at the time step ``dt``."""
        self._settle_chunk = _steps(self.num.settle_check_time, dt)
        self._settle_limit = _steps(self.num.settle_max_time, dt)
        self._stays_put_steps = _steps(self.num.stays_put_time, dt)
        self._short_settle_steps = _steps(loading_path.SHORT_SETTLE, dt)

    def _forward(self) -> None:
        mujoco.mj_forward(self.m, self.d)
        self.forwards += 1

    # -- the protocol ------------------------------------------------------------------------
    def solve(self, *, defer_unique: bool = False) -> GraspResult:
        """The grasp protocol. ``defer_unique``: without contact friction, stop after the tension
        search and return its answer with the uniqueness check put off (``GraspResult.deferred``;
        :meth:`check_deferred` runs it later and gives what this call would have given at once).
        An optimiser uses it to check only the designs that would survive (docs/optimisation.md)."""
        num = self.num
        self.steps = 0
        self.forwards = 0
        self._best = None
        target, tol = num.force_target, num.force_tol
        spread = force_spread = math.nan
        try:
            if self._slow:
                return self._solve_slow(defer_unique=defer_unique)
            found = self._search(num.tension_start)
            if num.check_unique and defer_unique and not self._contact_friction:
                # d is at the answer (its static solution, forwarded): what the check starts from
                state = np.empty(mujoco.mj_stateSize(self.m, _INTEGRATION))
                mujoco.mj_getState(self.m, self.d, state, _INTEGRATION)
                deferred = DeferredCheck(
                    F_A=found.F_A,
                    qpos=tuple(found.qpos.tolist()),
                    forces=tuple(found.forces.tolist()),
                    norm=found.norm,
                    penetration=found.penetration,
                    state=tuple(state.tolist()),
                )
                return dataclasses.replace(
                    self._result(found, feasible=True, reason="", violation=0.0), deferred=deferred
                )
            if num.check_unique:
                if self._contact_friction:  # repeatability over perturbed loading paths
                    spread, force_spread, reason = self._path_spread(found)
                    if reason:
                        raise _Failure(reason)
                else:
                    second = self._second_equilibrium(found)
                    if second:
                        raise _Failure(second)
                # report the search's state (it meets ||F| - F_C| < eps) and leave d there
                self._restore(found)
            return self._result(
                found, feasible=True, reason="", violation=0.0, path_spread=spread, path_force_spread=force_spread
            )
        except _Failure as e:
            best = self._best
            # How far from feasible: the gap between F_C and the closest |F| of a settled state,
            # never below the tolerance so that a failed grasp always counts as violated.
            gap = abs(target - best.norm) if best is not None else target
            if best is not None and best.norm < 1e-6:
                # No contact at all: add the hand-object distance (1 N per mm), so that
                # the search is guided toward designs that reach the object.
                gap += GAP_SLOPE * self._object_distance(best)
            return self._result(
                best,
                feasible=False,
                reason=e.reason,
                violation=float(max(gap, tol)),
                path_spread=spread,
                path_force_spread=force_spread,
            )

    def _solve_slow(self, *, defer_unique: bool) -> GraspResult:
        """The slow close (loading_path.py) and, with check_unique, its convergence check: the close
        again at half the step control must give F_A within CLOSING_AGREE and the same outcome.
        Raises _Failure (solve() reports it)."""
        num = self.num
        found = loading_path.slow_search(self, dq_max=num.closing_dq)
        if num.check_unique and defer_unique:
            deferred = DeferredCheck(
                F_A=found.F_A,
                qpos=tuple(found.qpos.tolist()),
                forces=tuple(found.forces.tolist()),
                norm=found.norm,
                penetration=found.penetration,
                state=(),
            )
            return dataclasses.replace(self._result(found, feasible=True, reason="", violation=0.0), deferred=deferred)
        if num.check_unique:
            reason = self._closing_converged(found)
            if reason:
                raise _Failure(reason)
        self._restore(found)
        return self._result(found, feasible=True, reason="", violation=0.0)

    def _closing_converged(self, found: _State) -> str:
        """The slow close again at half the step control; '' where it gives the same answer."""
        best = self._best
        half = 0.5 * self.num.closing_dq
        try:
            other = loading_path.slow_search(self, dq_max=half)
        except _Failure as e:
            return f"{NOT_UNIQUE} outcome of the slow close: F_A = {found.F_A:.4g} N, but at half its step {e.reason}"
        finally:
            self._best = best
        tol = 10 * self.num.force_tol
        df = float(np.max(np.abs(other.forces - found.forces)))
        if abs(other.F_A - found.F_A) > CLOSING_AGREE * found.F_A or df > tol:
            return (
                f"{NOT_UNIQUE} answer of the slow close (not converged in its step): F_A = {found.F_A:.4g} N "
                f"at {self.num.closing_dq:g} rad a step, {other.F_A:.4g} N at {half:g} rad "
                f"(forces {df:.3g} N apart)"
            )
        return ""

    def check_deferred(self, result: GraspResult) -> GraspResult:
        """Runs the uniqueness check that ``solve(defer_unique=True)`` put off, on this
        simulator's scene loaded with the same design; returns the result ``solve()`` gives at
        once, bit for bit (the same answer, reason, violation and step count)."""
        dc = result.deferred
        if dc is None:
            return result
        self.steps = 0
        self.forwards = 0
        if self._slow:
            return self._check_deferred_slow(result, dc)
        mujoco.mj_setState(self.m, self.d, np.asarray(dc.state, dtype=float), _INTEGRATION)
        self._F_A = dc.F_A
        found = _State(
            F_A=dc.F_A, qpos=np.array(dc.qpos), forces=np.array(dc.forces), norm=dc.norm, penetration=dc.penetration
        )
        try:
            second = self._second_equilibrium(found)
        except _Failure as e:
            second = e.reason
        if second:
            # as solve()'s failure branch: the answer is the closest settled state (the search's
            # own), its gaps measured there (a forward where the check left d elsewhere)
            forwards = self.forwards + (0 if np.array_equal(self.d.qpos, found.qpos) else 1)
            return dataclasses.replace(
                result,
                feasible=False,
                reason=second,
                violation=float(max(abs(self.num.force_target - dc.norm), self.num.force_tol)),
                steps=result.steps + self.steps,
                forwards=result.forwards + forwards,
                deferred=None,
            )
        self._restore(found)
        return dataclasses.replace(
            result, steps=result.steps + self.steps, forwards=result.forwards + self.forwards, deferred=None
        )

    def _check_deferred_slow(self, result: GraspResult, dc: DeferredCheck) -> GraspResult:
        """check_deferred for the slow close: its convergence check, from the open hand."""
        found = _State(
            F_A=dc.F_A, qpos=np.array(dc.qpos), forces=np.array(dc.forces), norm=dc.norm, penetration=dc.penetration
        )
        self._best = found
        try:
            reason = self._closing_converged(found)
        except _Failure as e:
            reason = e.reason
        self._restore(found)
        if reason:
            return dataclasses.replace(
                result,
                feasible=False,
                reason=reason,
                violation=float(max(abs(self.num.force_target - dc.norm), self.num.force_tol)),
                steps=result.steps + self.steps,
                forwards=result.forwards + self.forwards,
                deferred=None,
            )
        return dataclasses.replace(
            result, steps=result.steps + self.steps, forwards=result.forwards + self.forwards, deferred=None
        )

    def _restore(self, st: _State) -> None:
        """Puts ``d`` at rest at the state ``st`` with its tension applied, forwarded."""
        self.d.qpos[:] = st.qpos
        self.d.qvel[:] = 0.0
        self._set_tension(st.F_A)
        mujoco.mj_forward(self.m, self.d)
        self.forwards += 1

    def _path_spread(self, found: _State) -> tuple[float, float, str]:
        """With contact friction: the search again from the open hand with its first tension scaled
        by each of PATH_STARTS; returns (spread of F_A over the paths, largest spread of F0, FL1..FL3
        (N), '' or the reason the grasp is not repeatable)."""
        states = [found]
        best = self._best
        for k in PATH_STARTS:
            start = self.num.tension_start * k
            try:
                states.append(self._search(start))
            except _Failure as e:
                return (
                    math.nan,
                    math.nan,
                    (
                        f"more than one outcome along the loading path: F_A = {found.F_A:.4g} N "
                        f"starting at {self.num.tension_start:g} N, but starting at {start:g} N "
                        f"{e.reason}"
                    ),
                )
            finally:
                self._best = best
        values = [st.F_A for st in states]
        spread = (max(values) - min(values)) / float(np.median(values))
        forces = np.array([st.forces[:4] for st in states])
        df = forces.max(axis=0) - forces.min(axis=0)
        force_spread = float(df.max())
        if spread > PATH_SPREAD_MAX:
            return (
                spread,
                force_spread,
                (
                    f"F_A depends on the loading path: {min(values):.4g} to {max(values):.4g} N "
                    f"over {len(values)} paths (spread {100 * spread:.2g} % > "
                    f"{100 * PATH_SPREAD_MAX:g} %)"
                ),
            )
        limit = PATH_FORCE_SPREAD_MAX * self.num.force_target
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

    def _search(self, F: float) -> _State:
        """The tension search for |F| = F_C from the open hand, first tension ``F``. Raises _Failure.

        Without contact friction each new tension starts from the last settled state. With it,
        from the last settled state below the target (the open hand before any): every state is
        then the end of a rising staircase of tensions from the open hand, a loading path."""
        num = self.num
        self.reset()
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
            if self._contact_friction:
                if lo is None:
                    self.reset()
                else:
                    self._place_object_moved(lo, 0.0)
            st = self.equilibrium_at(F)
            best = self._best
            if best is None or abs(st.norm - target) < abs(best.norm - target):
                self._best = st
            g = self._search_value(st)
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
            if not self._contact_friction and st.norm > 0.0 and not creeping:
                slope = self._tension_slope(st)
                if slope is not None and slope > 0.0:
                    F_newton = F - g / slope
            if lo is not None and hi is not None:
                if abs(hi.F_A - lo.F_A) < 1e-6 * max(hi.F_A, lo.F_A):
                    raise _Failure(
                        f"|F| jumps from {lo.norm:.3g} to {hi.norm:.3g} N at F_A = {hi.F_A:.4g} N "
                        f"(snap-through): no settled state has |F| = {target:g} N"
                    )
                # Newton where it stays inside the bracket and moves at most half its width (else it
                # is jumping across a change of the contacts), Illinois otherwise
                if (
                    F_newton is not None
                    and lo.F_A < F_newton < hi.F_A
                    and abs(F_newton - F) <= 0.5 * abs(hi.F_A - lo.F_A)
                ):
                    F, newton_g = F_newton, g
                else:
                    F, newton_g = (lo.F_A * ghi - hi.F_A * glo) / (ghi - glo), 0.0
            elif hi is None:  # still below the target: extrapolate
                if F >= num.tension_max:
                    raise _Failure(f"|F| never reaches {target:g} N: {st.norm:.3g} N at F_A = {F:.4g} N")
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
                    raise _Failure("|F| exceeds the target at any tension")
        if found is None:
            raise _Failure(f"the tension search did not converge in {num.search_max_iter} settled states")
        return found

    def _height_of(self, st: _State) -> float:
        """The object's centre height (m) at the state ``st``."""
        return float(self.gm.start_z + st.qpos[self.gm.object_qadr])

    def _place_object_moved(self, st: _State, dz: float) -> None:
        """Puts ``d`` at rest at the state ``st`` with the object moved by ``dz`` (m) along z."""
        self.d.qpos[:] = st.qpos
        self.d.qpos[self.gm.object_qadr] += dz
        self.d.qvel[:] = 0.0

    def _forces_depend_on_height(self, found: _State) -> bool:
        """True if moving the object by +-HEIGHT_PROBE at fixed finger angles changes |F|.

        False for a box squeezed between parallel faces: it is in neutral equilibrium along z
        and any height gives the same forces."""
        d = self.d
        tol = 10 * self.num.force_tol
        try:
            for dz in (-HEIGHT_PROBE, HEIGHT_PROBE):
                self._place_object_moved(found, dz)
                mujoco.mj_forward(self.m, d)
                self.forwards += 1
                if abs(self.measure(found.F_A).norm - found.norm) > tol:
                    return True
            return False
        finally:
            d.qpos[:] = found.qpos

    def _second_equilibrium(self, found: _State) -> str:
        """Looks for another settled state at the answer's tension; '' if none, else the reason.

        Three other starts, each settled and solved at found.F_A: the open hand with the final
        tension applied at once, and (only where the forces depend on the object's height) the
        answer with the object moved down and up by HEIGHT_PROBE. Each must land on the same
        finger angles (within UNIQUE_Q_TOL) and the same forces (each within 10 eps). A state
        at another height with the same forces and angles is the same answer (a box resting on
        the palm with F0 = 0, or squeezed between parallel faces, is neutral along z)."""
        tol = 10 * self.num.force_tol
        fq = self.gm.finger_qadr.ravel()
        z_found = self._height_of(found)
        starts: list[tuple[str, float | None]] = [("loading at once from the open hand", None)]
        height_matters = self._forces_depend_on_height(found)
        if height_matters:
            starts += [(f"object moved {dz * 1e3:+.1f} mm", dz) for dz in (-HEIGHT_PROBE, HEIGHT_PROBE)]
        for label, dz in starts:
            if dz is None:
                self.reset()
            else:
                self._place_object_moved(found, dz)
            try:
                other = self.equilibrium_at(found.F_A)
            except _Failure as e:
                return f"{NOT_UNIQUE} outcome at F_A = {found.F_A:.4g} N: from {label}, {e.reason}"
            dq = float(np.max(np.abs(other.qpos[fq] - found.qpos[fq])))
            df = float(np.max(np.abs(other.forces - found.forces)))
            if dq > UNIQUE_Q_TOL or df > tol:
                return (
                    f"{NOT_UNIQUE} settled state at F_A = {found.F_A:.4g} N: |F| = {found.norm:.4g} N "
                    f"with the object at z = {z_found * 1e3:.2f} mm loading gradually, {other.norm:.4g} N "
                    f"at z = {self._height_of(other) * 1e3:.2f} mm from {label}"
                )
        return ""

    def _gaps(self, st: _State) -> dict[str, float]:
        """Distances (m, >= 0) from the object to the palm and to each left phalanx at ``st``
        (computed once per state)."""
        if st.gaps is not None:
            return st.gaps
        d, gm = self.d, self.gm
        if not np.array_equal(d.qpos, st.qpos):
            d.qpos[:] = st.qpos
            d.qvel[:] = 0.0
            mujoco.mj_forward(self.m, d)
            self.forwards += 1
        geoms = {
            "F0": gm.palm_geom,
            "FL1": gm.phalanx_geoms[0, 0],
            "FL2": gm.phalanx_geoms[0, 1],
            "FL3": gm.phalanx_geoms[0, 2],
        }
        st.gaps = {
            k: max(0.0, float(mujoco.mj_geomDistance(self.m, d, gm.object_geom, int(g), 0.5, None)))
            for k, g in geoms.items()
        }
        return st.gaps

    def _object_distance(self, st: _State) -> float:
        """Smallest distance (m) between the object and any left phalanx at the state ``st``."""
        g = self._gaps(st)
        return min(g["FL1"], g["FL2"], g["FL3"])

    def _result(
        self,
        st: _State | None,
        *,
        feasible: bool,
        reason: str,
        violation: float,
        path_spread: float = math.nan,
        path_force_spread: float = math.nan,
    ) -> GraspResult:
        gm = self.gm
        assert gm.obj is not None  # __init__ refused a scene without one
        name = gm.obj.name
        if st is None:
            # No settled state at all: report the gaps of the open hand, so that the contact
            # constraints still slope toward designs whose hand reaches the object.
            self.reset()
            mujoco.mj_forward(self.m, self.d)
            forces = {k: 0.0 for k in FORCE_KEYS}
            q: tuple[tuple[float, ...], tuple[float, ...]] = ((math.nan,) * 3, (math.nan,) * 3)
            gaps = self._gaps(self.measure(math.nan))
            return GraspResult(
                name,
                feasible,
                reason,
                violation,
                math.nan,
                forces,
                0.0,
                0.0,
                q,
                math.nan,
                0.0,
                self.steps,
                self.forwards,
                gaps,
            )
        F = st.forces
        gaps = self._gaps(st)
        q = (tuple(float(v) for v in st.qpos[gm.finger_qadr[0]]), tuple(float(v) for v in st.qpos[gm.finger_qadr[1]]))
        z = self._height_of(st)
        return GraspResult(
            object=name,
            feasible=feasible,
            reason=reason,
            violation=violation,
            F_A=float(st.F_A),
            forces={k: float(v) for k, v in zip(FORCE_KEYS, F)},
            norm=st.norm,
            std=float(np.std(F[:4])),
            q=q,
            object_z=z,
            penetration=st.penetration,
            steps=self.steps,
            forwards=self.forwards,
            gaps=gaps,
            path_spread=path_spread,
            path_force_spread=path_force_spread,
        )
