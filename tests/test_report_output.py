"""The report files, the renderings and the CLI commands."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from report_fixtures import make_run  # noqa: E402

from gripperopt._src.report import build_report  # noqa: E402

CLI = [sys.executable, "-c", "from gripperopt._src.cli import main; main()"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    runs = [make_run(root, "fixed", seed=1), make_run(root, "variable", seed=2)]
    return build_report(runs, root / "out", render=False)


def test_html_holds_every_figure_inline(report):
    text = report.html_path.read_text()
    # fig3 + 2 objective figures + fig6 + 2 schematics
    assert len(report.figures) == 6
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
    p = subprocess.run(CLI + ["report", str(tmp_path / "x"), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "not a run folder" in lines[0]


def test_cli_draw(tmp_path):
    out = tmp_path / "d.png"
    p = subprocess.run(CLI + ["draw", "--preset", "paper-fixed-best", "-o", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"


def _can_render() -> bool:
    p = subprocess.run([sys.executable, "-c", "import os; os.environ.setdefault('MUJOCO_GL','egl'); import mujoco;"
                        "m=mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8)"],
                       capture_output=True)
    return p.returncode == 0


needs_gl = pytest.mark.skipif(not _can_render(), reason="no headless OpenGL (install libegl1 libegl-mesa0 libgl1-mesa-dri)")


@needs_gl
def test_rendering_shows_the_object():
    import numpy as np

    from gripperopt._src.presets import preset
    from gripperopt._src.render import object_pixel_fraction, render_grasp

    img = render_grasp(preset("paper-fixed-best"), "box", height=240, width=320)
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert img.std() > 10  # not blank
    assert object_pixel_fraction(img) > 0.01  # the blue object is there
    red = (img[..., 0] > 150) & (img[..., 1] < 120) & (img[..., 2] < 120)
    assert red.mean() > 0.005  # and the red phalanges


@needs_gl
def test_cli_render_and_report_with_renderings(tmp_path):
    out = tmp_path / "g.png"
    p = subprocess.run(CLI + ["render", "--preset", "paper-variable-best", "--object", "cylinder", "-o", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"
    run = make_run(tmp_path, "fixed", seed=3)
    p = subprocess.run(CLI + ["report", str(run), "--out", str(tmp_path / "rep")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    html = (tmp_path / "rep" / "report.html").read_text()
    # fig3, objectives, fig6, schematic, 2 renderings (unless the random best design cannot be rendered)
    n = html.count("data:image/png;base64,")
    assert n == 6 or "rendering of" in html
