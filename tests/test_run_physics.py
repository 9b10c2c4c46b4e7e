"""Every place that simulates a run's designs uses that run's physics: the report's renderings
and robustness (report/document.py), and `evaluate`, `render` and `robustness` with --run."""

import json
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "gripperopt"]
SAME_F_A_REL = 1e-9  # the same simulation, deterministic: F_A agrees to rounding


@pytest.fixture(scope="module")
def friction_run(tmp_path_factory):
    """A tiny fixed run with tendon friction 0.1 (a setting that moves F_A by 5-50 %)."""
    from gripperopt import SerialRunner, make_config, run_optimization

    run = tmp_path_factory.mktemp("runphys") / "run"
    run_optimization(
        make_config(mode="fixed", pop_size=8, n_gen=1, seed=4, physics={"tendon_friction": 0.1}),
        run,
        runner=SerialRunner(),
        progress=False,
    )
    return run


def _held_box_row(run):
    from gripperopt import store
    from gripperopt import design_from_dict, parameters

    rows = store.read_evaluations(run).to_pylist()
    held = [r for r in rows if r["box_feasible"]]
    assert held, "expected a box grasp reaching 2 N among 8 random designs"
    r = held[0]
    d = design_from_dict({"mode": "fixed", **{p.name: r[p.name] for p in parameters("fixed")}}, check_bounds=False)
    return r, d


def test_a_runs_render_and_its_record_agree_on_F_A(friction_run, tmp_path):
    from gripperopt import evaluate, render, store

    row, design = _held_box_row(friction_run)
    physics = store.open_run(friction_run).config["physics"]
    assert physics["tendon_friction"] == 0.1
    want = row["box_F_A"]
    got = render.settled_data(design, "box", physics=physics)[2].F_A
    assert abs(got - want) <= SAME_F_A_REL * want, (
        f"expected the record's F_A = {want:.6f} N, render settled at {got:.6f} N"
    )
    plain = evaluate(design).grasps["box"]
    assert not plain.feasible or abs(plain.F_A - want) > 1e-3 * want, "the run's physics should matter for this design"
    # the command line: evaluate --run gives the record's numbers; --task and --run together is refused
    f = tmp_path / "d.json"
    f.write_text(json.dumps(design.to_dict()))
    p = subprocess.run(
        CLI + ["evaluate", str(f), "--object", "box", "--run", str(friction_run), "--json"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)["grasps"]["box"]["F_A"]
    assert abs(got - want) <= SAME_F_A_REL * want, f"expected evaluate --run F_A = {want:.6f} N, got {got:.6f} N"
    p = subprocess.run(
        CLI + ["evaluate", str(f), "--run", str(friction_run), "--task", "x.toml"], capture_output=True, text=True
    )
    assert p.returncode == 2 and "give --task or --run, not both" in p.stderr, p.stderr
    p = subprocess.run(CLI + ["evaluate", str(f), "--run", str(tmp_path / "nope")], capture_output=True, text=True)
    assert p.returncode == 2 and "is not a run folder" in p.stderr, p.stderr


def test_export_mjcf_writes_the_runs_physics(friction_run, tmp_path):
    """`export-mjcf --run` builds the scene under the run's physics: a run with contact friction
    gets condim 3 and the elliptic cones its grasps were simulated with; without --run, condim 1."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(friction_run, run)
    cfg = run / "config.toml"
    text = cfg.read_text()
    assert "contact_friction = 0.0" in text, "the run's config.toml should list contact_friction"
    cfg.write_text(text.replace("contact_friction = 0.0", "contact_friction = 0.5"))
    out = {}
    for label, extra in (("run", ["--run", str(run)]), ("plain", [])):
        path = tmp_path / f"{label}.xml"
        r = subprocess.run(
            [*CLI, "export-mjcf", "--design-name", "paper-fixed-best", "--object", "box", "-o", str(path), *extra],
            capture_output=True,
            text=True,
        )
        assert r.returncode == 0, r.stderr
        out[label] = path.read_text()
    assert 'cone="elliptic"' in out["run"] and 'condim="3"' in out["run"], "the run's contact friction is missing"
    assert 'condim="3"' not in out["plain"], "the default physics is frictionless (condim 1)"
