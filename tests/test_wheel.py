"""The wheel: scripts/build_wheel.sh makes an sdist and a wheel (the kernels compiled inside, against
the locked mujoco), and the wheel, installed into a fresh venv outside the checkout, runs
``gripperopt evaluate`` (the same bytes as the checkout's) and a tiny ``optimize``, with the compiled
kernels where they load and the Python paths where they do not.

How the fresh venv gets its dependencies, and why: ``python -m venv --without-pip`` makes a new,
empty environment; one ``.pth`` file in it names this environment's site-packages (the locked set
that scripts/setup.sh installed, hashes checked); ``pip --python VENV install --no-deps --no-index``
installs the wheel into it, and ``pip check`` there finds the wheel's requirements met. So the
dependencies are exactly the lock's, without downloading its 1.4 GB again (``pip install
--require-hashes -r requirements.lock`` into the venv would take minutes and the network). Nothing
comes from the checkout: the build runs on a copy of its files (those git tracks or would, so no
earlier build's egg-info or library), the commands run in a temporary folder without PYTHONPATH,
and the checkout's editable install is not on the venv's path (a ``.pth`` line adds a folder to the
path but does not run that folder's own ``.pth`` files); the test asserts where gripperopt and its
library are imported from. Everything is local (``--no-isolation``, ``--no-index``): it runs
offline, and is skipped where this environment lacks the locked build tools (``build``, the
``dist`` extra) or git. About 10 s on 2 cores.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

from gripperopt import native

ROOT = Path(__file__).resolve().parents[1]

pytestmark = [
    pytest.mark.skipif(
        importlib.util.find_spec("build") is None,
        reason="`build` is not installed (the dist extra; scripts/setup.sh installs it from the lock)",
    ),
    pytest.mark.skipif(
        shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout (the files to copy)"
    ),
]


def _run(cmd, *, cwd: Path, env: dict, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    if check:
        assert r.returncode == 0, f"{' '.join(map(str, cmd))}: exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r


def test_the_wheel_installed_outside_the_checkout_evaluates_and_optimizes(tmp_path):
    # a copy of the checkout's files (tracked, or new and not ignored), built by the script
    files = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard", "-z"], capture_output=True, check=True
    ).stdout.decode()
    src = tmp_path / "src"
    for rel in filter(None, files.split("\0")):
        if (ROOT / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, src / rel)
    # the build with this environment's python (the locked setuptools, wheel, build and mujoco)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "GRIPPEROPT_NATIVE")}
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    dist = tmp_path / "dist"
    built = _run(["bash", src / "scripts" / "build_wheel.sh", dist], cwd=tmp_path, env=env)
    print(built.stdout + built.stderr)
    (wheel,) = dist.glob("gripperopt-*.whl")
    (sdist,) = dist.glob("gripperopt-*.tar.gz")
    compiled = native.library() is not None  # the checkout's own build had a compiler and mujoco's headers
    if compiled:
        assert f"kernels: gripperopt/_src/sim/{native._NAME}." in built.stdout, built.stdout

    # the fresh venv: empty, the locked packages by one .pth line, the wheel without dependencies
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path, env=env)
    py = venv / "bin" / "python"
    site = Path(
        _run(
            [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path, env=env
        ).stdout.strip()
    )
    (site / "_gripperopt_locked.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    pip = [sys.executable, "-m", "pip", "--python", py]
    _run([*pip, "install", "-q", "--no-deps", "--no-index", wheel], cwd=tmp_path, env=env)
    _run([*pip, "check"], cwd=tmp_path, env=env)

    work = tmp_path / "work"
    work.mkdir()
    where = _run(
        [
            py,
            "-c",
            "import gripperopt; from gripperopt import native; print(gripperopt.__file__); print(native.library_path())",
        ],
        cwd=work,
        env=env,
    ).stdout.splitlines()
    assert Path(where[0]).is_relative_to(venv), where  # the wheel's gripperopt, not the checkout's
    gripperopt = venv / "bin" / "gripperopt"  # the wheel's console script
    version = _run([gripperopt, "--version"], cwd=work, env=env).stdout.splitlines()
    print("\n".join(version))
    if compiled:
        assert Path(where[1]).is_relative_to(venv), where
        assert version[1].startswith(f"{native.kernel_names()}: compiled (C, {native._NAME}."), version

    # evaluate: the same bytes as the checkout's command
    args = ["evaluate", "--design-name", "paper-variable-best", "--json"]
    out = _run([gripperopt, *args], cwd=work, env=env).stdout
    assert out == _run([sys.executable, "-m", "gripperopt", *args], cwd=work, env=dict(os.environ)).stdout

    # a tiny optimize: finished, its config.toml naming the kernels it ran
    _run(
        [
            gripperopt,
            "optimize",
            "--mode",
            "fixed",
            "--out",
            "run",
            "--pop",
            "4",
            "--gens",
            "1",
            "--workers",
            "1",
            "--quiet",
        ],
        cwd=work,
        env=env,
    )
    runs = _run([gripperopt, "runs", "run"], cwd=work, env=env).stdout
    print(runs)
    assert "1 of 1 generations complete (finished)" in runs, runs
    kernels = tomllib.loads((work / "run" / "config.toml").read_text())["machine"]["kernels"]
    assert kernels == version[1], kernels

    # where the library cannot load (here: not a library), the Python paths run, with the same bytes
    if compiled:
        Path(where[1]).write_bytes(b"not a shared library")
        version = _run([gripperopt, "--version"], cwd=work, env=env).stdout.splitlines()
        assert version[1].startswith(f"{native.kernel_names()}: Python (the compiled ones are not used: "), version
        assert "does not load" in version[1], version
        assert _run([gripperopt, *args], cwd=work, env=env).stdout == out
    assert sdist.stat().st_size > 0 and wheel.stat().st_size > 0
