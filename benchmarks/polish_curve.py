"""The polish's gain, measured on finished quick runs (docs/notebook/2026-12-17-cmaes-polish.md).

    python benchmarks/polish_curve.py add RUN OUT EVALS [polish_sigma=0.1 polish_restarts=5 ...]
    gripperopt optimize --resume OUT --workers 2
    python benchmarks/polish_curve.py curve OUT [OUT ...]

``add`` copies the finished run RUN to OUT with ``polish_evaluations = EVALS`` (and any other polish
setting) in its [algorithm] table and its status set to unfinished, so that ``--resume`` runs the
polish only. The polish follows the generations and changes nothing in them, so OUT ends as
``gripperopt optimize ... --polish EVALS`` from scratch would (the state after the last generation
is the checkpoint either way); one NSGA-II run then serves every polish setting. ``curve`` prints
the best feasible f1 + f2 of the last generation, after each 2,000 polish evaluations and at the
end, and the seconds of each part.
"""

from __future__ import annotations

import json
import re
import shutil
import sys
import tomllib
from pathlib import Path

import tomli_w

from gripperopt import store


def add(src: Path, dst: Path, evaluations: int, settings: list[str]) -> None:
    shutil.copytree(src, dst)
    cfg = tomllib.loads((dst / "config.toml").read_text())
    cfg["algorithm"]["polish_evaluations"] = evaluations
    for kv in settings:
        k, v = kv.split("=")
        cfg["algorithm"][k] = float(v) if "." in v else int(v)
    (dst / "config.toml").write_text(tomli_w.dumps(cfg))
    st = json.loads((dst / "status.json").read_text())
    (dst / "status.json").write_text(json.dumps({**st, "finished": False}, indent=2) + "\n")


def curve(run: Path) -> str:
    info = store.open_run(run)
    n = info.n_gen

    def best(g):
        return min(r["f1"] + r["f2"] for r in store.population_rows(run, g) if r["feasible"])

    m = re.search(r"finished: \d+ evaluations, ([\d.]+) s", (run / "log.txt").read_text())
    ga_s = float(m.group(1)) if m else float("nan")
    ev, marks, got = 0, list(range(2000, 100001, 2000)), []
    for g in range(n, info.generations_done):
        ev += len(store.gen_rows(run, "evaluations", g))
        if marks and ev >= marks[0]:
            got.append(f"{marks.pop(0)}: {best(g):.2f}")
    st = store.read_status(run)
    a = info.config["algorithm"]
    return (
        f"{run}: {info.mode}, seed {info.config['seed']}, sigma {a.get('polish_sigma', 0.03)}, popsize "
        f"{a.get('polish_popsize', 0) or 'default'}, restarts {a.get('polish_restarts', 0)}: generation {n - 1} "
        f"{best(n - 1):.2f} N ({ga_s:.0f} s); polish {', '.join(got) or '-'}; last {best(info.generations_done - 1):.2f} N "
        f"after {ev} evaluations ({float(st.elapsed_s or 0) - ga_s:.0f} s){'' if st.finished else ', unfinished'}"
    )


if __name__ == "__main__":
    if len(sys.argv) >= 5 and sys.argv[1] == "add":
        add(Path(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4]), sys.argv[5:])
    elif len(sys.argv) >= 3 and sys.argv[1] == "curve":
        for r in sys.argv[2:]:
            print(curve(Path(r)))
    else:
        sys.exit(__doc__)
