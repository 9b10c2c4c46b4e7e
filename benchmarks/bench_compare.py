"""Two versions of the simulator timed in the same run: `python benchmarks/bench_compare.py [--base REV] [--rounds N]`.

The machine is shared and noisy, so a timing only means something against another taken
beside it. This exports ``--base`` (a git revision, default 68839e5: before issue 9's speed
work) to a temporary folder and runs ``gripperopt bench --json`` alternately from it and from
this checkout, ``--rounds`` times each (random designs and, with ``--feasible``, the shipped
converged-population set too), each in a fresh process pinned to one core where the OS allows.
Prints each run's median and the median over rounds of both, their ratio, and the step and
``mj_forward`` counts per grasp.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def export(rev: str, dest: Path) -> Path:
    blob = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "gripperopt"], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(blob)) as tf:
        tf.extractall(dest, filter="data")
    return dest


def bench(src: Path, args: list[str], pin: bool = True) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, "-m", "gripperopt", "bench", "--json", *args]
    if pin and hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) > 1:
        cmd = ["taskset", "-c", str(min(os.sched_getaffinity(0))), *cmd]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="68839e5")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--designs", type=int, default=200)
    ap.add_argument("--feasible", action="store_true", help="also the shipped converged-population set")
    ap.add_argument("--no-pin", action="store_true", help="do not pin to one core")
    a = ap.parse_args()
    kinds = {"random": ["--designs", str(a.designs)]}
    if a.feasible:
        kinds["feasible"] = ["--feasible", "--designs", "100"]
    with tempfile.TemporaryDirectory() as tmp:
        base = export(a.base, Path(tmp))
        srcs = {"base": base, "head": ROOT}
        res = {k: {"base": [], "head": []} for k in kinds}
        for i in range(a.rounds):
            for kind, args in kinds.items():
                order = ("base", "head") if i % 2 == 0 else ("head", "base")
                for who in order:
                    r = bench(srcs[who], args, pin=not a.no_pin)
                    res[kind][who].append(r)
                    print(f"round {i + 1} {kind:8s} {who}: median {r['median_ms']:.2f} ms, p90 {r['p90_ms']:.2f} ms, "
                          f"steps {r['median_steps_per_grasp']:.0f}, forwards {r['median_forwards_per_grasp']:.0f}",
                          flush=True)
    print()
    for kind, by in res.items():
        med = {w: statistics.median(r["median_ms"] for r in rs) for w, rs in by.items()}
        p90 = {w: statistics.median(r["p90_ms"] for r in rs) for w, rs in by.items()}
        st = {w: rs[0]["median_steps_per_grasp"] for w, rs in by.items()}
        fw = {w: rs[0]["median_forwards_per_grasp"] for w, rs in by.items()}
        print(f"{kind}: base ({a.base}) {med['base']:.2f} ms (p90 {p90['base']:.2f}), head {med['head']:.2f} ms "
              f"(p90 {p90['head']:.2f}); head/base = {med['head'] / med['base']:.3f}; steps/grasp {st['base']:.0f} -> "
              f"{st['head']:.0f}, mj_forward/grasp {fw['base']:.0f} -> {fw['head']:.0f}")


if __name__ == "__main__":
    main()
