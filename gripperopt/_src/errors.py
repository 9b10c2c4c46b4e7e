"""The one error tree: every mistake a user can make (a bad design, run setting, run folder,
file or flag) raises a :class:`GripperoptError`, whose message is one line. The command line
catches it once, prints ``error: <message>`` and exits 2."""

from __future__ import annotations

from typing import Mapping, TypeVar

T = TypeVar("T")


class GripperoptError(Exception):
    """A user's mistake, as one line.

    ``setting`` names the setting the message is about when the message starts with it
    (``"pop_size = 3 is not allowed; ..."``); ``flag`` is the command-line flag that the bad
    value came from, when known (the CLI fills it in). With both, the message names the flag:
    ``"--pop (pop_size) = 3 is not allowed; ..."``; with a flag alone it is put in front.
    """

    def __init__(self, message: str, *, setting: str | None = None, flag: str | None = None):
        super().__init__(message)
        self.message, self.setting, self.flag = message, setting, flag

    def __str__(self) -> str:
        m, flag, setting = self.message, self.flag, self.setting
        if not flag:
            return m
        if setting and m.startswith(f"{setting} "):
            label = flag if flag.lstrip("-") == setting else f"{flag} ({setting})"
            return label + m[len(setting) :]
        return f"{flag}: {m}"


def registered(registry: Mapping[str, T], name: str, what: str, error: type[GripperoptError]) -> T:
    """The entry ``name`` of a registry (shapes.SHAPES, grasp_types.GRASP_TYPES); otherwise
    ``error``, one line listing the valid names: "<what> 'cone' is not known; allowed: ..."."""
    try:
        return registry[name]
    except (KeyError, TypeError):
        raise error(f"{what} {name!r} is not known; allowed: {', '.join(registry)}") from None


__all__ = ["GripperoptError", "registered"]
