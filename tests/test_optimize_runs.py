"""Optimisation runs on the real simulator, tiny: determinism, runners, kill and resume.

The runs start from the shipped feasible designs (``initial_population = "feasible-designs"``),
so every comparison below covers feasible rows, the Pareto files and the best design too (a
random start at this size has no feasible design: 0 of 48 rows of the 6-generation run). A
resume is checked to have evaluated only the generations that were missing: the files of the
kept generations are not rewritten (their ``eval_time_s`` and modification time stay), and an
in-process runner counts the designs it is given."""

import dataclasses
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from gripperopt import store
from gripperopt import best_member, make_config, read_run, resume, run_optimization
from gripperopt import DaskRunner, LocalPoolRunner, SerialRunner

POP, GENS, SEED = 8, 3, 5
CLI = [sys.executable, "-m", "gripperopt"]
FEASIBLE_START = {"initial_population": "feasible-designs"}
RUN_FILE = '[algorithm]\ninitial_population = "feasible-designs"\n'


def config(**kw):
    """The tests' run: fixed, POP x GENS, seed SEED, from the shipped feasible designs."""
    return make_config(
        **{"mode": "fixed", "pop_size": POP, "n_gen": GENS, "seed": SEED, "algorithm": FEASIBLE_START, **kw}
    )


def run_file(folder: Path) -> str:
    """A run file that sets the feasible start for the CLI (the flags set the rest)."""
    f = folder / "feasible_start.toml"
    f.write_text(RUN_FILE)
    return str(f)


def contents(run: Path) -> dict:
    """Every Parquet file of a run without the timing column, the Pareto designs and the best
    design of the last population (row, by the rule or not, objectives)."""
    out = {}
    for f in sorted(run.rglob("*.parquet")):
        t = pq.read_table(f)
        out[str(f.relative_to(run))] = t.drop_columns(["eval_time_s"]).to_pydict()
    for f in sorted((run / "pareto").glob("design_*.json")):
        out[str(f.relative_to(run))] = f.read_text()
    r = read_run(run)
    b = best_member(r.last_population(), r.mode) if r.last_population() is not None else None
    out["best"] = None if b is None else (b.row, b.by_rule, b.objectives)
    return out


def stamps(run: Path) -> dict[str, tuple[int, list]]:
    """Per stored generation file: its modification time (ns) and its rows' eval_time_s."""
    return {
        str(f.relative_to(run)): (f.stat().st_mtime_ns, pq.read_table(f).column("eval_time_s").to_pylist())
        for kind in ("evaluations", "population")
        for f in sorted((run / kind).glob("gen_*.parquet"))
    }


def assert_resumed_after(run: Path, before: dict, kept: int, t_resume_ns: int, n_gen: int):
    """The generations below ``kept`` were not evaluated again (their files untouched), the
    others were written by the resume, and only their designs were evaluated."""
    after = stamps(run)
    for name, st in after.items():
        gen = int(name.rsplit("_", 1)[1].split(".")[0])
        if gen < kept:
            assert st == before[name], f"{name}: generation {gen} < {kept} was written again by the resume"
        else:
            assert st[0] >= t_resume_ns, f"{name}: generation {gen} >= {kept} was not written by the resume"
    fresh = sum(len(st[1]) for name, st in after.items() if name.startswith("evaluations") and st[0] >= t_resume_ns)
    assert fresh == (n_gen - kept) * POP, (
        f"expected the resume to evaluate generations {kept}..{n_gen - 1} ({(n_gen - kept) * POP} designs), "
        f"it wrote {fresh}"
    )
    assert store.read_status(run).evaluations == n_gen * POP


class CountingRunner(SerialRunner):
    """The serial runner, counting the designs it evaluates per generation."""

    def __init__(self):
        super().__init__()
        self.generations: list[int] = []
        self.designs = 0

    def evaluate(self, vectors, mode, *, generation=-1, **kw):
        self.generations.append(generation)
        self.designs += len(vectors)
        return super().evaluate(vectors, mode, generation=generation, **kw)


def assert_feasible_fixture(run: Path, n_gen: int = GENS):
    """The run has feasible members in every generation, a Pareto set and a best design."""
    r = read_run(run)
    for g in range(n_gen):
        assert any(r.population[g]["feasible"]), f"{run}: generation {g} has no feasible member"
    assert len(list((run / "pareto").glob("design_*.json"))) >= 2, f"{run}: expected a Pareto set of 2 or more"
    assert best_member(r.last_population(), r.mode) is not None


def assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        assert repr(a[k]) == repr(b[k]), k  # repr: NaN == NaN


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    run = tmp_path_factory.mktemp("ref") / "run"
    run_optimization(config(), run, runner=SerialRunner(), progress=False)
    assert_feasible_fixture(run)
    return run


def test_run_folder_layout(reference):
    info = store.open_run(reference)
    assert info.finished and info.last_complete == GENS - 1 and info.generations_stored == tuple(range(GENS))
    ev = store.read_evaluations(reference)
    assert ev.num_rows == POP * GENS and ev.schema == store.schema("fixed")
    assert store.read_population(reference).num_rows == POP
    assert "W" in ev.column_names and set(ev.column("W").to_pylist()) == {15.0}
    arrays = store.table_to_arrays(ev)
    assert arrays["f1"].shape == (POP * GENS,)
    st = store.read_status(reference)
    assert st.generations_done == GENS and st.evaluations == POP * GENS
    with pytest.raises(store.RunError):
        store.open_run(reference / "evaluations")


def test_stored_rows_hold_each_grasps_F_A_and_norm(reference):
    """The per-grasp columns are the grasp's own: F_A is the objective, |F| is 2 N within eps."""
    ev = store.read_evaluations(reference).to_pydict()
    feasible = [i for i, f in enumerate(ev["feasible"]) if f]
    assert len(feasible) >= POP, "the fixture's first generation is feasible"
    for i in feasible:
        assert (ev["box_F_A"][i], ev["cylinder_F_A"][i]) == (ev["f1"][i], ev["f2"][i]), i
        for o in ("box", "cylinder"):
            assert abs(ev[f"{o}_norm"][i] - 2.0) <= 0.002, (
                f"row {i} {o}: expected |F| = 2 ± 0.002 N, got {ev[f'{o}_norm'][i]}"
            )


def _dominates(a, b):
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def test_pareto_rows_known_answer():
    """The non-dominated feasible rows with finite objectives, first of duplicate designs kept."""
    from gripperopt import optimize, parameters

    names = [p.name for p in parameters("fixed")]

    def row(x, f, feasible=True):
        return {**{n: float(x) for n in names}, "f1": f[0], "f2": f[1], "f3": f[2], "f4": f[3], "feasible": feasible}

    rows = [
        row(1, (5, 5, 0.1, 0.1)),  # 0 front
        row(2, (6, 6, 0.2, 0.2)),  # 1 dominated by 0
        row(3, (1, 1, 0.0, 0.0), feasible=False),  # 2 infeasible (would dominate all)
        row(4, (4, 9, 0.1, 0.1)),  # 3 front
        row(1, (5, 5, 0.1, 0.1)),  # 4 duplicate design of 0
        row(5, (math.nan, 1, 0.0, 0.0)),  # 5 non-finite
        row(6, (5, 5, 0.1, 0.1)),
    ]  # 6 same objectives, other design: front
    got = optimize.pareto_rows(rows, "fixed")
    assert [r["L0"] for r in got] == [1.0, 4.0, 6.0], [r["L0"] for r in got]


def test_the_pareto_files_are_the_non_dominated_feasible_members_of_the_last_population(reference):
    from gripperopt import load_design

    pop = store.read_population(reference).to_pylist()
    fs = ("f1", "f2", "f3", "f4")
    cand = [r for r in pop if r["feasible"] and all(math.isfinite(r[f]) for f in fs)]
    front = [r for r in cand if not any(_dominates([o[f] for f in fs], [r[f] for f in fs]) for o in cand)]
    assert len(front) >= 2, f"the fixture should have a front of 2 or more, got {len(front)} of {len(pop)}"
    stored = pq.read_table(reference / "pareto" / "pareto.parquet").to_pylist()
    key = lambda r: tuple(r[p] for p in ("L0", "L1", "S1", "S2", "S3", "theta"))  # noqa: E731
    assert sorted(map(key, stored)) == sorted(map(key, front))
    assert all(r["feasible"] for r in stored)
    files = sorted((reference / "pareto").glob("design_*.json"))
    assert len(files) == len(stored)
    for f, r in zip(files, stored):
        d = load_design(f)
        assert all(abs(d[n] - r[n]) <= 1e-9 for n in ("L0", "S1", "theta")), f.name


def test_same_seed_same_result_and_pool_sizes(reference, tmp_path):
    cfg = config()
    with LocalPoolRunner(1) as r1:
        run_optimization(cfg, tmp_path / "w1", runner=r1, progress=False)
    with LocalPoolRunner(2) as r2:
        run_optimization(cfg, tmp_path / "w2", runner=r2, progress=False)
    ref = contents(reference)
    assert_same(ref, contents(tmp_path / "w1"))
    assert_same(ref, contents(tmp_path / "w2"))
    run_optimization(config(seed=SEED + 1), tmp_path / "other", runner=SerialRunner(), progress=False)
    assert contents(tmp_path / "other") != ref


def test_a_prefetched_batch_is_the_one_asked_for_or_dropped():
    """The pool's prefetch: the next evaluate of the same batch collects it (the serial runner's
    rows); asking for another batch drops it and evaluates the one asked for."""
    import gripperopt as g

    A = np.array([g.design_to_vector(d) for d in g.random_designs(5, "fixed", seed=41)])
    B = np.array([g.design_to_vector(d) for d in g.random_designs(3, "fixed", seed=42)])
    strip = lambda rows: [{k: v for k, v in r.items() if k != "eval_time_s"} for r in rows]  # noqa: E731
    want_a, want_b = (repr(strip(SerialRunner().evaluate(X, "fixed", generation=1))) for X in (A, B))
    with LocalPoolRunner(2) as pool:
        pool.prefetch(A, "fixed", generation=1)
        assert repr(strip(pool.evaluate(A, "fixed", generation=1))) == want_a
        pool.prefetch(A, "fixed", generation=1)
        assert repr(strip(pool.evaluate(B, "fixed", generation=1))) == want_b  # A dropped
        pool.prefetch(B, "fixed", generation=2)  # another generation is another batch
        assert repr(strip(pool.evaluate(B, "fixed", generation=1))) == want_b
        assert pool._ahead is None


def test_dask_local_cluster_same_result(reference, tmp_path):
    from dask.distributed import Client, LocalCluster

    with (
        LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        run_optimization(config(), tmp_path / "dask", runner=DaskRunner(client=client), progress=False)
    assert_same(contents(reference), contents(tmp_path / "dask"))


def test_worker_death_is_survived(reference, tmp_path, monkeypatch):
    flag = tmp_path / "died"
    monkeypatch.setenv("GRIPPEROPT_TEST_WORKER_EXIT", f"{flag}:1:3")  # design 3 of generation 1
    run = tmp_path / "run"
    with LocalPoolRunner(2) as r:
        run_optimization(config(), run, runner=r, progress=False)
        assert r.rebuilds == 1
    assert flag.exists()
    assert "worker process died in generation 1" in (run / "log.txt").read_text()
    assert_same(contents(reference), contents(run))


WORKER_EXIT_S = 10.0  # s: a pool worker checks its parent every second


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _cmdline(pid: int) -> str:
    """The command line of ``pid``; "" once it is gone (it may exit between listing and reading)."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_text(errors="replace")
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _generations_done(run: Path) -> int:
    try:
        return int(json.loads((run / "status.json").read_text())["generations_done"])
    except (FileNotFoundError, ValueError, KeyError):
        return 0


KILL_AFTER = 2  # kill -9 once this many generations are on disk


def test_kill_9_after_a_chosen_generation_then_resume_evaluates_only_the_rest(tmp_path):
    """kill -9 lands after generation KILL_AFTER is stored (the run is stopped with SIGSTOP as
    soon as status.json says so, the state on disk read, then SIGKILL): the folder reads, and
    the resume evaluates only the generations after the checkpoint and ends identical to an
    uninterrupted run."""
    gens = 6
    args = [
        "optimize",
        "--mode",
        "fixed",
        "--pop",
        str(POP),
        "--gens",
        str(gens),
        "--seed",
        str(SEED),
        "--workers",
        "1",
        "--quiet",
        "--config",
        run_file(tmp_path),
    ]
    full = tmp_path / "full"
    subprocess.run(CLI + args + ["--out", str(full)], check=True, capture_output=True)
    assert_feasible_fixture(full, gens)
    killed = tmp_path / "killed"
    p = subprocess.Popen(CLI + args + ["--out", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while _generations_done(killed) < KILL_AFTER and time.time() - t0 < 60 and p.poll() is None:
        time.sleep(0.002)
    p.send_signal(signal.SIGSTOP)
    try:
        ck = store.read_checkpoint(killed)
        kept = int(ck["generation"]) + 1 if ck is not None else 0
        before = stamps(killed)
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    assert KILL_AFTER <= kept < gens, (
        f"expected the kill after generation {KILL_AFTER} and before the end ({gens}); the checkpoint holds {kept}"
    )
    # whatever is there is complete: every Parquet file reads, the checkpoint loads
    for f in killed.rglob("*.parquet"):
        pq.read_table(f)
    st = store.read_status(killed)
    assert st is not None and kept - 1 <= st.generations_done <= kept  # status.json is written after the checkpoint
    (killed / "evaluations" / ".gen_00099.parquet.tmp").write_bytes(b"left by a kill during a write")
    t_resume = time.time_ns()
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(killed), "--workers", "1", "--quiet"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert f"resumed after generation {kept} of {gens}" in (killed / "log.txt").read_text()
    assert_resumed_after(killed, before, kept, t_resume, gens)
    assert_same(contents(full), contents(killed))
    assert not list(killed.rglob("*.tmp"))
    assert store.open_run(killed).finished


def test_pool_workers_exit_when_the_run_is_killed(tmp_path):
    """kill -9 (or SIGTERM) of a run leaves no pool worker behind waiting for work forever."""
    args = [
        "optimize",
        "--mode",
        "fixed",
        "--pop",
        "16",
        "--gens",
        "50",
        "--seed",
        str(SEED),
        "--workers",
        "2",
        "--quiet",
        "--out",
        str(tmp_path / "run"),
    ]
    p = subprocess.Popen(CLI + args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    workers: list[int] = []
    while len(workers) < 2 and time.time() - t0 < 60 and p.poll() is None:
        workers = [c for c in _children(p.pid) if "spawn_main" in _cmdline(c)]
        time.sleep(0.05)
    assert len(workers) == 2, f"expected 2 pool workers to start within 60 s, found {workers}"
    p.send_signal(signal.SIGKILL)
    p.wait()
    t0 = time.time()
    while [c for c in workers if _alive(c)] and time.time() - t0 < WORKER_EXIT_S:
        time.sleep(0.1)
    left = [c for c in workers if _alive(c)]
    assert not left, f"expected the pool workers to exit within {WORKER_EXIT_S:g} s of kill -9; still running: {left}"


def test_resume_in_process_matches(reference, tmp_path):
    """Stop after generation 1 by running a 2-generation copy of the run, then resume it to 3."""
    run = tmp_path / "run"
    run_optimization(config(), run, runner=SerialRunner(), progress=False)
    # rewind: pretend the process died after generation 1
    for kind in ("evaluations", "population"):
        (run / kind / f"gen_{GENS - 1:05d}.parquet").unlink()
    st = store.read_status(run)
    ck = store.read_checkpoint(run)
    # rebuild a generation-1 checkpoint by a fresh 2-generation run with the same seed
    short = tmp_path / "short"
    run_optimization(config(n_gen=GENS - 1), short, runner=SerialRunner(), progress=False)
    state = store.read_checkpoint(short)
    assert state["generation"] == GENS - 2 and ck["generation"] == GENS - 1
    state["survival"]["n_gen"] = GENS  # the 3-generation run's eps schedule (quick: epsilon); config.toml has n_gen
    store.write_checkpoint(run, state)
    store.write_status(run, dataclasses.replace(st, generations_done=GENS - 1, finished=False))
    before = stamps(run)
    counting, t_resume = CountingRunner(), time.time_ns()
    resume(run, runner=counting, progress=False)
    assert (counting.generations, counting.designs) == ([GENS - 1], POP), (
        f"expected the resume to evaluate generation {GENS - 1} only ({POP} designs), got generations "
        f"{counting.generations} ({counting.designs} designs)"
    )
    assert f"resumed after generation {GENS - 1} of {GENS}" in (run / "log.txt").read_text()
    assert_resumed_after(run, before, GENS - 1, t_resume, GENS)
    assert_same(contents(reference), contents(run))


@pytest.mark.parametrize(
    "args, field",
    [
        (["--mode", "sideways", "--out", "X"], "--mode"),
        (["--mode", "fixed", "--out", "X", "--pop", "3"], "pop_size"),
        (["--mode", "fixed", "--out", "X", "--gens", "0"], "n_gen"),
        (["--mode", "fixed", "--out", "X", "--search", "huge"], "--search"),
        (["--mode", "fixed", "--out", "X", "--config", "bad.toml"], "colour"),
        (["--mode", "fixed", "--out", "RUN"], "already holds a run"),
        (["--resume", "X"], "not a run folder"),
    ],
)
def test_bad_settings_exit_2_one_line(tmp_path, reference, args, field):
    (tmp_path / "bad.toml").write_text('mode = "fixed"\ncolour = "red"\n')
    args = [str(reference) if a == "RUN" else str(tmp_path / a) if a in ("X", "bad.toml") else a for a in args]
    r = subprocess.run(CLI + ["optimize"] + args, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and field in lines[0], r.stderr
    assert not (tmp_path / "X").exists()


def test_run_file_sets_the_runner(tmp_path, reference):
    """workers / scheduler may come from the run file; the results do not depend on them."""
    (tmp_path / "run.toml").write_text(
        f'mode = "fixed"\npreset = "quick"\npop_size = {POP}\nn_gen = {GENS}\nseed = {SEED}\nworkers = 2\n' + RUN_FILE
    )
    r = subprocess.run(
        CLI + ["optimize", "--out", str(tmp_path / "r"), "--config", str(tmp_path / "run.toml"), "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert 'runner = "local:2"' in (tmp_path / "r" / "config.toml").read_text()
    assert_same(contents(reference), contents(tmp_path / "r"))
    (tmp_path / "bad.toml").write_text('mode = "fixed"\nscheduler = 8786\n')
    r = subprocess.run(
        CLI + ["optimize", "--out", str(tmp_path / "b"), "--config", str(tmp_path / "bad.toml")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "scheduler = 8786 is not allowed" in r.stderr, r.stderr


def test_physics_settings_are_recorded_run_settings(reference, tmp_path):
    """|F| is the total contact force by default, springs are linear and the tendon frictionless;
    a run may choose otherwise in its [physics] table. The run records the complete table,
    resume reads it back, and the simulated forces obey it."""
    import math

    import tomllib

    from gripperopt import ConfigError, config_from_run

    assert tomllib.loads((reference / "config.toml").read_text())["physics"] == {
        "force_norm": "total",
        "spring_torque_max": math.inf,
        "tendon_friction": 0.0,
        "contact_friction": 0.0,
        "object_start": "palm",
        "closing": "fast",
        "object_weight": 0.0,
        "closing_agree": False,
    }
    run = tmp_path / "euclid"
    physics = {
        "force_norm": "euclidean",
        "tendon_friction": 0.05,
        "spring_torque_max": 0.5,
        "contact_friction": 0.0,
        "object_start": "palm",
        "closing": "fast",
        "object_weight": 0.0,
        "closing_agree": False,
    }
    run_optimization(
        make_config(mode="fixed", pop_size=POP, n_gen=1, seed=SEED, physics=physics),
        run,
        runner=SerialRunner(),
        progress=False,
    )
    assert config_from_run(run).physics == physics
    assert config_from_run(run).numerics.tendon_friction == 0.05
    from gripperopt import build_report

    md = build_report([run], tmp_path / "report", render=False).md_path.read_text()
    for line in (
        "| physics: force_norm | Euclidean norm of (F0, FL1, FL2, FL3) |",
        "| physics: spring_torque_max | 0.5 N·m |",
        "| physics: tendon_friction | mu = 0.05 (capstan law) |",
        "| physics: closing_agree | no |",
        "| physics: object_weight | none (gravity off) |",
    ):
        assert line in md, f"the report should show the run's physics: {line}"
    rows = store.read_evaluations(run).to_pylist()
    touched = [
        (r, o)
        for r in rows
        for o in ("box", "cylinder")
        if sum(r[f"{o}_{k}"] for k in ("F0", "FL1", "FL2", "FL3")) > 0.1
    ]
    assert touched, "expected some grasp with contact forces"
    for r, o in touched:
        F = [r[f"{o}_{k}"] for k in ("F0", "FL1", "FL2", "FL3")]
        assert abs(r[f"{o}_norm"] - math.sqrt(sum(f * f for f in F))) < 1e-9, (o, r[f"{o}_norm"], F)
    for bad, msg in (
        ({"force_norm": "l2"}, "force_norm = 'l2' is not known; allowed: total, euclidean"),
        ({"tendon_friction": 2.0}, "tendon_friction = 2.0 is not allowed; it must be a number in [0, 1]"),
        ({"contact_friction": -0.1}, "contact_friction = -0.1 is not allowed; it must be a number in [0, 2]"),
        ({"contact_friction": "high"}, "contact_friction = 'high' is not allowed; it must be a number in [0, 2]"),
        ({"object_start": "air"}, "object_start = 'air' is not known; allowed: palm, pinch"),
        (
            {"object_weight": -0.1},
            "object_weight = -0.1 is not allowed; it must be a weight in [0, 1] N",
        ),
        (
            {"object_weight": 2.0},
            "object_weight = 2.0 is not allowed; it must be a weight in [0, 1] N",
        ),
        ({"spring_torque_max": 0}, "spring_torque_max = 0 is not allowed"),
        ({"spring": 1}, "physics.spring is not a known setting"),
    ):
        with pytest.raises(ConfigError, match=msg.replace("[", r"\[").replace("]", r"\]")):
            make_config(mode="fixed", physics=bad)


@pytest.mark.parametrize(
    "bad, msg",
    [
        ({"elite_share": 0.7}, "elite_share = 0.7 is not allowed; it must be a number in [0, 0.5]"),
        ({"eps_power": 0}, "eps_power = 0 is not allowed; it must be a number in [0.1, 20]"),
        ({"selection": "roulette"}, "selection = 'roulette' is not known; allowed: random, tournament"),
        ({"elites": 1}, "algorithm.elites is not a known setting"),
        ({"stiffness_base": 0.5}, "stiffness_base = 0.5 is not allowed; it must be a number in [1, 1e+06]"),
        ({"decision_crowding": -1}, "decision_crowding = -1 is not allowed; it must be a number in [0, 100]"),
        ({"initial_population": "best"}, "initial_population = 'best' is not known; allowed: random, feasible-designs"),
    ],
)
def test_a_bad_algorithm_setting_is_one_line_naming_it(bad, msg):
    import re

    from gripperopt import ConfigError

    with pytest.raises(ConfigError, match=re.escape(msg)):
        make_config(mode="fixed", algorithm=bad)


def test_the_feasible_start_is_the_shipped_designs_seeded_and_refused_for_other_parameters(tmp_path):
    """Generation 0 of a feasible-start run is a seeded choice of the shipped designs of its mode
    (another seed: another choice); a task with other parameters is refused in one line (exit 2)."""
    import re

    from gripperopt import ConfigError, feasible_designs, load_task

    shipped = {
        tuple(round(d[p], 6) for p in ("L0", "L1", "S1", "theta")) for d in feasible_designs() if d.mode == "fixed"
    }
    picks = []
    for seed in (SEED, SEED + 1):
        run = tmp_path / f"s{seed}"
        run_optimization(config(seed=seed, n_gen=1), run, runner=SerialRunner(), progress=False)
        gen0 = store.read_evaluations(run).to_pylist()
        got = [tuple(round(r[p], 6) for p in ("L0", "L1", "S1", "theta")) for r in gen0]
        assert len(set(got)) == POP and set(got) <= shipped, "generation 0 should be POP distinct shipped designs"
        assert all(r["feasible"] for r in gen0), [r["reason"] for r in gen0 if not r["feasible"]]
        picks.append(got)
    assert picks[0] != picks[1], "another seed should choose other shipped designs"
    task = load_task(Path(__file__).resolve().parent.parent / "examples" / "tasks" / "three_grasps.toml")
    with pytest.raises(
        ConfigError, match=re.escape("initial_population = 'feasible-designs' is not allowed for the task")
    ):
        config(mode="variable", task=task)
    (tmp_path / "bad.toml").write_text('[algorithm]\ninitial_population = "best"\n')
    r = subprocess.run(
        CLI + ["optimize", "--mode", "fixed", "--out", str(tmp_path / "x"), "--config", str(tmp_path / "bad.toml")],
        capture_output=True,
        text=True,
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "initial_population = 'best' is not known" in lines[0], r.stderr


# ---------------------------------------------------------------- generations done, Ctrl-C, extend, study


def test_status_and_runs_agree_on_generations_done(reference, tmp_path):
    """status.json, `gripperopt runs` and the report's reader count complete generations alike."""

    def runs_line(run):
        r = subprocess.run(CLI + ["runs", str(run)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return r.stdout

    st = store.read_status(reference)
    assert st.generations_done == GENS and store.open_run(reference).generations_done == GENS
    assert f"progress: {GENS} of {GENS} generations complete (finished)" in runs_line(reference)
    assert f"{GENS} of {GENS} generations complete" in store.read_run(reference).progress_text()
    # a status written before generations_done existed: "generation" was the last one's number
    old = tmp_path / "old"
    old.mkdir()
    for f in ("config.toml",):
        (old / f).write_text((reference / f).read_text())
    legacy = {k: v for k, v in json.loads((reference / "status.json").read_text()).items() if k != "generations_done"}
    (old / "status.json").write_text(__import__("json").dumps({**legacy, "generation": 1, "finished": False}))
    assert store.open_run(old).generations_done == 2 and store.open_run(old).last_complete == 1
    assert f"progress: 2 of {GENS} generations complete" in runs_line(old)


def _interrupt_after_first_generation(monkeypatch):
    """Ctrl-C as it lands right after generation 1 is stored (in this process)."""
    from gripperopt import optimize

    def progress(gen, *a, **k):
        if gen == 0:
            raise KeyboardInterrupt

    monkeypatch.setattr(optimize, "_progress", progress)


def test_interrupted_run_logs_and_resumes(reference, tmp_path, monkeypatch):
    from gripperopt import Interrupted

    run = tmp_path / "run"
    _interrupt_after_first_generation(monkeypatch)
    with pytest.raises(Interrupted) as e:
        run_optimization(config(), run, runner=SerialRunner())
    assert (e.value.done, e.value.n_gen) == (1, GENS)
    assert str(e.value) == f"interrupted after generation 1 of {GENS}; resume with: gripperopt optimize --resume {run}"
    assert f"interrupted after generation 1 of {GENS}" in (run / "log.txt").read_text()
    assert store.read_status(run).generations_done == 1 and not store.open_run(run).finished
    monkeypatch.undo()
    before = stamps(run)
    counting, t_resume = CountingRunner(), time.time_ns()
    resume(run, runner=counting, progress=False)
    assert counting.generations == list(range(1, GENS)) and counting.designs == (GENS - 1) * POP, (
        f"expected the resume to evaluate generations 1..{GENS - 1}, got {counting.generations}"
    )
    assert_resumed_after(run, before, 1, t_resume, GENS)
    assert_same(contents(reference), contents(run))


INT_GENS = 20


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory):
    run = tmp_path_factory.mktemp("long") / "run"
    run_optimization(config(n_gen=INT_GENS), run, runner=SerialRunner(), progress=False)
    return run


@pytest.mark.parametrize("target, workers", [("group", 2), ("process", 1)])
def test_sigint_exits_130_with_one_line_and_resumes(long_reference, tmp_path, target, workers):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it, or to the process alone):
    exit 130, one line naming the generation and the resume command, a log entry, no
    tracebacks from the workers; resuming ends identical to an uninterrupted run."""
    import json
    import os

    run = tmp_path / "run"
    args = [
        "optimize",
        "--mode",
        "fixed",
        "--pop",
        str(POP),
        "--gens",
        str(INT_GENS),
        "--seed",
        str(SEED),
        "--workers",
        str(workers),
        "--out",
        str(run),
        "--config",
        run_file(tmp_path),
    ]
    # A foreground process gets SIGINT's default action; a test run from a background job of a
    # non-interactive shell (as CI may do) inherits SIGINT ignored, so restore the default in the child.
    p = subprocess.Popen(
        CLI + args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    t0 = time.time()
    while time.time() - t0 < 60:
        try:
            if json.loads((run / "status.json").read_text())["generations_done"] >= 1:
                break
        except (FileNotFoundError, ValueError, KeyError):
            pass
        time.sleep(0.01)
    if target == "group":
        os.killpg(p.pid, signal.SIGINT)
    else:
        p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, (p.returncode, err)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    done = store.read_status(run).generations_done
    assert 1 <= done < INT_GENS
    line = f"interrupted after generation {done} of {INT_GENS}; resume with: gripperopt optimize --resume {run}"
    # the progress lines of each finished generation come before it, then exactly this line
    assert err.strip().splitlines()[-1] == line, err
    assert all(ln.startswith("[fixed] gen ") for ln in err.strip().splitlines()[:-1]), err
    assert line in (run / "log.txt").read_text()
    assert store.read_checkpoint(run)["generation"] == done - 1
    for f in run.rglob("*.parquet"):
        pq.read_table(f)
    before, t_resume = stamps(run), time.time_ns()
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(run), "--workers", "1", "--quiet"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert_resumed_after(run, before, done, t_resume, INT_GENS)
    assert_same(contents(long_reference), contents(run))


def test_extend_a_finished_run(reference, tmp_path):
    """`optimize --resume DIR --gens N` continues a finished run to N generations, identical to
    a run asked for N from the start (for the paper's feasibility-first survival; an epsilon run
    keeps the eps schedule of its first length, see test_optimize_algorithm)."""
    reference = tmp_path / "reference"
    run_optimization(config(preset="paper"), reference, runner=SerialRunner(), progress=False)
    run = tmp_path / "run"
    run_optimization(config(preset="paper", n_gen=GENS - 1), run, runner=SerialRunner(), progress=False)
    assert store.open_run(run).finished
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(run), "--gens", str(GENS - 2)], capture_output=True, text=True
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"--gens (n_gen) = {GENS - 2} is not allowed" in r.stderr and f"at least its n_gen = {GENS - 1}" in r.stderr
    before, t_resume = stamps(run), time.time_ns()
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(run), "--gens", str(GENS), "--workers", "1", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert_resumed_after(run, before, GENS - 1, t_resume, GENS)
    info = store.open_run(run)
    assert info.finished and info.n_gen == GENS and info.generations_done == GENS
    assert f"extended from {GENS - 1} to {GENS} generations" in (run / "log.txt").read_text()
    assert_same(contents(reference), contents(run))
    final = store.read_population(run).drop_columns(["eval_time_s"]).to_pydict()
    assert repr(final) == repr(store.read_population(reference).drop_columns(["eval_time_s"]).to_pydict())


def test_study_again_resumes_an_unfinished_run(reference, tmp_path, monkeypatch):
    """`gripperopt study` on a folder with an unfinished run resumes it (it crashed reading
    RunInfo.generation) and keeps the finished one."""
    study = tmp_path / "study"
    _interrupt_after_first_generation(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        run_optimization(config(), study / "fixed", runner=SerialRunner())
    monkeypatch.undo()
    run_optimization(config(mode="variable", n_gen=2), study / "variable", runner=SerialRunner(), progress=False)
    before_fixed, before_variable, t_resume = stamps(study / "fixed"), stamps(study / "variable"), time.time_ns()
    r = subprocess.run(
        CLI + ["study", "--out", str(study), "--no-render", "--workers", "1", "--quiet"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert f"{study / 'fixed'}: resuming after generation 1 of {GENS}" in r.stdout
    assert_resumed_after(study / "fixed", before_fixed, 1, t_resume, GENS)
    assert stamps(study / "variable") == before_variable, "the finished run was evaluated again"
    assert f"{study / 'variable'}: already finished, kept" in r.stdout
    assert store.open_run(study / "fixed").finished and (study / "report" / "report.html").is_file()
    assert_same(contents(reference), contents(study / "fixed"))


def test_study_again_with_other_settings_is_refused(tmp_path):
    """`gripperopt study` on a folder whose runs have other settings than the flags given now
    refuses in one line (it used to resume with the old ones and ignore the flags)."""
    from gripperopt import optimize

    study = tmp_path / "study"
    for mode in ("fixed", "variable"):
        optimize.prepare_run(
            make_config(mode=mode, pop_size=POP, n_gen=GENS, seed=1), study / mode, runner_name="serial"
        )
    for args, words in [
        (["--gens", "7"], ["--gens = 7 differs from the run", "which has 3", "--resume"]),
        (["--pop", "10"], ["--pop = 10 differs", "which has 8"]),
        (["--search", "paper"], ["--search = paper differs", "which has quick"]),
        (["--robust-samples", "2"], ["--robust-samples = 2 differs", "which has 0"]),
    ]:
        r = subprocess.run(
            CLI + ["study", "--out", str(study), "--no-render", "--quiet", *args], capture_output=True, text=True
        )
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1, (args, r.returncode, r.stderr)
        assert all(w in lines[0] for w in words), (words, lines[0])
    assert store.open_run(study / "fixed").status is None  # nothing ran


def test_a_run_from_before_epsilon_reads_back_as_the_paper_operators(reference, tmp_path):
    """A config.toml written before selection / constraint_handling / eps_until / eps_power / elite_share / stiffness_base / decision_crowding existed (and
    preset "quick", which then meant the paper's operators) reads back feasibility-first, both
    as a run folder and as a --config file."""
    import shutil

    from gripperopt import config_from_run, optimize

    old = tmp_path / "old"
    shutil.copytree(reference, old)
    text = (old / "config.toml").read_text()
    lines = [
        ln
        for ln in text.splitlines()
        if ln.split("=")[0].strip()
        not in (
            "selection",
            "constraint_handling",
            "eps_until",
            "eps_power",
            "elite_share",
            "stiffness_base",
            "decision_crowding",
        )
    ]
    (old / "config.toml").write_text("\n".join(lines) + "\n")
    assert 'constraint_handling = "epsilon"' in text and "constraint_handling" not in (old / "config.toml").read_text()
    assert config_from_run(old).algorithm.constraint_handling == "feasibility-first"
    d = optimize.read_config_file(old / "config.toml")
    cfg = optimize.make_config(mode=d["mode"], preset=d["preset"], algorithm=d["algorithm"])
    assert cfg.algorithm.constraint_handling == "feasibility-first" and cfg.algorithm.selection == "random"
    assert cfg.algorithm.elite_share == 0.0 and config_from_run(old).algorithm.elite_share == 0.0
    assert cfg.algorithm.stiffness_base == 1.0 and config_from_run(old).algorithm.stiffness_base == 1.0
    assert cfg.algorithm.decision_crowding == 0.0 and config_from_run(old).algorithm.decision_crowding == 0.0


@pytest.mark.parametrize("table, key, value", [("versions", "mujoco", "0.0.1"), ("machine", "simd", "avx9000")])
def test_resume_under_other_versions_or_cpu_class_warns_in_one_line(reference, tmp_path, table, key, value):
    """A run records the versions and the machine facts that decide its last bits (SIMD class,
    libc); resumed where one differs, it says so in one warning line on stderr naming both values
    (and in log.txt), and only that one; the run still resumes."""
    import shutil
    import tomllib

    import tomli_w

    run = tmp_path / "run"
    shutil.copytree(reference, run)
    cfg = tomllib.loads((run / "config.toml").read_text())
    assert set(cfg["machine"]) >= {"arch", "cpu", "simd", "libc", "kernels"}, cfg.get("machine")
    assert cfg["machine"]["kernels"].startswith(  # native.status() as run: each kernel named
        "static solve, contact sums and start-height gaps: "
    ), cfg["machine"]
    was = cfg[table][key]
    cfg[table][key] = value
    (run / "config.toml").write_text(tomli_w.dumps(cfg))
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(run), "--gens", str(GENS + 1), "--workers", "1", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1, r.stderr
    assert f"{key} {value}" in warnings[0] and f"{key} {was}" in warnings[0], warnings[0]
    assert warnings[0][len("warning: ") :] in (run / "log.txt").read_text()
    assert store.open_run(run).finished


def test_a_damaged_checkpoint_is_one_line_exit_2(reference, tmp_path):
    """A truncated checkpoint (its first 1,000 bytes, as a full disk or a copy cut short leaves it)
    ends `optimize --resume` in one line naming the file, exit 2, and nothing is evaluated."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(reference, run)
    ck = run / store.CHECKPOINT
    ck.write_bytes(ck.read_bytes()[:1000])
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(run), "--gens", str(GENS + 1), "--workers", "1", "--quiet"],
        capture_output=True,
        text=True,
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, (r.returncode, r.stderr)
    assert str(ck) in lines[0] and "damaged" in lines[0], lines[0]
    assert not store.gen_file(run, "evaluations", GENS).exists(), "a generation was evaluated"


# --------------------------------------------------------------------------------------
# the checkpoint is data (checkpoint.npz); an older run's checkpoint.pkl only with trust
# --------------------------------------------------------------------------------------


def _write_pickled_checkpoint(run, state):
    """The fixture maker: store.write_checkpoint as it was until 2026-12-16 (the pickled
    algorithm, whose problem pickled without its runner and rows), writing checkpoint.pkl."""
    import pickle

    problem = state["algorithm"].problem
    runner = problem.runner
    problem.runner = None  # GripperProblem.__getstate__ of that code
    try:
        data = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
    finally:
        problem.runner = runner
    store.write_bytes_atomic(Path(run) / "checkpoint.pkl", data)


def _old_checkpoints(monkeypatch):
    """Makes the runs of this process checkpoint the old way (checkpoint.pkl, pickled algorithm).
    The algorithm is copied when captured, as the old writer pickled it then: the loop asks for
    the next generation before it writes the checkpoint."""
    import pickle

    import numpy as np

    from gripperopt import optimize as opt

    def snapshot(algorithm):
        problem = algorithm.problem
        runner, problem.runner = problem.runner, None  # as _write_pickled_checkpoint pickles it
        try:
            return pickle.loads(pickle.dumps(algorithm, protocol=pickle.HIGHEST_PROTOCOL))
        finally:
            problem.runner = runner

    monkeypatch.setattr(
        opt,
        "capture",
        lambda algorithm, *, generation, elapsed_s, evaluations: {
            "algorithm": snapshot(algorithm),
            "np_random_state": np.random.get_state(),
            "generation": generation,
            "elapsed_s": elapsed_s,
            "evaluations": evaluations,
        },
    )
    monkeypatch.setattr(opt.store, "write_checkpoint", _write_pickled_checkpoint)


_TRANSIENT = {"start_time", "off", "runner", "last_rows", "generation", "display", "perc"}


def _same_state(a, b, path="algorithm", seen=None):
    """Every attribute reachable from ``a`` equals ``b``'s (arrays exactly, NaN equal to NaN),
    except what does not carry from one generation to the next (:data:`_TRANSIENT`)."""
    import numpy as np
    from pymoo.core.population import Population

    seen = set() if seen is None else seen
    if id(a) in seen:
        return
    seen.add(id(a))
    if isinstance(a, np.random.Generator):
        assert a.bit_generator.state == b.bit_generator.state, path
    elif isinstance(a, Population) or isinstance(b, Population):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same_state(x, y, f"{path}[{i}]", seen)
    elif isinstance(a, (np.ndarray, np.generic)) or isinstance(b, (np.ndarray, np.generic)):
        assert np.asarray(a).dtype == np.asarray(b).dtype or np.asarray(a).dtype.kind == np.asarray(b).dtype.kind, path
        assert np.array_equal(np.asarray(a), np.asarray(b), equal_nan=np.asarray(a).dtype.kind == "f"), path
    elif isinstance(a, dict):
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            if k not in _TRANSIENT:
                _same_state(a[k], b[k], f"{path}[{k!r}]", seen)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same_state(x, y, f"{path}[{i}]", seen)
    elif hasattr(a, "__dict__") and not callable(a) or type(a).__module__.startswith(("pymoo", "gripperopt")):
        assert type(a) is type(b), (path, type(a), type(b))
        _same_state(vars(a), vars(b), path, seen)
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), path
    else:
        assert a == b, (path, a, b)


@pytest.mark.parametrize(
    "preset, start", [("quick", "random"), ("quick", "feasible-designs"), ("paper", "feasible-designs")]
)
def test_the_checkpoint_restores_every_piece_of_the_algorithm(tmp_path, monkeypatch, preset, start):
    """The algorithm made again from config.toml with a checkpoint's data put back equals the one
    the old code pickled, in every attribute but the transient ones (the population member by
    member, both RNG states, the counters, the epsilon survival's eps0 and schedule); the
    checkpoint itself is arrays and JSON that numpy reads without pickle."""
    import numpy as np

    from gripperopt import checkpoint, optimize as opt

    cfg = config(preset=preset, n_gen=4, algorithm={"initial_population": start})
    old = tmp_path / "old"
    with monkeypatch.context() as m:
        _old_checkpoints(m)
        run_optimization(cfg, old, runner=SerialRunner(), progress=False)
    import pickle

    pickled = pickle.loads((old / "checkpoint.pkl").read_bytes())
    data = checkpoint.from_pickled(pickled)
    if preset == "quick" and start == "random":
        assert data["survival"]["eps0"] > 0 and data["survival"]["n_gen"] == 4  # the epsilon schedule is in play
    store.write_checkpoint(old, data)  # as a data checkpoint on disk, read back
    assert not (old / "checkpoint.pkl").exists()
    with np.load(old / store.CHECKPOINT, allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)
    state = store.read_checkpoint(old)
    rebuilt = opt._algorithm(cfg, None)
    checkpoint.restore(rebuilt, state, store.population_rows(old, state["generation"]))
    rebuilt.termination.perc = pickled["algorithm"].termination.perc
    _same_state(pickled["algorithm"], rebuilt)
    assert np.random.get_state()[1].tolist() == pickled["np_random_state"][1].tolist()


def _stop_after(m, gen: int, cfg, run: Path) -> None:
    """Runs ``cfg`` into ``run`` and stops it with Ctrl-C once generation ``gen`` is stored (the
    progress call after it raises KeyboardInterrupt), under the monkeypatch context ``m``."""
    from gripperopt import Interrupted, optimize

    m.setattr(optimize, "_progress", lambda g, *a, **k: (_ for _ in ()).throw(KeyboardInterrupt) if g == gen else None)
    with pytest.raises(Interrupted):
        run_optimization(cfg, run, runner=SerialRunner())


def _full_and_stopped(tmp_path: Path, monkeypatch, cfg, *, stop_after: int) -> tuple[Path, Path]:
    """(an uninterrupted run of ``cfg``, the same run stopped after generation ``stop_after``)."""
    full, run = tmp_path / "full", tmp_path / "run"
    run_optimization(cfg, full, runner=SerialRunner(), progress=False)
    with monkeypatch.context() as m:
        _stop_after(m, stop_after, cfg, run)
    return full, run


@pytest.mark.parametrize(
    "preset, start, pool",
    [
        ("quick", "random", False),
        ("quick", "feasible-designs", False),
        ("paper", "feasible-designs", False),
        ("quick", "feasible-designs", True),
        ("paper", "feasible-designs", True),
    ],
)
def test_resume_after_generation_k_ends_identical(tmp_path, monkeypatch, preset, start, pool):
    """Runs of the quick (epsilon) and paper presets stopped after generation k = 2 of 4 and
    resumed from their data checkpoint, serially or on a local pool of 2, end identical to the
    uninterrupted run."""
    full, run = _full_and_stopped(
        tmp_path, monkeypatch, config(preset=preset, n_gen=4, algorithm={"initial_population": start}), stop_after=1
    )
    assert store.read_checkpoint(run)["generation"] == 1 and (run / store.CHECKPOINT).is_file()
    before, t_resume = stamps(run), time.time_ns()
    if pool:
        with LocalPoolRunner(2) as runner:
            resume(run, runner=runner, progress=False)
    else:
        counting = CountingRunner()
        resume(run, runner=counting, progress=False)
        assert counting.generations == [2, 3]
    assert_resumed_after(run, before, 2, t_resume, 4)
    assert_same(contents(full), contents(run))


def test_an_old_pickled_checkpoint_resumes_only_with_trust_pickle(reference, tmp_path, monkeypatch):
    """A run folder from before data checkpoints (checkpoint.pkl, made here by the old writer):
    `optimize --resume` refuses it in one line naming the file and --trust-pickle, exit 2, and
    evaluates nothing; with --trust-pickle it resumes, ends identical to an uninterrupted run and
    leaves a data checkpoint instead."""
    run = tmp_path / "run"
    with monkeypatch.context() as m:
        _old_checkpoints(m)
        _stop_after(m, 0, config(), run)
    assert (run / "checkpoint.pkl").is_file() and not (run / store.CHECKPOINT).exists()
    before = stamps(run)
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(run), "--workers", "1", "--quiet"], capture_output=True, text=True
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, (r.returncode, r.stderr)
    assert str(run / "checkpoint.pkl") in lines[0] and "--trust-pickle" in lines[0] and "runs code" in lines[0], lines[
        0
    ]
    assert stamps(run) == before
    t_resume = time.time_ns()
    r = subprocess.run(
        CLI + ["optimize", "--resume", str(run), "--trust-pickle", "--workers", "1", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert f"resumed after generation 1 of {GENS}" in (run / "log.txt").read_text()
    assert_resumed_after(run, before, 1, t_resume, GENS)
    assert_same(contents(reference), contents(run))
    assert (run / store.CHECKPOINT).is_file() and not (run / "checkpoint.pkl").exists()
    r = subprocess.run(
        CLI + ["optimize", "--mode", "fixed", "--out", str(tmp_path / "new"), "--trust-pickle"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "error: --trust-pickle is allowed only with --resume DIR (it lets an older run's checkpoint.pkl be read)"
    ], r.stderr


@pytest.mark.parametrize(
    "preset, start", [("quick", "random"), ("quick", "feasible-designs"), ("paper", "feasible-designs")]
)
def test_without_a_checkpoint_the_state_is_rebuilt_from_the_parquet_files(tmp_path, monkeypatch, preset, start):
    """A run stopped after generation 2 of 4 whose checkpoint is gone (deleted, say after it was
    damaged) resumes from its Parquet files: the search is run again from the seed with each
    generation's stored evaluations, only generations 2 and 3 are simulated, and the run ends
    identical to the uninterrupted one. An epsilon run extended before the loss keeps its first
    schedule. When a stored evaluation is not what the search asks for again, it starts again from
    generation 0 instead (and says so in log.txt), still ending identical."""
    import shutil

    from gripperopt import optimize
    from gripperopt import extend

    full, run = _full_and_stopped(
        tmp_path, monkeypatch, config(preset=preset, n_gen=4, algorithm={"initial_population": start}), stop_after=1
    )
    tampered = tmp_path / "tampered"
    shutil.copytree(run, tampered)
    (run / store.CHECKPOINT).unlink()
    before, t_resume = stamps(run), time.time_ns()
    counting = CountingRunner()
    resume(run, runner=counting, progress=False)
    assert counting.generations == [2, 3]
    assert (
        "resumed after generation 2 of 4 with no checkpoint: its state rebuilt from the Parquet files"
        in (run / "log.txt").read_text()
    )
    assert_resumed_after(run, before, 2, t_resume, 4)
    ref4 = contents(full)
    assert_same(ref4, contents(run))
    # extended (4 -> 5) with and without the checkpoint: the same fifth generation
    extend(full, 5)
    resume(full, runner=SerialRunner(), progress=False)
    extend(run, 5)
    (run / store.CHECKPOINT).unlink()
    store.write_status(run, dataclasses.replace(store.read_status(run), finished=False))
    from gripperopt import config_from_run

    rebuilt, _ = optimize._replay(run, config_from_run(run), 4)
    assert getattr(rebuilt.survival, "n_gen", 4) == 4  # the eps schedule of the run's first length, not 5
    counting = CountingRunner()
    resume(run, runner=counting, progress=False)
    assert counting.generations == [4], counting.generations  # rebuilt, not started again
    assert_same(contents(full), contents(run))
    # a stored design that the search does not ask for again: no rebuild, generation 0 again
    (tampered / store.CHECKPOINT).unlink()
    f = store.gen_file(tampered, "evaluations", 1)
    t = pq.read_table(f)
    col = t.column_names.index("L1")
    pq.write_table(t.set_column(col, "L1", [[v + 1e-9 for v in t.column("L1").to_pylist()]]), f)
    counting = CountingRunner()
    resume(tampered, runner=counting, progress=False)
    assert counting.generations == [0, 1, 2, 3]
    log = (tampered / "log.txt").read_text()
    assert "resumed with no checkpoint, and the designs of" in log and "starting again from generation 0" in log
    assert_same(ref4, contents(tampered))


def test_each_progress_line_is_written_whole(tmp_path, monkeypatch):
    """Every progress line reaches stderr in one write with its newline: print() writes the text and
    its end apart, and a Ctrl-C between the two glued the interruption's message onto the line's end
    (test_sigint_exits_130_with_one_line_and_resumes failed so once in a .ci/run, 2026-12-24)."""
    writes: list[str] = []

    class Recorder:
        def write(self, s: str) -> int:
            writes.append(s)
            return len(s)

        def flush(self) -> None:
            pass

    monkeypatch.setattr(sys, "stderr", Recorder())
    run_optimization(config(), tmp_path / "run", runner=SerialRunner(), progress=True)
    monkeypatch.undo()
    lines = [w for w in writes if "[fixed] gen " in w]
    assert len(lines) == GENS, f"expected {GENS} progress lines, got {len(lines)}: {writes}"
    bad = [w for w in writes if w and not w.endswith("\n")]
    assert not bad, f"expected every write to stderr to end its line, got {bad}"
