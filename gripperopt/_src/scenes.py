"""The grasped objects and where they start.

The object sits on the symmetry axis (x = 0), moves only along z, and starts
as low as it can without touching the open, rest-pose hand
(``model-conventions.md``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .design_space import DesignError
from .geometry import FingerLayout, circle_rect_gap, phalanx_corners, rect_rect_gap


@dataclasses.dataclass(frozen=True)
class GraspObject:
    """An object of the study. Sizes in metres; ``depth`` is along y."""

    name: str
    shape: str  # 'cylinder' or 'box'
    radius: float = 0.0  # cylinder
    half_x: float = 0.0  # box half-width
    half_z: float = 0.0  # box half-height
    depth: float = 0.060  # deeper than the 15 mm fingers, as the conventions ask
    mass: float = 0.020  # kg; gravity is off, so mass only sets the settling dynamics
    grasp: str = ""  # 'enveloping' or 'pinch'

    @property
    def bottom_offset(self) -> float:
        """Height of the object's centre above its lowest point."""
        return self.radius if self.shape == "cylinder" else self.half_z


def cylinder() -> GraspObject:
    """Enveloping grasp: a cylinder of radius 40 mm, axis along y."""
    return GraspObject(name="cylinder", shape="cylinder", radius=0.040, grasp="enveloping")


def box() -> GraspObject:
    """Flat pinch: a box 30 mm wide (x) and 50 mm long (z)."""
    return GraspObject(name="box", shape="box", half_x=0.015, half_z=0.025, grasp="pinch")


OBJECTS = {"box": box, "cylinder": cylinder}


def get_object(name: str) -> GraspObject:
    if name not in OBJECTS:
        raise DesignError(f"object '{name}' not found; available: {', '.join(OBJECTS)}")
    return OBJECTS[name]()


# Clearance between the object and the open hand at the start, metres. Small against
# every finger dimension (>= 5 mm) and large against the contact penetration (< 0.2 mm).
START_CLEARANCE = 0.2e-3


def object_gap(obj: GraspObject, layout: FingerLayout, z: float) -> float:
    """Smallest gap (m) between the object centred at (0, z) and the rest-pose hand."""
    rects = phalanx_corners(layout, (0.0, 0.0, 0.0), side=+1)  # the hand is symmetric
    if obj.shape == "cylinder":
        c = np.array([0.0, z])
        return min(circle_rect_gap(c, obj.radius, r) for r in rects)
    hx, hz = obj.half_x, obj.half_z
    quad = np.array([[-hx, z - hz], [hx, z - hz], [hx, z + hz], [-hx, z + hz]])
    return min(rect_rect_gap(quad, r) for r in rects)


def start_height(obj: GraspObject, layout: FingerLayout) -> float:
    """The lowest centre height z (m) at which the object clears the open hand.

    On the palm (z = bottom offset) where it fits; otherwise the first height,
    scanning upward in 0.5 mm steps and refined by bisection to 1 µm, with
    ``START_CLEARANCE`` to spare.
    """
    z0 = obj.bottom_offset
    if object_gap(obj, layout, z0) >= START_CLEARANCE:
        return z0
    step = 0.5e-3
    lo = z0
    z = z0
    top = z0 + 0.3  # far above any finger (L_F <= 170 mm)
    while z < top:
        z += step
        if object_gap(obj, layout, z) >= START_CLEARANCE:
            hi = z
            break
        lo = z
    else:  # pragma: no cover - a finger is at most 170 mm long
        raise RuntimeError("object never clears the hand")
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        if object_gap(obj, layout, mid) >= START_CLEARANCE:
            hi = mid
        else:
            lo = mid
    return hi
