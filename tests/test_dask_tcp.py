"""A real Dask cluster over TCP: `dask scheduler` and `dask worker` processes on 127.0.0.1, as the
README starts them; one worker process is killed with SIGKILL in the middle of the run, its
nanny starts another, and the run ends identical to a serial one."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from test_optimize_runs import POP, assert_feasible_fixture, assert_same, config, contents

from gripperopt import DaskRunner, SerialRunner, run_optimization, store

DASK = Path(sys.executable).with_name("dask")
GENS = 6
KILL_AT = 2  # kill a worker once this many generations are stored
START_S = 90.0  # s: the cluster starts (2 cores shared)
RUN_S = 180.0  # s: the run ends


def _wait(pred, timeout, what):
    t0 = time.time()
    while time.time() - t0 < timeout:
        v = pred()
        if v:
            return v
        time.sleep(0.01)
    raise AssertionError(f"expected {what} within {timeout:g} s")


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and 2 single-threaded workers (each under its nanny), in their own process group."""
    if not DASK.exists():
        pytest.fail(f"expected the dask command next to the Python interpreter, at {DASK}")
    sched_file = tmp_path / "scheduler.json"
    procs = []
    logs = []

    def start(*args, name):
        log = open(tmp_path / f"{name}.log", "w")
        logs.append(log)
        procs.append(subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT, start_new_session=True))

    try:
        start(
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
            name="scheduler",
        )
        address = _wait(
            lambda: sched_file.exists() and json.loads(sched_file.read_text() or "{}").get("address"),
            START_S,
            "the scheduler to write its address",
        )
        start(
            "worker",
            address,
            "--nthreads",
            "1",
            "--nworkers",
            "2",
            "--host",
            "127.0.0.1",
            "--no-dashboard",
            "--memory-limit",
            "0",
            "--death-timeout",
            "60",
            name="workers",
        )
        from dask.distributed import Client

        with Client(address, timeout=START_S) as client:
            client.wait_for_workers(2, timeout=START_S)
            yield client
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        for log in logs:
            log.close()


def test_sigkill_of_a_tcp_worker_mid_run_ends_identical_to_a_serial_run(cluster, tmp_path):
    client = cluster
    reference = tmp_path / "serial"
    run_optimization(config(n_gen=GENS), reference, runner=SerialRunner(), progress=False)
    assert_feasible_fixture(reference, GENS)

    run = tmp_path / "dask"
    failure = []

    def go():
        try:
            run_optimization(config(n_gen=GENS), run, runner=DaskRunner(client=client), progress=False)
        except BaseException as e:  # noqa: BLE001 - reported by the test below
            failure.append(e)

    t = threading.Thread(target=go, daemon=True)
    t.start()

    def busy_worker():
        if (st := store.read_status(run) if (run / "status.json").exists() else None) is None:
            return None
        if st.generations_done < KILL_AT:
            return None
        busy = [w for w, keys in client.processing().items() if keys]
        return busy[0] if busy else None

    addr = _wait(busy_worker, RUN_S, f"a worker busy after generation {KILL_AT}")
    pid = client.run(os.getpid, workers=[addr])[addr]
    done_at_kill = store.read_status(run).generations_done
    os.kill(pid, signal.SIGKILL)
    assert KILL_AT <= done_at_kill < GENS, f"expected the kill mid-run, after {done_at_kill} of {GENS} generations"
    t.join(RUN_S)
    assert not t.is_alive(), f"the run did not end within {RUN_S:g} s of the worker's death"
    assert not failure, f"the run failed after the worker's death: {failure[0]!r}"
    # the nanny started a new worker process in place of the killed one
    pids = _wait(
        lambda: len(client.scheduler_info()["workers"]) == 2 and list(client.run(os.getpid).values()),
        START_S,
        "2 workers again after the kill",
    )
    assert pid not in pids, f"the killed worker {pid} is still listed: {pids}"
    assert store.open_run(run).finished and store.read_status(run).evaluations == GENS * POP
    assert_same(contents(reference), contents(run))
