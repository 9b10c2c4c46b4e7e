"""The compiled static solve against the Python one (bit for bit), its fallback, and the BLAS-free
pseudo-inverse against numpy's."""

from __future__ import annotations

import ast
import ctypes
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gripperopt
from gripperopt import GraspSimulator, compile_grasp_model
from gripperopt import linalg, native

# linalg.pinv_rows against np.linalg.pinv: the largest entry difference relative to the largest
# entry, for matrices of condition number <= 1e4 (both are backward stable: ~cond x eps apart).
PINV_REL_TOL = 1e-11
RCOND = 1e-10
N_RANDOM = 14  # seeded random designs, with the first 6 shipped feasible ones: 20 designs x 2 grasps

ROOT = Path(__file__).resolve().parents[1]
needs_native = pytest.mark.skipif(native.library() is None, reason=native.status())


def _designs():
    return (
        list(gripperopt.feasible_designs()[:6])
        + list(gripperopt.random_designs(N_RANDOM // 2, "variable", seed=23))
        + list(gripperopt.random_designs(N_RANDOM // 2, "fixed", seed=24))
    )


def _bits(x) -> list[str]:
    """Every float of a result as float.hex (NaN-safe exact comparison)."""
    return [float(v).hex() for v in np.ravel(np.asarray(x, dtype=float))]


def _simulator(design, obj, use_native: bool, numerics=None) -> GraspSimulator:
    """A simulator of ``design`` and ``obj`` on the compiled static solve or the Python one."""
    sim = GraspSimulator(compile_grasp_model(design, obj, numerics=numerics), numerics=numerics)
    if not use_native:
        sim._native = None
    assert (sim._native is not None) == use_native
    return sim


def _settled(design, use_native: bool) -> GraspSimulator:
    """``_simulator`` of the cylinder, settled at 5 N from the open hand."""
    sim = _simulator(design, "cylinder", use_native)
    sim.reset()
    sim.settle(5.0)
    return sim


def _solve(design, obj, use_native: bool):
    sim = _simulator(design, obj, use_native)
    return sim, sim.solve()


@needs_native
@pytest.mark.parametrize("obj", ["box", "cylinder"])
def test_compiled_and_python_static_solve_give_the_same_bits(obj):
    compared = feasible = 0
    for i, design in enumerate(_designs()):
        sim_c, c = _solve(design, obj, True)
        sim_p, p = _solve(design, obj, False)
        where = f"design {i}, {obj}"
        assert c.feasible == p.feasible and c.reason == p.reason, where
        assert _bits(c.F_A) == _bits(p.F_A), f"{where}: F_A {c.F_A!r} (C) != {p.F_A!r} (Python)"
        assert _bits([c.forces[k] for k in sorted(c.forces)]) == _bits([p.forces[k] for k in sorted(p.forces)]), where
        assert _bits(c.q) == _bits(p.q) and _bits(c.object_z) == _bits(p.object_z), where
        assert (c.forwards, c.steps) == (p.forwards, p.steps), (
            f"{where}: forwards/steps {c.forwards, c.steps} != {p.forwards, p.steps}"
        )
        assert _bits(sim_c.d.qpos) == _bits(sim_p.d.qpos), where
        compared += 1
        feasible += c.feasible
    assert compared == 20
    assert feasible >= 6, f"only {feasible} feasible grasps compared: the comparison needs full searches"


@needs_native
def test_compiled_static_solve_keeps_the_same_operator_and_state():
    """One static solve from a settled state, both paths: the same qpos, forwards and _J_pinv."""
    design = gripperopt.feasible_designs()[0]
    out = []
    for use_native in (True, False):
        sim = _settled(design, use_native)
        before = sim.forwards
        ok = sim.static_solve()
        assert sim._J_pinv is not None and sim._J_pinv.shape == (sim._nv, sim._nv)
        out.append((ok, sim.forwards - before, _bits(sim.d.qpos), _bits(sim._J_pinv)))
    assert out[0][0] and out[0] == out[1]


@needs_native
def test_a_warm_static_solve_is_the_same_in_both_kernels_and_lands_where_a_cold_one_does():
    """The slow close starts each step's static solve from the last state's Newton operator
    (``static_solve(warm=...)``): from a settled state at 5 N solved cold, the tension raised 2 %,
    the warm solve gives the same qpos, forwards and operator in C and in Python, lands within Q_TOL
    of the cold solve from the same start, and needs fewer mj_forward calls than it (it skips the
    Jacobian's finite differences)."""
    Q_TOL = 1e-7  # rad (m for the object): both stop within static_tol (1e-8 N·m), got 1.7e-8 apart
    design = gripperopt.feasible_designs()[0]
    out = {}
    for use_native in (True, False):
        sim = _settled(design, use_native)
        assert sim.static_solve()
        warm, start = sim._J_pinv.copy(), sim.d.qpos.copy()
        sim._set_tension(5.1)
        runs = {}
        for name, op in (("cold", None), ("warm", warm)):
            sim.d.qpos[:] = start
            before = sim.forwards
            ok = sim.static_solve(op)
            assert ok, f"{name} solve did not converge ({'C' if use_native else 'Python'})"
            runs[name] = (sim.forwards - before, sim.d.qpos.copy(), sim._J_pinv.copy())
        out[use_native] = runs
    c, p = out[True]["warm"], out[False]["warm"]
    assert c[0] == p[0] and _bits(c[1]) == _bits(p[1]) and _bits(c[2]) == _bits(p[2]), "C and Python warm solves differ"
    cold = out[True]["cold"]
    dq = float(np.abs(c[1] - cold[1]).max())
    assert dq <= Q_TOL, f"warm and cold solves {dq:.3g} apart (allowed {Q_TOL})"
    assert c[0] < cold[0], f"the warm solve took {c[0]} forwards, the cold one {cold[0]}"


@needs_native
@pytest.mark.parametrize("obj", ["box", "cylinder"])
def test_the_slow_close_gives_the_same_bits_with_either_kernel(obj):
    """The slow close (warm static solves, drops, light states) on 3 shipped designs: the same F_A,
    forces, state, forwards and steps from the compiled kernels and from Python."""
    num = gripperopt.default_config(closing="slow", check_unique=False)
    for i, design in enumerate(gripperopt.feasible_designs()[:3]):
        got = []
        for use_native in (True, False):
            r = _simulator(design, obj, use_native, num).solve()
            got.append((r.feasible, r.reason, _bits(r.F_A), _bits(r.q), _bits(r.object_z), r.forwards, r.steps))
        assert got[0] == got[1], (
            f"shipped {i}, {obj}: C {got[0][:3]} / {got[0][5:]}, Python {got[1][:3]} / {got[1][5:]}"
        )


@needs_native
def test_compiled_pinv_is_the_python_pinv_bit_for_bit():
    lib = native.library()
    rng = np.random.default_rng(5)
    for shape in [(7, 4), (7, 7), (4, 7), (3, 1)] * 5:
        a = rng.normal(size=shape) * 10.0 ** rng.uniform(-4, 4, size=shape[1])
        a[:, rng.integers(shape[1])] *= rng.choice([0.0, 1e-12, 1.0])
        out = np.zeros(shape[::-1])
        ac = np.ascontiguousarray(a)
        dbl = ctypes.POINTER(ctypes.c_double)
        lib.gripperopt_pinv(ac.ctypes.data_as(dbl), shape[0], shape[1], RCOND, out.ctypes.data_as(dbl))
        assert _bits(out) == _bits(linalg.pinv_rows(a.tolist(), RCOND))


def _pinv_cases():
    rng = np.random.default_rng(7)
    cases = []
    for shape in [(7, 4), (7, 7), (4, 7), (3, 3)]:
        u, _ = np.linalg.qr(rng.normal(size=(shape[0], shape[0])))
        v, _ = np.linalg.qr(rng.normal(size=(shape[1], shape[1])))
        k = min(shape)
        s = np.logspace(0, -4, k) * 10.0 ** rng.uniform(-3, 3)  # condition number 1e4
        cases.append(("full rank", u[:, :k] @ np.diag(s) @ v[:, :k].T))
    low = rng.normal(size=(7, 2)) @ rng.normal(size=(2, 4))  # rank 2 of 4 (the rest ~1e-16 of the largest)
    cases.append(("rank 2", low))
    zero_col = rng.normal(size=(7, 4))
    zero_col[:, 3] = 0.0  # the object's column where nothing touches it
    cases.append(("zero column", zero_col))
    dup = rng.normal(size=(7, 4))
    dup[:, 2] = dup[:, 1]
    cases.append(("two equal columns", dup))
    cases.append(("zero", np.zeros((7, 4))))
    return cases


@pytest.mark.parametrize("label,a", _pinv_cases(), ids=lambda x: x if isinstance(x, str) else "")
def test_pinv_matches_numpy(label, a):
    got = np.array(linalg.pinv_rows(a.tolist(), RCOND))
    want = np.linalg.pinv(a, rcond=RCOND)
    assert got.shape == want.shape
    scale = max(float(np.abs(want).max()), 1e-300)
    err = float(np.abs(got - want).max()) / scale
    assert err <= PINV_REL_TOL or (not want.any() and not got.any()), f"{label}: relative difference {err:.3g}"


def test_python_path_is_forced_by_the_environment_variable():
    code = (
        "import gripperopt; from gripperopt import native; "
        "from gripperopt import GraspSimulator, compile_grasp_model; "
        "sim = GraspSimulator(compile_grasp_model(gripperopt.feasible_designs()[0], 'cylinder')); "
        "r = sim.solve(); print(native.status()); print(sim._native is None, r.feasible, r.F_A.hex(), r.forwards)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=dict(os.environ, GRIPPEROPT_NATIVE="0"),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    assert out[0] == (
        "static solve, contact sums and start-height gaps: Python (the compiled ones are not used: "
        "GRIPPEROPT_NATIVE=0 forces it)"
    )
    forced_python, feasible, fa_hex, forwards = out[1].split()
    assert forced_python == "True" and feasible == "True"
    sim, r = _solve(gripperopt.feasible_designs()[0], "cylinder", native.library() is not None)
    assert (fa_hex, int(forwards)) == (r.F_A.hex(), r.forwards)


def test_missing_library_falls_back_with_one_line(monkeypatch):
    monkeypatch.setattr(native, "library_path", lambda: None)
    try:
        assert native.reload() is None
        line = native.status()
        assert line.startswith(
            "static solve, contact sums and start-height gaps: Python (the compiled ones are not used: "
            "the compiled library _kernels*.so is not built"
        )
        assert "\n" not in line
        sim = GraspSimulator(compile_grasp_model(gripperopt.feasible_designs()[0], "box"))
        assert sim._native is None and sim.solve().feasible
    finally:
        monkeypatch.undo()
        native.reload()


@needs_native
def test_library_built_for_another_mujoco_is_not_used(monkeypatch):
    import mujoco

    monkeypatch.setattr(mujoco, "mj_version", lambda: 9999999)
    try:
        assert native.reload() is None
        line = native.status()
        assert "was built for mujoco" in line and "rebuild it" in line and "\n" not in line
    finally:
        monkeypatch.undo()
        native.reload()
    assert native.library() is not None


@needs_native
def test_library_built_from_older_sources_is_not_called(monkeypatch):
    """A library whose calling convention is not the one native.py declares (built before a
    signature changed, e.g. the static solve's ``warm``) is refused with one line, never called."""
    monkeypatch.setattr(native, "ABI", native.ABI + 1)
    try:
        assert native.reload() is None
        line = native.status()
        assert f"calling convention {native.ABI - 1}, this code needs {native.ABI}" in line, line
        assert "rebuild it" in line and "\n" not in line
    finally:
        monkeypatch.undo()
        native.reload()
    assert native.library() is not None


def test_setup_builds_every_kernel_into_the_library_native_loads():
    """setup.py's one extension is named as native.py looks for it and compiles every C source of
    native.KERNELS, which are the C files next to native.py (a new kernel is named in status())."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    consts = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    assert any(c.startswith("gripperopt.") and c.endswith(f".sim.{native._NAME}") for c in consts)  # the extension
    sim = Path(native.__file__).parent
    sources = {Path(c).name for c in consts if c.startswith("gripperopt/_src/sim/") and c.endswith(".c")}
    assert sources == {c for _, c in native.KERNELS} == {p.name for p in sim.glob("*.c")}
    assert all(name in native.status() for name, _ in native.KERNELS)


def test_bad_environment_value_is_refused(monkeypatch):
    monkeypatch.setenv(native.ENV, "maybe")
    try:
        with pytest.raises(ValueError, match="GRIPPEROPT_NATIVE = 'maybe': allowed are 0"):
            native.reload()
    finally:
        monkeypatch.delenv(native.ENV)
        native.reload()


def test_nan_pinv_input_stops():
    a = [[math.nan, 1.0], [0.0, 1.0], [1.0, 2.0]]
    out = linalg.pinv_rows(a, RCOND)  # terminates; the NaN column is dropped, not spread
    assert len(out) == 2 and len(out[0]) == 3
