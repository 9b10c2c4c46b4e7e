"""CLI command `robustness` (registered by main.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import typer

from ..sim.shapes import perturbed_sizes
from .common import (
    UserError,
    check_out_file,
    design_argument,
    design_name_option,
    json_option,
    old_preset_option,
    resolve_design,
    resolve_run,
    run_option,
    task_option,
    write_out,
)


def register(app: typer.Typer) -> None:
    app.command(short_help="Evaluate a design under seeded perturbations: feasible share, spread of F_A and σ.")(
        robustness
    )


def robustness(
    design: Optional[Path] = design_argument(),
    design_name: Optional[str] = design_name_option(),
    old_preset: Optional[str] = old_preset_option(),
    task_file: Optional[Path] = task_option(),
    run_dir: Optional[Path] = run_option(),
    samples: int = typer.Option(100, "--samples", metavar="N", help="number of perturbed samples (>= 1)"),
    seed: int = typer.Option(0, "--seed", metavar="N", help="random seed of the perturbations (>= 0)"),
    stiffness_rel: float = typer.Option(
        0.1, "--stiffness-rel", metavar="REL", help="each joint stiffness x (1 + U(-REL, REL)); 0 <= REL <= 0.9"
    ),
    size_mm: float = typer.Option(
        1.0, "--size-mm", metavar="MM", help=f"each object size ({perturbed_sizes()}) + U(-MM, MM); 0 <= MM <= 10"
    ),
    force_n: float = typer.Option(0.1, "--force-n", metavar="N", help="target force F_C + U(-N, N); 0 <= N <= 1"),
    out: Optional[Path] = typer.Option(
        None, "-o", "--out", metavar="FILE.png", help="also write the histograms of F_A and σ to this PNG"
    ),
    as_json: bool = json_option(),
) -> None:
    """Evaluate a design under seeded perturbations of its springs, the objects and the target
    force, and report the share that stays feasible and the spread of F_A and σ per grasp."""
    from ..sim.robustness import LIMITS, Perturbation, robustness as run_robustness

    task, physics = resolve_run(run_dir, task_file)
    d = resolve_design(design, design_name, task, old_name=old_preset)
    if samples < 1:
        raise UserError(f"--samples = {samples} is not allowed; it must be at least 1")
    if seed < 0:
        raise UserError(f"--seed = {seed} is not allowed; it must be >= 0")
    given = {"stiffness_rel": stiffness_rel, "size_mm": size_mm, "force_n": force_n}
    for k, v in given.items():
        lo, hi = LIMITS[k]
        if not (math.isfinite(v) and lo <= v <= hi):
            raise UserError(f"--{k.replace('_', '-')} = {v:g} is not allowed; it must be in [{lo:g}, {hi:g}]")
    if out is not None:
        check_out_file(out)
    from ..sim.numerics import run_numerics

    res = run_robustness(
        d, samples=samples, seed=seed, perturbation=Perturbation(**given), task=task, numerics=run_numerics(physics)
    )
    summary = res.summary()
    if out is not None:
        from ..report.figures import robustness_figure

        write_out(out, lambda path: Path(path).write_bytes(robustness_figure(res)))
    if as_json:
        typer.echo(json.dumps(summary, indent=2, allow_nan=False, default=lambda v: None))
        return
    from ..report.text_report import robustness_table

    typer.echo(robustness_table(summary))
    if not res.nominal.feasible:  # the samples then say how often a perturbation repairs it
        typer.echo(f"note: the design itself (unperturbed) is infeasible: {res.nominal.reason}")
    if out is not None:
        typer.echo(f"wrote {out}")
