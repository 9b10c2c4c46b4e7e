"""The run store on hand-made run folders (no optimisation; under 2 s): what each file says comes
back as the module's docstring and docs/optimisation.md describe it: the generations a reader
sees (complete ones only), the status, the listing's text, the config an older run ran with, the
task and its buildable rule, the Pareto set (issue 34: the mutation score's survivors of
scripts/mutation_score.sh opt/store.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

import gripperopt as g
from gripperopt import store

RunError = store.RunError

# The [algorithm] settings a run written before they existed ran with (store.py's comment on
# SETTINGS_BEFORE_EPSILON, docs/optimisation.md): the paper's operators, the linear eps schedule
# ending at half the run, no elite, stiffness searched as itself, crowding in objective space.
BEFORE_EPSILON = {
    "selection": "random",
    "constraint_handling": "feasibility-first",
    "eps_until": 0.5,
    "eps_power": 1.0,
    "elite_share": 0.0,
    "stiffness_base": 1.0,
    "decision_crowding": 0.0,
}


def _rows(generation: int, n: int = 2) -> pa.Table:
    """A generation's file as the run writes it (generation, index, mode) with one objective."""
    return pa.table(
        {
            "generation": [generation] * n,
            "index": list(range(n)),
            "mode": ["fixed"] * n,
            "f1": [generation + 0.5 + k for k in range(n)],
        }
    )


def _run(
    folder: Path, *, done: int | None = 2, stored: int = 3, n_gen: int = 3, status_n_gen: int | None = None, **st
) -> Path:
    """A fixed-mode run of pop 2 x n_gen generations, seed 5, preset quick: evaluations/ and
    population/ hold generations 0 .. stored - 1; status.json says ``done`` generations are complete
    (None: no status.json), 4 evaluations, 12.5 s."""
    folder.mkdir(parents=True, exist_ok=True)
    store.write_config(folder, {"mode": "fixed", "n_gen": n_gen, "pop_size": 2, "seed": 5, "preset": "quick"})
    for k in range(stored):
        for kind in ("evaluations", "population"):
            store.write_table_atomic(store.gen_file(folder, kind, k), _rows(k))
    if done is not None:
        status = store.Status(
            mode="fixed",
            generations_done=done,
            n_gen=n_gen if status_n_gen is None else status_n_gen,
            pop_size=2,
            elapsed_s=12.5,
            evaluations=4,
            **st,
        )
        store.write_status(folder, status)
    return folder


def test_the_generation_files_are_named_by_kind_and_five_digits(tmp_path):
    assert store.gen_file(tmp_path, "population", 7) == tmp_path / "population" / "gen_00007.parquet"
    assert store.gen_file(str(tmp_path), "evaluations", 12345) == tmp_path / "evaluations" / "gen_12345.parquet"


def test_a_reader_sees_the_complete_generations_only(tmp_path):
    """Three generations stored, the status says two are complete (killed between the Parquet and
    the status writes): every reader sees generations 0 and 1; an explicit generation reads its
    file, complete or not; -1 and no generation are the last complete one's population."""
    run = _run(tmp_path / "r1")
    info = store.open_run(run)
    assert (info.generations_stored, info.generations_done, info.last_complete) == ((0, 1, 2), 2, 1), info
    ev = store.read_evaluations(run)
    assert ev.column("generation").to_pylist() == [0, 0, 1, 1], "generation 2 is not complete"
    assert ev.column("f1").to_pylist() == [0.5, 1.5, 1.5, 2.5]
    assert store.read_evaluations(run, 2).column("f1").to_pylist() == [2.5, 3.5], "an explicit generation"
    assert store.read_evaluations(run, 0).column("f1").to_pylist() == [0.5, 1.5]
    for last in (store.read_population(run), store.read_population(run, -1)):
        assert last.column("generation").to_pylist() == [1, 1], "the last complete generation"
    assert store.read_population(run, 0).column("generation").to_pylist() == [0, 0], "generation 0 is not 'the last'"
    with pytest.raises(RunError, match=r"has no evaluations file for generation 5$"):
        store.read_evaluations(run, 5)
    with pytest.raises(RunError, match=r"has no population file for generation 9$"):
        store.read_population(run, 9)

    r = store.read_run(run)
    assert r.generations == [0, 1] and sorted(r.evaluations) == [0, 1] and r.last_generation == 1, r.generations
    last = r.last_population()
    assert isinstance(last["f1"], np.ndarray) and last["f1"].tolist() == [1.5, 2.5], last
    assert last["mode"].tolist() == ["fixed", "fixed"], "string columns come back as arrays too"
    assert r.final_population() is r.population[1]
    assert r.evaluations[0]["f1"].tolist() == [0.5, 1.5]


def test_a_run_with_no_complete_generation_reads_empty(tmp_path):
    """A run whose first generation is not complete: no rows, with the result record's columns
    (the paper task's: generation, index, mode, the design's parameters, f1..f4, each grasp's
    F_A); no last population; the final population is refused by name."""
    run = _run(tmp_path / "r0", done=0, stored=1)
    ev = store.read_evaluations(run)
    assert ev.num_rows == 0, ev
    assert {"generation", "index", "mode", "theta", "f1", "f4", "box_F_A", "cylinder_F_A"} <= set(ev.column_names)
    r = store.read_run(run)
    assert r.population == {} and r.generations == [] and r.last_generation is None and r.last_population() is None
    with pytest.raises(RunError, match=r"has no complete generation yet; allowed: a run with at least one$"):
        r.final_population()


def test_stray_files_in_a_generation_folder_are_left_out(tmp_path):
    """Files that only look like generation files (no number) are skipped, wherever the folder
    lists them: the real generations around them are all found, in order."""
    run = tmp_path / "strays"
    run.mkdir()
    ev = run / "evaluations"
    ev.mkdir()
    for name in ("gen_a.parquet", "gen_00002.parquet", "gen_.parquet", "gen_00000.parquet", "gen_x1.parquet"):
        (ev / name).write_bytes(b"")
    for k in (3, 1):
        (ev / f"gen_{k:05d}.parquet").write_bytes(b"")
    store.write_config(run, {"mode": "fixed", "n_gen": 5, "pop_size": 2})
    assert store.open_run(run).generations_stored == (0, 1, 2, 3)


def test_the_run_listing_says_what_the_run_holds(tmp_path):
    run = _run(tmp_path / "fixed")
    info = store.open_run(run)
    assert not info.finished and not info.has_checkpoint and info.n_pareto == 0, info
    assert info.summary() == "\n".join(
        [
            f"run {run}: mode fixed, preset quick, pop 2 x 3 generations, seed 5",
            f"  task {g.paper_task().summary()}",
            "  progress: 2 of 3 generations complete (interrupted or running); 4 evaluations, 12.5 s",
            "  files: 3 evaluation files, checkpoint no, 0 Pareto designs",
        ]
    )
    r = store.read_run(run)
    assert r.label == "fixed", "the folder is named by its mode"
    assert r.progress_text() == "incomplete (not finished): 2 of 3 generations complete (67 %), 4 evaluations"
    assert store.read_run(_run(tmp_path / "v2")).label == "fixed (v2)"

    (run / store.PICKLED_CHECKPOINT).write_bytes(b"")  # an older run's checkpoint counts as one
    assert store.open_run(run).has_checkpoint
    done = _run(tmp_path / "done", done=3, finished=True)
    (done / store.CHECKPOINT).write_bytes(b"")
    info = store.open_run(done)
    assert info.finished and info.has_checkpoint, info
    assert "  progress: 3 of 3 generations complete (finished); " in info.summary()
    assert store.read_run(done).progress_text() == "finished: 3 of 3 generations complete (100 %), 4 evaluations"
    assert store.read_population(done).column("generation").to_pylist() == [2, 2], "the last complete: 2"


def test_a_run_without_a_status_is_not_started(tmp_path):
    run = _run(tmp_path / "new", done=None, stored=0)
    info = store.open_run(run)
    assert info.status is None and info.generations_done == 0 and not info.finished, info
    assert "  progress: 0 of 3 generations complete (not started); 0 evaluations, 0.0 s" in info.summary()
    r = store.read_run(run)
    assert r.status == store.Status(), "no status reads as the empty one"
    assert r.progress_text() == "incomplete (not finished): 0 of 3 generations complete (0 %), ? evaluations"


def test_the_listing_counts_the_polish_steps_after_the_generations(tmp_path):
    """A run of 3 generations with 2 polish steps: its status counts 5 generations
    (optimize.total_generations); the listing says how many of each are done; with 1 step too."""
    for done, total, words in [
        (2, 5, "2 of 3 generations and 0 of 2 polish steps complete"),
        (4, 5, "3 of 3 generations and 1 of 2 polish steps complete"),
        (4, 4, "3 of 3 generations and 1 of 1 polish steps complete"),
    ]:
        run = _run(tmp_path / f"polish{done}-{total}", done=done, status_n_gen=total)
        assert f"  progress: {words} (interrupted or running)" in store.open_run(run).summary()
        progress = store.read_run(run).progress_text()
        assert progress.startswith(f"incomplete (not finished): {done} of {total} generations"), progress


def test_the_status_file_round_trips_and_old_ones_read_as_generations_done(tmp_path):
    st = store.Status(
        mode="variable", generations_done=4, n_gen=10, pop_size=6, finished=True, elapsed_s=3.5, evaluations=30
    )
    store.write_status(tmp_path, st)
    text = (tmp_path / store.STATUS).read_text()
    assert text.endswith("}\n"), "status.json ends its line"
    back = store.read_status(tmp_path)
    assert back is not None and back.updated, "the write stamps the time"
    assert back == store.Status(**{**st.__dict__, "updated": back.updated})
    # before generations_done existed: the index of the last complete generation
    assert store.Status.from_dict({"generation": 4}).generations_done == 5
    assert store.Status.from_dict({"generations_done": 3, "generation": 9}).generations_done == 3
    empty = store.Status.from_dict({})
    assert empty == store.Status() and empty.generations_done == 0 and empty.finished is False, empty
    assert store.read_status(tmp_path / "nothing") is None
    (tmp_path / store.STATUS).write_text("[1, 2]")
    with pytest.raises(RunError, match=r"status.json' must hold a JSON object$"):
        store.read_status(tmp_path)
    (tmp_path / store.STATUS).write_text('{"mode": ')
    with pytest.raises(RunError, match=r"status.json' is not valid JSON: "):
        store.read_status(tmp_path)


def test_a_folder_that_is_not_a_run_is_refused_in_one_line(tmp_path):
    assert not store.is_run(tmp_path) and not store.is_run(tmp_path / "missing")
    with pytest.raises(RunError, match=r"does not exist or is not a folder$"):
        store.open_run(tmp_path / "missing")
    store.write_config(tmp_path, {"n_gen": 3, "pop_size": 2})
    assert store.is_run(tmp_path) and store.is_run(str(tmp_path))
    with pytest.raises(RunError, match=r"config.toml' lacks the field 'mode'$"):
        store.open_run(tmp_path)
    store.write_config(tmp_path, {"mode": "wavy", "n_gen": 3, "pop_size": 2})
    with pytest.raises(RunError, match=r"has mode 'wavy'; allowed: fixed, variable$"):
        store.open_run(tmp_path)


def test_the_config_is_written_without_empty_values_and_read_as_the_run_ran(tmp_path):
    """None values (TOML has none) are left out at any depth; an [algorithm] table without the
    settings added on 2026-12-14/15 reads with the values every run before them had; the run's
    own settings win; a config without the table is as written."""
    store.write_config(tmp_path, {"mode": "fixed", "seed": None, "physics": {"timestep": 0.004, "impratio": None}})
    text = (tmp_path / store.CONFIG).read_text()
    assert "seed" not in text and "impratio" not in text, text
    assert store.read_config(tmp_path) == {"mode": "fixed", "physics": {"timestep": 0.004}}
    store.write_config(tmp_path, {"mode": "fixed", "algorithm": {"pop_size": 8, "selection": "tournament"}})
    assert store.read_config(tmp_path)["algorithm"] == {**BEFORE_EPSILON, "pop_size": 8, "selection": "tournament"}
    assert store.as_written_by_a_run({"algorithm": "odd"}) == {"algorithm": "odd"}, "not a table: left alone"


def _sphere_task():
    return g.task_from_dict(
        {
            "name": "one",
            "grasp": [
                {"name": "s", "object": "sphere", "radius_mm": 20, "type": "enveloping"}
                | {"target_force_n": 2.0, "min_contact_force_n": 0.4}
            ],
        }
    )


def test_the_task_is_the_runs_own_or_the_papers_with_its_buildable_rule(tmp_path):
    """task.toml when written, else the paper's; config.toml's [fabrication] buildable = true
    gives the task a buildable rule: read from the file, or from the config the caller passes
    (which then wins over the file's)."""
    bare = tmp_path / "bare"  # a folder with a task file and no config.toml
    bare.mkdir()
    store.write_task(bare, _sphere_task())
    task = store.read_task(bare)
    assert task == _sphere_task() and task.build is None, task
    assert store.read_task(bare, {"fabrication": {"buildable": True}}).build is not None

    run = tmp_path / "run"
    store.write_config(run, {"mode": "fixed", "n_gen": 1, "pop_size": 2, "fabrication": {"buildable": True}})
    paper = store.read_task(run)
    assert paper.name == "paper" and paper.names == g.paper_task().names, paper
    assert paper.build is not None, "buildable = true in config.toml"
    assert store.read_task(run, {}).build is None, "the config passed wins"
    assert store.read_task(run, {"fabrication": {"buildable": False}}).build is None


def test_the_pareto_set_replaces_the_last_one(tmp_path):
    """write_pareto: design_000.json ... in order, pareto.parquet and index.csv as given; a
    second write with fewer designs leaves no file of the first; pareto_files lists them in order
    and open_run counts them."""
    run = _run(tmp_path / "p")
    a, b = g.preset("paper-fixed-best"), g.preset("paper-variable-best")
    store.write_pareto(run, [a, b, a], _rows(0, 3), "design,f1\n0,0.5\n")
    files = store.pareto_files(run)
    assert [f.name for f in files] == ["design_000.json", "design_001.json", "design_002.json"], files
    assert [g.load_design(f) for f in files] == [a, b, a]
    store.write_pareto(run, [b], _rows(1, 1), "design,f1\n0,1.5\n")
    pdir = run / store.PARETO
    assert sorted(p.name for p in pdir.iterdir()) == ["design_000.json", "index.csv", "pareto.parquet"]
    assert store.pareto_files(str(run)) == [pdir / "design_000.json"] and g.load_design(pdir / "design_000.json") == b
    assert (pdir / store.PARETO_INDEX).read_text() == "design,f1\n0,1.5\n"
    assert store.read_run(run).info.n_pareto == 1
    import pyarrow.parquet as pq

    assert pq.read_table(pdir / "pareto.parquet").column("f1").to_pylist() == [1.5]


def test_log_events_are_appended_one_line_each_and_rows_come_back_as_made(tmp_path):
    run = _run(tmp_path / "l")
    store.log_event(run, "started")
    store.log_event(run, "extended from 3 to 5 generations")
    lines = (run / store.LOG).read_text().splitlines()
    assert [ln.split(" ", 1)[1] for ln in lines] == ["started", "extended from 3 to 5 generations"], lines
    assert store.started_n_gen(run, 5) == 3
    assert store.gen_rows(run, "evaluations", 1) == [{"f1": 1.5}, {"f1": 2.5}], "without generation, index, mode"
    with pytest.raises(RunError, match=r"has no population file for generation 4$"):
        store.gen_rows(run, "population", 4)
    store.write_text_atomic(run / "note.txt", "x")
    assert (run / "note.txt").read_text() == "x"
    store.gen_file(run, "evaluations", 1).write_bytes(b"PAR1 cut short")
    with pytest.raises(RunError, match=r"^cannot read '.*gen_00001.parquet': "):
        store.read_evaluations(run)
    assert json.loads((run / store.STATUS).read_text())["generations_done"] == 2
