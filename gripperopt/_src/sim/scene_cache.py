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
        assert self._gm is not None  # load() compiled it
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
            self._springs = {
                j: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j.replace("_joint", "_spring"))
                for j in nums.joints
            }
        self._object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        # Each array is written with one indexed assignment per load, ids in the numbers' order (per
        # element, every access to a model array through the bindings costs ~1 us).
        self._ix = {
            kind: np.array([ids_[n] for n in names], dtype=int)
            for kind, ids_, names in (
                ("bodies", self._bodies, nums.bodies),
                ("geoms", self._geoms, nums.geoms),
                ("sites", self._sites, nums.sites),
                ("joints", self._joints, nums.joints),
            )
        }
        self._box = [int(m.geom_type[self._geoms[n]]) == mujoco.mjtGeom.mjGEOM_BOX for n in nums.geoms]
        # the bodies whose one massive geom is the box of the same name, and the palm: their ids and
        # the position of that geom in the numbers' order
        massive = [*nums.bodies, "palm"]
        geom_at = {n: k for k, n in enumerate(nums.geoms)}
        self._massive_ix = (
            np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in massive], dtype=int),
            [geom_at[n] for n in massive],
        )
        if saturating_springs(self.num):
            self._spring_ix = np.array([self._springs[n] for n in nums.joints], dtype=int)

    # -- the numbers of one design ----------------------------------------------------------
    def _write(self, design: Design) -> GraspModel:
        gm = self._gm
        assert gm is not None  # load() compiled it
        m, d = gm.model, self.data
        si = to_si(design, self.obj)
        lay = finger_layout(si)
        nums = gripper_numbers(lay, si.S)
        ix = self._ix
        bodies = list(nums.bodies.values())
        m.body_pos[ix["bodies"]] = [pos for pos, _ in bodies]
        m.body_quat[ix["bodies"]] = [quat for _, quat in bodies]
        geoms = list(nums.geoms.values())
        m.geom_size[ix["geoms"]] = [size for size, _ in geoms]
        m.geom_pos[ix["geoms"]] = [pos for _, pos in geoms]
        rbound, aabb = [], []
        for (size, _), is_box in zip(geoms, self._box):
            if is_box:
                rbound.append(math.sqrt(size[0] ** 2 + size[1] ** 2 + size[2] ** 2))
                aabb.append([0, 0, 0, *size])
            else:  # the joint circles: cylinders of radius size[0] and half-length size[1]
                rbound.append(math.hypot(size[0], size[1]))
                aabb.append([0, 0, 0, size[0], size[0], size[1]])
        m.geom_rbound[ix["geoms"]] = rbound
        m.geom_aabb[ix["geoms"]] = aabb
        m.site_pos[ix["sites"]] = list(nums.sites.values())
        joints = list(nums.joints.values())
        m.jnt_range[ix["joints"]] = [rng for rng, _ in joints]
        splits = [spring_split(stiff, self.num) for _, stiff in joints]
        m.jnt_stiffness[ix["joints"]] = [joint_stiff for joint_stiff, _ in splits]
        if saturating_springs(self.num):
            gains = [gain for _, gain in splits]
            m.actuator_gainprm[self._spring_ix, 0] = gains
            m.actuator_biasprm[self._spring_ix, 1] = [-gain for gain in gains]
        body_ix, geom_k = self._massive_ix
        inertia = [_box_inertia(*geoms[k][0]) for k in geom_k]
        m.body_mass[body_ix] = [mass for mass, _ in inertia]
        m.body_ipos[body_ix] = [geoms[k][1] for k in geom_k]
        m.body_iquat[body_ix] = [1, 0, 0, 0]
        m.body_inertia[body_ix] = [diag for _, diag in inertia]
        z0 = start_height(self.obj, lay, self.num.object_start)
        m.body_pos[self._object_body] = [0, 0, z0]
        mujoco.mj_setConst(m, d)
        # The tendons carry no spring (stiffness 0); keep their spring length equal to the rest
        # length as the compiler does, so that the model matches a fresh compile.
        m.tendon_lengthspring[:] = m.tendon_length0[:, None]
        return dataclasses.replace(gm, layout=lay, stiffness=si.S, start_z=float(z0))


def _box_inertia(hx: float, hy: float, hz: float) -> tuple[float, list[float]]:
    """Mass and principal inertia of a phalanx (or palm) box of half-sizes hx, hy, hz."""
    mass = PHALANX_DENSITY * 8 * hx * hy * hz
    return mass, [mass / 3 * (hy * hy + hz * hz), mass / 3 * (hx * hx + hz * hz), mass / 3 * (hx * hx + hy * hy)]


__all__ = ["SceneCache"]
