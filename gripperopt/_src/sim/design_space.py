"""The design space: named parameters with units and bounds, and design <-> vector.

A design is kept in the paper's units (mm, N·m/rad, degrees). Conversion to SI
happens in exactly one place, :func:`to_si`, which the model builder calls.

Two modes exist (paper Section II-A):

* ``fixed``: one stiffness per joint, ``S1..S3``, used for both grasps
  (21 parameters with ``W``).
* ``variable``: ``SE1..SE3`` for the enveloping (cylinder) grasp and
  ``SP1..SP3`` for the pinch (box) grasp (24 parameters with ``W``).

A task with other grasps (``task.py``) has one stiffness set per grasp in variable mode,
each named by its prefix (``SE`` -> ``SE1..SE3``): the design space is the mode and those
prefixes (``stiffness_sets``, in parameter order), which a :class:`Design` carries. Every
function here takes ``task=`` (anything with ``stiffness_sets``); none means the paper's.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import GripperoptError

MODES = ("fixed", "variable")
MM = 1e-3  # m per mm: the paper's lengths -> SI (used by to_si and for the task's object sizes)
L_FINGER_MAX_MM = 120.0  # paper eq. (7)


class DesignError(GripperoptError, ValueError):
    """A design that is not in the design space. The message is one line."""


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One design parameter: its name, unit, Table I bounds and meaning."""

    name: str
    unit: str
    lower: float
    upper: float
    doc: str

    def check(self, value: Any) -> float:
        """Returns ``value`` as float, or raises :class:`DesignError`."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DesignError(f"design field '{self.name}' = {value!r} is not a number; allowed: {_fmt_range(self)}")
        v = float(value)
        if not math.isfinite(v):
            raise DesignError(f"design field '{self.name}' = {v} is not finite; allowed: {_fmt_range(self)}")
        if v < self.lower or v > self.upper:
            raise DesignError(
                f"design field '{self.name}' = {v:g} {self.unit} is outside the bounds; allowed: {_fmt_range(self)}"
            )
        return v


def _fmt_range(p: Parameter) -> str:
    return f"[{p.lower:g}, {p.upper:g}] {p.unit}"


def _p(name, unit, lo, hi, doc) -> Parameter:
    return Parameter(name, unit, float(lo), float(hi), doc)


# Table I of the paper. Order follows the paper's vector x, with W last.
_GEOMETRY_HEAD = (
    _p("L0", "mm", 10, 40, "half-length of the palm"),
    _p("L1", "mm", 5, 10, "joint 1 rotation point to phalanx 1"),
    _p("L2", "mm", 5, 20, "half-length of phalanx 1"),
    _p("L3", "mm", 5, 10, "phalanx 1 to joint 2 (and joint 2 to phalanx 2)"),
    _p("L4", "mm", 5, 20, "half-length of phalanx 2"),
    _p("L5", "mm", 5, 10, "phalanx 2 to joint 3 (and joint 3 to phalanx 3)"),
    _p("L6", "mm", 5, 20, "half-length of phalanx 3"),
    _p("R1", "mm", 3, 5, "radius of joint 1's circle"),
    _p("R2", "mm", 3, 5, "radius of joint 2's circle"),
    _p("R3", "mm", 3, 5, "radius of joint 3's circle"),
    _p("H1", "mm", -4.5, 4.5, "joint 1 offset from the centre line, + toward the inner side"),
    _p("H2", "mm", -4.5, 4.5, "joint 2 offset from the centre line, + toward the inner side"),
    _p("H3", "mm", -4.5, 4.5, "joint 3 offset from the centre line, + toward the inner side"),
)
_GEOMETRY_TAIL = (
    _p("K1", "mm", -5.5, 5.5, "tendon pulley offset on phalanx 1, + toward the inner side"),
    _p("K2", "mm", -5.5, 5.5, "tendon pulley offset on phalanx 2, + toward the inner side"),
    _p("K3", "mm", -5.5, 5.5, "tendon pulley offset on phalanx 3, + toward the inner side"),
    _p("theta", "deg", 0, 45, "rest angle of joint 1, finger tilted outward from the palm normal"),
    _p("W", "mm", 15, 15, "phalanx width (fixed by Table I)"),
)
S_BOUNDS = (0.0, 2.0)  # N·m/rad, every joint stiffness (Table I)
_S_FIXED = tuple(_p(f"S{i}", "N·m/rad", *S_BOUNDS, f"stiffness of joint {i}, both grasps") for i in (1, 2, 3))
# The paper's variable-mode stiffness sets, in parameter order: the enveloping (cylinder) grasp's
# and the pinch (box) grasp's (scenes.cylinder() and scenes.box() carry them).
PAPER_STIFFNESS_SETS = ("SE", "SP")
_SET_DOC = {"SE": "enveloping grasp", "SP": "pinch grasp"}
PAPER_OBJECT_SETS = {
    "cylinder": "SE",
    "box": "SP",
}  # the paper's objects' sets (scenes.cylinder, scenes.box carry them)
GEOMETRY_NAMES = tuple(p.name for p in _GEOMETRY_HEAD + _S_FIXED + _GEOMETRY_TAIL)  # names no set may take


def stiffness_names(prefix: str) -> tuple[str, ...]:
    """The parameter names of a variable-mode stiffness set: ``SE`` -> ``SE1, SE2, SE3``."""
    return tuple(f"{prefix}{i}" for i in (1, 2, 3))


@functools.lru_cache(maxsize=64)
def _space(mode: str, sets: tuple[str, ...]) -> tuple[Parameter, ...]:
    if mode == "fixed":
        return _GEOMETRY_HEAD + _S_FIXED + _GEOMETRY_TAIL
    stiff = tuple(
        _p(name, "N·m/rad", *S_BOUNDS, f"stiffness of joint {i}, {_SET_DOC.get(prefix, f'grasp set {prefix}')}")
        for prefix in sets
        for i, name in zip((1, 2, 3), stiffness_names(prefix))
    )
    return _GEOMETRY_HEAD + stiff + _GEOMETRY_TAIL


def _sets(task) -> tuple[str, ...]:
    return PAPER_STIFFNESS_SETS if task is None else tuple(task.stiffness_sets)


def parameters(mode: str, task=None) -> tuple[Parameter, ...]:
    """The parameters of ``mode`` in vector order (21 for fixed; for variable 18 + 3 per grasp
    of ``task``, 24 for the paper's)."""
    return _space(check_mode(mode), _sets(task))


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise DesignError(f"mode '{mode}' is not known; available: {', '.join(MODES)}")
    return mode


def bounds(mode: str, task=None) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds, each of shape (n,), in the paper's units."""
    ps = parameters(mode, task)
    return (np.array([p.lower for p in ps]), np.array([p.upper for p in ps]))


@dataclasses.dataclass(frozen=True)
class Design:
    """A gripper design in the paper's units.

    ``values`` maps every parameter name of ``mode`` to its value. Use
    :func:`design_from_dict` or :func:`design_from_vector` to make one: they
    check the bounds.
    """

    mode: str
    values: Mapping[str, float]
    # variable mode: the prefixes of the grasps' stiffness sets, in parameter order (a task's;
    # the paper's SE, SP by default); () in fixed mode
    stiffness_sets: tuple[str, ...] = PAPER_STIFFNESS_SETS

    def __post_init__(self):
        if self.mode == "fixed" and self.stiffness_sets:
            object.__setattr__(self, "stiffness_sets", ())

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def stiffness(self, obj=None) -> tuple[float, ...]:
        """Joint stiffnesses (N·m/rad) used when grasping ``obj``: a GraspObject (its stiffness set),
        a stiffness set's prefix, the name of one of the paper's objects ('box' or 'cylinder'), or
        None (the first set: the paper's cylinder's)."""
        if self.mode == "fixed":
            return tuple(self.values[f"S{i}"] for i in (1, 2, 3))
        if obj is None:
            prefix = self.stiffness_sets[0]
        elif isinstance(obj, str):
            prefix = obj if obj in self.stiffness_sets else PAPER_OBJECT_SETS.get(obj, obj)
        else:
            prefix = obj.stiffness
        if prefix not in self.stiffness_sets:
            raise DesignError(f"the design has no stiffness set '{prefix}'; it has: {', '.join(self.stiffness_sets)}")
        return tuple(self.values[n] for n in stiffness_names(prefix))

    @property
    def space(self) -> tuple[Parameter, ...]:
        """The design's parameters in vector order."""
        return _space(self.mode, self.stiffness_sets)

    def with_values(self, **changes: float) -> "Design":
        """A copy with some values changed, checked against the bounds."""
        return design_from_dict({"mode": self.mode, **self.values, **changes}, stiffness_sets=self.stiffness_sets)

    def to_dict(self) -> dict[str, Any]:
        return {"mode": self.mode, **{p.name: self.values[p.name] for p in self.space}}


def finger_length_mm(design: Design) -> float:
    """L_F = L1 + 2 L2 + 2 L3 + 2 L4 + 2 L5 + 2 L6 in mm (paper eq. 2)."""
    v = design.values
    return v["L1"] + 2 * (v["L2"] + v["L3"] + v["L4"] + v["L5"] + v["L6"])


def design_from_dict(
    data: Mapping[str, Any], *, task=None, check_bounds: bool = True, stiffness_sets: Sequence[str] | None = None
) -> Design:
    """A design from a mapping of names to values in the paper's units.

    ``mode`` may be given; otherwise it is ``fixed`` when ``S1..S3`` are
    present and ``variable`` when ``SE1..SE3``/``SP1..SP3`` (or the stiffness sets of
    ``task``) are. Unknown or missing fields, non-numbers, NaN and out-of-bound values raise
    :class:`DesignError`. ``check_bounds=False`` is for tests that need
    designs outside Table I (for example a nearly rigid joint).
    """
    if not isinstance(data, Mapping):
        raise DesignError(f"a design must be a JSON object of parameters, got {type(data).__name__}")
    data = dict(data)
    mode = data.pop("mode", None)
    if mode is None:
        mode = "fixed" if "S1" in data else "variable"
    if not isinstance(mode, str):
        raise DesignError(f"design field 'mode' = {mode!r} is not known; available: {', '.join(MODES)}")
    sets = tuple(stiffness_sets) if stiffness_sets is not None else _sets(task)
    ps = _space(check_mode(mode), sets)
    names = {p.name for p in ps}
    unknown = sorted(set(data) - names)
    if unknown:
        where = f" with the task '{task.name}'" if task is not None and mode == "variable" else ""
        k = unknown[0]
        shown = f"'{k}'" if k.isprintable() else repr(k)  # a name with a newline stays on the line
        raise DesignError(
            f"design field {shown} is not a parameter of mode '{mode}'{where}; allowed: {', '.join(p.name for p in ps)}"
        )
    values = {}
    for p in ps:
        if p.name not in data:
            raise DesignError(f"design field '{p.name}' is missing; allowed: {_fmt_range(p)}")
        if check_bounds:
            values[p.name] = p.check(data[p.name])
        else:
            values[p.name] = float(data[p.name])
    return Design(mode=mode, values=_FrozenValues(values), stiffness_sets=sets if mode == "variable" else ())


class _FrozenValues(dict):
    """A read-only dict, so that a frozen Design cannot be changed in place."""

    def _ro(self, *a, **k):
        raise TypeError("design values are read-only; use Design.with_values")

    __setitem__ = __delitem__ = update = pop = popitem = clear = setdefault = _ro

    def __hash__(self):
        return hash(tuple(sorted(self.items())))


def design_from_vector(x: Sequence[float], mode: str, *, task=None, check_bounds: bool = True) -> Design:
    """A design from a vector of shape (n,) in the order of :func:`parameters`."""
    ps = parameters(mode, task)
    v = np.asarray(x, dtype=float)
    if v.shape != (len(ps),):
        raise DesignError(f"a {mode} design vector has shape ({len(ps)},), got {v.shape}")
    return design_from_dict(
        {"mode": mode, **{p.name: float(e) for p, e in zip(ps, v)}}, task=task, check_bounds=check_bounds
    )


def design_to_vector(design: Design) -> np.ndarray:
    """The design as a vector of shape (n,) in the order of :func:`parameters`."""
    return np.array([design.values[p.name] for p in design.space], dtype=float)


def load_design(path: str | Path, *, task=None) -> Design:
    """Reads a design from a JSON file (paper units). Raises DesignError on bad input."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise DesignError(f"cannot read design file '{path}': {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise DesignError(
            f"design file '{path}' is not text (UTF-8): byte {e.start} is {e.object[e.start : e.start + 1]!r}; "
            "allowed: a JSON file"
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise DesignError(
            f"design file '{path}' is not valid JSON: {e.msg} at line {e.lineno} column {e.colno}"
        ) from None
    if isinstance(data, dict) and "design" in data and isinstance(data["design"], dict):
        data = data["design"]  # accept the output of `gripperopt evaluate --json`
    return design_from_dict(data, task=task)


def save_design(design: Design, path: str | Path) -> None:
    """Writes a design as JSON in the paper's units."""
    Path(path).write_text(json.dumps(design.to_dict(), indent=2) + "\n")


@dataclasses.dataclass(frozen=True)
class DesignSI:
    """The geometry and stiffness of one grasp, in SI units (m, rad, N·m/rad)."""

    L: tuple[float, ...]  # L0..L6
    R: tuple[float, ...]
    H: tuple[float, ...]
    K: tuple[float, ...]
    S: tuple[float, ...]
    theta: float
    W: float


def to_si(design: Design, obj) -> DesignSI:
    """The one place where paper units become SI: mm -> m, deg -> rad. ``obj`` picks the
    stiffness set (see :meth:`Design.stiffness`)."""
    v = design.values
    mm = MM
    return DesignSI(
        L=tuple(v[f"L{i}"] * mm for i in range(7)),
        R=tuple(v[f"R{i}"] * mm for i in (1, 2, 3)),
        H=tuple(v[f"H{i}"] * mm for i in (1, 2, 3)),
        K=tuple(v[f"K{i}"] * mm for i in (1, 2, 3)),
        S=tuple(float(s) for s in design.stiffness(obj)),
        theta=math.radians(v["theta"]),
        W=v["W"] * mm,
    )


def random_designs(n: int, mode: str, *, seed: int, task=None) -> list[Design]:
    """``n`` designs drawn uniformly within the bounds with a seeded generator."""
    lo, hi = bounds(mode, task)
    rng = np.random.default_rng(seed)
    return [design_from_vector(lo + rng.random(lo.shape) * (hi - lo), mode, task=task) for _ in range(n)]
