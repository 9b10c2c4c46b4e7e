"""The grasped objects and where they start.

The object sits on the symmetry axis (x = 0), moves only along z, and starts
as low as it can without touching the open, rest-pose hand
(``model-conventions.md``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .design_space import PAPER_OBJECT_SETS, DesignError
from .geometry import FingerLayout, phalanx_corners
from .grasp_types import ENVELOPING, PINCH, grasp_type_of
from .numerics import OBJECT_STARTS
from .shapes import shape_of


@dataclasses.dataclass(frozen=True)
class GraspObject:
    """An object of the study. Sizes in metres; ``depth`` is along y. What its shape means (which
    sizes it uses, its geom, its gaps) is the shape's, in the registry of ``shapes.py``."""

    name: str
    shape: str  # a name of shapes.SHAPES
    radius: float = 0.0  # round shapes (cylinder)
    half_x: float = 0.0  # box half-width
    half_z: float = 0.0  # box half-height
    depth: float = 0.060  # deeper than the 15 mm fingers, as the conventions ask
    mass: float = 0.020  # kg; gravity is off, so mass only sets the settling dynamics
    grasp: str = ""  # a name of grasp_types.GRASP_TYPES
    stiffness: str = ""  # variable mode: the prefix of this grasp's stiffness parameters (SE -> SE1..SE3)

    def __post_init__(self):
        shape_of(self)  # a shape not in the registry is a ShapeError naming the valid ones

    @property
    def bottom_offset(self) -> float:
        """Height of the object's centre above its lowest point."""
        return shape_of(self).bottom_offset(self)

    @property
    def half_width(self) -> float:
        """Half the object's extent along x (m), as the front camera sees it."""
        return shape_of(self).half_width(self)


def cylinder() -> GraspObject:
    """Enveloping grasp: a cylinder of radius 40 mm, axis along y."""
    return GraspObject(
        name="cylinder", shape="cylinder", radius=0.040, grasp=ENVELOPING.name, stiffness=PAPER_OBJECT_SETS["cylinder"]
    )


def box() -> GraspObject:
    """Flat pinch: a box 30 mm wide (x) and 50 mm long (z)."""
    return GraspObject(
        name="box", shape="box", half_x=0.015, half_z=0.025, grasp=PINCH.name, stiffness=PAPER_OBJECT_SETS["box"]
    )


OBJECTS = {"box": box, "cylinder": cylinder}  # the paper's two objects


def get_object(name: str) -> GraspObject:
    if name not in OBJECTS:
        raise DesignError(f"object '{name}' not found; available: {', '.join(OBJECTS)}")
    return OBJECTS[name]()


# Clearance between the object and the open hand at the start, metres. Small against
# every finger dimension (>= 5 mm) and large against the contact penetration (< 0.2 mm).
START_CLEARANCE = 0.2e-3


def _open_hand(layout: FingerLayout) -> np.ndarray:
    """The rest-pose phalanx corners of ``layout``'s right finger (the hand is symmetric), (3, 4, 2)."""
    return phalanx_corners(layout, (0.0, 0.0, 0.0), side=+1)


def object_gaps(
    obj: GraspObject, layout: FingerLayout, z: np.ndarray | float, *, rects: np.ndarray | None = None
) -> np.ndarray:
    """Smallest gap (m) between the object centred at (0, z_k) and the rest-pose hand, shape (K,).
    ``rects``: ``layout``'s open hand (:func:`_open_hand`), when already computed."""
    z = np.atleast_1d(np.asarray(z, dtype=float))
    return shape_of(obj).gaps(obj, _open_hand(layout) if rects is None else rects, z)


# Where a pinch grasp's object starts (Numerics.object_start): "palm", as low as the open hand allows
# (the default, model-conventions.md); "pinch", between the pads, clear of the palm (pinch_height).
PINCH_PALM_CLEARANCE = 1e-3  # m: with the pinch start, the object's bottom at least this far above the palm


def pinch_height(layout: FingerLayout) -> float:
    """The pinch start (m): the centre height of the middle of phalanx 3's inner face in the open,
    rest-pose hand, where the closing phalanx 3 meets the sides of an object centred there."""
    c = _open_hand(layout)[2]
    return float((c[2, 1] + c[3, 1]) / 2)  # corners 2, 3: the inner face's ends


def start_height(obj: GraspObject, layout: FingerLayout, start: str = "palm") -> float:
    """The lowest centre height z (m) at which the object clears the open hand.

    On the palm (z = bottom offset) where it fits; otherwise the first height of a
    0.5 mm scan upward that clears it, refined on a 1 µm grid, with
    ``START_CLEARANCE`` to spare. (Each scan is one batch of array operations over its heights and
    the three phalanges; its cost is numpy's per-call cost, not the heights: scanning in batches of
    64 heights that stops at the first clear one was slower, measured with the per-phalanx form.)
    With ``start = "pinch"`` a pinch grasp's object starts instead at :func:`pinch_height`, at least
    PINCH_PALM_CLEARANCE above the palm, or higher where the open hand is in the way.
    """
    if start not in OBJECT_STARTS:
        raise ValueError(f"object_start = {start!r} is not known; allowed: {', '.join(OBJECT_STARTS)}")
    z0 = obj.bottom_offset
    if start == "pinch" and grasp_type_of(obj).starts_between_pads:
        z0 = max(z0 + PINCH_PALM_CLEARANCE, pinch_height(layout))
    rects = _open_hand(layout)  # once for the three scans below
    if object_gaps(obj, layout, z0, rects=rects)[0] >= START_CLEARANCE:  # on the palm (most boxes): no scan
        return z0
    coarse = z0 + np.arange(0, 601) * 0.5e-3  # up to 0.3 m, far above any finger (L_F <= 170 mm)
    ok = object_gaps(obj, layout, coarse, rects=rects) >= START_CLEARANCE
    if ok[0]:  # pragma: no cover - the same test as above, evaluated in a batch
        return z0
    first = int(np.argmax(ok))
    if not ok[first]:  # pragma: no cover - a finger is at most 170 mm long
        raise RuntimeError("object never clears the hand")
    fine = coarse[first - 1] + np.arange(1, 501) * 1e-6
    ok_fine = object_gaps(obj, layout, fine, rects=rects) >= START_CLEARANCE
    return float(fine[int(np.argmax(ok_fine))])
