"""The mutation check (scripts/mutation_check.py, docs/testing.md) stays applicable: every named
mutation's original snippet is still in its file exactly once and its tests exist. (The check
itself takes minutes and is not run here.)"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_mutation_still_applies():
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "mutation_check.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    n = int(r.stdout.split()[0])
    assert n >= 20, f"expected the 20+ named mutations of docs/testing.md, got {n}"
    listed = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "mutation_check.py"), "--list"],
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout
    for name in ("resume-from-0", "rule-le", "rule-nonfinite", "fig-min-plots-median", "fig6-plots-y-equals-x"):
        assert name in listed, name
