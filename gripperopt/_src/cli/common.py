"""What the commands share: the user's-mistake error, the early stop, the design and output
file arguments, the run settings' flags of optimize and study (each declared once), the runner
flags, and naming the flag a bad setting came from."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import Any, Iterator, Mapping, Optional

from ..errors import GripperoptError
from ..opt.algorithm_settings import PRESETS, preset_help
from ..sim.design_space import Design, load_design
from ..sim.presets import preset, preset_names
from ..sim.shapes import describe_sizes
from ..sim.task import Task, paper_task

DESIGN_NAME_HELP = f"a shipped design by name instead of a file: {', '.join(preset_names())}"
# The commands took a named design (and optimize and study a search preset) with --preset until
# 2026-12-22; the old name still works where a command takes one kind only, with a note.
OLD_PRESET = "--preset"


def design_argument():
    """The DESIGN.json argument of the commands that take one design (with :func:`design_name_option`)."""
    import typer

    return typer.Argument(None, metavar="DESIGN.json", help="design JSON file (paper units)")


def design_name_option():
    import typer

    return typer.Option(None, "--design-name", metavar="NAME", help=DESIGN_NAME_HELP)


def old_preset_option():
    """--preset, the old name of --design-name and --search: hidden, still accepted (:func:`renamed`)."""
    import typer

    return typer.Option(
        None,
        OLD_PRESET,
        metavar="NAME",
        hidden=True,
        help="the old name of --design-name (here) or --search (optimize, study)",
    )


def renamed(value, old_value, *, new: str, old: str = OLD_PRESET):
    """The value of an option given by its new name or by its old one (with a note on stderr)."""
    if old_value is None:
        return value
    if value is not None:
        raise UserError(
            f"both {new} '{value}' and {old} '{old_value}' were given; allowed: {new} ({old} is its old name)"
        )
    print(f"note: {old} is now {new} here; {old} still works", file=sys.stderr)
    return old_value


def object_option(
    default: str | None = None,
    allowed: str = "a grasp of the task (the paper's: box or cylinder); default: its first enveloping grasp (cylinder)",
):
    import typer

    return typer.Option(default, "--object", metavar="OBJECT", help=allowed)


def task_option():
    import typer

    return typer.Option(
        None,
        "--task",
        metavar="TASK.toml",
        help=f"the grasps to simulate (see docs/tasks.md), objects of the shapes {describe_sizes()}; "
        "default: the paper's box and cylinder",
    )


def resolve_task(path: Optional[Path]) -> Task:
    """The task that --task names (a TOML file), or the paper's (``task.resolve_task``, with the flag
    named in its error)."""
    from ..sim.task import resolve_task as _resolve

    try:
        return _resolve(path)
    except GripperoptError as e:
        e.flag = e.flag or "--task"
        raise


def json_option(instead_of: str = "the table"):
    """--json (evaluate, bench, robustness, pick): one JSON object on stdout."""
    import typer

    return typer.Option(False, "--json", help=f"print one JSON object instead of {instead_of}")


def closing_option(*, both: bool = False, default: str | None = None):
    """--closing (evaluate, bench): the closing speed (numerics.CLOSINGS; evaluate also "both")."""
    import typer

    from ..sim.numerics import CLOSINGS

    names = (*CLOSINGS, "both") if both else CLOSINGS
    note = ", each grasp compared; default: the run's, else fast" if both else ""
    return typer.Option(
        default,
        "--closing",
        metavar="|".join(names),
        help=f"how the tension reaches F_A (docs/model.md, 'The loading path'): {', '.join(names)}{note}",
    )


def check_closing(value: str | None, *, both: bool = False) -> None:
    """A --closing value, checked: one line naming the allowed ones."""
    from ..sim.numerics import CLOSINGS

    names = (*CLOSINGS, "both") if both else CLOSINGS
    if value is not None and value not in names:
        raise UserError(f"--closing '{value}' is not known; allowed: {', '.join(names)}")


def no_render_option(what: str):
    """--no-render (study, report, explore): ``what`` says which renderings are skipped."""
    import typer

    return typer.Option(False, "--no-render", help=f"skip {what}")


def run_option():
    import typer

    return typer.Option(
        None,
        "--run",
        metavar="RUN_DIR",
        help="simulate under a stored run's physics and task (its config.toml and task.toml), "
        "e.g. for a design of its pareto/ folder",
    )


def resolve_run(run_dir: Optional[Path], task_file: Optional[Path]) -> tuple[Task, dict | None]:
    """The task and the [physics] table to simulate with: a run's (``--run``), or the task of
    ``--task`` (default the paper's) with the default physics (None)."""
    if run_dir is None:
        return resolve_task(task_file), None
    if task_file is not None:
        raise UserError("give --task or --run, not both (a run carries its own task)")
    from ..opt.store import open_run

    try:
        info = open_run(run_dir)
    except GripperoptError as e:
        e.flag = e.flag or "--run"
        raise
    physics = info.config.get("physics")
    return info.task, dict(physics) if isinstance(physics, dict) else None


def check_object(obj: Optional[str], task: Task | None = None, *, all_allowed: bool = False) -> tuple[str, ...]:
    """The grasps of ``task`` that --object names (``all``: every one, where allowed; None: all
    where allowed, else the first enveloping grasp)."""
    task = task or paper_task()
    names = task.names
    if obj is None:
        if all_allowed:
            return names
        shown = [g.name for g in task.grasps if g.grasp_type.headline]  # the enveloping grasps
        return ((shown or list(names))[0],)
    allowed = (*names, "all") if all_allowed else names
    if obj not in allowed:
        raise UserError(f"--object '{obj}' is not known; available: {', '.join(allowed)}")
    return tuple(names) if obj == "all" else (obj,)


def write_out(out: Path, write) -> None:
    """Calls ``write(out)``; a file that cannot be written is a user's mistake about -o/--out."""
    try:
        write(out)
    except OSError as e:
        raise UserError(f"-o/--out '{out}' cannot be written: {e.strerror or e}") from None


class UserError(GripperoptError):
    """A mistake on the command line itself: printed as one line, exit code 2."""


class Stopped(Exception):
    """A command that ends early, not by a mistake (Ctrl-C: exit 130): one line on stderr."""

    def __init__(self, line: str, code: int):
        super().__init__(line)
        self.code = code


@contextlib.contextmanager
def flags(setting_flags: Mapping[str, str]) -> Iterator[None]:
    """Names the command-line flag of a bad setting: a :class:`GripperoptError` about a
    setting in ``setting_flags`` (setting -> flag) gets that flag; it then goes on to ``main``."""
    try:
        yield
    except GripperoptError as e:
        if e.flag is None and e.setting is not None and e.setting in setting_flags:
            e.flag = setting_flags[e.setting]
        raise


def check_out_file(path: Path, flag: str = "-o/--out") -> Path:
    """``path`` is a file that can be written: its folder exists and it is not a folder itself."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{flag} '{path}' is a folder; allowed: a file name (in an existing folder)")
    parent = path.parent
    if not parent.is_dir():
        raise UserError(f"{flag} '{path}': the folder '{parent}' does not exist; allowed: a file in an existing folder")
    return path


def writable_dir(path: Path, flag: str = "--out") -> Path:
    """``path`` is a folder this process can write into; it is created (with its parents) when
    missing. Anything else (a path through a file, /proc, a read-only place) is a user's mistake
    about ``flag``: one line."""
    import tempfile

    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise UserError(
            f"{flag} '{path}' cannot be used as a folder: {e.strerror or e}; allowed: a folder you can create and write"
        ) from None
    return path


def resolve_design(
    design: Optional[Path], name: Optional[str], task: Task | None = None, *, old_name: Optional[str] = None
) -> Design:
    """The design named on the command line: a JSON file or a shipped design's name (--design-name,
    or its old name --preset), not both; a variable design must have the stiffness sets of ``task``
    (default the paper's)."""
    from ..sim.evaluate import check_design_for_task

    name = renamed(name, old_name, new="--design-name")
    if design is not None and name is not None:
        raise UserError(f"both DESIGN.json ('{design}') and --design-name '{name}' were given; allowed: one of them")
    if design is None and name is None:
        raise UserError(f"give a DESIGN.json or --design-name NAME (one of: {', '.join(preset_names())})")
    if name is not None:
        d = preset(name)
    else:
        assert design is not None  # one of the two, checked above
        d = load_design(design, task=task)
    check_design_for_task(d, task or paper_task())
    return d


# --------------------------------------------------------------------------------------
# the run settings of optimize and study: each flag declared once, here
# --------------------------------------------------------------------------------------

# the flags of the run settings (the messages of a bad setting name them)
SETTING_FLAGS = {
    "pop_size": "--pop",
    "n_gen": "--gens",
    "seed": "--seed",
    "preset": "--search",
    "robustness.samples": "--robust-samples",
    "polish_evaluations": "--polish",
}


def search_option():
    """--search NAME (optimize and study): the algorithm preset, its operators and budget."""
    import typer

    return typer.Option(None, "--search", metavar="NAME", help=preset_help())


def polish_option():
    """--polish N (optimize and study): the local polish after the generations (polish_evaluations)."""
    import typer

    on = ", ".join(f"{name} {s.polish_evaluations}" for name, s in PRESETS.items() if s.polish_evaluations)
    return typer.Option(
        None,
        "--polish",
        metavar="N",
        help="after the generations, polish the best f1 + f2 with N evaluations of CMA-ES "
        "(docs/optimisation.md; a run file's [algorithm] sets polish_sigma, polish_popsize, "
        f"polish_restarts); default: the preset's ({on}; the others 0: off)",
    )


def _flag_wins(file_table, key: str, value):
    """A run file's table with a flag's value for ``key`` winning (None: the flag not given)."""
    return file_table if value is None else {**(file_table or {}), key: value}


def algorithm_table(file_table, polish: Optional[int]):
    """The [algorithm] table of a run: the run file's, with --polish winning."""
    return _flag_wins(file_table, "polish_evaluations", polish)


def robust_samples_option():
    """--robust-samples K (optimize and study): the robust-design option (docs/tasks.md)."""
    import typer

    return typer.Option(
        None,
        "--robust-samples",
        metavar="K",
        help="robust designs: evaluate each nominally feasible design under K seeded perturbations "
        "and require a feasible share >= 0.5 (a run file's [robustness] table can make it an "
        "objective and sets min_share and the perturbation sizes; "
        "0: off, the default)",
    )


def robustness_table(file_table, samples: Optional[int]):
    """The [robustness] table of a run: the run file's, with --robust-samples winning."""
    return _flag_wins(file_table, "samples", samples)


def physics_option():
    """--physics KEY=VALUE (optimize and study, repeatable): one [physics] setting (numerics.RUN_SETTINGS)."""
    import typer

    from ..sim.numerics import RUN_SETTINGS

    return typer.Option(
        None,
        "--physics",
        metavar="KEY=VALUE",
        help="a [physics] setting, repeatable, as in a run file (e.g. object_weight=0.196, closing=slow); "
        f'keys: {", ".join(RUN_SETTINGS)} (docs/model.md, "Physics options"); default: the model\'s',
    )


def physics_table(file_table: Optional[Mapping[str, Any]], values: Optional[list[str]]) -> Optional[dict[str, Any]]:
    """A run file's [physics] table with each --physics KEY=VALUE over it; a VALUE reads as TOML (a
    number, true / false, inf), else as a string. Each setting is checked by make_config."""
    import tomllib

    if not values:
        return None if file_table is None else dict(file_table)
    out = dict(file_table or {})
    for text in values:
        key, sep, raw = text.partition("=")
        key, raw = key.strip(), raw.strip()
        if not sep or not key or not raw:
            raise UserError(f"--physics '{text}' is not KEY=VALUE (e.g. object_weight=0.196)")
        try:
            out[key] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = raw
    return out


def physics_flags(values: Optional[list[str]]) -> dict[str, str]:
    """SETTING_FLAGS with every key given by --physics named as that flag."""
    return {**SETTING_FLAGS, **{v.partition("=")[0].strip(): "--physics" for v in values or ()}}


def buildable_option():
    """--buildable (optimize and study): only designs that can be built as simulated (docs/fabrication.md)."""
    import typer

    return typer.Option(
        False,
        "--buildable",
        help="only designs that can be built as simulated: no printed part reaches into a grasped "
        "object at the settled grasps, and every joint's stiffness is a catalogue spring that "
        "fits it (two constraints; a run file's [fabrication] table sets pin, clearance, wall "
        "and tendon; docs/fabrication.md)",
    )


def fabrication_table(file_table, buildable: Optional[bool]):
    """The [fabrication] table of a run: the run file's, with --buildable winning (absent: not given)."""
    return _flag_wins(file_table, "buildable", True if buildable else None)


def pop_option():
    """--pop N (optimize and study): the population size."""
    import typer

    return typer.Option(None, "--pop", metavar="N", help="population size (>= 4); default: the preset's")


def gens_option(note: str = ""):
    """--gens N (optimize and study): the generations; ``note``: what else it does in a command."""
    import typer

    return typer.Option(
        None,
        "--gens",
        metavar="N",
        help="generations (>= 1; generation 0 is the initial population); default: the preset's" + note,
    )


def seed_option(default: int | None = None, note: str = "default: 1"):
    """--seed N (optimize and study); ``note`` says what happens without it."""
    import typer

    return typer.Option(default, "--seed", metavar="N", help=f"random seed (>= 0); {note}")


def workers_option():
    """--workers N (optimize and study; :func:`runner_spec`)."""
    import typer

    return typer.Option(None, "--workers", metavar="N", help="local worker processes (>= 1); default: one per core")


def scheduler_option():
    """--scheduler ADDRESS (optimize and study; :func:`runner_spec`)."""
    import typer

    return typer.Option(
        None, "--scheduler", metavar="ADDRESS", help="Dask scheduler tcp://HOST:PORT instead of local workers"
    )


def quiet_option():
    """--quiet (optimize and study): no progress lines."""
    import typer

    return typer.Option(False, "--quiet", help="no progress lines")


def runner_spec(workers: Optional[int], scheduler: Optional[str]) -> str:
    """The runner that --workers / --scheduler ask for ("serial", "local:N", "dask:ADDRESS")."""
    if workers is not None and scheduler is not None:
        raise UserError("give --workers N or --scheduler tcp://HOST:PORT, not both")
    if scheduler is not None:
        if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
            raise UserError(f"--scheduler = '{scheduler}' is not an address; allowed: tcp://HOST:PORT")
        return f"dask:{scheduler}"
    if workers is not None and workers < 1:
        raise UserError(f"--workers = {workers} is not allowed; it must be at least 1")
    n = workers if workers is not None else (os.cpu_count() or 1)
    return "serial" if n == 1 else f"local:{n}"


def _make_runner(spec: str, out: Path):
    from ..opt import store
    from ..opt.runners import make_runner

    try:
        return make_runner(spec, log=lambda m: store.log_event(out, m))
    except OSError as e:
        raise UserError(f"--scheduler '{spec[5:]}' cannot be reached: {e}") from None


def run_or_resume(folder: Path, spec: str, quiet: bool, *, resume_command: str, trust_pickle: bool = False) -> None:
    """Runs (a prepared run) or resumes the run in ``folder``; Ctrl-C becomes one line, exit 130.
    ``trust_pickle``: an older run's pickled checkpoint may be read (``optimize --trust-pickle``)."""
    from ..opt.optimize import Interrupted, interrupted_message, resume
    from ..opt.runners import WorkersLost

    try:
        with _make_runner(spec, folder) as runner:  # on Ctrl-C the runner stops its workers at once
            resume(folder, runner=runner, progress=not quiet, trust_pickle=trust_pickle)
    except Interrupted as e:
        raise Stopped(interrupted_message(e.run, e.done, e.n_gen, resume_command), 130) from None
    except WorkersLost as e:  # not the user's mistake: exit 1, one line, how to go on
        raise Stopped(f"error: {e}; every complete generation is kept; resume with: {resume_command}", 1) from None
