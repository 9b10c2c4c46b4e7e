"""The public face: tests, benchmarks and the example use `gripperopt` only, and the example runs."""

import re
import subprocess
import sys
from pathlib import Path

import gripperopt

ROOT = Path(__file__).resolve().parent.parent


def test_no_test_or_benchmark_imports_src():
    pattern = re.compile(r"gripperopt\._src")
    offenders = [f"{p.relative_to(ROOT)}:{i}" for folder in ("tests", "benchmarks", "examples")
                 for p in sorted((ROOT / folder).glob("*.py")) if p.name != Path(__file__).name
                 for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not offenders, offenders


def test_every_public_name_resolves():
    for name in dir(gripperopt):
        if not name.startswith("_"):
            assert getattr(gripperopt, name) is not None, name


def test_the_example_runs(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "api_tour.py"), str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "report" / "report.html").is_file()
    assert "best design" in r.stdout
