"""Design + object -> mujoco.MjSpec -> compiled model.

The gripper (palm, two mirrored three-phalanx fingers, joint circles, pulleys,
tendons and the actuator) is built by :func:`add_gripper`; the scene
(:func:`build_spec`) adds the object and the contact pairs. Every joint is at
q = 0 in the rest pose (straight finger tilted outward by theta), which is
also every spring's rest position.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np

from .design_space import Design, to_si
from .geometry import FingerLayout, finger_layout
from .numerics import Numerics, contact_friction_on, default_config, saturating_springs
from .scenes import GraspObject, get_object, start_height
from .shapes import Y_AXIS_QUAT, shape_of

FINGER_DEPTH = 0.015  # m, out-of-plane depth of phalanges and palm (the prototype's 15 mm)
PALM_THICKNESS = 0.010  # m, the palm spans z in [-10 mm, 0]
OBJECT_RGBA = (0.2, 0.45, 0.85, 1.0)  # the grasped object's colour (the renderings find it by it)
PHALANX_DENSITY = 1200.0  # kg/m³, printed plastic; gravity is off, so only dynamics see it
SIDES = {"R": +1, "L": -1}
CONTACT_SENSOR_FORCE = 2  # contact sensor data bit: force (MJCF data="force")
CONTACT_SENSOR_NETFORCE = 3  # contact sensor reduction: net force (MJCF reduce="netforce")

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
}


def _quat_y(angle: float) -> list[float]:
    return [math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0]


_WRAP_QUAT = Y_AXIS_QUAT  # cylinder z-axis -> world y


def _add_defaults(spec: mujoco.MjSpec, num: Numerics) -> dict[str, mujoco.MjsDefault]:
    """One default class per role."""
    d = {}
    d["phalanx"] = spec.add_default("phalanx", spec.default)
    d["phalanx"].geom.type = mujoco.mjtGeom.mjGEOM_BOX
    d["phalanx"].geom.contype = 0  # contacts come only from the explicit pairs
    d["phalanx"].geom.conaffinity = 0
    d["phalanx"].geom.density = PHALANX_DENSITY
    d["phalanx"].geom.rgba = [0.85, 0.2, 0.2, 1.0]
    d["joint_circle"] = spec.add_default("joint_circle", spec.default)
    d["joint_circle"].geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    d["joint_circle"].geom.contype = 0
    d["joint_circle"].geom.conaffinity = 0
    d["joint_circle"].geom.mass = 0.0  # wrapping surfaces carry no mass
    d["joint_circle"].geom.density = 0.0
    d["joint_circle"].geom.group = 1
    d["joint_circle"].geom.rgba = [0.8, 0.2, 0.8, 0.6]
    d["pulley"] = spec.add_default("pulley", spec.default)
    d["pulley"].site.size = [0.0008, 0, 0]
    d["pulley"].site.rgba = [0.1, 0.7, 0.1, 1.0]
    d["finger_joint"] = spec.add_default("finger_joint", spec.default)
    j = d["finger_joint"].joint
    j.type = mujoco.mjtJoint.mjJNT_HINGE
    j.damping = [num.joint_damping, 0.0, 0.0]
    j.armature = num.joint_armature
    j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    j.solref_limit = list(num.limit_solref)
    j.solimp_limit = list(num.limit_solimp)
    d["contact"] = spec.add_default("contact", spec.default)
    d["contact"].pair.condim = 1  # frictionless: normal force only
    d["contact"].pair.solref = list(num.contact_solref)
    d["contact"].pair.solimp = list(num.contact_solimp)
    if contact_friction_on(num):
        # the object's contacts with the palm and the phalanges (the finger-mirror pairs stay
        # frictionless: the mirror plane stands for the other finger, which moves with this one)
        d["object_contact"] = spec.add_default("object_contact", d["contact"])
        d["object_contact"].pair.condim = 3  # normal + two tangential directions
        d["object_contact"].pair.friction = [num.contact_friction, num.contact_friction, 0.0, 0.0, 0.0]
    else:
        d["object_contact"] = d["contact"]
    return d


@dataclasses.dataclass(frozen=True)
class GripperNumbers:
    """Every design-dependent number of the gripper's elements, by element name (SI).

    One source for both the MjSpec (:func:`add_gripper`) and the in-place rewrite of a
    compiled model (``scene_cache.py``), so the two cannot drift apart.
    """

    bodies: dict[str, tuple[list[float], list[float]]]  # name -> (pos, quat) in the parent frame
    geoms: dict[str, tuple[list[float], list[float]]]  # name -> (size, pos)
    sites: dict[str, list[float]]  # name -> pos
    joints: dict[str, tuple[list[float], float]]  # name -> (range, stiffness)


def gripper_numbers(layout: FingerLayout, stiffness) -> GripperNumbers:
    """The numbers of ``layout`` with joint ``stiffness`` (3,). Local finger frames: z along
    the finger, x_local = -s n (n toward the inner side, s = +1 right, -1 left)."""
    hd = FINGER_DEPTH / 2
    bodies, geoms, sites, joints = {}, {}, {}, {}
    geoms["palm"] = ([layout.palm_half, hd, PALM_THICKNESS / 2], [0, 0, -PALM_THICKNESS / 2])
    ex, ez = layout.tendon_exit
    for side, s in SIDES.items():
        r1 = layout.radii[0]
        geoms[f"{side}_circle1"] = ([r1, hd, 0], [s * layout.palm_half, 0, 0])  # joint 1's circle is the palm's
        # side sites 1.5 R inside each circle (mujoco 4 wraps on the side of the side site)
        sites[f"{side}_side1"] = [s * (layout.palm_half - 1.5 * r1), 0, 0]
        sites[f"{side}_exit"] = [s * ex, 0, ez]
        pos, quat = [s * layout.palm_half, 0.0, 0.0], _quat_y(s * layout.theta)
        for i, ph in enumerate(layout.phalanges, start=1):
            bodies[f"{side}_phalanx{i}"] = (pos, quat)
            joints[f"{side}_joint{i}"] = ([0.0, layout.q_max[i - 1]], float(stiffness[i - 1]))
            half = (ph.u1 - ph.u0) / 2
            geoms[f"{side}_phalanx{i}"] = ([layout.width / 2, hd, half], [-s * ph.n_centre, 0, ph.u0 + half])
            sites[f"{side}_p{i}a"] = [-s * ph.n_pulley, 0, ph.u0]
            sites[f"{side}_p{i}b"] = [-s * ph.n_pulley, 0, ph.u1]
            if i > 1:
                r = layout.radii[i - 1]
                geoms[f"{side}_circle{i}"] = ([r, hd, 0], [0, 0, 0])
                sites[f"{side}_side{i}"] = [-s * 1.5 * r, 0, 0]
            if ph.next_joint is not None:
                pos, quat = [-s * ph.next_joint[1], 0.0, ph.next_joint[0]], [1.0, 0.0, 0.0, 0.0]
    return GripperNumbers(bodies=bodies, geoms=geoms, sites=sites, joints=joints)


def spring_split(stiffness: float, num: Numerics) -> tuple[float, float]:
    """(joint stiffness, spring actuator gain) of a joint spring of ``stiffness`` N·m/rad.

    A linear spring is the joint's own stiffness. A spring whose torque saturates at
    ``num.spring_torque_max`` is a position actuator at the rest angle with gain ``stiffness``
    and force range +-spring_torque_max (its force is -S q, clamped), and the joint keeps none.
    """
    if not saturating_springs(num):
        return stiffness, 0.0
    return 0.0, stiffness


def add_gripper(spec: mujoco.MjSpec, layout: FingerLayout, stiffness, num: Numerics, defaults) -> None:
    """Adds the palm, both fingers, both tendons and the actuators to ``spec``."""
    nums = gripper_numbers(layout, stiffness)
    palm = spec.worldbody.add_body(name="palm")
    size, pos = nums.geoms["palm"]
    palm.add_geom(default=defaults["phalanx"], name="palm", size=size, pos=pos, rgba=[0.5, 0.5, 0.55, 1.0])
    for side_name, s in SIDES.items():
        size, pos = nums.geoms[f"{side_name}_circle1"]
        palm.add_geom(
            default=defaults["joint_circle"], name=f"{side_name}_circle1", size=size, pos=pos, quat=_WRAP_QUAT
        )
        for site in ("side1", "exit"):
            palm.add_site(default=defaults["pulley"], name=f"{side_name}_{site}", pos=nums.sites[f"{side_name}_{site}"])
        parent = palm
        for i in (1, 2, 3):
            pos, quat = nums.bodies[f"{side_name}_phalanx{i}"]
            body = parent.add_body(name=f"{side_name}_phalanx{i}", pos=pos, quat=quat)
            rng, stiff = nums.joints[f"{side_name}_joint{i}"]
            joint_stiff, spring_gain = spring_split(stiff, num)
            body.add_joint(
                default=defaults["finger_joint"],
                name=f"{side_name}_joint{i}",
                axis=[0, -s, 0],
                range=rng,
                stiffness=[joint_stiff, 0.0, 0.0],
                springref=0.0,
            )
            if saturating_springs(num):
                spring = spec.add_actuator(
                    name=f"{side_name}_spring{i}", trntype=mujoco.mjtTrn.mjTRN_JOINT, target=f"{side_name}_joint{i}"
                )
                spring.set_to_position(kp=spring_gain)
                spring.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE  # ctrl stays 0: the rest angle
                spring.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
                spring.forcerange = [-num.spring_torque_max, num.spring_torque_max]
            size, pos = nums.geoms[f"{side_name}_phalanx{i}"]
            body.add_geom(default=defaults["phalanx"], name=f"{side_name}_phalanx{i}", size=size, pos=pos)
            for end in ("a", "b"):
                body.add_site(
                    default=defaults["pulley"], name=f"{side_name}_p{i}{end}", pos=nums.sites[f"{side_name}_p{i}{end}"]
                )
            if i > 1:
                size, pos = nums.geoms[f"{side_name}_circle{i}"]
                body.add_geom(
                    default=defaults["joint_circle"], name=f"{side_name}_circle{i}", size=size, pos=pos, quat=_WRAP_QUAT
                )
                body.add_site(
                    default=defaults["pulley"], name=f"{side_name}_side{i}", pos=nums.sites[f"{side_name}_side{i}"]
                )
            parent = body
        # The tendon, from the fingertip pulley down to the palm exit, wrapping each joint
        # circle on its inner side when the straight line would cut it.
        ten = spec.add_tendon(name=f"{side_name}_tendon")
        ten.wrap_site(f"{side_name}_p3b")
        ten.wrap_site(f"{side_name}_p3a")
        ten.wrap_geom(f"{side_name}_circle3", f"{side_name}_side3")
        ten.wrap_site(f"{side_name}_p2b")
        ten.wrap_site(f"{side_name}_p2a")
        ten.wrap_geom(f"{side_name}_circle2", f"{side_name}_side2")
        ten.wrap_site(f"{side_name}_p1b")
        ten.wrap_site(f"{side_name}_p1a")
        ten.wrap_geom(f"{side_name}_circle1", f"{side_name}_side1")
        ten.wrap_site(f"{side_name}_exit")
        ten.width = 0.0006
        ten.rgba = [0.1, 0.8, 0.1, 1.0]
        # The linear actuator pulls both tendons with the same tension F_A = ctrl (N).
        # Gear -1: a positive command shortens the tendon. The range is the search's own limit
        # (Numerics.tension_max), which the search never exceeds, so nothing is clamped.
        if num.tendon_friction == 0.0:
            spec.add_actuator(
                name=f"{side_name}_pull",
                trntype=mujoco.mjtTrn.mjTRN_TENDON,
                target=f"{side_name}_tendon",
                gear=[-1, 0, 0, 0, 0, 0],
                ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                ctrlrange=[0.0, num.tension_max],
            )
        else:
            add_tendon_segments(spec, side_name, num)


TENDON_SEGMENTS = (("exit", 1, "p1a"), ("p1b", 2, "p2a"), ("p2b", 3, "p3a"))  # (from, joint circle, to)


def add_tendon_segments(spec: mujoco.MjSpec, side_name: str, num: Numerics) -> None:
    """With tendon friction: the part of the tendon that crosses joint j as a tendon of its own,
    ``{side}_seg{j}``, pulled by ``{side}_pull{j}`` with that part's tension.

    Only the part between the last pulley before joint j and the first after it changes length
    with q_j (the tendon inside a phalanx runs between two of its own pulleys), so the three
    parts with tension F_A each act as the whole tendon does; with friction each gets its own
    tension, set by the grasp simulation from the capstan law (GraspSimulator.segment_tensions).
    The whole tendon stays in the model to give the path (and for the viewer), unactuated."""
    for j, (start, circle, end) in enumerate(TENDON_SEGMENTS, start=1):
        seg = spec.add_tendon(name=f"{side_name}_seg{j}")
        seg.wrap_site(f"{side_name}_{start}")
        seg.wrap_geom(f"{side_name}_circle{circle}", f"{side_name}_side{circle}")
        seg.wrap_site(f"{side_name}_{end}")
        seg.rgba = [0, 0, 0, 0]
        spec.add_actuator(
            name=f"{side_name}_pull{j}",
            trntype=mujoco.mjtTrn.mjTRN_TENDON,
            target=f"{side_name}_seg{j}",
            gear=[-1, 0, 0, 0, 0, 0],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[0.0, num.tension_max],
        )


def add_weight(spec: mujoco.MjSpec, obj: GraspObject, weight: float) -> None:
    """The object's weight (N) as gravity on it alone: g = weight / its mass along -z, and every
    other body compensated (gravcomp 1, the hand stays weightless), so that exported MJCF carries it."""
    spec.option.gravity = [0, 0, -weight / obj.mass]
    for body in spec.bodies:
        if body.name != "object":
            body.gravcomp = 1.0


def add_object(spec: mujoco.MjSpec, obj: GraspObject, z0: float, num: Numerics, defaults) -> None:
    body = spec.worldbody.add_body(name="object", pos=[0, 0, z0])
    body.add_joint(
        name="object_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], damping=[num.object_damping, 0.0, 0.0]
    )
    body.add_geom(
        name="object", **shape_of(obj).geom(obj), contype=0, conaffinity=0, mass=obj.mass, rgba=list(OBJECT_RGBA)
    )
    spec.add_pair(default=defaults["object_contact"], name="object_palm", geomname1="object", geomname2="palm")
    for side in SIDES:
        for i in (1, 2, 3):
            spec.add_pair(
                default=defaults["object_contact"],
                name=f"object_{side}{i}",
                geomname1="object",
                geomname2=f"{side}_phalanx{i}",
            )
    # Force sensors for the viewer and for a cross-check (tests/test_grasp_physics.py): the net
    # contact force between the object and the palm / each phalanx. The grasp simulation
    # itself sums normal forces from the contact list and runs with sensors disabled.
    for name, geom in [("F0", "palm")] + [
        (f"F{side}{i}", f"{side}_phalanx{i}") for side in ("L", "R") for i in (1, 2, 3)
    ]:
        spec.add_sensor(
            name=name,
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname="object",
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname=geom,
            intprm=[CONTACT_SENSOR_FORCE, CONTACT_SENSOR_NETFORCE, 1],
        )


def add_finger_contacts(spec: mujoco.MjSpec, defaults) -> None:
    """Finger-finger contact is real (model-conventions.md) but not part of F.

    The fingers are coupled to move as mirror images (:func:`add_symmetry`), so
    the left and right fingers touch exactly on the symmetry plane x = 0 and the
    force between them is normal to it. Each finger therefore collides with a
    frictionless wall at x = 0: the same force as the mutual contact, without the
    box-box collider's one-sided normal (measured: a normal 8.4 deg off x, and
    1.1 % left/right force mismatch with the mutual boxes).
    """
    for side, s in SIDES.items():
        # A plane's normal is its local z: rotate z onto -s x (toward the finger's own side... of x = 0).
        spec.worldbody.add_geom(
            name=f"mirror_{side}",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0, 0, 1],
            quat=_quat_y(s * math.pi / 2),
            contype=0,
            conaffinity=0,
            rgba=[0, 0, 0, 0],
            group=3,
        )
        for i in (1, 2, 3):
            spec.add_pair(
                default=defaults["contact"],
                name=f"mirror_{side}{i}",
                geomname1=f"mirror_{side}",
                geomname2=f"{side}_phalanx{i}",
            )


def add_symmetry(spec: mujoco.MjSpec, num: Numerics) -> None:
    """Couples each left joint to its right twin (q_L,i = q_R,i).

    The paper's model and constraints assume the two fingers act alike; without
    the coupling, a frictionless finger chain can snap to an asymmetric branch
    (measured: 14.3 N on one side, 1.0 N on the other). At a symmetric
    equilibrium the coupling carries no force.
    """
    for i in (1, 2, 3):
        spec.add_equality(
            name=f"symmetry{i}",
            type=mujoco.mjtEq.mjEQ_JOINT,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            name1=f"L_joint{i}",
            name2=f"R_joint{i}",
            data=[0, 1] + [0] * 10,
            solref=list(num.limit_solref),
            solimp=list(num.limit_solimp),
        )


def build_spec(design: Design, obj: GraspObject | str | None, *, numerics: Numerics | None = None) -> mujoco.MjSpec:
    """The MjSpec of the gripper with ``obj`` (or no object) at its start height."""
    num = numerics or default_config()
    if isinstance(obj, str):
        obj = get_object(obj)
    si = to_si(design, obj)
    layout = finger_layout(si)
    spec = mujoco.MjSpec()
    spec.modelname = f"gripperopt_{obj.name if obj else 'gripper'}"
    spec.option.timestep = num.timestep
    spec.option.integrator = _INTEGRATORS[num.integrator]
    spec.option.gravity = [0, 0, 0]
    spec.option.tolerance = num.solver_tolerance
    spec.option.iterations = num.solver_iterations
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    # MuJoCo's advice against slow slip in grasps (docs/model.md; docs/notebook/2026-12-16-contact-friction.md)
    if contact_friction_on(num):
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = num.friction_impratio
        spec.option.noslip_iterations = num.friction_noslip_iterations
    # No constraint islands: a held object couples both fingers into one island, so finding
    # islands every step only costs time (4-7 % of a design; the same equilibria to the
    # solver's tolerance, docs/model.md "Speed"). In the spec, so that exported MJCF has it too.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_ISLAND
    spec.compiler.degree = False
    spec.stat.extent = 0.25
    spec.stat.center = [0, 0, 0.05]
    defaults = _add_defaults(spec, num)
    add_gripper(spec, layout, si.S, num, defaults)
    add_finger_contacts(spec, defaults)
    if num.enforce_symmetry:
        add_symmetry(spec, num)
    if obj is not None:
        add_object(spec, obj, start_height(obj, layout, num.object_start), num, defaults)
        if num.object_weight > 0.0:
            add_weight(spec, obj, num.object_weight)
    spec.worldbody.add_light(name="key", pos=[0, -0.4, 0.4], dir=[0, 1, -1])
    spec.worldbody.add_camera(name="front", pos=[0, -0.45, 0.06], xyaxes=[1, 0, 0, 0, 0, 1])
    return spec


@dataclasses.dataclass(frozen=True)
class GraspModel:
    """A compiled scene and the indices the grasp simulation reads."""

    model: mujoco.MjModel
    obj: GraspObject | None
    layout: FingerLayout
    stiffness: tuple[float, ...]
    start_z: float
    palm_geom: int
    object_geom: int  # -1 without an object
    phalanx_geoms: np.ndarray  # (2, 3): rows L, R
    finger_qadr: np.ndarray  # (2, 3) qpos addresses, rows L, R
    finger_dofs: np.ndarray  # (2, 3) dof addresses
    object_qadr: int  # -1 without an object
    object_dof: int
    tendons: np.ndarray  # (2,) L, R
    actuators: np.ndarray  # (2,) the tendon actuators, or (2, 3) the segments' with tendon friction


def compile_grasp_model(
    design: Design, obj: GraspObject | str | None, *, numerics: Numerics | None = None
) -> GraspModel:
    if isinstance(obj, str):
        obj = get_object(obj)
    spec = build_spec(design, obj, numerics=numerics)
    m = spec.compile()
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR  # see add_object: forces come from the contact list
    si = to_si(design, obj)
    name = lambda t, n: mujoco.mj_name2id(m, t, n)  # noqa: E731
    G, J, T, A = (
        mujoco.mjtObj.mjOBJ_GEOM,
        mujoco.mjtObj.mjOBJ_JOINT,
        mujoco.mjtObj.mjOBJ_TENDON,
        mujoco.mjtObj.mjOBJ_ACTUATOR,
    )
    joints = np.array([[name(J, f"{s}_joint{i}") for i in (1, 2, 3)] for s in ("L", "R")])
    has_obj = obj is not None
    ojnt = name(J, "object_z") if has_obj else -1
    return GraspModel(
        model=m,
        obj=obj,
        layout=finger_layout(si),
        stiffness=si.S,
        start_z=float(m.body_pos[name(mujoco.mjtObj.mjOBJ_BODY, "object")][2]) if has_obj else float("nan"),
        palm_geom=name(G, "palm"),
        object_geom=name(G, "object") if has_obj else -1,
        phalanx_geoms=np.array([[name(G, f"{s}_phalanx{i}") for i in (1, 2, 3)] for s in ("L", "R")]),
        finger_qadr=m.jnt_qposadr[joints],
        finger_dofs=m.jnt_dofadr[joints],
        object_qadr=int(m.jnt_qposadr[ojnt]) if has_obj else -1,
        object_dof=int(m.jnt_dofadr[ojnt]) if has_obj else -1,
        tendons=np.array([name(T, "L_tendon"), name(T, "R_tendon")]),
        actuators=(
            np.array([name(A, "L_pull"), name(A, "R_pull")])
            if name(A, "L_pull") >= 0
            else np.array([[name(A, f"{s}_pull{j}") for j in (1, 2, 3)] for s in ("L", "R")])
        ),
    )


def export_mjcf(
    design: Design, obj: GraspObject | str | None, path: str | Path, *, numerics: Numerics | None = None
) -> Path:
    """Writes the scene as MJCF that opens in ``python -m mujoco.viewer``.

    Every number is written exactly (the shortest text that reads back as the same double), so
    the file loads as the model the grasp simulation uses: MuJoCo's writer rounds to 6
    significant digits by default, and a body quaternion rounded so changes how many contact
    points a phalanx has (measured: FL1 1.61 N instead of 1.23 N on paper-fixed-best).
    """
    spec = build_spec(design, obj, numerics=numerics)
    spec.compile()
    path = Path(path)
    path.write_text(_exact_xml(spec))
    return path


def _xml_precision_setter():
    """MuJoCo's own switch of its XML writer's number format (``_mjPRIVATE__set_xml_precision``,
    exported by the libmujoco the Python package ships; 0 = shortest exact text), or None."""
    import ctypes

    libs = sorted(Path(mujoco.__file__).parent.glob("libmujoco*"))
    for lib in libs:
        try:
            handle = ctypes.CDLL(str(lib))
            get, put = handle._mjPRIVATE__get_xml_precision, handle._mjPRIVATE__set_xml_precision
        except (OSError, AttributeError):
            continue
        get.restype, get.argtypes = ctypes.c_int, []
        put.restype, put.argtypes = None, [ctypes.c_int]
        return get, put
    return None


def _exact_xml(spec: mujoco.MjSpec) -> str:
    """``spec.to_xml()`` with every number exact."""
    setter = _xml_precision_setter()
    if setter is not None:
        get, put = setter
        before = get()  # thread-local in MuJoCo, as is this call
        put(0)
        try:
            return spec.to_xml()
        finally:
            put(before)
    return _patch_numbers(spec, spec.to_xml())


def _exact(v: float) -> str:
    """The shortest text that reads back as ``v`` ("0", "0.0221", "0.9255405040175664")."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def _patch_numbers(spec: mujoco.MjSpec, xml: str) -> str:
    """Without MuJoCo's switch: the rounded positions, orientations and sizes of bodies, geoms
    and sites written again from the spec's own doubles (repr reads back exactly)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    kinds = {
        "body": (spec.bodies, ("pos", "quat")),
        "geom": (spec.geoms, ("pos", "quat", "size")),
        "site": (spec.sites, ("pos", "quat", "size")),
    }
    for tag, (elements, attrs) in kinds.items():
        by_name = {e.name: e for e in elements if e.name}
        for node in root.iter(tag):
            el = by_name.get(node.get("name"))
            if el is None:
                continue
            for a in attrs:
                value = node.get(a)
                if value is not None:
                    n = len(value.split())
                    node.set(a, " ".join(_exact(v) for v in np.asarray(getattr(el, a), dtype=float)[:n]))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
