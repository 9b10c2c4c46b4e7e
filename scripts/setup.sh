#!/usr/bin/env bash
# One-time set-up on a fresh machine: headless OpenGL for the renderings and Chromium for the
# explorer's browser tests (Debian packages),
# then a virtual environment with exactly the locked dependencies (requirements.lock, hashes
# checked) and the package itself, editable, without resolving anything anew.
set -euo pipefail
cd "$(dirname "$0")/.."
if command -v apt-get >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 chromium chromium-driver >/dev/null
fi
python3 -m venv .venv
. .venv/bin/activate
python -m pip install -q "pip==26.3.1"
python -m pip install -q --require-hashes -r requirements.lock
python -m pip install -q --no-deps --no-build-isolation -e .
python -m pip check
touch .venv/.gripperopt-locked  # tests/test_lock.py: this venv holds exactly the lock
echo "set-up done: . .venv/bin/activate"
