#!/usr/bin/env bash
# Drift check: what would the newest versions that pyproject.toml's ranges allow do to us?
# Builds a throwaway venv with them (no lock), lists every package whose version differs from
# requirements.lock, runs the test suite and benchmarks/keep_answers.py there, and says whether
# the lock can be refreshed (scripts/lock.sh). Nothing in the repo changes. ~6 min on 2 cores.
set -uo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
python3 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q --upgrade pip
extras=$(python3 -c "import tomllib; print(','.join(tomllib.load(open('pyproject.toml','rb'))['project'].get('optional-dependencies', {})))")
"$tmp/venv/bin/pip" install -q -e ".[${extras}]" >"$tmp/install.log" 2>&1 \
  || { tail -20 "$tmp/install.log"; echo "drift: the newest versions do not install"; exit 1; }
echo "== versions that differ from requirements.lock (package: locked -> newest)"
"$tmp/venv/bin/python" - <<'PY'
import importlib.metadata as md
import tomllib
from packaging.requirements import Requirement
# the build back-end is locked for the set-up's editable install; a plain install builds in isolation
build = {Requirement(r).name for r in tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"]}
diff = 0
for line in open("requirements.lock"):
    line = line.strip().rstrip("\\").strip()
    if not line or line.startswith(("#", "--")):
        continue
    r = Requirement(line)
    if (r.marker and not r.marker.evaluate()) or r.name in build:
        continue
    locked = next(iter(r.specifier)).version
    try:
        now = md.version(r.name)
    except md.PackageNotFoundError:
        now = "(not installed)"
    if now != locked:
        diff += 1
        print(f"  {r.name}: {locked} -> {now}")
print(f"  {diff} package(s) differ")
PY
echo "== test suite with the newest versions"
"$tmp/venv/bin/python" -m pytest -q -p no:cacheprovider 2>&1 | tail -3
echo "== benchmarks/keep_answers.py with the newest versions"
"$tmp/venv/bin/python" benchmarks/keep_answers.py 2>&1 | tail -6
answers=${PIPESTATUS[0]}
if [ "$answers" -eq 0 ]; then echo "drift check: answers kept; read the test result above before scripts/lock.sh"; else echo "drift check: the answers moved (keep_answers exit $answers)"; fi
