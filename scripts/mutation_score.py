#!/usr/bin/env python
"""A mutation score over whole modules: every small mutation of a module's code, each run against
the tests that execute its line (docs/testing.md, "The mutation score").

    python scripts/mutation_score.py opt/store.py fab/springs.py     # paths under gripperopt/_src/
    python scripts/mutation_score.py --all                           # every module of MODULES
    python scripts/mutation_score.py --list                          # the module -> tests map
    python scripts/mutation_score.py opt/store.py --survivors        # rerun last run's survivors only
    python scripts/mutation_score.py opt/store.py --ids m-1a2b3c4d   # rerun some mutants

``scripts/mutation_score.sh`` runs it with the project's virtual environment. Neither mutmut nor
cosmic-ray is in requirements.lock, so this is a small tool of its own (the standard library
only), with mutmut's kind of operators and its way of running (a fork per mutant, the function's
code swapped in memory):

1. The checkout (its git files, tracked and untracked-not-ignored, and the compiled kernels) is
   copied once to a temporary folder; everything runs there (``PYTHONPATH`` = the copy, no
   bytecode written), so the checkout is never written and ``mutants/``-like folders never appear
   in it. Results go to ``.mutation/`` (git-ignored) as JSON.
2. The module's source is parsed and every mutation point listed (``mutants()``): comparison
   operators (``<`` <-> ``<=``, ``>`` <-> ``>=``, ``==`` <-> ``!=``, ``in`` <-> ``not in``,
   ``is`` <-> ``is not``), arithmetic and bit operators (``+`` <-> ``-``, ``*`` <-> ``/``, ``//``
   -> ``/``, ``%`` -> ``/``, ``**`` -> ``*``, ``&`` <-> ``|``), ``and`` <-> ``or``, ``not x`` -> ``x``,
   ``-x`` -> ``x``, numbers (``n`` -> ``n + 1``, ``n * 2`` from 100 up), ``True`` <-> ``False``,
   ``return x`` -> ``return None``, a call made as a statement dropped, ``if x:`` -> ``if not
   x:`` (``x`` not already a comparison or ``not``), augmented assignments (``+=`` <-> ``-=``,
   ``*=`` <-> ``/=``), ``break`` <-> ``continue``. Not mutated: strings (messages, keys), f-strings,
   docstrings, annotations, decorators, default values, ``assert`` statements, logging calls.
   Inside functions and methods; at module and class level only assigned values (constants). A
   map limited to some functions (``Target.functions``) mutates the module and class values it
   names as well, and no others.
3. The module's tests (``MODULES``) run once, unmutated, with a line tracer (also in the
   processes they start, through a ``sitecustomize`` in the copy): which test executes which
   line of the module, and how long each test takes. The baseline must pass.
4. Each mutant of a function: a forked child swaps the mutated function's code into the live
   function (``__code__``), writes the mutated file into the copy (for processes the tests
   start) and runs, with ``pytest -x -n 0``, only the tests that executed the mutated line,
   fastest first. A mutant of a module-level value (run at import) runs, in a fresh process,
   the tests that execute a line of the module and those whose file names the value. Killed: a test failed (or it ran over 3x the
   baseline time + 20 s: "timeout"). Survived: the tests passed, or no test executes its line
   ("not covered"; not run).
5. Survivors listed in the equivalent-mutants table of docs/testing.md (by their id) are
   "equivalent"; any other survivor makes the exit status 1.

A mutant's id (``m-`` and 8 hex digits) is a hash of its module, its function, the original
text and its replacement (and which occurrence of that text it is in the function), so it
survives edits elsewhere in the file.

Limits: lines executed only in processes forked by a test (a multiprocessing pool) are not seen
by the tracer; a function called while the module is imported keeps its unmutated results.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import types
from dataclasses import asdict, dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = "gripperopt/_src"
DOC = ROOT / "docs" / "testing.md"
OUT = ROOT / ".mutation"


@dataclass(frozen=True)
class Target:
    tests: tuple[str, ...]  # test files (or node ids) that cover the module, fastest first
    functions: tuple[str, ...] = ()  # only these functions (qualnames) and values; empty: the whole module
    why: str = ""


# The module -> tests map: the test files a maintainer would expect to notice a bug in the module.
MODULES: dict[str, Target] = {
    "opt/store.py": Target(
        (
            "tests/test_store.py",
            "tests/test_checkpoint.py",
            "tests/test_known_answers.py",
            "tests/test_properties.py",
            "tests/test_deferred_checks.py",
        ),
        why="the whole module: the checkpoint, the atomic writes, the config, the Parquet rows, the status, the "
        "run's listing (test_optimize_runs.py reads runs too, but its 5 min would rerun for every survivor)",
    ),
    "opt/checkpoint.py": Target(
        ("tests/test_checkpoint.py", "tests/test_known_answers.py", "tests/test_deferred_checks.py"),
    ),
    "opt/deferred_checks.py": Target(
        ("tests/test_deferred_checks_units.py", "tests/test_known_answers.py", "tests/test_deferred_checks.py")
    ),
    "opt/polish.py": Target(("tests/test_polish_units.py", "tests/test_polish.py")),
    "opt/selection.py": Target(
        ("tests/test_record_rule.py", "tests/test_properties.py", "tests/test_optimize_algorithm.py"),
    ),
    "sim/grasp.py": Target(
        ("tests/test_known_answers.py", "tests/test_contact_friction.py", "tests/test_grasp_physics.py"),
        functions=(
            *("GraspSimulator.tendon_turns", "GraspSimulator.segment_tensions"),
            *("PATH_STARTS", "PATH_SPREAD_MAX", "PATH_FORCE_SPREAD_MAX"),
        ),
        why="the friction paths: the tendon's capstan paths and the contact-friction repeatability limits; the "
        "rest is the simulation every other test runs",
    ),
    "sim/grasp_checks.py": Target(
        (
            "tests/test_known_answers.py",
            "tests/test_contact_friction.py",
            "tests/test_grasp_physics.py",
            "tests/test_loading_path.py",
        ),
        functions=(
            "path_spread",
            "second_equilibrium",
            "forces_depend_on_height",
            "closing_converged",
            "closing_refined",
            "_at_half_step",
            "creep",
        ),
        why="the answer's checks (issue 33 moved them here from grasp.py)",
    ),
    "sim/scenes.py": Target(
        ("tests/test_objects.py", "tests/test_known_answers.py", "tests/test_geometry.py", "tests/test_sphere.py")
    ),
    "fab/springs.py": Target(
        ("tests/test_springs.py", "tests/test_known_answers.py", "tests/test_buildable.py", "tests/test_fabricate.py"),
    ),
    "fab/bom.py": Target(("tests/test_bom.py", "tests/test_known_answers.py", "tests/test_fabricate.py")),
    "versions.py": Target(("tests/test_versions.py", "tests/test_known_answers.py", "tests/test_public_api.py")),
    "report/explorer.py": Target(("tests/test_explorer_units.py", "tests/test_explorer.py")),
}

PYTEST_OPTS = ["-x", "-q", "-n", "0", "-p", "no:cacheprovider", "--no-header", "-m", "not slow"]
LOG_CALLS = {"debug", "info", "warning", "error", "exception", "critical"}
LOG_NAMES = {"log", "logger", "LOG", "_log", "logging"}


# --------------------------------------------------------------------------------------------- mutants
@dataclass
class Mutant:
    id: str
    module: str  # relative to gripperopt/_src
    line: int
    end_line: int
    function: str  # innermost def's qualname ("" at module level)
    scope: str  # the top-level function or method whose code is swapped ("" for a module value)
    original: str
    replacement: str
    start: int = 0  # byte offsets of the replaced text
    end: int = 0
    splice: str = ""  # the text put in its place (parenthesised, with the original's line count)
    status: str = ""  # killed | timeout | survived | not covered | equivalent | error
    tests_run: int = 0
    seconds: float = 0.0
    killed_by: str = ""

    @property
    def text(self) -> str:
        return f"`{_short(self.original)}` -> `{_short(self.replacement)}`"


def _short(s: str, n: int = 70) -> str:
    s = " ".join(s.split())
    return s if len(s) <= n else s[: n - 1] + "…"


CMP_SWAP = {
    ast.Lt: ast.LtE,
    ast.LtE: ast.Lt,
    ast.Gt: ast.GtE,
    ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq,
    ast.In: ast.NotIn,
    ast.NotIn: ast.In,
    ast.Is: ast.IsNot,
    ast.IsNot: ast.Is,
}
BIN_SWAP = {
    ast.Add: ast.Sub,
    ast.Sub: ast.Add,
    ast.Mult: ast.Div,
    ast.Div: ast.Mult,
    ast.FloorDiv: ast.Div,
    ast.Mod: ast.Div,
    ast.Pow: ast.Mult,
    ast.BitAnd: ast.BitOr,
    ast.BitOr: ast.BitAnd,
}
AUG_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult}


def _number(v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return v + 1 if abs(v) < 100 else v * 2


class _Finder:
    """Lists (node, replacement text, is-statement) for one module's source."""

    def __init__(self, tree: ast.Module, functions: tuple[str, ...]):
        self.found: list[tuple[ast.AST, str, bool, str, str]] = []  # node, text, stmt, function, scope
        self.functions = functions
        self._module(tree)

    # -- walking
    def _module(self, tree):
        for stmt in tree.body:
            self._toplevel(stmt, prefix="")

    def _toplevel(self, stmt, prefix):
        if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
            q = prefix + stmt.name
            if not self.functions or any(q == f or q.endswith("." + f) for f in self.functions):
                self._body(stmt.body, function=q, scope=q)
        elif isinstance(stmt, ast.ClassDef):
            for s in _without_docstring(stmt.body):
                self._toplevel(s, prefix=f"{prefix}{stmt.name}.")
        elif isinstance(stmt, (ast.Assign, ast.AnnAssign)) and stmt.value is not None:
            targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
            names = [t.id for t in targets if isinstance(t, ast.Name)]
            if "__all__" in names:
                return
            if self.functions and not any(prefix + n in self.functions for n in names):
                return  # a limited map: only the values it names
            self._expr(stmt.value, function=prefix + (names[0] if names else "?"), scope="")

    def _body(self, body, function, scope):
        for stmt in _without_docstring(body):
            self._stmt(stmt, function, scope)

    def _stmt(self, s, function, scope):
        if isinstance(s, (ast.FunctionDef, ast.AsyncFunctionDef)):
            self._body(s.body, function=f"{function}.<locals>.{s.name}", scope=scope)
            return
        if isinstance(s, ast.ClassDef):
            for b in _without_docstring(s.body):
                self._stmt(b, f"{function}.<locals>.{s.name}", scope)
            return
        if isinstance(s, ast.Assert):
            return
        if isinstance(s, ast.Expr):
            if isinstance(s.value, ast.Call) and not _is_log(s.value):
                self.add(s.value, "None", False, function, scope)
            if not isinstance(s.value, ast.Constant):
                self._expr(s.value, function, scope)
            return
        if isinstance(s, ast.Return):
            if s.value is not None and not (isinstance(s.value, ast.Constant) and s.value.value is None):
                self.add(s.value, "None", False, function, scope)
        if isinstance(s, ast.If) and not isinstance(s.test, (ast.Compare, ast.BoolOp)):
            if not (isinstance(s.test, ast.UnaryOp) and isinstance(s.test.op, ast.Not)):
                self.add(s.test, "not " + _paren(ast.unparse(s.test)), False, function, scope)
        if isinstance(s, ast.AugAssign) and type(s.op) in AUG_SWAP and s.lineno == s.end_lineno:
            self.add(s, ast.unparse(ast.AugAssign(s.target, AUG_SWAP[type(s.op)](), s.value)), True, function, scope)
        if isinstance(s, ast.Break):
            self.add(s, "continue", True, function, scope)
        if isinstance(s, ast.Continue):
            self.add(s, "break", True, function, scope)
        for name, value in ast.iter_fields(s):
            if name in ("annotation", "returns", "decorator_list", "type_comment", "targets", "target"):
                if name in ("targets", "target"):  # subscripts of targets are loads
                    for t in value if isinstance(value, list) else [value]:
                        self._target(t, function, scope)
                continue
            for v in value if isinstance(value, list) else [value]:
                if isinstance(v, ast.stmt):
                    self._stmt(v, function, scope)
                elif isinstance(v, ast.expr):
                    self._expr(v, function, scope)
                elif isinstance(v, ast.ExceptHandler):
                    for b in v.body:
                        self._stmt(b, function, scope)
                elif isinstance(v, ast.withitem):
                    self._expr(v.context_expr, function, scope)
                elif isinstance(v, ast.match_case):
                    if v.guard is not None:
                        self._expr(v.guard, function, scope)
                    for b in v.body:
                        self._stmt(b, function, scope)

    def _target(self, t, function, scope):
        if isinstance(t, ast.Subscript):
            self._expr(t.value, function, scope)
            self._expr(t.slice, function, scope)
        elif isinstance(t, ast.Attribute):
            self._expr(t.value, function, scope)
        elif isinstance(t, (ast.Tuple, ast.List)):
            for e in t.elts:
                self._target(e, function, scope)

    def _expr(self, e, function, scope):
        if isinstance(e, ast.JoinedStr):
            return
        if isinstance(e, ast.Lambda):
            self._expr(e.body, function, scope)
            return
        if isinstance(e, ast.Compare):
            for i, op in enumerate(e.ops):
                if type(op) in CMP_SWAP:
                    ops = list(e.ops)
                    ops[i] = CMP_SWAP[type(op)]()
                    self.add(e, ast.unparse(ast.Compare(e.left, ops, e.comparators)), False, function, scope)
        elif isinstance(e, ast.BinOp) and type(e.op) in BIN_SWAP:
            self.add(e, ast.unparse(ast.BinOp(e.left, BIN_SWAP[type(e.op)](), e.right)), False, function, scope)
        elif isinstance(e, ast.BoolOp):
            other = ast.Or() if isinstance(e.op, ast.And) else ast.And()
            self.add(e, ast.unparse(ast.BoolOp(other, e.values)), False, function, scope)
        elif isinstance(e, ast.UnaryOp) and isinstance(e.op, (ast.Not, ast.USub)):
            self.add(e, _paren(ast.unparse(e.operand)), False, function, scope)
        elif isinstance(e, ast.Constant):
            if isinstance(e.value, bool):
                self.add(e, str(not e.value), False, function, scope)
            elif (n := _number(e.value)) is not None:
                self.add(e, repr(n), False, function, scope)
        for name, value in ast.iter_fields(e):
            if name in ("annotation", "returns"):
                continue
            for v in value if isinstance(value, list) else [value]:
                if isinstance(v, ast.expr):
                    self._expr(v, function, scope)
                elif isinstance(v, ast.comprehension):
                    self._expr(v.iter, function, scope)
                    for c in v.ifs:
                        self._expr(c, function, scope)
                elif isinstance(v, ast.keyword):
                    self._expr(v.value, function, scope)

    def add(self, node, text, stmt, function, scope):
        self.found.append((node, text, stmt, function, scope))


def _without_docstring(body):
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        if isinstance(body[0].value.value, str):
            return body[1:]
    return body


def _is_log(call: ast.Call) -> bool:
    f = call.func
    return (
        isinstance(f, ast.Attribute)
        and f.attr in LOG_CALLS
        and isinstance(f.value, ast.Name)
        and f.value.id in LOG_NAMES
    )


def _paren(s: str) -> str:
    return s if re.fullmatch(r"[\w.]+", s) else f"({s})"


def mutants(module: str, source: bytes, functions: tuple[str, ...] = ()) -> list[Mutant]:
    """Every mutant of ``module`` (its source ``source``), in file order; one whose mutated file
    does not compile is left out."""
    tree = ast.parse(source)
    starts = [0]
    for line in source.splitlines(keepends=True):
        starts.append(starts[-1] + len(line))
    out: list[Mutant] = []
    seen: dict[tuple, int] = {}
    for node, text, stmt, function, scope in _Finder(tree, functions).found:
        a = starts[node.lineno - 1] + node.col_offset
        b = starts[node.end_lineno - 1] + node.end_col_offset
        original = source[a:b].decode()
        if stmt:
            repl = text
        else:  # parenthesised, and as many lines as the original: every later line keeps its number
            repl = "(" + text + "\n" * (node.end_lineno - node.lineno) + ")"
        mutated = source[:a] + repl.encode() + source[b:]
        try:
            compile(mutated, module, "exec", dont_inherit=True)
        except SyntaxError:
            continue
        key = (module, function, original, text)
        seen[key] = seen.get(key, 0) + 1
        digest = hashlib.sha1(repr((*key, seen[key])).encode()).hexdigest()[:8]
        out.append(
            Mutant(f"m-{digest}", module, node.lineno, node.end_lineno, function, scope, original, text, a, b, repl)
        )
    return out


def mutated_source(source: bytes, m: Mutant) -> bytes:
    return source[: m.start] + m.splice.encode() + source[m.end :]


# --------------------------------------------------------------------------------------------- equivalents
def equivalents(doc: Path = DOC) -> dict[str, str]:
    """The equivalent mutants of docs/testing.md's table: id -> why (rows ``| `m-...` | ...``)."""
    out = {}
    if doc.exists():
        for line in doc.read_text().splitlines():
            m = re.match(r"\|\s*`(m-[0-9a-f]{8})`\s*\|(.*)\|\s*$", line)
            if m:
                out[m.group(1)] = m.group(2).split("|")[-1].strip()
    return out


# --------------------------------------------------------------------------------------------- the copy
SITECUSTOMIZE = """
import os, sys
if os.environ.get("MUTSCORE_TRACE_FILE"):
    import atexit, json
    _file, _lines = os.environ["MUTSCORE_TRACE_FILE"], set()
    def _local(frame, event, arg):
        if event == "line":
            _lines.add(frame.f_lineno)
        return _local
    def _global(frame, event, arg):
        if frame.f_code.co_filename == _file:
            _lines.add(frame.f_lineno)
            return _local
        return None
    sys.settrace(_global)
    import threading
    threading.settrace(_global)
    def _write():
        test = os.environ.get("MUTSCORE_TEST", "")
        with open(os.path.join(os.environ["MUTSCORE_TRACE_DIR"], f"{os.getpid()}.json"), "w") as f:
            json.dump({"test": test, "lines": sorted(_lines)}, f)
    atexit.register(_write)
"""


def copy_tree(dst: Path) -> None:
    files = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        check=True,
        capture_output=True,
    ).stdout.split(b"\0")
    # the compiled kernels (git-ignored): _kernels*.so, before 2026-12-23 _static_native*.so (native._NAME)
    built = [p for pat in ("sim/_kernels*.so", "sim/_*native*.so") for p in (ROOT / SRC).glob(pat)]
    names = [f.decode() for f in files if f] + [str(p.relative_to(ROOT)) for p in built]
    for name in names:
        src = ROOT / name
        if src.is_file():
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / name)
    site = dst / ".mutscore_site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)


# --------------------------------------------------------------------------------------------- running
class _Recorder:
    """A pytest plugin: each test's duration and outcome; sets MUTSCORE_TEST for the processes it
    starts; with a tracer, the module's lines each test executes."""

    def __init__(self, lines: set | None):
        self.lines = lines
        self.tests: dict[str, dict] = {}
        self.failed: list[str] = []

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item, nextitem):
        os.environ["MUTSCORE_TEST"] = item.nodeid
        t = time.perf_counter()
        if self.lines is not None:
            self.lines.clear()
        yield
        entry = self.tests.setdefault(item.nodeid, {"seconds": 0.0, "lines": []})
        entry["seconds"] += time.perf_counter() - t
        if self.lines is not None:
            entry["lines"] = sorted(set(entry["lines"]) | self.lines)

    def pytest_runtest_logreport(self, report):
        if report.failed:
            self.failed.append(report.nodeid)


def _fork(fn, timeout: float, log: Path) -> tuple[int | None, float]:
    """Runs ``fn()`` (returns an exit code) in a forked child of its own process group; the code,
    or None on a timeout (the group killed), and the seconds."""
    sys.stdout.flush()
    sys.stderr.flush()
    t = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child
        code = 3
        try:
            os.setpgid(0, 0)
            fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            code = fn()
        except BaseException:
            import traceback

            traceback.print_exc()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return os.waitstatus_to_exitcode(status), time.perf_counter() - t
            if time.perf_counter() - t > timeout:
                break
            time.sleep(0.02)
    finally:  # a timeout, or this process stopped (Ctrl-C, SIGTERM): the child's group goes too
        try:
            os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
    return None, time.perf_counter() - t


def _live_function(module, scope: str, firstlineno: int):
    obj = module
    for part in scope.split("."):
        obj = vars(obj).get(part) if isinstance(obj, (type, types.ModuleType)) else getattr(obj, part, None)
        if obj is None:
            return None
    candidates = [obj]
    if isinstance(obj, (staticmethod, classmethod)):
        candidates = [obj.__func__]
    elif isinstance(obj, property):
        candidates = [f for f in (obj.fget, obj.fset, obj.fdel) if f is not None]
    elif hasattr(obj, "func") and not isinstance(obj, types.FunctionType):  # functools.cached_property
        candidates = [obj.func]
    for f in candidates:
        while not isinstance(f, types.FunctionType) and hasattr(f, "__wrapped__"):
            f = f.__wrapped__
        while hasattr(f, "__wrapped__") and f.__code__.co_firstlineno != firstlineno:
            f = f.__wrapped__
        if isinstance(f, types.FunctionType) and f.__code__.co_firstlineno == firstlineno:
            return f
    return None


def _find_code(code: types.CodeType, qualname: str) -> list[types.CodeType]:
    out = []
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            if c.co_qualname == qualname:
                out.append(c)
            out.extend(_find_code(c, qualname))
    return out


class Runner:
    def __init__(self, copy: Path, module: str, target: Target, log_dir: Path):
        self.copy, self.module, self.target, self.log_dir = copy, module, target, log_dir
        self.path = copy / SRC / module
        self.source = self.path.read_bytes()
        self.modname = "gripperopt._src." + module[:-3].replace("/", ".")
        import importlib

        self.live = importlib.import_module(self.modname)
        if Path(self.live.__file__).resolve() != self.path.resolve():
            raise SystemExit(f"error: {self.modname} was imported from {self.live.__file__}, not the copy {self.path}")
        self.tests: dict[str, dict] = {}
        self._texts: dict[Path, str] = {}

    def _pytest(self, args: list[str], plugin) -> int:
        os.chdir(self.copy)
        return int(pytest.main([*args, *PYTEST_OPTS], plugins=[plugin]))

    def baseline(self) -> tuple[int | None, float]:
        """Runs the module's tests once with the tracer; fills ``self.tests``."""
        trace_dir = self.log_dir / "trace"
        shutil.rmtree(trace_dir, ignore_errors=True)
        trace_dir.mkdir(parents=True)
        result = self.log_dir / "baseline.json"
        file = str(self.path)

        def run():
            lines: set[int] = set()

            def local(frame, event, arg):
                if event == "line":
                    lines.add(frame.f_lineno)
                return local

            def glob(frame, event, arg):
                if frame.f_code.co_filename == file:
                    lines.add(frame.f_lineno)
                    return local
                return None

            os.environ.update(MUTSCORE_TRACE_FILE=file, MUTSCORE_TRACE_DIR=str(trace_dir))
            import threading

            rec = _Recorder(lines)
            sys.settrace(glob)
            threading.settrace(glob)
            code = self._pytest(list(self.target.tests), rec)
            sys.settrace(None)
            result.write_text(json.dumps({"tests": rec.tests, "failed": rec.failed}))
            return code

        code, seconds = _fork(run, timeout=3600, log=self.log_dir / "baseline.log")
        if result.exists():
            self.tests = json.loads(result.read_text())["tests"]
            for f in trace_dir.glob("*.json"):  # lines run in the processes the tests started
                d = json.loads(f.read_text())
                if d["test"] in self.tests:
                    entry = self.tests[d["test"]]
                    entry["lines"] = sorted(set(entry["lines"]) | set(d["lines"]))
        return code, seconds

    def covering(self, m: Mutant) -> list[str]:
        lines = set(range(m.line, m.end_line + 1))
        hit = [t for t, d in self.tests.items() if lines & set(d["lines"])]
        if not m.scope:  # a module-level value (run when imported): the tests that run the module or name it
            name = m.function.split(".")[-1]
            hit = [t for t, d in self.tests.items() if d["lines"] or name in self._test_text(t)]
        files = [t.split("::")[0] for t in self.tests]  # pytest's order: files as given
        return sorted(hit, key=lambda t: (files.index(t.split("::")[0]), self.tests[t]["seconds"]))

    def _test_text(self, test: str) -> str:
        path = self.copy / test.split("::")[0]
        if path not in self._texts:
            self._texts[path] = path.read_text() if path.is_file() else ""
        return self._texts[path]

    def run(self, m: Mutant) -> None:
        tests = self.covering(m)
        m.tests_run = len(tests)
        if not tests:
            m.status = "not covered"
            return
        timeout = 3 * sum(self.tests[t]["seconds"] for t in tests) + 20
        source = mutated_source(self.source, m)
        log = self.log_dir / "mutant.log"
        live = _live_function(self.live, m.scope, self._firstlineno(m)) if m.scope else None
        try:
            self.path.write_bytes(source)
            if live is not None:
                new = [
                    c
                    for c in _find_code(compile(source, str(self.path), "exec", dont_inherit=True), m.scope)
                    if c.co_firstlineno == live.__code__.co_firstlineno
                ]

                def child():
                    live.__code__ = new[0]
                    return self._pytest(tests, _Recorder(None))

                code, m.seconds = _fork(child, timeout, log) if len(new) == 1 else (4, 0.0)
            else:  # a module-level value, or a function not reachable from the module: a fresh process
                env = dict(os.environ, PYTHONPATH=str(self.copy), PYTHONDONTWRITEBYTECODE="1")
                t = time.perf_counter()
                try:
                    with open(log, "w") as f:
                        code = subprocess.run(
                            [sys.executable, "-m", "pytest", *tests, *PYTEST_OPTS],
                            cwd=self.copy,
                            env=env,
                            stdout=f,
                            stderr=subprocess.STDOUT,
                            timeout=timeout,
                            start_new_session=True,
                        ).returncode
                except subprocess.TimeoutExpired:
                    code = None
                m.seconds = time.perf_counter() - t
        finally:
            self.path.write_bytes(self.source)
        if code is None:
            m.status = "timeout"
        elif code in (1, 2):
            m.status = "killed"
            m.killed_by = _first_failure(log)
        elif code == 0:
            m.status = "survived"
        else:
            m.status = "error"
            m.killed_by = f"pytest exit {code}, see {log}"

    def _firstlineno(self, m: Mutant) -> int:
        tree = ast.parse(self.source)
        obj: ast.AST = tree
        for part in m.scope.split("."):
            for s in getattr(obj, "body", []):
                if isinstance(s, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and s.name == part:
                    obj = s
                    break
        assert isinstance(obj, (ast.FunctionDef, ast.AsyncFunctionDef))
        return obj.decorator_list[0].lineno if obj.decorator_list else obj.lineno


def _first_failure(log: Path) -> str:
    text = log.read_text(errors="replace") if log.exists() else ""
    m = re.search(r"^FAILED (\S+)", text, re.M) or re.search(r"^ERROR (\S+)", text, re.M)
    return m.group(1) if m else ""


# --------------------------------------------------------------------------------------------- main
def score_module(copy: Path, module: str, args) -> tuple[list[Mutant], dict]:
    target = MODULES[module]
    slug = module.replace("/", "_").removesuffix(".py")
    log_dir = OUT / slug
    log_dir.mkdir(parents=True, exist_ok=True)
    missing = [t for t in target.tests if not (copy / t.split("::")[0]).is_file()]
    if missing:  # an older tree (a score before its tests were written): the files it has
        print(f"{module}: not in this tree, left out: {', '.join(missing)}")
        target = dataclasses.replace(target, tests=tuple(t for t in target.tests if t not in missing))
    runner = Runner(copy, module, target, log_dir)
    ms = mutants(module, runner.source, target.functions)
    if args.ids:
        ms = [m for m in ms if m.id in args.ids]
    if args.survivors:
        last = OUT / f"{slug}.json"
        prev = (
            {d["id"] for d in json.loads(last.read_text())["mutants"] if d["status"] in SURVIVING}
            if last.exists()
            else set()
        )
        ms = [m for m in ms if m.id in prev]
    t0 = time.perf_counter()
    print(f"{module}: {len(ms)} mutants; baseline run of {', '.join(target.tests)} ...", flush=True)
    code, base_s = runner.baseline()
    if code != 0:
        print(f"{module}: the unmutated tests fail (pytest exit {code}; {log_dir / 'baseline.log'}); not scored")
        return [], {"module": module, "error": f"baseline exit {code}"}
    print(f"{module}: baseline passed, {len(runner.tests)} tests in {base_s:.0f} s (traced)", flush=True)
    equiv = equivalents()
    for i, m in enumerate(ms, 1):
        runner.run(m)
        if m.status in ("survived", "not covered") and m.id in equiv:
            m.status = "equivalent"
        if args.verbose or m.status in ("survived", "not covered", "error"):
            print(f"  [{i}/{len(ms)}] {m.status:<11} {SRC}/{module}:{m.line} {m.id} {m.function}: {m.text}", flush=True)
    seconds = time.perf_counter() - t0
    counts = {
        s: sum(m.status == s for m in ms)
        for s in ("killed", "timeout", "survived", "not covered", "equivalent", "error")
    }
    summary = {
        "module": module,
        "mutants": len(ms),
        **counts,
        "seconds": round(seconds, 1),
        "baseline_s": round(base_s, 1),
    }
    if target.functions:
        summary["functions"] = list(target.functions)
    last = OUT / f"{slug}.json"
    if not args.ids and not args.survivors:
        last.write_text(json.dumps({"summary": summary, "mutants": [asdict(m) for m in ms]}, indent=1))
    elif last.exists():  # a rerun of some: their new outcomes merged into the last full run's record
        prev = json.loads(last.read_text())
        new = {m.id: asdict(m) for m in ms}
        known = {d["id"] for d in prev["mutants"]}
        prev["mutants"] = [new.get(d["id"], d) for d in prev["mutants"]] + [d for i, d in new.items() if i not in known]
        prev.setdefault("reruns", []).append(summary)
        last.write_text(json.dumps(prev, indent=1))
    return ms, summary


SURVIVING = ("survived", "not covered", "equivalent", "error")


def report(ms: list[Mutant], s: dict) -> None:
    if "error" in s and "mutants" not in s:
        return
    killed = s["killed"] + s["timeout"]
    open_ = [m for m in ms if m.status in ("survived", "not covered", "error")]
    print(
        f"== {s['module']}: {killed}/{s['mutants']} killed ({s['timeout']} by timeout), "
        f"{len(open_)} survivors ({s['not covered']} not covered, {s['error']} errors), "
        f"{s['equivalent']} equivalent; {s['seconds'] / 60:.1f} min"
    )
    for m in open_:
        print(f"   SURVIVOR {SRC}/{m.module}:{m.line}  {m.id}  {m.function}  {m.text}  [{m.status}]")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("modules", nargs="*", help="paths under gripperopt/_src/, e.g. opt/store.py")
    p.add_argument("--all", action="store_true", help="every module of the map")
    p.add_argument("--list", action="store_true", help="the module -> tests map and the mutant counts")
    p.add_argument("--ids", nargs="+", default=[], help="only these mutants")
    p.add_argument("--survivors", action="store_true", help="only the last full run's survivors")
    p.add_argument("-v", "--verbose", action="store_true", help="print every mutant's outcome")
    args = p.parse_args(argv)
    modules = list(MODULES) if args.all else args.modules
    unknown = [m for m in modules if m not in MODULES]
    if unknown:
        print(f"error: not in the map: {', '.join(unknown)}; known: {', '.join(MODULES)}", file=sys.stderr)
        return 2
    if args.list or not modules:
        for mod, t in MODULES.items():
            n = len(mutants(mod, (ROOT / SRC / mod).read_bytes(), t.functions))
            only = f" (only {', '.join(t.functions)})" if t.functions else ""
            print(f"{mod}: {n} mutants{only}; tests: {', '.join(t.tests)}")
        return 0 if args.list else 2
    OUT.mkdir(exist_ok=True)
    signal.signal(signal.SIGTERM, lambda *a: sys.exit(143))  # so that the copy and the children go
    bad = 0
    with tempfile.TemporaryDirectory(prefix="gripperopt-mutation-") as tmp:
        copy = Path(tmp) / "tree"
        copy_tree(copy)
        os.environ["PYTHONPATH"] = f"{copy}{os.pathsep}{copy / '.mutscore_site'}"
        os.environ["PYTHONDONTWRITEBYTECODE"] = "1"
        sys.dont_write_bytecode = True
        sys.path.insert(0, str(copy))
        for k in [k for k in sys.modules if k == "gripperopt" or k.startswith("gripperopt.")]:
            del sys.modules[k]
        results = []
        for mod in modules:
            ms, s = score_module(copy, mod, args)
            results.append((ms, s))
            bad += sum(m.status in ("survived", "not covered", "error") for m in ms) + (
                "error" in s and "mutants" not in s
            )
        print()
        for ms, s in results:
            report(ms, s)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
