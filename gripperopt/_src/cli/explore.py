"""CLI commands `explore` (the explorer page of runs) and `pick` (the rule's design on the command line)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import List, Optional

import typer

from ..console import progress_line
from ..opt.selection import STD_LIMIT_N
from .common import UserError, check_out_file, json_option, no_render_option, write_out

MAX_SIGMA_HELP = "the σ limit of the rule (N, > 0): every σ objective (the paper's f3, f4) below it"
WEIGHTS_HELP = (
    "weights of the F_A objectives (the paper's f1, f2), comma-separated, each >= 0 and one > 0: "
    "the rule minimises their weighted sum"
)


def register(app: typer.Typer) -> None:
    app.command(short_help="Write the explorer: one self-contained HTML page to choose a design from runs.")(explore)
    app.command(short_help="Pick a design from runs by the selection rule; print it and write its JSON.")(pick)


def explore(
    run_dirs: List[Path] = typer.Argument(
        ..., metavar="RUN_DIR", help="one or more run folders (fixed and variable, several seeds)"
    ),
    out: Path = typer.Option(
        ..., "-o", "--out", metavar="FILE.html", help="HTML file to write (its folder must exist)"
    ),
    no_render: bool = no_render_option("the renderings of the precomputed designs"),
    cap: int = typer.Option(
        None,
        "--cap",
        metavar="N",
        help="designs with precomputed renderings and MJCF (the rule's picks, then the "
        "Pareto sets by f1 + f2; >= 0); default 24",
    ),
    evaluations: bool = typer.Option(
        False, "--evaluations", help="also every feasible evaluation, as a background of the objective plots"
    ),
) -> None:
    """Write one HTML file (offline, no server: plotly.js is inside) to explore stored runs: the
    pairwise objective plots of the last populations, linked; the picked design's parameters,
    forces, schematic and renderings; parallel coordinates of the parameters; the selection rule
    as controls; two pinned designs compared; the picked design's JSON and MJCF to download."""
    from ..report.explorer import RENDER_CAP, build_explorer

    cap = RENDER_CAP if cap is None else cap
    if cap < 0:
        raise UserError(f"--cap = {cap} is not allowed; it must be >= 0")
    check_out_file(out)
    t0 = time.perf_counter()
    res = build_explorer(
        run_dirs,
        out,
        render=not no_render,
        cap=cap,
        evaluations=evaluations,
        progress=progress_line,
    )
    what = "with renderings and MJCF" if not no_render else "with MJCF (renderings off)"
    typer.echo(
        f"wrote {res.path} ({res.size_bytes / 1e6:.1f} MB, {res.designs} designs, {res.precomputed} "
        f"{what}, {time.perf_counter() - t0:.1f} s)"
    )
    for n in res.notes:
        typer.echo(f"note: {n}")


def pick(
    run_dirs: List[Path] = typer.Argument(
        ..., metavar="RUN_DIR", help="one or more run folders; the rule chooses from their last populations"
    ),
    max_sigma: float = typer.Option(
        None, "--max-sigma", metavar="N", help=MAX_SIGMA_HELP + f"; default {STD_LIMIT_N:g}"
    ),
    weights: str = typer.Option(None, "--weights", metavar="W1,W2", help=WEIGHTS_HELP + "; default 1,1"),
    out: Optional[Path] = typer.Option(
        None, "-o", "--out", metavar="FILE.json", help="write the design's JSON (what evaluate and export-mjcf accept)"
    ),
    as_json: bool = json_option("the text"),
) -> None:
    """Pick the design the selection rule gives: among the feasible designs of the runs' last
    populations with every σ objective below --max-sigma, the least weighted sum of the F_A
    objectives (--weights; the paper: f3, f4 below the default σ limit, least f1 + f2). When none meets the σ limit,
    the feasible design with the least weighted sum (said so). The explorer page applies the same rule."""
    from ..report.explorer import check_rule, make_pool, parse_weights, pick as pick_design, pick_text, read_runs

    runs = read_runs(run_dirs)
    task = runs[0].task
    w = parse_weights(weights) if weights is not None else None
    sigma, w = check_rule(task, STD_LIMIT_N if max_sigma is None else max_sigma, w)
    if out is not None:
        check_out_file(out)
    pool = make_pool(runs)
    picked = pick_design(pool, sigma, w)
    if picked is None:
        raise UserError(
            f"RUN_DIR: no feasible design in the last population of {', '.join(map(str, run_dirs))}; "
            "allowed: runs with at least one feasible design"
        )
    if out is not None:
        from ..sim.design_space import save_design

        write_out(out, lambda path: save_design(picked.design, path))
    if as_json:
        typer.echo(
            json.dumps(
                {
                    "run": str(picked.run.path),
                    "row": picked.row,
                    "pool_index": picked.index,
                    "by_rule": picked.by_rule,
                    "max_sigma": sigma,
                    "weights": list(w),
                    "weighted_sum": picked.total,
                    "objectives": picked.objectives,
                    "design": picked.design.to_dict(),
                },
                indent=2,
                allow_nan=False,
            )
        )
    else:
        typer.echo(pick_text(pool, picked, sigma, w))
    if out is not None:
        typer.echo(f"wrote {out}", err=as_json)
