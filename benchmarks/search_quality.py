"""Search quality over seeds, against random sampling at the same budget:
`python benchmarks/search_quality.py --mode fixed --pop 100 --gens 40 --seeds 1,2 --methods quick,random`
(a method may change a preset's settings: `quick+decision_crowding=1`).

Prints a table (per seed, then median and range per method) and writes it as CSV (--csv). What
each column means: gripperopt.search_quality (opt/search_quality.py).
"""

import argparse
import sys

from gripperopt import ConfigError, LocalPoolRunner, search_quality

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", default="fixed", choices=["fixed", "variable"])
    ap.add_argument("--pop", type=int, default=100)
    ap.add_argument("--gens", type=int, default=40)
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument(
        "--methods",
        default="quick,random",
        help="algorithm presets, a preset with settings changed (quick+decision_crowding=1+pm_eta=10), and/or 'random'",
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--csv", default="search_quality.csv")
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    with LocalPoolRunner(a.workers) as runner:
        try:  # every method is checked before the first run starts
            rows = search_quality.search_quality(
                a.mode,
                pop=a.pop,
                gens=a.gens,
                seeds=seeds,
                methods=a.methods.split(","),
                runner=runner,
                progress=lambda r: print(f"  {r['method']} seed {r['seed']} done", flush=True),
            )
        except (ValueError, ConfigError) as e:
            sys.exit(f"search_quality: {e}")
    rows = search_quality.with_medians(rows)
    print(
        f"{a.mode}, {a.pop} x {a.gens} per seed; hypervolume against (f1, f2, f3, f4) = "
        f"{search_quality.REFERENCE_POINT} N"
    )
    print(search_quality.format_table(rows))
    print(f"wrote {search_quality.write_csv(rows, a.csv)}")
