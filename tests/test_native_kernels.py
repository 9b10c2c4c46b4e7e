"""The compiled start-height gaps (_gaps_native.c) and contact sums (_contacts_native.c) against the
Python paths, bit for bit, and the open hand's corners (Python floats) against the frames they are
built from. (The compiled static solve: test_native_static.py.)"""

from __future__ import annotations

import numpy as np
import pytest

import gripperopt
from gripperopt import GraspSimulator, compile_grasp_model, geometry, native, scenes, to_si

needs_native = pytest.mark.skipif(native.library() is None, reason=native.status())
N_DESIGNS = 60  # seeded random designs per mode, and the shipped feasible ones


def _layouts():
    designs = (
        list(gripperopt.random_designs(N_DESIGNS, "variable", seed=31))
        + list(gripperopt.random_designs(N_DESIGNS, "fixed", seed=32))
        + list(gripperopt.feasible_designs())
    )
    for d in designs:
        for name in ("cylinder", "box"):
            obj = scenes.get_object(name)
            yield obj, geometry.finger_layout(to_si(d, obj))


def _bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).view(np.int64)  # -0.0 and 0.0 differ here


@needs_native
def test_compiled_gaps_are_numpys_bit_for_bit():
    compared = 0
    for obj, layout in _layouts():
        rects = scenes._open_hand(layout)
        z = obj.bottom_offset + np.concatenate([np.arange(0, 601) * 0.5e-3, np.arange(1, 501) * 1e-6])
        centres = np.column_stack([np.zeros_like(z), z])
        if obj.shape == "cylinder":
            got = geometry.circle_quads_gaps(centres, obj.radius, rects)
            want = geometry._circle_quads_gaps_numpy(centres, obj.radius, rects)
        else:
            hx, hz = obj.half_x, obj.half_z
            quad = np.array([[-hx, -hz], [hx, -hz], [hx, hz], [-hx, hz]])
            got = geometry.quad_quads_gaps(quad, centres, rects)
            want = geometry._quad_quads_gaps_numpy(quad, centres, rects)
        differ = np.flatnonzero(_bits(got) != _bits(want))
        assert differ.size == 0, (
            f"{obj.name}: {differ.size} of {z.size} gaps differ, first at z = {z[differ[0]]!r} m: "
            f"{got[differ[0]]!r} (C) != {want[differ[0]]!r} (numpy)"
        )
        compared += z.size
    assert compared >= 2 * (2 * N_DESIGNS) * 1101


def test_start_heights_are_the_same_without_the_compiled_gaps(monkeypatch):
    pairs = list(_layouts())
    with_lib = [scenes.start_height(obj, layout) for obj, layout in pairs]
    monkeypatch.setattr(geometry, "_native_gaps", lambda: None)
    without = [scenes.start_height(obj, layout) for obj, layout in pairs]
    differ = [k for k, (a, b) in enumerate(zip(with_lib, without)) if a.hex() != b.hex()]
    assert not differ, (
        f"{len(differ)} of {len(pairs)} start heights differ, first {with_lib[differ[0]]!r} != {without[differ[0]]!r} m"
    )
    assert (
        sum(h > obj.bottom_offset for h, (obj, _) in zip(without, pairs)) > 20
    )  # the scans ran, not only the palm test


def test_corners_are_the_frames_corners_bit_for_bit():
    rng = np.random.default_rng(5)
    for k, (_, layout) in enumerate(_layouts()):
        q = (0.0, 0.0, 0.0) if k % 2 else tuple(rng.uniform(-0.3, 1.5, 3))
        for side in (+1, -1):
            got = geometry.phalanx_corners(layout, q, side)
            half_w = layout.width / 2
            want = np.array(
                [
                    [
                        o + uu * u + (ph.n_centre + nn) * n
                        for uu, nn in ((ph.u0, -half_w), (ph.u1, -half_w), (ph.u1, half_w), (ph.u0, half_w))
                    ]
                    for (o, u, n), ph in zip(geometry.phalanx_frames(layout, q, side), layout.phalanges)
                ]
            )
            assert got.shape == (3, 4, 2) and np.array_equal(_bits(got), _bits(want)), f"layout {k}, side {side}, q {q}"


@needs_native
@pytest.mark.parametrize("obj", ["box", "cylinder"])
def test_compiled_contact_sums_are_the_python_loops_bit_for_bit(obj):
    designs = list(gripperopt.feasible_designs()[:8]) + list(gripperopt.random_designs(8, "variable", seed=33))
    states = touching = 0
    for i, design in enumerate(designs):
        sims = [GraspSimulator(compile_grasp_model(design, obj)) for _ in range(2)]
        sims[1]._lib = None  # the Python loop, for the whole protocol
        c, p = (sim.solve() for sim in sims)
        assert (c.feasible, c.reason, c.steps, c.forwards) == (p.feasible, p.reason, p.steps, p.forwards), f"design {i}"
        assert c.F_A.hex() == p.F_A.hex() and all(c.forces[k].hex() == p.forces[k].hex() for k in c.forces), (
            f"design {i}"
        )
        sim = sims[0]  # and at the state it ended in, one measurement both ways
        got = sim.measure(c.F_A)
        forces, pen = sim._contact_sums()
        assert [f.hex() for f in got.forces.tolist()] == [
            f.hex() for f in forces
        ] and got.penetration.hex() == pen.hex()
        states += 1
        touching += sim.d.ncon > 0
    assert states == len(designs) and touching >= 4
