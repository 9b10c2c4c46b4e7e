"""One compiled scene per object, rewritten in place for each new design.

Every design has the same model structure (bodies, joints, geoms, sites, tendon,
pairs); only numbers change. Building and compiling an MjSpec costs ~2.5 ms per
grasp; writing the numbers into an already compiled model and refreshing the
compile-time constants with ``mj_setConst`` costs a fraction of that.

Determinism: every design-dependent number is written from the design alone,
also for the first design of a scene, so a design's model never depends on
which design was evaluated before (a test compares every float array of the
model against other templates, bit for bit, and against a fresh compile).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from .builder import FINGER_DEPTH, PALM_THICKNESS, PHALANX_DENSITY, SIDES, GraspModel, _quat_y, compile_grasp_model
from .design_space import Design, to_si
from .geometry import finger_layout
from .numerics import Numerics, default_config
from .scenes import GraspObject, get_object, start_height


class SceneCache:
    """Compiled scene and MjData for one object, reused across designs.

    ``load(design)`` returns a GraspModel whose ``model`` is this cache's one
    MjModel, now holding ``design``; a GraspModel from an earlier ``load`` is
    then stale. Use one cache per process (or thread).
    """

    def __init__(self, obj: GraspObject | str, *, numerics: Numerics | None = None):
        self.obj = get_object(obj) if isinstance(obj, str) else obj
        self.num = numerics or default_config()
        self._gm: GraspModel | None = None
        self.data: mujoco.MjData | None = None

    def load(self, design: Design) -> GraspModel:
        if self._gm is None:
            self._gm = compile_grasp_model(design, self.obj, numerics=self.num)
            self.data = mujoco.MjData(self._gm.model)
            self._index()
        return self._write(design)

    # -- ids of everything that is rewritten ----------------------------------------------
    def _index(self) -> None:
        m = self._gm.model

        def i(kind, name):
            k = mujoco.mj_name2id(m, kind, name)
            if k < 0:  # pragma: no cover - the builder names every element
                raise KeyError(name)
            return k

        B, G, S, J = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_JOINT
        self._palm_geom = i(G, "palm")
        self._palm_body = i(B, "palm")
        self._object_body = i(B, "object")
        self._ids = {}
        for side in SIDES:
            self._ids[side] = {
                "body": [i(B, f"{side}_phalanx{k}") for k in (1, 2, 3)],
                "geom": [i(G, f"{side}_phalanx{k}") for k in (1, 2, 3)],
                "circle": [i(G, f"{side}_circle{k}") for k in (1, 2, 3)],
                "side": [i(S, f"{side}_side{k}") for k in (1, 2, 3)],
                "pa": [i(S, f"{side}_p{k}a") for k in (1, 2, 3)],
                "pb": [i(S, f"{side}_p{k}b") for k in (1, 2, 3)],
                "exit": i(S, f"{side}_exit"),
                "joint": [i(J, f"{side}_joint{k}") for k in (1, 2, 3)],
            }

    # -- the numbers of one design (mirrors builder.add_gripper) ----------------------------
    def _write(self, design: Design) -> GraspModel:
        m, d = self._gm.model, self.data
        si = to_si(design, self.obj.name)
        lay = finger_layout(si)
        hd = FINGER_DEPTH / 2
        _set_box(m, self._palm_geom, [lay.palm_half, hd, PALM_THICKNESS / 2], [0, 0, -PALM_THICKNESS / 2])
        _set_inertia(m, self._palm_body, self._palm_geom)
        for side, s in SIDES.items():
            ids = self._ids[side]
            r1 = lay.radii[0]
            _set_cylinder(m, ids["circle"][0], r1, hd, [s * lay.palm_half, 0, 0])
            m.site_pos[ids["side"][0]] = [s * (lay.palm_half - 1.5 * r1), 0, 0]
            ex, ez = lay.tendon_exit
            m.site_pos[ids["exit"]] = [s * ex, 0, ez]
            pos = [s * lay.palm_half, 0.0, 0.0]
            quat = _quat_y(s * lay.theta)
            for k, ph in enumerate(lay.phalanges):
                b = ids["body"][k]
                m.body_pos[b] = pos
                m.body_quat[b] = quat
                jid = ids["joint"][k]
                m.jnt_range[jid] = [0.0, lay.q_max[k]]
                m.jnt_stiffness[jid] = si.S[k]
                half = (ph.u1 - ph.u0) / 2
                g = ids["geom"][k]
                _set_box(m, g, [lay.width / 2, hd, half], [-s * ph.n_centre, 0, ph.u0 + half])
                _set_inertia(m, b, g)
                m.site_pos[ids["pa"][k]] = [-s * ph.n_pulley, 0, ph.u0]
                m.site_pos[ids["pb"][k]] = [-s * ph.n_pulley, 0, ph.u1]
                if k > 0:
                    r = lay.radii[k]
                    _set_cylinder(m, ids["circle"][k], r, hd, [0, 0, 0])
                    m.site_pos[ids["side"][k]] = [-s * 1.5 * r, 0, 0]
                if ph.next_joint is not None:
                    pos = [-s * ph.next_joint[1], 0.0, ph.next_joint[0]]
                    quat = [1.0, 0.0, 0.0, 0.0]
        z0 = start_height(self.obj, lay)
        m.body_pos[self._object_body] = [0, 0, z0]
        mujoco.mj_setConst(m, d)
        # The tendons carry no spring (stiffness 0); keep their spring length equal to the rest
        # length as the compiler does, so that the model matches a fresh compile.
        m.tendon_lengthspring[:] = m.tendon_length0[:, None]
        return dataclasses.replace(self._gm, layout=lay, stiffness=si.S, start_z=float(z0))


def _set_box(m: mujoco.MjModel, g: int, size, pos) -> None:
    m.geom_size[g] = size
    m.geom_pos[g] = pos
    m.geom_rbound[g] = math.sqrt(size[0] ** 2 + size[1] ** 2 + size[2] ** 2)
    m.geom_aabb[g] = [0, 0, 0, *size]


def _set_cylinder(m: mujoco.MjModel, g: int, r: float, half: float, pos) -> None:
    m.geom_size[g] = [r, half, 0]
    m.geom_pos[g] = pos
    m.geom_rbound[g] = math.sqrt(r * r + half * half)
    m.geom_aabb[g] = [0, 0, 0, r, r, half]


def _set_inertia(m: mujoco.MjModel, b: int, g: int) -> None:
    """Body mass, centre and principal inertia of a body whose only massive geom is box ``g``."""
    hx, hy, hz = m.geom_size[g]
    mass = PHALANX_DENSITY * 8 * hx * hy * hz
    m.body_mass[b] = mass
    m.body_ipos[b] = m.geom_pos[g]
    m.body_iquat[b] = [1, 0, 0, 0]
    m.body_inertia[b] = [mass / 3 * (hy * hy + hz * hz), mass / 3 * (hx * hx + hz * hz), mass / 3 * (hx * hx + hy * hy)]


__all__ = ["SceneCache"]
