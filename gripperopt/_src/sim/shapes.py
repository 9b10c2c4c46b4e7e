"""The shapes an object of a task can have: one class per shape, and the registry ``SHAPES``.

A shape owns everything that differs between objects: its task-file size fields (mm) with their
allowed ranges, how they become the :class:`~.scenes.GraspObject`'s sizes (m) and back, the
MuJoCo geom the builder adds, the height of its centre above its lowest point, its half width as
the front camera sees it (the renderings' size check), its gaps to the open hand in the plane of
the hand (the start height), its perturbation (``sim/robustness``) and its description. Nothing
else in the package asks which shape an object has; it asks the registry (:func:`shape_of`).

Adding a shape is one class here, registered in ``SHAPES``, and one test (docs/architecture.md).
The registry's order is the order in which a robustness sample draws the object sizes (every
object of the first shape in task order, then the next shape's; for the paper's task: the
cylinder's radius, then the box's width and height).

Every shape is 60 mm deep along y where it has a depth (a cylinder, a box: deeper than the 15 mm
fingers); the hand is planar (every finger part spans the same y range around y = 0), so an
object's gaps to it are those of its section in the plane y = 0.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Mapping

import mujoco
import numpy as np

from ..errors import GripperoptError, registered
from .design_space import MM
from .geometry import circle_quads_gaps, quad_quads_gaps

SIZE_RANGE_MM = (5.0, 150.0)  # every object dimension of a task file
Y_AXIS_QUAT = [math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0]  # a geom's z-axis -> world y (builder too)


class ShapeError(GripperoptError, ValueError):
    """A shape that is not in the registry: one line listing the valid names."""


def _mm(v: float) -> float:
    return round(v / MM, 9)


class Shape:
    """The interface of a shape. ``fields`` maps each task-file size field (mm) to what it is."""

    name: ClassVar[str]
    fields: ClassVar[dict[str, str]]  # field -> its meaning, e.g. {"radius_mm": "a cylinder's radius"}
    size_range_mm: ClassVar[tuple[float, float]] = SIZE_RANGE_MM
    perturbed_sizes: ClassVar[str]  # what a robustness sample changes, e.g. "cylinder radius"
    render_note: ClassVar[str] = ""  # a sentence the report adds to a rendering's caption
    flat_sides: ClassVar[bool] = False  # vertical flat sides (the report's pinch-balance argument)
    prism: ClassVar[bool] = True  # the section extruded along y (cylinder, box); False: a solid of revolution

    def section(self, obj) -> tuple[bool, float, float]:
        """The object's section in the plane of the hand: (round, half width along x, half height
        along z), in m; round: a circle (then both halves are its radius), else a rectangle."""
        hw, hh = self.half_width(obj), self.bottom_offset(obj)
        return (not self.flat_sides, hw, hh)

    def allowed(self, field: str) -> str:
        lo, hi = self.size_range_mm
        return f"a number in [{lo:g}, {hi:g}] mm ({self.fields[field]})"

    def sizes(self, mm: Mapping[str, float]) -> dict[str, float]:
        """The GraspObject's size attributes (m) from the task-file fields (mm)."""
        raise NotImplementedError

    def size_mm(self, obj) -> dict[str, float]:
        """The task-file fields (mm) of ``obj``."""
        raise NotImplementedError

    def describe(self, obj) -> str:
        return f"{self.name} " + " x ".join(f"{v:g}" for v in self.size_mm(obj).values()) + " mm"

    def geom(self, obj) -> dict[str, Any]:
        """The keyword arguments of the object's ``MjsBody.add_geom`` (type, size, quat)."""
        raise NotImplementedError

    def bottom_offset(self, obj) -> float:
        """Height of the object's centre above its lowest point (m)."""
        raise NotImplementedError

    def half_width(self, obj) -> float:
        """Half the object's extent along x (m), as the front camera sees it."""
        raise NotImplementedError

    def gaps(self, obj, rects: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Smallest gap (m) between the object centred at (0, z_k) and the quads ``rects`` (the
        rest-pose phalanges), shape (K,)."""
        raise NotImplementedError

    def perturbed(self, obj, dims: np.ndarray, floor: float) -> dict[str, float]:
        """The size attributes of ``obj`` with one change ``dims[k]`` (m) per size field, each size
        at least ``floor`` (m)."""
        raise NotImplementedError


class Cylinder(Shape):
    """A cylinder of radius r, axis along y (modelled as a capsule longer than the fingers are deep)."""

    name = "cylinder"
    fields = {"radius_mm": "a cylinder's radius"}
    perturbed_sizes = "cylinder radius"
    render_note = "The cylinder is modelled as a capsule along y, seen end-on (docs/model.md)."

    def sizes(self, mm):
        return {"radius": mm["radius_mm"] * MM}

    def size_mm(self, obj):
        return {"radius_mm": _mm(obj.radius)}

    def describe(self, obj):
        return f"{self.name} r = {self.size_mm(obj)['radius_mm']:g} mm"

    def geom(self, obj):
        # A capsule along y whose straight part is longer than the fingers are deep: in the
        # contact region it is exactly the cylinder, and capsule-box collision is analytic.
        return {"type": mujoco.mjtGeom.mjGEOM_CAPSULE, "size": [obj.radius, obj.depth / 2, 0], "quat": Y_AXIS_QUAT}

    def bottom_offset(self, obj):
        return obj.radius

    def half_width(self, obj):
        return obj.radius

    def gaps(self, obj, rects, z):
        centres = np.column_stack([np.zeros_like(z), z])
        return circle_quads_gaps(centres, obj.radius, rects)

    def perturbed(self, obj, dims, floor):
        return {"radius": max(obj.radius + dims[0], floor)}


class Box(Shape):
    """A box of width x (along x) and height z (along z)."""

    name = "box"
    fields = {"width_mm": "a box's width along x", "height_mm": "a box's height along z"}
    perturbed_sizes = "box width and height"
    flat_sides = True

    def sizes(self, mm):
        return {"half_x": mm["width_mm"] * MM / 2, "half_z": mm["height_mm"] * MM / 2}

    def size_mm(self, obj):
        return {"width_mm": _mm(2 * obj.half_x), "height_mm": _mm(2 * obj.half_z)}

    def geom(self, obj):
        return {"type": mujoco.mjtGeom.mjGEOM_BOX, "size": [obj.half_x, obj.depth / 2, obj.half_z]}

    def bottom_offset(self, obj):
        return obj.half_z

    def half_width(self, obj):
        return obj.half_x

    def gaps(self, obj, rects, z):
        hx, hz = obj.half_x, obj.half_z
        quad = np.array([[-hx, -hz], [hx, -hz], [hx, hz], [-hx, hz]])
        shifts = np.column_stack([np.zeros_like(z), z])
        return quad_quads_gaps(quad, shifts, rects)

    def perturbed(self, obj, dims, floor):
        return {"half_x": max(obj.half_x + dims[0] / 2, floor / 2), "half_z": max(obj.half_z + dims[1] / 2, floor / 2)}


class Sphere(Cylinder):
    """A sphere of radius r (an enveloping grasp of a ball). Its section in the plane of the hand is
    the circle of radius r, so its gaps to the open hand are the cylinder's circle formula (the
    hand is planar: every phalanx spans the same y range around y = 0, where the sphere is widest)."""

    name = "sphere"
    fields = {"radius_mm": "a sphere's radius"}
    perturbed_sizes = "sphere radius"
    render_note = ""
    prism = False

    def geom(self, obj):
        return {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "size": [obj.radius, 0, 0]}


SHAPES: dict[str, Shape] = {s.name: s for s in (Cylinder(), Box(), Sphere())}  # the registry, in draw order


def shape(name: str) -> Shape:
    """The registered shape ``name``; a :class:`ShapeError` listing the valid names otherwise."""
    return registered(SHAPES, name, "shape", ShapeError)


def shape_of(obj) -> Shape:
    """The shape of a GraspObject."""
    return shape(obj.shape)


def size_fields() -> tuple[str, ...]:
    """Every shape's task-file size fields, each once, in registry order."""
    return tuple(dict.fromkeys(f for s in SHAPES.values() for f in s.fields))


def perturbed_sizes(objects=None) -> str:
    """What a robustness sample changes, for the shapes of ``objects`` (every registered shape when
    None), in registry order: 'cylinder radius, box width and height'."""
    used = None if objects is None else {o.shape for o in objects}
    return ", ".join(s.perturbed_sizes for s in SHAPES.values() if used is None or s.name in used)


def describe_sizes() -> str:
    """What each registered shape's sizes are, for help texts: 'cylinder (radius_mm), box (width_mm, height_mm)'."""
    return ", ".join(f"{s.name} ({', '.join(s.fields)})" for s in SHAPES.values())


__all__ = [
    "SHAPES",
    "SIZE_RANGE_MM",
    "Shape",
    "ShapeError",
    "describe_sizes",
    "perturbed_sizes",
    "shape",
    "shape_of",
    "size_fields",
]
