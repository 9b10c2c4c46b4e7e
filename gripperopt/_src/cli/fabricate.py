"""CLI command `fabricate` (registered by main.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import (
    UserError,
    design_argument,
    design_name_option,
    old_preset_option,
    resolve_design,
    resolve_task,
    task_option,
)

EXTRA_HINT = "fabricate needs the CAD extra: pip install 'gripperopt[fab]' (build123d, trimesh, manifold3d)"


def _check_extra() -> None:
    import importlib.util

    def absent(name: str) -> bool:
        try:
            return importlib.util.find_spec(name) is None
        except (ImportError, ValueError):  # a module blocked or half-installed
            return True

    missing = [m for m in ("build123d", "trimesh", "manifold3d") if absent(m)]
    if missing:
        raise UserError(f"{EXTRA_HINT}; missing: {', '.join(missing)}")


def register(app: typer.Typer) -> None:
    app.command(short_help="Make a design into printable parts: STEP/STL, assembly, spring sheet, drawings, BOM.")(
        fabricate
    )


def _setting(flag: str, help_text: str):
    return typer.Option(None, flag, metavar="MM", help=help_text)


def fabricate(
    design: Optional[Path] = design_argument(),
    design_name: Optional[str] = design_name_option(),
    old_preset: Optional[str] = old_preset_option(),
    task_file: Optional[Path] = task_option(),
    out: Optional[Path] = typer.Option(
        None,
        "-o",
        "--out",
        metavar="DIR",
        help="folder to write (created; files in it replaced); required unless --check",
    ),
    check: bool = typer.Option(
        False,
        "--check",
        help="write nothing: one line per reason the design cannot be built as simulated "
        "(a part in an object at a settled grasp, a wall, a spring), exit 0 when it can "
        "and 1 when it cannot",
    ),
    config: Optional[Path] = typer.Option(
        None,
        "--config",
        metavar="FILE.toml",
        help="manufacturing settings from the file's [fabrication] table (flags win over it)",
    ),
    pin_diameter: Optional[float] = _setting("--pin-diameter", "pin diameter (default 2.0)"),
    pin_clearance: Optional[float] = _setting(
        "--pin-clearance", "bore minus pin diameter; the gap between moving parts (default 0.3)"
    ),
    min_wall: Optional[float] = _setting("--min-wall", "thinnest wall allowed (default 1.2)"),
    tendon_diameter: Optional[float] = _setting("--tendon-diameter", "tendon diameter (default 0.8)"),
    tendon_clearance: Optional[float] = _setting("--tendon-clearance", "channel width minus tendon (default 0.4)"),
) -> None:
    """Write the palm and the phalanges of one finger (the other is its mirror image) as STEP and
    STL, an assembly at rest and at the pinch grasp's settled angles, the spring sheet (CSV and
    Markdown), a dimensioned SVG drawing of each part and a BOM (docs/fabrication.md)."""
    from ..errors import GripperoptError

    if out is None and not check:
        raise UserError("-o/--out DIR is missing (the folder to write); or --check to write nothing")
    if out is not None and check:
        raise UserError("-o/--out cannot be combined with --check (it writes nothing)")
    task = resolve_task(task_file)
    d = resolve_design(design, design_name, task, old_name=old_preset)
    _check_extra()
    from ..fab.settings import FabSettings, load_settings, merge

    flag_of = {
        "pin_diameter_mm": "--pin-diameter",
        "pin_clearance_mm": "--pin-clearance",
        "min_wall_mm": "--min-wall",
        "tendon_diameter_mm": "--tendon-diameter",
        "tendon_clearance_mm": "--tendon-clearance",
    }
    base = load_settings(config) if config is not None else FabSettings()
    try:
        st = merge(
            base,
            pin_diameter_mm=pin_diameter,
            pin_clearance_mm=pin_clearance,
            min_wall_mm=min_wall,
            tendon_diameter_mm=tendon_diameter,
            tendon_clearance_mm=tendon_clearance,
        )
    except GripperoptError as e:
        e.flag = flag_of.get(e.setting) if e.setting is not None else None
        raise
    if check:
        from ..fab.fabricate import check as check_design

        found = check_design(d, settings=st, task=task)
        for p in found:
            typer.echo(p.text)
        if found:
            raise typer.Exit(1)
        typer.echo("buildable: every part clear of the objects at the settled grasps, every spring in the catalogue")
        return
    from ..fab.fabricate import fabricate as run

    assert out is not None  # -o/--out is required unless --check, checked above
    try:
        res = run(d, out, settings=st, task=task)
    except OSError as e:
        raise UserError(f"-o/--out '{out}' cannot be written: {e.strerror or e}") from None
    typer.echo(f"wrote {len(res.files)} files to {out} in {res.seconds:.1f} s (see {out}/README.md)")
    for w in res.warnings():  # why the printed hand would not grasp as simulated (fabricate --check's lines)
        typer.echo(f"warning: {w}")
