"""The explorer page (`gripperopt explore`) in a real headless Chromium, and `gripperopt pick`.

The browser tests need Debian's `chromium` and `chromium-driver` and the Python package selenium
(the set-up installs them); without them they fail, unless GRIPPEROPT_NO_BROWSER=1 is set, which
skips them. CHROMIUM and CHROMEDRIVER may name other binaries.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from report_fixtures import make_run

import gripperopt as g
from gripperopt import cli

CONTACT_MIN_N = 1e-6  # a force above this is a contact (the panel's contact set)
RENDER_PX = (320, 240)  # width, height of each rendering (docs/guide/report.md)

CHROME_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--window-size=1400,900",
]


def call(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as e:
        cli.main([str(a) for a in args])
    out = capsys.readouterr()
    return e.value.code, out.out, out.err


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    return [make_run(root, "fixed", pop=16, seed=1), make_run(root, "variable", pop=16, seed=2)]


@pytest.fixture(scope="module")
def page(runs, tmp_path_factory):
    out = tmp_path_factory.mktemp("page") / "explorer.html"
    res = g.build_explorer(runs, out, render=True, cap=2, evaluations=True)
    return res


def last_population(run: Path):
    files = sorted((run / "population").glob("gen_*.parquet"))
    return pq.read_table(files[-1]).to_pydict()


def pool_arrays(runs):
    """The rule's pool, read straight from the Parquet files: (F, feasible, [(run, row)])."""
    F, feas, where = [], [], []
    for run in runs:
        pop = last_population(run)
        n = len(pop["feasible"])
        F += [[pop[f][i] for f in g.OBJECTIVES] for i in range(n)]
        feas += pop["feasible"]
        where += [(run, i) for i in range(n)]
    return np.array(F, dtype=float), np.array(feas, dtype=bool), where


# ---------------------------------------------------------------- pick on the command line


def test_pick_prints_and_writes_the_rules_design(runs, tmp_path, capsys):
    F, feas, where = pool_arrays(runs)
    i, by_rule = g.best_row(F, feas, std_limit=0.35, weights=(1, 1))
    code, out, err = call(capsys, "pick", *runs, "--max-sigma", "0.35", "--weights", "1,1", "-o", tmp_path / "d.json")
    assert code == 0, err
    run, row = where[i]
    assert f"row {row} ({run})" in out and ("by the rule" in out) == by_rule
    pop = last_population(run)
    saved = json.loads((tmp_path / "d.json").read_text())
    assert saved["mode"] == pop["mode"][row]
    for p in g.parameters(saved["mode"]):
        assert saved[p.name] == pop[p.name][row]
    assert g.load_design(tmp_path / "d.json").mode == saved["mode"]  # what evaluate and export-mjcf read
    assert f"f1 = F_A(box) = {pop['f1'][row]:.4f} N" in out


def test_pick_weights_change_the_choice(runs, capsys):
    F, feas, where = pool_arrays(runs)
    for w in ((1, 0), (0, 1), (3, 1)):
        i, _ = g.best_row(F, feas, std_limit=10.0, weights=w)
        code, out, _ = call(capsys, "pick", *runs, "--max-sigma", 10, "--weights", ",".join(map(str, w)), "--json")
        assert code == 0
        got = json.loads(out)
        assert (got["run"], got["row"]) == (str(where[i][0]), where[i][1])
    # (1, 0): the least f1 of the feasible designs
    assert json.loads(call(capsys, "pick", *runs, "--max-sigma", 10, "--weights", "1,0", "--json")[1])["objectives"][
        "f1"
    ] == pytest.approx(F[feas, 0].min(), abs=0)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--max-sigma", "-0.1"], ["--max-sigma = -0.1 is not allowed", "> 0"]),
        (["--max-sigma", "abc"], ["--max-sigma = 'abc' is not allowed", "a number"]),
        (["--max-sigma", "nan"], ["--max-sigma = nan is not allowed"]),
        (["--weights", "1"], ["--weights = 1 is not allowed", "2 numbers", "f1, f2"]),
        (["--weights", "1,x"], ["--weights = '1,x' is not allowed", "separated by commas"]),
        (["--weights", "0,0"], ["--weights = 0,0 is not allowed", "one at least > 0"]),
        (["--weights", "-1,1"], ["--weights = -1,1 is not allowed", ">= 0"]),
    ],
)
def test_pick_bad_input_is_one_line(runs, capsys, args, words):
    code, out, err = call(capsys, "pick", runs[0], *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    for w in words:
        assert w in err


def test_pick_and_explore_refuse_a_non_run(tmp_path, capsys):
    for cmd in (["pick", tmp_path], ["explore", tmp_path, "-o", tmp_path / "e.html"]):
        code, _, err = call(capsys, *cmd)
        assert code == 2 and err.count("\n") == 1 and str(tmp_path) in err


def test_explore_command_writes_the_page(runs, tmp_path, capsys):
    code, out, err = call(
        capsys, "explore", *runs, "-o", tmp_path / "e.html", "--no-render", "--cap", 3, "--evaluations"
    )
    assert code == 0, err
    assert out.startswith(f"wrote {tmp_path / 'e.html'} (") and "32 designs, 3 with MJCF (renderings off)" in out
    text = (tmp_path / "e.html").read_text()
    assert "data:image/jpeg" not in text and '"rendered":false' in text and '"evaluations":[[' in text
    code, _, err = call(capsys, "explore", *runs, "-o", tmp_path / "e.html", "--cap", -1)
    assert code == 2 and "--cap = -1 is not allowed" in err and err.count("\n") == 1


def test_page_is_one_file_with_plotly_and_the_precomputed_designs(page, runs):
    text = page.path.read_text()
    assert page.size_bytes < 10e6
    assert "Plotly" in text and "<script src" not in text and "<link" not in text
    assert page.precomputed == 2 and text.count("data:image/jpeg;base64,") == 2 * 2  # 2 designs x 2 grasps
    import base64
    import io

    from PIL import Image

    start = text.index("data:image/jpeg;base64,") + len("data:image/jpeg;base64,")
    img = Image.open(io.BytesIO(base64.b64decode(text[start : text.index('"', start)])))
    assert (img.format, img.size) == ("JPEG", RENDER_PX), f"expected a {RENDER_PX} px JPEG, got {img.format} {img.size}"
    assert '"cap":2,' in text and page.designs == 32


# ---------------------------------------------------------------- the page in a browser


def _browser_missing(why: str):
    if os.environ.get("GRIPPEROPT_NO_BROWSER") == "1":
        pytest.skip(f"GRIPPEROPT_NO_BROWSER=1: {why}")
    pytest.fail(
        f"{why}; the explorer's browser tests need Debian's chromium and chromium-driver "
        "(apt-get install -y chromium chromium-driver) and selenium (pip install -e '.[test]'); "
        "set GRIPPEROPT_NO_BROWSER=1 to skip them",
        pytrace=False,
    )


@pytest.fixture(scope="module")
def browser():
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _browser_missing("selenium is not installed")
    chromium = os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    driver_bin = os.environ.get("CHROMEDRIVER") or shutil.which("chromedriver")
    if not chromium or not driver_bin:
        _browser_missing(f"no {'chromium' if not chromium else 'chromedriver'} on the PATH")
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for a in CHROME_FLAGS:
        opts.add_argument(a)
    profile = tempfile.mkdtemp(prefix="gripperopt-chromium-")
    opts.add_argument(f"--user-data-dir={profile}")
    opts.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    d = webdriver.Chrome(service=Service(driver_bin), options=opts)
    d.set_script_timeout(20)
    yield d
    d.quit()
    shutil.rmtree(profile, ignore_errors=True)


def open_page(d, path: Path) -> float:
    d.get_log("performance")  # drop what came before
    d.get_log("browser")
    t0 = time.perf_counter()
    d.get(path.resolve().as_uri())
    while not d.execute_script("return window.explorerReady === true"):
        assert time.perf_counter() - t0 < 20, "the page did not get ready in 20 s"
        time.sleep(0.02)
    return time.perf_counter() - t0


def picked(d) -> tuple[int, int, int]:
    el = d.find_element("id", "pick-id")
    return int(el.get_attribute("data-index")), int(el.get_attribute("data-run")), int(el.get_attribute("data-row"))


# the most isolated feasible point of the first panel (f1, f2), in the viewport's pixels
_ISOLATED = """
const gd = document.getElementById("pairs"), fl = gd._fullLayout, xa = fl.xaxis, ya = fl.yaxis;
const box = gd.getBoundingClientRect(), pts = [];
gd.data.forEach(t => { if (t.xaxis === "x" && t.customdata && t.visible === true) t.customdata.forEach((id, k) =>
  pts.push([id, box.left + xa._offset + xa.l2p(t.x[k]), box.top + ya._offset + ya.l2p(t.y[k])])); });
let best = null, far = -1;
pts.forEach(p => { let m = Infinity; pts.forEach(q => { if (q !== p) m = Math.min(m, Math.hypot(p[1] - q[1], p[2] - q[2])); });
  if (m > far) { far = m; best = p; } });
return [best[0], Math.round(best[1]), Math.round(best[2]), far];
"""


def test_page_in_chromium(browser, page, runs, capsys, tmp_path):
    from selenium.webdriver.common.actions.action_builder import ActionBuilder
    from selenium.webdriver.common.keys import Keys

    d = browser
    open_page(d, page.path)
    pool = d.execute_script("return window.explorer.pool")

    def cli_pick(sigma: str):
        code, out, err = call(capsys, "pick", *runs, "--max-sigma", sigma, "--weights", "1,1", "--json")
        assert code == 0, err
        got = json.loads(out)
        return [str(r) for r in runs].index(got["run"]), got["row"]

    first = cli_pick("0.3")
    assert "precomputed for 2 designs" in d.find_element("id", "capnote").text
    assert "cap: 2 designs per page" in d.find_element("id", "capnote").text
    assert picked(d)[1:] == first  # the first view shows the rule's pick at its defaults (0.3 N, 1 f1 + 1 f2)
    # the pick is precomputed and feasible: the panel gives each grasp's F_A at both closing speeds
    closing = d.execute_script("return window.explorer.data.precomputed[String(arguments[0])].closing", picked(d)[0])
    text = d.find_element("id", "pick-closing").text
    for grasp in g.OBJECTS:
        a = closing[grasp]
        fast = f"{a['fast_F_A']:.4f} N" if a["fast_F_A"] is not None else "not held"
        slow = f"{a['slow_F_A']:.4f} N" if a["slow_F_A"] is not None else "not held"
        verdict = "the same" if a["agree"] else f"not the same ({a['why']})"
        assert f"closing speeds, {grasp}: fast {fast}, slow {slow}: {verdict}" in text, (grasp, a, text)

    # 1. click a point: the panel shows that design's f1 and FL2 as the run's Parquet has them
    target, x, y, gap = d.execute_script(_ISOLATED)
    assert gap > 6
    actions = ActionBuilder(d)
    actions.pointer_action.move_to_location(x, y).pause(0.2).click()
    actions.perform()
    time.sleep(0.3)
    index, run_k, row = picked(d)
    assert index == target and (run_k, row) == (pool[target]["run"], pool[target]["row"])
    pop = last_population(runs[run_k])
    f1 = d.find_element("id", "pick-f1")
    assert f1.text == f"{pop['f1'][row]:.4f}" and float(f1.get_attribute("data-value")) == pop["f1"][row]
    for grasp in g.OBJECTS:
        fl2 = d.find_element("id", f"pick-{grasp}-FL2")
        assert fl2.text == f"{pop[f'{grasp}_FL2'][row]:.4f}"
        assert float(fl2.get_attribute("data-value")) == pop[f"{grasp}_FL2"][row]
    assert d.find_element("id", "pick-p-L1").text == f"{pop['L1'][row]:.3f}"
    # the contact set: the shown forces that carry more than 1e-6 N (the fixture's are 0..1.5 N)
    for grasp in g.OBJECTS:
        carried = [k for k in ("F0", "FL1", "FL2", "FL3") if pop[f"{grasp}_{k}"][row] > CONTACT_MIN_N]
        got = d.find_element("id", f"pick-{grasp}-contacts").text
        assert got == "{" + ", ".join(carried) + "}" and carried, (
            f"{grasp}: expected the contact set {carried}, got {got}"
        )

    # 2. move the σ threshold with the keyboard: the pick changes to what `gripperopt pick` gives
    F, feas, where = pool_arrays(runs)
    steps = next(
        n
        for n in range(1, 30)
        if g.best_row(F, feas, std_limit=round(0.3 - 0.01 * n, 2))[0] != g.best_row(F, feas, std_limit=0.3)[0]
    )
    slider = d.find_element("id", "sigma")
    slider.send_keys(*([Keys.ARROW_LEFT] * steps))
    sigma = d.find_element("id", "sigma-num").get_attribute("value")
    assert float(sigma) == pytest.approx(0.3 - 0.01 * steps, abs=1e-9)
    now = cli_pick(sigma)
    assert now != first and picked(d)[1:] == now
    assert int(d.find_element("id", "rule-result").get_attribute("data-pick")) == picked(d)[0]

    # the page's JSON of the picked design is what `pick -o` writes
    call(capsys, "pick", *runs, "--max-sigma", sigma, "-o", tmp_path / "p.json")
    assert json.loads(d.execute_script("return window.explorer.designJson(arguments[0])", picked(d)[0])) == json.loads(
        (tmp_path / "p.json").read_text()
    )

    # 3. pin two designs: side by side, differences highlighted, schematics overlaid
    a = picked(d)[0]
    d.find_element("id", "pin-a").click()
    actions = ActionBuilder(d)
    actions.pointer_action.move_to_location(x, y).pause(0.2).click()
    actions.perform()
    time.sleep(0.3)
    b = picked(d)[0]
    assert b == target != a
    d.find_element("id", "pin-b").click()
    table = d.find_element("id", "compare-table")
    head = table.find_element("tag name", "tr").text
    label = lambda i: d.execute_script(f"return label({i})")  # noqa: E731
    assert f"A: {label(a)}" in head and f"B: {label(b)}" in head
    assert table.find_elements("css selector", "td.diff")
    groups = d.find_elements("css selector", "#compare-schematic svg g[data-design]")
    assert sorted(int(gr.get_attribute("data-design")) for gr in groups) == sorted([a, b])

    # brushing the parallel coordinates (here the f1 axis, of the fixed mode) highlights those designs in the plots
    F0 = np.array([r[0] for r in F])
    cut = float(np.median(F0[feas]))
    d.execute_script(
        "window.explorer.buildParcoords(); Plotly.restyle(document.getElementById('parcoords'), "
        "{'dimensions[0].constraintrange': [[0, arguments[0]]]}, [0])",
        cut,
    )
    time.sleep(0.5)
    want = sorted(k for k, (run, row) in enumerate(where) if run == runs[0] and feas[k] and F0[k] <= cut)
    assert sorted(d.execute_script("return [...window.explorer.state.selected]")) == want and want
    sel = d.execute_script(
        "return document.getElementById('pairs').data.filter(t => t.selectedpoints && t.selectedpoints.length)"
        ".map(t => t.selectedpoints.map(k => t.customdata[k]))"
    )
    assert len(sel) == 6 and all(sorted(s) == want for s in sel)  # the same designs in every panel

    # the variable mode's parameters (its stiffness sets) in the parallel coordinates
    d.find_element("css selector", "input[name=pcmode][value=variable]").click()
    labels = d.execute_script("return document.getElementById('parcoords').data[0].dimensions.map(x => x.label)")
    assert (
        labels[:4] == ["f1 (N)", "f2 (N)", "f3 (N)", "f4 (N)"]
        and "SE1 (N·m/rad)" in labels
        and "S1 (N·m/rad)" not in labels
    )

    # every feasible evaluation as the plots' background, shown on demand; infeasible designs too
    d.find_element("id", "show-evals").click()
    d.find_element("id", "show-infeasible").click()
    shown = d.execute_script(
        "return document.getElementById('pairs').data.filter(t => t.visible === true)"
        ".map(t => t.meta === 'evals' ? 'evals' : t.name)"
    )
    assert shown.count("evals") == 6 and "fixed, seed 1 (infeasible)" in shown
    errors = [e for e in d.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors

    # 4. no request but the file itself (data: URIs of the images are no requests); Chromium's own
    # chrome:// pages (documentURL chrome://...) are not the page's
    uri = page.path.resolve().as_uri()
    reqs = []
    for entry in d.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg["method"] == "Network.requestWillBeSent":
            reqs.append((msg["params"]["request"]["url"], msg["params"].get("documentURL", "")))
    assert (uri, uri) in reqs
    assert [u for u, doc in reqs if doc == uri and not u.startswith(("data:", "blob:"))] == [uri]
    assert not [u for u, _ in reqs if u.split(":")[0] in ("http", "https", "ws", "wss", "ftp")]


def test_page_rule_agrees_with_best_row(browser, page, runs):
    """RULE_JS and opt/record.py best_row give the same design at every setting, edges included."""
    d = browser
    open_page(d, page.path)
    F, feas, _ = pool_arrays(runs)
    sig = np.unique(F[:, 2:4][np.isfinite(F[:, 2:4])])
    limits = sorted(set([1e-6, 0.05, 0.3, 0.35, 1.0, 100.0] + sig[::3].tolist() + (sig[::5] + 1e-9).tolist()))
    weights = [(1, 1), (1, 0), (0, 1), (2.5, 0.5), (0.3, 1.7), (1e-3, 1)]
    settings = [(s, w) for s in limits for w in weights]
    js = d.execute_script(
        "return arguments[0].map(([s, w]) => window.explorer.rule(s, w))", [[s, list(w)] for s, w in settings]
    )
    by_rule_seen = set()
    for (s, w), got in zip(settings, js):
        want = g.best_row(F, feas, std_limit=s, weights=w)
        assert (got["row"], got["byRule"]) == want, (s, w)
        assert got["total"] == g.record.force_sum(F[want[0] : want[0] + 1], weights=w)[0]
        by_rule_seen.add(want[1])
    assert by_rule_seen == {True, False}  # both the rule and its fallback were compared


def test_page_rule_agrees_with_best_row_on_ties_and_weights(browser, page):
    """RULE_JS's bestRow against best_row on 300 seeded populations built to have ties (values from a
    small grid, NaN and infeasible members among them) at several σ limits and weights: the same row,
    the same by-rule flag, the same total to the bit."""
    d = browser
    open_page(d, page.path)
    rng = np.random.default_rng(34)
    spec = {"objectives": ["f1", "f2", "f3", "f4"], "sigma": ["f3", "f4"], "force": ["f1", "f2"]}
    cases = []
    for _ in range(300):
        n = int(rng.integers(1, 12))
        F = rng.choice([1.0, 2.5, 4.0, 7.5], size=(n, 4))
        F[:, 2:] = rng.choice([0.1, 0.29, 0.3, 0.31, 0.5], size=(n, 2))
        F[rng.random((n, 4)) < 0.05] = np.nan
        feas = rng.random(n) < 0.8
        limit = float(rng.choice([0.3, 0.31, 0.35, 1.0]))
        w = [float(v) for v in rng.choice([0.0, 0.5, 1.0, 2.5], size=2)]
        if sum(w) == 0:
            w = [1.0, 1.0]
        cases.append((F, feas, limit, w))
    payload = [
        [[[None if not np.isfinite(v) else float(v) for v in row] for row in F], [bool(b) for b in feas], limit, w]
        for F, feas, limit, w in cases
    ]
    got = d.execute_script(
        "const spec = arguments[1]; return arguments[0].map(([F, fe, s, w]) => bestRow(F, fe, spec, s, w, true));",
        payload,
        spec,
    )
    ties = 0
    for (F, feas, limit, w), js in zip(cases, got):
        want = g.best_row(F, feas, std_limit=limit, weights=w)
        if want is None:
            assert js is None, (F, feas, limit, w, js)
            continue
        assert (js["row"], js["byRule"]) == want, (F.tolist(), feas.tolist(), limit, w, js, want)
        assert js["total"] == g.record.force_sum(F[want[0] : want[0] + 1], weights=w)[0]
        total = g.record.force_sum(F, weights=w)
        ties += int(np.count_nonzero(np.isclose(total, total[want[0]])) > 1)
    assert ties >= 30, f"only {ties} cases with a tie: the test would not see the order of equals"


# ---------------------------------------------------------------- the Pareto index (that `study` writes the page
# beside the report and links it: tests/test_seeds.py, whose study has two seeds of both modes)


def test_pareto_index_names_each_file_with_its_objectives(tmp_path):
    import csv

    from report_fixtures import population_columns

    cols = population_columns("fixed", 40, 5, np.random.default_rng(4))  # a final population, some feasible
    rows = [{k: v[i].item() if hasattr(v[i], "item") else v[i] for k, v in cols.items()} for i in range(40)]
    run = tmp_path / "run"
    run.mkdir()
    g.optimize.finish(run, g.make_config(mode="fixed", pop_size=40, n_gen=6, seed=3), rows)
    pdir = run / "pareto"
    index = list(csv.DictReader((pdir / "index.csv").open()))
    files = sorted(p.name for p in pdir.glob("design_*.json"))
    assert [r["file"] for r in index] == files and len(files) > 1
    par = pq.read_table(pdir / "pareto.parquet").to_pydict()
    for k, r in enumerate(index):
        d = json.loads((pdir / r["file"]).read_text())
        assert d["L1"] == par["L1"][k]  # the file of row k is the k-th Pareto member
        for f in g.OBJECTIVES:
            assert float(r[f]) == par[f][k]
        assert float(r["f1+f2"]) == par["f1"][k] + par["f2"][k]
