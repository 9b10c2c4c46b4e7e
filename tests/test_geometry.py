"""Known answers for the planar geometry: where the object starts, and the joint limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gripperopt import to_si
from gripperopt import geometry, scenes
from gripperopt import preset

finger_layout = geometry.finger_layout
START_CLEARANCE, get_object, object_gaps, start_height = (
    scenes.START_CLEARANCE,
    scenes.get_object,
    scenes.object_gaps,
    scenes.start_height,
)

GAP_TOL = 1e-6  # m


def test_cylinder_on_the_palm_clears_the_fixed_best_design_by_hand():
    """Fixed best (L0 = 22.1, H1 = -4.5, W = 15 mm, theta = 44.5 deg): the centre line sits at
    n = H1 = -4.5 mm from joint 1, so phalanx 1's inner face runs a = W/2 + H1 = 3 mm inside
    joint 1 along n = (-cos theta, sin theta). A cylinder of r = 40 mm on the palm, centre
    C = (0, 40) mm, is (C - J1) . n - a - r = 43.80 - 3 - 40 = 0.80 mm from that face line, and
    the closest point, (C - J1) . u = 13.0 mm along the finger, lies on phalanx 1 ([10, 25.4] mm)."""
    layout = finger_layout(to_si(preset("paper-fixed-best"), "cylinder"))
    th = math.radians(44.5)
    c = np.array([-22.1, 40.0])  # C - J1, mm
    n, u = np.array([-math.cos(th), math.sin(th)]), np.array([math.sin(th), math.cos(th)])
    assert 10.0 < c @ u < 25.4
    expected = (c @ n - 3.0 - 40.0) * 1e-3
    got = object_gaps(get_object("cylinder"), layout, np.array([0.040]))[0]
    assert abs(got - expected) < GAP_TOL, f"expected gap {expected * 1e3:.4f} mm, got {got * 1e3:.4f} mm"


REST_CLEARANCE_MAX = 2e-3  # m: the paper's final population presses on constraint (9), so it barely clears


@pytest.mark.parametrize("name", ["paper-fixed-best", "paper-fixed-average"])
def test_paper_fixed_designs_rest_the_cylinder_on_the_palm(name):
    """Constraint (9) (F0 >= 0.4 N on the cylinder) holds for the paper's whole final population,
    so the open hand must leave room for the cylinder on the palm, and only just."""
    layout = finger_layout(to_si(preset(name), "cylinder"))
    cyl = get_object("cylinder")
    got = object_gaps(cyl, layout, np.array([cyl.radius]))[0]
    assert 0.0 < got < REST_CLEARANCE_MAX, (
        f"{name}: expected a rest clearance in (0, {REST_CLEARANCE_MAX * 1e3:g}) mm, got {got * 1e3:.3f} mm"
    )
    assert start_height(cyl, layout) == cyl.radius  # so it starts on the palm


def test_start_height_is_the_lowest_clear_height():
    """The variable best design's open hand overlaps a cylinder on the palm (by 4.1 mm), so the
    cylinder starts higher, at the lowest height that clears."""
    cyl, box = get_object("cylinder"), get_object("box")
    layout = finger_layout(to_si(preset("paper-fixed-best"), "box"))
    assert start_height(box, layout) == box.half_z  # the box fits on the palm
    layout = finger_layout(to_si(preset("paper-variable-best"), "cylinder"))
    z = start_height(cyl, layout)
    assert z > cyl.radius
    assert object_gaps(cyl, layout, np.array([z]))[0] >= START_CLEARANCE
    assert object_gaps(cyl, layout, np.array([z - 2e-6]))[0] < START_CLEARANCE, "a lower start would also clear"


def test_joint_limits_by_hand():
    """q1max = theta + atan(L1 / a1), q2max = 2 atan(L3 / a2), q3max = 2 atan(L5 / a3), a = W/2 + H:
    fixed best, a = 7.5 - 4.5, 7.5 - 3.6, 7.5 - 0.4 = 3, 3.9, 7.1 mm."""
    layout = finger_layout(to_si(preset("paper-fixed-best"), "box"))
    want = (math.radians(44.5) + math.atan2(10.0, 3.0), 2 * math.atan2(7.5, 3.9), 2 * math.atan2(9.5, 7.1))
    assert np.allclose(layout.q_max, want, atol=1e-12), (layout.q_max, want)


def _object_of(shape: str, size_mm: float = 40.0):
    """An object of a registered shape with every size field ``size_mm``."""
    import gripperopt as g

    grasp = {
        "name": "s",
        "object": shape,
        **{f: size_mm for f in g.SHAPES[shape].fields},
        "type": "enveloping",
        "target_force_n": 2.0,
        "min_contact_force_n": 0.4,
        "stiffness": "SE",
    }  # the paper's variable set
    return g.task_from_dict({"grasp": [grasp]}).grasps[0].object


@pytest.mark.parametrize("name", ["paper-fixed-best", "paper-variable-best"])
@pytest.mark.parametrize("shape", list(__import__("gripperopt").SHAPES))
def test_every_shapes_planar_gap_is_mujocos_distance_at_the_start(shape, name):
    """For every registered shape, the gap that its planar formula gives at the start height is the
    distance MuJoCo itself measures between the object's geom and the nearest phalanx of the
    compiled rest-pose model (mj_geomDistance), so the start is clear and as low as it can be."""
    import mujoco

    from gripperopt import compile_grasp_model

    obj = _object_of(shape)
    d = preset(name)
    gm = compile_grasp_model(d, obj)
    z = gm.start_z
    assert z >= obj.bottom_offset > 0 and obj.half_width > 0
    gap = object_gaps(obj, gm.layout, np.array([z]))[0]
    assert gap >= START_CLEARANCE - 1e-12
    if z > obj.bottom_offset:  # raised off the palm: a lower start would not clear
        assert object_gaps(obj, gm.layout, np.array([z - 2e-6]))[0] < START_CLEARANCE
    m, data = gm.model, mujoco.MjData(gm.model)
    mujoco.mj_forward(m, data)
    fromto = np.zeros(6)
    seen = min(mujoco.mj_geomDistance(m, data, gm.object_geom, int(p), 0.1, fromto) for p in gm.phalanx_geoms.ravel())
    assert abs(seen - gap) < 1e-5, f"{shape}: the planar formula gives {gap * 1e3:.4f} mm, MuJoCo {seen * 1e3:.4f} mm"
