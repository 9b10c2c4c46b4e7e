"""A design -> the grasps of a task -> its objectives and constraints (7)-(11).

The task (``task.py``; default the paper's two grasps, f1..f4) says which grasps, what each
targets and which objectives and constraints it contributes.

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

import collections

from .scene_cache import SceneCache
from .design_space import L_FINGER_MAX_MM, Design, DesignError, finger_length_mm
from .grasp import FORCE_KEYS, GAP_SLOPE, NOT_UNIQUE, GraspResult, GraspSimulator
from .numerics import Numerics, contact_friction_on, default_config
from .scenes import GraspObject, get_object
from .task import F_MIN_CONTACT, Grasp, Task, paper_task  # noqa: F401

_PAPER = paper_task()
# The paper task's names (the default everywhere); a task's own are Task.names, .objective_names, ...
OBJECT_NAMES = _PAPER.names  # ("box", "cylinder")
OBJECTIVE_NAMES = _PAPER.objective_names  # ("f1", "f2", "f3", "f4")
CONSTRAINT_NAMES = _PAPER.constraint_names  # L_F, box.FL2, box.FL3, cylinder.FL2/FL3/F0, box/cylinder.norm, bounds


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
    def unchecked(self) -> bool:
        """True while a grasp's uniqueness check is deferred (``evaluate(..., defer_unique=True)``)."""
        return any(g.unchecked for g in self.grasps.values())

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


# A grasp depends on the closing speed (issue 33) where its fast and slow closes disagree: F_A by more
# than CLOSING_AGREE_MAX (relative), or one holds and the other does not.
CLOSING_AGREE_MAX = 0.02


def closing_agreement(fast: Mapping[str, Any], slow: Mapping[str, Any]) -> dict[str, Any]:
    """Whether a grasp's fast and slow closes agree (``grasp_to_dict`` of each): ``agree``, the two
    F_A (N, None where the grasp fails), their relative difference and, where they disagree, why."""
    fa, sa = fast.get("F_A"), slow.get("F_A")
    held = (bool(fast["feasible"]), bool(slow["feasible"]))
    rel = None
    if held == (True, True) and fa and sa:
        rel = abs(sa - fa) / fa
        why = "" if rel <= CLOSING_AGREE_MAX else f"F_A {100 * rel:.1f} % apart (> {100 * CLOSING_AGREE_MAX:g} %)"
    elif held == (False, False):
        why = ""
    else:
        why = "held by the fast close only" if held[0] else "held by the slow close only"
    return {
        "agree": not why,
        "fast_F_A": fa if held[0] else None,
        "slow_F_A": sa if held[1] else None,
        "rel": rel,
        "why": why,
    }


def _other_closing(closing: str) -> str:
    return "slow" if closing == "fast" else "fast"


def _agreement(closing: str, mine: Mapping[str, Any], theirs: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`closing_agreement` of ``mine`` (a grasp closed at ``closing``) and ``theirs`` (at the other speed)."""
    fast, slow = (mine, theirs) if closing == "fast" else (theirs, mine)
    return closing_agreement(fast, slow)


def closing_check(
    design: Design, held: Mapping[str, Mapping[str, Any]], *, numerics: Numerics, task: Task | None = None
) -> dict[str, dict[str, Any]]:
    """Each grasp of ``design`` at the other closing speed than ``numerics.closing``, against ``held``
    (grasp name -> the run's own answer, with at least ``F_A`` and ``feasible``: a stored row's or
    ``grasp_to_dict``'s): grasp name -> :func:`closing_agreement`, plus ``closing``, the speed of
    ``held``. The other close runs the whole evaluation, its own checks included. With contact
    friction there is one close (the staircase from below): ``{}``."""
    if contact_friction_on(numerics):
        return {}
    other = _other_closing(numerics.closing)
    ev = evaluate(design, numerics=dataclasses.replace(numerics, closing=other, closing_agree=False), task=task)
    return {
        name: {**_agreement(numerics.closing, mine, grasp_to_dict(ev.grasps[name])), "closing": numerics.closing}
        for name, mine in held.items()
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
        # with contact friction: the spread of F_A over the perturbed loading paths (grasp.PATH_STARTS)
        **(
            {"path_spread": g.path_spread, "path_force_spread_n": _num(g.path_force_spread)}
            if math.isfinite(g.path_spread)
            else {}
        ),
    }


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


# Compiled scenes, one per object and settings, per process, each with the simulator that runs its
# grasps (GraspSimulator.rebind for each new design); the least recently used goes beyond
# _MAX_SCENES (a robustness study makes a new object per sample).
_SCENES: "collections.OrderedDict[tuple[GraspObject, Numerics], _Scene]" = collections.OrderedDict()
_MAX_SCENES = 16


@dataclasses.dataclass
class _Scene:
    cache: SceneCache
    sim: GraspSimulator | None = None

    def simulator(self, design: Design, num: Numerics) -> GraspSimulator:
        """The scene loaded with ``design`` and its simulator on it."""
        gm = self.cache.load(design)
        if self.sim is None:
            self.sim = GraspSimulator(gm, numerics=num, data=self.cache.data)
            return self.sim
        return self.sim.rebind(gm)


def _scene(obj: str | GraspObject | Grasp, num: Numerics) -> tuple[_Scene, Numerics]:
    """This process's compiled scene of ``obj`` and the numerics its grasp runs with (a task's
    Grasp brings its target force)."""
    if isinstance(obj, Grasp):
        num = _grasp_numerics(num, obj)
        obj = obj.object
    elif isinstance(obj, str):
        obj = get_object(obj)
    key = (obj, num)
    scene = _SCENES.get(key)
    if scene is None:
        scene = _SCENES[key] = _Scene(SceneCache(obj, numerics=num))
        while len(_SCENES) > _MAX_SCENES:
            _SCENES.popitem(last=False)
    else:
        _SCENES.move_to_end(key)
    return scene, num


def grasp(
    design: Design, obj: str | GraspObject | Grasp, *, numerics: Numerics | None = None, defer_unique: bool = False
) -> GraspResult:
    """Loads ``design`` into this process's compiled scene of ``obj`` and runs the grasp protocol.

    ``obj`` is one of the paper's objects by name, a GraspObject, or a task's Grasp (its target
    force then replaces ``numerics.force_target``). ``defer_unique``: the uniqueness check is put
    off (``GraspResult.deferred``; :func:`check_grasp` runs it)."""
    scene, num = _scene(obj, numerics or default_config())
    result = scene.simulator(design, num).solve(defer_unique=defer_unique)
    return result if result.deferred is not None else _closing_checked(design, obj, result, num)


def check_grasp(
    design: Design, obj: str | GraspObject | Grasp, result: GraspResult, *, numerics: Numerics | None = None
) -> GraspResult:
    """Runs the uniqueness check that ``grasp(..., defer_unique=True)`` put off (in any process):
    the same result as ``grasp(design, obj)``. A result with nothing deferred is returned as is."""
    if result.deferred is None:
        return result
    scene, num = _scene(obj, numerics or default_config())
    return _closing_checked(design, obj, scene.simulator(design, num).check_deferred(result), num)


def _closing_checked(design: Design, obj: str | GraspObject | Grasp, result: GraspResult, num: Numerics) -> GraspResult:
    """``result`` once the closing-speed check of ``num.closing_agree`` has run: a held grasp closed
    again at the other speed (that close's own check not run: its answer is what is compared) must be
    held there too with F_A within CLOSING_AGREE_MAX, else it is infeasible (a reason of the uniqueness
    check's kind, NOT_UNIQUE, so that a run treats it as one). Its steps and forwards are added."""
    if not num.closing_agree or not result.feasible:
        return result
    other_closing = _other_closing(num.closing)
    other = grasp(
        design, obj, numerics=dataclasses.replace(num, closing=other_closing, closing_agree=False), defer_unique=True
    )
    agree = _agreement(num.closing, grasp_to_dict(result), grasp_to_dict(other))
    counted = dataclasses.replace(result, steps=result.steps + other.steps, forwards=result.forwards + other.forwards)
    if agree["agree"]:
        return counted
    there = f"{other.F_A:.4g} N {other_closing}" if other.feasible else f"not held {other_closing} ({other.reason})"
    reason = (
        f"{NOT_UNIQUE} answer at the two closing speeds ({agree['why']}): F_A = {result.F_A:.4g} N "
        f"{num.closing}, {there}"
    )
    violation = float(max(abs(result.norm - num.force_target), num.force_tol))
    return dataclasses.replace(counted, feasible=False, reason=reason, violation=violation)


def _grasp_numerics(num: Numerics, g: Grasp) -> Numerics:
    return num if num.force_target == g.force_target else dataclasses.replace(num, force_target=g.force_target)


def objectives_and_constraints(
    design: Design, grasps: dict[str, GraspResult], numerics: Numerics, task: Task | None = None, *, build_problems=None
) -> tuple[dict, dict]:
    """The task's objectives (NaN for a grasp that failed) and constraints (g <= 0 satisfied).
    ``build_problems``: the task's build rule's problems when the caller has them already."""
    task = task or _PAPER
    # A failed grasp has no F_A at |F| = F_C and so no objectives: NaN (null in JSON).
    nan = math.nan
    obj = {}
    for f, name, kind in task.objectives:
        g = grasps[name]
        obj[f] = (g.F_A if kind == "F_A" else g.std) if g.feasible else nan
    eps = numerics.force_tol

    def norm_g(g: GraspResult, spec: Grasp) -> float:
        if not g.feasible:
            return g.violation
        return abs(g.norm - spec.force_target) - eps

    space = design.space
    lo = np.array([p.lower for p in space])
    hi = np.array([p.upper for p in space])
    x = np.array([design.values[p.name] for p in space], dtype=float)
    span = np.where(hi > lo, hi - lo, 1.0)
    excess = float(np.max(np.maximum(lo - x, x - hi) / span))

    def contact_g(g: GraspResult, key: str, spec: Grasp) -> float:
        # A surface that does not touch at all adds GAP_SLOPE per metre of gap, so the search sees
        # a slope toward contact instead of a flat minimum force; zero whenever it touches.
        return spec.force_min - g.forces[key] + GAP_SLOPE * g.gaps.get(key, 0.0)

    con = {"L_F": finger_length_mm(design) - L_FINGER_MAX_MM}
    for spec in task.grasps:
        for key in spec.contact_keys:
            con[f"{spec.name}.{key}"] = contact_g(grasps[spec.name], key, spec)
    for spec in task.grasps:
        con[f"{spec.name}.norm"] = norm_g(grasps[spec.name], spec)
    con["bounds"] = excess
    if task.build is not None:  # the run asks for buildable designs (fab/buildable.py)
        found = build_problems if build_problems is not None else task.build.problems(design, task, grasps)
        con.update(task.build.constraints(found))
    return obj, con


def describe_violation(name: str, design: Design, grasps: dict[str, GraspResult], task: Task) -> str:
    """A violated constraint in words, with its value and its bound in their units."""
    if name == "L_F":
        length = finger_length_mm(design)
        return (
            f"constraint L_F: the finger is {length:.1f} mm long, {length - L_FINGER_MAX_MM:.1f} mm over the "
            f"limit of {L_FINGER_MAX_MM:g} mm"
        )
    if name == "bounds":
        return "constraint bounds: a parameter lies outside its Table I range"
    grasp_name, key = name.rsplit(".", 1)
    spec, g = task.grasp(grasp_name), grasps[grasp_name]
    gap = g.gaps.get(key, 0.0)
    where = f" (it does not touch: {1e3 * gap:.1f} mm from the object)" if gap > 0 else ""
    return (
        f"constraint {name}: the contact force {key} is {g.forces[key]:.3f} N, below the minimum of "
        f"{spec.force_min:g} N{where}"
    )


def check_design_for_task(design: Design, task: Task) -> None:
    """A variable design must have the task's stiffness sets; raises DesignError (one line)."""
    if design.mode == "variable" and tuple(design.stiffness_sets) != task.stiffness_sets:
        raise DesignError(
            f"the design's stiffness sets ({', '.join(design.stiffness_sets)}) are not those of the "
            f"task '{task.name}'; allowed: {', '.join(task.stiffness_sets)}"
        )


def evaluate(
    design: Design,
    *,
    numerics: Numerics | None = None,
    task: Task | None = None,
    objects: Mapping[str, GraspObject] | None = None,
    defer_unique: bool = False,
) -> Evaluation:
    """Every grasp of ``task`` (default: the paper's two), its objectives and constraints.
    Never raises for a valid design of the task.

    ``objects`` replaces the task's objects by grasp name (e.g. ``{"cylinder": a cylinder of
    r = 41 mm}``). Each grasp's target force is the task's (``numerics.force_target`` is not used).
    ``defer_unique``: the grasps' uniqueness checks are put off (``Evaluation.unchecked``);
    :func:`finish_checks` runs them and gives what ``evaluate`` gives without it, bit for bit."""
    num = numerics or default_config()
    task = task or _PAPER
    if objects:
        task = task.with_objects(objects)
    check_design_for_task(design, task)
    t0 = time.perf_counter()
    grasps = {g.name: grasp(design, g, numerics=num, defer_unique=defer_unique) for g in task.grasps}
    return _evaluation(design, grasps, num, task, time.perf_counter() - t0)


def finish_checks(ev: Evaluation, *, numerics: Numerics | None = None, task: Task | None = None) -> Evaluation:
    """``ev`` with the uniqueness checks that ``evaluate(..., defer_unique=True)`` put off run
    (``task`` and ``numerics`` as given to it); ``ev`` itself when none was."""
    if not ev.unchecked:
        return ev
    return checked_evaluation(ev.design, ev.grasps, numerics=numerics, task=task, wall_time=ev.wall_time)


def checked_evaluation(
    design: Design,
    grasps: Mapping[str, GraspResult],
    *,
    numerics: Numerics | None = None,
    task: Task | None = None,
    wall_time: float = 0.0,
) -> Evaluation:
    """The evaluation of ``design`` from its grasps as ``evaluate(..., defer_unique=True)`` left
    them, their deferred checks run (a worker gets the grasps and the design's vector: a Design
    is rebuilt from its values, bit for bit)."""
    num = numerics or default_config()
    task = task or _PAPER
    t0 = time.perf_counter()
    done = {g.name: check_grasp(design, g, grasps[g.name], numerics=num) for g in task.grasps}
    return _evaluation(design, done, num, task, wall_time + time.perf_counter() - t0)


def _evaluation(
    design: Design, grasps: dict[str, GraspResult], num: Numerics, task: Task, wall_time: float
) -> Evaluation:
    found = task.build.problems(design, task, grasps) if task.build is not None else None
    objectives, constraints = objectives_and_constraints(design, grasps, num, task, build_problems=found)
    built = set(task.build.constraint_names) if task.build is not None else set()
    reasons = [f"{n}: {g.reason}" for n, g in grasps.items() if not g.feasible]
    reasons += [
        describe_violation(k, design, grasps, task)
        for k, v in constraints.items()
        if v > 0 and not k.endswith(".norm") and k not in built
    ]
    if found:  # the build rule's problems, in its words
        reasons += [f"constraint {p.constraint}: {p.text}" for p in found]
    return Evaluation(
        design=design,
        grasps=grasps,
        objectives=objectives,
        constraints=constraints,
        feasible=not reasons,
        reason=reasons[0] if reasons else "",
        wall_time=wall_time,
    )


__all__ = [
    "Evaluation",
    "evaluate",
    "finish_checks",
    "checked_evaluation",
    "grasp",
    "check_grasp",
    "FORCE_KEYS",
    "CONSTRAINT_NAMES",
    "OBJECTIVE_NAMES",
]
