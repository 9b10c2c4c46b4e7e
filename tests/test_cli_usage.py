"""Command-line usage: every mistake is one line on stderr with exit 2; help, --version."""

from __future__ import annotations

import subprocess
import sys

import pytest
import typer

import gripperopt

from gripperopt import cli

app, main = cli.app, cli.main

CLI = [sys.executable, "-m", "gripperopt"]


def call(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as e:
        main(list(args))
    out = capsys.readouterr()
    return e.value.code, out.out, out.err


@pytest.mark.parametrize(
    "args, words",
    [
        (["--bogus"], ["--bogus is not an option", "allowed: --version, --help"]),
        (["draw", "--design-name", "paper-fixed-best"], ["gripperopt draw", "-o/--out is missing", "PNG file"]),
        (["bench", "--designs", "abc"], ["--designs = 'abc' is not allowed", "an integer"]),
        (["bench", "--designs", "1.5"], ["--designs = '1.5' is not allowed", "an integer"]),
        (["frobnicate"], ["'frobnicate' is not a command", "allowed: evaluate, export-mjcf"]),
        (["draw", "--bogus"], ["gripperopt draw", "--bogus is not an option", "allowed: --design-name, -o/--out"]),
        (["evaluate", "a.json", "b.json"], ["gripperopt evaluate", "unexpected extra argument", "b.json"]),
        (["optimize", "--pop"], ["--pop", "requires an argument"]),
        (["draw", "--design-name", "paper-fixed-best", "-o", "{missing}/d.png"], ["-o/--out", "does not exist"]),
        (["render", "--design-name", "paper-fixed-best", "-o", "{missing}/g.png"], ["-o/--out", "does not exist"]),
        (["export-mjcf", "--design-name", "paper-fixed-best", "-o", "{missing}/m.xml"], ["-o/--out", "does not exist"]),
        (["export-mjcf", "--design-name", "paper-fixed-best", "-o", "{tmp}"], ["-o/--out", "is a folder"]),
        (["bench", "--closing", "slw"], ["--closing 'slw' is not known", "allowed: fast, slow"]),
        (["evaluate", "--design-name", "paper-fixed-best", "--closing", "x"], ["--closing 'x'", "fast, slow, both"]),
    ],
)
def test_usage_errors_are_one_line_exit_2(capsys, tmp_path, args, words):
    args = [a.format(missing=tmp_path / "no" / "such", tmp=tmp_path) for a in args]
    code, out, err = call(capsys, *args)
    assert code == 2, (args, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not (tmp_path / "no").exists()


def test_the_installed_command_prints_no_traceback(tmp_path):
    """The real entry point in a fresh process: a usage error, bare `gripperopt` (help, exit 0), --version."""
    r = subprocess.run(
        CLI + ["draw", "--design-name", "paper-fixed-best", "-o", str(tmp_path / "no" / "d.png")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
    r = subprocess.run(CLI, capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout.startswith("Usage: gripperopt") and "Commands:" in r.stdout and "study" in r.stdout
    r = subprocess.run(CLI + ["--version"], capture_output=True, text=True)
    from importlib.metadata import version

    assert r.returncode == 0 and r.stdout.startswith(f"gripperopt {version('gripperopt')} (mujoco "), r.stdout
    assert r.stdout.splitlines()[1] == gripperopt.native.status(), r.stdout  # which kernels: compiled or Python, why


def _commands():
    group = typer.main.get_command(app)
    import click  # noqa: F401  (only for the type names in messages)

    return group, {name: group.commands[name] for name in group.list_commands(None)}


def test_every_flag_has_complete_help_and_shows_its_default(capsys):
    _, commands = _commands()
    assert {"evaluate", "export-mjcf", "bench", "optimize", "runs", "report", "render", "draw", "study"} <= set(
        commands
    )
    for name, cmd in commands.items():
        code, out, err = call(capsys, name, "--help")
        assert code == 0, err
        assert "<bool>" not in out, f"{name} --help shows a type for a flag:\n{out}"
        for p in cmd.params:
            assert (p.help or "").strip(), f"{name}: {p.name} has no help text"
            if p.param_type_name == "option" and not p.is_flag and p.default is not None and not p.required:
                assert f"[default: {p.default}]" in " ".join(out.split()), f"{name}: no default shown for {p.opts}"
    code, out, _ = call(capsys, "optimize", "--help")
    flat = " ".join(out.split())
    assert (
        "and [algorithm], [physics], [robustness] and [fabrication] tables; flags given win over it" in flat
    )  # was cut at "[algorithm]"
    for text in ("default: quick", "default: 1", "default: one per core", "default: the preset's"):
        assert text in flat, text
    code, out, _ = call(capsys, "export-mjcf", "--help")
    assert "--design-name NAME a shipped design by name instead of a file: paper-" in " ".join(out.split())


def test_the_algorithm_presets_help_is_the_registrys_in_optimize_and_study(capsys):
    """optimize and study show one --search help, built from gripperopt.algorithm.PRESETS: every
    preset with its budget, and the default preset."""
    from gripperopt import algorithm

    helps = []
    for name in ("optimize", "study"):
        code, out, _ = call(capsys, name, "--help")
        assert code == 0
        flat = " ".join(out.split())
        text = flat[flat.index("--search NAME") + len("--search NAME") : flat.index("--pop N")].strip()
        for preset, s in algorithm.PRESETS.items():
            budgets = algorithm.MODE_BUDGETS.get(preset)
            budget = (
                ", ".join(f"{m} {p} x {g}" for m, (p, g) in budgets.items()) if budgets else f"{s.pop_size} x {s.n_gen}"
            )
            assert f"{preset} ({budget}:" in text, (name, preset, text)
        assert text.endswith(f"default: {algorithm.DEFAULT_PRESET}"), text
        helps.append(text)
    assert helps[0] == helps[1]


# ---------------------------------------------------------------- issue 20's rough edges

BAD_OUTS = {"/proc/run": "No such file or directory", "/sys/run": "not permitted", "{file}/run": "Not a directory"}


@pytest.mark.parametrize("command", ["optimize", "study", "report"])
@pytest.mark.parametrize("bad", list(BAD_OUTS))
def test_a_bad_out_folder_is_one_line_exit_2(tmp_path, command, bad):
    """Every command that writes a folder refuses one it cannot create or write, in one line
    that names --out, the path and the reason; nothing runs first."""
    from report_fixtures import make_run

    afile = tmp_path / "afile"
    afile.write_text("x")
    out = bad.format(file=afile)
    args = {
        "optimize": ["optimize", "--mode", "fixed", "--pop", "4", "--gens", "1", "--workers", "1"],
        "study": ["study", "--pop", "4", "--gens", "1", "--workers", "1", "--no-render"],
        "report": ["report", str(make_run(tmp_path, "fixed")), "--no-render"],
    }[command]
    p = subprocess.run(CLI + args + ["--out", out], capture_output=True, text=True, timeout=120)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, (p.returncode, p.stderr[-500:])
    assert len(lines) == 1, lines
    assert f"--out '{out}" in lines[0] and "cannot be used as a folder" in lines[0], lines[0]
    assert BAD_OUTS[bad].lower() in lines[0].lower(), lines[0]


def test_evaluate_names_a_violated_constraint_with_units():
    """'constraint box.FL2 violated by 19.1' summed N and mm; the reason names the force, its
    value and its bound in N (or the finger length and its limit in mm). Seed 3's designs 2 and 6
    are known to violate L_F (120.3 mm) and box.FL2 (not touching) respectively."""
    import re

    from gripperopt import evaluate, random_designs

    reasons = [evaluate(d).reason for d in random_designs(6, "fixed", seed=3)]
    lf = [r for r in reasons if r.startswith("constraint L_F")]
    contact = [r for r in reasons if re.match(r"constraint \w+\.F", r)]
    assert lf and contact, reasons
    assert re.fullmatch(
        r"constraint L_F: the finger is [0-9.]+ mm long, [0-9.]+ mm over the limit of [0-9.]+ mm", lf[0]
    ), lf[0]
    assert re.fullmatch(
        r"constraint \w+\.(F\w+): the contact force \1 is [0-9.]+ N, below the minimum of [0-9.]+ N"
        r"( \(it does not touch: [0-9.]+ mm from the object\))?",
        contact[0],
    ), contact[0]
    assert not any("violated by" in r for r in reasons), reasons


def test_both_a_design_file_and_a_preset_is_refused_by_name(capsys, tmp_path):
    code, _, err = call(capsys, "evaluate", str(tmp_path / "typo.json"), "--design-name", "paper-fixed-best")
    assert code == 2
    assert err.count("\n") == 1 and "both DESIGN.json" in err and "--design-name 'paper-fixed-best'" in err, err


def test_the_old_option_name_preset_still_works_with_a_note(capsys, tmp_path):
    """--preset was the name of both --design-name (a shipped design) and --search (an algorithm
    preset) until 2026-12-22; each command takes one kind, so the old name still works there."""
    code, new, err_new = call(capsys, "evaluate", "--design-name", "paper-fixed-best", "--json")
    assert code in (0, None) and err_new == "", err_new
    code, old, err_old = call(capsys, "evaluate", "--preset", "paper-fixed-best", "--json")
    assert code in (0, None) and old == new, "--preset gave another evaluation than --design-name"
    assert err_old == "note: --preset is now --design-name here; --preset still works\n", err_old
    code, _, err = call(capsys, "evaluate", "--preset", "paper-fixed-best", "--design-name", "paper-fixed-best")
    assert code == 2 and err.count("\n") == 1 and "both --design-name" in err, err
    # optimize and study: the search preset; a bad one is named by the new flag
    code, _, err = call(capsys, "optimize", "--mode", "fixed", "--out", str(tmp_path / "r"), "--preset", "huge")
    assert code == 2 and "note: --preset is now --search here" in err and "--search" in err.splitlines()[-1], err
    assert not (tmp_path / "r").exists()
    # the help names only the new options
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    out = capsys.readouterr().out
    assert "--design-name" in out and "--preset" not in out, out


def test_help_shows_plain_metavars(capsys):
    for cmd, want in (("report", "RUN_DIR..."), ("runs", "DIR")):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        text = capsys.readouterr().out
        usage = text.splitlines()[0]
        assert usage.endswith(f"[OPTIONS] {want}"), usage
        assert "{" not in text and "<list" not in text and "<path>" not in text, text


def test_the_options_several_commands_take_are_declared_once():
    """An option that several commands take (optimize and study: --pop, --gens, --workers,
    --scheduler, --search, --quiet, ...; --json, --no-render) is declared in cli/common.py only;
    -o/--out, --config and bench's and robustness's --seed differ between commands."""
    import ast
    from pathlib import Path

    group = typer.main.get_command(app)
    ctx = group.make_context("gripperopt", ["--help"], resilient_parsing=True)
    takers: dict[str, set[str]] = {}
    for name in group.list_commands(ctx):
        for p in group.get_command(ctx, name).params:
            for opt in p.opts:
                takers.setdefault(opt, set()).add(name)
    shared = {f for f, cmds in takers.items() if len(cmds) > 1} - {"--help", "-o", "--out", "--config", "--seed"}
    assert {"--pop", "--gens", "--workers", "--scheduler", "--search", "--quiet", "--json", "--no-render"} <= shared
    assert takers["--seed"] >= {"optimize", "study"}
    declared = {}
    for module in sorted(Path(cli.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(module.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "Option":
                for a in node.args:
                    if isinstance(a, ast.Constant) and isinstance(a.value, str) and a.value.startswith("-"):
                        declared.setdefault(a.value, []).append(module.name)
    twice = {f: where for f, where in declared.items() if f in shared | {"--seed"} and where != ["common.py"]}
    assert twice == {"--seed": ["common.py", "main.py", "robustness.py"]}, twice  # bench's, robustness's own
