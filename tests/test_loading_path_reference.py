"""The loading-path reference's strict count (benchmarks/loading_path_reference.py), on planted rows:
which grasps it counts, and which closes it calls a disagreement."""

import importlib.util
import math
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "loading_path_reference.py"


def _reference():
    spec = importlib.util.spec_from_file_location("loading_path_reference", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _r(F_A: float, reason: str = "") -> dict:
    return {"F_A": F_A, "reason": reason}


NAN = math.nan
NEVER = "|F| never reaches 2 N"
SNAP = "snap-through: |F| jumps from 0.0001 to 5.2 N at 245.5 N"
NO_REST = "no settled state at F_A = 20.25 N on the loading path (the grasp keeps moving)"
REFUSED = "more than one answer of the slow close (not converged in its step): F_A = 15.55 N at 0.01 rad a step"


def test_the_strict_count_takes_converged_staircases_at_rest_and_a_failure_only_of_its_kind():
    ref = _reference()
    cases = [
        ("held, within 0.5 %", _r(10.0), _r(10.01), _r(10.04)),
        ("held, 0.9 % under", _r(73.05), _r(73.05), _r(72.39)),
        ("refused where the staircase holds", _r(10.69), _r(10.69), _r(NAN, REFUSED)),
        (
            "ejected where the staircase never reaches F_C",
            _r(NAN, NEVER),
            _r(NAN, NEVER),
            _r(NAN, "object ejected: ..."),
        ),
        ("never where the staircase snaps through", _r(NAN, SNAP), _r(NAN, SNAP), _r(NAN, NEVER)),
        ("not converged: excluded", _r(15.41), _r(10.49), _r(10.49)),
        ("failures of two kinds: not converged, excluded", _r(NAN, NEVER), _r(NAN, SNAP), _r(NAN, SNAP)),
        ("no rest at both ratios: excluded", _r(NAN, NO_REST), _r(NAN, NO_REST), _r(23.25)),
    ]
    n, bad = ref.strict(cases)
    assert n == 5, f"expected the 5 converged staircases at rest to be counted, got {n}"
    got = sorted(line.split(":")[0].strip() for line in bad)
    want = sorted(["held, 0.9 % under", "refused where the staircase holds", "never where the staircase snaps through"])
    assert got == want, f"expected the disagreements {want}, got {got}"
    assert ref.kind("") == "held" and ref.kind(NO_REST) == "no rest" and ref.kind(SNAP) == "snap-through"
