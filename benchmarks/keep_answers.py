"""Do the answers move? `python benchmarks/keep_answers.py [--reference FILE | --write-reference FILE]`.

Evaluates a fixed set of designs (both grasps each) and compares every grasp with a stored
reference (issue 9, "What it must show"):

- ``seeded``: 100 fixed-stiffness and 100 variable-stiffness designs of
  ``random_designs(100, mode, seed=...)`` (400 grasps);
- ``feasible``: the 100 shipped designs of a converged feasible population (``feasible_designs()``,
  200 grasps), where every grasp runs the whole search and the uniqueness check;
- ``paper``: the paper's four designs (8 grasps; no feasibility flip allowed), since issue 33.

``--closing slow`` evaluates with the slow close and compares with its own reference
(``keep_answers_slow_reference.json``).

For every grasp feasible before and after, the relative difference of F_A must be at most
0.5 % (``--max-fa``); the grasps whose feasibility changed are listed with their reasons before
and after, and must be at most 1 % of each set's grasps (``--max-flips``). Exit status 1 when a
limit is exceeded, 0 otherwise. The default reference is ``benchmarks/keep_answers_reference.json``
(written from commit 68839e5, the simulator before issue 9's speed work).

``--shuffle SEED`` evaluates them in a shuffled order (same numbers in any order). ``--only N`` compares the first N designs of each part (a quick check; the test suite runs a
handful this way through :func:`compare`).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import time
from pathlib import Path

import gripperopt

HERE = Path(__file__).resolve().parent
DEFAULT_REFERENCE = HERE / "keep_answers_reference.json"
# the slow close's reference (issue 33), written by --closing slow --write-reference at 25bd590 (its refined check),
# again at b055fa8 (warm static solves, tangent drops): against 25bd590's, shipped 37's cylinder moved to the
# staircase's answer (15.29 -> 10.57 N), random variable 18's (seed 9102) 70.25 -> 69.20 N where the staircase is not
# converged (x1.004 never reaches 2 N, x1.002 70.25 N), shipped 6 and 24's are refused by the check (3 closes, 2 answers),
# random variable 74's holds at 62.59 N (25bd590: not 2 N in 5,000 states)
# and at fdb3e7d (the check's third halving): shipped 24's cylinder holds at 10.69 N, the staircase's
SLOW_REFERENCE = HERE / "keep_answers_slow_reference.json"
SEEDS = {"fixed": 9101, "variable": 9102}
PER_MODE = 100
MAX_FA_REL = 5e-3  # 0.5 %
MAX_FLIP_SHARE = 0.01  # 1 % of a set's grasps


def design_sets(only: int | None = None) -> dict[str, list[tuple[str, gripperopt.Design]]]:
    """The designs by set, each with a stable key."""
    seeded = []
    for mode, seed in SEEDS.items():
        ds = gripperopt.random_designs(PER_MODE, mode, seed=seed)
        seeded += [(f"{mode}-{seed}-{i}", d) for i, d in enumerate(ds[:only])]
    feas = gripperopt.feasible_designs()
    feasible = [(f"shipped-{i}", d) for i, d in enumerate(feas[:only])]
    paper = [(name, gripperopt.preset(name)) for name in gripperopt.preset_names()][:only]
    return {"seeded": seeded, "feasible": feasible, "paper": paper}


def _r(v: float, digits: int = 12) -> float | None:
    return None if not math.isfinite(v) else float(f"{v:.{digits}g}")


def grasp_record(g) -> dict:
    return {
        "feasible": bool(g.feasible),
        "reason": g.reason,
        "F_A": _r(g.F_A),
        "norm": _r(g.norm, 7),
        "F": [_r(g.forces[k], 6) for k in ("F0", "FL1", "FL2", "FL3")],
        "steps": int(g.steps),
        "forwards": int(g.forwards),
    }


def run(only: int | None = None, progress: bool = True, shuffle: int | None = None, closing: str = "fast") -> dict:
    """Evaluates every design; returns {set: {design key: {"feasible": ..., "grasps": {...}}}}.
    ``shuffle``: evaluate in an order shuffled with this seed (the answers must not depend on it);
    ``closing``: the closing speed (numerics.CLOSINGS)."""
    num = gripperopt.default_config(closing=closing)
    out: dict = {}
    t0 = time.perf_counter()
    for name, designs in design_sets(only).items():
        rows = out[name] = {}
        if shuffle is not None:
            designs = [designs[i] for i in random.Random(shuffle).sample(range(len(designs)), len(designs))]
        for key, d in designs:
            ev = gripperopt.evaluate(d, numerics=num)
            rows[key] = {
                "x": [_r(v, 10) for v in gripperopt.design_to_vector(d)],
                "design_feasible": bool(ev.feasible),
                "grasps": {obj: grasp_record(g) for obj, g in ev.grasps.items()},
            }
        if progress:
            print(f"  {name}: {len(designs)} designs, {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return out


def compare(reference: dict, current: dict, *, max_fa: float = MAX_FA_REL, max_flips: float = MAX_FLIP_SHARE) -> dict:
    """The comparison of ``current`` against ``reference`` (only the designs in both), by set."""
    report = {"ok": True, "sets": {}}
    for name, rows in current.items():
        results = reference["results"] if "results" in reference else reference
        if name not in results:  # a set the reference predates (the paper's designs, before issue 33)
            report["sets"][name] = {"ok": True, "skipped": "not in the reference"}
            continue
        ref_rows = results[name]
        n_grasps = 0
        fa_diffs = []
        flips = []
        design_flips = []
        steps = {"before": 0, "after": 0}
        forwards = {"before": 0, "after": 0}
        for key, row in rows.items():
            ref = ref_rows[key]
            if any(abs((a or 0) - (b or 0)) > 1e-6 * max(1.0, abs(a or 0)) for a, b in zip(ref["x"], row["x"])):
                raise SystemExit(f"{name} {key}: the design differs from the reference's (different seeds?)")
            if ref["design_feasible"] != row["design_feasible"]:
                design_flips.append(key)
            for obj, g in row["grasps"].items():
                r = ref["grasps"][obj]
                n_grasps += 1
                steps["before"] += r["steps"]
                steps["after"] += g["steps"]
                forwards["before"] += r["forwards"]
                forwards["after"] += g["forwards"]
                if r["feasible"] and g["feasible"]:
                    fa_diffs.append((abs(g["F_A"] - r["F_A"]) / r["F_A"], key, obj, r["F_A"], g["F_A"]))
                elif r["feasible"] != g["feasible"]:
                    flips.append(
                        {
                            "design": key,
                            "object": obj,
                            "before": r["reason"] or f"feasible, F_A = {r['F_A']:.4g} N",
                            "after": g["reason"] or f"feasible, F_A = {g['F_A']:.4g} N",
                        }
                    )
        fa_diffs.sort(reverse=True)
        worst = fa_diffs[0] if fa_diffs else (0.0, "", "", math.nan, math.nan)
        allowed = 0 if name == "paper" else math.floor(max_flips * n_grasps + 1e-9)  # the paper's: none
        ok = worst[0] <= max_fa and len(flips) <= allowed
        report["ok"] &= ok
        report["sets"][name] = {
            "ok": ok,
            "grasps": n_grasps,
            "feasible_both": len(fa_diffs),
            "max_rel_F_A_diff": worst[0],
            "worst": {"design": worst[1], "object": worst[2], "F_A_before": worst[3], "F_A_after": worst[4]},
            "grasps_over_F_A_limit": sum(1 for f in fa_diffs if f[0] > max_fa),
            "flips": flips,
            "flips_allowed": allowed,
            "design_feasibility_changes": design_flips,
            "steps_per_grasp": {k: v / max(1, n_grasps) for k, v in steps.items()},
            "forwards_per_grasp": {k: v / max(1, n_grasps) for k, v in forwards.items()},
        }
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument(
        "--reference", type=Path, default=None, help=f"compare against FILE (default {DEFAULT_REFERENCE.name})"
    )
    g.add_argument("--write-reference", type=Path, default=None, help="write this code's answers to FILE")
    ap.add_argument("--only", type=int, default=None, help="the first N designs of each part")
    ap.add_argument("--max-fa", type=float, default=MAX_FA_REL)
    ap.add_argument("--max-flips", type=float, default=MAX_FLIP_SHARE)
    ap.add_argument(
        "--shuffle",
        type=int,
        default=None,
        metavar="SEED",
        help="evaluate the designs in an order shuffled with SEED (determinism check)",
    )
    ap.add_argument("--json", action="store_true", help="print the comparison as JSON")
    ap.add_argument(
        "--closing",
        choices=("fast", "slow"),
        default="fast",
        help=f"the closing speed; the default reference is {DEFAULT_REFERENCE.name} (fast) or {SLOW_REFERENCE.name} (slow)",
    )
    a = ap.parse_args(argv)
    current = run(a.only, shuffle=a.shuffle, closing=a.closing)
    if a.write_reference:
        doc = {
            "what": "benchmarks/keep_answers.py: every grasp of the seeded and shipped designs",
            "seeds": SEEDS,
            "per_mode": PER_MODE,
            "closing": a.closing,
            "results": current,
        }
        a.write_reference.write_text(json.dumps(doc, separators=(",", ":")) + "\n")
        print(f"wrote {a.write_reference}")
        return 0
    default = SLOW_REFERENCE if a.closing == "slow" else DEFAULT_REFERENCE
    reference = json.loads((a.reference or default).read_text())
    if reference.get("closing", "fast") != a.closing:
        raise SystemExit(
            f"the reference was written with closing = {reference.get('closing', 'fast')!r}, not {a.closing!r}"
        )
    rep = compare(reference, current, max_fa=a.max_fa, max_flips=a.max_flips)
    if a.json:
        print(json.dumps(rep, indent=2))
    else:
        for name, s in rep["sets"].items():
            if "skipped" in s:
                print(f"{name}: skipped ({s['skipped']})")
                continue
            w = s["worst"]
            print(
                f"{name}: {s['grasps']} grasps, {s['feasible_both']} feasible before and after; "
                f"max |dF_A|/F_A = {100 * s['max_rel_F_A_diff']:.3g} % ({w['design']} {w['object']}: "
                f"{w['F_A_before']:.6g} -> {w['F_A_after']:.6g} N); "
                f"{len(s['flips'])} feasibility flips (allowed {s['flips_allowed']}); "
                f"steps/grasp {s['steps_per_grasp']['before']:.0f} -> {s['steps_per_grasp']['after']:.0f}, "
                f"mj_forward/grasp {s['forwards_per_grasp']['before']:.0f} -> {s['forwards_per_grasp']['after']:.0f}"
                f" -> {'ok' if s['ok'] else 'FAILED'}"
            )
            for f in s["flips"]:
                print(f"    flip {f['design']} {f['object']}:\n      before: {f['before']}\n      after:  {f['after']}")
            if s["design_feasibility_changes"]:
                print(f"    designs whose feasibility changed: {', '.join(s['design_feasibility_changes'])}")
    return 0 if rep["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
