#!/usr/bin/env python
"""A mutation check: named, hand-written mutations of the code where a silent error costs most,
each run against the tests that should notice it (docs/testing.md).

Each mutation is a file, an original snippet (it must occur exactly once in that file), its
replacement and the test selection that should fail on it. The source tree (``--root``,
default: this checkout) is copied once into a temporary folder; each mutation is applied to the
copy's file, its tests run there (``PYTHONPATH`` = the copy, no bytecode written, so neither the
tests nor the processes they start import the checkout) and the file is put back before the
next one. The checkout itself is never written.

A mutation is *killed* when its selection fails (pytest exit 1, or 2 for a crash while
collecting) and *survives* when it passes or when none of its tests exist in the tree (exit 5,
reported as "no tests"). Before the mutations, every selection runs once unmutated and must
pass; one that does not is reported and its mutations are not counted.

    python scripts/mutation_check.py                 # all mutations, this checkout (~10 min on 2 cores)
    python scripts/mutation_check.py --list          # the names
    python scripts/mutation_check.py rule-le resume-from-0
    python scripts/mutation_check.py --root /tmp/old --json before.json   # another tree, e.g. an older commit
    python scripts/mutation_check.py --check         # every snippet still there once (tests/test_mutation_check.py)

Not run by CI (it takes minutes); exit code 0 when every counted mutation was killed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str  # relative to the root
    original: str
    replacement: str
    tests: tuple[str, ...]  # pytest paths or node ids; those whose file is missing are dropped
    k: str = ""  # a pytest -k expression (empty: none)
    why: str = ""  # what the mutation stands for
    extra: tuple[str, ...] = field(default=())


REC = "gripperopt/_src/opt/record.py"
OPT = "gripperopt/_src/opt/optimize.py"
STORE = "gripperopt/_src/opt/store.py"
EVAL = "gripperopt/_src/sim/evaluate.py"
ROB = "gripperopt/_src/sim/robustness.py"
ROBOPT = "gripperopt/_src/opt/robust.py"
SUM = "gripperopt/_src/report/summary.py"
SEL = "gripperopt/_src/opt/selection.py"
SHAPES = "gripperopt/_src/sim/shapes.py"
FIG = "gripperopt/_src/report/figures.py"
POL = "gripperopt/_src/opt/polish.py"

RULE_TESTS = ("tests/test_record_rule.py", "tests/test_report_summary.py", "tests/test_optimize_algorithm.py")
RUN_TESTS = ("tests/test_optimize_runs.py",)
POLISH_TESTS = ("tests/test_polish.py",)
POLISH_K = "not study"
FIG_TESTS = ("tests/test_figure_data.py", "tests/test_report_output.py", "tests/test_report_summary.py")
ROB_TESTS = ("tests/test_robustness.py", "tests/test_robust_designs.py")
EVAL_TESTS = ("tests/test_evaluate_cli.py", "tests/test_grasp_physics.py", "tests/test_objectives.py")
RULE_K = "rule or best"
RESUME_K = "resume or interrupt or kill or study_again or extend"
FIG_K = "fig or stats or reduction or html"

MUTATIONS: tuple[Mutation, ...] = (
    # ---------------------------------------------------------------- the record and the best-design rule
    Mutation(
        "rule-le",
        SEL,
        "ok &= F[:, task.objective_names.index(f)] < std_limit",
        "ok &= F[:, task.objective_names.index(f)] <= std_limit",
        RULE_TESTS,
        RULE_K,
        "the rule's σ limit taken as <= instead of < (Section III-A: below 0.3 N)",
    ),
    Mutation(
        "rule-nonfinite",
        SEL,
        "return np.asarray(feasible, dtype=bool) & np.all(np.isfinite(F), axis=1)",
        "return np.asarray(feasible, dtype=bool)",
        RULE_TESTS,
        RULE_K,
        "the filter for non-finite objectives dropped",
    ),
    Mutation(
        "rule-feasible-ignored",
        SEL,
        "return np.asarray(feasible, dtype=bool) & np.all",
        "return np.ones(len(F), dtype=bool) & np.all",
        RULE_TESTS,
        RULE_K,
        "infeasible rows may be chosen",
    ),
    Mutation(
        "rule-no-fallback",
        SEL,
        "pool = ok if by_rule else (feas if fallback else ok)",
        "pool = ok if by_rule else (ok if fallback else ok)",
        RULE_TESTS,
        RULE_K,
        "the marked fallback (no row meets the σ limits) gone",
    ),
    Mutation(
        "rule-tie-last",
        SEL,
        "return int(np.argmin(total)), by_rule",
        "return int(len(total) - 1 - np.argmin(total[::-1])), by_rule",
        RULE_TESTS,
        RULE_K,
        "a tie goes to the last row instead of the first",
    ),
    Mutation(
        "force-sum-f1-only",
        SEL,
        "return F[:, cols].sum(axis=1) if cols",
        "return F[:, cols[:1]].sum(axis=1) if cols",
        RULE_TESTS,
        RULE_K,
        "f1 + f2 becomes f1",
    ),
    Mutation(
        "record-F_A-is-norm",
        REC,
        'row[f"{o}_F_A"] = _f(g.F_A)',
        'row[f"{o}_F_A"] = _f(g.norm)',
        RUN_TESTS,
        "feasible or layout or stored_rows",
        "the stored per-grasp F_A column holds |F|",
    ),
    # ---------------------------------------------------------------- the store and resume
    Mutation(
        "resume-from-0",
        OPT,
        "    state = store.read_checkpoint(out, trust_pickle=trust_pickle)\n",
        "    state, info = None, dataclasses.replace(info, generations_done=0)\n",
        RUN_TESTS,
        RESUME_K,
        "a resume that restarts from generation 0 (same final contents)",
    ),
    Mutation(
        "resume-keeps-stale-tmp",
        STORE,
        'stale = list(Path(run).rglob(".*.tmp"))',
        "stale = []",
        RUN_TESTS,
        RESUME_K,
        "resume leaves the temporary files of a killed write",
    ),
    Mutation(
        "interrupt-status-one-short",
        OPT,
        "done, saved = gen + 1, (elapsed, evaluations)",
        "done, saved = gen, (elapsed, evaluations)",
        RUN_TESTS,
        "interrupt",
        "after Ctrl-C status.json counts one generation less than the checkpoint holds",
    ),
    Mutation(
        "resume-evaluations-reset",
        OPT,
        'evaluations=int(state["evaluations"]),\n        progress=progress,',
        "evaluations=0,\n        progress=progress,",
        RUN_TESTS,
        RESUME_K,
        "a resumed run counts only its own evaluations in status.json",
    ),
    Mutation(
        "store-generations-done-off",
        STORE,
        'done = int(d["generations_done"])',
        'done = int(d["generations_done"]) - 1',
        RUN_TESTS,
        "layout or status or interrupt",
        "status.json's generations_done read one short",
    ),
    # ---------------------------------------------------------------- the Pareto export
    Mutation(
        "pareto-keeps-infeasible",
        OPT,
        'cand = [r for r in rows if r["feasible"] and all(',
        "cand = [r for r in rows if all(",
        RUN_TESTS,
        "feasible or pareto or same_seed",
        "the Pareto set takes infeasible designs",
    ),
    Mutation(
        "pareto-all-fronts",
        OPT,
        "front = NonDominatedSorting().do(F, only_non_dominated_front=True)",
        "front = range(len(cand))",
        RUN_TESTS,
        "feasible or pareto or same_seed",
        "the Pareto set is every feasible design, dominated too",
    ),
    Mutation(
        "pareto-duplicates",
        OPT,
        "        if key not in seen:\n",
        "        if True:\n",
        RUN_TESTS,
        "feasible or pareto or same_seed",
        "duplicate designs kept in the Pareto set",
    ),
    # ---------------------------------------------------------------- objectives and constraints
    Mutation(
        "objective-sigma-is-norm",
        EVAL,
        'obj[f] = (g.F_A if kind == "F_A" else g.std) if g.feasible else nan',
        'obj[f] = (g.F_A if kind == "F_A" else g.norm) if g.feasible else nan',
        EVAL_TESTS,
        "preset or schema or objectives",
        "f3/f4 hold |F| instead of σ(F)",
    ),
    Mutation(
        "norm-constraint-eps-sign",
        EVAL,
        "return abs(g.norm - spec.force_target) - eps",
        "return abs(g.norm - spec.force_target) + eps",
        EVAL_TESTS,
        "preset or schema or feasible or objectives",
        "the |F| = F_C tolerance made a violation",
    ),
    Mutation(
        "contact-no-gap-slope",
        EVAL,
        "return spec.force_min - g.forces[key] + GAP_SLOPE * g.gaps.get(key, 0.0)",
        "return spec.force_min - g.forces[key]",
        EVAL_TESTS,
        "preset or schema or gap or constraint or objectives",
        "no slope toward contact for a surface that does not touch",
    ),
    Mutation(
        "bounds-constraint-zero",
        EVAL,
        "excess = float(np.max(np.maximum(lo - x, x - hi) / span))",
        "excess = 0.0",
        ("tests/test_evaluate_cli.py", "tests/test_objectives.py"),
        "corners or bounds or constraint or objectives",
        "the Table I bounds constraint never violated",
    ),
    Mutation(
        "finger-length-off",
        EVAL,
        'con = {"L_F": finger_length_mm(design) - L_FINGER_MAX_MM}',
        'con = {"L_F": finger_length_mm(design) - L_FINGER_MAX_MM - 5.0}',
        ("tests/test_evaluate_cli.py", "tests/test_objectives.py"),
        "finger or constraint or schema or objectives",
        "the finger length limit 5 mm too loose",
    ),
    # ---------------------------------------------------------------- robustness sampling
    Mutation(
        "perturb-stiffness-one-sided",
        ROB,
        "factors = 1.0 + rng.uniform(-p.stiffness_rel, p.stiffness_rel, len(names))",
        "factors = 1.0 + rng.uniform(0.0, p.stiffness_rel, len(names))",
        ROB_TESTS,
        "",
        "springs only ever stiffened",
    ),
    Mutation(
        "perturb-force-dropped",
        ROB,
        "force_target=g.force_target + df)",
        "force_target=g.force_target)",
        ROB_TESTS,
        "",
        "F_C never perturbed",
    ),
    Mutation(
        "perturb-box-height-is-width",
        SHAPES,
        "max(obj.half_z + dims[1] / 2",
        "max(obj.half_z + dims[0] / 2",
        ROB_TESTS,
        "",
        "a box's height change equals its width change",
    ),
    Mutation(
        "robust-share-drops-a-sample",
        ROBOPT,
        "return float(np.mean(ok))",
        "return float(np.mean(ok[1:] or ok))",
        ROB_TESTS,
        "",
        "the feasible share ignores the first perturbation",
    ),
    Mutation(
        "robust-seed-ignores-run-seed",
        ROBOPT,
        'data = int(run_seed).to_bytes(8, "little") + np.ascontiguousarray(vector, dtype="<f8").tobytes()',
        'data = np.ascontiguousarray(vector, dtype="<f8").tobytes()',
        ROB_TESTS,
        "",
        "every run seed perturbs a design alike",
    ),
    # ---------------------------------------------------------------- report summaries and figure data
    Mutation(
        "fig-min-plots-median",
        FIG,
        'ax.plot(g, st[f"{f}_min"], "b-", label="min")',
        'ax.plot(g, st[f"{f}_median"], "b-", label="min")',
        FIG_TESTS,
        FIG_K,
        "the objectives figure's 'min' line plots the median",
    ),
    Mutation(
        "fig-iqr-from-min",
        FIG,
        'ax.fill_between(g, st[f"{f}_q25"], st[f"{f}_q75"]',
        'ax.fill_between(g, st[f"{f}_min"], st[f"{f}_q75"]',
        FIG_TESTS,
        FIG_K,
        "the IQR band starts at the minimum",
    ),
    Mutation(
        "fig6-plots-y-equals-x",
        FIG,
        "x, y = np.asarray(pop[a], dtype=float), np.asarray(pop[b], dtype=float)",
        "x, y = np.asarray(pop[a], dtype=float), np.asarray(pop[a], dtype=float)",
        FIG_TESTS,
        FIG_K,
        "Fig. 6 plots y = x",
    ),
    Mutation(
        "fig6-best-swapped",
        FIG,
        "[best.objectives[a]],\n                    [best.objectives[b]],",
        "[best.objectives[b]],\n                    [best.objectives[a]],",
        FIG_TESTS,
        FIG_K,
        "Fig. 6's best-design marker at (b, a)",
    ),
    Mutation(
        "fig3-share-is-cv",
        FIG,
        'ax2.plot(g, 100 * pop["feasible_share"]',
        'ax2.plot(g, 100 * pop["cv_mean"]',
        FIG_TESTS,
        FIG_K,
        "Fig. 3's feasible share plots the mean cv",
    ),
    Mutation(
        "stats-all-members",
        SUM,
        "v = np.asarray(c[f], dtype=float)[feas]",
        "v = np.asarray(c[f], dtype=float)",
        FIG_TESTS,
        FIG_K,
        "objective statistics over infeasible members too",
    ),
    Mutation(
        "stats-q25-is-q20",
        SUM,
        "np.percentile(v, [0, 25, 50, 75])",
        "np.percentile(v, [0, 20, 50, 75])",
        FIG_TESTS,
        FIG_K,
        "the lower quartile is the 20th percentile",
    ),
    Mutation(
        "reduction-over-variable",
        SUM,
        "100.0 * (a - b) / a if",
        "100.0 * (a - b) / b if",
        FIG_TESTS,
        FIG_K,
        "the reduction divides by the variable value",
    ),
    # ---------------------------------------------------------------- the polish after the generations
    Mutation(
        "polish-replay-skipped",
        OPT,
        "for gen in range(config.n_gen, config.n_gen + polish_done):",
        "for gen in range(0):",
        POLISH_TESTS,
        POLISH_K,
        "a resume during the polish starts CMA-ES afresh instead of replaying the stored steps",
    ),
    Mutation(
        "polish-drops-the-best",
        POL,
        "    if any(ind is best for ind in survivors):\n",
        "    if True:\n",
        POLISH_TESTS,
        POLISH_K,
        "the survival after a polish step may drop the least f1 + f2 (the design the polish is for)",
    ),
    Mutation(
        "polish-starts-at-row-0",
        OPT,
        "    found = polish.start_row(rows, config.task)\n",
        "    found = (0, False)\n",
        POLISH_TESTS,
        POLISH_K,
        "the polish starts at the population's first member, not at the rule's pick",
    ),
)


def _copy_tree(src: Path, dst: Path) -> None:
    ignore = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.egg-info", ".pytest_cache", "study", "runs")
    for name in ("gripperopt", "tests", "examples", "benchmarks", "scripts", "docs"):
        if (src / name).exists():
            shutil.copytree(src / name, dst / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        if (src / name).exists():
            shutil.copy2(src / name, dst / name)


def _env(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _selection(m: Mutation, tree: Path) -> list[str]:
    return [t for t in m.tests if (tree / t.split("::")[0]).exists()]


def _pytest(tree: Path, tests: list[str], k: str, timeout: float) -> tuple[int, float, str]:
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-rfE", "-p", "no:cacheprovider", "-m", "not slow", *tests]
    if k:
        cmd += ["-k", k]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=tree, env=_env(tree), capture_output=True, text=True, timeout=timeout)
        rc, out = r.returncode, r.stdout + r.stderr
    except subprocess.TimeoutExpired:
        rc, out = -1, "timeout"
    lines = [ln for ln in out.strip().splitlines() if ln.strip()]
    failed = [ln.split(" - ")[0].split()[1] for ln in lines if ln.startswith(("FAILED ", "ERROR "))]
    return rc, time.perf_counter() - t0, (lines[-1] if lines else "") + (f" [{', '.join(failed)}]" if failed else "")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", help="mutations to run (default: all)")
    ap.add_argument("--root", type=Path, default=ROOT, help="the source tree to mutate (default: this checkout)")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per test run")
    ap.add_argument(
        "--check",
        action="store_true",
        help="only check that every snippet occurs once and every test file exists (fast; a test runs it)",
    )
    a = ap.parse_args(argv)
    if a.list:
        for m in MUTATIONS:
            print(f"{m.name:32s} {m.file}: {m.why}")
        return 0
    if a.check:
        problems = [
            f"{m.name}: the original snippet occurs {n} times in {m.file}; allowed: once"
            for m in MUTATIONS
            if (n := (a.root / m.file).read_text().count(m.original)) != 1
        ]
        problems += [
            f"{m.name}: test file {t} does not exist"
            for m in MUTATIONS
            for t in m.tests
            if not (a.root / t.split("::")[0]).exists()
        ]
        problems += [f"{m.name}: the mutation changes nothing" for m in MUTATIONS if m.original == m.replacement]
        if len({m.name for m in MUTATIONS}) != len(MUTATIONS):
            problems.append("two mutations share a name")
        for line in problems:
            print(f"error: {line}", file=sys.stderr)
        print(f"{len(MUTATIONS)} mutations, {len(problems)} problems")
        return 2 if problems else 0
    known = {m.name: m for m in MUTATIONS}
    bad = [n for n in a.names if n not in known]
    if bad:
        print(f"error: mutation {bad[0]!r} is not known; allowed: {', '.join(known)}", file=sys.stderr)
        return 2
    chosen = [known[n] for n in a.names] if a.names else list(MUTATIONS)
    root = a.root.resolve()
    t_all = time.perf_counter()
    results = []
    with tempfile.TemporaryDirectory(prefix="mutation_check_") as tmp:
        tree = Path(tmp) / "tree"
        _copy_tree(root, tree)
        probe = subprocess.run(
            [sys.executable, "-c", "import gripperopt; print(gripperopt.__file__)"],
            cwd=tmp,
            env=_env(tree),
            capture_output=True,
            text=True,
        )
        if not probe.stdout.strip().startswith(str(tree)):
            print(
                f"error: the copy's gripperopt is not the one imported ({probe.stdout.strip() or probe.stderr})",
                file=sys.stderr,
            )
            return 2
        for m in chosen:  # every snippet once in its file, before anything runs
            n = (tree / m.file).read_text().count(m.original)
            if n != 1:
                print(
                    f"error: mutation {m.name}: the original snippet occurs {n} times in {m.file}; allowed: once",
                    file=sys.stderr,
                )
                return 2
        baseline: dict[tuple, tuple[int, float, str]] = {}
        for m in chosen:
            key = (tuple(_selection(m, tree)), m.k)
            if key[0] and key not in baseline:
                baseline[key] = _pytest(tree, list(key[0]), m.k, a.timeout)
                rc, dt, last = baseline[key]
                print(f"baseline {' '.join(key[0])} -k {m.k!r}: rc {rc} in {dt:.0f} s ({last})", flush=True)
        for m in chosen:
            sel = _selection(m, tree)
            path = tree / m.file
            text = path.read_text()
            if not sel:
                res = {"status": "survived", "note": "no tests", "rc": 5, "seconds": 0.0}
            elif baseline[(tuple(sel), m.k)][0] == 5:
                res = {"status": "survived", "note": "no tests", "rc": 5, "seconds": 0.0}
            elif baseline[(tuple(sel), m.k)][0] != 0:
                res = {"status": "not counted", "note": "its selection fails unmutated", "rc": None, "seconds": 0.0}
            else:
                try:
                    path.write_text(text.replace(m.original, m.replacement))
                    rc, dt, last = _pytest(tree, sel, m.k, a.timeout)
                finally:
                    path.write_text(text)
                status = "killed" if rc in (1, 2, -1) else "survived"
                res = {"status": status, "note": ("no tests" if rc == 5 else last), "rc": rc, "seconds": round(dt, 1)}
            results.append({"name": m.name, "file": m.file, "why": m.why, "tests": sel, "k": m.k, **res})
            print(f"{res['status']:11s} {m.name:32s} {res['seconds']:6.1f} s  {res['note']}", flush=True)
    counted = [r for r in results if r["status"] != "not counted"]
    killed = [r for r in counted if r["status"] == "killed"]
    total_s = time.perf_counter() - t_all
    print(
        f"\nscore: {len(killed)} of {len(counted)} killed ({100 * len(killed) / max(len(counted), 1):.0f} %), "
        f"{len(results) - len(counted)} not counted, {total_s / 60:.1f} min"
    )
    for r in counted:
        if r["status"] == "survived":
            print(f"  survived: {r['name']} ({r['why']})")
    if a.json:
        a.json.write_text(
            json.dumps(
                {
                    "root": str(root),
                    "seconds": round(total_s, 1),
                    "killed": len(killed),
                    "counted": len(counted),
                    "results": results,
                },
                indent=1,
            )
            + "\n"
        )
    return 0 if len(killed) == len(counted) else 1


if __name__ == "__main__":
    sys.exit(main())
