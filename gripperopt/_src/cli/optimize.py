"""``gripperopt optimize`` and ``gripperopt runs``. Every setting is checked before any work."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..opt.algorithm_settings import DEFAULT_PRESET
from ..sim.design_space import MODES
from .common import (
    SETTING_FLAGS,
    UserError,
    algorithm_table,
    buildable_option,
    fabrication_table,
    flags,
    gens_option,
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


def _run_folders(path: Path, flag: str) -> list[Path]:
    """``path`` if it is a run folder, else the run folders in it (a --mode both folder)."""
    from ..opt import store

    if not path.is_dir():
        raise UserError(f"{flag} '{path}' is not a run folder: no such directory")
    folders = [path] if store.is_run(path) else sorted(p for p in path.iterdir() if store.is_run(p))
    if not folders:
        raise UserError(f"{flag} '{path}' is not a run folder: it has no config.toml, nor do its subfolders")
    return folders


def _run_all(folders: list[Path], spec: str, quiet: bool, *, resume_command: str, trust_pickle: bool = False) -> None:
    from ..opt import store

    for f in folders:
        try:
            info = store.open_run(f)
        except store.RunError as e:
            e.flag = "--resume"
            raise
        if info.finished:
            typer.echo(f"{f}: already finished ({info.n_gen} generations)")
            continue
        run_or_resume(f, spec, quiet, resume_command=resume_command, trust_pickle=trust_pickle)
        typer.echo(f"finished {f}: {store.open_run(f).n_pareto} Pareto designs in {f / store.PARETO}")


def register(app: typer.Typer) -> None:
    app.command(short_help="Run NSGA-II over the grasp simulator (checkpointed, resumable).")(optimize)
    app.command(short_help="List what a run folder holds and how far it got.")(runs)


def optimize(
    mode: Optional[str] = typer.Option(
        None, "--mode", metavar="MODE", help="fixed, variable or both (required unless --config sets it)"
    ),
    out: Optional[Path] = typer.Option(
        None, "--out", metavar="DIR", help="run folder to write, new or empty (both: DIR/fixed and DIR/variable)"
    ),
    search: Optional[str] = search_option(),
    old_preset: Optional[str] = old_preset_option(),
    pop: Optional[int] = pop_option(),
    gens: Optional[int] = gens_option(". With --resume: extend a run to N generations"),
    seed: Optional[int] = seed_option(),
    workers: Optional[int] = workers_option(),
    scheduler: Optional[str] = scheduler_option(),
    config: Optional[Path] = typer.Option(
        None,
        "--config",
        metavar="RUN.toml",
        help="run file with mode, preset, pop_size, n_gen, seed, task (a task "
        "file's path, relative to it), workers or scheduler, and "
        "[algorithm], [physics], [robustness] and [fabrication] tables; flags "
        "given win "
        "over it",
    ),
    resume_dir: Optional[Path] = typer.Option(
        None,
        "--resume",
        metavar="DIR",
        help="continue the run in this folder (or the runs of a --mode both folder) from the last complete generation",
    ),
    task_file: Optional[Path] = task_option(),
    robust_samples: Optional[int] = robust_samples_option(),
    polish: Optional[int] = polish_option(),
    buildable: bool = buildable_option(),
    physics: Optional[list[str]] = physics_option(),
    trust_pickle: bool = typer.Option(
        False,
        "--trust-pickle",
        help="with --resume: read a checkpoint.pkl written by a gripperopt before "
        "2026-12-17; unpickling it runs code from the folder, so only for a "
        "folder whose maker you trust",
    ),
    quiet: bool = quiet_option(),
) -> None:
    """Run NSGA-II over the grasp simulator (checkpointed every generation, resumable).

    Ctrl-C stops a run after its last complete generation (exit code 130); --resume DIR
    continues it, and with --gens N extends a finished run to N generations."""
    preset = renamed(search, old_preset, new="--search")
    if resume_dir is not None:
        _resume(
            resume_dir,
            {
                "--mode": mode,
                "--out": out,
                "--search": preset,
                "--pop": pop,
                "--seed": seed,
                "--config": config,
                "--task": task_file,
                "--robust-samples": robust_samples,
                "--polish": polish,
                "--buildable": buildable or None,
                "--physics": physics or None,
            },
            gens=gens,
            spec=runner_spec(workers, scheduler),
            quiet=quiet,
            trust_pickle=trust_pickle,
        )
        return
    if trust_pickle:
        raise UserError(
            "--trust-pickle is allowed only with --resume DIR (it lets an older run's checkpoint.pkl be read)"
        )

    _new_runs(
        mode=mode,
        out=out,
        preset=preset,
        pop=pop,
        gens=gens,
        seed=seed,
        workers=workers,
        scheduler=scheduler,
        config=config,
        task_file=task_file,
        robust_samples=robust_samples,
        polish=polish,
        buildable=buildable,
        physics=physics,
        quiet=quiet,
    )


def _resume(resume_dir: Path, given: dict, *, gens: Optional[int], spec: str, quiet: bool, trust_pickle: bool) -> None:
    """``optimize --resume DIR [--gens N]``: the run folder(s) continued (extended first)."""
    from ..opt.optimize import extend

    extra = [k for k, v in given.items() if v is not None]
    if extra:
        raise UserError(
            f"{extra[0]} cannot be combined with --resume (the run's config.toml decides); "
            f"allowed with --resume: --gens, --workers, --scheduler, --trust-pickle, --quiet"
        )
    folders = _run_folders(resume_dir, "--resume")
    if gens is not None:
        with flags(SETTING_FLAGS):
            for f in folders:
                extend(f, gens)
    _run_all(
        folders, spec, quiet, resume_command=f"gripperopt optimize --resume {resume_dir}", trust_pickle=trust_pickle
    )


def _new_runs(
    *,
    mode,
    out,
    preset,
    pop,
    gens,
    seed,
    workers,
    scheduler,
    config,
    task_file,
    robust_samples,
    polish,
    buildable,
    physics,
    quiet,
) -> None:
    """``optimize --mode MODE --out DIR ...``: the run settings checked, every run folder made, then run."""
    from ..opt.optimize import ConfigError, check_out_dir, make_config, prepare_run, read_config_file
    from ..opt import store

    file_cfg = read_config_file(config) if config is not None else {}
    if workers is None and scheduler is None:
        workers, scheduler = file_cfg.get("workers"), file_cfg.get("scheduler")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise UserError(f"workers = {workers!r} is not allowed; it must be an integer >= 1")
    if scheduler is not None and not isinstance(scheduler, str):
        raise UserError(f"scheduler = {scheduler!r} is not allowed; it must be an address tcp://HOST:PORT")
    spec = runner_spec(workers, scheduler)
    mode = mode if mode is not None else file_cfg.get("mode")
    if mode is None:
        raise UserError("--mode is missing; allowed: fixed, variable, both")
    allowed = (*MODES, "both")
    if mode not in allowed:
        raise UserError(f"--mode = '{mode}' is not known; allowed: {', '.join(allowed)}")
    if out is None:
        raise UserError("--out DIR is missing (a new or empty folder)")
    modes = MODES if mode == "both" else (mode,)
    task = resolve_task(task_file) if task_file is not None else file_cfg.get("task")
    with flags(physics_flags(physics)):
        cfgs = [
            make_config(
                mode=m,
                preset=preset or file_cfg.get("preset", DEFAULT_PRESET),
                pop_size=pop if pop is not None else file_cfg.get("pop_size"),
                n_gen=gens if gens is not None else file_cfg.get("n_gen"),
                seed=seed if seed is not None else file_cfg.get("seed"),
                algorithm=algorithm_table(file_cfg.get("algorithm"), polish),
                physics=physics_table(file_cfg.get("physics"), physics),
                task=task,
                robustness=robustness_table(file_cfg.get("robustness"), robust_samples),
                fabrication=fabrication_table(file_cfg.get("fabrication"), buildable),
            )
            for m in modes
        ]
        outs = [out / m for m in modes] if mode == "both" else [out]
        if mode == "both" and store.is_run(out):
            raise ConfigError(f"--out '{out}' already holds a run; allowed: a new or empty folder")
        for o in outs:
            check_out_dir(o)
    for o in outs:
        writable_dir(o)
    # Every run folder is created first, so that `--resume OUT` finds them all after a Ctrl-C.
    for c, o in zip(cfgs, outs):
        prepare_run(c, o, runner_name=spec)
    _run_all(outs, spec, quiet, resume_command=f"gripperopt optimize --resume {out}")


def runs(
    path: Path = typer.Argument(
        ..., metavar="DIR", help="a run folder, or a folder of run folders (optimize --mode both)"
    ),
) -> None:
    """List what a run folder holds and how far it got."""
    from ..opt import store

    if not path.is_dir():
        raise UserError(f"'{path}' is not a run folder: no such directory")
    folders = [path] if store.is_run(path) else sorted(p for p in path.iterdir() if store.is_run(p))
    if not folders:
        raise UserError(f"'{path}' is not a run folder: it has no config.toml, nor do its subfolders")
    for f in folders:
        typer.echo(store.open_run(f).summary())
