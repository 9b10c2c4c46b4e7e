"""The versions of the packages whose releases can move a run's numbers, as a run records them
(config.toml's ``[versions]``), and the one line that says they changed."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Mapping

# mujoco: the physics; pymoo: the search; numpy: its random numbers and linear algebra
WATCHED = ("mujoco", "pymoo", "numpy")


def package_versions() -> dict[str, str]:
    """{"gripperopt": ..., "mujoco": ..., "pymoo": ..., "numpy": ...} of this environment."""
    out = {}
    for name in ("gripperopt", *WATCHED):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "unknown"
    return out


def version_drift(recorded: Mapping[str, str] | None, *, what: str = "this run") -> str:
    """One line naming every watched package whose version differs from the one ``recorded``
    (a run's ``versions`` table), e.g. "this run was made with mujoco 4.0.1 and runs now with
    mujoco 4.1.0; its numbers may differ in the last digits"; '' when none differs or nothing
    was recorded."""
    if not isinstance(recorded, Mapping):
        return ""
    now = package_versions()
    changed = [k for k in WATCHED if k in recorded and str(recorded[k]) != now[k]]
    if not changed:
        return ""
    then = ", ".join(f"{k} {recorded[k]}" for k in changed)
    here = ", ".join(f"{k} {now[k]}" for k in changed)
    return (f"{what} was made with {then} and is read now with {here}; a resumed or re-simulated run "
            "need not reproduce its numbers bit for bit")
