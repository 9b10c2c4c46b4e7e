"""The task of a study: the grasps a design is asked to do, and what each contributes.

A :class:`Task` names its grasps (:class:`Grasp`): for each, the object (one of the shapes of
``shapes.SHAPES`` with its size fields: a cylinder of radius r or a box of width x height, 60 mm
deep, so deeper than the fingers, ...), the grasp type
(one of ``grasp_types.GRASP_TYPES``), the target total contact force F_C, the minimum contact force
of its contact constraints, the objectives it contributes (``F_A`` and/or ``sigma``) and, for
variable stiffness, the name of its own stiffness set (prefix ``SE`` -> ``SE1..SE3``).

Everything that depends on the grasps is derived here, once:

* objectives ``f1..fK``: the F_A of every grasp that contributes it, in task order, then the
  σ(F) of every grasp that contributes it (the paper: f1 = F_A(box), f2 = F_A(cylinder),
  f3 = σ(box), f4 = σ(cylinder));
* constraints: ``L_F``; per grasp ``NAME.FL2``, ``NAME.FL3`` and, for an enveloping grasp,
  ``NAME.F0`` (the palm; the grasp type's ``contact_keys``); per grasp ``NAME.norm``; ``bounds``;
* variable mode's stiffness sets: by grasp type in the registry's order (the enveloping grasps'
  first, then the pinch grasps'), each in task order (the paper's SE before SP): 18 geometry
  parameters + 3 per grasp.

The built-in :func:`paper_task` is the paper's two grasps (its evaluations are those of the
tool before tasks existed, bit for bit). :func:`load_task` reads a TOML file (format in
docs/tasks.md); :meth:`Task.to_toml` writes one, which a run folder keeps as ``task.toml``.
Every mistake in a task file is a :class:`TaskError` of one line naming the field, the value
and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path
from typing import Any, Mapping

from ..errors import GripperoptError
from .design_space import GEOMETRY_NAMES, PAPER_STIFFNESS_SETS, stiffness_names
from .grasp_types import GRASP_TYPES, GraspType, grasp_type_of
from .scenes import GraspObject, box, cylinder
from .shapes import SHAPES, shape, shape_of, size_fields

OBJECTIVE_KINDS = ("F_A", "sigma")  # the tendon tension at F_C, and σ(F) of the four contact forces
F_MIN_CONTACT = 0.4  # N, paper Section II-B
F_TARGET = 2.0  # N, F_C
MAX_GRASPS = 8
_GRASP_FIELDS = (
    "name",
    "object",
    *size_fields(),
    "type",
    "target_force_n",
    "min_contact_force_n",
    "objectives",
    "stiffness",
)
_REQUIRED = ("name", "object", "type", "target_force_n", "min_contact_force_n")
_TOP_FIELDS = ("name", "description", "grasp")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
_PREFIX = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,39}$")


class TaskError(GripperoptError, ValueError):
    """A bad task (file): one line naming the field, the value and what is allowed."""


@dataclasses.dataclass(frozen=True)
class Grasp:
    """One grasp of a task. ``object`` carries the name, the shape and sizes (m), the grasp type
    and the stiffness set's prefix."""

    object: GraspObject
    force_target: float = F_TARGET  # N, F_C: |F| at which F_A is read
    force_min: float = F_MIN_CONTACT  # N, each constrained contact force at least this
    objectives: tuple[str, ...] = OBJECTIVE_KINDS

    @property
    def name(self) -> str:
        return self.object.name

    @property
    def type(self) -> str:
        """The grasp type's name (task files, records)."""
        return self.object.grasp

    @property
    def grasp_type(self) -> GraspType:
        """The grasp type, from the registry (what it constrains and what is asked of it)."""
        return grasp_type_of(self.object)

    @property
    def contact_keys(self) -> tuple[str, ...]:
        """The contact forces constrained to at least ``force_min``: phalanges 2 and 3, and the palm
        for an enveloping grasp (constraints (8), (9); the grasp type's)."""
        return self.grasp_type.contact_keys

    def size_mm(self) -> dict[str, float]:
        """The object's task-file size fields (mm)."""
        return shape_of(self.object).size_mm(self.object)

    def describe(self) -> str:
        return f"{self.name}: {shape_of(self.object).describe(self.object)}, {self.type}"


@dataclasses.dataclass(frozen=True)
class Task:
    """The grasps of a study (see the module's text for what is derived from them)."""

    name: str
    grasps: tuple[Grasp, ...]
    description: str = ""
    # The run's ask for buildable designs (fab/buildable.py's BuildRule, set from its [fabrication]
    # table; None: off): its ``constraint_names`` follow the task's; evaluate.py gives them from its
    # ``problems(design, task, grasps)``. Not part of the task file: config.toml records it.
    build: Any = None

    @property
    def names(self) -> tuple[str, ...]:
        """The grasp names, in task order."""
        return tuple(g.name for g in self.grasps)

    def grasp(self, name: str) -> Grasp:
        for g in self.grasps:
            if g.name == name:
                return g
        raise TaskError(f"grasp '{name}' is not in the task '{self.name}'; available: {', '.join(self.names)}")

    @property
    def objectives(self) -> tuple[tuple[str, str, str], ...]:
        """``(fK, grasp name, kind)`` per objective, kind in OBJECTIVE_KINDS."""
        out = [(g.name, kind) for kind in OBJECTIVE_KINDS for g in self.grasps if kind in g.objectives]
        return tuple((f"f{k + 1}", name, kind) for k, (name, kind) in enumerate(out))

    @property
    def objective_names(self) -> tuple[str, ...]:
        return tuple(f for f, _, _ in self.objectives)

    def objective_label(self, f: str) -> str:
        """``f1 = F_A(box)``, ``f3 = σ(F, box)``."""
        for name, grasp, kind in self.objectives:
            if name == f:
                return f"{f} = F_A({grasp})" if kind == "F_A" else f"{f} = σ(F, {grasp})"
        raise KeyError(f)

    def objectives_of(self, kind: str) -> tuple[str, ...]:
        """The objective names of one kind (``F_A`` or ``sigma``), in order."""
        return tuple(f for f, _, k in self.objectives if k == kind)

    @property
    def constraint_names(self) -> tuple[str, ...]:
        out = ["L_F"]  # (7)
        out += [f"{g.name}.{k}" for g in self.grasps for k in g.contact_keys]  # (8), (9)
        out += [f"{g.name}.norm" for g in self.grasps]  # (10)
        out.append("bounds")  # (11)
        return tuple(out) + (tuple(self.build.constraint_names) if self.build is not None else ())

    @property
    def by_type(self) -> tuple[Grasp, ...]:
        """The grasps by type in the registry's order (enveloping first, then pinch), each type's in
        task order."""
        return tuple(g for t in GRASP_TYPES.values() for g in self.grasps if g.grasp_type is t)

    @property
    def stiffness_sets(self) -> tuple[str, ...]:
        """Variable mode's stiffness sets in parameter order: by type (enveloping grasps first, then pinch)."""
        return tuple(g.object.stiffness for g in self.by_type)

    def without_build(self) -> "Task":
        """The task's grasps alone (its ``build`` rule is the run's ask, not a grasp)."""
        return self if self.build is None else dataclasses.replace(self, build=None)

    def with_objects(self, objects: Mapping[str, GraspObject]) -> "Task":
        """The task with some grasps' objects replaced (by grasp name; name, type and stiffness set kept)."""
        for n in objects:
            self.grasp(n)
        return dataclasses.replace(
            self,
            grasps=tuple(
                dataclasses.replace(
                    g,
                    object=dataclasses.replace(
                        objects[g.name], name=g.name, grasp=g.type, stiffness=g.object.stiffness
                    ),
                )
                if g.name in objects
                else g
                for g in self.grasps
            ),
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        out["grasp"] = [
            {
                "name": g.name,
                "object": g.object.shape,
                **g.size_mm(),
                "type": g.type,
                "target_force_n": g.force_target,
                "min_contact_force_n": g.force_min,
                "objectives": list(g.objectives),
                "stiffness": g.object.stiffness,
            }
            for g in self.grasps
        ]
        return out

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def summary(self) -> str:
        """One line: the task's name and grasps."""
        return f"{self.name}: " + "; ".join(g.describe() for g in self.grasps)


def paper_task() -> Task:
    """The paper's two grasps: the 30 x 50 mm box (pinch) and the 40 mm cylinder (enveloping),
    F_C = 2 N, contact forces >= 0.4 N, F_A and σ of both."""
    return Task(
        name="paper",
        grasps=(Grasp(box()), Grasp(cylinder())),
        description="the paper's grasps: a 30 x 50 mm box (pinch) and a 40 mm cylinder (enveloping)",
    )


def is_paper(task: Task | None) -> bool:
    return task is None or dataclasses.replace(task.without_build(), description="") == dataclasses.replace(
        paper_task(), description=""
    )


# --------------------------------------------------------------------------------------
# reading and checking
# --------------------------------------------------------------------------------------


def load_task(path: str | Path) -> Task:
    """Reads a task TOML file; raises :class:`TaskError` (one line)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise TaskError(f"task file '{path}' does not exist") from None
    except (OSError, UnicodeDecodeError) as e:
        raise TaskError(f"cannot read task file '{path}': {getattr(e, 'strerror', None) or e}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise TaskError(f"task file '{path}' is not valid TOML: {str(e).splitlines()[0]}") from None
    return task_from_dict(data, where=f"task file '{path}'", default_name=path.stem)


def task_from_dict(data: Mapping[str, Any], *, where: str = "task", default_name: str = "task") -> Task:
    """A checked :class:`Task` from its TOML form (see docs/tasks.md)."""
    if not isinstance(data, Mapping):
        raise TaskError(f"{where}: a task must be a table, got {type(data).__name__}")
    for k in data:
        if k not in _TOP_FIELDS:
            raise TaskError(f"{where}: field '{k}' is not known; allowed: {', '.join(_TOP_FIELDS)}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise TaskError(f"{where}: field 'name' = {name!r} is not allowed; it must be a non-empty text")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise TaskError(f"{where}: field 'description' = {description!r} is not allowed; it must be a text")
    raw = data.get("grasp")
    if raw is None:
        raise TaskError(f"{where}: field 'grasp' is missing; allowed: 1 to {MAX_GRASPS} [[grasp]] tables")
    if not isinstance(raw, list) or not all(isinstance(g, Mapping) for g in raw) or not 1 <= len(raw) <= MAX_GRASPS:
        n = len(raw) if isinstance(raw, list) else type(raw).__name__
        raise TaskError(f"{where}: field 'grasp' has {n} entries; allowed: 1 to {MAX_GRASPS} [[grasp]] tables")
    grasps = tuple(_grasp_from_dict(g, f"{where}: grasp {k + 1}") for k, g in enumerate(raw))
    return check_task(Task(name=name.strip(), grasps=grasps, description=description), where=where)


def _grasp_from_dict(d: Mapping[str, Any], where: str) -> Grasp:
    for k in d:
        if k not in _GRASP_FIELDS:
            raise TaskError(f"{where}: field '{k}' is not known; allowed: {', '.join(_GRASP_FIELDS)}")
    for k in _REQUIRED:
        if k not in d:
            raise TaskError(f"{where}: field '{k}' is missing; allowed: {_allowed(k)}")
    name = d["name"]
    if not isinstance(name, str) or not _NAME.match(name) or name == "all" or name.lower().startswith("g_"):
        raise TaskError(f"{where}: field 'name' = {name!r} is not allowed; {_allowed('name')}")
    where = f"{where} ('{name}')"
    if not isinstance(d["object"], str) or d["object"] not in SHAPES:
        raise TaskError(f"{where}: field 'object' = {d['object']!r} is not known; allowed: {', '.join(SHAPES)}")
    kind = shape(d["object"])
    sizes = {}
    for k in kind.fields:
        if k not in d:
            raise TaskError(f"{where}: field '{k}' is missing; allowed: {kind.allowed(k)}")
        sizes[k] = _number(d[k], k, where, *kind.size_range_mm, "mm", allowed=kind.allowed(k))
    wrong = [k for k in size_fields() if k in d and k not in kind.fields]
    if wrong:
        raise TaskError(
            f"{where}: field '{wrong[0]}' is not a size of a {kind.name}; allowed: {', '.join(kind.fields)}"
        )
    gtype = d["type"]
    if not isinstance(gtype, str) or gtype not in GRASP_TYPES:
        raise TaskError(f"{where}: field 'type' = {gtype!r} is not known; allowed: {', '.join(GRASP_TYPES)}")
    target = _number(d["target_force_n"], "target_force_n", where, 0.0, 100.0, "N", open_low=True)
    fmin = _number(d["min_contact_force_n"], "min_contact_force_n", where, 0.0, target, "N", open_low=True)
    objectives = d.get("objectives", list(OBJECTIVE_KINDS))
    if (
        not isinstance(objectives, list)
        or len(set(map(str, objectives))) != len(objectives)
        or any(o not in OBJECTIVE_KINDS for o in objectives)
    ):
        raise TaskError(f"{where}: field 'objectives' = {objectives!r} is not allowed; {_allowed('objectives')}")
    stiffness = d.get("stiffness", f"{name}_S")
    if (
        not isinstance(stiffness, str)
        or not _PREFIX.match(stiffness)
        or set(stiffness_names(stiffness)) & set(GEOMETRY_NAMES)
    ):
        raise TaskError(f"{where}: field 'stiffness' = {stiffness!r} is not allowed; {_allowed('stiffness')}")
    obj = GraspObject(name=name, shape=kind.name, **kind.sizes(sizes), grasp=gtype, stiffness=stiffness)
    return Grasp(object=obj, force_target=target, force_min=fmin, objectives=tuple(objectives))


def _allowed(field: str) -> str:
    return {
        "name": "a name of letters, digits and _ (starting with a letter, at most 32, not 'all', not starting "
        "with 'g_', the prefix of the record's constraint columns)",
        "object": ", ".join(SHAPES),
        "type": ", ".join(GRASP_TYPES),
        "target_force_n": "a force > 0 N (the total contact force F_C, the paper's 2 N)",
        "min_contact_force_n": "a force > 0 N and at most target_force_n (the paper's 0.4 N)",
        "objectives": f"a list of distinct entries of: {', '.join(OBJECTIVE_KINDS)}",
        "stiffness": "a prefix of letters, digits and _ (starting with a letter) whose names PREFIX1..PREFIX3 "
        "are not Table I's",
    }[field]


def _number(
    v: Any,
    field: str,
    where: str,
    lo: float,
    hi: float,
    unit: str,
    *,
    open_low: bool = False,
    allowed: str | None = None,
) -> float:
    ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
    if ok:
        v = float(v)
        ok = (v > lo if open_low else v >= lo) and v <= hi
    if not ok:
        raise TaskError(f"{where}: field '{field}' = {v!r} is not allowed; allowed: {allowed or _allowed(field)}")
    return v


def check_task(task: Task, *, where: str = "task") -> Task:
    """Checks what involves several grasps: unique names and stiffness sets, at least one objective."""
    seen: dict[str, int] = {}
    for k, g in enumerate(task.grasps):
        if g.name in seen:
            raise TaskError(
                f"{where}: grasp {k + 1}: field 'name' = '{g.name}' is used twice (grasps {seen[g.name] + 1} "
                f"and {k + 1}); allowed: a name not used by another grasp"
            )
        seen[g.name] = k
    prefixes: dict[str, str] = {}
    for g in task.grasps:
        p = g.object.stiffness
        if p in prefixes:
            raise TaskError(
                f"{where}: grasp '{g.name}': field 'stiffness' = '{p}' is used by grasp '{prefixes[p]}' too; "
                "allowed: a stiffness set of its own"
            )
        prefixes[p] = g.name
    names = [n for p in prefixes for n in stiffness_names(p)]
    if len(set(names)) != len(names):  # pragma: no cover - prefixes differ, names end in one digit
        raise TaskError(f"{where}: the stiffness sets' names collide: {', '.join(names)}")
    if not task.objectives:
        raise TaskError(
            f"{where}: no grasp contributes an objective; allowed: 'objectives' with at least one of "
            f"{', '.join(OBJECTIVE_KINDS)} in some grasp"
        )
    return task


def resolve_task(task: Task | str | Path | None) -> Task:
    """A Task from a Task, a TOML path, or None (the paper's)."""
    if task is None:
        return paper_task()
    if isinstance(task, Task):
        return task
    return load_task(task)


assert paper_task().stiffness_sets == PAPER_STIFFNESS_SETS  # the paper's order is SE, SP

__all__ = [
    "GRASP_TYPES",
    "OBJECTIVE_KINDS",
    "Grasp",
    "Task",
    "TaskError",
    "check_task",
    "is_paper",
    "load_task",
    "paper_task",
    "resolve_task",
    "task_from_dict",
]
