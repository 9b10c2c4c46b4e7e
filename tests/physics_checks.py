"""Independent checks of a settled grasp, computed from geometry, not from MuJoCo's Jacobians."""

from __future__ import annotations

import mujoco
import numpy as np

from gripperopt import GraspSimulator


def tendon_moment_arms_fd(sim: GraspSimulator, side: int = 1, eps: float = 1e-7) -> np.ndarray:
    """-dL/dq_i of the tendon of one finger (row 0 left, 1 right) by central differences, m, shape (3,)."""
    m, d, gm = sim.m, sim.d, sim.gm
    q0 = d.qpos.copy()
    ten = gm.tendons[side]
    arms = np.zeros(3)
    for i in range(3):
        lengths = []
        for sgn in (+1, -1):
            d.qpos[:] = q0
            d.qpos[gm.finger_qadr[side, i]] += sgn * eps
            # only the tendon geometry is needed; the coupled twin joint stays put
            mujoco.mj_kinematics(m, d)
            mujoco.mj_tendon(m, d)
            lengths.append(d.ten_length[ten])
        arms[i] = -(lengths[0] - lengths[1]) / (2 * eps)
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    return arms


def spring_torque(S: float, q: float, torque_max: float) -> float:
    """Eq. (1), tau = -S q, saturated at +-torque_max (N·m; inf: no limit)."""
    tau = -S * q
    return float(np.clip(tau, -torque_max, torque_max))


def joint_balance(sim: GraspSimulator, F_A: float, side: int = 1) -> list[dict]:
    """Torque terms about each joint of one finger at the current state, N·m.

    tendon: the tension (F_A, or with tendon friction the tension of the part crossing the
    joint) times the finite-difference moment arm; spring: -S q (saturated at the run's
    spring torque limit, if any); contact:
    sum of (p - joint) x f over every contact on the joint's distal bodies,
    with contact positions, normals and forces from the contact list; limit and
    coupling: the constraint rows of joint limits and of the mirror coupling.
    """
    m, d, gm = sim.m, sim.d, sim.gm
    arms = tendon_moment_arms_fd(sim, side)
    # with tendon friction, the part crossing joint i pulls with its own tension (the model's)
    tension = sim.d.ctrl[gm.actuators[side]] if gm.actuators.ndim == 2 else np.full(3, F_A)
    s = +1 if side == 1 else -1
    axis = np.array([0.0, -s, 0.0])
    jids = [int(np.flatnonzero(m.jnt_qposadr == a)[0]) for a in gm.finger_qadr[side]]
    out = []
    for i, jid in enumerate(jids):
        anchor = d.xanchor[jid].copy()
        distal = {int(m.jnt_bodyid[j]) for j in jids[i:]}
        tau_c = 0.0
        for c in range(d.ncon):
            con = d.contact[c]
            if con.efc_address < 0:
                continue
            fn = d.efc_force[con.efc_address]
            n = con.frame[:3]
            for k, sign in ((0, -1.0), (1, +1.0)):  # force on geom2 is +f n, on geom1 -f n
                if int(m.geom_bodyid[con.geom[k]]) in distal:
                    tau_c += float(np.cross(con.pos - anchor, sign * fn * n) @ axis)
        dof = gm.finger_dofs[side, i]
        tau_lim = 0.0
        tau_eq = 0.0
        assert d.efc_J.size == d.nefc * m.nv, "expected a dense constraint Jacobian"
        efc_J = d.efc_J.reshape(d.nefc, m.nv)
        for r in range(d.nefc):
            if d.efc_type[r] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT and d.efc_id[r] == jid:
                tau_lim += d.efc_force[r] * efc_J[r, dof]
            if d.efc_type[r] == mujoco.mjtConstraint.mjCNSTR_EQUALITY:
                tau_eq += d.efc_force[r] * efc_J[r, dof]
        q = d.qpos[gm.finger_qadr[side, i]]
        out.append(
            {
                "tendon": tension[i] * arms[i],
                "spring": spring_torque(gm.stiffness[i], q, sim.num.spring_torque_max),
                "contact": tau_c,
                "limit": float(tau_lim),
                "coupling": float(tau_eq),
                "arm": arms[i],
            }
        )
    return out


def object_z_balance(sim: GraspSimulator) -> tuple[float, float]:
    """(net z-force on the object, largest single z contribution), N."""
    m, d, gm = sim.m, sim.d, sim.gm
    obj_body = int(m.geom_bodyid[gm.object_geom])
    net, biggest = 0.0, 0.0
    for c in range(d.ncon):
        con = d.contact[c]
        if con.efc_address < 0:
            continue
        fn = d.efc_force[con.efc_address]
        for k, sign in ((0, -1.0), (1, +1.0)):
            if int(m.geom_bodyid[con.geom[k]]) == obj_body:
                fz = sign * fn * con.frame[2]
                net += fz
                biggest = max(biggest, abs(fz))
    return net, biggest
