"""The grasp simulation: a compiled scene -> the tendon tension at |F| = F_C and the forces.

``GraspSimulator`` is the physics of one grasp (reasons in docs/model.md, the measurements in docs/notebook/): the
tension applied, the damped dynamics run until every velocity is small (``settle``), the static
solve (Newton on the net generalized force at zero velocity, compiled where built), the contact
sums (``measure``), and ``solve``, which runs the grasp protocol and turns its outcome into a
``GraspResult``. The protocol is in its own modules:

- how the tension reaches F_A (``Numerics.closing``): fast_close.py (the default: a first
  tension at once, then a Newton/Illinois search between settled states) or loading_path.py (the
  slow close, the quasi-static loading path from the open hand);
- the checks of the answer, grasp_checks.py: the fast close's uniqueness check (other starts at
  the answer's tension), the repeatability over perturbed loading paths with contact friction,
  the slow close's convergence in its step.

Only settled states are ever measured. With contact friction (``Numerics.contact_friction``)
there is no static solve: the settled state of the dynamics, at rest, is the answer, and every
tension is loaded from the last settled state below the target (docs/model.md, "Contact friction
and the pinch start").
"""

from __future__ import annotations

import ctypes
import dataclasses
import math

import mujoco
import numpy as np

from . import fast_close, grasp_checks, linalg, loading_path, native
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
    state: tuple[float, ...]  # mj_getState(..., mjSTATE_INTEGRATION); () for the slow close
    # the slow close: its path's first state (loading_path.first_state), where the check's closes start
    start: "DeferredCheck | None" = None

    @classmethod
    def at(cls, st: "_State", state: tuple[float, ...] = (), start: "DeferredCheck | None" = None) -> "DeferredCheck":
        """What a check put off at the answer ``st`` needs (``state``: MuJoCo's, where it starts
        there; ``start``: the slow close's first state, with its ``state``)."""
        return cls(
            F_A=st.F_A,
            qpos=tuple(st.qpos.tolist()),
            forces=tuple(st.forces.tolist()),
            norm=st.norm,
            penetration=st.penetration,
            state=state,
            start=start,
        )

    def path_start(self) -> "loading_path.PathStart | None":
        """The slow close's first state as ``loading_path.slow_search`` takes it (None: made again)."""
        if self.start is None:
            return None
        return self.start.answer(), np.asarray(self.start.state, dtype=float)

    def answer(self) -> "_State":
        """The search's answer, as the check sees it."""
        return _State(
            F_A=self.F_A,
            qpos=np.array(self.qpos),
            forces=np.array(self.forces),
            norm=self.norm,
            penetration=self.penetration,
        )


_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)
_BADQPOS = int(mujoco.mjtWarning.mjWARN_BADQPOS)
_BADQVEL = int(mujoco.mjtWarning.mjWARN_BADQVEL)
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
# N/m: 1 N per mm of hand-object gap. The slope of the tension search below contact onset, of a
# failed grasp's violation and of the contact constraints (evaluate.py) where nothing touches.
GAP_SLOPE = 1e3
FORCE_KEYS = ("F0", "FL1", "FL2", "FL3", "FR1", "FR2", "FR3")
# The uniqueness check (grasp_checks.second_equilibrium). HEIGHT_PROBE: how far the object is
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
# With contact friction a state the settle test accepts may still creep (MuJoCo's friction is soft):
# the answer is held CREEP_HOLD s more at its tension and |F| may move by at most CREEP_MAX of itself
# (model-conventions.md's 0.5 %), else it is not settled (grasp_checks.creep).
CREEP_HOLD = 1.0  # s
CREEP_MAX = 5e-3
# The static solve's least-squares step drops the singular values of the Jacobian at or below
# PINV_RCOND x the largest (lstsq's rule; numpy's pinv default is 1e-15).
PINV_RCOND = 1e-10
# The slow close's convergence check: at half its step control F_A must agree within this (0.5 %,
# model-conventions.md's bound on the loading schedule).
CLOSING_AGREE = 5e-3
# The slow close's convergence check halves its step while the last two closes disagree, at most this
# many times (closing_dq / 2, / 4, / 8): the answer is the coarser of the first two that agree. 3 since
# 2026-12-24 (2 before): shipped 24's cylinder gives 15.55 N at 0.01 rad a step and 10.69 N at 0.005
# and 0.0025 rad, the staircase's 10.69 N at x1.004 down to x1.0005 (docs/model.md).
CLOSING_HALVINGS = 3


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
        # N along -z on the object in the slow close, where it has no weight (numerics.object_weight,
        # which the model carries as gravity on the object alone: builder.add_weight)
        self._hold_down = loading_path.HOLD_DOWN if self._slow and not self.num.object_weight else 0.0
        if self._contact_friction and m.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            # measure() reads each contact's normal force as its first constraint row: right for
            # elliptic cones (and condim 1), a quarter of it for a pyramid's edge here (docs/model.md)
            raise ValueError(
                f"contact friction needs elliptic cones (the normal force is each contact's first "
                f"constraint row); the model has cone = {mujoco.mjtCone(m.opt.cone).name}"
            )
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
        self._object_parts = loading_path.object_parts(m, self._object_geom) if self._slow else ()
        self._drop_fromto = np.zeros(6)  # loading_path._drop_move's nearest-point segment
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
        if self._slow:  # the slow close's dampings (numerics.closing_object_damping, closing_joint_damping)
            self.m.dof_damping[self._object_dof] = self.num.closing_object_damping
            self.m.dof_damping[gm.finger_dofs.ravel()] = self.num.closing_joint_damping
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
        if self._hold_down:
            self.d.qfrc_applied[self._object_dof] = -self._hold_down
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
        mujoco.mj_forward(self.m, d)  # inline: the Python static solve's inner loop
        self.forwards += 1
        if self._friction:  # the tensions at this path, then the forces again
            self._update_friction()
            mujoco.mj_forwardSkip(self.m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
        return d.qfrc_smooth + d.qfrc_constraint

    def static_solve(self, warm: np.ndarray | None = None) -> bool:
        """The static solve (``_static_solve_python``), compiled where available: True if converged."""
        if self._native is not None:
            return self._static_solve_native(warm)
        return self._static_solve_python(warm)

    def _static_solve_native(self, warm: np.ndarray | None = None) -> bool:
        """``_static_solve_python`` in C (``_static_native.c``): the same steps, bits and counts."""
        self._J_pinv = None
        if warm is not None:
            self._jp_c[:] = warm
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
            int(warm is not None),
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

    def _static_solve_python(self, warm: np.ndarray | None = None) -> bool:
        """Newton on the net generalized force from the current state. True if converged.

        The finite-difference Jacobian is kept while it keeps the residual falling fast
        (chord steps) and rebuilt when it does not. On success ``d`` is at the solution and
        ``_J_pinv`` is the last least-squares operator used, (nv, nv): basis @ pinv(J), or None
        if none was built. ``warm``: an operator to start from (an earlier solve's ``_J_pinv``,
        near this state), kept as a chord step's is: rebuilt where it stops the residual falling
        fast or its step fails; None (the default) builds one first. The linear algebra is
        linalg's, not BLAS: the same bits on every machine (docs/model.md, "The BLAS-free static
        solve").
        """
        self._J_pinv = None
        num = self.num
        q = self.d.qpos.copy()
        r = self.residual(q)
        basis = self._fd_basis
        basis_rows = self._fd_basis_rows
        J = np.empty((self._nv, basis.shape[1]))
        fresh = False
        have_J = warm is not None
        J_pinv = None if warm is None else warm.tolist()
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
        self._forward()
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
        """mj_forward at the current state, counted."""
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
            found = fast_close.search(self, num.tension_start)
            if num.check_unique and defer_unique and not self._contact_friction:
                # d is at the answer (its static solution, forwarded): what the check starts from
                state = np.empty(mujoco.mj_stateSize(self.m, _INTEGRATION))
                mujoco.mj_getState(self.m, self.d, state, _INTEGRATION)
                deferred = DeferredCheck.at(found, tuple(state.tolist()))
                return dataclasses.replace(
                    self._result(found, feasible=True, reason="", violation=0.0), deferred=deferred
                )
            if num.check_unique:
                if self._contact_friction:  # no creep, and the same over perturbed loading paths
                    creep = grasp_checks.creep(self, found)
                    if creep:
                        raise _Failure(creep)
                    spread, force_spread, reason = grasp_checks.path_spread(self, found)
                    if reason:
                        raise _Failure(reason)
                else:
                    second = grasp_checks.second_equilibrium(self, found)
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
        """The slow close (loading_path.py) and, with check_unique, its convergence check
        (grasp_checks.closing_refined: the close again at half the step, and at half that while two
        disagree); run at once, the check is the deferred one run now, so both give the same bits.
        Raises _Failure (solve() reports it)."""
        num = self.num
        first, state = loading_path.first_state(self)
        found = loading_path.slow_search(self, dq_max=num.closing_dq, start=(first, state))
        if num.check_unique:
            result = self._result(found, feasible=True, reason="", violation=0.0)
            start = DeferredCheck.at(first, tuple(state.tolist()))
            result = dataclasses.replace(result, deferred=DeferredCheck.at(found, start=start))
            return result if defer_unique else self.check_deferred(result)
        self._restore(found)
        return self._result(found, feasible=True, reason="", violation=0.0)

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
        found = dc.answer()
        try:
            second = grasp_checks.second_equilibrium(self, found)
        except _Failure as e:
            second = e.reason
        if second:
            # as solve()'s failure branch: the answer is the closest settled state (the search's
            # own), its gaps measured there (a forward where the check left d elsewhere)
            forwards = self.forwards + (0 if np.array_equal(self.d.qpos, found.qpos) else 1)
            return self._checked(result, dc, second, forwards)
        self._restore(found)
        return self._checked(result, dc, "", self.forwards)

    def _checked(self, result: GraspResult, dc: DeferredCheck, reason: str, forwards: int) -> GraspResult:
        """``result`` once its deferred check has run: failed with ``reason`` (the violation as
        solve()'s failure branch gives it) or as it was, the check's steps and forwards added."""
        out = dataclasses.replace(
            result, steps=result.steps + self.steps, forwards=result.forwards + forwards, deferred=None
        )
        if not reason:
            return out
        violation = float(max(abs(self.num.force_target - dc.norm), self.num.force_tol))
        return dataclasses.replace(out, feasible=False, reason=reason, violation=violation)

    def _check_deferred_slow(self, result: GraspResult, dc: DeferredCheck) -> GraspResult:
        """check_deferred for the slow close: its convergence check, from the open hand. Where the
        first half step disagrees and a finer pair agrees, the answer is that pair's (the result is
        made again from it, with the first close's steps and forwards)."""
        found = self._best = dc.answer()
        try:
            answer, reason = grasp_checks.closing_refined(self, found, start=dc.path_start())
        except _Failure as e:
            answer, reason = found, e.reason
        self._restore(answer)
        if answer is not found:
            again = self._result(answer, feasible=True, reason="", violation=0.0)
            result = dataclasses.replace(again, steps=result.steps, forwards=result.forwards)
        return self._checked(result, dc, reason, self.forwards)

    def _restore(self, st: _State) -> None:
        """Puts ``d`` at rest at the state ``st`` with its tension applied, forwarded."""
        self.d.qpos[:] = st.qpos
        self.d.qvel[:] = 0.0
        self._set_tension(st.F_A)
        self._forward()

    def _height_of(self, st: _State) -> float:
        """The object's centre height (m) at the state ``st``."""
        return float(self.gm.start_z + st.qpos[self.gm.object_qadr])

    def _place_object_moved(self, st: _State, dz: float) -> None:
        """Puts ``d`` at rest at the state ``st`` with the object moved by ``dz`` (m) along z."""
        self.d.qpos[:] = st.qpos
        self.d.qpos[self.gm.object_qadr] += dz
        self.d.qvel[:] = 0.0

    def _gaps(self, st: _State) -> dict[str, float]:
        """Distances (m, >= 0) from the object to the palm and to each left phalanx at ``st``
        (computed once per state)."""
        if st.gaps is not None:
            return st.gaps
        d, gm = self.d, self.gm
        if not np.array_equal(d.qpos, st.qpos):
            d.qpos[:] = st.qpos
            d.qvel[:] = 0.0
            self._forward()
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
