"""CLI commands `report`, `render` and `draw` (registered by main.py)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import List, Optional

import typer

from .common import (
    Stopped,
    UserError,
    check_object,
    check_out_file,
    design_argument,
    design_name_option,
    no_render_option,
    object_option,
    old_preset_option,
    resolve_design,
    resolve_run,
    run_option,
    task_option,
    write_out,
    writable_dir,
)


def register(app: typer.Typer) -> None:
    app.command(short_help="Write the report (HTML and Markdown) of stored runs.")(report)
    app.command("render", short_help="Render the settled grasp of a design to a PNG.")(render_cmd)
    app.command(short_help="Draw a to-scale schematic of a design (paper Fig. 1) to a PNG.")(draw)


def report(
    run_dirs: List[Path] = typer.Argument(
        ..., metavar="RUN_DIR", help="one or more run folders (e.g. a fixed and a variable run)"
    ),
    out: Path = typer.Option(
        ...,
        "--out",
        metavar="DIR",
        help="folder to write report.html, report.md, figures/, tables/ (created if needed)",
    ),
    no_render: bool = no_render_option("the MuJoCo renderings of the best designs"),
    robustness_samples: int = typer.Option(
        20, "--robustness-samples", metavar="N", help="perturbed samples per best design for its robustness (0: skip)"
    ),
) -> None:
    """Figures, tables and renderings of stored runs as report.html (self-contained) and report.md.
    The grasps are those of the runs' task (their task.toml; none: the paper's)."""
    from ..report.document import build_report

    if robustness_samples < 0:
        raise UserError(f"--robustness-samples = {robustness_samples} is not allowed; it must be >= 0")
    t0 = time.perf_counter()
    writable_dir(out)
    res = build_report(run_dirs, out, render=not no_render, robustness_samples=robustness_samples)
    typer.echo(
        f"wrote {res.html_path} and {res.md_path} ({len(res.figures)} figures, {time.perf_counter() - t0:.1f} s)"
    )
    for w in res.warnings:  # a run made under other versions or on another machine
        typer.echo(f"warning: {w}", err=True)
    for n in res.notes:
        typer.echo(f"note: {n}")


def render_cmd(
    design: Optional[Path] = design_argument(),
    design_name: Optional[str] = design_name_option(),
    old_preset: Optional[str] = old_preset_option(),
    obj: Optional[str] = object_option(),
    task_file: Optional[Path] = task_option(),
    run_dir: Optional[Path] = run_option(),
    out: Path = typer.Option(..., "-o", "--out", metavar="FILE.png", help="PNG file to write (its folder must exist)"),
    width: int = typer.Option(640, "--width", metavar="PIXELS", help="image width, 16 to 4096"),
    height: int = typer.Option(480, "--height", metavar="PIXELS", help="image height, 16 to 4096"),
) -> None:
    """Render the settled grasp of a design offscreen (MuJoCo, EGL or OSMesa) to a PNG.

    The image is annotated with the design, the object, F_A, the forces F0, FL1, FL2, FL3 and
    a 10 mm scale bar. When the grasp fails (e.g. the object is ejected) the image is still
    written, marked as failed with the reason, the reason goes to stderr, and the exit code
    is 1."""
    from ..report.render import render_grasp_annotated

    task, physics = resolve_run(run_dir, task_file)
    d = resolve_design(design, design_name, task, old_name=old_preset)
    (obj,) = check_object(obj, task)
    for name, v in (("--width", width), ("--height", height)):
        if not 16 <= v <= 4096:
            raise UserError(f"{name} = {v} is not allowed; it must be in [16, 4096] pixels")
    check_out_file(out)
    title = design_name or old_preset or (design.stem if design is not None else d.mode)
    r = render_grasp_annotated(d, obj, title=title, height=height, width=width, task=task, physics=physics)
    write_out(out, lambda path: path.write_bytes(r.png))
    typer.echo(f"wrote {out}")
    if not r.feasible:
        raise Stopped(f"{title}, {obj}: {r.failure_line()} (the image shows the last settled state)", 1)


def draw(
    design: Optional[Path] = design_argument(),
    design_name: Optional[str] = design_name_option(),
    old_preset: Optional[str] = old_preset_option(),
    out: Path = typer.Option(..., "-o", "--out", metavar="FILE.png", help="PNG file to write (its folder must exist)"),
) -> None:
    """Draw a to-scale 2-D schematic of a design (paper Fig. 1) to a PNG."""
    from ..report.draw import design_png

    d = resolve_design(design, design_name, old_name=old_preset)
    check_out_file(out)
    write_out(out, lambda path: design_png(d, path))
    typer.echo(f"wrote {out}")
