#!/usr/bin/env bash
# Refreshes requirements.lock: exact versions and hashes of everything the package, its test
# extra and its build back-end need, resolved from pyproject.toml's ranges as of today, for
# Python 3.11+ on any platform (uv's universal resolution). Run scripts/check-latest.sh first:
# it tests the versions this would pick. Then commit the new lock with the check's output.
#   bash scripts/lock.sh --upgrade   the newest versions the ranges allow (a refresh)
#   bash scripts/lock.sh             keeps every pin the lock already has and resolves only what
#                                    pyproject.toml added or no longer allows (a new dependency)
set -euo pipefail
upgrade=()
case "${1:-}" in
  --upgrade) upgrade=(--upgrade) ;;
  "") ;;
  *) echo "error: unknown argument '$1'; allowed: --upgrade or nothing" >&2; exit 2 ;;
esac
cd "$(dirname "$0")/.."
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
python3 -m venv "$tmp/uv" && "$tmp/uv/bin/pip" install -q "uv==0.13.8"
# the build back-end of [build-system] requires, so the editable install needs no download
python3 - >"$tmp/build.in" <<'PY'
import tomllib
print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"]))
PY
# uv takes the pins of an existing output file as its preferences (unless --upgrade)
grep -v '^#' requirements.lock >requirements.lock.new
"$tmp/uv/bin/uv" pip compile pyproject.toml "$tmp/build.in" --all-extras --universal --python-version 3.11 \
  --generate-hashes --no-header --quiet "${upgrade[@]}" -o requirements.lock.new
{ echo "# The locked set of gripperopt's dependencies (runtime, every extra, the build back-end), with"
  echo "# hashes; scripts/setup.sh installs exactly this. Refresh it on purpose: scripts/check-latest.sh,"
  echo "# then scripts/lock.sh (README, 'Dependencies'). Generated $(date -u +%Y-%m-%d) by uv 0.13.8."
  cat requirements.lock.new; } >requirements.lock
rm requirements.lock.new
echo "wrote requirements.lock: $(grep -c '^[a-z]' requirements.lock) pinned packages"
