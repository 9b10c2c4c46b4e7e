"""The run store: one folder per optimisation run.

::

    RUN/
      config.toml                  resolved settings, runner, package versions, created time
      status.json                  {"mode", "generations_done", "n_gen", "pop_size", "finished",
                                    "elapsed_s", "evaluations", "updated"}
      evaluations/gen_00000.parquet  every design evaluated in that generation (0 = initial)
      population/gen_00000.parquet   the population surviving that generation
      checkpoint.pkl               pickled {"algorithm", "np_random_state", "generation", ...}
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
checkpoint (killed between the two) is simply written again on resume.

Parquet columns (one row per design): ``generation`` int32, ``index`` int32, ``mode``
string, one float64 column per parameter (paper units, ``W`` included), ``f1..f4``,
``g_<constraint>`` (dots -> ``_``), ``cv``, ``feasible`` bool, ``reason`` string, for o in
(box, cylinder): ``{o}_F_A``, ``{o}_norm``, ``{o}_std``, ``{o}_feasible``,
``{o}_reason``, ``{o}_steps`` (int32), ``{o}_F0``, ``{o}_FL1..3``, ``{o}_FR1..3``; and
``eval_time_s``. Objective values are as evaluated (NaN kept); the penalties pymoo sees
are not stored.

Reading needs pyarrow only (no pandas).
"""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..sim.design_space import parameters
from .problem import FORCE_KEYS, OBJECTIVE_NAMES, OBJECTS, constraint_column, constraint_names

CONFIG = "config.toml"
STATUS = "status.json"
CHECKPOINT = "checkpoint.pkl"
LOG = "log.txt"


class NotARunError(Exception):
    """The folder is not a run folder (one-line message)."""


def schema(mode: str) -> pa.Schema:
    """The Parquet schema of ``mode``'s evaluations and populations."""
    f = [pa.field("generation", pa.int32()), pa.field("index", pa.int32()), pa.field("mode", pa.string())]
    f += [pa.field(p.name, pa.float64()) for p in parameters(mode)]
    f += [pa.field(o, pa.float64()) for o in OBJECTIVE_NAMES]
    f += [pa.field(constraint_column(c), pa.float64()) for c in constraint_names()]
    f += [pa.field("cv", pa.float64()), pa.field("feasible", pa.bool_()), pa.field("reason", pa.string())]
    for o in OBJECTS:
        f += [pa.field(f"{o}_F_A", pa.float64()), pa.field(f"{o}_norm", pa.float64()), pa.field(f"{o}_std", pa.float64()),
              pa.field(f"{o}_feasible", pa.bool_()), pa.field(f"{o}_reason", pa.string()), pa.field(f"{o}_steps", pa.int32())]
        f += [pa.field(f"{o}_{k}", pa.float64()) for k in FORCE_KEYS]
    f += [pa.field("eval_time_s", pa.float64())]
    return pa.schema(f)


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


def rows_to_table(rows: Sequence[dict], mode: str, generation: int) -> pa.Table:
    """Result rows (dicts) -> a Table with :func:`schema` (``index`` = position in ``rows``)."""
    sch = schema(mode)
    cols: dict[str, list] = {}
    for name in sch.names:
        if name == "generation":
            cols[name] = [generation] * len(rows)
        elif name == "index":
            cols[name] = list(range(len(rows)))
        elif name == "mode":
            cols[name] = [mode] * len(rows)
        else:
            cols[name] = [r[name] for r in rows]
    return pa.Table.from_pydict(cols, schema=sch)


def write_table_atomic(path: Path, table: pa.Table) -> None:
    _atomic(Path(path), lambda tmp: pq.write_table(table, tmp))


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


def read_config(run: Path) -> dict[str, Any]:
    p = Path(run) / CONFIG
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise NotARunError(f"'{run}' is not a run folder: it has no {CONFIG}") from None
    except tomllib.TOMLDecodeError as e:
        raise NotARunError(f"'{p}' is not valid TOML: {e}") from None


def write_status(run: Path, status: dict[str, Any]) -> None:
    status = {**status, "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    write_text_atomic(Path(run) / STATUS, json.dumps(status, indent=2) + "\n")


def read_status(run: Path) -> dict[str, Any] | None:
    try:
        return json.loads((Path(run) / STATUS).read_text())
    except FileNotFoundError:
        return None


def generations_done(status: dict[str, Any] | None) -> int:
    """How many generations of a run are complete (0 .. n_gen), from its status."""
    if not status:
        return 0
    if "generations_done" in status:
        return int(status["generations_done"])
    return int(status.get("generation", -1)) + 1  # status files written before generations_done


def log_event(run: Path, message: str) -> None:
    """Appends a time-stamped line to log.txt (one write; lines are short)."""
    line = f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {message}\n"
    with open(Path(run) / LOG, "a") as fh:
        fh.write(line)
        fh.flush()


def write_checkpoint(run: Path, state: dict[str, Any]) -> None:
    write_bytes_atomic(Path(run) / CHECKPOINT, pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


def read_checkpoint(run: Path) -> dict[str, Any] | None:
    try:
        return pickle.loads((Path(run) / CHECKPOINT).read_bytes())
    except FileNotFoundError:
        return None


@dataclasses.dataclass(frozen=True)
class RunInfo:
    """What a run folder holds and how far it got."""

    path: Path
    config: dict[str, Any]
    status: dict[str, Any] | None
    mode: str
    n_gen: int
    pop_size: int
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
        st = self.status or {}
        state = "finished" if self.finished else ("not started" if self.generations_done == 0 else "interrupted or running")
        lines = [
            f"run {self.path}: mode {self.mode}, preset {self.config.get('preset', '?')}, "
            f"pop {self.pop_size} x {self.n_gen} generations, seed {self.config.get('seed', '?')}",
            f"  progress: {self.generations_done} of {self.n_gen} generations complete ({state}); "
            f"{st.get('evaluations', 0)} evaluations, {st.get('elapsed_s', 0.0):.1f} s",
            f"  files: {len(self.generations_stored)} evaluation files, checkpoint {'yes' if self.has_checkpoint else 'no'}, "
            f"{self.n_pareto} Pareto designs",
        ]
        return "\n".join(lines)


def open_run(run: str | Path) -> RunInfo:
    """Reads a run folder's config and status. Raises :class:`NotARunError`."""
    run = Path(run)
    if not run.is_dir():
        raise NotARunError(f"'{run}' is not a run folder: no such directory")
    cfg = read_config(run)
    st = read_status(run)
    gens = tuple(sorted(int(p.stem.split("_")[1]) for p in (run / "evaluations").glob("gen_*.parquet")))
    try:
        mode, n_gen, pop = cfg["mode"], int(cfg["n_gen"]), int(cfg["pop_size"])
    except KeyError as e:
        raise NotARunError(f"'{run / CONFIG}' lacks the field {e.args[0]!r}") from None
    return RunInfo(
        path=run, config=cfg, status=st, mode=mode, n_gen=n_gen, pop_size=pop,
        generations_stored=gens,
        generations_done=generations_done(st),
        finished=bool(st and st.get("finished")),
        has_checkpoint=(run / CHECKPOINT).is_file(),
        n_pareto=len(list((run / "pareto").glob("design_*.json"))),
    )


def _read_gens(run: Path, kind: str, generation: int | None) -> pa.Table:
    info = open_run(run)
    if generation is None:
        files = sorted((Path(run) / kind).glob("gen_*.parquet"))
        if not files:
            return schema(info.mode).empty_table()
        return pa.concat_tables([pq.read_table(f) for f in files])
    if generation < 0:
        generation = info.last_complete
    f = gen_file(run, kind, generation)
    if not f.is_file():
        raise NotARunError(f"run '{run}' has no {kind} file for generation {generation}")
    return pq.read_table(f)


def read_evaluations(run: str | Path, generation: int | None = None) -> pa.Table:
    """Every evaluated design (all generations, or one), as a pyarrow Table."""
    return _read_gens(Path(run), "evaluations", generation)


def read_population(run: str | Path, generation: int | None = None) -> pa.Table:
    """The population after ``generation`` (default: the last complete one; -1 likewise)."""
    return _read_gens(Path(run), "population", -1 if generation is None else generation)


def table_to_arrays(table: pa.Table) -> dict[str, np.ndarray]:
    """A Table as a dict of numpy arrays, each of shape (n_rows,)."""
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
