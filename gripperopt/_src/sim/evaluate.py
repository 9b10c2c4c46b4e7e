"""A design -> both grasps -> the paper's objectives f1..f4 and constraints (7)-(11).

Every constraint is a number g with g <= 0 meaning satisfied, in N for the
forces and in mm for the finger length. A grasp that fails (cannot reach F_C,
ejects the object, unstable, several settled states) is infeasible with a
``norm`` constraint equal to how far |F| stayed from F_C, so that a search can
climb out.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Mapping

import numpy as np

from .builder import compile_grasp_model
from .scene_cache import SceneCache
from .design_space import L_FINGER_MAX_MM, Design, bounds, design_to_vector, finger_length_mm
from .grasp import FORCE_KEYS, GAP_SLOPE, GraspResult, GraspSimulator
from .numerics import Numerics, default_config
from .scenes import OBJECTS, GraspObject

OBJECT_NAMES = tuple(OBJECTS)  # ("box", "cylinder")
F_MIN_CONTACT = 0.4  # N, paper Section II-B
OBJECTIVE_NAMES = ("f1", "f2", "f3", "f4")
CONSTRAINT_NAMES = (
    "L_F",  # (7)  L_F - 120 mm
    "box.FL2", "box.FL3",  # (8)  0.4 N - F_Li
    "cylinder.FL2", "cylinder.FL3",  # (8)
    "cylinder.F0",  # (9)  0.4 N - F0, cylinder only
    "box.norm", "cylinder.norm",  # (10) ||F| - F_C| - eps
    "bounds",  # (11) largest excess over Table I, as a share of the range
)


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """Both grasps of one design and what the optimiser sees of them."""

    design: Design
    grasps: dict[str, GraspResult]
    objectives: dict[str, float]  # f1..f4 in N
    constraints: dict[str, float]  # name -> g, g <= 0 satisfied
    feasible: bool
    reason: str  # '' when feasible, else the first reason
    wall_time: float  # s

    @property
    def violation(self) -> float:
        """Sum of the positive parts of the constraints (pymoo's CV)."""
        return float(sum(max(0.0, g) for g in self.constraints.values()))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form printed by ``gripperopt evaluate --json``."""
        return {
            "design": self.design.to_dict(),
            "grasps": {name: grasp_to_dict(g) for name, g in self.grasps.items()},
            "objectives": {k: _num(v) for k, v in self.objectives.items()},  # null: the grasp failed
            "constraints": {k: _num(v) for k, v in self.constraints.items()},
            "feasible": self.feasible,
            "reason": self.reason,
        }


def grasp_to_dict(g: GraspResult) -> dict[str, Any]:
    return {
        "F_A": _num(g.F_A),
        "F_total_actuator": _num(g.F_total_actuator),
        "forces": {k: _num(v) for k, v in g.forces.items()},
        "norm": _num(g.norm),
        "std": _num(g.std),
        "feasible": g.feasible,
        "reason": g.reason,
        "violation": _num(g.violation),
        "steps": g.steps,
        "q_left_rad": [_num(v) for v in g.q[0]],
        "q_right_rad": [_num(v) for v in g.q[1]],
        "object_z_mm": _num(g.object_z * 1e3),
        "gaps_mm": {k: _num(v * 1e3) for k, v in g.gaps.items()},
        "penetration_mm": _num(g.penetration * 1e3),
    }


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


_SCENES: dict[tuple[str, Numerics], SceneCache] = {}  # one compiled scene per object and settings, per process


def grasp(design: Design, obj: str | GraspObject, *, numerics: Numerics | None = None) -> GraspResult:
    """Loads ``design`` into this process's compiled scene of ``obj`` and runs the grasp protocol.

    ``obj`` is an object's name, or a GraspObject of other sizes (compiled afresh, not cached)."""
    num = numerics or default_config()
    if isinstance(obj, GraspObject):
        return GraspSimulator(compile_grasp_model(design, obj, numerics=num), numerics=num).solve()
    scene = _SCENES.get((obj, num))
    if scene is None:
        scene = _SCENES[(obj, num)] = SceneCache(obj, numerics=num)
    gm = scene.load(design)
    return GraspSimulator(gm, numerics=num, data=scene.data).solve()


def objectives_and_constraints(design: Design, grasps: dict[str, GraspResult], numerics: Numerics) -> tuple[dict, dict]:
    box, cyl = grasps["box"], grasps["cylinder"]
    # A failed grasp has no F_A at |F| = F_C and so no objectives: NaN (null in JSON).
    nan = math.nan
    obj = {"f1": box.F_A if box.feasible else nan, "f2": cyl.F_A if cyl.feasible else nan,
           "f3": box.std if box.feasible else nan, "f4": cyl.std if cyl.feasible else nan}
    eps = numerics.force_tol

    def norm_g(g: GraspResult) -> float:
        if not g.feasible:
            return g.violation
        return abs(g.norm - numerics.force_target) - eps

    lo, hi = bounds(design.mode)
    x = design_to_vector(design)
    span = np.where(hi > lo, hi - lo, 1.0)
    excess = float(np.max(np.maximum(lo - x, x - hi) / span))
    def contact_g(g: GraspResult, key: str) -> float:
        # A surface that does not touch at all adds GAP_SLOPE per metre of gap, so the search sees
        # a slope toward contact instead of a flat 0.4 N; zero whenever it touches.
        return F_MIN_CONTACT - g.forces[key] + GAP_SLOPE * g.gaps.get(key, 0.0)

    con = {
        "L_F": finger_length_mm(design) - L_FINGER_MAX_MM,
        "box.FL2": contact_g(box, "FL2"),
        "box.FL3": contact_g(box, "FL3"),
        "cylinder.FL2": contact_g(cyl, "FL2"),
        "cylinder.FL3": contact_g(cyl, "FL3"),
        "cylinder.F0": contact_g(cyl, "F0"),
        "box.norm": norm_g(box),
        "cylinder.norm": norm_g(cyl),
        "bounds": excess,
    }
    return obj, con


def evaluate(design: Design, *, numerics: Numerics | None = None,
             objects: Mapping[str, GraspObject] | None = None) -> Evaluation:
    """Both grasps, objectives and constraints of ``design``. Never raises for a valid design.

    ``objects`` replaces the study's objects by name (e.g. ``{"cylinder": a cylinder of r = 41 mm}``)."""
    num = numerics or default_config()
    t0 = time.perf_counter()
    objects = objects or {}
    grasps = {name: grasp(design, objects.get(name, name), numerics=num) for name in OBJECT_NAMES}
    objectives, constraints = objectives_and_constraints(design, grasps, num)
    reasons = [f"{n}: {g.reason}" for n, g in grasps.items() if not g.feasible]
    reasons += [f"constraint {k} violated by {v:.3g}" for k, v in constraints.items() if v > 0 and not k.endswith(".norm")]
    return Evaluation(
        design=design,
        grasps=grasps,
        objectives=objectives,
        constraints=constraints,
        feasible=not reasons,
        reason=reasons[0] if reasons else "",
        wall_time=time.perf_counter() - t0,
    )


__all__ = ["Evaluation", "evaluate", "grasp", "FORCE_KEYS", "CONSTRAINT_NAMES", "OBJECTIVE_NAMES"]
