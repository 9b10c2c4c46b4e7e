"""Determinism, robustness over the design space, the JSON schema and one-line CLI errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from gripperopt import (
    DesignError,
    bounds,
    design_from_dict,
    design_from_vector,
    design_to_vector,
    finger_length_mm,
    load_design,
    parameters,
    random_designs,
    save_design,
)
from gripperopt import CONSTRAINTS as CONSTRAINT_NAMES, evaluate
from gripperopt import SHAPES, preset

CLI = [sys.executable, "-m", "gripperopt"]


def run_cli(*args, **kw):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, **kw)


def test_vector_roundtrip_and_finger_length():
    for mode, n in (("fixed", 21), ("variable", 24)):
        assert len(parameters(mode)) == n
        d = random_designs(1, mode, seed=2)[0]
        assert design_from_vector(design_to_vector(d), mode) == d
    d = preset("paper-fixed-best")
    # eq. (2): 10 + 2 (7.7 + 7.5 + 5 + 9.5 + 18.5) = 106.4 mm
    assert math.isclose(finger_length_mm(d), 106.4, abs_tol=1e-9)


def test_json_roundtrip(tmp_path):
    d = preset("paper-variable-best")
    save_design(d, tmp_path / "d.json")
    assert load_design(tmp_path / "d.json") == d


def test_same_design_same_numbers_in_process_and_in_another_process():
    d = preset("paper-fixed-best")
    a, b = evaluate(d).to_dict(), evaluate(d).to_dict()
    assert a == b
    out = run_cli("evaluate", "--design-name", "paper-fixed-best", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == json.loads(json.dumps(a)), "another process gave different numbers"


def test_thousand_random_designs_and_corners_never_raise():
    lo, hi = bounds("variable")
    rng = np.random.default_rng(7)
    corners = [lo, hi] + [np.where(rng.random(lo.shape) < 0.5, lo, hi) for _ in range(30)]
    designs = random_designs(1000, "variable", seed=123) + [design_from_vector(c, "variable") for c in corners]
    n_feasible_grasps = 0
    for d in designs:
        ev = evaluate(d)
        assert set(ev.constraints) == set(CONSTRAINT_NAMES)
        for name, g in ev.grasps.items():
            n_feasible_grasps += g.feasible
            if not g.feasible:
                assert g.reason, f"infeasible {name} grasp without a reason"
                assert g.violation > 0
        if not ev.feasible:
            assert ev.reason and ev.violation > 0
    assert n_feasible_grasps > 100, f"only {n_feasible_grasps} grasps reached 2 N"


@pytest.mark.parametrize(
    "content, field",
    [
        ('{"mode": "fixed", "L0": 45}', "L0"),
        ("not json", "JSON"),
        ("[1, 2]", "JSON object"),
    ],
)
def test_bad_design_files_are_refused_with_one_line(tmp_path, content, field):
    p = tmp_path / "bad.json"
    p.write_text(content)
    out = run_cli("evaluate", str(p))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def _full(**changes):
    d = preset("paper-fixed-best").to_dict()
    d.update(changes)
    return d


@pytest.mark.parametrize(
    "data, msg",
    [
        (_full(L0=45.0), "'L0' = 45 mm is outside the bounds; allowed: [10, 40] mm"),
        (_full(theta=float("nan")), "'theta' = nan is not finite"),
        (_full(Q9=1.0), "'Q9' is not a parameter"),
        ({k: v for k, v in _full().items() if k != "K2"}, "'K2' is missing; allowed: [-5.5, 5.5] mm"),
        (_full(S1="soft"), "'S1' = 'soft' is not a number"),
        (_full(mode="elastic"), "mode 'elastic' is not known; available: fixed, variable"),
    ],
)
def test_design_errors_name_field_value_and_range(data, msg):
    with pytest.raises(DesignError) as e:
        design_from_dict(data)
    assert msg in str(e.value)
    assert "\n" not in str(e.value)


def test_cli_errors_exit_2(tmp_path):
    p = tmp_path / "nan.json"
    p.write_text(json.dumps(_full()).replace("44.5", "NaN"))
    for args, text in [
        (("evaluate", str(p)), "not finite"),
        (("evaluate", "--design-name", "sphre"), "available"),
        (("evaluate", "--design-name", "paper-fixed-best", "--object", "ball"), "available: box, cylinder, all"),
        (("evaluate",), "give a DESIGN.json or --design-name"),
    ]:
        out = run_cli(*args)
        assert out.returncode == 2, (args, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1 and text in out.stderr, out.stderr


def test_export_mjcf_opens_and_matches(tmp_path):
    f = tmp_path / "m.xml"
    out = run_cli("export-mjcf", "--design-name", "paper-variable-best", "--object", "cylinder", "-o", str(f))
    assert out.returncode == 0, out.stderr
    m = mujoco.MjModel.from_xml_path(str(f))
    assert (m.nq, m.ntendon, m.nu) == (7, 2, 2)
    d = mujoco.MjData(m)
    d.ctrl[:] = 10
    mujoco.mj_step(m, d, nstep=100)
    assert np.all(np.isfinite(d.qpos))


@pytest.mark.parametrize("name", ["paper-fixed-best", "paper-variable-best"])
def test_evaluate_json_schema(name):
    out = run_cli("evaluate", "--design-name", name, "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)  # strict JSON: a failed grasp's F_A is null, not NaN
    assert set(data) >= {"design", "grasps", "objectives", "constraints"}
    for obj in ("box", "cylinder"):
        g = data["grasps"][obj]
        assert set(g) >= {"F_A", "F_total_actuator", "forces", "norm", "std", "feasible", "reason", "steps"}
        assert set(g["forces"]) == {"F0", "FL1", "FL2", "FL3", "FR1", "FR2", "FR3"}
    assert set(data["objectives"]) == {"f1", "f2", "f3", "f4"}


def _grasp_of_shape(shape: str):
    """A task with a grasp of ``shape`` and that grasp's name: the paper's own object where the paper
    has one of that shape, else a one-grasp task with every size 40 mm (enveloping)."""
    import gripperopt as g

    paper = g.paper_task()
    for gr in paper.grasps:
        if gr.object.shape == shape:
            return paper, gr.name
    grasp = {
        "name": "s",
        "object": shape,
        **{f: 40.0 for f in g.SHAPES[shape].fields},
        "type": "enveloping",
        "target_force_n": 2.0,
        "min_contact_force_n": 0.4,
    }
    return g.task_from_dict({"grasp": [grasp]}), "s"


def _sensor_forces(m, d) -> dict[str, float]:
    out = {}
    for k in ("F0", "FL1", "FL2", "FL3", "FR1", "FR2", "FR3"):
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, k)
        out[k] = float(np.linalg.norm(d.sensordata[m.sensor_adr[sid] : m.sensor_adr[sid] + 3]))
    return out


@pytest.mark.parametrize("writer", ["mujoco", "patched"])
@pytest.mark.parametrize("shape", list(SHAPES))
def test_exported_mjcf_reproduces_evaluate(tmp_path, monkeypatch, shape, writer):
    """For every registered shape (the paper's cylinder and box as the paper has them), the
    exported file itself, loaded as a user would, held at the state and tension that ``evaluate``
    reports, reads every contact force that ``evaluate`` reports (within 1 %), and stays there
    under its own dynamics. Compared with whatever the current model computes."""
    from gripperopt import builder

    if writer == "patched":  # a MuJoCo without its exact-number switch: the builder's own fallback
        monkeypatch.setattr(builder, "_xml_precision_setter", lambda: None)
    task, obj = _grasp_of_shape(shape)
    g = evaluate(preset("paper-fixed-best"), task=task).grasps[obj]
    assert g.feasible, g.reason
    f = tmp_path / "m.xml"
    builder.export_mjcf(preset("paper-fixed-best"), task.grasp(obj).object, f)
    m = mujoco.MjModel.from_xml_path(str(f))
    d = mujoco.MjData(m)

    def qadr(joint):
        return m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]

    for side, q in zip("LR", g.q):
        for i in range(3):
            d.qpos[qadr(f"{side}_joint{i + 1}")] = q[i]
    z0 = m.body_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")][2]
    d.qpos[qadr("object_z")] = g.object_z - z0
    d.ctrl[:] = g.F_A
    mujoco.mj_forward(m, d)
    at_state = _sensor_forces(m, d)
    mujoco.mj_step(m, d, nstep=1000)  # 4 s at the same tension: it is an equilibrium of the file too
    settled = _sensor_forces(m, d)
    for k, want in g.forces.items():
        for when, got in (("at the reported state", at_state[k]), ("after 1000 steps", settled[k])):
            assert abs(got - want) <= max(1e-6, 0.01 * want), (
                f"{obj} {k} {when}: evaluate reports {want:.4f} N, the exported file reads {got:.4f} N"
            )
