"""The Python API in one go: evaluate a preset, run a tiny optimisation, read the run, build a
report. `python examples/api_tour.py [OUT_DIR]` (about 10 s on one core; OUT_DIR: a temporary
folder by default)."""

import sys
import tempfile
from pathlib import Path

import gripperopt as g


def main(out: Path) -> None:
    # 1. A design from the paper, both grasps simulated: forces, objectives, constraints.
    design = g.preset("paper-fixed-best")
    ev = g.evaluate(design)
    print(
        f"paper-fixed-best: f1 = {ev.objectives['f1']:.2f} N, f2 = {ev.objectives['f2']:.2f} N "
        f"(paper: {g.PAPER_REPORTED['paper-fixed-best']['f1']} / {g.PAPER_REPORTED['paper-fixed-best']['f2']} N), "
        f"feasible: {ev.feasible}"
    )

    # 1b. Other grasps: a task file (docs/tasks.md) names them; every step below takes task=.
    task = g.load_task(Path(__file__).parent / "tasks" / "three_grasps.toml")
    ev3 = g.evaluate(design, task=task)
    print(f"task {task.name}: " + ", ".join(f"F_A({n}) = {r.F_A:.2f} N" for n, r in ev3.grasps.items()))

    # 2. A tiny NSGA-II run (population 8, 2 generations) on one core, into a run folder.
    config = g.make_config(mode="fixed", pop_size=8, n_gen=2, seed=1)
    run_dir = g.run_optimization(config, out / "run", runner=g.SerialRunner(), progress=False)
    # g.resume(run_dir, runner=...) continues an interrupted run; g.extend(run_dir, 4) asks for more generations.

    # 3. Read the run back: its status, and the columns of every complete generation.
    run = g.read_run(run_dir)
    print(f"{run.label}: {run.progress_text()}")
    best = g.best_member(run.last_population(), run.mode)
    if best is None:
        print("best design: none feasible yet (a run this small often has none)")
    else:
        how = "by the paper's rule" if best.by_rule else "fallback: no member meets f3, f4 < 0.3 N"
        print(f"best design ({how}): f1 = {best.objectives['f1']:.2f} N, f2 = {best.objectives['f2']:.2f} N")

    # 4. The report (Markdown and a self-contained HTML page; renderings left out for speed).
    report = g.build_report([run_dir], out / "report", render=False)
    print(f"report: {report.html_path}")


if __name__ == "__main__":
    if len(sys.argv) > 1:
        main(Path(sys.argv[1]))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(Path(tmp))
