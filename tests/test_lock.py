"""The locked dependency set: requirements.lock pins every dependency of pyproject.toml within
its range, and a venv made by scripts/setup.sh holds exactly the lock."""

import importlib.metadata as md
import sys
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]


def _locked() -> dict[str, str]:
    """name -> pinned version, for the requirements that apply to this interpreter."""
    out = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        line = line.strip().rstrip("\\").strip()
        if not line or line.startswith(("#", "--")):
            continue
        r = Requirement(line)
        if r.marker is None or r.marker.evaluate():
            (spec,) = r.specifier
            assert spec.operator == "==", f"{r.name} is not pinned in requirements.lock: {line}"
            out[r.name.lower().replace("_", "-")] = spec.version
    return out


def test_the_lock_pins_every_dependency_within_its_range():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    wanted = list(project["project"]["dependencies"])
    for extra in project["project"].get("optional-dependencies", {}).values():
        wanted += extra
    wanted += project["build-system"]["requires"]
    locked = _locked()
    for text in wanted:
        r = Requirement(text)
        if r.marker is not None and not r.marker.evaluate():
            continue
        name = r.name.lower().replace("_", "-")
        assert name in locked, f"{name} ({text}) is not in requirements.lock; run scripts/lock.sh"
        assert r.specifier.contains(locked[name], prereleases=True), (
            f"requirements.lock pins {name}=={locked[name]}, outside pyproject.toml's '{text}'; run scripts/lock.sh"
        )


@pytest.mark.skipif(
    not (Path(sys.prefix) / ".gripperopt-locked").exists(),
    reason="this environment was not made by scripts/setup.sh from the lock",
)
def test_the_environment_holds_exactly_the_lock():
    wrong = []
    for name, version in _locked().items():
        try:
            have = md.version(name)
        except md.PackageNotFoundError:
            have = "not installed"
        if have != version:
            wrong.append(f"{name}: locked {version}, installed {have}")
    assert not wrong, "; ".join(wrong)
