"""The README's main job, end to end (several minutes): `python -m pytest -m slow`."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from gripperopt import store

pytestmark = pytest.mark.slow

CLI = [sys.executable, "-m", "gripperopt"]


def test_quick_study_reaches_feasible_designs_and_reports(tmp_path):
    out = subprocess.run(
        [*CLI, "study", "--search", "quick", "--out", str(tmp_path / "s"), "--quiet"],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert out.returncode == 0, out.stderr
    html = (tmp_path / "s" / "report" / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 6
    for mode in ("fixed", "variable"):
        run = tmp_path / "s" / mode
        info = store.open_run(run)
        assert info.finished
        last = store.table_to_arrays(store.read_population(run))
        share = float(np.mean(last["feasible"]))
        assert share > 0.5, f"{mode}: expected most of the last population feasible, got {share:.0%}"
