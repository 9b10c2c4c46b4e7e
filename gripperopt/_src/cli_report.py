"""CLI commands `report`, `render` and `draw` (registered by gripperopt._src.cli)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import List, Optional

import typer


def register(app: typer.Typer) -> None:
    from .cli import UserError, resolve_design
    from .presets import preset_names

    @app.command()
    def report(
        run_dirs: List[Path] = typer.Argument(..., help="one or more run folders (e.g. a fixed and a variable run)"),
        out: Path = typer.Option(..., "--out", help="folder to write report.html, report.md, figures/, tables/"),
        no_render: bool = typer.Option(False, "--no-render", help="skip the MuJoCo renderings of the best designs"),
    ) -> None:
        """Figures, tables and renderings of stored runs as report.html (self-contained) and report.md."""
        if not no_render:
            from . import render as _render  # noqa: F401  (selects the headless GL backend before mujoco loads)
        from .report import build_report
        from .summary import RunError

        t0 = time.perf_counter()
        try:
            res = build_report(run_dirs, out, render=not no_render)
        except RunError as e:
            raise UserError(str(e)) from None
        typer.echo(f"wrote {res.html_path} and {res.md_path} ({len(res.figures)} figures, "
                   f"{time.perf_counter() - t0:.1f} s)")
        for n in res.notes:
            typer.echo(f"note: {n}")

    @app.command("render")
    def render_cmd(
        design: Optional[Path] = typer.Argument(None, help="design JSON file (paper units)"),
        preset_name: Optional[str] = typer.Option(None, "--preset", help=f"named design: {', '.join(preset_names())}"),
        obj: str = typer.Option("cylinder", "--object", help="box or cylinder"),
        out: Path = typer.Option(..., "-o", "--out", help="PNG file to write"),
        width: int = typer.Option(640, "--width"),
        height: int = typer.Option(480, "--height"),
    ) -> None:
        """Render the settled grasp of a design offscreen (MuJoCo, EGL or OSMesa) to a PNG."""
        from .render import RenderError, render_grasp_png

        d = resolve_design(design, preset_name)
        if obj not in ("box", "cylinder"):
            raise UserError(f"--object '{obj}' is not known; available: box, cylinder")
        for name, v in (("--width", width), ("--height", height)):
            if not 16 <= v <= 4096:
                raise UserError(f"{name} = {v} is not allowed; it must be in [16, 4096] pixels")
        try:
            render_grasp_png(d, obj, out, height=height, width=width)
        except RenderError as e:
            raise UserError(str(e)) from None
        typer.echo(f"wrote {out}")

    @app.command()
    def draw(
        design: Optional[Path] = typer.Argument(None, help="design JSON file (paper units)"),
        preset_name: Optional[str] = typer.Option(None, "--preset", help=f"named design: {', '.join(preset_names())}"),
        out: Path = typer.Option(..., "-o", "--out", help="PNG file to write"),
    ) -> None:
        """Draw a to-scale 2-D schematic of a design (paper Fig. 1) to a PNG."""
        from .draw import design_png

        d = resolve_design(design, preset_name)
        design_png(d, out)
        typer.echo(f"wrote {out}")
