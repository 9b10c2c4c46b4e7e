"""Two versions of the simulator timed side by side: `python benchmarks/bench_compare.py [--base REV] [--repeats N]`.

The machine is shared and noisy: whole `gripperopt bench` runs taken a minute apart differ by
20 %. So this exports ``--base`` (a git revision, default 68839e5: before issue 9's speed work)
to a temporary folder, starts one worker process on it and one on this checkout (both pinned
to the same core where the OS allows), and has them evaluate the same design one after the
other, design by design, ``--repeats`` times each in alternating order; a design's time is the
fastest of its repeats. Load from other processes then hits both of a pair alike.

Prints, per design set (the 200 seeded random designs of `gripperopt bench`, and the 100
shipped designs of a converged feasible population): the median time per design of each
version, the ratio of the medians and the median of the per-design ratios, and the median
step and ``mj_forward`` counts per grasp.

``--closing fast slow`` times this checkout once per closing speed (a worker each, all in the same
rotation with the base, which runs its own default, or ``--base-closing``): the slow close beside
the fast one and an older version in one run. ``--weight W`` gives the object a weight of W N
(``object_weight``) in every worker, the base's too (a base from 806e826 on). ``--population
RUN/MODE/evaluations/gen_00011.parquet ...`` adds the designs a study evaluated (the first
``--population-size`` of each file) as sets of their own: the workload of a run, not of random or
converged designs.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, os, sys, time
import gripperopt
sets = {"random": gripperopt.random_designs(int(sys.argv[1]), "variable", seed=0),
        "feasible": gripperopt.feasible_designs()}
for path in filter(None, os.environ.get("BENCH_POPULATIONS", "").split(os.pathsep)):
    import pyarrow.parquet as pq
    t = pq.read_table(path)
    cols = t.column_names
    names = cols[cols.index("mode") + 1 : cols.index("f1")]  # the design's parameters, as the store writes them
    sets[path] = [gripperopt.design_from_dict({"mode": r["mode"], **{n: r[n] for n in names}}) for r in t.to_pylist()]
kw = {"closing": sys.argv[2]} if len(sys.argv) > 2 and sys.argv[2] != "-" else {}
if len(sys.argv) > 3:
    kw["object_weight"] = float(sys.argv[3])
num = gripperopt.default_config(**kw) if kw else None
gripperopt.evaluate(sets["feasible"][0], numerics=num)  # warm: the first design of any set
print("ready", gripperopt.__file__, flush=True)
for line in sys.stdin:
    name, i = line.rsplit(" ", 1)
    d = sets[name][int(i)]
    t0 = time.perf_counter()
    ev = gripperopt.evaluate(d, numerics=num)
    t = time.perf_counter() - t0
    g = list(ev.grasps.values())
    print(json.dumps({"t": t, "steps": [x.steps for x in g], "forwards": [x.forwards for x in g]}), flush=True)
"""


NATIVE_DIR = Path("gripperopt/_src/sim")  # the compiled library: _*_native.c, built to _kernels*.so
# native.py's name of the library ("_static_native" before 2026-12-23): a base looks for its own
NATIVE_NAME = re.compile(r'^_NAME = "(\w+)"', re.M)


def library_name(src: Path) -> str:
    """The compiled library's name that ``src``'s native.py loads."""
    native = src / NATIVE_DIR / "native.py"
    m = NATIVE_NAME.search(native.read_text()) if native.exists() else None
    return m.group(1) if m else "_static_native"


def export(rev: str, dest: Path) -> Path:
    """``rev``'s package in ``dest``. Where every C source it has is this checkout's, byte for byte,
    the library this checkout built goes with it, so that both versions run the compiled paths (a
    git export has no build; without this a base with C sources would time the Python paths). A
    base with fewer C sources (before the gap scans and contact sums) calls only the ones it has."""
    blob = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "gripperopt"], check=True, capture_output=True
    ).stdout
    with tarfile.open(fileobj=BytesIO(blob)) as tf:
        tf.extractall(dest, filter="data")
    sources = sorted((dest / NATIVE_DIR).glob("_*_native.c"))
    here = library_name(ROOT)
    built = sorted((ROOT / NATIVE_DIR).glob(f"{here}*.so"))
    same = all(
        (ROOT / NATIVE_DIR / c.name).exists() and c.read_bytes() == (ROOT / NATIVE_DIR / c.name).read_bytes()
        for c in sources
    )
    if sources and built and same:
        # under the name the base's native.py loads (the suffix, e.g. .cpython-311-...so, kept)
        shutil.copy2(built[0], dest / NATIVE_DIR / (library_name(dest) + built[0].name[len(here) :]))
        print(
            f"base: the compiled library of this checkout ({built[0].name}; the same C sources: "
            f"{', '.join(c.name for c in sources)})",
            flush=True,
        )
    elif sources:
        # its own C sources: built there with its own setup.py (as `pip install` would), so that
        # the base times its compiled paths too, not its Python ones
        blob = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "setup.py"], capture_output=True).stdout
        if blob:
            with tarfile.open(fileobj=BytesIO(blob)) as tf:
                tf.extractall(dest, filter="data")
            build = subprocess.run(
                [sys.executable, "setup.py", "build_ext", "--inplace", "-q"], cwd=dest, capture_output=True, text=True
            )
        if blob and build.returncode == 0 and sorted((dest / NATIVE_DIR).glob(f"{library_name(dest)}*.so")):
            print(f"base: its own C sources ({', '.join(c.name for c in sources)}), built for it", flush=True)
        else:
            print("base: its C sources differ from this checkout's and did not build; the base runs the Python paths")
    return dest


def start(
    src: Path, designs: int, pin: bool, closing: str | None = None, weight: float | None = None
) -> subprocess.Popen:
    extra = [closing or "-", repr(weight)] if weight is not None else ([closing] if closing else [])
    cmd = [sys.executable, "-P", "-c", WORKER, str(designs), *extra]  # -P: not the cwd first
    if pin and hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) > 1:
        cmd = ["taskset", "-c", str(min(os.sched_getaffinity(0))), *cmd]
    p = subprocess.Popen(
        cmd, env=dict(os.environ, PYTHONPATH=str(src)), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    ready, where = p.stdout.readline().split()
    if Path(where).resolve().parents[1] != src.resolve():
        raise SystemExit(f"the worker for {src} imported {where}")
    return p


def ask(p: subprocess.Popen, name: str, i: int) -> dict:
    p.stdin.write(f"{name} {i}\n")
    p.stdin.flush()
    return json.loads(p.stdout.readline())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="68839e5")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--designs", type=int, default=200, help="random designs (bench seed 0)")
    ap.add_argument("--feasible", type=int, default=100, help="shipped converged-population designs (at most 100)")
    ap.add_argument("--no-pin", action="store_true", help="do not pin both workers to one core")
    ap.add_argument("--closing", nargs="+", default=None, help="this checkout's closing speeds, a worker each")
    ap.add_argument("--base-closing", default=None, help="the base's closing speed (default: its own default)")
    ap.add_argument("--weight", type=float, default=None, help="object_weight (N) in every worker, the base's too")
    ap.add_argument(
        "--population",
        nargs="+",
        default=[],
        metavar="PARQUET",
        help="a run's evaluations file (RUN/MODE/evaluations/gen_*.parquet): its designs as one more set",
    )
    ap.add_argument("--population-size", type=int, default=40, help="the first N designs of each --population")
    a = ap.parse_args()
    sizes = {"random": a.designs, "feasible": min(a.feasible, 100)}
    pops = [str(Path(p).resolve()) for p in a.population]
    for p in pops:
        if not Path(p).is_file():
            raise SystemExit(f"--population {p}: no such file")
        import pyarrow.parquet as pq

        sizes[p] = min(a.population_size, pq.read_metadata(p).num_rows)
    os.environ["BENCH_POPULATIONS"] = os.pathsep.join(pops)
    with tempfile.TemporaryDirectory() as tmp:
        workers = {"base": start(export(a.base, Path(tmp)), a.designs, not a.no_pin, a.base_closing, a.weight)}
        for c in a.closing or [None]:
            workers["head" if c is None else f"head {c}"] = start(ROOT, a.designs, not a.no_pin, c, a.weight)
        heads = [w for w in workers if w != "base"]
        try:
            for name, n in sizes.items():
                if n <= 0:
                    continue
                t: dict[str, list[float]] = {w: [] for w in workers}
                steps: dict[str, list[int]] = {w: [] for w in workers}
                fwd: dict[str, list[int]] = {w: [] for w in workers}
                order = list(workers)
                for i in range(n):
                    best = {w: float("inf") for w in workers}
                    for r in range(a.repeats):
                        k = (i + r) % len(order)  # each version first in turn
                        for w in order[k:] + order[:k]:
                            res = ask(workers[w], name, i)
                            best[w] = min(best[w], res["t"])
                            if r == 0:
                                steps[w] += res["steps"]
                                fwd[w] += res["forwards"]
                    for w in workers:
                        t[w].append(best[w] * 1e3)
                med = {w: statistics.median(v) for w, v in t.items()}
                parts = []
                for h in heads:
                    ratio = statistics.median(x / b for x, b in zip(t[h], t["base"]))
                    parts.append(
                        f"{h} {med[h]:.2f} ms (x{med[h] / med['base']:.3f}; median of per-design ratios "
                        f"{ratio:.3f}; steps/grasp {statistics.median(steps[h]):.0f}, mj_forward/grasp "
                        f"{statistics.median(fwd[h]):.0f})"
                    )
                print(
                    f"{name} ({n} designs, fastest of {a.repeats}, median per design): base ({a.base}) "
                    f"{med['base']:.2f} ms (steps/grasp {statistics.median(steps['base']):.0f}, mj_forward/grasp "
                    f"{statistics.median(fwd['base']):.0f}); " + "; ".join(parts),
                    flush=True,
                )
        finally:
            for p in workers.values():
                p.stdin.close()
                p.wait()


if __name__ == "__main__":
    main()
