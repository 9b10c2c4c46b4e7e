"""The report files, the renderings and the CLI commands."""

import re
import subprocess
import sys

import numpy as np
import pytest

from report_fixtures import make_run

from gripperopt import build_report  # noqa: E402

CLI = [sys.executable, "-m", "gripperopt"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    runs = [make_run(root, "fixed", seed=1), make_run(root, "variable", seed=2)]
    return build_report(runs, root / "out", render=False)


def test_html_holds_every_figure_inline(report):
    text = report.html_path.read_text()
    # fig3 + 2 objective figures + fig6 + 2 robustness figures + 2 schematics
    assert len(report.figures) == 8
    assert text.count("data:image/png;base64,") == len(report.figures)
    srcs = re.findall(r'src="([^"]*)"', text)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "http://" not in text and "https://" not in text
    for word in ("Tables II-V", "seed", "mujoco", "4.0.1", "Variable vs fixed", "StdDev"):
        assert word in text


def test_markdown_and_files(report):
    md = report.md_path.read_text()
    out = report.md_path.parent
    for f in report.figures:
        assert f"figures/{f.name}.png" in md
        assert (out / "figures" / f"{f.name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for name in ("params_joints_fixed", "params_lengths_variable", "best_designs", "reductions"):
        assert (out / "tables" / f"{name}.csv").is_file()
    assert (out / "best_fixed.json").is_file()


def test_incomplete_run_says_how_far(tmp_path):
    run = make_run(tmp_path, "variable", n_gen=10, done=3)
    res = build_report([run], tmp_path / "out", render=False)
    text = res.md_path.read_text()
    assert "incomplete" in text and "3 of 10 generations complete" in text


def test_run_without_generations(tmp_path):
    run = make_run(tmp_path, "fixed", n_gen=4, done=0)
    res = build_report([run], tmp_path / "out", render=False)
    assert res.figures == [] and "0 of 4" in res.md_path.read_text()


def test_cli_not_a_run_is_one_line_exit_2(tmp_path):
    (tmp_path / "x").mkdir()
    p = subprocess.run(
        CLI + ["report", str(tmp_path / "x"), "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "not a run folder" in lines[0]


def test_cli_draw(tmp_path):
    out = tmp_path / "d.png"
    p = subprocess.run(
        CLI + ["draw", "--design-name", "paper-fixed-best", "-o", str(out)], capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"


def _can_render() -> bool:
    p = subprocess.run(
        [
            sys.executable,
            "-c",
            "import os; os.environ.setdefault('MUJOCO_GL','egl'); import mujoco;"
            "m=mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8)",
        ],
        capture_output=True,
    )
    return p.returncode == 0


needs_gl = pytest.mark.skipif(
    not _can_render(), reason="no headless OpenGL (install libegl1 libegl-mesa0 libgl1-mesa-dri)"
)


@needs_gl
def test_rendering_shows_the_object():
    """Content, not statistics: many colours (a flat fill fails), the object's width in pixels at
    the claimed scale equals its size, and the red phalanges are there."""
    import numpy as np

    from gripperopt import preset
    from gripperopt import render

    r = render.render_grasp_annotated(preset("paper-fixed-best"), "box", height=240, width=320)
    img = r.image
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    _, counts = np.unique((img // 16).reshape(-1, 3), axis=0, return_counts=True)
    top = counts.max() / counts.sum()
    assert top < 0.9 and (counts > 0.005 * counts.sum()).sum() >= 4, f"nearly flat: top colour {top:.2f}"
    x = img.astype(float) / 255.0
    blue = (x[..., 2] > x[..., 1]) & (x[..., 1] > x[..., 0]) & (x[..., 2] - x[..., 0] > 0.12)
    cols = np.flatnonzero(blue.mean(axis=0) > 0.05)  # columns the box's face fills
    width_mm = (cols[-1] - cols[0] + 1) * r.mm_per_pixel
    assert abs(width_mm - 30.0) <= 0.05 * 30.0, f"expected the box 30.0 ± 1.5 mm wide, got {width_mm:.1f} mm"
    red = (img[..., 0] > 150) & (img[..., 1] < 120) & (img[..., 2] < 120)
    assert red.mean() > 0.005, f"the phalanges cover {100 * red.mean():.2f} % of the image, expected > 0.5 %"


def _seg(h=240, w=320, obj=(0, 0, 0, 0), phalanx=None, gm=None):
    """A segmentation image: background -1, the object geom's id in the rectangle obj
    (row0, row1, col0, col1), a phalanx geom's id in the rectangle phalanx."""
    import mujoco
    import numpy as np

    seg = np.full((h, w, 2), -1, dtype=np.int32)
    r0, r1, c0, c1 = obj
    seg[r0:r1, c0:c1] = (gm.object_geom, int(mujoco.mjtObj.mjOBJ_GEOM))
    if phalanx is not None:
        r0, r1, c0, c1 = phalanx
        seg[r0:r1, c0:c1] = (int(gm.phalanx_geoms[0, 0]), int(mujoco.mjtObj.mjOBJ_GEOM))
    return seg


def test_render_check_refuses_a_flat_frame_a_wrong_scale_and_no_fingers():
    """The guard behind every rendering: a one-colour frame, an object whose measured width is off
    by more than 5 % and a frame without phalanges are each a RenderError with the reason."""
    import numpy as np

    from gripperopt import compile_grasp_model, preset
    from gripperopt import render

    gm = compile_grasp_model(preset("paper-fixed-best"), "box")
    rng = np.random.default_rng(0)
    busy = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    ok_seg = _seg(obj=(50, 150, 100, 130), phalanx=(10, 40, 10, 40), gm=gm)  # 30 px = 30 mm at 1 mm/px
    render.check_rendering(busy, ok_seg, gm, mm_per_pixel=1.0)  # passes
    flat = np.empty((240, 320, 3), dtype=np.uint8)
    flat[:] = (51, 115, 217)  # the object's blue everywhere: what MuJoCo 4.1 drew with the old camera
    with pytest.raises(render.RenderError, match="nearly one colour"):
        render.check_rendering(flat, ok_seg, gm, mm_per_pixel=1.0)
    with pytest.raises(render.RenderError, match=r"measures 3450\.0 mm wide .* where it is 30\.0 mm"):
        render.check_rendering(busy, ok_seg, gm, mm_per_pixel=115.0)
    render.check_rendering(busy, ok_seg, gm, mm_per_pixel=1.04)  # 31.2 mm: inside 5 %
    with pytest.raises(render.RenderError, match="measures 32.1 mm"):
        render.check_rendering(busy, ok_seg, gm, mm_per_pixel=1.07)
    with pytest.raises(render.RenderError, match="no phalanx"):
        render.check_rendering(busy, _seg(obj=(50, 150, 100, 130), gm=gm), gm, mm_per_pixel=1.0)


@needs_gl
def test_a_rendering_at_a_wrong_scale_is_an_error(monkeypatch):
    """If the scale the image claims is not the scale MuJoCo drew (the 4.1 free-camera change made
    it 115x off), render raises instead of writing a picture with a false scale bar."""
    from gripperopt import preset
    from gripperopt import render

    real = render._meta

    def wrong(*args):
        meta = real(*args)
        meta["mm_per_pixel"] /= 115.0
        return meta

    monkeypatch.setattr(render, "_meta", wrong)
    with pytest.raises(render.RenderError, match="the camera's scale is wrong"):
        render.render_grasp(preset("paper-fixed-best"), "cylinder", height=120, width=160)


def test_rendering_settles_with_the_runs_physics():
    """A report renders a run's best design with the run's [physics] table, so the picture is the
    grasp whose numbers it prints: with tendon friction 0.1 the settled box grasp needs the F_A
    that evaluate gives with the same settings, not the frictionless one."""
    import dataclasses

    from gripperopt import default_config, evaluate, preset
    from gripperopt import render

    design, physics = preset("paper-fixed-best"), {"tendon_friction": 0.1}
    want = evaluate(design, numerics=dataclasses.replace(default_config(), **physics)).grasps["box"].F_A
    plain = evaluate(design).grasps["box"].F_A
    got = render.settled_data(design, "box", physics=physics)[2].F_A
    assert abs(got - want) <= 1e-9 * want, f"expected F_A = {want:.4f} N (friction 0.1), got {got:.4f} N"
    assert abs(want - plain) > 0.01 * plain, (want, plain)  # the setting matters for this design


@needs_gl
def test_cli_render_and_report_with_renderings(tmp_path):
    from gripperopt import grasp
    from gripperopt import preset

    out = tmp_path / "g.png"
    p = subprocess.run(
        CLI + ["render", "--design-name", "paper-variable-best", "--object", "cylinder", "-o", str(out)],
        capture_output=True,
        text=True,
    )
    held = grasp(preset("paper-variable-best"), "cylinder").feasible  # whatever the current model computes
    assert p.returncode == (0 if held else 1), p.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"
    run = make_run(tmp_path, "fixed", seed=3)
    p = subprocess.run(CLI + ["report", str(run), "--out", str(tmp_path / "rep")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    html = (tmp_path / "rep" / "report.html").read_text()
    # fig3, objectives, fig6, robustness, schematic, 2 renderings (unless the random best design
    # cannot be rendered)
    n = html.count("data:image/png;base64,")
    assert n == 7 or "rendering of" in html, n
    assert "Robustness of the best designs" in html


def _label_boxes(fig):
    import matplotlib.text

    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    ticks = {id(t) for ax in fig.axes for t in ax.get_xticklabels() + ax.get_yticklabels()}
    for ax in fig.axes:
        assert all(t.get_fontsize() >= 9 for t in ax.get_xticklabels() + ax.get_yticklabels())
    out = []
    for t in fig.findobj(matplotlib.text.Text):
        if t.get_visible() and t.get_text().strip() and id(t) not in ticks:
            # the text alone (an Annotation's own extent includes its leader line)
            out.append((t.get_text(), t.get_fontsize(), matplotlib.text.Text.get_window_extent(t, r)))
    return out


def test_schematic_labels_are_legible_and_do_not_overlap():
    """Every text of the schematic is >= 9 pt and no two overlap, for the paper's designs and
    random ones of both modes (labels used to be 6 pt and to overlap around joint 3)."""
    import matplotlib.pyplot as plt

    from gripperopt import random_designs
    from gripperopt import draw

    draw_design = draw.draw_design
    from gripperopt import preset

    designs = [preset("paper-fixed-best"), preset("paper-variable-best")]
    designs += random_designs(4, "fixed", seed=3) + random_designs(4, "variable", seed=4)
    for d in designs:
        fig = draw_design(d)
        boxes = _label_boxes(fig)
        names = " ".join(t for t, _, _ in boxes)
        for p in ("L0", "L1", "2L2", "L3", "2L4", "L5", "2L6", "θ", "R1", "R3", "H1", "H3", "K1", "K3"):
            assert p in names, (p, names)
        for text, size, _ in boxes:
            assert size >= 9, f"'{text}' is {size} pt"
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i][2], boxes[j][2]
                assert not a.overlaps(b), f"'{boxes[i][0]}' overlaps '{boxes[j][0]}' ({d.to_dict()})"
        plt.close(fig)


def _failing_design(obj: str):
    """A design whose grasp of ``obj`` fails in the current model (searched, not assumed)."""
    from gripperopt import random_designs
    from gripperopt import grasp

    for d in random_designs(40, "fixed", seed=11):
        g = grasp(d, obj)
        if not g.feasible:
            return d, g
    pytest.skip("no failing grasp among 40 random designs")


@needs_gl
def test_render_of_a_failed_grasp_says_so_and_still_writes(tmp_path):
    from gripperopt import save_design

    d, g = _failing_design("cylinder")
    save_design(d, tmp_path / "bad.json")
    out = tmp_path / "bad.png"
    p = subprocess.run(
        CLI + ["render", str(tmp_path / "bad.json"), "--object", "cylinder", "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 1, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "the grasp failed" in lines[0] and g.reason in lines[0], p.stderr
    assert "Traceback" not in p.stderr and out.read_bytes()[:4] == b"\x89PNG"


@needs_gl
def test_rendering_is_annotated_with_forces_and_a_true_scale():
    import numpy as np

    from gripperopt import grasp
    from gripperopt import preset
    from gripperopt import render

    annotate, object_pixel_fraction = render.annotate, render.object_pixel_fraction
    render_grasp_annotated = render.render_grasp_annotated

    d = preset("paper-fixed-best")
    r = render_grasp_annotated(d, "cylinder", title="paper-fixed-best", height=240, width=320)
    g = grasp(d, "cylinder")
    assert r.feasible == g.feasible and r.reason == g.reason
    if g.feasible:
        assert r.F_A == pytest.approx(g.F_A) and r.forces == pytest.approx(g.forces)
    # the scale: the 80 mm wide cylinder (radius 40 mm) spans 80 / mm_per_pixel pixels
    x = r.image[..., :3].astype(float) / 255.0
    blue = (x[..., 2] > x[..., 1]) & (x[..., 1] > x[..., 0]) & (x[..., 2] - x[..., 0] > 0.12)
    cols = np.flatnonzero(blue.any(axis=0))
    assert object_pixel_fraction(r.image) > 0.01
    assert (cols[-1] - cols[0] + 1) * r.mm_per_pixel == pytest.approx(80.0, rel=0.05)
    # the annotation: a header above the rendering; drawn text found by matplotlib
    import matplotlib.pyplot as plt

    captured = {}
    orig = plt.Figure.savefig

    def grab(self, *a, **k):
        captured["texts"] = [t.get_text() for t in self.findobj(plt.Text)]
        return orig(self, *a, **k)

    meta = {
        "feasible": False,
        "reason": "object ejected: test",
        "F_A": float("nan"),
        "forces": r.forces,
        "mm_per_pixel": r.mm_per_pixel,
    }
    plt.Figure.savefig = grab
    try:
        for m in (
            {
                "feasible": r.feasible,
                "reason": r.reason,
                "F_A": r.F_A,
                "forces": r.forces,
                "mm_per_pixel": r.mm_per_pixel,
            },
            meta,
        ):
            annotate(r.image, m, title="paper-fixed-best", obj="cylinder")
            text = " | ".join(captured["texts"])
            assert "paper-fixed-best, cylinder: F_A = " in text and "10 mm" in text
            for k in ("F0 = ", "FL1 = ", "FL2 = ", "FL3 = "):
                assert k in text
            assert ("GRASP FAILED: object ejected: test" in text) == (not m["feasible"])
    finally:
        plt.Figure.savefig = orig


@pytest.fixture(scope="module")
def study_report(tmp_path_factory):
    """A study-shaped pair of runs (STUDY/fixed, STUDY/variable); in the variable run no member
    of the last population meets the rule's f3, f4 < 0.3 N, so its best design is a fallback."""
    import pyarrow.parquet as pq

    root = tmp_path_factory.mktemp("study")
    runs = []
    for mode, seed in (("fixed", 1), ("variable", 2)):
        r = make_run(root, mode, seed=seed)
        runs.append(r.rename(root / mode))
    last = sorted((root / "variable" / "population").glob("gen_*.parquet"))[-1]
    t = pq.read_table(last).to_pydict()
    t["f3"] = [0.5] * len(t["f3"])
    import pyarrow as pa

    pq.write_table(pa.Table.from_pydict(t), last)
    return runs, build_report(runs, root / "report", render=False)


def test_fallback_values_are_marked_in_the_table(study_report):
    _, res = study_report
    csv = (res.md_path.parent / "tables" / "reductions.csv").read_text().splitlines()
    assert csv[0] == "quantity,fixed,variable,reduction (%),values from"
    best = [ln for ln in csv if ln.startswith("best f")]
    assert len(best) == 2
    for ln in best:
        cells = ln.split(",")
        assert not cells[1].endswith("(fallback)") and cells[2].endswith("(fallback)"), ln
        assert "variable: fallback, no member meets the rule" in ln
    mean = next(ln for ln in csv if ln.startswith("mean f2"))
    assert "(fallback)" not in mean
    md = res.md_path.read_text()
    assert "(fallback)" in md and "compares a fallback design" in md


def test_names_are_not_doubled_and_the_html_says_where_it_comes_from(study_report):
    runs, res = study_report
    md, page = res.md_path.read_text(), res.html_path.read_text()
    for text in (md, page):
        assert "fixed (fixed)" not in text and "variable (variable)" not in text
        assert "Generated " in text and all(str(r) in text for r in runs)
    assert "Objectives over generations, fixed:" in md
    from gripperopt import read_run as load_run

    assert load_run(runs[0]).label == "fixed"


def test_best_designs_grasp_table(study_report):
    import csv as csvmod

    from gripperopt import read_run as load_run
    from gripperopt import best_member

    runs, res = study_report
    rows = list(csvmod.reader((res.md_path.parent / "tables" / "best_grasps.csv").read_text().splitlines()))
    assert rows[0][:7] == ["run", "object", "F_A (N)", "F0 (N)", "FL1 (N)", "FL2 (N)", "FL3 (N)"]
    run = load_run(runs[0])
    pop = run.last_population()
    b = best_member(pop, "fixed")
    got = {r[1]: r for r in rows[1:] if r[0] == "fixed"}
    for obj in ("box", "cylinder"):
        assert float(got[obj][2]) == pytest.approx(pop[f"{obj}_F_A"][b.row], rel=1e-3)
        assert float(got[obj][4]) == pytest.approx(pop[f"{obj}_FL1"][b.row], rel=1e-3)


def test_fig3_has_units_and_the_offspring_on_its_own_log_panel(study_report, monkeypatch):
    from gripperopt import figures
    from gripperopt import read_run as load_run

    runs, _ = study_report
    monkeypatch.setattr(figures, "png", lambda fig: fig)
    fig = figures.constraint_figure([load_run(r) for r in runs])
    axes = [a for a in fig.axes if a.get_ylabel()]
    cv = [a for a in axes if a.get_ylabel().startswith("constraint violation cv")]
    off = [a for a in axes if a.get_ylabel().startswith("offspring cv")]
    assert len(cv) == 2 and all("N and mm" in a.get_ylabel() for a in cv)
    assert len(off) == 2 and all(a.get_yscale() == "log" for a in off)
    for a in cv:  # the population's panel holds no offspring line
        assert not any("offspring" in (ln.get_label() or "") for ln in a.get_lines())


def test_the_report_says_its_answer_first(report):
    """The first section after the provenance line is the summary: the question, the answer with
    the two best f1 + f2 values the best-designs table holds, and how many seeds it rests on;
    the run settings sit in an appendix after every result."""
    md = report.md_path.read_text()
    sections = [line for line in md.splitlines() if line.startswith("## ")]
    assert sections[0] == "## Summary", sections[:3]
    assert sections[-2:] == ["## Appendix: run settings", "## Notes"] or sections[-1] == "## Appendix: run settings"
    summary = md.split("## Summary", 1)[1].split("\n## ", 1)[0]
    assert "Does variable joint stiffness lower the actuation force" in summary
    best = {}
    for line in (report.md_path.parent / "tables" / "best_designs.csv").read_text().splitlines()[1:]:
        run, _, f1, f2, *_ = line.split(",")
        best[run] = float(f1) + float(f2)
    said = [float(x) for x in re.findall(r"([0-9]+\.[0-9]+) N", summary)]
    for mode in ("fixed", "variable"):  # the CSV holds 4 significant digits of f1 and of f2
        assert any(abs(v - best[mode]) <= 0.02 for v in said), (
            f"the answer's numbers {said} lack the {mode} best f1 + f2 = {best[mode]:.2f} N"
        )
    assert "rests on one run per mode" in summary or "rests on one seed" in summary
    assert md.index("## Appendix: run settings") > md.index("## Parameters of the last population")


def test_a_report_of_a_run_made_under_another_mujoco_warns_once(tmp_path):
    """The fixture's run says it was made with mujoco 4.0.1: `report` prints one warning line on
    stderr naming both versions (not a warning and a note of the same text), and the report's
    Notes list it."""
    import mujoco

    from report_fixtures import make_run

    run = make_run(tmp_path, "fixed", seed=1)
    p = subprocess.run(
        CLI + ["report", str(run), "--out", str(tmp_path / "o"), "--no-render", "--robustness-samples", "0"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    said = [line for line in (p.stdout + p.stderr).splitlines() if "mujoco 4.0.1" in line]
    assert said == [line for line in p.stderr.splitlines() if line.startswith("warning:")], (p.stdout, p.stderr)
    assert len(said) == 1 and f"mujoco {mujoco.__version__}" in said[0], said
    assert said[0][len("warning: ") :] in (tmp_path / "o" / "report.md").read_text().split("## Notes")[1]


def test_the_best_designs_are_closed_at_both_speeds(tmp_path):
    """A fast-closing run whose best member is shipped feasible design 2, stored with its fast
    answers: the report's closing_speeds table gives the slow close's F_A of each grasp as a slow
    evaluate computes it apart, the box the same at both speeds (7.39 N), the cylinder not (10.48 N
    fast, 15.41 N slow: the two branches of benchmarks/loading_path_reference.py's staircases at
    x1.004 and x1.002), and a note names the grasp."""
    import csv as csvmod

    import gripperopt
    import pyarrow.parquet as pq

    from report_fixtures import write_gen

    d = gripperopt.feasible_designs()[2]
    fast = gripperopt.evaluate(d)
    slow = gripperopt.evaluate(d, numerics=gripperopt.default_config(closing="slow"))
    assert fast.feasible, fast.reason
    assert all(g.feasible for g in slow.grasps.values()), {o: g.reason for o, g in slow.grasps.items()}
    run = make_run(tmp_path, "fixed", seed=1)
    last = sorted((run / "population").glob("gen_*.parquet"))[-1]
    cols = {
        k: np.array(v, dtype=object if isinstance(v[0], str) else None)
        for k, v in pq.read_table(last).to_pydict().items()
    }
    for k, v in d.to_dict().items():
        if k in cols:
            cols[k][0] = v
    for o, f in (("box", "f1"), ("cylinder", "f2")):
        g = fast.grasps[o]
        cols[f][0] = cols[f"{o}_F_A"][0] = g.F_A
        cols[f"{o}_feasible"][0], cols[f"{o}_reason"][0] = True, ""
    cols["f3"][0] = cols["f4"][0] = 0.1
    cols["feasible"][0], cols["cv"][0], cols["reason"][0] = True, 0.0, ""
    write_gen(run, "population", int(cols["generation"][0]), cols)
    res = build_report([run], tmp_path / "out", render=False)
    rows = list(csvmod.reader((res.md_path.parent / "tables" / "closing_speeds.csv").read_text().splitlines()))
    assert rows[0] == ["run", "object", "run's closing", "F_A fast (N)", "F_A slow (N)", "the same at both speeds"]
    got = {r[1]: r for r in rows[1:]}
    for o in ("box", "cylinder"):
        assert got[o][2] == "fast"
        assert float(got[o][3]) == pytest.approx(fast.grasps[o].F_A, rel=1e-3), got[o]
        assert float(got[o][4]) == pytest.approx(slow.grasps[o].F_A, rel=1e-3), (
            f"{o}: expected the slow close's F_A = {slow.grasps[o].F_A:.4f} N, got {got[o][4]}"
        )
    assert got["box"][5] == "yes" and abs(float(got["box"][4]) - 7.39) < 0.01, got["box"]
    assert got["cylinder"][5].startswith("no: F_A 47.0 % apart"), got["cylinder"]
    assert any("cylinder grasp depends on the closing speed" in n for n in res.notes), res.notes
