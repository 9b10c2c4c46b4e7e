"""Study throughput on this machine: `python benchmarks/study_throughput.py [--pop N --gens G --workers 1,2]`.

Prints JSON (see `gripperopt.study_bench`, opt/study_bench.py in docs/architecture.md, for what
each number means).
"""

import argparse
import json

from gripperopt import study_bench

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--pop", type=int, default=1000)
    ap.add_argument("--gens", type=int, default=2)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--mode", default="fixed")
    a = ap.parse_args()
    print(
        json.dumps(
            study_bench.run_study_bench(
                pop=a.pop, gens=a.gens, workers=[int(w) for w in a.workers.split(",")], mode=a.mode
            ),
            indent=2,
        )
    )
