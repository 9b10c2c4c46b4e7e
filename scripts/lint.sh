#!/usr/bin/env bash
# The style and type checks that .ci/run runs before the tests (configured in pyproject.toml):
# ruff's lint, ruff's format check, and mypy over the package. Exit non-zero on any finding.
#   bash scripts/lint.sh          check
#   bash scripts/lint.sh --fix    apply ruff's safe fixes and format, then check
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" = "--fix" ]; then
  ruff check --fix .
  ruff format .
elif [ -n "${1:-}" ]; then
  echo "error: unknown argument '$1'; allowed: --fix or nothing" >&2
  exit 2
fi
ruff check .
ruff format --check .
mypy
echo "lint: ruff, ruff format and mypy found nothing"
