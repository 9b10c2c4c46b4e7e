"""The in-place scene cache gives the model a fresh compile gives, whatever came before."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripperopt import compile_grasp_model
from gripperopt import default_config
from gripperopt import random_designs
from gripperopt import GraspSimulator
from gripperopt import SceneCache

FRESH_RTOL = 1e-9  # relative, against a fresh compile (mj_setConst vs the compiler's own arithmetic)


def _float_arrays(m):
    out = {}
    for name in dir(m):
        if not name.startswith("_"):
            v = getattr(m, name)
            if isinstance(v, np.ndarray) and v.dtype.kind == "f":
                out[name] = v.copy()
    return out


@pytest.mark.parametrize(
    "numerics",
    [default_config(), dataclasses.replace(default_config(), spring_torque_max=0.05)],
    ids=["linear springs", "saturating springs"],
)
def test_model_does_not_depend_on_history_and_matches_fresh_compile(numerics):
    designs = random_designs(8, "variable", seed=21)
    for obj in ("box", "cylinder"):
        a, b = SceneCache(obj, numerics=numerics), SceneCache(obj, numerics=numerics)
        a.load(designs[0])
        b.load(designs[1])
        for d in designs[2:]:
            ma, mb = _float_arrays(a.load(d).model), _float_arrays(b.load(d).model)
            mf = _float_arrays(compile_grasp_model(d, obj, numerics=numerics).model)
            for name in ma:
                assert np.array_equal(ma[name], mb[name]), f"{obj}: {name} depends on the previous design"
                assert np.allclose(ma[name], mf[name], rtol=FRESH_RTOL, atol=1e-12), (
                    f"{obj}: {name} differs from a fresh compile by {np.abs(ma[name] - mf[name]).max():.3g}"
                )


def test_cached_and_fresh_grasps_agree():
    cache = SceneCache("box")
    for d in random_designs(10, "variable", seed=22):
        r_cache = GraspSimulator(cache.load(d), data=cache.data).solve()
        r_fresh = GraspSimulator(compile_grasp_model(d, "box")).solve()
        assert r_cache.feasible == r_fresh.feasible, (r_cache.reason, r_fresh.reason)
        if r_fresh.feasible:
            rel = abs(r_cache.F_A - r_fresh.F_A) / r_fresh.F_A
            assert rel < 1e-6, f"expected the same F_A, got {r_cache.F_A} vs {r_fresh.F_A} N"
