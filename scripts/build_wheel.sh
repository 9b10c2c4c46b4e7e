#!/usr/bin/env bash
# The sdist and the wheel of gripperopt, into dist/ (or the folder given), from the set-up's venv
# (scripts/setup.sh; `build` is in the lock):
#   bash scripts/build_wheel.sh [OUT_DIR]
# `python -m build --no-isolation`: the build runs with the locked setuptools, wheel and mujoco, so
# setup.py compiles the kernels (the static solve, contact sums and start-height gaps) against the
# locked mujoco's headers, as the editable install does; an isolated build would fetch the newest
# setuptools and have no mujoco, hence no kernels. The wheel is built from the sdist, so the sdist
# is checked to hold everything too. Without gcc (or mujoco's headers) the wheel has no kernels and
# the installed package runs the Python paths (native.status() says so). The wheel is for this
# platform and Python (cp311, linux_x86_64 here), not a manylinux one. tests/test_wheel.py installs
# it outside the checkout and runs `gripperopt evaluate` and a tiny `optimize`.
set -euo pipefail
out=$(realpath -m "${1:-$(dirname "$0")/../dist}")
cd "$(dirname "$0")/.."
log=$(mktemp); trap 'rm -f "$log"' EXIT
python -m build --no-isolation --outdir "$out" . >"$log" 2>&1 || { cat "$log" >&2; exit 1; }
grep -h "compiled kernels were not built" "$log" >&2 || true
python - "$out" <<'PY'
import pathlib, sys, zipfile

out = pathlib.Path(sys.argv[1])
wheel = max(out.glob("gripperopt-*.whl"), key=lambda p: p.stat().st_mtime)
sdist = max(out.glob("gripperopt-*.tar.gz"), key=lambda p: p.stat().st_mtime)
kernels = [n for n in zipfile.ZipFile(wheel).namelist() if n.startswith("gripperopt/_src/sim/_kernels")]
print(f"sdist: {sdist}")
print(f"wheel: {wheel}")
print("kernels: " + (kernels[0] if kernels else "none (the Python paths will run)"))
PY
