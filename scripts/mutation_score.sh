#!/usr/bin/env bash
# The mutation score of whole modules (scripts/mutation_score.py; docs/testing.md, "The mutation
# score"), with the checkout's virtual environment:
#   scripts/mutation_score.sh opt/store.py fab/springs.py    # paths under gripperopt/_src/
#   scripts/mutation_score.sh --all                          # every module of the map
#   scripts/mutation_score.sh --list                         # the module -> tests map
# Exit status 1 when a survivor is not in docs/testing.md's table of equivalent mutants.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-}"
if [ -z "$PY" ]; then
  if [ -x .venv/bin/python ]; then PY=.venv/bin/python; else PY=python; fi
fi
exec "$PY" scripts/mutation_score.py "$@"
