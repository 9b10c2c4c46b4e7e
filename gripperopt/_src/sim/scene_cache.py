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

from .builder import PHALANX_DENSITY, GraspModel, compile_grasp_model, gripper_numbers, spring_split
from .design_space import Design, to_si
from .geometry import finger_layout
from .numerics import Numerics, default_config, saturating_springs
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
        nums = gripper_numbers(self._gm.layout, self._gm.stiffness)

        def ids(kind, names):
            out = {n: mujoco.mj_name2id(m, kind, n) for n in names}
            missing = [n for n, k in out.items() if k < 0]
            if missing:  # pragma: no cover - the builder names every element
                raise KeyError(missing)
            return out

        self._bodies = ids(mujoco.mjtObj.mjOBJ_BODY, nums.bodies)
        self._geoms = ids(mujoco.mjtObj.mjOBJ_GEOM, nums.geoms)
        self._sites = ids(mujoco.mjtObj.mjOBJ_SITE, nums.sites)
        self._joints = ids(mujoco.mjtObj.mjOBJ_JOINT, nums.joints)
        if saturating_springs(self.num):  # the saturating springs' actuators, by joint name
            self._springs = {j: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j.replace("_joint", "_spring"))
                             for j in nums.joints}
        # bodies whose one massive geom is the box of the same name
        self._massive = {self._bodies[n]: self._geoms[n] for n in nums.bodies}
        self._massive[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "palm")] = self._geoms["palm"]
        self._object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")

    # -- the numbers of one design ----------------------------------------------------------
    def _write(self, design: Design) -> GraspModel:
        m, d = self._gm.model, self.data
        si = to_si(design, self.obj)
        lay = finger_layout(si)
        nums = gripper_numbers(lay, si.S)
        for name, (pos, quat) in nums.bodies.items():
            b = self._bodies[name]
            m.body_pos[b] = pos
            m.body_quat[b] = quat
        for name, (size, pos) in nums.geoms.items():
            g = self._geoms[name]
            m.geom_size[g] = size
            m.geom_pos[g] = pos
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                m.geom_rbound[g] = math.sqrt(size[0] ** 2 + size[1] ** 2 + size[2] ** 2)
                m.geom_aabb[g] = [0, 0, 0, *size]
            else:  # the joint circles: cylinders of radius size[0] and half-length size[1]
                m.geom_rbound[g] = math.hypot(size[0], size[1])
                m.geom_aabb[g] = [0, 0, 0, size[0], size[0], size[1]]
        for name, pos in nums.sites.items():
            m.site_pos[self._sites[name]] = pos
        for name, (rng, stiff) in nums.joints.items():
            j = self._joints[name]
            m.jnt_range[j] = rng
            joint_stiff, spring_gain = spring_split(stiff, self.num)
            m.jnt_stiffness[j] = joint_stiff
            if saturating_springs(self.num):
                a = self._springs[name]
                m.actuator_gainprm[a, 0] = spring_gain
                m.actuator_biasprm[a, 1] = -spring_gain
        for b, g in self._massive.items():
            _set_inertia(m, b, g)
        z0 = start_height(self.obj, lay, self.num.object_start)
        m.body_pos[self._object_body] = [0, 0, z0]
        mujoco.mj_setConst(m, d)
        # The tendons carry no spring (stiffness 0); keep their spring length equal to the rest
        # length as the compiler does, so that the model matches a fresh compile.
        m.tendon_lengthspring[:] = m.tendon_length0[:, None]
        return dataclasses.replace(self._gm, layout=lay, stiffness=si.S, start_z=float(z0))


def _set_inertia(m: mujoco.MjModel, b: int, g: int) -> None:
    """Body mass, centre and principal inertia of a body whose only massive geom is box ``g``."""
    hx, hy, hz = m.geom_size[g]
    mass = PHALANX_DENSITY * 8 * hx * hy * hz
    m.body_mass[b] = mass
    m.body_ipos[b] = m.geom_pos[g]
    m.body_iquat[b] = [1, 0, 0, 0]
    m.body_inertia[b] = [mass / 3 * (hy * hy + hz * hz), mass / 3 * (hx * hx + hz * hz), mass / 3 * (hx * hx + hy * hy)]


__all__ = ["SceneCache"]
