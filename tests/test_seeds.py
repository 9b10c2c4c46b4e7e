"""Several seeds: the study's folders, and the report's comparison over seeds against numpy."""

import shutil
import subprocess
import sys

import numpy as np

from gripperopt import read_run, summary
from report_fixtures import make_run

CLI = [sys.executable, "-m", "gripperopt"]
MEAN_F2 = "mean f2 of the last population (N)"


def _runs(root, seeds):
    return [make_run(root / f"seed{s}", mode, seed=s) for s in seeds for mode in ("fixed", "variable")]


def test_comparison_over_seeds_against_numpy(tmp_path):
    for p in _runs(tmp_path, (1, 2, 3)):  # make_run writes the seed into config.toml
        assert p.is_dir()
    runs = [read_run(p) for p in sorted(tmp_path.glob("seed*/run_*"))]
    cmp = summary.seed_comparison(runs)
    assert cmp["seeds"] == [1, 2, 3]
    # the mean f2 of the feasible last population, by hand, per seed
    red = []
    for s in (1, 2, 3):
        means = {}
        for mode in ("fixed", "variable"):
            pop = read_run(tmp_path / f"seed{s}" / f"run_{mode}").last_population()
            feas = np.asarray(pop["feasible"], dtype=bool)
            means[mode] = np.mean(np.asarray(pop["f2"], dtype=float)[feas])
        red.append(100 * (means["fixed"] - means["variable"]) / means["fixed"])
    st = cmp["stats"][MEAN_F2]["reduction_pct"]
    assert abs(st["median"] - np.median(red)) < 1e-9 and abs(st["min"] - min(red)) < 1e-9
    assert abs(st["max"] - max(red)) < 1e-9 and st["n"] == 3


def test_a_study_of_several_seeds_reports_over_them(tmp_path):
    out = tmp_path / "study"
    for s in (1, 2):  # finished runs in the study's layout: the study keeps them and reports
        for mode in ("fixed", "variable"):
            src = make_run(tmp_path / f"src{s}", mode, seed=s)
            (out / f"seed{s}").mkdir(parents=True, exist_ok=True)
            shutil.move(str(src), str(out / f"seed{s}" / mode))
    r = subprocess.run(
        CLI + ["study", "--out", str(out), "--seeds", "2", "--seed", "1", "--no-render", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("already finished, kept") == 4, r.stdout
    md = (out / "report" / "report.md").read_text()
    assert "## Variable vs fixed stiffness over seeds" in md and "rests on 2 seeds (1, 2)" in md
    assert (out / "report" / "tables" / "reductions_over_seeds.csv").is_file()
    # the explorer beside the report, of every run, linked from both report files
    page = (out / "report" / "explorer.html").read_text()
    for s in (1, 2):
        assert f'"label":"fixed, seed {s}"' in page and f'"label":"variable, seed {s}"' in page
    assert '<a href="explorer.html">' in (out / "report" / "report.html").read_text() and "](explorer.html)" in md
    bad = subprocess.run(CLI + ["study", "--out", str(tmp_path / "x"), "--seeds", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--seeds = 0 is not allowed" in bad.stderr


def test_a_one_seed_report_says_so(tmp_path):
    from gripperopt import build_report

    runs = _runs(tmp_path, (4,))
    md = build_report(runs, tmp_path / "rep", render=False, robustness_samples=0).md_path.read_text()
    assert "This comparison rests on one seed (seed 4);" in md
