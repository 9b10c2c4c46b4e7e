#!/usr/bin/env bash
# The documentation site (mkdocs.yml): builds it offline into site/ in strict mode, so a broken
# link, a page missing from the navigation or an API name without its object fails. Run in the
# set-up's venv (the `docs` extra of the lock: mkdocs, mkdocs-material, mkdocstrings-python).
#   bash scripts/docs.sh          build site/ (open site/index.html)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -n "${1:-}" ]; then
  echo "error: unknown argument '$1'; scripts/docs.sh takes none" >&2
  exit 2
fi
# mkdocs-material 9.8 prints a banner about its end of life (May 2027) on every build; the lock
# pins it, so the banner says nothing new to a build and is left out
export NO_MKDOCS_2_WARNING=1
start=$(date +%s)
mkdocs build --strict --quiet --site-dir site
echo "docs: site/ built in $(( $(date +%s) - start )) s (mkdocs build --strict: 0 warnings)"
