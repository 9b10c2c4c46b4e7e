"""Command-line usage: every mistake is one line on stderr with exit 2; help, --version."""

from __future__ import annotations

import subprocess
import sys

import pytest
import typer

from gripperopt import cli

app, main = cli.app, cli.main

CLI = [sys.executable, "-m", "gripperopt"]


def call(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as e:
        main(list(args))
    out = capsys.readouterr()
    return e.value.code, out.out, out.err


@pytest.mark.parametrize("args, words", [
    (["--bogus"], ["--bogus is not an option", "allowed: --version, --help"]),
    (["draw", "--preset", "paper-fixed-best"], ["gripperopt draw", "-o/--out is missing", "PNG file"]),
    (["bench", "--designs", "abc"], ["--designs = 'abc' is not allowed", "an integer"]),
    (["bench", "--designs", "1.5"], ["--designs = '1.5' is not allowed", "an integer"]),
    (["frobnicate"], ["'frobnicate' is not a command", "allowed: evaluate, export-mjcf"]),
    (["draw", "--bogus"], ["gripperopt draw", "--bogus is not an option", "allowed: --preset, -o/--out"]),
    (["evaluate", "a.json", "b.json"], ["gripperopt evaluate", "unexpected extra argument", "b.json"]),
    (["optimize", "--pop"], ["--pop", "requires an argument"]),
    (["draw", "--preset", "paper-fixed-best", "-o", "{missing}/d.png"], ["-o/--out", "does not exist"]),
    (["render", "--preset", "paper-fixed-best", "-o", "{missing}/g.png"], ["-o/--out", "does not exist"]),
    (["export-mjcf", "--preset", "paper-fixed-best", "-o", "{missing}/m.xml"], ["-o/--out", "does not exist"]),
    (["export-mjcf", "--preset", "paper-fixed-best", "-o", "{tmp}"], ["-o/--out", "is a folder"]),
])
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
    r = subprocess.run(CLI + ["draw", "--preset", "paper-fixed-best", "-o", str(tmp_path / "no" / "d.png")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
    r = subprocess.run(CLI, capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout.startswith("Usage: gripperopt") and "Commands:" in r.stdout and "study" in r.stdout
    r = subprocess.run(CLI + ["--version"], capture_output=True, text=True)
    from importlib.metadata import version

    assert r.returncode == 0 and r.stdout.startswith(f"gripperopt {version('gripperopt')} (mujoco "), r.stdout


def _commands():
    group = typer.main.get_command(app)
    import click  # noqa: F401  (only for the type names in messages)

    return group, {name: group.commands[name] for name in group.list_commands(None)}


def test_every_flag_has_complete_help_and_shows_its_default(capsys):
    _, commands = _commands()
    assert {"evaluate", "export-mjcf", "bench", "optimize", "runs", "report", "render", "draw", "study"} <= set(commands)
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
    assert "and [algorithm], [physics] and [robustness] tables; flags given win over it" in flat  # was cut at "[algorithm]"
    for text in ("default: quick", "default: 1", "default: one per core", "default: the preset's"):
        assert text in flat, text
    code, out, _ = call(capsys, "export-mjcf", "--help")
    assert "named design instead of a file: paper-fixed-best" in " ".join(out.split())
