"""Tasks: the paper's through a file is the default bit for bit, bad task files get one line and
exit 2, a three-grasp task has 27 variable parameters and runs as a study end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gripperopt as g

ROOT = Path(__file__).resolve().parent.parent
TASKS = ROOT / "examples" / "tasks"
PAPER_TOML, THREE = TASKS / "paper.toml", TASKS / "three_grasps.toml"
CLI = [sys.executable, "-m", "gripperopt"]


def cli(capsys, *args) -> tuple[int, str, str]:
    """Runs the command in this process: (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as e:
        g.cli.main(list(args))
    out = capsys.readouterr()
    return e.value.code, out.out, out.err


def test_the_paper_task_file_is_the_built_in_task_and_evaluates_byte_identically(capsys, tmp_path):
    assert g.load_task(PAPER_TOML) == g.paper_task()
    written = tmp_path / "copy.toml"  # the task a run folder keeps reads back as itself
    written.write_text(g.paper_task().to_toml())
    assert g.load_task(written) == g.paper_task()
    for name in ("paper-variable-best", "paper-fixed-best"):
        rc, default, err = cli(capsys, "evaluate", "--design-name", name, "--json")
        assert rc == 0, err
        rc, via_file, err = cli(capsys, "evaluate", "--design-name", name, "--json", "--task", str(PAPER_TOML))
        assert rc == 0, err
        assert via_file == default  # the same bytes
        assert list(json.loads(default)["constraints"]) == list(g.CONSTRAINTS)
    assert [p.name for p in g.parameters("variable", g.paper_task())] == [p.name for p in g.parameters("variable")]
    assert g.record.schema("variable", g.paper_task()) == g.record.schema("variable")


_GOOD = {
    "name": "a",
    "object": "cylinder",
    "radius_mm": 30,
    "type": "enveloping",
    "target_force_n": 2.0,
    "min_contact_force_n": 0.4,
}


def _toml(grasps: list[dict]) -> str:
    import tomli_w

    return tomli_w.dumps({"name": "t", "grasp": grasps})


@pytest.mark.parametrize(
    "grasps, expected",
    [
        (
            [{**_GOOD, "object": "cone"}],
            f"grasp 1 ('a'): field 'object' = 'cone' is not known; allowed: {', '.join(g.SHAPES)}",
        ),
        ([{**_GOOD, "radius_mm": 200}], "field 'radius_mm' = 200.0 is not allowed; allowed: a number in [5, 150] mm"),
        ([{**_GOOD, "radius_mm": 4}], "field 'radius_mm' = 4.0 is not allowed; allowed: a number in [5, 150] mm"),
        (
            [{**_GOOD, "object": "box", "radius_mm": None, "width_mm": 30, "height_mm": 151}],
            "field 'height_mm' = 151.0 is not allowed; allowed: a number in [5, 150] mm",
        ),
        (
            [_GOOD, {**_GOOD, "radius_mm": 40}],
            "grasp 2: field 'name' = 'a' is used twice (grasps 1 and 2); allowed: a name not used by another grasp",
        ),
        ([{k: v for k, v in _GOOD.items() if k != "type"}], "field 'type' is missing; allowed: enveloping, pinch"),
        (
            [{k: v for k, v in _GOOD.items() if k != "radius_mm"}],
            "field 'radius_mm' is missing; allowed: a number in [5, 150]",
        ),
        ([{**_GOOD, "colour": "red"}], "field 'colour' is not known; allowed: name, object, radius_mm, width_mm"),
        ([{**_GOOD, "type": "power"}], "field 'type' = 'power' is not known; allowed: enveloping, pinch"),
        ([{**_GOOD, "type": ["pinch"]}], "field 'type' = ['pinch'] is not known; allowed: enveloping, pinch"),
        ([{**_GOOD, "target_force_n": 0}], "field 'target_force_n' = 0.0 is not allowed; allowed: a force > 0 N"),
        (
            [{**_GOOD, "min_contact_force_n": -0.1}],
            "field 'min_contact_force_n' = -0.1 is not allowed; allowed: a force > 0 N",
        ),
        (
            [{**_GOOD, "objectives": ["F_A", "torque"]}],
            "field 'objectives' = ['F_A', 'torque'] is not allowed; a list of distinct entries of: F_A, sigma",
        ),
        ([{**_GOOD, "stiffness": "L"}], "field 'stiffness' = 'L' is not allowed"),
        ([{**_GOOD, "width_mm": 30}], "field 'width_mm' is not a size of a cylinder; allowed: radius_mm"),
        ([], "field 'grasp' has 0 entries; allowed: 1 to 8 [[grasp]] tables"),
    ],
)
def test_a_bad_task_file_gets_one_line_naming_field_value_and_allowed_and_exit_2(capsys, tmp_path, grasps, expected):
    grasps = [{k: v for k, v in gr.items() if v is not None} for gr in grasps]
    p = tmp_path / "bad.toml"
    p.write_text(_toml(grasps))
    rc, out, err = cli(capsys, "evaluate", "--design-name", "paper-fixed-best", "--task", str(p))
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith(f"error: --task: task file '{p}': ") and expected in lines[0], lines[0]
    assert "Traceback" not in err and out == ""


def test_a_missing_or_broken_task_file_and_a_design_of_another_task_are_one_line(capsys, tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[[grasp]\nname = ")
    for path, expected in ((tmp_path / "none.toml", "does not exist"), (bad, "is not valid TOML")):
        rc, _, err = cli(capsys, "evaluate", "--design-name", "paper-fixed-best", "--task", str(path))
        assert rc == 2 and len(err.strip().splitlines()) == 1 and expected in err, err
    rc, _, err = cli(capsys, "evaluate", "--design-name", "paper-variable-best", "--task", str(THREE))
    assert rc == 2 and "stiffness sets (SE, SP) are not those of the task 'three_grasps'" in err, err
    rc, _, err = cli(
        capsys, "evaluate", "--design-name", "paper-fixed-best", "--task", str(THREE), "--object", "cylinder"
    )
    assert rc == 2 and "--object 'cylinder' is not known; available: cyl30, cyl40, box, all" in err, err


def test_a_three_grasp_task_has_27_variable_parameters_and_its_own_objectives_and_constraints(tmp_path):
    task = g.load_task(THREE)
    names = [p.name for p in g.parameters("variable", task)]
    assert len(names) == 18 + 9 == 27 and len(g.parameters("fixed", task)) == 21
    assert names[13:22] == [f"{s}_S{i}" for s in ("cyl30", "cyl40", "box") for i in (1, 2, 3)]
    assert task.objective_names == ("f1", "f2", "f3", "f4", "f5", "f6")
    assert task.objective_label("f3") == "f3 = F_A(box)" and task.objective_label("f4") == "f4 = σ(F, cyl30)"
    assert task.constraint_names == (
        "L_F",
        "cyl30.FL2",
        "cyl30.FL3",
        "cyl30.F0",
        "cyl40.FL2",
        "cyl40.FL3",
        "cyl40.F0",
        "box.FL2",
        "box.FL3",
        "cyl30.norm",
        "cyl40.norm",
        "box.norm",
        "bounds",
    )
    d = g.random_designs(1, "variable", seed=3, task=task)[0]
    g.save_design(d, tmp_path / "d.json")
    assert g.load_design(tmp_path / "d.json", task=task) == d
    with pytest.raises(g.DesignError, match="is not a parameter of mode 'variable'"):
        g.load_design(tmp_path / "d.json")  # the paper's space has SE, SP instead
    fixed = g.preset("paper-fixed-best")
    ev = g.evaluate(fixed, task=task)
    paper = g.evaluate(fixed)
    assert list(ev.grasps) == ["cyl30", "cyl40", "box"] and list(ev.constraints) == list(task.constraint_names)
    # the 40 mm cylinder and the box are the paper's objects: the same grasps
    assert ev.grasps["cyl40"].F_A == paper.grasps["cylinder"].F_A and ev.grasps["box"].F_A == paper.grasps["box"].F_A
    assert ev.objectives["f2"] == paper.objectives["f2"] and ev.objectives["f6"] == paper.objectives["f3"]
    assert ev.grasps["cyl30"].feasible and abs(ev.grasps["cyl30"].F_A - ev.grasps["cyl40"].F_A) > 0.1


def test_the_grasp_types_are_a_registry_the_task_asks():
    """Each grasp type constrains its contact forces and orders the stiffness sets by the registry's
    order, whatever the task's; a name not in it is one line naming the valid ones."""
    assert list(g.GRASP_TYPES) == ["enveloping", "pinch"]
    for name, t in g.GRASP_TYPES.items():
        assert t.name == name and isinstance(t, g.GraspType)
        assert {"FL2", "FL3"} <= set(t.contact_keys) <= set(g.FORCE_KEYS)
    paper = g.paper_task()
    assert [gr.grasp_type.name for gr in paper.grasps] == ["pinch", "enveloping"]  # the box first
    assert [gr.name for gr in paper.by_type] == ["cylinder", "box"] and paper.stiffness_sets == ("SE", "SP")
    assert paper.grasp("cylinder").contact_keys == ("FL2", "FL3", "F0")
    with pytest.raises(g.GraspTypeError, match=r"^grasp type 'power' is not known; allowed: enveloping, pinch$"):
        g.Grasp(g.GraspObject(name="x", shape="cylinder", radius=0.02, grasp="power")).grasp_type


def test_a_new_grasp_type_is_one_registered_class(monkeypatch):
    """A grasp type added to the registry is read from a task file, constrains what it names and
    takes its place in the stiffness sets' order (docs/architecture.md, "Extension points")."""

    class Hook(g.GraspType):
        name = "hook"
        description = "phalanx 3 hooks the object"
        contact_keys = ("FL2", "FL3", "FL1")

    monkeypatch.setitem(g.GRASP_TYPES, "hook", Hook())
    task = g.task_from_dict(
        {"grasp": [{**_GOOD, "name": "h", "type": "hook"}, {**_GOOD, "name": "e", "radius_mm": 40}]}
    )
    assert task.grasp("h").grasp_type is g.GRASP_TYPES["hook"]
    assert [n for n in task.constraint_names if n.startswith("h.")] == ["h.FL2", "h.FL3", "h.FL1", "h.norm"]
    assert task.stiffness_sets == ("e_S", "h_S")  # the registry's order: enveloping, pinch, hook


def test_a_task_sets_each_grasps_target_force_minimum_force_and_objectives():
    cyl = {"name": "c", "object": "cylinder", "radius_mm": 40, "type": "enveloping", "min_contact_force_n": 0.2}
    task = g.task_from_dict(
        {
            "grasp": [
                {**cyl, "target_force_n": 3.0, "objectives": ["F_A"]},
                {**cyl, "name": "c2", "target_force_n": 2.0, "objectives": ["sigma"]},
            ]
        }
    )
    assert task.objectives == (("f1", "c", "F_A"), ("f2", "c2", "sigma"))
    d = g.preset("paper-fixed-best")
    ev = g.evaluate(d, task=task)
    c, c2 = ev.grasps["c"], ev.grasps["c2"]
    assert c.feasible and c2.feasible
    assert abs(c.norm - 3.0) < 2e-3 and abs(c2.norm - 2.0) < 2e-3 and c.F_A > c2.F_A
    assert ev.objectives == {"f1": c.F_A, "f2": c2.std}
    assert ev.constraints["c.FL3"] == pytest.approx(0.2 - c.forces["FL3"])
    assert abs(ev.constraints["c.norm"] - (abs(c.norm - 3.0) - 2e-3)) < 1e-12


def test_robustness_perturbs_every_grasp_of_the_task():
    task = g.load_task(THREE)
    d = g.preset("paper-fixed-best")
    samples = g.perturbed_samples(d, samples=50, seed=2, perturbation=g.Perturbation(0.1, 2.0, 0.2), task=task)
    for name in ("cyl30", "cyl40"):
        dr = np.array([t.grasp(name).object.radius - task.grasp(name).object.radius for _, t in samples]) * 1e3
        assert np.all(np.abs(dr) <= 2.0) and np.ptp(dr) > 2.0
    df = np.array([[t.grasp(n).force_target - 2.0 for n in task.names] for _, t in samples])
    assert np.all(df == df[:, :1]) and np.ptp(df) > 0.2  # one change of F_C for every grasp
    r = g.robustness(d, samples=2, seed=0, task=task)
    assert set(r.summary()["grasps"]) == {"cyl30", "cyl40", "box"}


def test_export_and_render_take_the_task(capsys, tmp_path):
    xml = tmp_path / "m.xml"
    rc, _, err = cli(
        capsys,
        "export-mjcf",
        "--design-name",
        "paper-fixed-best",
        "--task",
        str(THREE),
        "--object",
        "cyl30",
        "-o",
        str(xml),
    )
    assert rc == 0, err
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(xml))
    assert abs(m.geom_size[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object")][0] - 0.030) < 1e-12
    design = g.random_designs(1, "variable", seed=4, task=g.load_task(THREE))[0]
    assert g.draw.design_png(design)[:4] == b"\x89PNG"  # a design of the task's own stiffness sets draws
    img = g.render.render_grasp(g.preset("paper-fixed-best"), "cyl30", height=96, width=128, task=g.load_task(THREE))
    assert img.shape == (96, 128, 3) and g.render.object_pixel_fraction(img) > 0.01


def test_a_run_keeps_its_task_resumes_with_it_and_a_run_without_one_is_the_papers(tmp_path):
    task = g.load_task(THREE)
    run = g.run_optimization(
        g.make_config(mode="variable", pop_size=4, n_gen=1, seed=2, task=task),
        tmp_path / "v",
        runner=g.SerialRunner(),
        progress=False,
    )
    assert g.load_task(run / "task.toml") == task and g.open_run(run).task == task
    g.extend(run, 2)
    g.resume(run, runner=g.SerialRunner(), progress=False)
    r = g.read_run(run)
    assert r.finished and r.task == task and len(r.generations) == 2
    pop = r.last_population()
    assert {"cyl30_S1", "box_S3", "f6", "g_cyl40_F0", "cyl30_F_A"} <= set(pop) and "SE1" not in pop
    (run / "task.toml").unlink()  # a run from before tasks: the paper's
    assert g.open_run(run).task == g.paper_task()


def test_a_run_file_names_its_task_relative_to_itself_and_a_runs_config_toml_carries_it(capsys, tmp_path):
    (tmp_path / "tasks").mkdir()
    (tmp_path / "tasks" / "three.toml").write_text(THREE.read_text())
    runfile = tmp_path / "run.toml"
    runfile.write_text('mode = "fixed"\npop_size = 4\nn_gen = 1\ntask = "tasks/three.toml"\n')
    rc, _, err = cli(
        capsys, "optimize", "--config", str(runfile), "--out", str(tmp_path / "a"), "--workers", "1", "--quiet"
    )
    assert rc == 0, err
    assert g.open_run(tmp_path / "a").task == g.load_task(THREE)
    rc, _, err = cli(
        capsys,
        "optimize",
        "--config",
        str(tmp_path / "a" / "config.toml"),
        "--out",
        str(tmp_path / "b"),
        "--workers",
        "1",
        "--quiet",
    )
    assert rc == 0, err
    assert g.open_run(tmp_path / "b").task == g.load_task(THREE)
    runfile.write_text('mode = "fixed"\ntask = "nowhere.toml"\n')
    rc, _, err = cli(capsys, "optimize", "--config", str(runfile), "--out", str(tmp_path / "c"))
    assert rc == 2 and "nowhere.toml' does not exist" in err and len(err.strip().splitlines()) == 1, err


def test_a_three_grasp_study_runs_end_to_end_and_its_report_has_a_column_per_grasp(tmp_path):
    out = tmp_path / "study"
    args = CLI + [
        "study",
        "--task",
        str(THREE),
        "--pop",
        "8",
        "--gens",
        "2",
        "--seed",
        "3",
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-render",
        "--quiet",
    ]
    r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    task = g.load_task(THREE)
    for mode, n in (("fixed", 21), ("variable", 27)):
        info = g.open_run(out / mode)
        assert info.finished and info.n_gen == 2 and info.pop_size == 8 and info.task == task
        pop = g.read_run(out / mode).last_population()
        assert sum(p.name in pop for p in g.parameters(mode, task)) == n and "f6" in pop
    md = (out / "report" / "report.md").read_text()
    assert "| run | cyl30 | cyl40 | box |" in md
    assert "| algorithm: constraint_handling | epsilon |" in md  # the quick preset's, in the settings
    assert "f4 < 0.3 N and f5 < 0.3 N and f6 < 0.3 N, the smallest f1 + f2 + f3" in md
    header = (out / "report" / "tables" / "grasps_last_population.csv").read_text().splitlines()[0]
    assert header == "run,cyl30,cyl40,box"
    again = subprocess.run(CLI + ["study", "--out", str(out), "--no-render", "--quiet"], capture_output=True, text=True)
    assert again.returncode == 2 and "has the task 'three_grasps', not 'paper'" in again.stderr, again.stderr
    with pytest.raises(g.RunError, match="different tasks"):
        other = g.run_optimization(
            g.make_config(mode="fixed", pop_size=4, n_gen=1),
            tmp_path / "paper_run",
            runner=g.SerialRunner(),
            progress=False,
        )
        g.build_report([out / "fixed", other], tmp_path / "rep", render=False, robustness_samples=0)


def test_a_grasp_name_that_would_clash_with_constraint_columns_is_refused(tmp_path):
    """A grasp 'g_box' next to 'box' would give the force column g_box_FL2 and the constraint
    column g_ + box.FL2 the same name."""
    f = tmp_path / "t.toml"
    f.write_text(
        '[[grasp]]\nname = "g_box"\nobject = "box"\nwidth_mm = 30\nheight_mm = 50\ntype = "pinch"\n'
        "target_force_n = 2.0\nmin_contact_force_n = 0.4\n"
    )
    r = subprocess.run(
        CLI + ["evaluate", "--design-name", "paper-fixed-best", "--task", str(f)], capture_output=True, text=True
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "'name' = 'g_box'" in r.stderr and "g_" in r.stderr, r.stderr


def test_a_shape_not_in_the_registry_is_an_error_naming_the_valid_shapes():
    """No shape falls silently into another's branch: an object, a task dict and the task file's
    fields all come from the registry (``g.SHAPES``)."""
    allowed = ", ".join(g.SHAPES)
    with pytest.raises(g.ShapeError, match=f"^shape 'cone' is not known; allowed: {allowed}$"):
        g.GraspObject(name="c", shape="cone", radius=0.01)
    with pytest.raises(g.TaskError, match=f"field 'object' = 'cone' is not known; allowed: {allowed}"):
        g.task_from_dict({"grasp": [{**_GOOD, "object": "cone"}]})
    fields = {f for s in g.SHAPES.values() for f in s.fields}
    assert {"radius_mm", "width_mm", "height_mm"} <= fields
    for name, shape in g.SHAPES.items():  # every registered shape round-trips through its task fields
        sizes = {f: 20.0 + 5 * k for k, f in enumerate(shape.fields)}
        grasp = {**_GOOD, "object": name, **sizes}
        del grasp["radius_mm"]
        grasp.update(sizes)
        task = g.task_from_dict({"grasp": [grasp]})
        assert task.grasps[0].size_mm() == sizes and g.task_from_dict(task.to_dict()) == task
