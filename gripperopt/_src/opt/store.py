"""The run store: one folder per optimisation run.

::

    RUN/
      config.toml                  resolved settings, runner, package versions, created time
      task.toml                    the grasps of the study (sim/task.py); none: the paper's
      status.json                  {"mode", "generations_done", "n_gen", "pop_size", "finished",
                                    "elapsed_s", "evaluations", "updated"}
      evaluations/gen_00000.parquet  every design evaluated in that generation (0 = initial); with
                                   the polish on (polish.py), its steps follow as generations
                                   n_gen, n_gen + 1, ... (status.json's n_gen counts them too)
      population/gen_00000.parquet   the population surviving that generation (after a polish
                                   step: the survival over the population and the step's designs)
      checkpoint.npz               the search's state after the last complete generation, as data
                                   (checkpoint.py): one array per population field (X, F, G, H,
                                   CV, rank, crowding, birth generation), numpy's global state,
                                   and "meta", a JSON string: format, generation, elapsed_s,
                                   evaluations, pymoo's n_iter and n_eval, the Generator's
                                   bit_generator.state, the epsilon survival's eps0 and n_gen;
                                   the members' rows are population/ of that generation
      checkpoint.pkl               a run from before 2026-12-17: the pickled algorithm, read only
                                   with trust (optimize --resume --trust-pickle), removed once
                                   the run has written checkpoint.npz
      pareto/design_000.json ...   final non-dominated feasible designs (design JSON)
      pareto/pareto.parquet        the same designs with all columns
      log.txt                      events: started, resumed, worker died, finished

Generations are numbered from 0 (generation 0 is the random initial population; its files
are ``gen_00000``). "Generations done" counts the complete ones: after generation g it is
g + 1, and it is what status.json (``generations_done``), ``gripperopt runs``, the report,
the progress line ("gen 3/10") and the messages ("interrupted after generation 3 of 10")
all say; :func:`generations_done` is the one definition. Status files written before
``generations_done`` existed hold the index ``generation`` of the last complete one.

Every file is written atomically (a temporary file in the same folder, then
``os.replace``), in the order Parquet -> checkpoint -> status, so a run killed at any
moment leaves complete files only, and the checkpoint never refers to a generation
whose Parquet files are missing. A Parquet file of a generation later than the
checkpoint (killed between the two) is simply written again on resume. The checkpoint is
read with ``allow_pickle=False``: opening a run folder runs none of its maker's code; a damaged
one is a :class:`RunError` (one line). A run without a checkpoint resumes by rebuilding its
state from evaluations/ and population/ (optimize.py's ``_replay``), so the checkpoint saves
the time of running the search again, not the run.

Parquet columns (one row per design): the result record, :mod:`.record` (its
:func:`~.record.schema`). Objective values are as evaluated (NaN kept); the penalties pymoo
sees are not stored.

Reading needs pyarrow only (no pandas).
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import GripperoptError
from ..sim.design_space import MODES
from ..sim.task import Task, load_task, paper_task
from .checkpoint import FORMAT as CHECKPOINT_FORMAT
from .record import schema

CONFIG = "config.toml"
TASK = "task.toml"
STATUS = "status.json"
CHECKPOINT = "checkpoint.npz"
PICKLED_CHECKPOINT = "checkpoint.pkl"  # written before 2026-12-17; read only with trust
LOG = "log.txt"


class RunError(GripperoptError, ValueError):
    """A folder that is not a readable run folder (one-line message)."""


Columns = dict[str, np.ndarray]  # column name -> array of shape (n_members,)


# --------------------------------------------------------------------------------------
# atomic writes
# --------------------------------------------------------------------------------------


def _atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_bytes_atomic(path: Path, data: bytes) -> None:
    _atomic(Path(path), lambda tmp: Path(tmp).write_bytes(data))


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode())


def write_table_atomic(path: Path, table: pa.Table) -> None:
    _atomic(Path(path), lambda tmp: pq.write_table(table, tmp))


PARETO = "pareto"  # the run's Pareto folder
PARETO_INDEX = "index.csv"  # pareto/index.csv: which design_NNN.json holds which objectives


def write_pareto(run: Path, designs: list, table: pa.Table, index_csv: str) -> None:
    """Replaces the run's Pareto set: ``pareto/design_NNN.json`` (one per design, in order; each
    written atomically, the old ones removed first), ``pareto/pareto.parquet`` (``table``) and
    ``pareto/index.csv`` (``index_csv``). ``designs`` are Design objects."""
    from ..sim.design_space import save_design

    pdir = Path(run) / PARETO
    pdir.mkdir(exist_ok=True)
    for old in pdir.glob("design_*.json"):
        old.unlink()
    for k, d in enumerate(designs):
        _atomic(pdir / f"design_{k:03d}.json", lambda tmp, d=d: save_design(d, tmp))
    write_table_atomic(pdir / "pareto.parquet", table)
    write_text_atomic(pdir / PARETO_INDEX, index_csv)


def pareto_files(run: Path) -> list[Path]:
    """The run's Pareto designs' files, in order."""
    return sorted((Path(run) / PARETO).glob("design_*.json"))


def remove_stale_temporaries(run: Path) -> int:
    """Removes the temporary files a kill left between a write and its ``os.replace`` (``.NAME.*.tmp``,
    anywhere in the run folder); returns how many."""
    stale = list(Path(run).rglob(".*.tmp"))
    for f in stale:
        f.unlink()
    return len(stale)


def gen_file(run: Path, kind: str, generation: int) -> Path:
    return Path(run) / kind / f"gen_{generation:05d}.parquet"


# --------------------------------------------------------------------------------------
# run folder
# --------------------------------------------------------------------------------------


def is_run(path: Path) -> bool:
    return (Path(path) / CONFIG).is_file()


def write_config(run: Path, config: dict[str, Any]) -> None:
    import tomli_w

    write_text_atomic(Path(run) / CONFIG, tomli_w.dumps(_toml_clean(config)))


def _toml_clean(d):
    if isinstance(d, dict):
        return {k: _toml_clean(v) for k, v in d.items() if v is not None}
    return d


def write_task(run: Path, task: Task) -> None:
    write_text_atomic(Path(run) / TASK, task.to_toml())


def read_task(run: Path, config: dict[str, Any] | None = None) -> Task:
    """The run's task: its task.toml, or the paper's for a run written before tasks existed; with
    the buildable rule of its config.toml's [fabrication] table, if it has one (``config``: the
    run's config.toml as :func:`read_config` gave it, when the caller has it already)."""
    p = Path(run) / TASK
    task = load_task(p) if p.is_file() else paper_task()
    if config is None and (Path(run) / CONFIG).is_file():
        config = read_config(run)
    table = (config or {}).get("fabrication")
    if table is not None:
        from ..fab.buildable import rule_from_table

        task = dataclasses.replace(task, build=rule_from_table(table, where=f"'{Path(run) / CONFIG}' [fabrication]"))
    return task


# [algorithm] settings added on 2026-12-14, with the values every run written before them had
# (the paper's operators; eps_power, added later that day: the linear schedule; elite_share and
# stiffness_base, 2026-12-15: no elite, stiffness searched as itself; decision_crowding, 2026-12-15:
# crowding in objective space only): a run's config.toml that does not name one ran with this value.
SETTINGS_BEFORE_EPSILON = {
    "selection": "random",
    "constraint_handling": "feasibility-first",
    "eps_until": 0.5,
    "eps_power": 1.0,
    "elite_share": 0.0,
    "stiffness_base": 1.0,
    "decision_crowding": 0.0,
}


def as_written_by_a_run(cfg: dict[str, Any]) -> dict[str, Any]:
    """A run's config.toml as it ran: an [algorithm] table completed with what an older run had."""
    alg = cfg.get("algorithm")
    if isinstance(alg, dict):
        cfg = {**cfg, "algorithm": {**SETTINGS_BEFORE_EPSILON, **alg}}
    return cfg


def read_config(run: Path) -> dict[str, Any]:
    """A run's config.toml (:func:`as_written_by_a_run`)."""
    p = Path(run) / CONFIG
    try:
        return as_written_by_a_run(tomllib.loads(p.read_text()))
    except FileNotFoundError:
        raise RunError(
            f"'{run}' is not a run folder: it has no {CONFIG} "
            "(a run folder holds config.toml, status.json, population/, evaluations/)"
        ) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise RunError(f"'{p}' is not valid TOML: {e}") from None


@dataclasses.dataclass(frozen=True)
class Status:
    """status.json: how far a run got (see the module docstring for "generations done")."""

    mode: str | None = None
    generations_done: int = 0
    n_gen: int | None = None
    pop_size: int | None = None
    finished: bool = False
    elapsed_s: float | None = None
    evaluations: int | None = None
    updated: str | None = None

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Status":
        if "generations_done" in d:
            done = int(d["generations_done"])
        else:  # status files written before generations_done hold the last complete index
            done = int(d.get("generation", -1)) + 1
        return cls(
            mode=d.get("mode"),
            generations_done=done,
            n_gen=d.get("n_gen"),
            pop_size=d.get("pop_size"),
            finished=bool(d.get("finished", False)),
            elapsed_s=d.get("elapsed_s"),
            evaluations=d.get("evaluations"),
            updated=d.get("updated"),
        )


def write_status(run: Path, status: Status) -> None:
    d = {**dataclasses.asdict(status), "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    write_text_atomic(Path(run) / STATUS, json.dumps(d, indent=2) + "\n")


def read_status(run: Path) -> Status | None:
    """The run's status; None before its first status was written. Raises :class:`RunError`."""
    p = Path(run) / STATUS
    try:
        d = json.loads(p.read_text())
    except FileNotFoundError:
        return None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RunError(f"'{p}' is not valid JSON: {e}") from None
    if not isinstance(d, dict):
        raise RunError(f"'{p}' must hold a JSON object")
    return Status.from_dict(d)


def log_event(run: Path, message: str) -> None:
    """Appends a time-stamped line to log.txt (one write; lines are short)."""
    line = f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {message}\n"
    with open(Path(run) / LOG, "a") as fh:
        fh.write(line)
        fh.flush()


def write_checkpoint(run: Path, state: dict[str, Any]) -> None:
    """Writes the checkpoint (checkpoint.py's :func:`~.checkpoint.capture`) as one .npz file: its
    ``"members"`` arrays and the rest as a JSON string (``"meta"``); atomic, like every file here.
    An older run's checkpoint.pkl goes once the run has a checkpoint of its own."""
    import io

    meta = {k: v for k, v in state.items() if k != "members"}
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta, allow_nan=False)), **state["members"])
    write_bytes_atomic(Path(run) / CHECKPOINT, buf.getvalue())
    (Path(run) / PICKLED_CHECKPOINT).unlink(missing_ok=True)


_CHECKPOINT_KEYS = (
    "format",
    "generation",
    "elapsed_s",
    "evaluations",
    "n_iter",
    "n_eval",
    "random_state",
    "np_random_state",
    "survival",
    "evaluated",
)
_MEMBER_KEYS = (
    "X",
    "F",
    "G",
    "H",
    "CV",
    "rank",
    "crowding",
    "n_gen",
    "n_iter",
    "has_rank",
    "has_crowding",
    "has_n_gen",
    "has_n_iter",
    "np_random_key",
)


def read_checkpoint(run: Path, *, trust_pickle: bool = False) -> dict[str, Any] | None:
    """The run's checkpoint (as :func:`write_checkpoint` was given it); None if it has none. A run
    written before checkpoints were data has a checkpoint.pkl: read only with ``trust_pickle``
    (unpickling runs code from the folder) and turned into the same dict. Raises
    :class:`RunError` (one line) for a damaged checkpoint or an untrusted pickled one."""
    import io
    import zipfile

    p = Path(run) / CHECKPOINT
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        return _read_pickled_checkpoint(Path(run), trust_pickle)
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        state = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as e:
        raise RunError(
            f"the checkpoint '{p}' is damaged and cannot be read ({type(e).__name__}: "
            f"{str(e).splitlines()[0] if str(e) else 'no detail'}); allowed: a complete checkpoint "
            f"(delete it to rebuild the state from the Parquet files)"
        ) from None
    missing = [k for k in _CHECKPOINT_KEYS if k not in state] if isinstance(state, dict) else ["meta"]
    missing += [k for k in _MEMBER_KEYS if k not in arrays]
    if missing:
        raise RunError(
            f"the checkpoint '{p}' is damaged: it lacks {', '.join(missing)}; allowed: a complete "
            f"checkpoint (delete it to rebuild the state from the Parquet files)"
        )
    if state["format"] != CHECKPOINT_FORMAT:
        raise RunError(
            f"the checkpoint '{p}' has format {state['format']!r}; this gripperopt reads format {CHECKPOINT_FORMAT}"
        )
    return {**state, "members": arrays}


def _read_pickled_checkpoint(run: Path, trust_pickle: bool) -> dict[str, Any] | None:
    p = run / PICKLED_CHECKPOINT
    if not p.is_file():
        return None
    if not trust_pickle:
        raise RunError(
            f"the checkpoint '{p}' is pickled (written by a gripperopt before 2026-12-17), and "
            f"reading it runs code from the folder; allowed: --trust-pickle if you trust who made "
            f"'{run}', or delete it to start the run again from generation 0"
        )
    import pickle

    try:
        state = pickle.loads(p.read_bytes())
    except Exception as e:  # noqa: BLE001 - truncated or overwritten: any unpickling error
        raise RunError(
            f"the checkpoint '{p}' is damaged and cannot be read ({type(e).__name__}: "
            f"{str(e).splitlines()[0] if str(e) else 'no detail'}); allowed: a complete checkpoint "
            f"(delete it to start the run again from generation 0)"
        ) from None
    if not isinstance(state, dict) or "algorithm" not in state or "generation" not in state:
        raise RunError(f"the checkpoint '{p}' is damaged: it does not hold a run's state")
    from .checkpoint import from_pickled

    return from_pickled(state)


def started_n_gen(run: Path, n_gen: int) -> int:
    """The n_gen the run was started with: for an extended run, the N of its first "extended from
    N to M generations" in log.txt; else ``n_gen`` (config.toml's)."""
    import re

    try:
        m = re.search(r" extended from (\d+) to \d+ generations$", (Path(run) / LOG).read_text(), re.MULTILINE)
    except FileNotFoundError:
        return n_gen
    return int(m.group(1)) if m else n_gen


def gen_rows(run: Path, kind: str, generation: int) -> list[dict[str, Any]]:
    """The result rows of ``kind/gen_NNNNN.parquet`` in order, as the run made them (the file's
    ``generation``, ``index`` and ``mode`` columns left out). Raises :class:`RunError`."""
    f = gen_file(run, kind, generation)
    if not f.is_file():
        raise RunError(f"run '{run}' has no {kind} file for generation {generation}")
    return [
        {k: v for k, v in r.items() if k not in ("generation", "index", "mode")} for r in _read_table(f).to_pylist()
    ]


def population_rows(run: Path, generation: int) -> list[dict[str, Any]]:
    """The result rows of ``population/gen_NNNNN.parquet`` in order, as the run made them (the
    file's ``generation``, ``index`` and ``mode`` columns left out). Raises :class:`RunError`."""
    if not gen_file(run, "population", generation).is_file():
        raise RunError(f"run '{run}' has no population file for generation {generation}, which its checkpoint needs")
    return gen_rows(run, "population", generation)


@dataclasses.dataclass(frozen=True)
class RunInfo:
    """What a run folder holds and how far it got (config and status; no Parquet read)."""

    path: Path
    config: dict[str, Any]
    status: Status | None  # None: no generation started yet
    mode: str
    n_gen: int
    pop_size: int
    task: Task
    generations_stored: tuple[int, ...]  # generations with an evaluations Parquet file
    generations_done: int  # complete generations (see the module docstring), 0 none
    finished: bool
    has_checkpoint: bool
    n_pareto: int

    @property
    def last_complete(self) -> int:
        """The number of the last complete generation, -1 none."""
        return self.generations_done - 1

    def summary(self) -> str:
        st = self.status or Status()
        state = (
            "finished" if self.finished else ("not started" if self.generations_done == 0 else "interrupted or running")
        )
        lines = [
            f"run {self.path}: mode {self.mode}, preset {self.config.get('preset', '?')}, "
            f"pop {self.pop_size} x {self.n_gen} generations, seed {self.config.get('seed', '?')}",
            f"  task {self.task.summary()}",
            f"  progress: {min(self.generations_done, self.n_gen)} of {self.n_gen} generations"
            f"{self._polish_progress(st)} complete ({state}); "
            f"{st.evaluations or 0} evaluations, {st.elapsed_s or 0.0:.1f} s",
            f"  files: {len(self.generations_stored)} evaluation files, checkpoint {'yes' if self.has_checkpoint else 'no'}, "
            f"{self.n_pareto} Pareto designs",
        ]
        return "\n".join(lines)

    def _polish_progress(self, st: Status) -> str:
        """ ", then P of Q polish steps" for a run with the polish on (its status counts the steps
        as generations after the n_gen ones, optimize.total_generations); "" without."""
        steps = (st.n_gen or self.n_gen) - self.n_gen
        return f" and {max(0, self.generations_done - self.n_gen)} of {steps} polish steps" if steps > 0 else ""


def open_run(run: str | Path) -> RunInfo:
    """Reads a run folder's config and status. Raises :class:`RunError`."""
    run = Path(run)
    if not run.is_dir():
        raise RunError(f"'{run}' is not a run folder: it does not exist or is not a folder")
    cfg = read_config(run)
    st = read_status(run)
    gens = tuple(g for g, _ in _gen_files(run, "evaluations"))
    try:
        mode, n_gen, pop = cfg["mode"], int(cfg["n_gen"]), int(cfg["pop_size"])
    except KeyError as e:
        raise RunError(f"'{run / CONFIG}' lacks the field {e.args[0]!r}") from None
    if mode not in MODES:
        raise RunError(f"run '{run}' has mode {mode!r}; allowed: {', '.join(MODES)}")
    return RunInfo(
        path=run,
        config=cfg,
        status=st,
        mode=mode,
        n_gen=n_gen,
        pop_size=pop,
        task=read_task(run, cfg),
        generations_stored=gens,
        generations_done=st.generations_done if st else 0,
        finished=bool(st and st.finished),
        has_checkpoint=(run / CHECKPOINT).is_file() or (run / PICKLED_CHECKPOINT).is_file(),
        n_pareto=len(pareto_files(run)),
    )


def _gen_files(run: Path, kind: str) -> list[tuple[int, Path]]:
    """``[(generation, file)]`` of ``run/kind/gen_NNNNN.parquet``, in generation order."""
    out = []
    for f in (Path(run) / kind).glob("gen_*.parquet"):
        try:
            out.append((int(f.stem.split("_")[1]), f))
        except (IndexError, ValueError):
            continue
    return sorted(out)


def _read_table(f: Path) -> pa.Table:
    try:
        return pq.read_table(f)
    except Exception as e:  # truncated file of a killed run, etc.
        raise RunError(f"cannot read '{f}': {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None


def _complete_tables(info: RunInfo, kind: str) -> dict[int, pa.Table]:
    """The tables of the complete generations. A file of a generation later than the status
    (killed between the writes) is left out: the store writes it again on resume."""
    return {g: _read_table(f) for g, f in _gen_files(info.path, kind) if g <= info.last_complete}


def _read_gens(run: Path, kind: str, generation: int | None) -> pa.Table:
    info = open_run(run)
    if generation is None:
        tables = list(_complete_tables(info, kind).values())
        if tables:
            return pa.concat_tables(tables)
        from .robust import check_robust  # the robust option's columns, if the run has it on

        return schema(info.mode, info.task, check_robust(info.config.get("robustness"))).empty_table()
    if generation < 0:
        generation = info.last_complete
    f = gen_file(run, kind, generation)
    if not f.is_file():
        raise RunError(f"run '{run}' has no {kind} file for generation {generation}")
    return _read_table(f)


def read_evaluations(run: str | Path, generation: int | None = None) -> pa.Table:
    """Every evaluated design (all complete generations, or one), as a pyarrow Table."""
    return _read_gens(Path(run), "evaluations", generation)


def read_population(run: str | Path, generation: int | None = None) -> pa.Table:
    """The population after ``generation`` (default: the last complete one; -1 likewise)."""
    return _read_gens(Path(run), "population", -1 if generation is None else generation)


def table_to_arrays(table: pa.Table) -> Columns:
    """A Table as a dict of numpy arrays, each of shape (n_rows,)."""
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


@dataclasses.dataclass(frozen=True)
class Run:
    """One stored run read into memory: its :class:`RunInfo` and the columns of every complete
    generation's population and evaluations (:func:`read_run`)."""

    info: RunInfo
    population: dict[int, Columns]  # generation -> survivors
    evaluations: dict[int, Columns]  # generation -> every evaluated design

    path = property(lambda self: self.info.path)
    mode = property(lambda self: self.info.mode)
    task = property(lambda self: self.info.task)
    config = property(lambda self: self.info.config)
    status = property(lambda self: self.info.status or Status())
    finished = property(lambda self: self.info.finished)

    @property
    def label(self) -> str:
        """The mode, and the folder's name when that is not the mode's ("fixed", "variable (v2)")."""
        return self.mode if self.path.name == self.mode else f"{self.mode} ({self.path.name})"

    @property
    def generations(self) -> list[int]:
        return sorted(self.population)

    @property
    def last_generation(self) -> int | None:
        return max(self.population) if self.population else None

    def last_population(self) -> Columns | None:
        g = self.last_generation
        return None if g is None else self.population[g]

    def final_population(self) -> Columns:
        """The last complete generation's population, of a run known to have one (RunError if not)."""
        g = self.last_generation
        if g is None:
            raise RunError(f"the run '{self.path}' has no complete generation yet; allowed: a run with at least one")
        return self.population[g]

    def progress_text(self) -> str:
        """One line: how far the run got."""
        st = self.status
        n_gen = st.n_gen if st.n_gen is not None else self.config.get("n_gen")
        done = self.info.generations_done
        state = "finished" if self.finished else "incomplete (not finished)"
        total = f" of {n_gen}" if n_gen is not None else ""
        pct = f" ({100.0 * done / n_gen:.0f} %)" if n_gen else ""
        evals = st.evaluations if st.evaluations is not None else "?"
        return f"{state}: {done}{total} generations complete{pct}, {evals} evaluations"


def read_run(run: str | Path) -> Run:
    """Reads a run folder with the columns of its complete generations. Raises :class:`RunError`."""
    info = open_run(run)
    return Run(
        info=info,
        population={g: table_to_arrays(t) for g, t in _complete_tables(info, "population").items()},
        evaluations={g: table_to_arrays(t) for g, t in _complete_tables(info, "evaluations").items()},
    )
