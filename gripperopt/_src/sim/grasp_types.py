"""The types a grasp of a task can have: one class per type, and the registry ``GRASP_TYPES``.

A grasp type owns everything that differs between grasps beyond their object and forces: which
contact forces are constrained to at least the minimum (an enveloping grasp's palm too), where
its stiffness set goes in variable mode's parameters (the registry's order), and the questions
the rest of the package asks of a grasp: whether its object may start between the pads, whether
the report argues a flat-sided object's σ floor for it, whether the report's population mean of
F_A is taken over it, and which grasp a command shows or poses by default. Nothing else in the
package compares a grasp type's name; it asks the registry (:func:`grasp_type_of`).

Adding a grasp type is one class here, registered in ``GRASP_TYPES``, answering each question.
"""

from __future__ import annotations

from typing import ClassVar

from ..errors import GripperoptError, registered


class GraspTypeError(GripperoptError, ValueError):
    """A grasp type that is not in the registry: one line listing the valid names."""


class GraspType:
    """The interface of a grasp type (class attributes: a type is data)."""

    name: ClassVar[str]
    description: ClassVar[str]  # what the hand does, for help texts
    # the contact forces constrained to at least the grasp's minimum: constraints (8), (9)
    contact_keys: ClassVar[tuple[str, ...]] = ("FL2", "FL3")
    # the object may start between the pads, clear of the palm (the physics option
    # object_start = "pinch", scenes.start_height), instead of as low as the open hand allows
    starts_between_pads: ClassVar[bool] = False
    # the report's σ floor argument holds for a flat-sided object of this grasp (summary.py's
    # rule_empty_reason: phalanx 1 free, the palm carrying what the fingertips press down)
    balance_floor: ClassVar[bool] = False
    # the report compares the mean of its F_A over the feasible members (the paper's f2), and
    # a command taking --object shows its first such grasp by default (the paper's cylinder)
    headline: ClassVar[bool] = False
    # fabricate poses the second assembly at the first grasp of this type (the paper's box)
    poses_assembly: ClassVar[bool] = False


class Enveloping(GraspType):
    """The fingers wrap the object against the palm (the paper's cylinder)."""

    name = "enveloping"
    description = "the fingers wrap the object against the palm"
    contact_keys = ("FL2", "FL3", "F0")  # the palm too
    headline = True


class Pinch(GraspType):
    """The fingertips hold the object between the pads (the paper's box)."""

    name = "pinch"
    description = "the fingertips hold the object between the pads"
    starts_between_pads = True
    balance_floor = True
    poses_assembly = True


ENVELOPING, PINCH = Enveloping(), Pinch()
# the registry, in variable mode's parameter order of the stiffness sets (the paper's SE before SP)
GRASP_TYPES: dict[str, GraspType] = {t.name: t for t in (ENVELOPING, PINCH)}


def grasp_type(name: str) -> GraspType:
    """The registered grasp type of this name; a :class:`GraspTypeError` listing the valid names otherwise."""
    return registered(GRASP_TYPES, name, "grasp type", GraspTypeError)


def grasp_type_of(obj) -> GraspType:
    """The grasp type of a :class:`~.scenes.GraspObject` (its ``grasp``)."""
    return grasp_type(obj.grasp)


__all__ = [
    "ENVELOPING",
    "GRASP_TYPES",
    "PINCH",
    "Enveloping",
    "GraspType",
    "GraspTypeError",
    "Pinch",
    "grasp_type",
    "grasp_type_of",
]
