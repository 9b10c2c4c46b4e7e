"""The paper's objects as the compiled model holds them, against docs/model.md ("Objects are 60 mm
deep", "mass 20 g", a 40 mm cylinder, a 30 mm x 50 mm box), and an object of an unknown shape
(issue 34: the mutation score's survivors)."""

from __future__ import annotations

import mujoco
import pytest

import gripperopt as g

ShapeError, geometry, scenes, to_si = g.ShapeError, g.geometry, g.scenes, g.to_si

SIZE_TOL_M = 1e-12
MASS_TOL_KG = 1e-12
# docs/model.md: (x, y, z) half sizes of the object's geom (m); a capsule's third size is unused
PAPER = {"box": (0.015, 0.030, 0.025), "cylinder": (0.040, 0.030, None)}


@pytest.mark.parametrize("name", ["box", "cylinder"])
def test_the_paper_objects_are_60_mm_deep_and_weigh_20_g_in_the_model(name):
    m = g.compile_grasp_model(g.preset("paper-fixed-best"), name).model
    geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object")
    for axis, want in zip("xyz", PAPER[name]):
        if want is not None:
            got = float(m.geom_size[geom]["xyz".index(axis)])
            assert abs(got - want) <= SIZE_TOL_M, f"{name} half size along {axis}: got {got} m, expected {want} m"
    mass = float(m.body_mass[m.geom_bodyid[geom]])
    assert abs(mass - 0.020) <= MASS_TOL_KG, f"{name}: got {mass} kg, expected 0.020 kg"


def test_an_object_of_an_unknown_shape_is_a_shape_error_naming_the_known_ones():
    with pytest.raises(ShapeError, match="shape 'cone' is not known; allowed: cylinder, box, sphere"):
        g.scenes.GraspObject(name="cone", shape="cone", radius=0.02)


def test_a_pinch_object_taller_than_the_pads_starts_1_mm_above_the_palm():
    """The pinch start is the pads' height (64.8 mm for the fixed best design) unless that puts the
    object's bottom within 1 mm of the palm (docs/model.md): a 140 mm tall, 10 mm wide box starts
    with its centre at 70 + 1 mm (the open hand is clear of it there)."""
    import dataclasses

    layout = geometry.finger_layout(to_si(g.preset("paper-fixed-best"), "box"))
    tall = dataclasses.replace(scenes.box(), half_x=0.005, half_z=0.070)
    assert scenes.pinch_height(layout) < 0.070, scenes.pinch_height(layout)  # the pads are lower than its centre
    got = scenes.start_height(tall, layout, "pinch")
    assert abs(got - 0.071) <= SIZE_TOL_M, f"got {got * 1e3:.4f} mm, expected 71 mm"


@pytest.mark.parametrize("radius_mm, lifted", [(40.0, False), (43.0, True), (43.1752, True), (50.0, True)])
def test_the_palm_start_is_the_lowest_height_on_a_1_um_grid_that_clears_the_open_hand(radius_mm, lifted):
    """Cylinders on the fixed best design: 40 mm sits on the palm; 43 mm must be lifted by less than
    the scan's first 0.5 mm step, 43.1752 mm by 0.501 mm (the first height of the fine scan after that
    step), 50 mm by several steps. The start clears the open hand by
    START_CLEARANCE (0.2 mm) and 1 um lower does not (each gap from object_gaps)."""
    import dataclasses

    layout = geometry.finger_layout(to_si(g.preset("paper-fixed-best"), "cylinder"))
    obj = dataclasses.replace(scenes.cylinder(), radius=radius_mm * 1e-3)
    z = scenes.start_height(obj, layout)
    gap = lambda h: float(scenes.object_gaps(obj, layout, h)[0])  # noqa: E731
    assert gap(z) >= 0.2e-3, f"r {radius_mm} mm: the start {z * 1e3:.4f} mm is only {gap(z) * 1e3:.4f} mm clear"
    if lifted:
        assert z > obj.bottom_offset and gap(z - 1e-6) < 0.2e-3, (
            f"r {radius_mm} mm: 1 um below the start {z * 1e3:.4f} mm is {gap(z - 1e-6) * 1e3:.4f} mm clear already"
        )
    else:
        assert z == obj.bottom_offset, f"r {radius_mm} mm: got {z} m, expected the palm {obj.bottom_offset} m"
