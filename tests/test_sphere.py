"""The sphere, the shape added through the registry alone (gripperopt/_src/sim/shapes.py): a task
with a sphere (enveloping) and the paper's box is read, modelled, grasped, rendered and searched."""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

import gripperopt as g

CLI = [sys.executable, "-m", "gripperopt"]
TASK = """name = "ball"
[[grasp]]
name = "ball"
object = "sphere"
radius_mm = 40
type = "enveloping"
target_force_n = 2.0
min_contact_force_n = 0.4
[[grasp]]
name = "box"
object = "box"
width_mm = 30
height_mm = 50
type = "pinch"
target_force_n = 2.0
min_contact_force_n = 0.4
"""


@pytest.fixture
def task_file(tmp_path):
    f = tmp_path / "ball.toml"
    f.write_text(TASK)
    return f


def test_a_sphere_is_modelled_as_a_sphere_and_grasped_like_the_cylinder_of_its_section(task_file, tmp_path):
    task = g.load_task(task_file)
    ball = task.grasp("ball").object
    assert "sphere" in g.SHAPES and ball.shape == "sphere" and ball.radius == pytest.approx(0.040)
    assert task.grasp("ball").describe() == "ball: sphere r = 40 mm, enveloping"
    assert g.load_task(task_file).to_toml() == task.to_toml()
    xml = tmp_path / "m.xml"
    g.export_mjcf(g.preset("paper-fixed-best"), ball, xml)
    m = mujoco.MjModel.from_xml_path(str(xml))
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object")
    assert m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_SPHERE and m.geom_size[gid][0] == pytest.approx(0.040)
    # the hand is planar, so the sphere starts where the cylinder of its radius does
    cyl = g.get_object("cylinder")
    lay = g.geometry.finger_layout(g.to_si(g.preset("paper-fixed-best"), cyl))
    assert g.scenes.start_height(ball, lay) == g.scenes.start_height(cyl, lay)
    ev = g.evaluate(g.preset("paper-fixed-best"), task=task)
    paper = g.evaluate(g.preset("paper-fixed-best"))
    b, c = ev.grasps["ball"], paper.grasps["cylinder"]
    assert b.feasible, b.reason
    assert abs(b.norm - 2.0) < 2e-3 and b.forces["F0"] > 0.4 and b.forces["FL3"] > 0.4  # enveloped: palm and tips
    assert abs(b.F_A - c.F_A) < 0.01 * c.F_A  # the sphere meets the fingers in the cylinder's section
    assert ev.grasps["box"].F_A == paper.grasps["box"].F_A  # the box is the paper's, bit for bit
    img = g.render.render_grasp(g.preset("paper-fixed-best"), "ball", height=96, width=128, task=task)
    assert img.shape == (96, 128, 3) and g.render.object_pixel_fraction(img) > 0.01  # checked: 80 mm wide


def test_a_sphere_and_box_study_runs_at_a_tiny_budget(task_file, tmp_path):
    out = tmp_path / "study"
    r = subprocess.run(
        CLI
        + [
            "study",
            "--task",
            str(task_file),
            "--pop",
            "8",
            "--gens",
            "2",
            "--seed",
            "1",
            "--out",
            str(out),
            "--workers",
            "1",
            "--no-render",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    task = g.load_task(task_file)
    for mode in ("fixed", "variable"):
        info = g.open_run(out / mode)
        assert info.finished and info.n_gen == 2 and info.task == task
        pop = g.read_run(out / mode).last_population()
        assert np.isfinite(np.asarray(pop["ball_F_A"], dtype=float)).any()  # some members grasp the sphere
    md = (out / "report" / "report.md").read_text()
    assert "ball: sphere r = 40 mm, enveloping" in md and "| run | ball | box |" in md
