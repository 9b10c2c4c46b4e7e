"""checkpoint.capture and restore on a small NSGA-II (the run's make_algorithm, a 3-variable toy
problem, no simulation; under 2 s): what a checkpoint holds comes back into a fresh algorithm
exactly, through store's .npz file, and one that does not fit is refused (issue 34: the mutation
score's survivors)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pymoo.core.problem import Problem

import gripperopt as g
from gripperopt import checkpoint, store

make_algorithm, AlgorithmSettings = g.algorithm.make_algorithm, g.algorithm.AlgorithmSettings

SETTINGS = AlgorithmSettings(pop_size=8, n_gen=4, constraint_handling="epsilon")


class Toy(Problem):
    def __init__(self, n_var: int = 3):
        super().__init__(n_var=n_var, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X.sum(axis=1), ((1 - X) ** 2).sum(axis=1)])
        out["G"] = (0.8 - X[:, 0])[:, None]


def _algorithm(n_var: int = 3, *, generations: int = 0, seed: int = 7):
    alg = make_algorithm(SETTINGS)
    alg.setup(Toy(n_var), termination=("n_gen", SETTINGS.n_gen), seed=seed)
    for _ in range(generations):
        alg.next()
    return alg


def _numpy_state_mid_stream() -> tuple:
    """numpy's global state at a position that is not a fresh seed's, with a cached Gaussian."""
    np.random.seed(11)
    np.random.random(5)
    np.random.standard_normal()  # draws two, keeps one: has_gauss = 1
    state = np.random.get_state()
    assert state[3] == 1 and 0 < state[2] < 624, state[2:]
    return state


def _members(alg) -> list[dict]:
    return [dict(ind.data) for ind in alg.pop]


def test_a_checkpoint_through_its_file_restores_every_member_the_rngs_and_the_survival(tmp_path):
    alg = _algorithm(generations=2)
    np_state = _numpy_state_mid_stream()
    members = _members(alg)
    assert any("rank" not in d for d in members) and any("rank" in d for d in members), members  # both kinds
    state = checkpoint.capture(alg, generation=1, elapsed_s=2.5, evaluations=16)
    store.write_checkpoint(tmp_path, state)
    back = store.read_checkpoint(tmp_path)
    assert back is not None

    np.random.seed(0)  # the state to be restored is not the one left behind
    fresh = _algorithm(seed=99)
    fresh.survival.eps0, fresh.survival.n_gen = 123.0, 99
    rows = [{"i": i} for i in range(len(alg.pop))]
    checkpoint.restore(fresh, back, rows)

    for k in ("X", "F", "G", "CV"):
        assert np.array_equal(fresh.pop.get(k), alg.pop.get(k)), (
            f"{k}: got {fresh.pop.get(k)}, expected {alg.pop.get(k)}"
        )
    got = [{k: v for k, v in d.items() if k != "row"} for d in _members(fresh)]
    assert got == members, f"member data: got {got}, expected {members}"
    assert [ind.data["row"] for ind in fresh.pop] == rows
    assert fresh.random_state.bit_generator.state == alg.random_state.bit_generator.state
    now = np.random.get_state()
    assert now[0] == np_state[0] and np.array_equal(now[1], np_state[1]) and now[2:] == np_state[2:], (
        f"numpy's global state: got pos, has_gauss, gauss {now[2:]}, expected {np_state[2:]}"
    )
    assert (fresh.survival.eps0, fresh.survival.n_gen) == (alg.survival.eps0, SETTINGS.n_gen)
    assert (fresh.n_iter, fresh.evaluator.n_eval) == (alg.n_iter, alg.evaluator.n_eval)
    assert np.array_equal(fresh.opt.get("X"), alg.opt.get("X")), "the optimum is made again from the population"
    # and the two go on alike
    fresh.next()
    alg.next()
    assert np.array_equal(fresh.pop.get("X"), alg.pop.get("X"))


def test_the_meta_of_a_checkpoint_is_json_and_names_where_the_run_stands():
    alg = _algorithm(generations=2)
    state = checkpoint.capture(
        alg, generation=1, elapsed_s=2.5, evaluations=16, np_random_state=_numpy_state_mid_stream()
    )
    meta = json.loads(json.dumps({k: v for k, v in state.items() if k != "members"}, allow_nan=False))
    assert (meta["generation"], meta["elapsed_s"], meta["evaluations"]) == (1, 2.5, 16)
    assert meta["survival"] == {"eps0": alg.survival.eps0, "n_gen": SETTINGS.n_gen}
    assert sorted(meta["evaluated"]) == sorted(alg.pop[0].evaluated)
    alg.survival.eps0 = None  # a survival that has not yet seen a population: no eps0 to keep
    assert checkpoint.capture(alg, generation=1, elapsed_s=0.0, evaluations=0)["survival"]["eps0"] is None


def test_from_pickled_is_capture_of_the_pickled_algorithm():
    alg = _algorithm(generations=1)
    np_state = _numpy_state_mid_stream()
    old = {"algorithm": alg, "np_random_state": np_state, "generation": 0, "elapsed_s": 1.0, "evaluations": 8}
    a = checkpoint.from_pickled(old)
    b = checkpoint.capture(alg, generation=0, elapsed_s=1.0, evaluations=8, np_random_state=np_state)
    assert {k: v for k, v in a.items() if k != "members"} == {k: v for k, v in b.items() if k != "members"}
    assert a["members"].keys() == b["members"].keys()
    assert all(np.array_equal(a["members"][k], b["members"][k]) for k in a["members"])


def test_a_checkpoint_that_does_not_fit_the_run_is_refused():
    alg = _algorithm(generations=1)
    state = checkpoint.capture(alg, generation=0, elapsed_s=0.0, evaluations=8)
    rows = [{}] * len(alg.pop)
    with pytest.raises(checkpoint.CheckpointError, match="has 3 variables; the run's problem has 4"):
        checkpoint.restore(_algorithm(4), state, rows)
    with pytest.raises(checkpoint.CheckpointError, match="8 members; the population file has 7 rows"):
        checkpoint.restore(_algorithm(), state, rows[:-1])
    odd = {**state, "survival": {**state["survival"], "eps_max": 1.0}}
    with pytest.raises(checkpoint.CheckpointError, match="eps_max"):
        checkpoint.restore(_algorithm(), odd, rows)


def test_jsonable_turns_numpy_integers_and_keys_into_json():
    got = checkpoint._jsonable({1: np.int64(3), "a": {"b": np.uint32(2), "c": "x"}})
    assert got == {"1": 3, "a": {"b": 2, "c": "x"}} and type(got["1"]) is int and type(got["a"]["b"]) is int, got


def test_an_atomic_write_makes_its_folders_leaves_no_descriptor_and_no_temporary(tmp_path):
    """store's atomic write (every run file, the checkpoint included): into folders not made yet; 200
    writes leave no file descriptor open; a write that fails leaves the old file and no .tmp."""
    import os

    target = tmp_path / "run" / "population" / "gen_00000.bin"
    fds = len(os.listdir("/proc/self/fd"))
    for i in range(200):
        store.write_bytes_atomic(target, b"%d" % i)
    assert target.read_bytes() == b"199"
    assert len(os.listdir("/proc/self/fd")) <= fds, "the atomic writes left file descriptors open"

    def fails(tmp):
        with open(tmp, "wb") as f:
            f.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        store._atomic(target, fails)
    assert target.read_bytes() == b"199" and sorted(p.name for p in target.parent.iterdir()) == [target.name]


def test_a_data_checkpoint_replaces_an_old_pickled_one_and_stale_temporaries_are_removed(tmp_path):
    (tmp_path / store.PICKLED_CHECKPOINT).write_bytes(b"old")
    alg = _algorithm(generations=1)
    store.write_checkpoint(tmp_path, checkpoint.capture(alg, generation=0, elapsed_s=0.0, evaluations=8))
    assert not (tmp_path / store.PICKLED_CHECKPOINT).exists() and (tmp_path / store.CHECKPOINT).is_file()
    # what a kill between a write and its rename leaves: hidden .NAME.*.tmp files, anywhere in the run
    (tmp_path / "population").mkdir()
    stale = [tmp_path / ".status.json.x1.tmp", tmp_path / "population" / ".gen_00001.parquet.y2.tmp"]
    kept = [tmp_path / "notes.tmp", tmp_path / "population" / "gen_00000.parquet"]
    for p in stale + kept:
        p.write_bytes(b"")
    assert store.remove_stale_temporaries(tmp_path) == 2
    assert not any(p.exists() for p in stale) and all(p.exists() for p in kept)


def test_a_checkpoint_holding_an_object_array_is_refused_unread(tmp_path):
    """checkpoint.npz is read with allow_pickle=False: an object array (which unpickles code) in it
    is a damaged checkpoint, one line."""
    alg = _algorithm(generations=1)
    state = checkpoint.capture(alg, generation=0, elapsed_s=0.0, evaluations=8)
    store.write_checkpoint(tmp_path, state)
    with np.load(tmp_path / store.CHECKPOINT) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["X"] = np.array([object()] * 2, dtype=object)
    np.savez(tmp_path / store.CHECKPOINT, **arrays, allow_pickle=True)
    with pytest.raises(store.RunError, match="is damaged and cannot be read") as e:
        store.read_checkpoint(tmp_path)
    assert "\n" not in str(e.value)


def test_an_old_pickled_checkpoint_is_read_only_when_trusted(tmp_path):
    import pickle

    alg = _algorithm(generations=1)
    np_state = _numpy_state_mid_stream()
    old = {"algorithm": alg, "np_random_state": np_state, "generation": 0, "elapsed_s": 1.0, "evaluations": 8}
    (tmp_path / store.PICKLED_CHECKPOINT).write_bytes(pickle.dumps(old))
    with pytest.raises(store.RunError, match="--trust-pickle"):
        store.read_checkpoint(tmp_path)
    got = store.read_checkpoint(tmp_path, trust_pickle=True)
    want = checkpoint.from_pickled(old)
    assert got is not None and {k: v for k, v in got.items() if k != "members"} == {
        k: v for k, v in want.items() if k != "members"
    }
    assert store.read_checkpoint(tmp_path / "nothing-here") is None


def test_an_extended_run_started_with_the_n_gen_of_its_first_extension(tmp_path):
    """The epsilon schedule's length after extends: the N of log.txt's first "extended from N to M
    generations"; config.toml's n_gen when the run was never extended or has no log."""
    assert store.started_n_gen(tmp_path, 8) == 8  # no log.txt
    (tmp_path / store.LOG).write_text("2026-12-23 10:00:00 started\n")
    assert store.started_n_gen(tmp_path, 8) == 8
    with open(tmp_path / store.LOG, "a") as f:
        f.write(
            "2026-12-23 10:05:00 extended from 4 to 6 generations\n2026-12-23 10:09:00 extended from 6 to 8 generations\n"
        )
    assert store.started_n_gen(tmp_path, 8) == 4, store.started_n_gen(tmp_path, 8)


@pytest.mark.parametrize("state", [["not", "a", "dict"], {"generation": 0}, {"algorithm": None}])
def test_a_pickled_checkpoint_without_a_runs_state_is_one_line(tmp_path, state):
    import pickle

    (tmp_path / store.PICKLED_CHECKPOINT).write_bytes(pickle.dumps(state))
    with pytest.raises(store.RunError, match="does not hold a run's state"):
        store.read_checkpoint(tmp_path, trust_pickle=True)
