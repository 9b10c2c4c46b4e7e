"""Optimisation runs: NSGA-II over the grasp simulator, checkpointed every generation.

The loop is pymoo's ask-and-tell: ``ask()`` gives the generation's new designs (the
initial population in generation 0), the runner evaluates them as one batch, ``tell()``
lets NSGA-II choose the survivors. Then, in this order and each atomically: the
evaluations and the population Parquet files, the checkpoint, status.json.

"Generation g" counts batches of evaluations: generation 0 is the random initial
population, so ``n_gen = 500`` means 500 batches of ``pop_size`` designs, which is
pymoo's own meaning of ``("n_gen", 500)``.

Reproducibility. pymoo 0.6.2 draws every random number from ``algorithm.random_state``
(a ``numpy.random.Generator`` seeded from ``seed`` in ``setup``), not from numpy's global
state; that Generator is pickled with the algorithm. The checkpoint also saves
``np.random.get_state()`` and resume restores it, in case an operator ever uses the
global state. Evaluation is deterministic, so a resumed run ends identical to an
uninterrupted one, and the runner (serial, pool, Dask, any number of workers) does not
change the result. Only ``eval_time_s`` differs between runs.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import tomllib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..console import progress_line
from ..errors import GripperoptError
from .algorithm import make_algorithm
from .checkpoint import CheckpointError, capture, restore
from .algorithm_settings import DEFAULT_PRESET, PRESETS, AlgorithmSettings, SettingsError, mode_budget
from ..sim.design_space import MODES, design_from_dict, parameters
from ..sim.numerics import RUN_SETTINGS, Numerics, default_config, physics_option, run_numerics
from ..sim.task import Task, load_task, paper_task
from ..sim.native import status as native_status
from .deferred_checks import as_evaluated, pending
from .problem import PENALTY, PENDING, GripperProblem, free_mask, full_vector
from . import polish
from .record import CHECKED, objective_columns, rows_to_table
from .selection import best_row, force_sum, rule_text
from ..versions import machine_drift, machine_info, package_versions, version_drift
from .robust import KEYS as ROBUST_KEYS, RobustError, RobustSetting, check_robust
from . import store


class ConfigError(GripperoptError, ValueError):
    """A bad run setting (one line naming the field, the value and what is allowed)."""


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Everything that decides a run's result."""

    mode: str
    preset: str = DEFAULT_PRESET
    seed: int = 1
    algorithm: AlgorithmSettings = PRESETS[DEFAULT_PRESET]
    # The run's [physics] table: every one of numerics.RUN_SETTINGS (|F|'s definition, the
    # spring torque limit, tendon friction), complete, as make_config checked it.
    physics: dict = dataclasses.field(default_factory=lambda: _default_physics())
    # the grasps of the study (sim/task.py); a run folder keeps it as task.toml
    task: Task = dataclasses.field(default_factory=paper_task)
    # the robust-design option (robust.py), the run's [robustness] table; samples 0: off
    robust: RobustSetting = RobustSetting()

    @property
    def numerics(self) -> Numerics:
        """The grasp simulation's settings for this run (the defaults, with the run's physics)."""
        return run_numerics(self.physics)

    @property
    def pop_size(self) -> int:
        return self.algorithm.pop_size

    @property
    def n_gen(self) -> int:
        return self.algorithm.n_gen


_ALG_FIELDS = {f.name: f for f in dataclasses.fields(AlgorithmSettings)}
_TOP_KEYS = {"mode", "preset", "pop_size", "n_gen", "seed", "algorithm", "physics", "task", "robustness", "fabrication"}
_RUNNER_KEYS = {"workers", "scheduler"}  # where to evaluate; results do not depend on them
_IGNORED_KEYS = {"created", "runner", "versions", "machine", "penalty", "generation_meaning"}  # written by a run


def make_config(
    *,
    mode: str,
    preset: str = DEFAULT_PRESET,
    pop_size: int | None = None,
    n_gen: int | None = None,
    seed: int | None = None,
    algorithm: Mapping[str, Any] | None = None,
    physics: Mapping[str, Any] | None = None,
    task: Task | None = None,
    robustness: Mapping[str, Any] | None = None,
    fabrication: Mapping[str, Any] | None = None,
) -> RunConfig:
    """A checked :class:`RunConfig`; raises :class:`ConfigError` (one line). ``robustness`` is the
    [robustness] table (robust.py; None or samples 0: off); ``fabrication`` the [fabrication] table
    (``buildable = true`` and the manufacturing settings: the task then carries fab/buildable.py's
    rule and its constraints)."""
    if mode not in MODES:
        raise ConfigError(f"mode = '{mode}' is not known; allowed: {', '.join(MODES)}")
    if preset not in PRESETS:
        raise ConfigError(f"preset = '{preset}' is not known; allowed: {', '.join(PRESETS)}", setting="preset")
    alg = dataclasses.asdict(PRESETS[preset])
    alg["pop_size"], alg["n_gen"] = mode_budget(preset, mode, PRESETS[preset])
    for k, v in (algorithm or {}).items():
        if k not in _ALG_FIELDS:
            raise ConfigError(f"algorithm.{k} is not a known setting; allowed: {', '.join(_ALG_FIELDS)}")
        if k == "pm_prob_var" and v == "1/n_var":
            v = None
        alg[k] = v
    if pop_size is not None:
        alg["pop_size"] = pop_size
    if n_gen is not None:
        alg["n_gen"] = n_gen
    try:  # the settings check themselves (algorithm_settings: ranges and choices, once)
        settings = AlgorithmSettings(**alg)
    except SettingsError as e:
        raise ConfigError(str(e), setting=e.setting) from None
    if (
        alg["initial_population"] == "feasible-designs"
        and task is not None
        and isinstance(task, Task)
        and [p.name for p in parameters(mode, task)] != [p.name for p in parameters(mode)]
    ):
        raise ConfigError(
            f"initial_population = 'feasible-designs' is not allowed for the task '{task.name}': the "
            f"shipped designs have the paper's parameters; allowed: random",
            setting="initial_population",
        )
    if (
        alg["polish_restarts"]
        and alg["polish_evaluations"]
        and alg["polish_restarts"] + 1 > polish.steps(settings, int(free_mask(mode, task).sum()))
    ):
        raise ConfigError(
            f"polish_restarts = {alg['polish_restarts']!r} is not allowed for polish_evaluations = "
            f"{alg['polish_evaluations']}; it must leave every leg one step at least",
            setting="polish_restarts",
        )
    seed = 1 if seed is None else seed
    _check_int("seed", seed, 0)
    if task is not None and not isinstance(task, Task):
        raise ConfigError(f"task = {task!r} is not allowed; it must be a Task (load_task(FILE))")
    try:
        robust = check_robust(robustness, run_seed=int(seed))
    except RobustError as e:
        raise ConfigError(e.message, setting=e.setting) from None
    task = task or paper_task()
    if fabrication is not None:
        from ..fab.buildable import rule_from_table
        from ..fab.settings import FabricationError

        try:
            task = dataclasses.replace(task, build=rule_from_table(fabrication))
        except FabricationError as e:
            raise ConfigError(e.message, setting=e.setting) from None
    return RunConfig(
        mode=mode,
        preset=preset,
        seed=int(seed),
        algorithm=settings,
        physics=_check_physics(physics or {}),
        task=task,
        robust=robust,
    )


def _default_physics() -> dict[str, Any]:
    base = default_config()
    return {k: getattr(base, k) for k in RUN_SETTINGS}


def _check_physics(physics: Mapping[str, Any]) -> dict[str, Any]:
    """The complete [physics] table: the defaults, overridden by ``physics``, each checked by its
    registry entry (numerics.PHYSICS_OPTIONS)."""
    out = _default_physics()
    for k, v in physics.items():
        if k not in out:
            raise ConfigError(f"physics.{k} is not a known setting; allowed: {', '.join(RUN_SETTINGS)}", setting=k)
        out[k] = v
    for k, v in out.items():
        try:
            out[k] = physics_option(k).check(v)
        except ValueError as e:
            raise ConfigError(str(e), setting=k) from None
    try:  # the rules between settings (numerics.Numerics.__post_init__)
        run_numerics(out)
    except ValueError as e:
        raise ConfigError(str(e), setting="physics") from None
    return out


def _check_int(name, v, lo, also=""):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(f"{name} = {v!r} is not allowed; it must be {also}an integer >= {lo}", setting=name)


def _check_float(name, v, lo, hi):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
        raise ConfigError(f"{name} = {v!r} is not allowed; it must be a number in [{lo:g}, {hi:g}]", setting=name)


def read_config_file(path: str | Path) -> dict[str, Any]:
    """The settings of a RUN.toml (a run's own config.toml is accepted too), checked for unknown keys."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"--config '{path}' does not exist") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"--config '{path}' is not valid TOML: {e}") from None
    for k in data:
        if k not in _TOP_KEYS | _RUNNER_KEYS | _IGNORED_KEYS:
            raise ConfigError(
                f"'{path}': key '{k}' is not known; allowed: {', '.join(sorted(_TOP_KEYS | _RUNNER_KEYS))}"
            )
    out = {k: v for k, v in data.items() if k in _TOP_KEYS | _RUNNER_KEYS}
    if "algorithm" in out and not isinstance(out["algorithm"], dict):
        raise ConfigError(f"'{path}': 'algorithm' must be a table; allowed keys: {', '.join(_ALG_FIELDS)}")
    if "versions" in data:  # a run's own config.toml: read as the run ran (store.read_config)
        out = store.as_written_by_a_run(out)
    if "physics" in out and not isinstance(out["physics"], dict):
        raise ConfigError(f"'{path}': 'physics' must be a table; allowed keys: {', '.join(RUN_SETTINGS)}")
    if "robustness" in out and not isinstance(out["robustness"], dict):
        raise ConfigError(f"'{path}': 'robustness' must be a table; allowed keys: {', '.join(ROBUST_KEYS)}")
    if "fabrication" in out and not isinstance(out["fabrication"], dict):
        raise ConfigError(
            f"'{path}': 'fabrication' must be a table (buildable = true and the settings of docs/fabrication.md)"
        )
    if "task" in out:  # a task file, relative to the run file (a run's config.toml names its task.toml)
        if not isinstance(out["task"], str):
            raise ConfigError(
                f"'{path}': task = {out['task']!r} is not allowed; it must be a task file's path", setting="task"
            )
        out["task"] = load_task(path.parent / out["task"])
    return out


def config_to_dict(config: RunConfig, *, runner: str) -> dict[str, Any]:
    out = {
        "mode": config.mode,
        "preset": config.preset,
        "pop_size": config.pop_size,
        "n_gen": config.n_gen,
        "seed": config.seed,
        "physics": dict(config.physics),
        "task": store.TASK,  # the run's task file, next to this one
        "runner": runner,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "penalty": PENALTY,
        "generation_meaning": "generation 0 is the random initial population; n_gen batches of pop_size designs",
        "algorithm": config.algorithm.to_dict(preset=PRESETS[config.preset]),
        "versions": package_versions(),
        # the CPU class and libc decide the last bits (docs/model.md); which kernels ran, its speed
        "machine": {**machine_info(), "kernels": native_status()},
    }
    if config.robust.on:  # off: no table, config.toml as without the option
        out["robustness"] = config.robust.table()
    if config.task.build is not None:  # off: no table, config.toml as without the option
        out["fabrication"] = config.task.build.table()
    return out


def config_from_run(run: Path) -> RunConfig:
    d = store.read_config(run)  # settings a run from before them did not write come back as it had them
    return make_config(
        mode=d["mode"],
        preset=d.get("preset", DEFAULT_PRESET),
        pop_size=d["pop_size"],
        n_gen=d["n_gen"],
        seed=d["seed"],
        algorithm=d.get("algorithm"),
        physics=d.get("physics"),
        task=store.read_task(run, d),
        robustness=d.get("robustness"),
        fabrication=d.get("fabrication"),
    )


# --------------------------------------------------------------------------------------
# the loop
# --------------------------------------------------------------------------------------


def check_out_dir(out_dir: str | Path) -> Path:
    out = Path(out_dir)
    if store.is_run(out):
        raise ConfigError(
            f"--out '{out}' already holds a run; allowed: a new or empty folder (or use --resume '{out}')"
        )
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out '{out}' is a file; allowed: a new or empty folder")
    if out.is_dir() and any(out.iterdir()):
        raise ConfigError(f"--out '{out}' is not empty; allowed: a new or empty folder")
    return out


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) stopped a run. The folder holds every generation up to ``done`` and
    resumes like one killed with kill -9; the event is in its log.txt."""

    def __init__(self, run: Path, done: int, n_gen: int):
        super().__init__(interrupted_message(run, done, n_gen))
        self.run, self.done, self.n_gen = Path(run), done, n_gen


def interrupted_message(run: Path, done: int, n_gen: int, resume_command: str | None = None) -> str:
    """The one line shown (and logged) when a run is interrupted after ``done`` generations."""
    where = f"after generation {done} of {n_gen}" if done > 0 else f"before generation 1 of {n_gen} was complete"
    return f"interrupted {where}; resume with: {resume_command or f'gripperopt optimize --resume {run}'}"


def prepare_run(config: RunConfig, out_dir: str | Path, *, runner_name: str) -> Path:
    """Creates the run folder ``out_dir`` (new or empty) with its config.toml; nothing runs yet.
    :func:`resume` starts a prepared run from generation 0."""
    out = check_out_dir(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    store.write_task(out, config.task)
    store.write_config(out, config_to_dict(config, runner=runner_name))
    return out


def run_optimization(config: RunConfig, out_dir: str | Path, *, runner, progress: bool = True) -> Path:
    """Runs NSGA-II for ``config`` into the run folder ``out_dir`` (new or empty); returns it.
    Raises :class:`Interrupted` on Ctrl-C (the folder is then resumable)."""
    out = prepare_run(config, out_dir, runner_name=getattr(runner, "name", type(runner).__name__))
    return _start_and_loop(out, config, runner, progress=progress)


def _start_and_loop(out: Path, config: RunConfig, runner, *, progress: bool, event: str = "started") -> Path:
    store.log_event(
        out,
        f"{event}: mode {config.mode}, pop {config.pop_size} x {config.n_gen}, seed {config.seed}, "
        f"runner {getattr(runner, 'name', runner)}",
    )
    np.random.seed(config.seed)  # pymoo 0.6.2 uses algorithm.random_state, this is belt and braces
    algorithm = _algorithm(config, runner)
    store.write_status(out, _status(config, 0, False, 0.0, 0))
    return _loop(out, config, algorithm, start=0, elapsed=0.0, evaluations=0, progress=progress)


def _algorithm(config: RunConfig, runner):
    """The run's NSGA-II, made from its config and set up with its problem (generation 0 next)."""
    problem = GripperProblem(
        config.mode,
        runner=runner,
        numerics=config.numerics,
        task=config.task,
        robust=config.robust,
        stiffness_base=config.algorithm.stiffness_base,
        defer_unique=config.algorithm.unique_check == "survivors",
    )
    algorithm = make_algorithm(config.algorithm)
    algorithm.setup(problem, termination=("n_gen", config.n_gen), seed=config.seed, verbose=False)
    return algorithm


def extend(out_dir: str | Path, n_gen: int) -> Path:
    """Sets the run in ``out_dir`` (finished or not) to ``n_gen`` generations, at least its
    own; :func:`resume` then continues it to ``n_gen``, ending identical to a run asked for
    ``n_gen`` from the start. Raises :class:`ConfigError`."""
    out = Path(out_dir)
    info = store.open_run(out)
    _check_int("n_gen", n_gen, 1)
    if n_gen < info.n_gen:
        raise ConfigError(
            f"n_gen = {n_gen} is not allowed for the run '{out}'; it must be at least its "
            f"n_gen = {info.n_gen} (a run can be extended, not shortened)",
            setting="n_gen",
        )
    if n_gen == info.n_gen:
        return out
    if info.generations_done > info.n_gen:
        raise ConfigError(
            f"n_gen = {n_gen} is not allowed for the run '{out}': its polish has started (after "
            f"generation {info.n_gen - 1}); allowed: extend a run before its polish starts",
            setting="n_gen",
        )
    cfg = store.read_config(out)
    store.write_config(out, {**cfg, "n_gen": n_gen})
    st = info.status or store.Status()
    store.write_status(
        out,
        _status(
            config_from_run(out), info.generations_done, False, float(st.elapsed_s or 0.0), int(st.evaluations or 0)
        ),
    )
    store.log_event(out, f"extended from {info.n_gen} to {n_gen} generations")
    return out


def resume(out_dir: str | Path, *, runner, progress: bool = True, trust_pickle: bool = False) -> Path:
    """Continues the run in ``out_dir`` from its last complete generation (a prepared run
    starts). A run written before checkpoints were data (checkpoint.pkl) resumes only with
    ``trust_pickle`` (unpickling runs code from the folder). Raises :class:`Interrupted` on
    Ctrl-C, :class:`~.store.RunError` for a damaged or untrusted checkpoint."""
    out = Path(out_dir)
    info = store.open_run(out)
    config = config_from_run(out)
    store.remove_stale_temporaries(out)  # left by a kill between a write and its os.replace
    cfg = store.read_config(out)
    for drift in (
        version_drift(cfg.get("versions"), what=f"the run '{out}'"),
        machine_drift(cfg.get("machine"), what=f"the run '{out}'"),
    ):
        if drift and not info.finished:
            store.log_event(out, f"warning: {drift}")
            print(f"warning: {drift}", file=sys.stderr, flush=True)
    if info.finished:
        store.log_event(out, "resume asked for a finished run: nothing to do")
        return out
    state = store.read_checkpoint(out, trust_pickle=trust_pickle)
    name = getattr(runner, "name", runner)
    # polish steps stored after the generations (replayed from their evaluations, polish.py); the
    # checkpoint stays the last generation's, the run time and evaluations are then the status's
    polish_done = max(0, info.generations_done - config.n_gen)
    st = info.status or store.Status()
    if state is None and info.generations_done > 0:  # deleted or never written: rebuild it from the Parquet files
        try:
            algorithm, evaluations = _replay(out, config, min(info.generations_done, config.n_gen))
        except _NoReplay as e:
            event = f"resumed with no checkpoint, and {e}: starting again from generation 0"
        else:
            algorithm.problem.runner = runner
            store.log_event(
                out,
                f"resumed after generation {info.generations_done} of {config.n_gen} with no "
                f"checkpoint: its state rebuilt from the Parquet files (runner {name})",
            )
            if polish_done:
                evaluations = int(st.evaluations or 0)
            return _loop(
                out,
                config,
                algorithm,
                start=min(info.generations_done, config.n_gen),
                elapsed=float(st.elapsed_s or 0.0),
                evaluations=evaluations,
                progress=progress,
                polish_done=polish_done,
            )
        return _start_and_loop(out, config, runner, progress=progress, event=event)
    if state is None:
        event = "started" if info.status is None else "resumed with no checkpoint: starting again from generation 0"
        return _start_and_loop(out, config, runner, progress=progress, event=event)
    algorithm = _algorithm(config, runner)  # made from config.toml: the checkpoint holds data only
    rows = store.population_rows(out, int(state["generation"]))
    try:
        restore(algorithm, state, rows)
    except CheckpointError as e:
        raise store.RunError(f"the checkpoint '{out / store.CHECKPOINT}' does not fit the run: {e}") from None
    X = np.array([[r[p.name] for p in parameters(config.mode, config.task)] for r in rows], dtype=float)
    if not np.array_equal(
        X, full_vector(algorithm.problem.design_vector(algorithm.pop.get("X")), config.mode, config.task)
    ):
        raise store.RunError(
            f"the checkpoint '{out / store.CHECKPOINT}' does not fit the run: its population's "
            f"designs are not those of {store.gen_file(out, 'population', int(state['generation']))}"
        )
    done = int(state["generation"]) + 1
    where = (
        f"generation {done} of {config.n_gen}"
        if not polish_done
        else f"polish step {polish_done} of {polish_steps(config)} (generation {info.generations_done} of "
        f"{total_generations(config)})"
    )
    store.log_event(out, f"resumed after {where} (runner {name})")
    if polish_done:  # the polish's steps come after the checkpoint: the run time and evaluations are the status's
        state = {
            **state,
            "elapsed_s": float(st.elapsed_s or 0.0),
            "evaluations": int(st.evaluations or 0),
        }
    return _loop(
        out,
        config,
        algorithm,
        start=done,
        elapsed=float(state["elapsed_s"]),
        polish_done=polish_done,
        evaluations=int(state["evaluations"]),
        progress=progress,
    )


class _NoReplay(Exception):
    """The Parquet files do not give back the run's state (the message says why)."""


class _StoredRows:
    """A runner that evaluates nothing: the rows of ``evaluations/gen_g.parquet``, after checking
    that they are of the very designs asked for."""

    name = "stored rows"

    def __init__(self, out: Path, config: RunConfig):
        self.out, self.config = out, config

    def evaluate(self, vectors, mode, *, generation=-1, **kw) -> list[dict]:
        try:
            rows = store.gen_rows(self.out, "evaluations", generation)
        except store.RunError as e:
            raise _NoReplay(str(e)) from None
        names = [p.name for p in parameters(self.config.mode, self.config.task)]
        X = np.array([[r[n] for n in names] for r in rows], dtype=float).reshape(len(rows), len(names))
        if not np.array_equal(X, np.asarray(vectors, dtype=float)):
            raise _NoReplay(
                f"the designs of {store.gen_file(self.out, 'evaluations', generation)} are not those "
                f"the search asks for again"
            )
        if kw.get("defer_unique"):  # each row as the survival first saw it, its stored checks to come
            return [as_evaluated(r, numerics=self.config.numerics, task=self.config.task) for r in rows]
        return rows

    def check(self, rows, *, generation=-1, **kw) -> list[dict]:
        """The stored rows of the checks the run made (as_evaluated kept them)."""
        out = []
        for r in rows:
            stored = r[PENDING][1]
            if not stored[CHECKED]:
                raise _NoReplay(f"generation {generation} asks again for a check the run never made")
            out.append(stored)
        return out


def _replay(out: Path, config: RunConfig, done: int):
    """The algorithm after generation ``done - 1`` and the evaluations so far, rebuilt without a
    checkpoint: the search run again from its seed over generations 0..done-1, each generation's
    evaluations read from evaluations/ instead of simulated. Identical to the run's state when
    every generation asks for exactly the stored designs and the last population is
    population/'s; else :class:`_NoReplay`."""
    np.random.seed(config.seed)
    algorithm = _algorithm(config, _StoredRows(out, config))
    if hasattr(algorithm.survival, "eps0"):  # the epsilon schedule of the run's first length
        algorithm.survival.n_gen = store.started_n_gen(out, config.n_gen)
    problem, evaluations = algorithm.problem, 0
    for gen in range(done):
        infills = algorithm.ask()
        algorithm.evaluator.eval(problem, infills, generation=gen)  # each member gets its row
        algorithm.tell(infills=infills)
        evaluations += len(infills)
    try:
        kept = store.population_rows(out, done - 1)
    except store.RunError as e:
        raise _NoReplay(str(e)) from None
    names = [p.name for p in parameters(config.mode, config.task)]
    if [[r[n] for n in names] for r in kept] != [[ind.get("row")[n] for n in names] for ind in algorithm.pop]:
        raise _NoReplay(f"the search's population is not that of {store.gen_file(out, 'population', done - 1)}")
    return algorithm, evaluations


def _status(config: RunConfig, done: int, finished: bool, elapsed: float, evaluations: int) -> store.Status:
    return store.Status(
        mode=config.mode,
        generations_done=done,
        n_gen=total_generations(config),
        pop_size=config.pop_size,
        finished=finished,
        elapsed_s=round(elapsed, 3),
        evaluations=evaluations,
    )


def total_generations(config: RunConfig) -> int:
    """The batches a run stores: its ``n_gen`` NSGA-II generations and, after them, the polish's
    steps (generations ``n_gen``, ``n_gen + 1``, ...; polish.py); ``n_gen`` with the polish off."""
    return config.n_gen + polish_steps(config)


def polish_steps(config: RunConfig) -> int:
    """The polish's steps (0: off): its evaluations in whole CMA-ES iterations (polish.steps)."""
    return polish.steps(config.algorithm, int(free_mask(config.mode, config.task).sum()))


def _loop(
    out: Path,
    config: RunConfig,
    algorithm,
    *,
    start: int,
    elapsed: float,
    evaluations: int,
    progress: bool,
    polish_done: int = 0,
) -> Path:
    """The NSGA-II generations from ``start``, then the polish's steps (``polish_done`` of them
    stored already: they are replayed, not evaluated), then the Pareto files."""
    problem: GripperProblem = algorithm.problem
    runner = problem.runner
    if hasattr(runner, "log") and getattr(runner, "log", None) is None:
        setattr(runner, "log", lambda msg: store.log_event(out, msg))
    gen_times: list[float] = []
    done = start  # generations complete on disk (checkpoint written)
    saved = (elapsed, evaluations)  # their run time and evaluations
    total = total_generations(config)
    try:
        # Each batch is sent to the workers as soon as it is known (problem.prefetch), before the
        # last one is written: the next generation's once this one's survival is done, the polish's
        # next step once CMA-ES has been told this one's. The files are the same; the workers do
        # not wait for the writes. A generation's time runs from its evaluation to its checkpoint.
        infills = None
        t0 = time.perf_counter()
        for gen in range(start, config.n_gen):
            if infills is None:
                infills = algorithm.ask()
            algorithm.evaluator.eval(problem, infills, generation=gen)  # each member gets its row
            algorithm.tell(infills=infills)  # with unique_check = "survivors", it runs their checks
            rows = [ind.get("row") for ind in infills]  # as checked
            t_eval = time.perf_counter() - t0
            survivors = [ind.get("row") for ind in algorithm.pop]
            evaluations += len(rows)
            dt = time.perf_counter() - t0
            elapsed += dt
            state = capture(algorithm, generation=gen, elapsed_s=elapsed, evaluations=evaluations)
            t0 = time.perf_counter()
            infills = None
            if gen + 1 < config.n_gen:
                infills = algorithm.ask()
                problem.prefetch(infills.get("X"), generation=gen + 1)
            store.write_table_atomic(
                store.gen_file(out, "evaluations", gen),
                rows_to_table(rows, config.mode, gen, config.task, config.robust),
            )
            store.write_table_atomic(
                store.gen_file(out, "population", gen),
                rows_to_table(survivors, config.mode, gen, config.task, config.robust),
            )
            store.write_checkpoint(out, state)
            done, saved = gen + 1, (elapsed, evaluations)
            store.write_status(out, _status(config, done, False, elapsed, evaluations))
            gen_times.append(dt)
            if progress:
                _progress(gen, config, rows, survivors, t_eval, gen_times)
        if total > config.n_gen:
            done = config.n_gen + polish_done
            search = _start_polish(out, config, algorithm, polish_done)
            X: np.ndarray | None = search.ask()
            t0 = time.perf_counter()
            for gen in range(done, total):
                assert X is not None  # a step asks for the next batch but at the last one
                rows, X = _polish_step(algorithm, search, config, gen, X, ahead=gen + 1 < total)
                t_eval = time.perf_counter() - t0
                survivors = [ind.get("row") for ind in algorithm.pop]
                evaluations += len(rows)
                store.write_table_atomic(
                    store.gen_file(out, "evaluations", gen),
                    rows_to_table(rows, config.mode, gen, config.task, config.robust),
                )
                store.write_table_atomic(
                    store.gen_file(out, "population", gen),
                    rows_to_table(survivors, config.mode, gen, config.task, config.robust),
                )
                dt = time.perf_counter() - t0
                t0 = time.perf_counter()
                elapsed += dt
                saved, done = (elapsed, evaluations), gen + 1
                store.write_status(out, _status(config, done, False, elapsed, evaluations))
                gen_times.append(dt)
                if progress:
                    _progress(gen, config, rows, survivors, t_eval, gen_times, sigma=search.sigma)
        finish(out, config, [ind.get("row") for ind in algorithm.pop])
        store.write_status(out, _status(config, total, True, elapsed, evaluations))
    except KeyboardInterrupt:
        # The generation in progress is dropped, as after kill -9; the status is made to agree
        # with the checkpoint (a Ctrl-C may land between the two writes).
        store.write_status(out, _status(config, done, False, *saved))
        store.log_event(out, f"{interrupted_message(out, done, total)} (SIGINT)")
        raise Interrupted(out, done, total) from None
    store.log_event(out, f"finished: {evaluations} evaluations, {elapsed:.1f} s")
    return out


def _start_polish(out: Path, config: RunConfig, algorithm, polish_done: int) -> polish.CmaPolish:
    """The polish's CMA-ES, started at the rule's pick of the last NSGA-II population (with no
    feasible member: the least violation, so that it searches for feasibility first), with the
    ``polish_done`` stored steps replayed: their evaluations read back (each batch checked to be
    the designs asked for) and the population checked against the stored one. The checkpoint
    stays the last generation's: the polish needs no state on disk but its evaluations."""
    problem: GripperProblem = algorithm.problem
    rows = [ind.get("row") for ind in algorithm.pop]
    found = polish.start_row(rows, config.task)
    if found is None:
        cv = np.array([float(r["cv"]) if math.isfinite(float(r["cv"])) else math.inf for r in rows])
        found = (int(np.argmin(cv)), False)
    i, by_rule = found
    n_steps = polish_steps(config)
    search = polish.CmaPolish(
        x0=algorithm.pop[i].X,
        row0=rows[i],
        xl=problem.xl,
        xu=problem.xu,
        settings=config.algorithm,
        seed=config.seed,
        n_steps=n_steps,
        task=config.task,
        by_rule=by_rule,
    )
    if polish_done == 0:
        store.log_event(
            out,
            f"polish: CMA-ES from member {i} of generation {config.n_gen - 1} (fitness "
            f"{search.best_fitness:.4g}), {n_steps} steps of {search.popsize}, sigma "
            f"{config.algorithm.polish_sigma:g}, {config.algorithm.polish_restarts} restarts",
        )
        return search
    runner = problem.runner
    problem.runner = _StoredRows(out, config)
    try:
        for gen in range(config.n_gen, config.n_gen + polish_done):
            _polish_step(algorithm, search, config, gen, search.ask(), ahead=False)
        kept = store.population_rows(out, config.n_gen + polish_done - 1)
    except (_NoReplay, store.RunError) as e:
        raise store.RunError(f"the polish of the run '{out}' cannot be resumed: {e}") from None
    finally:
        problem.runner = runner
    names = [p.name for p in parameters(config.mode, config.task)]
    if [[r[n] for n in names] for r in kept] != [[ind.get("row")[n] for n in names] for ind in algorithm.pop]:
        raise store.RunError(
            f"the polish of the run '{out}' cannot be resumed: its population is not that of "
            f"{store.gen_file(out, 'population', config.n_gen + polish_done - 1)}"
        )
    return search


def _polish_step(
    algorithm, search: polish.CmaPolish, config: RunConfig, gen: int, X: np.ndarray, *, ahead: bool
) -> tuple[list[dict], np.ndarray | None]:
    """One polish step as generation ``gen``: CMA-ES's batch ``X`` (its last ask) evaluated by the
    run's runner, told to CMA-ES, and the population chosen by the run's own survival from itself
    and the batch (with the rule's pick kept, polish.keep_best). With ``ahead``, CMA-ES's next
    batch is asked for and sent to the workers before that survival (it depends on CMA-ES alone).
    Returns the batch's rows and the next batch (None without ``ahead``)."""
    from pymoo.core.population import Population

    problem: GripperProblem = algorithm.problem
    infills = Population.new(X=X)
    algorithm.evaluator.eval(problem, infills, generation=gen)  # each member gets its row
    search.tell([ind.get("row") for ind in infills])
    X_next = None
    if ahead:
        X_next = search.ask()
        problem.prefetch(X_next, generation=gen + 1)
    merged = Population.merge(algorithm.pop, infills)
    survivors = algorithm.survival.do(
        problem, merged, n_survive=config.pop_size, algorithm=algorithm, random_state=algorithm.random_state
    )
    while True:  # the pick kept must be checked too (unique_check = "survivors"): check it, pick again if it fails
        found = polish.start_row([ind.get("row") for ind in merged], config.task)
        if found is None or not pending(merged[found[0]]) or not problem.check_members([merged[found[0]]]):
            break
    algorithm.pop = polish.keep_best(survivors, merged, config.task)
    return [ind.get("row") for ind in infills], X_next  # the rows as checked


def _progress(gen, config, rows, survivors, t_eval, gen_times, sigma: float | None = None) -> None:
    """One progress line per stored batch: "gen g/n_gen" for NSGA-II's, "polish k/steps" (with
    CMA-ES's step size) for the polish's."""
    step = (
        f"gen {gen + 1}/{config.n_gen}"
        if gen < config.n_gen
        else f"polish {gen - config.n_gen + 1}/{polish_steps(config)}"
    )
    extra = "" if sigma is None else f"  sigma {sigma:.3g}"
    line = (
        f"[{config.mode}] {step}  {len(rows) / max(t_eval, 1e-9):.0f} designs/s  "
        f"{progress_state(survivors, config.task)}{extra}  left {_left(gen, config, gen_times)}"
    )
    progress_line(line)  # one write, newline included (console.py)


def progress_state(survivors: list[dict], task: Task) -> str:
    """What the search has reached, for the progress line: the feasible share and the best by the
    paper's rule; while no member meets the rule, the least f1 + f2 of the feasible members marked
    as the fallback; while none is feasible, the mean constraint violation (which must fall)."""
    feas = np.array([r["feasible"] for r in survivors], dtype=bool)
    F = np.array([[r[o] for o in task.objective_names] for r in survivors], dtype=float)
    found = best_row(F, feas, fallback=True, task=task)
    limits, total = rule_text(task)
    share = f"feasible {feas.mean() * 100:.0f}%"
    if found is None:
        cv = np.array([float(r["cv"]) for r in survivors], dtype=float)
        cv = cv[np.isfinite(cv)]
        return f"{share}  mean violation {cv.mean():.3g}" if cv.size else f"{share}  no member simulated"
    value = f"{force_sum(F[found[0]], task)[0]:.2f} N"
    return f"{share}  best {total} {value}" + ("" if found[1] else f" (fallback: none has {limits})")


def _left(gen, config, gen_times) -> str:
    """The time left: the designs still to evaluate (pop_size in each generation, the polish's step
    size in each of its steps) at the last five batches' time per design, so that a polish of small
    steps after the generations is not counted at a generation's time per step."""
    step = polish.popsize(config.algorithm, int(free_mask(config.mode, config.task).sum()))

    def designs(a: int, b: int) -> int:  # in batches a..b-1
        return max(0, min(b, config.n_gen) - a) * config.pop_size + max(0, b - max(a, config.n_gen)) * step

    recent = gen_times[-5:]
    per_design = sum(recent) / max(1, designs(gen + 1 - len(recent), gen + 1))
    return _hms(designs(gen + 1, total_generations(config)) * per_design)


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600:d}:{s % 3600 // 60:02d}:{s % 60:02d}"


def pareto_rows(
    rows: list[dict], mode: str, task: Task | None = None, robust: RobustSetting | None = None
) -> list[dict]:
    """The non-dominated feasible rows (finite objectives; the robust option's objective too, if
    on), duplicate designs dropped."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    fs = objective_columns(task, robust)
    cand = [r for r in rows if r["feasible"] and all(math.isfinite(r[f]) for f in fs)]
    if not cand:
        return []
    F = np.array([[r[f] for f in fs] for r in cand])
    front = NonDominatedSorting().do(F, only_non_dominated_front=True)
    names = [p.name for p in parameters(mode, task)]
    seen, out = set(), []
    for i in sorted(int(k) for k in front):
        key = tuple(cand[i][n] for n in names)
        if key not in seen:
            seen.add(key)
            out.append(cand[i])
    return out


PARETO_INDEX = store.PARETO_INDEX  # (the store owns the run folder's names)


def pareto_index_csv(prows: list[dict], objectives: tuple[str, ...], force_objectives: tuple[str, ...]) -> str:
    """The Pareto set's index: one line per ``design_NNN.json`` with its objectives and the sum of its
    F_A objectives (the paper's f1 + f2), in file order."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["file", *objectives, "+".join(force_objectives) or "F_A_sum"])
    for k, r in enumerate(prows):
        w.writerow(
            [
                f"design_{k:03d}.json",
                *(repr(float(r[f])) for f in objectives),
                repr(float(sum(float(r[f]) for f in force_objectives))),
            ]
        )
    return buf.getvalue()


def finish(out: Path, config: RunConfig, final_rows: list[dict]) -> None:
    """The run's Pareto set from the final population: its designs, their rows and the index
    (store.write_pareto writes the files)."""
    prows = pareto_rows(final_rows, config.mode, config.task, config.robust)
    names = [p.name for p in parameters(config.mode, config.task)]
    designs = [design_from_dict({"mode": config.mode, **{n: r[n] for n in names}}, task=config.task) for r in prows]
    store.write_pareto(
        out,
        designs,
        rows_to_table(prows, config.mode, total_generations(config) - 1, config.task, config.robust),
        pareto_index_csv(prows, objective_columns(config.task, config.robust), config.task.objectives_of("F_A")),
    )
