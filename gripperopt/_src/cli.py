"""The command line: a thin layer over the library. User errors exit 2 with one line."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

from .design_space import Design, DesignError, load_design
from .presets import preset, preset_names

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Design underactuated tendon-driven grippers by simulation.")


class UserError(Exception):
    """A user's mistake: printed as one line, exit code 2."""


def resolve_design(design: Optional[Path], preset_name: Optional[str]) -> Design:
    """The design named on the command line: a JSON file or a preset, not both."""
    if (design is None) == (preset_name is None):
        raise UserError(f"give a DESIGN.json or --preset NAME (one of: {', '.join(preset_names())})")
    if preset_name is not None:
        return preset(preset_name)
    return load_design(design)


def _objects(obj: str) -> tuple[str, ...]:
    allowed = ("box", "cylinder", "all")
    if obj not in allowed:
        raise UserError(f"--object '{obj}' is not known; available: {', '.join(allowed)}")
    return ("box", "cylinder") if obj == "all" else (obj,)


@app.command()
def evaluate(
    design: Optional[Path] = typer.Argument(None, help="design JSON file (paper units)"),
    preset_name: Optional[str] = typer.Option(None, "--preset", help=f"named design: {', '.join(preset_names())}"),
    obj: str = typer.Option("all", "--object", help="box, cylinder or all"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Simulate the grasps of a design and print forces, objectives and constraints."""
    from .evaluate import evaluate as run_eval, grasp, grasp_to_dict

    d = resolve_design(design, preset_name)
    objects = _objects(obj)
    if objects == ("box", "cylinder"):
        ev = run_eval(d)
        out = ev.to_dict()
    else:
        g = grasp(d, objects[0])
        out = {"design": d.to_dict(), "grasps": {objects[0]: grasp_to_dict(g)}}
    if as_json:
        typer.echo(json.dumps(out, indent=2, allow_nan=False))
        return
    from .text_report import evaluation_table

    typer.echo(evaluation_table(out))


@app.command("export-mjcf")
def export_mjcf_cmd(
    design: Optional[Path] = typer.Argument(None, help="design JSON file (paper units)"),
    preset_name: Optional[str] = typer.Option(None, "--preset"),
    obj: str = typer.Option("cylinder", "--object", help="box or cylinder"),
    out: Path = typer.Option(..., "-o", "--out", help="MJCF file to write"),
) -> None:
    """Write the scene of a design as MJCF (open it with `python -m mujoco.viewer --mjcf FILE`)."""
    from .builder import export_mjcf

    d = resolve_design(design, preset_name)
    if obj not in ("box", "cylinder"):
        raise UserError(f"--object '{obj}' is not known; available: box, cylinder")
    export_mjcf(d, obj, out)
    typer.echo(f"wrote {out}")


@app.command()
def bench(
    designs: int = typer.Option(200, "--designs", help="number of random designs (seeded)"),
    seed: int = typer.Option(0, "--seed"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Time the evaluation of N random designs (both grasps) on one core."""
    from .bench import run_bench, format_bench

    if designs < 1:
        raise UserError(f"--designs = {designs} is not allowed; it must be at least 1")
    res = run_bench(designs, seed=seed, progress=not as_json)
    typer.echo(json.dumps(res, indent=2) if as_json else format_bench(res))


def _register_optional_commands() -> None:
    """Commands that live in their own modules (optimisation, report)."""
    import importlib

    for mod in ("cli_optimize", "cli_report", "cli_study"):
        try:
            m = importlib.import_module(f"{__package__}.{mod}")
        except ModuleNotFoundError as e:
            if e.name == f"{__package__}.{mod}":
                continue
            raise
        m.register(app)


_register_optional_commands()


def main() -> None:
    try:
        app(standalone_mode=False)
    except (UserError, DesignError) as e:
        typer.echo(f"error: {e}", err=True)
        sys.exit(2)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except typer.Abort:
        typer.echo("aborted", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(130)
    except Exception as e:  # click usage errors
        import click

        if isinstance(e, click.exceptions.ClickException):
            typer.echo(f"error: {e.format_message()}", err=True)
            sys.exit(2)
        raise
