"""The reference for the slow close: a staircase of tensions, each settled from the last state.

`python benchmarks/loading_path_reference.py [--ratios 1.004 1.002] [--random N] [--out FILE]`

For each design and object: tensions F_k = F_0 r^k from F_0 = 0.05 N (the slow close's first
tension), each reached by ``GraspSimulator.equilibrium_at`` (the dynamics from the last settled
state, then the static solve) until |F| >= F_C; the reference F_A is the linear interpolation
between the last state below and the first above. It shares no code with loading_path.py beyond
the settled state itself. A grasp's staircase is *converged* where the two ratios agree (F_A
within 0.5 %, or the same failure); the slow close must agree with the finer one there.
Designs: the paper's four presets, the 100 shipped feasible designs and N random designs of each
mode (seeded). Writes one JSON row per grasp (``--out``) and prints the counts: the loose one (F_A
within 0.5 %, or both fail) and the strict one (``strict``: over the grasps whose staircase is
converged and rests at every level, a failure agreeing only with a failure of its kind), the count
docs/model.md quotes.

``--against FILE`` (the rows an earlier run wrote with ``--out``) reruns only the slow close, with
its convergence check, on those grasps and compares with their staircases: a change to the slow
close measured in minutes, not the staircase's hour (``--out``: its rows, to compare two versions
grasp by grasp). ``--weight W`` gives the object a weight of
W N (``object_weight``) in the staircase and both closes (with ``--against``: in the slow close).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import gripperopt

loading_path = gripperopt.loading_path

F0 = 0.05  # N
# A crossing where |F| rises by more than SNAP_JUMP x F_C between two levels (x1.002 apart) is a
# jump of the path, not a crossing: no settled state has |F| = F_C there (the slow close's snap-through).
SNAP_JUMP = 0.25
_CACHES: dict = {}  # object name -> this process's compiled scene (as evaluate keeps it)
AGREE = 5e-3


def staircase(design: gripperopt.Design, obj: str, ratio: float, num: gripperopt.Numerics) -> dict:
    """The staircase's first crossing of F_C (F_A, N; NaN and the reason where it fails).

    Each level: the tension raised by ``ratio``, and the state brought to rest from the last one by
    the slow close's own definition of "at rest" (``loading_path._snap``: the dynamics from the last
    state, the object lowered onto its support, the static solve); no step control, no continuation,
    no bracketing. The crossing is interpolated linearly between the last level below and the first
    above."""
    n2 = num
    cache = _CACHES.get(obj)
    if cache is None:
        cache = _CACHES[obj] = gripperopt.SceneCache(gripperopt.get_object(obj), numerics=num)
    sim = gripperopt.GraspSimulator(cache.load(design), numerics=num, data=cache.data)
    sim.steps = sim.forwards = 0
    sim.reset()
    sim._set_tension(0.0)
    target = n2.force_target
    F = F0
    prev = sim.measure(0.0)
    first = True
    try:
        while F <= n2.tension_max:
            st = loading_path._snap(sim, prev, F)
            if st.norm >= target:
                if first:
                    return {"F_A": F, "reason": "above the target at the first tension", "steps": sim.steps}
                if st.norm - prev.norm > SNAP_JUMP * target:  # no settled state has |F| = F_C
                    reason = f"snap-through: |F| jumps from {prev.norm:.3g} to {st.norm:.3g} N at {F:.4g} N"
                    return {"F_A": math.nan, "reason": reason, "steps": sim.steps}
                Fa = prev.F_A + (F - prev.F_A) * (target - prev.norm) / (st.norm - prev.norm)
                return {"F_A": Fa, "reason": "", "steps": sim.steps}
            prev, first = st, False
            F *= ratio
    except Exception as e:  # the simulator's failures carry their reason
        if not hasattr(e, "reason"):
            raise
        return {"F_A": math.nan, "reason": e.reason, "steps": sim.steps}
    return {"F_A": math.nan, "reason": f"|F| never reaches {target:g} N", "steps": sim.steps}


def designs(n_random: int) -> list[tuple[str, gripperopt.Design]]:
    out = [(name, gripperopt.preset(name)) for name in gripperopt.preset_names()]
    out += [(f"shipped-{i}", d) for i, d in enumerate(gripperopt.feasible_designs())]
    for mode, seed in (("fixed", 3301), ("variable", 3302)):
        out += [(f"{mode}-{seed}-{i}", d) for i, d in enumerate(gripperopt.random_designs(n_random, mode, seed=seed))]
    return out


def _row(args: tuple[str, dict, str, tuple[float, ...], float]) -> dict:
    key, ddict, obj, ratios, weight = args
    d = gripperopt.design_from_dict(ddict)
    base = gripperopt.default_config(closing="slow", object_weight=weight)
    row: dict = {"key": key, "object": obj}
    t = time.perf_counter()
    for r in ratios:
        row[f"stair_{r:g}"] = staircase(d, obj, r, base)
    row["stair_s"] = time.perf_counter() - t
    for closing in ("slow", "fast"):
        t = time.perf_counter()
        g = gripperopt.grasp(d, obj, numerics=gripperopt.default_config(closing=closing, object_weight=weight))
        row[closing] = {
            "F_A": g.F_A if g.feasible else math.nan,
            "reason": g.reason,
            "steps": g.steps,
            "forwards": g.forwards,
            "s": time.perf_counter() - t,
        }
    return row


def _slow_row(args: tuple[str, dict, str, float]) -> dict:
    key, ddict, obj, weight = args
    t = time.perf_counter()
    num = gripperopt.default_config(closing="slow", object_weight=weight)
    g = gripperopt.grasp(gripperopt.design_from_dict(ddict), obj, numerics=num)
    return {
        "key": key,
        "object": obj,
        "F_A": g.F_A if g.feasible else math.nan,
        "reason": g.reason,
        "steps": g.steps,
        "forwards": g.forwards,
        "s": time.perf_counter() - t,
    }


def against(path: str, fine: str, coarse: str, workers: int, weight: float = 0.0, rows_out: str | None = None) -> int:
    """The slow close rerun on the grasps of an earlier ``--out``, against their staircases (its
    rows written to ``rows_out``: two versions of the close compared grasp by grasp)."""
    with open(path) as f:
        old = {(r["key"], r["object"]): r for r in json.load(f)}
    ds = dict(designs(100))
    jobs = [(k, ds[k].to_dict(), obj, weight) for k, obj in old]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers) as ex:
        rows = list(ex.map(_slow_row, jobs, chunksize=2))
    if rows_out:
        with open(rows_out, "w") as f:
            json.dump(rows, f, indent=1, default=lambda v: None)
    conv = [r for r in rows if agree(_fa(old, r, coarse), _fa(old, r, fine))]
    ok = [r for r in conv if agree(r["F_A"], _fa(old, r, fine))]
    was = [r for r in conv if agree(_nan(old[(r["key"], r["object"])]["slow"]["F_A"]), _fa(old, r, fine))]
    print(f"{len(rows)} grasps in {time.perf_counter() - t0:.0f} s; staircase converged on {len(conv)}")
    print(f"slow close agrees with the converged staircase on {len(ok)} (in {path}: {len(was)})")
    for k in ("steps", "forwards"):
        v = sorted(r[k] for r in rows)
        print(f"{k} per grasp: median {v[len(v) // 2]}, mean {sum(v) / len(v):.0f}")
    for r in conv:
        if r not in ok:
            print(
                f"  {r['key']} {r['object']}: staircase {_fa(old, r, fine):.4g} N, slow {r['F_A']:.4g} N {r['reason']}"
            )
    cases = [(f"{r['key']} {r['object']}", *(old[(r["key"], r["object"])][s] for s in (coarse, fine)), r) for r in rows]
    print_strict("slow", cases, listed=True)
    return 0


def _nan(v: float | None) -> float:
    return math.nan if v is None else v


def _fa(old: dict, r: dict, stair: str) -> float:
    return _nan(old[(r["key"], r["object"])][stair]["F_A"])


def agree(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= AGREE * max(a, b)


def kind(reason: str) -> str:
    """A result's kind for the strict count: "held", "snap-through", "no rest" (the dynamics never
    comes to rest), "never" (|F| never reaches F_C; an ejection counts as that), else the reason's
    first 30 characters (a refusal of the slow close's check agrees with nothing)."""
    if not reason:
        return "held"
    if "jumps" in reason or "snap-through" in reason:
        return "snap-through"
    if "keeps moving" in reason or "no settled state" in reason:
        return "no rest"
    if "never reaches" in reason or "ejected" in reason:
        return "never"
    return reason[:30]


def strict(cases: list[tuple[str, dict, dict, dict]]) -> tuple[int, list[str]]:
    """The strict count over ``cases`` (label, coarse staircase, fine staircase, close; each a row's
    ``{"F_A", "reason"}``): the grasps whose staircase is converged (F_A within AGREE, or failures of
    one kind) and rests at every level (neither staircase "no rest"), and among them the close's
    disagreements (F_A not within AGREE of the fine staircase's, or a failure of another kind).
    Returns (how many such grasps, the disagreements as lines)."""
    n, bad = 0, []
    for label, coarse, fine, close in cases:
        a, b, mine = (_nan(x["F_A"]) for x in (coarse, fine, close))
        if not agree(a, b) or "no rest" in (kind(coarse["reason"]), kind(fine["reason"])):
            continue
        if math.isnan(a) and kind(coarse["reason"]) != kind(fine["reason"]):
            continue
        n += 1
        if not agree(mine, b) or (math.isnan(b) and kind(close["reason"]) != kind(fine["reason"])):
            bad.append(f"  {label}: staircase {b:.4g} N ({kind(fine['reason'])}), close {mine:.4g} N {close['reason']}")
    return n, bad


def print_strict(name: str, cases: list[tuple[str, dict, dict, dict]], *, listed: bool) -> None:
    """One line of ``strict``'s count for the close ``name`` (its disagreements below where ``listed``)."""
    n, bad = strict(cases)
    ok = n - len(bad)
    print(
        f"{name} close, strictly (a failure agrees only with one of its kind), over the {n} grasps whose "
        f"staircase is converged and rests at every level: {ok} ({100 * ok / max(n, 1):.2f} %)"
    )
    if listed:
        for line in bad:
            print(line)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ratios", type=float, nargs=2, default=(1.004, 1.002))
    ap.add_argument("--random", type=int, default=100, help="random designs of each mode")
    ap.add_argument("--only", type=int, default=None, help="the first N designs of the list")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="the rows as JSON (with --against: the slow close's alone)")
    ap.add_argument("--keys", nargs="*", default=None, help="only these designs (their keys in --out)")
    ap.add_argument("--against", default=None, help="an earlier --out: rerun only the slow close against it")
    ap.add_argument(
        "--weight", type=float, default=0.0, help="the object's weight (N; object_weight), staircase and closes"
    )
    a = ap.parse_args(argv)
    ratios = tuple(a.ratios)
    if a.against:
        return against(a.against, *(f"stair_{r:g}" for r in ratios[::-1]), a.workers, a.weight, a.out)
    ds = designs(a.random)[: a.only]
    if a.keys:
        ds = [(k, d) for k, d in ds if k in set(a.keys)]
    jobs = [(k, d.to_dict(), obj, ratios, a.weight) for k, d in ds for obj in ("box", "cylinder")]
    rows = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers) as ex:
        for i, row in enumerate(ex.map(_row, jobs, chunksize=2)):
            rows.append(row)
            if (i + 1) % 20 == 0:
                print(f"{i + 1}/{len(jobs)} grasps, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    coarse, fine = (f"stair_{r:g}" for r in ratios)
    conv = [r for r in rows if agree(r[coarse]["F_A"], r[fine]["F_A"])]
    slow_ok = [r for r in conv if agree(r["slow"]["F_A"], r[fine]["F_A"])]
    fast_ok = [r for r in conv if agree(r["fast"]["F_A"], r[fine]["F_A"])]
    print(f"{len(rows)} grasps; staircase converged ({coarse} vs {fine}) on {len(conv)}")
    print(f"slow close agrees with the converged staircase on {len(slow_ok)} of {len(conv)}")
    print(f"fast close agrees with the converged staircase on {len(fast_ok)} of {len(conv)}")
    for k in ("slow", "fast"):
        print_strict(k, [(f"{r['key']} {r['object']}", r[coarse], r[fine], r[k]) for r in rows], listed=k == "slow")
    for k in ("slow", "fast"):
        st = sorted(r[k]["steps"] for r in rows)
        fw = sorted(r[k]["forwards"] for r in rows)
        ms = sorted(r[k]["s"] * 1e3 for r in rows)
        print(f"{k}: median steps {st[len(st) // 2]}, forwards {fw[len(fw) // 2]}, {ms[len(ms) // 2]:.1f} ms per grasp")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(rows, f, indent=1, default=lambda v: None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
