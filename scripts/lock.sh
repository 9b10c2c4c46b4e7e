#!/usr/bin/env bash
# Refreshes requirements.lock: exact versions and hashes of everything the package, its test
# extra and its build back-end need, resolved from pyproject.toml's ranges as of today, for
# Python 3.11+ on any platform (uv's universal resolution). Run scripts/check-latest.sh first:
# it tests the versions this would pick. Then commit the new lock with the check's output.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
python3 -m venv "$tmp/uv" && "$tmp/uv/bin/pip" install -q "uv==0.13.8"
# the build back-end of [build-system] requires, so the editable install needs no download
python3 - >"$tmp/build.in" <<'PY'
import tomllib
print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"]))
PY
"$tmp/uv/bin/uv" pip compile pyproject.toml "$tmp/build.in" --all-extras --universal --python-version 3.11 \
  --generate-hashes --no-header --quiet -o requirements.lock.new
{ echo "# The locked set of gripperopt's dependencies (runtime, every extra, the build back-end), with"
  echo "# hashes; scripts/setup.sh installs exactly this. Refresh it on purpose: scripts/check-latest.sh,"
  echo "# then scripts/lock.sh (README, 'Dependencies'). Generated $(date -u +%Y-%m-%d) by uv 0.13.8."
  cat requirements.lock.new; } >requirements.lock
rm requirements.lock.new
echo "wrote requirements.lock: $(grep -c '^[a-z]' requirements.lock) pinned packages"
