"""The command line: a thin layer over the library. User errors exit 2 with one line."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

from ..errors import GripperoptError
from .common import (
    check_closing,
    closing_option,
    Stopped,
    UserError,
    check_object,
    check_out_file,
    design_argument,
    design_name_option,
    json_option,
    object_option,
    old_preset_option,
    resolve_design,
    resolve_run,
    run_option,
    task_option,
    write_out,
)
from .explore import register as register_explore
from .fabricate import register as register_fabricate
from .optimize import register as register_optimize
from .report import register as register_report
from .robustness import register as register_robustness
from .study import register as register_study
from .usage import parser_errors, plain_argument_help, usage_error_line

# Plain help (no rich markup): brackets in help texts stay as written, no type noise for flags.
app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    help="Design underactuated tendon-driven grippers by simulation.",
)
plain_argument_help()


def version_text() -> str:
    from ..versions import package_versions

    from ..sim.native import status

    v = package_versions()
    return (
        f"gripperopt {v['gripperopt']} (mujoco {v['mujoco']}, pymoo {v['pymoo']}, Python {sys.version.split()[0]})\n"
        f"{status()}"
    )


def _show_version(value: bool) -> None:
    if value:
        typer.echo(version_text())
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(
        False,
        "--version",
        is_eager=True,
        callback=_show_version,
        help="print the version (and those of MuJoCo, pymoo, Python) and exit",
    ),
) -> None:
    """Design underactuated tendon-driven grippers by simulation."""


@app.command(short_help="Simulate the grasps of a design: forces, F_A, objectives, constraints.")
def evaluate(
    design: Optional[Path] = design_argument(),
    design_name: Optional[str] = design_name_option(),
    old_preset: Optional[str] = old_preset_option(),
    obj: str = object_option("all", "a grasp of the task (the paper's: box, cylinder) or all"),
    task_file: Optional[Path] = task_option(),
    run_dir: Optional[Path] = run_option(),
    closing: Optional[str] = closing_option(both=True),
    as_json: bool = json_option(),
) -> None:
    """Simulate the grasps of a design (those of --task, default the paper's, or of --run under its
    physics) and print forces, objectives and constraints."""
    import dataclasses

    from ..sim.evaluate import evaluate as run_eval, grasp, grasp_to_dict
    from ..sim.numerics import CLOSINGS, run_numerics

    task, physics = resolve_run(run_dir, task_file)
    num = run_numerics(physics)
    check_closing(closing, both=True)
    d = resolve_design(design, design_name, task, old_name=old_preset)
    objects = check_object(obj, task, all_allowed=True)

    def run(n) -> dict:
        if obj == "all":
            return run_eval(d, task=task, numerics=n).to_dict()
        g = grasp(d, task.grasp(objects[0]), numerics=n)
        return {"design": d.to_dict(), "grasps": {objects[0]: grasp_to_dict(g)}}

    if closing != "both":
        out = run(num if closing is None else dataclasses.replace(num, closing=closing))
        if as_json:
            typer.echo(json.dumps(out, indent=2, allow_nan=False))
            return
        from ..report.text_report import evaluation_table

        typer.echo(evaluation_table(out))
        return
    from ..report.text_report import closing_comparison, evaluation_table
    from ..sim.evaluate import closing_agreement

    both = {c: run(dataclasses.replace(num, closing=c)) for c in CLOSINGS}
    agree = {name: closing_agreement(both["fast"]["grasps"][name], both["slow"]["grasps"][name]) for name in objects}
    if as_json:
        typer.echo(json.dumps({**both, "closing_agreement": agree}, indent=2, allow_nan=False))
        return
    for c in CLOSINGS:
        typer.echo(f"closing = {c}")
        typer.echo(evaluation_table(both[c]))
    typer.echo(closing_comparison(both["fast"]["grasps"], both["slow"]["grasps"], agree))


@app.command("export-mjcf", short_help="Write a design's scene as MJCF for the MuJoCo viewer.")
def export_mjcf_cmd(
    design: Optional[Path] = design_argument(),
    design_name: Optional[str] = design_name_option(),
    old_preset: Optional[str] = old_preset_option(),
    obj: Optional[str] = object_option(),
    task_file: Optional[Path] = task_option(),
    run_dir: Optional[Path] = run_option(),
    out: Path = typer.Option(..., "-o", "--out", metavar="FILE.xml", help="MJCF file to write (its folder must exist)"),
) -> None:
    """Write the scene of a design as MJCF (open it with `python -m mujoco.viewer --mjcf FILE`);
    with --run, under that run's task and physics (contact friction and its cones included)."""
    from ..sim.builder import export_mjcf
    from ..sim.numerics import run_numerics

    task, physics = resolve_run(run_dir, task_file)
    d = resolve_design(design, design_name, task, old_name=old_preset)
    (name,) = check_object(obj, task)
    check_out_file(out)
    num = run_numerics(physics)
    write_out(out, lambda path: export_mjcf(d, task.grasp(name).object, path, numerics=num))
    typer.echo(f"wrote {out}")


@app.command(short_help="Time the evaluation of N random designs on one core.")
def bench(
    designs: int = typer.Option(200, "--designs", metavar="N", help="number of random designs (seeded, >= 1)"),
    seed: int = typer.Option(0, "--seed", metavar="N", help="random seed of the designs"),
    as_json: bool = json_option(),
    feasible: bool = typer.Option(
        False,
        "--feasible",
        help="time designs of a converged feasible population (the shipped set of 100) instead of random ones",
    ),
    closing: str = closing_option(default="fast"),
) -> None:
    """Time the evaluation of N random designs (both grasps) on one core."""
    from ..sim.bench import run_bench, format_bench

    if designs < 1:
        raise UserError(f"--designs = {designs} is not allowed; it must be at least 1")
    check_closing(closing)
    res = run_bench(designs, seed=seed, feasible=feasible, progress=not as_json, closing=closing)
    typer.echo(json.dumps(res, indent=2) if as_json else format_bench(res))


register_optimize(app)
register_report(app)
register_study(app)
register_robustness(app)
register_explore(app)
register_fabricate(app)


def main(argv: list[str] | None = None) -> None:
    """The ``gripperopt`` command. Exit codes: 0 done (also bare ``gripperopt``, which prints the
    help), 1 a failed render (image still written) or a run whose workers kept dying, 2 a user's
    mistake (one line on stderr), 130 interrupted (Ctrl-C)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        rc = app(args=argv, prog_name="gripperopt", standalone_mode=False)
    except GripperoptError as e:
        typer.echo(f"error: {e}", err=True)
        sys.exit(2)
    except Stopped as e:
        typer.echo(str(e), err=True)
        sys.exit(e.code)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except typer.Abort:
        typer.echo("aborted", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(130)
    except parser_errors() as e:
        if type(e).__name__ == "NoArgsIsHelpError":  # bare `gripperopt` (or a bare group): its help, exit 0
            typer.echo(getattr(e, "ctx").get_help())
            sys.exit(0)
        typer.echo(f"error: {usage_error_line(e, argv)}", err=True)
        sys.exit(2)
    sys.exit(rc if isinstance(rc, int) else 0)
