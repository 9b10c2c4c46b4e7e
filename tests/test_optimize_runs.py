"""Optimisation runs on the real simulator, tiny: determinism, runners, kill and resume."""

import dataclasses
import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from gripperopt import store
from gripperopt import make_config, resume, run_optimization
from gripperopt import DaskRunner, LocalPoolRunner, SerialRunner

POP, GENS, SEED = 8, 3, 5
CLI = [sys.executable, "-m", "gripperopt"]


def contents(run: Path) -> dict:
    """Every Parquet file of a run without the timing column, plus the Pareto designs."""
    out = {}
    for f in sorted(run.rglob("*.parquet")):
        t = pq.read_table(f)
        out[str(f.relative_to(run))] = t.drop_columns(["eval_time_s"]).to_pydict()
    for f in sorted((run / "pareto").glob("design_*.json")):
        out[str(f.relative_to(run))] = f.read_text()
    return out


def assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        assert repr(a[k]) == repr(b[k]), k  # repr: NaN == NaN


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    run = tmp_path_factory.mktemp("ref") / "run"
    run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED), run, runner=SerialRunner(), progress=False)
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


def test_same_seed_same_result_and_pool_sizes(reference, tmp_path):
    cfg = make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED)
    with LocalPoolRunner(1) as r1:
        run_optimization(cfg, tmp_path / "w1", runner=r1, progress=False)
    with LocalPoolRunner(2) as r2:
        run_optimization(cfg, tmp_path / "w2", runner=r2, progress=False)
    ref = contents(reference)
    assert_same(ref, contents(tmp_path / "w1"))
    assert_same(ref, contents(tmp_path / "w2"))
    run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED + 1), tmp_path / "other",
                     runner=SerialRunner(), progress=False)
    assert contents(tmp_path / "other") != ref


def test_dask_local_cluster_same_result(reference, tmp_path):
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED), tmp_path / "dask",
                         runner=DaskRunner(client=client), progress=False)
    assert_same(contents(reference), contents(tmp_path / "dask"))


def test_worker_death_is_survived(reference, tmp_path, monkeypatch):
    flag = tmp_path / "died"
    monkeypatch.setenv("GRIPPEROPT_TEST_WORKER_EXIT", f"{flag}:1:3")  # design 3 of generation 1
    run = tmp_path / "run"
    with LocalPoolRunner(2) as r:
        run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED), run, runner=r, progress=False)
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


def test_kill_9_then_resume(tmp_path):
    gens = 6
    args = ["optimize", "--mode", "fixed", "--pop", str(POP), "--gens", str(gens), "--seed", str(SEED),
            "--workers", "1", "--quiet"]
    full = tmp_path / "full"
    subprocess.run(CLI + args + ["--out", str(full)], check=True, capture_output=True)
    killed = tmp_path / "killed"
    p = subprocess.Popen(CLI + args + ["--out", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # wait until it is working, then kill -9 at a random moment within the run
    t0 = time.time()
    while not (killed / "status.json").exists() and time.time() - t0 < 60:
        time.sleep(0.02)
    time.sleep(random.Random().uniform(0.0, 1.0))
    p.send_signal(signal.SIGKILL)
    p.wait()
    # whatever is there is complete: every Parquet file reads, the checkpoint loads
    for f in killed.rglob("*.parquet"):
        pq.read_table(f)
    st = store.read_status(killed)
    assert st is not None
    if (killed / "checkpoint.pkl").exists():  # written before status.json
        assert store.read_checkpoint(killed)["generation"] + 1 >= st.generations_done
    r = subprocess.run(CLI + ["optimize", "--resume", str(killed), "--workers", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert_same(contents(full), contents(killed))
    assert not list(killed.rglob("*.tmp"))
    assert store.open_run(killed).finished


def test_pool_workers_exit_when_the_run_is_killed(tmp_path):
    """kill -9 (or SIGTERM) of a run leaves no pool worker behind waiting for work forever."""
    args = ["optimize", "--mode", "fixed", "--pop", "16", "--gens", "50", "--seed", str(SEED), "--workers", "2",
            "--quiet", "--out", str(tmp_path / "run")]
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
    run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED), run, runner=SerialRunner(), progress=False)
    # rewind: pretend the process died after generation 1
    for kind in ("evaluations", "population"):
        (run / kind / f"gen_{GENS - 1:05d}.parquet").unlink()
    st = store.read_status(run)
    ck = store.read_checkpoint(run)
    # rebuild a generation-1 checkpoint by a fresh 2-generation run with the same seed
    short = tmp_path / "short"
    run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS - 1, seed=SEED), short, runner=SerialRunner(), progress=False)
    state = store.read_checkpoint(short)
    assert state["generation"] == GENS - 2 and ck["generation"] == GENS - 1
    state["algorithm"].termination.n_max_gen = GENS
    state["algorithm"].survival.n_gen = GENS  # the 3-generation run's eps schedule (quick: epsilon)
    store.write_checkpoint(run, state)
    store.write_status(run, dataclasses.replace(st, generations_done=GENS - 1, finished=False))
    resume(run, runner=SerialRunner(), progress=False)
    assert f"resumed after generation {GENS - 1} of {GENS}" in (run / "log.txt").read_text()
    assert_same(contents(reference), contents(run))


@pytest.mark.parametrize("args, field", [
    (["--mode", "sideways", "--out", "X"], "--mode"),
    (["--mode", "fixed", "--out", "X", "--pop", "3"], "pop_size"),
    (["--mode", "fixed", "--out", "X", "--gens", "0"], "n_gen"),
    (["--mode", "fixed", "--out", "X", "--preset", "huge"], "preset"),
    (["--mode", "fixed", "--out", "X", "--config", "bad.toml"], "colour"),
    (["--mode", "fixed", "--out", "RUN"], "already holds a run"),
    (["--resume", "X"], "not a run folder"),
])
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
    (tmp_path / "run.toml").write_text(f'mode = "fixed"\npreset = "quick"\npop_size = {POP}\nn_gen = {GENS}\n'
                                       f'seed = {SEED}\nworkers = 2\n')
    r = subprocess.run(CLI + ["optimize", "--out", str(tmp_path / "r"), "--config", str(tmp_path / "run.toml"),
                              "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert 'runner = "local:2"' in (tmp_path / "r" / "config.toml").read_text()
    assert_same(contents(reference), contents(tmp_path / "r"))
    (tmp_path / "bad.toml").write_text('mode = "fixed"\nscheduler = 8786\n')
    r = subprocess.run(CLI + ["optimize", "--out", str(tmp_path / "b"), "--config", str(tmp_path / "bad.toml")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "scheduler = 8786 is not allowed" in r.stderr, r.stderr


def test_physics_settings_are_recorded_run_settings(reference, tmp_path):
    """|F| is the total contact force by default, springs are linear and the tendon frictionless;
    a run may choose otherwise in its [physics] table. The run records the complete table,
    resume reads it back, and the simulated forces obey it."""
    import math

    import tomllib

    from gripperopt import ConfigError, config_from_run

    assert tomllib.loads((reference / "config.toml").read_text())["physics"] == {
        "force_norm": "total", "spring_torque_max": math.inf, "tendon_friction": 0.0,
        "contact_friction": 0.0, "object_start": "palm"}
    run = tmp_path / "euclid"
    physics = {"force_norm": "euclidean", "tendon_friction": 0.05, "spring_torque_max": 0.5, "contact_friction": 0.0,
               "object_start": "palm"}
    run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=1, seed=SEED, physics=physics), run,
                     runner=SerialRunner(), progress=False)
    assert config_from_run(run).physics == physics
    assert config_from_run(run).numerics.tendon_friction == 0.05
    from gripperopt import build_report

    md = build_report([run], tmp_path / "report", render=False).md_path.read_text()
    for line in ("| physics: force_norm | Euclidean norm of (F0, FL1, FL2, FL3) |",
                 "| physics: spring_torque_max | 0.5 N·m |", "| physics: tendon_friction | mu = 0.05 (capstan law) |"):
        assert line in md, f"the report should show the run's physics: {line}"
    rows = store.read_evaluations(run).to_pylist()
    touched = [(r, o) for r in rows for o in ("box", "cylinder")
               if sum(r[f"{o}_{k}"] for k in ("F0", "FL1", "FL2", "FL3")) > 0.1]
    assert touched, "expected some grasp with contact forces"
    for r, o in touched:
        F = [r[f"{o}_{k}"] for k in ("F0", "FL1", "FL2", "FL3")]
        assert abs(r[f"{o}_norm"] - math.sqrt(sum(f * f for f in F))) < 1e-9, (o, r[f"{o}_norm"], F)
    for bad, msg in (({"force_norm": "l2"}, "force_norm = 'l2' is not known; allowed: total, euclidean"),
                     ({"tendon_friction": 2.0}, "tendon_friction = 2.0 is not allowed; it must be a number in [0, 1]"),
                     ({"contact_friction": -0.1}, "contact_friction = -0.1 is not allowed; it must be a number in [0, 2]"),
                     ({"contact_friction": "high"}, "contact_friction = 'high' is not allowed; it must be a number in [0, 2]"),
                     ({"object_start": "air"}, "object_start = 'air' is not known; allowed: palm, pinch"),
                     ({"spring_torque_max": 0}, "spring_torque_max = 0 is not allowed"),
                     ({"spring": 1}, "physics.spring is not a known setting")):
        with pytest.raises(ConfigError, match=msg.replace("[", r"\[").replace("]", r"\]")):
            make_config(mode="fixed", physics=bad)


@pytest.mark.parametrize("bad, msg", [
    ({"elite_share": 0.7}, "elite_share = 0.7 is not allowed; it must be a number in [0, 0.5]"),
    ({"eps_power": 0}, "eps_power = 0 is not allowed; it must be a number in [0.1, 20]"),
    ({"selection": "roulette"}, "selection = 'roulette' is not known; allowed: random, tournament"),
    ({"elites": 1}, "algorithm.elites is not a known setting"),
    ({"stiffness_base": 0.5}, "stiffness_base = 0.5 is not allowed; it must be a number in [1, 1e+06]"),
    ({"decision_crowding": -1}, "decision_crowding = -1 is not allowed; it must be a number in [0, 100]"),
])
def test_a_bad_algorithm_setting_is_one_line_naming_it(bad, msg):
    import re

    from gripperopt import ConfigError

    with pytest.raises(ConfigError, match=re.escape(msg)):
        make_config(mode="fixed", algorithm=bad)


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
        run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED), run, runner=SerialRunner())
    assert (e.value.done, e.value.n_gen) == (1, GENS)
    assert str(e.value) == f"interrupted after generation 1 of {GENS}; resume with: gripperopt optimize --resume {run}"
    assert f"interrupted after generation 1 of {GENS}" in (run / "log.txt").read_text()
    assert store.read_status(run).generations_done == 1 and not store.open_run(run).finished
    monkeypatch.undo()
    resume(run, runner=SerialRunner(), progress=False)
    assert_same(contents(reference), contents(run))


INT_GENS = 20


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory):
    run = tmp_path_factory.mktemp("long") / "run"
    run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=INT_GENS, seed=SEED), run, runner=SerialRunner(),
                     progress=False)
    return run


@pytest.mark.parametrize("target, workers", [("group", 2), ("process", 1)])
def test_sigint_exits_130_with_one_line_and_resumes(long_reference, tmp_path, target, workers):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it, or to the process alone):
    exit 130, one line naming the generation and the resume command, a log entry, no
    tracebacks from the workers; resuming ends identical to an uninterrupted run."""
    import json
    import os

    run = tmp_path / "run"
    args = ["optimize", "--mode", "fixed", "--pop", str(POP), "--gens", str(INT_GENS), "--seed", str(SEED),
            "--workers", str(workers), "--out", str(run)]
    # A foreground process gets SIGINT's default action; a test run from a background job of a
    # non-interactive shell (as CI may do) inherits SIGINT ignored, so restore the default in the child.
    p = subprocess.Popen(CLI + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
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
    r = subprocess.run(CLI + ["optimize", "--resume", str(run), "--workers", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert_same(contents(long_reference), contents(run))


def test_extend_a_finished_run(reference, tmp_path):
    """`optimize --resume DIR --gens N` continues a finished run to N generations, identical to
    a run asked for N from the start (for the paper's feasibility-first survival; an epsilon run
    keeps the eps schedule of its first length, see test_optimize_algorithm)."""
    reference = tmp_path / "reference"
    run_optimization(make_config(mode="fixed", preset="paper", pop_size=POP, n_gen=GENS, seed=SEED), reference,
                     runner=SerialRunner(), progress=False)
    run = tmp_path / "run"
    run_optimization(make_config(mode="fixed", preset="paper", pop_size=POP, n_gen=GENS - 1, seed=SEED), run,
                     runner=SerialRunner(), progress=False)
    assert store.open_run(run).finished
    r = subprocess.run(CLI + ["optimize", "--resume", str(run), "--gens", str(GENS - 2)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"--gens (n_gen) = {GENS - 2} is not allowed" in r.stderr and f"at least its n_gen = {GENS - 1}" in r.stderr
    r = subprocess.run(CLI + ["optimize", "--resume", str(run), "--gens", str(GENS), "--workers", "1", "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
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
        run_optimization(make_config(mode="fixed", pop_size=POP, n_gen=GENS, seed=SEED), study / "fixed",
                         runner=SerialRunner())
    monkeypatch.undo()
    run_optimization(make_config(mode="variable", pop_size=POP, n_gen=2, seed=SEED), study / "variable",
                     runner=SerialRunner(), progress=False)
    r = subprocess.run(CLI + ["study", "--out", str(study), "--no-render", "--workers", "1", "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"{study / 'fixed'}: resuming after generation 1 of {GENS}" in r.stdout
    assert f"{study / 'variable'}: already finished, kept" in r.stdout
    assert store.open_run(study / "fixed").finished and (study / "report" / "report.html").is_file()
    assert_same(contents(reference), contents(study / "fixed"))


def test_study_again_with_other_settings_is_refused(tmp_path):
    """`gripperopt study` on a folder whose runs have other settings than the flags given now
    refuses in one line (it used to resume with the old ones and ignore the flags)."""
    from gripperopt import optimize

    study = tmp_path / "study"
    for mode in ("fixed", "variable"):
        optimize.prepare_run(make_config(mode=mode, pop_size=POP, n_gen=GENS, seed=1), study / mode, runner_name="serial")
    for args, words in [(["--gens", "7"], ["--gens = 7 differs from the run", "which has 3", "--resume"]),
                        (["--pop", "10"], ["--pop = 10 differs", "which has 8"]),
                        (["--preset", "paper"], ["--preset = paper differs", "which has quick"]),
                        (["--robust-samples", "2"], ["--robust-samples = 2 differs", "which has 0"])]:
        r = subprocess.run(CLI + ["study", "--out", str(study), "--no-render", "--quiet", *args],
                           capture_output=True, text=True)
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
    lines = [ln for ln in text.splitlines() if not ln.split("=")[0].strip() in ("selection", "constraint_handling",
                                                                                "eps_until", "eps_power",
                                                                                "elite_share", "stiffness_base",
                                                                                "decision_crowding")]
    (old / "config.toml").write_text("\n".join(lines) + "\n")
    assert 'constraint_handling = "epsilon"' in text and "constraint_handling" not in (old / "config.toml").read_text()
    assert config_from_run(old).algorithm.constraint_handling == "feasibility-first"
    d = optimize.read_config_file(old / "config.toml")
    cfg = optimize.make_config(mode=d["mode"], preset=d["preset"], algorithm=d["algorithm"])
    assert cfg.algorithm.constraint_handling == "feasibility-first" and cfg.algorithm.selection == "random"
    assert cfg.algorithm.elite_share == 0.0 and config_from_run(old).algorithm.elite_share == 0.0
    assert cfg.algorithm.stiffness_base == 1.0 and config_from_run(old).algorithm.stiffness_base == 1.0
    assert cfg.algorithm.decision_crowding == 0.0 and config_from_run(old).algorithm.decision_crowding == 0.0
