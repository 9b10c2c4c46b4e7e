"""Manufacturing settings of `gripperopt fabricate` (the ``[fabrication]`` table or flags).

Defaults a hobby FDM printer (0.4 mm nozzle) can make: a 2 mm steel dowel pin in a bore 0.3 mm
larger, walls of at least three 0.4 mm perimeters, a 0.8 mm braided line in a 1.2 mm channel.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any, Mapping

from ..errors import GripperoptError


class FabricationError(GripperoptError):
    """A design or setting that cannot be made into parts (one line; the CLI exits 2)."""


@dataclasses.dataclass(frozen=True)
class FabSettings:
    """Manufacturing settings, mm."""

    pin_diameter_mm: float = 2.0  # steel dowel pin of every joint
    pin_clearance_mm: float = 0.3  # bore diameter = pin + this; also the gap between moving parts
    min_wall_mm: float = 1.2  # thinnest wall a part may have (3 perimeters of a 0.4 mm nozzle)
    tendon_diameter_mm: float = 0.8  # the tendon (braided line); its centre line is the model's tendon
    tendon_clearance_mm: float = 0.4  # channel width = tendon + this

    @property
    def bore_radius(self) -> float:
        return (self.pin_diameter_mm + self.pin_clearance_mm) / 2

    @property
    def channel_half(self) -> float:
        return (self.tendon_diameter_mm + self.tendon_clearance_mm) / 2


# setting -> (lowest, highest, what it is)
LIMITS: dict[str, tuple[float, float, str]] = {
    "pin_diameter_mm": (0.5, 6.0, "pin diameter"),
    "pin_clearance_mm": (0.0, 1.0, "diametral clearance of a pin in its bore, and the gap between moving parts"),
    "min_wall_mm": (0.4, 4.0, "minimum wall"),
    "tendon_diameter_mm": (0.1, 2.0, "tendon diameter"),
    "tendon_clearance_mm": (0.0, 1.0, "channel width minus tendon diameter"),
}


def settings_from_dict(
    data: Mapping[str, Any], *, where: str = "[fabrication]", also: tuple[str, ...] = ()
) -> FabSettings:
    """Settings from a mapping (a TOML table); unknown keys, non-numbers and values outside
    :data:`LIMITS` raise :class:`FabricationError` naming the field, the value and what is allowed."""
    if not isinstance(data, Mapping):
        raise FabricationError(f"{where} must be a table of settings; allowed keys: {', '.join(LIMITS)}")
    values = {}
    for key, value in data.items():
        if key not in LIMITS:
            raise FabricationError(
                f"{where} {key} is not a setting; allowed: {', '.join(also + tuple(LIMITS))}", setting=key
            )
        lo, hi, _ = LIMITS[key]
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or not lo <= value <= hi
        ):
            raise FabricationError(
                f"{key} = {value!r} is not allowed; it must be a number in [{lo:g}, {hi:g}] mm", setting=key
            )
        values[key] = float(value)
    return FabSettings(**values)


def load_settings(path: str | Path) -> FabSettings:
    """The ``[fabrication]`` table of a TOML file (a run file may hold other tables too)."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise FabricationError(f"--config '{path}' cannot be read: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise FabricationError(f"--config '{path}' is not valid TOML: {e}") from None
    table = doc.get("fabrication")
    if table is None:
        raise FabricationError(f"--config '{path}' has no [fabrication] table; allowed keys in it: {', '.join(LIMITS)}")
    try:  # a run file's switch for the optimiser (buildable.py) is no manufacturing setting
        return settings_from_dict(
            {k: v for k, v in table.items() if k != "buildable"} if isinstance(table, Mapping) else table,
            also=("buildable",),
        )
    except FabricationError as e:
        e.flag = f"--config {path} [fabrication]"
        raise


def merge(base: FabSettings, **flags: float | None) -> FabSettings:
    """``base`` with the flags that were given (None: not given), each checked."""
    given = {k: v for k, v in flags.items() if v is not None}
    if not given:
        return base
    checked = settings_from_dict(given, where="flag")
    return dataclasses.replace(base, **{k: getattr(checked, k) for k in given})
