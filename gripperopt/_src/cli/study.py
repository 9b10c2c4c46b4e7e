"""``gripperopt study``: both stiffness modes, then the report. Resumes an interrupted study."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from ..console import progress_line
from ..opt.algorithm_settings import DEFAULT_PRESET
from ..sim.design_space import MODES
from .common import (
    UserError,
    algorithm_table,
    buildable_option,
    fabrication_table,
    flags,
    gens_option,
    no_render_option,
    old_preset_option,
    physics_flags,
    physics_option,
    physics_table,
    polish_option,
    pop_option,
    quiet_option,
    renamed,
    resolve_task,
    robust_samples_option,
    robustness_table,
    run_or_resume,
    runner_spec,
    scheduler_option,
    search_option,
    seed_option,
    task_option,
    workers_option,
    writable_dir,
)


def register(app: typer.Typer) -> None:
    app.command(short_help="Optimise fixed and variable stiffness, then write the report (resumable).")(study)


def study(
    out: Path = typer.Option(..., "--out", metavar="DIR", help="study folder: DIR/fixed, DIR/variable, DIR/report"),
    search: Optional[str] = search_option(),
    old_preset: Optional[str] = old_preset_option(),
    pop: Optional[int] = pop_option(),
    gens: Optional[int] = gens_option(),
    seed: int = seed_option(1, "the first one with --seeds"),
    seeds: int = typer.Option(
        1,
        "--seeds",
        metavar="K",
        help="run K seeds per mode (seed, seed + 1, ...), in DIR/seedS/fixed and "
        "DIR/seedS/variable; the report gives the comparison over them (>= 1)",
    ),
    workers: Optional[int] = workers_option(),
    scheduler: Optional[str] = scheduler_option(),
    task_file: Optional[Path] = task_option(),
    robust_samples: Optional[int] = robust_samples_option(),
    polish: Optional[int] = polish_option(),
    buildable: bool = buildable_option(),
    physics: Optional[list[str]] = physics_option(),
    no_render: bool = no_render_option("the renderings in the report"),
    quiet: bool = quiet_option(),
    fabricate: bool = typer.Option(
        False,
        "--fabricate",
        help="also write each run's best design as parts, springs, drawings and BOM to "
        "DIR/fabrication/<run> (gripperopt fabricate, ~15 s a design; the fab extra)",
    ),
) -> None:
    """Optimise fixed and variable stiffness with the same settings, then write the report.

    Run it again on the same folder after an interruption: finished runs are kept,
    unfinished ones resume from their last complete generation."""
    from ..opt import store
    from ..opt.optimize import make_config
    from ..report.document import build_report

    if fabricate:
        from .fabricate import _check_extra

        _check_extra()
    preset = renamed(search, old_preset, new="--search")
    spec = runner_spec(workers, scheduler)
    t0 = time.perf_counter()
    if seeds < 1:
        raise UserError(f"--seeds = {seeds} is not allowed; it must be at least 1")
    seed_list = [seed + k for k in range(seeds)]
    task = resolve_task(task_file)
    asked = {
        "--search": preset,
        "--pop": pop,
        "--gens": gens,
        "--robust-samples": robust_samples,
        "--polish": polish,
        "--buildable": buildable or None,
    }
    physics_given = physics_table(None, physics)
    if physics_given is not None:
        asked["--physics"] = physics_given
    with flags(physics_flags(physics)):
        configs = {
            (m, s): make_config(
                mode=m,
                preset=preset or DEFAULT_PRESET,
                seed=s,
                pop_size=pop,
                n_gen=gens,
                task=task,
                algorithm=algorithm_table(None, polish),
                robustness=robustness_table(None, robust_samples),
                fabrication=fabrication_table(None, buildable),
                physics=physics_given,
            )
            for s in seed_list
            for m in MODES
        }
    if store.is_run(out):
        raise UserError(f"--out '{out}' holds a single run; allowed: a new folder or a study folder")
    writable_dir(out)
    runs = _prepare_runs(out, configs, seeds, spec, asked)
    # the command that finds these runs again: the same folder, seeds and task
    again = (
        f"gripperopt study --out {out}"
        + (f" --seed {seed} --seeds {seeds}" if seeds > 1 else "")
        + (f" --task {task_file}" if task_file is not None else "")
    )
    for run in runs:
        info = store.open_run(run)
        if info.finished:
            typer.echo(f"{run}: already finished, kept")
            continue
        if info.status is not None:
            typer.echo(f"{run}: resuming after generation {info.generations_done} of {info.n_gen}")
        run_or_resume(run, spec, quiet, resume_command=again)
    # the explorer first, so that the report links to it
    from ..report.explorer import build_explorer

    (out / "report").mkdir(parents=True, exist_ok=True)
    ex = build_explorer(
        runs,
        out / "report" / "explorer.html",
        render=not no_render,
        progress=None if quiet else progress_line,
    )
    typer.echo(
        f"explorer: {ex.path} ({ex.size_bytes / 1e6:.1f} MB, {ex.designs} designs, {ex.precomputed} "
        f"{'with renderings and MJCF' if not no_render else 'with MJCF (renderings off)'})"
    )
    res = build_report(runs, out / "report", render=not no_render)
    typer.echo(f"study finished in {time.perf_counter() - t0:.0f} s: {res.html_path}")
    for w in res.warnings:  # a run made under other versions or on another machine
        typer.echo(f"warning: {w}", err=True)
    for n in res.notes:
        typer.echo(f"note: {n}")
    if fabricate:
        for run, folder, line in fabricate_best(runs, out / "fabrication", task):
            typer.echo(f"{run}: {line}")


def _prepare_runs(out: Path, configs: dict, seeds: int, spec: str, asked: dict) -> list[Path]:
    """The study's run folders, each created first with its settings (so that running the study
    again after a Ctrl-C resumes them all, whatever flags are given then); an existing run must
    have the settings asked for (:func:`_check_same_settings`)."""
    from ..opt import store
    from ..opt.optimize import check_out_dir, prepare_run

    # one seed: DIR/fixed, DIR/variable; several: DIR/seedS/fixed, DIR/seedS/variable
    runs = [out / mode if seeds == 1 else out / f"seed{s}" / mode for (mode, s) in configs]
    for cfg, run in zip(configs.values(), runs):
        if store.is_run(run):
            _check_same_settings(run, cfg, asked)
    for ((mode, s), cfg), run in zip(configs.items(), runs):
        if not store.is_run(run):
            check_out_dir(run)
            prepare_run(cfg, run, runner_name=spec)
            typer.echo(f"{mode} stiffness: population {cfg.algorithm.pop_size}, {cfg.n_gen} generations, seed {s}")
    return runs


def fabricate_best(runs, root: Path, task=None) -> list[tuple[Path, Path | None, str]]:
    """Each run's best design (the report's rule) made into a fabrication folder ``root/<run>``:
    [(run, folder or None, one line)]. A design that cannot be made, or a run without a feasible
    member, is a line, not an error: the study itself has finished."""
    from ..fab.fabricate import fabricate
    from ..fab.settings import FabricationError
    from ..opt.store import read_run
    from ..report.summary import best_member

    out: list[tuple[Path, Path | None, str]] = []
    for run in runs:
        run = Path(run)
        name = f"{run.parent.name}_{run.name}" if run.parent.name.startswith("seed") else run.name
        r = read_run(run)
        pop = r.last_population()
        best = None if pop is None else best_member(pop, r.mode, task=task)
        if best is None:
            out.append((run, None, "no feasible member: nothing to fabricate"))
            continue
        try:
            res = fabricate(best.design, root / name, task=task)
        except FabricationError as e:
            out.append((run, None, f"best design not fabricated: {e}"))
            continue
        extra = "".join(f"; warning: {w}" for w in res.warnings())
        out.append((run, res.out, f"best design fabricated in {res.out} ({res.seconds:.1f} s){extra}"))
    return out


def _physics_words(physics: dict, keys) -> str:
    """The [physics] settings named by ``keys`` as the flag gives them ("object_weight=0.196"); a
    key that an older run's table lacks has the default it ran with (numerics.run_numerics)."""
    from ..sim.numerics import RUN_SETTINGS, run_numerics

    num = run_numerics(physics)
    return ", ".join(f"{k}={getattr(num, k) if k in RUN_SETTINGS else physics.get(k)}" for k in keys or ())


def _check_same_settings(run: Path, cfg, asked: dict) -> None:
    """A study folder resumes with its runs' own settings: a task or a flag given now that asks
    for other ones is refused (one line), rather than silently ignored."""
    from ..opt import store

    had = store.read_task(run)
    if (had.build is not None) != (cfg.task.build is not None) and asked.get("--buildable"):
        raise UserError(f"--buildable: the run '{run}' was made without it; allowed: a new --out folder")
    if had.without_build() != cfg.task.without_build():
        raise UserError(
            f"--task: the run '{run}' has the task '{had.name}', not '{cfg.task.name}'; "
            "allowed: the study's own task (or a new --out folder)"
        )
    old = store.read_config(run)
    have = {
        "--search": (old.get("preset"), cfg.preset),
        "--pop": (old.get("pop_size"), cfg.algorithm.pop_size),
        "--gens": (old.get("n_gen"), cfg.n_gen),
        "--robust-samples": ((old.get("robustness") or {}).get("samples", 0), cfg.robust.samples),
        "--polish": ((old.get("algorithm") or {}).get("polish_evaluations", 0), cfg.algorithm.polish_evaluations),
        "--buildable": (had.build is not None, cfg.task.build is not None),
        "--physics": (
            _physics_words(old.get("physics") or {}, asked.get("--physics")),
            _physics_words(cfg.physics, asked.get("--physics")),
        ),
    }
    for flag, value in asked.items():
        if value is None:
            continue
        was, now = have[flag]
        if was != now:
            hint = f"; to extend a run: gripperopt optimize --resume {run} --gens {now}" if flag == "--gens" else ""
            given = f"{flag} {now}" if flag == "--physics" else f"{flag} = {value}"
            raise UserError(
                f"{given} differs from the run '{run}', which has {was}; allowed: its own "
                f"settings (or leave the flag out) to resume it, or a new --out folder{hint}"
            )
