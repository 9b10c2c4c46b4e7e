"""The public face: tests, benchmarks and the example use `gripperopt` only, and the example runs."""

import re
import subprocess
import sys
from pathlib import Path

import gripperopt

ROOT = Path(__file__).resolve().parent.parent


def test_no_test_or_benchmark_imports_src():
    pattern = re.compile(r"gripperopt\._src")
    offenders = [
        f"{p.relative_to(ROOT)}:{i}"
        for folder in ("tests", "benchmarks", "examples")
        for p in sorted((ROOT / folder).glob("*.py"))
        if p.name != Path(__file__).name
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert not offenders, offenders


def _readme_api_names() -> set[str]:
    """The names in code spans of the README's "Python API" list (its "- " lines)."""
    text = (ROOT / "README.md").read_text()
    api = text[text.index("## Python API") : text.index("## Documentation")]
    items = re.split(r"\n- ", api.split("```")[-1])[1:]
    return {m for item in items for m in re.findall(r"`(?:g\.)?([A-Za-z_][A-Za-z0-9_]*)(?:\(\))?`", item)}


def test_every_public_name_resolves():
    """Every public name is a gripperopt function, class or module (or a constant), and every name
    the README's "Python API" lists is one of them."""
    import types

    public = [n for n in dir(gripperopt) if not n.startswith("_")]
    assert len(public) >= 60, f"expected the public face's 60+ names, got {len(public)}"
    for name in public:
        obj = getattr(gripperopt, name)
        if isinstance(obj, types.ModuleType):
            assert obj.__name__.startswith("gripperopt"), (name, obj.__name__)
        elif callable(obj):
            assert getattr(obj, "__module__", "").startswith("gripperopt"), (name, getattr(obj, "__module__", None))
        else:
            assert isinstance(obj, (int, float, str, tuple, dict, frozenset)), (name, type(obj))
    listed = _readme_api_names()
    assert len(listed) >= 40, f"expected the README to list 40+ names, found {sorted(listed)}"
    missing = sorted(n for n in listed if not hasattr(gripperopt, n) and not hasattr(gripperopt.store, n))
    assert not missing, f"the README's Python API names these, which gripperopt lacks: {missing}"
    for name in ("GripperoptError", "DesignError", "ConfigError", "RunError", "Run", "Status", "RunInfo"):
        assert hasattr(gripperopt, name) or hasattr(gripperopt.store, name), name
    assert issubclass(gripperopt.ConfigError, gripperopt.GripperoptError)


def test_the_example_runs(tmp_path):
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "api_tour.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "report" / "report.html").is_file()
    assert "best design" in r.stdout
